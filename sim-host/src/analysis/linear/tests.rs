use super::*;
use crate::cli::simulate::build_flight;
use crate::model::aero::DampingForm;

fn state_space_of(
    vehicle: &str,
    speed_mps: f64,
    altitude_m: f64,
    phase: Phase,
) -> (Trim, Linear, Vec<Mode13>) {
    let (f, site) = build_flight(vehicle, None).unwrap();
    let spec = TrimSpec {
        speed_mps,
        altitude_m,
        phase,
    };
    state_space(&f.model, &site, &spec, 1e-6).unwrap()
}

#[test]
fn central_differences_are_exact_for_a_quadratic_and_second_order_for_a_cubic() {
    // f(x, y) = [x^2 y, x + y^3]; J = [[2xy, x^2], [1, 3y^2]].
    let mut f = |v: &[f64]| vec![v[0] * v[0] * v[1], v[0] + v[1].powi(3)];
    let (x, y) = (1.5, -2.0);
    let j = central_jacobian(&mut f, &[x, y], 1e-4);
    let exact = [[2.0 * x * y, x * x], [1.0, 3.0 * y * y]];
    for r in 0..2 {
        for c in 0..2 {
            assert!(
                (j[(r, c)] - exact[r][c]).abs() < 1e-6,
                "J[{r}][{c}] = {}",
                j[(r, c)]
            );
        }
    }
    // The cubic's error is h^2 f'''/6 = (1e-4 * 2)^2 = 4e-8 in J[1][1]: second order.
    assert!((j[(1, 1)] - 12.0).abs() > 1e-9);
}

#[test]
fn quaternion_kinematics_block_matches_the_analytic_derivative_of_eq_3_13() {
    let (t, lin, _) = state_space_of("falcon9-ft", 600.0, 0.0, Phase::Powered);
    let q = t.x.q_b_to_eci();
    let (q0, q1, q2, q3) = (q.w, q.i, q.j, q.k);
    // q_dot = 1/2 q (x) [0, w]: d q_dot / d w = 1/2 [[-q1 -q2 -q3], [q0 -q3 q2], [q3 q0 -q1], [-q2 q1 q0]]
    let dqdw = [[-q1, -q2, -q3], [q0, -q3, q2], [q3, q0, -q1], [-q2, q1, q0]];
    let w = t.x.omega_b_radps();
    // d q_dot / d q = 1/2 [[0 -p -q -r], [p 0 r -q], [q -r 0 p], [r q -p 0]]
    let dqdq = [
        [0.0, -w.x, -w.y, -w.z],
        [w.x, 0.0, w.z, -w.y],
        [w.y, -w.z, 0.0, w.x],
        [w.z, w.y, -w.x, 0.0],
    ];
    for r in 0..4 {
        for (c, d) in dqdw[r].iter().enumerate() {
            let e = 0.5 * d;
            assert!(
                (lin.a[(9 + r, 6 + c)] - e).abs() < 1e-9,
                "dq{r}/dw{c}: {} vs {e}",
                lin.a[(9 + r, 6 + c)]
            );
        }
        for (c, d) in dqdq[r].iter().enumerate() {
            let e = 0.5 * d;
            assert!(
                (lin.a[(9 + r, 9 + c)] - e).abs() < 1e-9,
                "dq{r}/dq{c}: {} vs {e}",
                lin.a[(9 + r, 9 + c)]
            );
        }
    }
}

#[test]
fn damping_and_tvc_entries_match_eq_3_66_to_3_73() {
    let (t, lin, modes) = state_space_of("falcon9-ft", 600.0, 0.0, Phase::Powered);
    let aero = &t.model.vehicle.aero;
    let d = aero.damping.unwrap();
    assert_eq!(d.form, DampingForm::Raw);
    let ql = t.qbar_pa * aero.s_ref_m2 * aero.l_ref_m;
    let [j11, j22, _] = t.inertia_kgm2;
    // eq. 3.66-3.67 (raw rates): dp_dot/dp = C_lp q S l / J11, dq_dot/dq = C_mq q S l / J22.
    let roll = d.clp * ql / j11;
    let pitch = d.cmq * ql / j22;
    assert!(
        (lin.a[(6, 6)] / roll - 1.0).abs() < 1e-6,
        "{} vs {roll}",
        lin.a[(6, 6)]
    );
    assert!(
        (lin.a[(7, 7)] / pitch - 1.0).abs() < 1e-6,
        "{} vs {pitch}",
        lin.a[(7, 7)]
    );
    // The roll mode is the real pole at C_lp q S l / J11 (nothing else acts on roll).
    let roll_mode = modes.iter().find(|m| m.motion == "roll").unwrap();
    assert_eq!(roll_mode.kind, "real pole");
    assert!((roll_mode.re / roll - 1.0).abs() < 1e-3);
    // eq. 3.72-3.73: dq_dot/d delta_theta = T x_gim / J22 with x_gim = 21 m; the yaw input
    // turns the other way (a positive delta_psi yaws the nose left).
    let lever = t.model.vehicle.tvc.unwrap().gimbal_from_nose_m - t.cg_from_nose_m;
    let b = t.thrust_n * lever / j22;
    assert!(
        (lin.b[(7, 0)] / b - 1.0).abs() < 1e-6,
        "{} vs {b}",
        lin.b[(7, 0)]
    );
    assert!((lin.b[(8, 1)] / -b - 1.0).abs() < 1e-6);
}

#[test]
fn powered_trim_holds_the_speed_with_thrust_equal_to_drag_plus_weight() {
    let (t, _, _) = state_space_of("falcon9-ft", 600.0, 0.0, Phase::Powered);
    assert!(
        t.along_path_accel_mps2.abs() < 1e-9,
        "{}",
        t.along_path_accel_mps2
    );
    let drag = 0.2 * t.qbar_pa * 21.0;
    let weight = t.mass_kg * 9.79;
    assert!(
        ((t.thrust_n - drag - weight) / t.thrust_n).abs() < 2e-3,
        "{} vs {}",
        t.thrust_n,
        drag + weight
    );
    // Air density as at the trim altitude (sea level here).
    assert!((t.density_kgpm3 - 1.225).abs() < 1e-3);
}

#[test]
fn modes_are_named_one_quaternion_norm_direction_and_the_pitch_pairs() {
    let (_, lin, modes) = state_space_of("elektron-1", 30.0, 50.0, Phase::Coast);
    let count: usize = modes
        .iter()
        .map(|m| if m.kind == "oscillatory pair" { 2 } else { 1 })
        .sum();
    assert_eq!(count, 13);
    assert_eq!(
        modes.iter().filter(|m| m.kind == "quaternion norm").count(),
        1
    );
    let qn = modes.iter().find(|m| m.kind == "quaternion norm").unwrap();
    assert!(qn.natural_frequency_radps() < INTEGRATOR_TOL);
    // An axisymmetric rocket has two equal short-period pairs (pitch and yaw).
    let pairs: Vec<_> = modes
        .iter()
        .filter(|m| m.kind == "oscillatory pair")
        .collect();
    assert_eq!(pairs.len(), 2, "{modes:?}");
    assert!(pairs
        .iter()
        .all(|m| m.motion.contains("pitch") || m.motion.contains("yaw")));
    assert!(pairs.iter().all(|m| m.re < 0.0 && m.im > 1.0));
    // The fins: A - C pitches the nose up, all four roll it negatively (CONVENTIONS).
    assert!(lin.b[(7, 0)] > 0.0 && lin.b[(7, 2)] < 0.0);
    assert!((0..4).all(|i| lin.b[(6, i)] < 0.0));
}

#[test]
fn zoh_matches_the_scalar_closed_form() {
    let lin = Linear {
        a: DMatrix::from_element(1, 1, -2.0),
        b: DMatrix::from_element(1, 1, 3.0),
        inputs: InputSet::None,
    };
    let d = zoh(&lin, 0.1);
    assert!((d.ad[(0, 0)] - (-0.2f64).exp()).abs() < 1e-14);
    assert!((d.bd[(0, 0)] - 1.5 * (1.0 - (-0.2f64).exp())).abs() < 1e-14);
}

/// Thesis figures 4.8-4.9: a one-second TVC pulse on falcon9-ft at 600 m/s; the nonlinear
/// and linear pitch angle and pitch rate agree within 5 % of their peaks.
#[test]
fn tvc_pulse_nonlinear_and_linear_agree_within_5_percent_of_the_peaks() {
    let (t, lin, _) = state_space_of("falcon9-ft", 600.0, 0.0, Phase::Powered);
    let p = pulse_response(&t, &lin, 0, 1f64.to_radians(), 1.0, 30.0, 100.0);
    let (e_theta, e_q) = p.relative_errors();
    println!("pulse: pitch angle error {e_theta:.3e}, pitch rate error {e_q:.3e} of the peaks");
    assert!(e_theta < 0.05, "pitch angle: {e_theta}");
    assert!(e_q < 0.05, "pitch rate: {e_q}");
    // The response is a real one: nose up by several degrees, the rate peaking at the
    // pulse's end.
    let peak = p.pitch_nonlinear_rad.iter().cloned().fold(0.0, f64::max);
    assert!(peak > 0.05, "{peak}");
    let k_peak_q = (0..p.t_s.len())
        .max_by(|&a, &b| {
            p.q_nonlinear_radps[a]
                .partial_cmp(&p.q_nonlinear_radps[b])
                .unwrap()
        })
        .unwrap();
    assert!((p.t_s[k_peak_q] - 1.0).abs() < 0.02);
}
