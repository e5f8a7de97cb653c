use super::*;
use crate::analysis::linear::Phase;
use crate::cli::simulate::build_flight;

fn run(vehicle: &str, sw: &str, speed_mps: f64, altitude_m: f64, phase: Phase) -> Vec<Point> {
    let (f, site) = build_flight(vehicle, None).unwrap();
    let base = TrimSpec {
        speed_mps,
        altitude_m,
        phase,
    };
    sweep(&f.model, &site, &base, &Sweep::parse(sw).unwrap(), 1e-6).unwrap()
}

/// The least-damped pitch pair of a point (re, im).
fn pair(p: &Point) -> Option<(f64, f64)> {
    linear::pitch_pair(&p.modes).map(|m| (m.re, m.im))
}

#[test]
fn sweep_parses_and_rejects_with_the_reason() {
    let s = Sweep::parse("speed=100:800:15").unwrap();
    assert_eq!(s.param, Param::Speed);
    assert_eq!(s.values().len(), 15);
    assert_eq!(s.values()[14], 800.0);
    assert_eq!(Sweep::parse("inertia=0.5:2:10").unwrap().values()[0], 0.5);
    let e = Sweep::parse("mass=1:2:3").unwrap_err();
    assert!(e.contains("NAME=FROM:TO:COUNT"), "{e}");
    assert!(Sweep::parse("speed=100:800:1").is_err());
}

#[test]
fn elektron_1_coast_pitch_pair_follows_short_period_theory_against_speed_and_inertia() {
    // Dimensionless (Barrowman) damping: M_alpha ~ U^2, M_q ~ U, Z_w ~ U, so the damping
    // ratio stays constant and the natural frequency grows as U.
    let pts = run("elektron-1", "speed=10:40:4", 30.0, 50.0, Phase::Coast);
    let z0 = pts[0].theory.unwrap().damping_ratio;
    for p in &pts {
        let th = p.theory.unwrap();
        let (re, im) = pair(p).unwrap();
        let (tre, tim) = th.pole();
        assert!(
            (re / tre - 1.0).abs() < 0.01,
            "U {}: re {re} vs {tre}",
            p.value
        );
        assert!(
            (im / tim - 1.0).abs() < 0.05,
            "U {}: im {im} vs {tim}",
            p.value
        );
        assert!((th.damping_ratio / z0 - 1.0).abs() < 1e-6);
        assert!(
            (th.natural_frequency_radps
                / p.value
                / (pts[0].theory.unwrap().natural_frequency_radps / 10.0)
                - 1.0)
                .abs()
                < 1e-6
        );
    }
    let ims: Vec<f64> = pts.iter().map(|p| pair(p).unwrap().1).collect();
    let res: Vec<f64> = pts.iter().map(|p| pair(p).unwrap().0).collect();
    assert!(ims.windows(2).all(|w| w[1] > w[0]), "{ims:?}");
    assert!(res.windows(2).all(|w| w[1] < w[0]), "{res:?}");
    // Inertia: frequency as 1/sqrt(J), real part as 1/J: toward the imaginary axis.
    let pts = run("elektron-1", "inertia=0.5:2:4", 30.0, 50.0, Phase::Coast);
    for w in pts.windows(2) {
        let (a, b) = (pair(&w[0]).unwrap(), pair(&w[1]).unwrap());
        assert!(b.0 > a.0 && b.1 < a.1, "{a:?} -> {b:?}");
        let (ta, tb) = (w[0].theory.unwrap().pole(), w[1].theory.unwrap().pole());
        assert!(tb.0 > ta.0 && tb.1 < ta.1);
    }
}

#[test]
fn falcon9_pair_becomes_overdamped_above_the_speed_theory_predicts() {
    // Raw damping (eq. 3.66-3.68 as printed): M_q ~ U^2 like M_alpha, so the damping ratio
    // grows with U; the oscillation slows and ends where zeta passes 1.
    let pts = run("falcon9-ft", "speed=300:700:5", 400.0, 0.0, Phase::Powered);
    let model_osc: Vec<bool> = pts.iter().map(|p| pair(p).is_some()).collect();
    let theory_osc: Vec<bool> = pts
        .iter()
        .map(|p| p.theory.unwrap().damping_ratio < 1.0)
        .collect();
    assert_eq!(model_osc, vec![true, true, true, false, false]);
    assert_eq!(model_osc, theory_osc);
    // Above 400 m/s the oscillation slows (thesis 4.4.1), as theory has it.
    let im: Vec<f64> = pts[..3].iter().map(|p| pair(p).unwrap().1).collect();
    assert!(im[2] < im[1], "{im:?}");
    for p in &pts[1..3] {
        let (re, imm) = pair(p).unwrap();
        let (tre, tim) = p.theory.unwrap().pole();
        assert!(
            (re / tre - 1.0).abs() < 0.1 && (imm / tim - 1.0).abs() < 0.1,
            "{re} {imm} vs {tre} {tim}"
        );
    }
}

#[test]
fn falcon9_cm_alpha_speeds_the_oscillation_and_leaves_the_real_part() {
    let pts = run(
        "falcon9-ft",
        "cm_alpha=0.04:0.1:3",
        400.0,
        0.0,
        Phase::Powered,
    );
    let p: Vec<(f64, f64)> = pts.iter().map(|p| pair(p).unwrap()).collect();
    assert!(p[1].1 > p[0].1 && p[2].1 > p[1].1, "{p:?}");
    assert!(p.iter().all(|x| (x.0 / p[0].0 - 1.0).abs() < 0.03), "{p:?}");
    for (pt, (re, im)) in pts.iter().zip(&p) {
        let (tre, tim) = pt.theory.unwrap().pole();
        assert!(
            (re / tre - 1.0).abs() < 0.05 && (im / tim - 1.0).abs() < 0.05,
            "{re} {im} vs {tre} {tim}"
        );
    }
    // Only the pitch slope moved: the yaw pair stays where it was.
    let yaw: Vec<f64> = pts
        .iter()
        .map(|p| {
            p.modes
                .iter()
                .find(|m| m.kind == "oscillatory pair" && m.motion == "yaw")
                .unwrap()
                .im
        })
        .collect();
    assert!(
        yaw.iter().all(|y| (y / yaw[0] - 1.0).abs() < 1e-3),
        "{yaw:?}"
    );
}

#[test]
fn cm_alpha_sweep_needs_static_moment_coefficients() {
    let (f, site) = build_flight("elektron-1", None).unwrap();
    let base = TrimSpec {
        speed_mps: 30.0,
        altitude_m: 0.0,
        phase: Phase::Powered,
    };
    let e = sweep(
        &f.model,
        &site,
        &base,
        &Sweep::parse("cm_alpha=0.01:0.1:3").unwrap(),
        1e-6,
    )
    .unwrap_err();
    assert!(e.contains("static_moment"), "{e}");
}

#[test]
fn csv_has_both_members_of_a_pair_and_the_theory_rows() {
    let pts = run("elektron-1", "speed=20:30:2", 30.0, 50.0, Phase::Coast);
    let s = csv(Param::Speed, &pts);
    let lines: Vec<&str> = s.lines().collect();
    assert!(lines[0].starts_with("speed_mps,mode,kind,motion,re_per_s,im_radps"));
    let eig_rows = lines
        .iter()
        .filter(|l| l.starts_with("20,") && !l.contains("theory"))
        .count();
    assert_eq!(eig_rows, 13);
    assert_eq!(lines.iter().filter(|l| l.contains(",theory,")).count(), 2);
}
