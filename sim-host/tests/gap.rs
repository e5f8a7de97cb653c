//! The gap diagnosis end to end on synthetic flights (the generator flies finer and with the
//! fuller sub-models than the fitted model: 5 kHz, gusts, anti-alias filter, sensor errors).
use sim_host::gap::diagnose::{diagnose, DiagnoseConfig};
use sim_host::gap::effects::{EffectSpec, Scenario};
use sim_host::gap::log::FlightLog;
use sim_host::gap::synth::{synth, SynthSpec};

fn flight(
    vehicle: &str,
    effects: &[&str],
    seed: u64,
    accel_start_s: Option<f64>,
) -> (FlightLog, sim_host::gap::synth::SynthTruth) {
    let sc = Scenario::load(vehicle, None, None).unwrap();
    let mut spec = SynthSpec::new(sc, vehicle, "default", seed);
    spec.effects = effects
        .iter()
        .map(|e| EffectSpec::parse(e).unwrap())
        .collect();
    spec.accel_start_s = accel_start_s;
    let s = synth(&spec).unwrap();
    (
        FlightLog::parse(&s.csv(), "synthetic.csv").unwrap(),
        s.truth,
    )
}

#[test]
fn an_effect_free_flight_is_explained_by_the_nominal_model() {
    let (log, _) = flight("elektron-1", &[], 11, None);
    let sc = Scenario::load("elektron-1", None, None).unwrap();
    let d = diagnose(&log, &sc, &DiagnoseConfig::default()).unwrap();
    assert!(d.selected.is_empty(), "{:?}", d.selected);
    assert!(d.shrinkage_pct.is_none());
    // The nominal residual is within 10 % of the noise floor.
    assert!(d.rms_noise_nominal < 1.1, "{}", d.rms_noise_nominal);
}

#[test]
fn a_drag_error_is_named_and_its_size_recovered() {
    let (log, truth) = flight("elektron-1", &["drag:scale=1.25"], 12, None);
    let sc = Scenario::load("elektron-1", None, None).unwrap();
    let d = diagnose(&log, &sc, &DiagnoseConfig::default()).unwrap();
    assert_eq!(
        d.selected.first().map(String::as_str),
        Some("drag"),
        "{:?}",
        d.selected
    );
    let k = d.steps[0].params[0].value;
    assert_eq!(truth.effects[0].params["scale"], 1.25);
    // Within 2 % of the truth (the fitted model's fidelity, not the noise, limits it).
    assert!((k - 1.25).abs() < 0.025, "{k}");
    assert!(d.shrinkage_pct.unwrap() > 90.0);
    assert!(
        d.held_out.iter().all(|h| h.shrinkage_pct.unwrap() > 60.0),
        "{:?}",
        d.held_out
    );
    // Where: the coast's axial specific force departs from the nominal.
    assert!(d
        .where_
        .iter()
        .any(|w| w.channel == "ax_mps2" && w.phase == "coast"));
}

#[test]
fn the_thesis_flight_names_its_three_physical_causes_and_the_late_accelerometer_is_a_gap() {
    // Thesis 5.3: gusty wind, an uneven mass, the simplified thrust, an accelerometer that
    // started a second late.
    let (log, _) = flight(
        "elektron-1-thesis",
        &[
            "wind:north_mps=2.5,east_mps=1.5,w20_mps=3",
            "cg_offset:y_m=0.006,z_m=0.0",
            "thrust_curve",
        ],
        5,
        Some(1.0),
    );
    let sc = Scenario::load("elektron-1-thesis", None, None).unwrap();
    let d = diagnose(&log, &sc, &DiagnoseConfig::default()).unwrap();
    // The simplified thrust is the dominant cause and is found first; the uneven mass and
    // the wind follow (each on the channels it shows in: after the thrust, most of what is
    // left is the gusts' realisation, which no effect fits).
    assert_eq!(
        d.selected.first().map(String::as_str),
        Some("thrust_curve"),
        "{:?}",
        d.selected
    );
    for cause in ["cg_offset", "wind"] {
        assert!(
            d.selected.iter().any(|s| s == cause),
            "{cause}: {:?}",
            d.rounds
        );
    }
    assert_eq!(d.selected.len(), 3, "{:?}", d.selected);
    assert!(
        !d.selected.iter().any(|s| s == "time_offset"),
        "{:?}",
        d.selected
    );
    assert!(d.gaps.iter().any(|g| g.stream == "accel"), "{:?}", d.gaps);
    // The gap shrinks at each step.
    for w in d.steps.windows(2) {
        assert!(w[1].rms_noise < w[0].rms_noise, "{:?}", d.steps);
    }
    assert!(d.steps[0].rms_noise < d.rms_noise_nominal);
}

#[test]
fn calibration_recovers_the_drag_coefficient_within_its_uncertainty() {
    // Truth: the preset's C_A0 = 0.4 scaled by 1.2 (drag_scale scales every axial
    // coefficient; at the flight's small angles C_A0 is what matters).
    let sc = Scenario::load("elektron-1", None, None).unwrap();
    let mut spec = SynthSpec::new(sc.clone(), "elektron-1", "default", 21);
    spec.effects = vec![EffectSpec::parse("drag:scale=1.2").unwrap()];
    spec.sensor_errors = false;
    let s = synth(&spec).unwrap();
    let log = FlightLog::parse(&s.csv(), "calib.csv").unwrap();
    let text = sim_host::model::vehicle::preset_text("elektron-1").unwrap();
    let c = sim_host::gap::calibrate::calibrate(
        &log,
        &sc,
        text,
        &["aero.drag.ca0".to_string()],
        &DiagnoseConfig::default(),
    )
    .unwrap();
    let p = &c.params[0];
    eprintln!("{p:?} rms {} -> {}", c.rms_before, c.rms_after);
    assert_eq!(p.before, 0.4);
    assert!((p.value - 0.48).abs() <= 2.0 * p.sigma, "{p:?}");
    assert!(c.rms_after < 0.5 * c.rms_before);
    assert!(c.held_out.unwrap().shrinkage_pct.unwrap() > 60.0);
    // The calibrated file parses, carries the value and keeps the preset's comments.
    let v: toml::Value = c.toml.parse().unwrap();
    assert!(v["aero"]["drag"]["ca0"].as_float().unwrap() == p.value);
    assert!(
        c.toml.contains("# Table 5.1: C_D = 0.4") && c.toml.contains("calibrated to calib.csv")
    );
}

#[test]
fn the_anti_alias_filters_delay_is_modelled_so_a_rolling_flight_fits_to_the_noise() {
    // A rolling flight (a 2-degree fin misalignment on the bench's 85-degree rail): with the
    // true fin offset in the nominal, only the logger's 125 Hz anti-alias filter separates
    // the fitted model from the generator. Its 1.8 ms delay cannot hide in the launch
    // refinement here, since the magnetometer turns with the roll and pins the time: without
    // it the residual stays 17 % above the noise (the systematic residual a spurious effect
    // then absorbed), with it at the noise.
    use sim_host::gap::effects::EffectName;
    let sc = sim_host::gap::bench::bench_scenario().unwrap();
    let mut spec = SynthSpec::new(sc.clone(), "elektron-1", "bench", 4605901023443809816);
    spec.effects = vec![EffectSpec::parse("fin_misalignment:offset_deg=-1.962").unwrap()];
    let s = synth(&spec).unwrap();
    let log = FlightLog::parse(&s.csv(), "rolling.csv").unwrap();
    let mut nominal = sc.clone();
    EffectName::FinMisalignment
        .apply(&[-1.962], &mut nominal)
        .unwrap();
    let rms = |fraction: f64| {
        let cfg = DiagnoseConfig {
            max_effects: 0,
            imu_anti_alias_fraction: fraction,
            ..DiagnoseConfig::default()
        };
        diagnose(&log, &nominal, &cfg).unwrap().rms_noise_nominal
    };
    let (with, without) = (rms(0.25), rms(0.0));
    assert!(with < 1.02, "{with}");
    assert!(without > 1.1, "{without}");
}

/// A flight of the blind benchmark's plan: its scenario, its hidden effects (parameters drawn
/// from `seed` as `diagnose-bench` draws them) and the diagnosis of it.
fn bench_case(
    effects: &[&str],
    seed: u64,
) -> (
    sim_host::gap::synth::SynthTruth,
    sim_host::gap::diagnose::Diagnosis,
) {
    let sc = sim_host::gap::bench::bench_scenario().unwrap();
    let mut spec = SynthSpec::new(sc.clone(), "elektron-1", "default, rail 85 deg", seed);
    spec.effects = effects
        .iter()
        .map(|e| EffectSpec::parse(e).unwrap())
        .collect();
    let s = synth(&spec).unwrap();
    let log = FlightLog::parse(&s.csv(), "bench.csv").unwrap();
    let d = diagnose(&log, &sc, &DiagnoseConfig::default()).unwrap();
    (s.truth, d)
}

#[test]
fn a_fin_misalignment_is_fitted_from_the_roll_rate_and_explains_the_rolling_flight_alone() {
    // diagnose-bench --seed 2026, plan case 4: a -1.962-degree fin offset on the 85-degree
    // rail. Fitted to every channel at once the offset stopped at -1.61 degrees (the
    // magnetometer's and the lateral axes' roll phase matched at the wrong rate), and a
    // wind was then added to absorb what that left; fitted to the gyro's roll axis first it
    // lands on the truth and nothing else is needed.
    let (truth, d) = bench_case(&["fin_misalignment"], 4605901023443809816);
    let true_deg = truth.effects[0].params["offset_deg"];
    assert!((true_deg + 1.962).abs() < 1e-3, "{true_deg}");
    assert_eq!(d.selected, ["fin_misalignment"], "{:?}", d.rounds);
    let fitted_deg = d.steps[0].params[0].value;
    // Within 0.01 degree (0.5 %: the gyro's residual scale error the calibration leaves).
    assert!(
        (fitted_deg - true_deg).abs() < 0.01,
        "{fitted_deg} vs {true_deg}"
    );
}

#[test]
fn a_rail_friction_left_after_the_thrust_curve_is_found_by_a_screen_from_its_prior() {
    // diagnose-bench --seed 2026, plan case 189: a 4 % thrust (discharge and pressure) error
    // and a rail friction of 0.32. Screened from its round-1 fit (made without the thrust
    // curve), the friction was not significant and only `thrust_curve` was named.
    let (truth, d) = bench_case(&["rail_friction", "thrust_curve"], 8399555191225835055);
    assert!((truth.effects[0].params["mu"] - 0.322).abs() < 1e-3);
    assert!(
        d.selected.iter().any(|s| s == "thrust_curve")
            && d.selected.iter().any(|s| s == "rail_friction"),
        "{:?}",
        d.selected
    );
}
