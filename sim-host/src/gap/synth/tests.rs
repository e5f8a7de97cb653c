//! The generator: its log format, determinism, timing, and that each effect changes the log
//! in the documented direction.
use super::*;
use crate::gap::effects::Scenario;

/// A log read back: header keys and rows of (t_s, 10 optional fields).
struct Log {
    keys: BTreeMap<String, String>,
    rows: Vec<(f64, [Option<f64>; 10])>,
}

fn read(csv: &str) -> Log {
    let mut keys = BTreeMap::new();
    let mut rows = Vec::new();
    let mut header_seen = false;
    for line in csv.lines() {
        if let Some(kv) = line.strip_prefix("# ") {
            let (k, v) = kv.split_once('=').unwrap();
            keys.insert(k.to_string(), v.to_string());
            continue;
        }
        if !header_seen {
            assert_eq!(line, HEADER);
            header_seen = true;
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 11, "{line}");
        let mut v = [None; 10];
        for i in 0..10 {
            v[i] = (!f[i + 1].is_empty()).then(|| f[i + 1].parse::<f64>().unwrap());
        }
        rows.push((f[0].parse().unwrap(), v));
    }
    Log { keys, rows }
}

impl Log {
    /// Mean of column `c` (0 = ax .. 9 = p) over rows with flight time in [a, b).
    fn mean(&self, clock: f64, c: usize, a: f64, b: f64) -> f64 {
        let xs: Vec<f64> = self
            .rows
            .iter()
            .filter(|(t, _)| (a..b).contains(&(t - clock)))
            .filter_map(|(_, v)| v[c])
            .collect();
        assert!(!xs.is_empty(), "no samples of column {c} in [{a}, {b})");
        xs.iter().sum::<f64>() / xs.len() as f64
    }
    /// First flight time at which column c exceeds x.
    fn first_above(&self, clock: f64, c: usize, x: f64) -> f64 {
        self.rows
            .iter()
            .find(|(_, v)| v[c].is_some_and(|y| y > x))
            .map(|(t, _)| t - clock)
            .unwrap()
    }
}

const CLOCK: f64 = 10.0;

fn spec(vehicle: &str, effects: &[&str]) -> SynthSpec {
    let sc = Scenario::load(vehicle, None, None).unwrap();
    let mut s = SynthSpec::new(sc, vehicle, "default", 3);
    s.effects = effects
        .iter()
        .map(|e| EffectSpec::parse(e).unwrap())
        .collect();
    s.sensor_errors = false;
    s.physics_rate_hz = 2000.0;
    s.pad_s = 1.0;
    s.clock_offset_s = Some(CLOCK);
    s.max_duration_s = 3.5;
    s
}

fn fly(s: &SynthSpec) -> (Log, SynthTruth) {
    let out = synth(s).unwrap();
    (read(&out.csv()), out.truth)
}

#[test]
fn the_log_reads_back_with_its_streams_at_their_rates_and_the_clock_offset() {
    let mut s = spec("elektron-1", &[]);
    s.clock_offset_s = None;
    s.sensor_errors = true;
    s.physics_rate_hz = 5000.0;
    s.pad_s = 2.0;
    s.max_duration_s = 120.0;
    let out = synth(&s).unwrap();
    let csv = out.csv();
    let log = read(&csv);
    for k in [
        "lat_deg",
        "lon_deg",
        "alt_m",
        "date",
        "rail_azimuth_deg",
        "rail_elevation_deg",
    ] {
        assert!(log.keys.contains_key(k), "{k}");
    }
    assert_eq!(log.keys["date"], "2017-05-18");
    let t = &out.truth;
    // The clock offset is drawn: ignition at pad_s + U(1, 60) s of logger time.
    assert!(t.time_offset_s > 3.0 && t.time_offset_s < 62.0);
    assert!((log.rows[0].0 - (t.time_offset_s - 2.0)).abs() < 1e-6);
    assert!(log.rows.windows(2).all(|w| w[1].0 > w[0].0));
    // Rates: accel 500 Hz, mag 100 Hz, baro 50 Hz (defaults), over the pad's 2 s.
    let count = |c: usize| {
        log.rows
            .iter()
            .filter(|(tt, v)| *tt < t.time_offset_s && v[c].is_some())
            .count()
    };
    assert_eq!(
        (count(0), count(3), count(6), count(9)),
        (1000, 1000, 200, 100)
    );
    // At rest on the pad: about +g on x, the field and the site's pressure.
    let ax = log.mean(t.time_offset_s, 0, -2.0, -0.1);
    assert!((ax - 9.81).abs() < 0.1, "{ax}");
    let p = log.mean(t.time_offset_s, 9, -2.0, -0.1);
    assert!((p - 97_773.0).abs() < 150.0, "{p}");
    // Lift-off after ignition; the truth knows it in log time.
    let lo = t.events_log_s["liftoff"] - t.time_offset_s;
    // (The RK4 step that ends at ignition sees the thrust in its last stage.)
    assert!((-1e-3..0.05).contains(&lo), "{lo}");
    assert!(t.events_log_s.contains_key("impact"));
    // Same seed, same bytes; another seed, other bytes.
    assert_eq!(synth(&s).unwrap().csv(), csv);
    let mut s2 = s.clone();
    s2.seed = 4;
    assert_ne!(synth(&s2).unwrap().csv(), csv);
    // The truth round-trips through JSON.
    let j = serde_json::to_string_pretty(t).unwrap();
    let back: SynthTruth = serde_json::from_str(&j).unwrap();
    assert_eq!(&back, t);
}

#[test]
fn a_late_accelerometer_leaves_a_gap_at_the_start_of_its_stream() {
    let mut s = spec("elektron-1", &[]);
    s.accel_start_s = Some(1.0);
    let (log, t) = fly(&s);
    let first_accel = log.rows.iter().find(|(_, v)| v[0].is_some()).unwrap().0;
    assert!((first_accel - (t.time_offset_s + 1.0)).abs() < 1e-6);
    assert!(log.rows[0].1[3].is_some(), "the gyro starts with the log");
    assert_eq!(t.accel_start_s, Some(1.0));
}

#[test]
fn sensor_effects_show_on_the_pad() {
    let (base, _) = fly(&spec("elektron-1", &[]));
    let pad = |l: &Log, c| l.mean(CLOCK, c, -0.9, -0.05);
    let (bias, _) = fly(&spec(
        "elektron-1",
        &["accel_bias:x_mps2=0.3,y_mps2=-0.2,z_mps2=0.4"],
    ));
    for (c, b) in [(0, 0.3), (1, -0.2), (2, 0.4)] {
        assert!((pad(&bias, c) - pad(&base, c) - b).abs() < 0.005);
    }
    let (scale, _) = fly(&spec("elektron-1", &["accel_scale:x=0.03,y=0,z=0"]));
    assert!((pad(&scale, 0) / pad(&base, 0) - 1.03).abs() < 0.001);
    // A triad turned +3 deg about body z reads -g sin(3 deg) on its y axis on the pad.
    let (mis, _) = fly(&spec(
        "elektron-1",
        &["sensor_misalignment:x_deg=0,y_deg=0,z_deg=3"],
    ));
    let expect = -9.81 * 3.0_f64.to_radians().sin();
    assert!((pad(&mis, 1) - expect).abs() < 0.02, "{}", pad(&mis, 1));
}

#[test]
fn time_offset_delays_the_imu_and_shifts_the_clock() {
    let (base, _) = fly(&spec("elektron-1", &[]));
    let (late, t) = fly(&spec(
        "elektron-1",
        &["time_offset:latency_s=0.2,clock_offset_s=5"],
    ));
    assert_eq!(t.time_offset_s, CLOCK + 5.0);
    assert!((late.rows[0].0 - base.rows[0].0 - 5.0).abs() < 1e-9);
    let clock = CLOCK + 5.0;
    let d = late.first_above(clock, 0, 20.0) - base.first_above(CLOCK, 0, 20.0);
    assert!((d - 0.2).abs() < 0.003, "accel edge moved {d} s");
    // The barometer has no extra latency: its lift-off pressure drop stays in place.
    let drop = |l: &Log, c: f64| {
        l.rows
            .iter()
            .find(|(tt, v)| *tt - c > 0.0 && v[9].is_some_and(|p| p < 97_773.0 - 30.0))
            .map(|(tt, _)| tt - c)
            .unwrap()
    };
    assert!((drop(&late, clock) - drop(&base, CLOCK)).abs() < 1e-9);
}

#[test]
fn thrust_curve_turns_the_thesis_three_second_push_into_a_short_water_pulse() {
    let (thesis, _) = fly(&spec("elektron-1-thesis", &[]));
    let (thermo, t) = fly(&spec("elektron-1-thesis", &["thrust_curve"]));
    assert_eq!(t.effects[0].params["cd_scale"], 1.0);
    // 0.1-0.4 s: the thermodynamic thrust starts at 2 C_d A_e (p0 - p_a) = 138 N, the
    // thesis' at (p_e - p_a) A_e = 56 N.
    let early = |l: &Log| l.mean(CLOCK, 0, 0.1, 0.4);
    assert!(early(&thermo) > early(&thesis) + 10.0);
    // 2.5-2.95 s: the thesis still pushes (3 s burn); the water rocket, its air pulse over
    // at 2.34 s, coasts (drag only: ax < 0).
    let late = |l: &Log| l.mean(CLOCK, 0, 2.5, 2.95);
    assert!(
        late(&thesis) > 10.0 && late(&thermo) < 0.0,
        "{} {}",
        late(&thesis),
        late(&thermo)
    );
}

#[test]
fn drag_scale_deepens_the_coast_deceleration() {
    let (base, _) = fly(&spec("elektron-1", &[]));
    let (more, _) = fly(&spec("elektron-1", &["drag:scale=1.4"]));
    // After the air pulse (burnout at 2.34 s).
    let coast = |l: &Log| l.mean(CLOCK, 0, 2.5, 3.49);
    let (a0, a1) = (coast(&base), coast(&more));
    // More negative, by less than 1.4 (the rocket is slower with more drag).
    assert!(a0 < -0.5 && (1.1..1.4).contains(&(a1 / a0)), "{a0} {a1}");
}

#[test]
fn attitude_effects_turn_the_rocket_the_documented_way() {
    let (base, _) = fly(&spec("elektron-1", &[]));
    // Mean body rate (gyro column 3 + axis) over the 0.3 s after the rail exit, minus the
    // nominal flight's.
    let rate = |effect: &str, axis: usize| {
        let (l, t) = fly(&spec("elektron-1", &[effect]));
        let exit = t.events_log_s["rail_exit"] - CLOCK;
        l.mean(CLOCK, 3 + axis, exit, exit + 0.3) - base.mean(CLOCK, 3 + axis, exit, exit + 0.3)
    };
    // Wind from the east (blowing west): the nose turns into it, toward east = body +y on the
    // vertical pad (body z north): yaw right, r > 0.
    let r = rate("wind:north_mps=0,east_mps=-4,w20_mps=0", 2);
    assert!(r > 0.05, "wind yaw rate {r}");
    // Heavy belly side: the nose pitches toward +z (q < 0).
    let q = rate("cg_offset:y_m=0,z_m=0.008", 1);
    assert!(q < -0.01, "cg pitch rate {q}");
    // Thrust pitched +2 deg: the nose pitches up (q > 0).
    let q = rate("thrust_misalignment:pitch_deg=2,yaw_deg=0", 1);
    assert!(q > 0.01, "misalignment pitch rate {q}");
    // All four canards +2 deg: negative roll.
    let p = rate("fin_misalignment:offset_deg=2", 0);
    assert!(p < -0.05, "fin roll rate {p}");
}

#[test]
fn gusts_are_seeded_realisations_on_top_of_the_mean_wind() {
    let e = ["wind:north_mps=2,east_mps=0,w20_mps=4"];
    let mut s = spec("elektron-1", &e);
    let (a, t) = fly(&s);
    let (b, _) = fly(&s);
    assert_eq!(a.rows, b.rows);
    assert_eq!(t.effects[0].params["w20_mps"], 4.0);
    s.seed = 5;
    let (c, _) = fly(&s);
    assert_ne!(a.rows, c.rows);
}

#[test]
fn rail_friction_slows_the_rail_phase_on_an_inclined_rail() {
    let inclined = |effects: &[&str]| {
        let mut s = spec("elektron-1", effects);
        s.scenario.site.rail_elevation_deg = 70.0;
        fly(&s)
    };
    let (base, t) = inclined(&[]);
    let (rough, _) = inclined(&["rail_friction:mu=0.3"]);
    let lo = t.events_log_s["liftoff"] - CLOCK;
    let w = |l: &Log| l.mean(CLOCK, 0, lo + 0.01, lo + 0.05);
    // Specific force along the rail loses mu g cos(70 deg) = 1.0 m/s^2.
    let d = w(&base) - w(&rough);
    let expect = 0.3 * 9.81 * 70.0_f64.to_radians().cos();
    assert!((d - expect).abs() < 0.15 * expect, "{d} vs {expect}");
}

#[test]
fn bad_specs_are_errors_not_panics() {
    let mut s = spec("elektron-1", &["drag:scale=1.2", "drag:scale=1.3"]);
    assert!(synth(&s).unwrap_err().contains("twice"));
    s.effects.clear();
    s.physics_rate_hz = 1700.0;
    assert!(synth(&s).unwrap_err().contains("divide"));
    s.physics_rate_hz = 2000.0;
    s.pad_s = -1.0;
    assert!(synth(&s).unwrap_err().contains("pad_s"));
    let s = spec("falcon9-ft", &["thrust_curve"]);
    assert!(synth(&s).unwrap_err().contains("water"));
}

#[test]
fn the_anti_alias_filter_passes_dc_and_halves_the_power_at_its_cutoff() {
    let (fs, fc) = (5000.0, 125.0);
    let mut f = Butterworth2::new(fc, fs);
    let mut y = Vector3::zeros();
    for _ in 0..100 {
        y = f.filter(Vector3::new(1.0, -2.0, 3.0));
    }
    assert!((y - Vector3::new(1.0, -2.0, 3.0)).norm() < 1e-12);
    let gain = |freq: f64| {
        let mut f = Butterworth2::new(fc, fs);
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            let x = (std::f64::consts::TAU * freq * k as f64 / fs).sin();
            let o = f.filter(Vector3::new(x, 0.0, 0.0)).x;
            if k > 10_000 {
                peak = peak.max(o.abs());
            }
        }
        peak
    };
    assert!((gain(fc) - 0.5_f64.sqrt()).abs() < 0.01);
    assert!(gain(1000.0) < 0.03);
}

#[test]
fn the_anti_alias_filter_delays_slow_signals_by_its_group_delay() {
    // A ramp comes out of a second-order Butterworth late by its DC group delay, which the
    // diagnosis adds to the IMU latency: sqrt(2) / (2 pi f_c) = 1.80 ms at 125 Hz (the
    // bilinear filter at 5 kHz: 1 + 7.976 samples = 1.795 ms, within 0.3 %).
    let (fs, fc) = (5000.0, 125.0);
    let mut f = Butterworth2::new(fc, fs);
    let mut lag_s = 0.0;
    for k in 0..5000 {
        let t = k as f64 / fs;
        let y = f.filter(Vector3::new(t, 0.0, 0.0)).x;
        lag_s = t - y;
    }
    let d = butterworth2_delay_s(fc);
    assert!((d - 1.8006e-3).abs() < 1e-6, "{d}");
    assert!((lag_s - d).abs() < 0.003 * d, "{lag_s} {d}");
    // A 5 Hz roll signal is delayed the same (the filter is a pure delay far below f_c).
    let w = std::f64::consts::TAU * 5.0;
    let mut f = Butterworth2::new(fc, fs);
    let mut worst: f64 = 0.0;
    for k in 0..10_000 {
        let t = k as f64 / fs;
        let y = f.filter(Vector3::new((w * t).sin(), 0.0, 0.0)).x;
        if k > 5000 {
            worst = worst.max((y - (w * (t - d)).sin()).abs());
        }
    }
    assert!(worst < 1e-3, "{worst}");
}
