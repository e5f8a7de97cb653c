//! `sim-host linearize --vehicle V --speed-mps U [--altitude-m H] [--phase powered|coast]
//! [--step 1e-6] [--rate-hz 500] [--out DISCRETE.json] [--json]`: the linear model of
//! thesis 4.4 at a trim (docs/analysis.md).
use crate::analysis::linear::{self, Phase, TrimSpec, N, STATE_NAMES};
use crate::cli::simulate::build_flight;
use serde_json::json;

/// The vehicle, site and trim options `linearize` and `sensitivity` share.
#[derive(clap::Args, Debug)]
pub struct TrimArgs {
    /// Preset name or vehicle TOML file.
    #[arg(long)]
    pub vehicle: String,
    /// Site preset or file (default: the vehicle's default site).
    #[arg(long)]
    pub site: Option<String>,
    /// Trim height above the site's ground, m (the air density is held as there).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub altitude_m: f64,
    /// powered: full propellant, thrust = drag + weight (the thesis' trim); coast: the
    /// propellant state of burnout, no thrust.
    #[arg(long, default_value = "powered")]
    pub phase: String,
    /// Relative step of the central differences (x_i +- step * max(|x_i|, 1)).
    #[arg(long, default_value_t = 1e-6)]
    pub step: f64,
}

impl TrimArgs {
    /// Check the step, load the vehicle and site, and the trim at `speed_mps`.
    pub fn load(
        &self,
        speed_mps: f64,
    ) -> anyhow::Result<(
        crate::model::sim::Flight,
        crate::model::sim::SiteConfig,
        TrimSpec,
    )> {
        check_step(self.step)?;
        let (flight, site) = build_flight(&self.vehicle, self.site.as_deref())?;
        let spec = TrimSpec {
            speed_mps,
            altitude_m: self.altitude_m,
            phase: parse_phase(&self.phase)?,
        };
        Ok((flight, site, spec))
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub trim: TrimArgs,
    /// Trim airspeed (vertical flight, along the nose), m/s.
    #[arg(long)]
    pub speed_mps: f64,
    /// Rate of the zero-order-hold discrete model (the HIL frame rate), Hz.
    #[arg(long, default_value_t = 500.0)]
    pub rate_hz: f64,
    /// Write the discrete model (JSON) for the fin controller here.
    #[arg(long)]
    pub out: Option<String>,
    /// Print one JSON object on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn parse_phase(s: &str) -> anyhow::Result<Phase> {
    match s {
        "powered" => Ok(Phase::Powered),
        "coast" => Ok(Phase::Coast),
        o => anyhow::bail!("--phase must be powered or coast, got `{o}`"),
    }
}

/// Check the step: positive and small enough to be a derivative.
pub fn check_step(step: f64) -> anyhow::Result<()> {
    if !(step.is_finite() && step > 0.0 && step < 0.1) {
        anyhow::bail!("--step must be in (0, 0.1), got {step}");
    }
    Ok(())
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    if !(a.rate_hz.is_finite() && a.rate_hz > 0.0) {
        anyhow::bail!("--rate-hz must be > 0, got {}", a.rate_hz);
    }
    let (flight, site, spec) = a.trim.load(a.speed_mps)?;
    let (trim, lin, modes) = linear::state_space(&flight.model, &site, &spec, a.trim.step)
        .map_err(anyhow::Error::msg)?;
    let inputs = lin.inputs.names();
    let eig: Vec<_> = linear::eigenvalues(&lin.a)
        .iter()
        .map(|l| json!({"re": l.re, "im": l.im}))
        .collect();
    let modes_json: Vec<_> = modes
        .iter()
        .map(|m| {
            json!({"kind": m.kind, "motion": m.motion, "re": m.re, "im": m.im,
                   "natural_frequency_radps": m.natural_frequency_radps(),
                   "damping_ratio": m.damping_ratio()})
        })
        .collect();
    let identity = nalgebra::DMatrix::<f64>::identity(N, N);
    let d = nalgebra::DMatrix::<f64>::zeros(N, inputs.len());
    if let Some(path) = &a.out {
        let disc = linear::zoh(&lin, 1.0 / a.rate_hz);
        let v = json!({
            "vehicle": flight.model.vehicle.name,
            "method": "zero-order hold",
            "dt_s": disc.dt_s,
            "rate_hz": a.rate_hz,
            "states": STATE_NAMES,
            "inputs": inputs,
            "ad": linear::rows(&disc.ad),
            "bd": linear::rows(&disc.bd),
            "c": linear::rows(&identity),
            "d": linear::rows(&d),
            "trim": linear::trim_json(&trim),
        });
        std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n")
            .map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    }
    if a.json {
        return super::print_json(&json!({
            "vehicle": flight.model.vehicle.name,
            "states": STATE_NAMES,
            "inputs": inputs,
            "a": linear::rows(&lin.a),
            "b": linear::rows(&lin.b),
            "c": linear::rows(&identity),
            "d": linear::rows(&d),
            "eigenvalues": eig,
            "modes": modes_json,
            "trim": linear::trim_json(&trim),
            "step": a.trim.step,
            "discrete_out": a.out,
        }));
    }
    println!(
        "{} linearised at {} m/s, {} m above the site ({}): thrust {:.6e} N, mass {:.6} kg, \
         qbar {:.6e} Pa, along-path acceleration {:.3e} m/s^2",
        flight.model.vehicle.name,
        a.speed_mps,
        a.trim.altitude_m,
        a.trim.phase,
        trim.thrust_n,
        trim.mass_kg,
        trim.qbar_pa,
        trim.along_path_accel_mps2
    );
    println!("states: {}", STATE_NAMES.join(", "));
    println!(
        "inputs: {}",
        if inputs.is_empty() {
            "none".to_string()
        } else {
            inputs.join(", ")
        }
    );
    println!("modes (C = I, D = 0; A and B with --json):");
    for m in &modes {
        let ev = if m.im > 0.0 {
            format!("{:.6} +- {:.6}i", m.re, m.im)
        } else {
            format!("{:.6}", m.re)
        };
        println!(
            "  {:<28} {:<34} omega_n {:.4} rad/s, zeta {:.4}",
            m.label(),
            ev,
            m.natural_frequency_radps(),
            m.damping_ratio()
        );
    }
    if let Some(p) = &a.out {
        println!("discrete model (ZOH, {} Hz): {p}", a.rate_hz);
    }
    Ok(())
}
