//! `sim-host synth`: write a synthetic recorded flight (the flight-log CSV) carrying chosen
//! or drawn effects and full sensor errors, and its truth (JSON) in a separate file.
use crate::gap::effects::Scenario;
use crate::gap::synth::{effect_names, parse_effects, synth, SynthSpec};
use crate::sensors::SensorsConfig;
use anyhow::Context;
use serde_json::json;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A built-in vehicle (`sim-host vehicles`) or a vehicle TOML file.
    #[arg(long)]
    pub vehicle: String,
    /// A built-in site or a site TOML file; default: the vehicle's default site.
    #[arg(long)]
    pub site: Option<String>,
    /// A sensors TOML file; default: the vehicle's `[sensors]`, else the built-in suite.
    #[arg(long)]
    pub sensors: Option<String>,
    /// An effect `NAME[:k=v,...]` (repeatable); parameters not given are drawn from the
    /// effect's synthetic range (docs/gap-effects.md).
    #[arg(long = "effect")]
    pub effects: Vec<String>,
    /// Seed of every draw (effects, sensor errors, noise, gusts, clock offset).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the log (CSV) here.
    #[arg(long)]
    pub out: String,
    /// Write the truth (JSON) here.
    #[arg(long)]
    pub truth: String,
    /// Seconds at rest on the pad before ignition.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub pad_s: f64,
    /// Flight time (after ignition) of the accelerometer's first sample.
    #[arg(long, allow_hyphen_values = true)]
    pub accel_start_s: Option<f64>,
    /// Logger clock time of ignition; default: pad + U(1, 60) s from the seed.
    #[arg(long, allow_hyphen_values = true)]
    pub clock_offset_s: Option<f64>,
    /// Stop after this flight time even before landing.
    #[arg(long, default_value_t = 120.0, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Physics rate of the generator (RK4).
    #[arg(long, default_value_t = 5000.0, allow_hyphen_values = true)]
    pub physics_rate_hz: f64,
    /// Calibrated sensors: draw no residual bias, scale or misalignment errors.
    #[arg(long)]
    pub no_sensor_errors: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let sensors = match &a.sensors {
        Some(p) => Some(SensorsConfig::load(p).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let scenario =
        Scenario::load(&a.vehicle, a.site.as_deref(), sensors).map_err(anyhow::Error::msg)?;
    let site_label = a
        .site
        .clone()
        .or_else(|| scenario.vehicle.default_site.clone())
        .unwrap_or_else(|| "default".into());
    let mut spec = SynthSpec::new(scenario, &a.vehicle, &site_label, a.seed);
    spec.effects = parse_effects(&a.effects)
        .map_err(|e| anyhow::anyhow!("--effect {e} (effects: {})", effect_names()))?;
    spec.pad_s = a.pad_s;
    spec.accel_start_s = a.accel_start_s;
    spec.clock_offset_s = a.clock_offset_s;
    spec.max_duration_s = a.duration_s;
    spec.physics_rate_hz = a.physics_rate_hz;
    spec.sensor_errors = !a.no_sensor_errors;
    let out = synth(&spec).map_err(anyhow::Error::msg)?;
    std::fs::write(&a.out, out.csv()).with_context(|| format!("cannot write {}", a.out))?;
    let truth = serde_json::to_string_pretty(&out.truth)?;
    std::fs::write(&a.truth, truth + "\n").with_context(|| format!("cannot write {}", a.truth))?;
    let t = &out.truth;
    let names: Vec<&str> = t.effects.iter().map(|e| e.name.as_str()).collect();
    if a.json {
        crate::cli::print_json(&json!({
            "out": a.out,
            "truth": a.truth,
            "rows": out.rows.len(),
            "log_start_s": t.log_start_s,
            "log_end_s": t.log_end_s,
            "effects": names,
        }))?;
    } else {
        println!(
            "{}: {} rows, t_s {:.3} to {:.3}, effects: {}; truth in {}",
            a.out,
            out.rows.len(),
            t.log_start_s,
            t.log_end_s,
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            },
            a.truth
        );
    }
    Ok(())
}
