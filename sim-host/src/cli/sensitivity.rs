//! `sim-host sensitivity --vehicle V --sweep speed=100:800:15|inertia=0.5:2:10|cm_alpha=0.01:0.1:10
//! [--speed-mps 400] [--altitude-m 0] [--phase powered|coast] [--out-dir DIR] [--json]`:
//! the poles against a parameter (thesis 4.4.1, docs/analysis.md).
use crate::analysis::sensitivity::{self, Sweep};
use crate::cli::linearize::TrimArgs;
use serde_json::json;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub trim: TrimArgs,
    /// NAME=FROM:TO:COUNT with NAME speed (m/s), inertia (a factor on the inertia tensor) or
    /// cm_alpha (the magnitude of C_Mp_alpha, restoring sign).
    #[arg(long)]
    pub sweep: String,
    /// Trim airspeed for the inertia and cm_alpha sweeps (the thesis used 400 m/s), m/s.
    #[arg(long, default_value_t = 400.0)]
    pub speed_mps: f64,
    /// Write poles_PARAM.csv and the pole map poles_PARAM.svg / .png here.
    #[arg(long)]
    pub out_dir: Option<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let sw = Sweep::parse(&a.sweep).map_err(anyhow::Error::msg)?;
    let (flight, site, base) = a.trim.load(a.speed_mps)?;
    let points = sensitivity::sweep(&flight.model, &site, &base, &sw, a.trim.step)
        .map_err(anyhow::Error::msg)?;
    let files = match &a.out_dir {
        Some(d) => sensitivity::write_outputs(
            std::path::Path::new(d),
            &flight.model.vehicle.name,
            &sw,
            &points,
        )
        .map_err(anyhow::Error::msg)?,
        None => Vec::new(),
    };
    if a.json {
        let pts: Vec<_> = points
            .iter()
            .map(|p| {
                json!({
                    "value": p.value,
                    "poles": p.modes.iter().map(|m| json!({"kind": m.kind, "motion": m.motion, "re": m.re, "im": m.im})).collect::<Vec<_>>(),
                    "short_period_theory": p.theory.map(|t| {
                        let (re, im) = t.pole();
                        json!({"re": re, "im": im, "natural_frequency_radps": t.natural_frequency_radps, "damping_ratio": t.damping_ratio})
                    }),
                })
            })
            .collect();
        return super::print_json(&json!({
            "vehicle": flight.model.vehicle.name,
            "parameter": sw.param.name(),
            "points": pts,
            "files": files,
        }));
    }
    println!(
        "{}: poles against {} (pitch pair: model | short-period theory)",
        flight.model.vehicle.name,
        sw.param.name()
    );
    for p in &points {
        let model = match crate::analysis::linear::pitch_pair(&p.modes) {
            Some(m) => format!("{:.5} +- {:.5}i", m.re, m.im),
            None => {
                let reals: Vec<String> = p
                    .modes
                    .iter()
                    .filter(|m| m.kind == "real pole" && m.motion.starts_with("pitch"))
                    .map(|m| format!("{:.5}", m.re))
                    .collect();
                format!("no pair; real {}", reals.join(", "))
            }
        };
        let theory = match p.theory {
            Some(t) => {
                let (re, im) = t.pole();
                format!("{re:.5} +- {im:.5}i (zeta {:.3})", t.damping_ratio)
            }
            None => "-".into(),
        };
        println!(
            "  {:>10} {:<40} | {theory}",
            format!("{:.5}", p.value)
                .trim_end_matches('0')
                .trim_end_matches('.'),
            model
        );
    }
    for f in &files {
        println!("wrote {f}");
    }
    Ok(())
}
