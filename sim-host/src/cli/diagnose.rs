//! `sim-host diagnose`, `diagnose-bench` and `calibrate`: the sim-to-real gap of a recorded
//! flight (docs/gap-diagnosis.md).
use crate::gap::bench::run_bench;
use crate::gap::calibrate::calibrate;
use crate::gap::diagnose::{diagnose_with_series, DiagnoseConfig, Diagnosis};
use crate::gap::effects::Scenario;
use crate::gap::log::FlightLog;
use crate::gap::plots::write_residual_plots;
use crate::sensors::SensorsConfig;
use anyhow::Context;
use std::path::Path;

/// The log and the nominal it is compared with (shared by `diagnose` and `calibrate`).
#[derive(clap::Args, Debug, Clone)]
pub struct LogArgs {
    /// The recorded flight (docs/flight-log.md), or a `sim-host run --out` RUN.csv.
    #[arg(long)]
    pub log: String,
    /// The nominal vehicle: a built-in (`sim-host vehicles`) or a vehicle TOML file.
    #[arg(long, default_value = "elektron-1")]
    pub vehicle: String,
    /// The launch site (default: the vehicle's, overridden by the log's `# key=value` lines).
    #[arg(long)]
    pub site: Option<String>,
    /// Sensor error models (TOML); default: the vehicle's `[sensors]`, else built-in.
    #[arg(long)]
    pub sensors: Option<String>,
    /// The logger's IMU anti-alias low-pass cut-off as a fraction of the IMU rate, modelled as
    /// its group delay (docs/gap-diagnosis.md); 0: no filter. Default 0.25, or 0 for a
    /// `sim-host run` RUN.csv (its sensor values are the ones sent, unfiltered).
    #[arg(long)]
    pub imu_anti_alias_fraction: Option<f64>,
}

impl LogArgs {
    /// Read the log and build its nominal scenario.
    fn load(&self) -> anyhow::Result<(FlightLog, Scenario)> {
        let log = FlightLog::read(Path::new(&self.log)).map_err(anyhow::Error::msg)?;
        let sc = nominal(
            &self.vehicle,
            self.site.as_deref(),
            self.sensors.as_deref(),
            &log,
        )?;
        Ok((log, sc))
    }

    /// The diagnosis settings for `log` (read from this file): the IMU filter as given, else
    /// by the log's kind.
    fn config(&self, log: &FlightLog) -> anyhow::Result<DiagnoseConfig> {
        let fraction = match self.imu_anti_alias_fraction {
            Some(f) if f.is_finite() && (0.0..0.5).contains(&f) => f,
            Some(f) => anyhow::bail!(
                "--imu-anti-alias-fraction: must be in [0, 0.5) (a cut-off below Nyquist), got {f}"
            ),
            None if log.hil_run => 0.0,
            None => DiagnoseConfig::default().imu_anti_alias_fraction,
        };
        Ok(DiagnoseConfig {
            imu_anti_alias_fraction: fraction,
            ..DiagnoseConfig::default()
        })
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub input: LogArgs,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Write residual plots (SVG) and their CSV, before and after, here.
    #[arg(long)]
    pub out_dir: Option<String>,
}

/// The nominal scenario for a log: vehicle, site, sensors, with the log's site metadata.
pub fn nominal(
    vehicle: &str,
    site: Option<&str>,
    sensors: Option<&str>,
    log: &FlightLog,
) -> anyhow::Result<Scenario> {
    let sensors = match sensors {
        Some(p) => Some(SensorsConfig::load(p).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let mut sc = Scenario::load(vehicle, site, sensors).map_err(anyhow::Error::msg)?;
    let m = &log.meta;
    let s = &mut sc.site;
    if let Some(v) = m.lat_deg {
        s.lat_deg = v;
    }
    if let Some(v) = m.lon_deg {
        s.lon_deg = v;
    }
    if let Some(v) = m.alt_m {
        s.alt_m = v;
    }
    if let Some(v) = &m.date {
        s.date = v.clone();
    }
    if let Some(v) = m.rail_azimuth_deg {
        s.rail_azimuth_deg = v;
    }
    if let Some(v) = m.rail_elevation_deg {
        s.rail_elevation_deg = v;
    }
    Ok(sc)
}

fn print_report(d: &Diagnosis) {
    println!("launch at log time {:.3} s", d.launch_time_s);
    for g in &d.gaps {
        println!(
            "gap: {} from {:.3} to {:.3} s (log time)",
            g.stream, g.t_start_s, g.t_end_s
        );
    }
    println!("where the nominal model departs (significant windows, time since launch):");
    for w in &d.where_ {
        println!(
            "  {:9} {:9} {:7.3}..{:7.3} s  rms {:.4} (noise {:.4})",
            w.channel, w.phase, w.t_start_s, w.t_end_s, w.rms, w.noise_rms
        );
    }
    println!("candidates fitted alone (delta BIC, S*):");
    for e in &d.effects {
        let ps: Vec<String> = e
            .params
            .iter()
            .map(|p| format!("{}={:.4}+/-{:.1e}{}", p.name, p.value, p.sigma, p.unit))
            .collect();
        println!(
            "  {:20} {:12.1}  {:>6}  {}",
            e.name,
            e.delta_bic,
            e.shrinkage_pct.map_or("-".into(), |s| format!("{s:.1}%")),
            ps.join(" ")
        );
    }
    if d.selected.is_empty() {
        println!("selected: none (the nominal model explains the flight)");
    }
    for s in &d.steps {
        println!(
            "added {} (delta BIC {:.1}): S* {} ; residual {:.3} x noise left",
            s.added,
            s.delta_bic,
            s.shrinkage_pct.map_or("-".into(), |x| format!("{x:.1}%")),
            s.rms_noise
        );
    }
    for g in &d.indistinguishable {
        println!("cannot tell apart: {}", g.join(", "));
    }
    for h in &d.held_out {
        println!(
            "held out: fit on {}, evaluated on {}: S* {}",
            h.fit_on,
            h.evaluated_on,
            h.shrinkage_pct.map_or("-".into(), |x| format!("{x:.1}%"))
        );
    }
    println!("per channel and phase (rms before -> after, S*):");
    for c in &d.channels {
        println!(
            "  {:9} {:9} {:10.4} -> {:10.4}  {}",
            c.channel,
            c.phase,
            c.rms_before,
            c.rms_after,
            c.shrinkage_star_pct
                .map_or("-".into(), |x| format!("{x:.1}%"))
        );
    }
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (log, sc) = a.input.load()?;
    let (d, series, phases) =
        diagnose_with_series(&log, &sc, &a.input.config(&log)?).map_err(anyhow::Error::msg)?;
    if let Some(dir) = &a.out_dir {
        let files = write_residual_plots(Path::new(dir), &series, &phases, &d.selected)
            .map_err(anyhow::Error::msg)?;
        eprintln!("wrote {} files to {dir}", files.len());
    }
    if a.json {
        println!("{}", serde_json::to_string(&d)?);
    } else {
        print_report(&d);
    }
    Ok(())
}

#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Flights: half with one hidden effect, a sixth with two, the rest with none.
    #[arg(long, default_value_t = 30)]
    pub cases: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: every core); the result does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object (with every case) instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Run only the plan's cases of this kind (same case numbers and seeds as in the full
    /// run; the rates of the other kinds are then over no cases).
    #[arg(long, value_parser = ["single", "pair", "none"])]
    pub only: Option<String>,
}

pub fn run_bench_cmd(a: &BenchArgs) -> anyhow::Result<()> {
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let t0 = std::time::Instant::now();
    let progress = |done: usize, total: usize| {
        eprint!("\rdiagnose-bench: {done}/{total} flights");
    };
    let r = run_bench(a.cases, a.seed, threads, a.only.as_deref(), &progress)
        .map_err(anyhow::Error::msg)?;
    eprintln!(
        "\rdiagnose-bench: {} flights in {:.1} s on {threads} threads",
        a.cases,
        t0.elapsed().as_secs_f64()
    );
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let pr = |name: &str, x: &crate::gap::bench::Rate| {
        println!(
            "{name}: {}/{} = {:.1} % (Wilson 95 %: {:.1}-{:.1} %)",
            x.k,
            x.n,
            100.0 * x.rate,
            100.0 * x.low,
            100.0 * x.high
        );
    };
    pr("top-1 single effect", &r.top1_single);
    println!(
        "  of which named through an indistinguishable group: {}",
        r.top1_single_by_group
    );
    pr("both effects of a pair named", &r.pair_both_named);
    pr("false alarms on effect-free flights", &r.false_alarms);
    pr(
        "parameters within 2 reported sigma",
        &r.param_within_2_sigma,
    );
    println!(
        "median |error / sigma| of parameters: {}",
        r.param_z_median_abs
            .map_or("-".into(), |z| format!("{z:.2}"))
    );
    println!(
        "median held-out S*: {}",
        r.held_out_median_pct
            .map_or("-".into(), |s| format!("{s:.1} %"))
    );
    println!(
        "seconds per flight (one core each): median {:.2}, max {:.2}; failures {}",
        r.seconds_per_flight_median, r.seconds_per_flight_max, r.failures
    );
    println!(
        "  the diagnosis alone: median {:.2}; by kind (generated and diagnosed / diagnosis alone): {}",
        r.diagnose_seconds_median,
        r.seconds_by_kind
            .iter()
            .map(|k| format!(
                "{} {:.2} / {:.2} ({:.0} model flights)",
                k.kind, k.median_s, k.diagnose_median_s, k.flights_median
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("confusion (truth -> top-ranked: count):");
    for (t, p, n) in &r.confusion {
        println!("  {t:20} -> {p:20} {n}");
    }
    Ok(())
}

#[derive(clap::Args, Debug, Clone)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub input: LogArgs,
    /// Vehicle-file keys to fit, comma separated, e.g.
    /// `propulsion.discharge_coefficient,aero.drag.ca0`.
    #[arg(long, value_delimiter = ',')]
    pub params: Vec<String>,
    /// The calibrated vehicle file.
    #[arg(long)]
    pub out: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run_calibrate(a: &CalibrateArgs) -> anyhow::Result<()> {
    let (log, sc) = a.input.load()?;
    let vehicle = &a.input.vehicle;
    let text = match crate::model::vehicle::preset_text(vehicle) {
        Some(t) => t.to_string(),
        None => {
            std::fs::read_to_string(vehicle).with_context(|| format!("cannot read {vehicle}"))?
        }
    };
    let c = calibrate(&log, &sc, &text, &a.params, &a.input.config(&log)?)
        .map_err(anyhow::Error::msg)?;
    std::fs::write(&a.out, &c.toml).with_context(|| format!("cannot write {}", a.out))?;
    if a.json {
        println!("{}", serde_json::to_string(&c)?);
    } else {
        for p in &c.params {
            println!(
                "{}: {} -> {:.6} +/- {:.2e}",
                p.path, p.before, p.value, p.sigma
            );
        }
        println!(
            "residual (noise units): {:.3} -> {:.3}",
            c.rms_before, c.rms_after
        );
        if let Some(h) = &c.held_out {
            println!(
                "held out ({}): S* {}",
                h.evaluated_on,
                h.shrinkage_pct.map_or("-".into(), |x| format!("{x:.1}%"))
            );
        }
        println!("wrote {}", a.out);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(log: &Path, fraction: Option<f64>) -> LogArgs {
        LogArgs {
            log: log.display().to_string(),
            vehicle: "elektron-1".into(),
            site: None,
            sensors: None,
            imu_anti_alias_fraction: fraction,
        }
    }

    #[test]
    fn the_imu_filter_defaults_by_the_logs_kind_and_a_bad_fraction_is_refused() {
        let dir = std::env::temp_dir().join(format!("diag-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (hil, rec) = (dir.join("run.csv"), dir.join("flight.csv"));
        std::fs::write(
            &hil,
            "# lat_deg=1\nt_s,ax_mps2,ay_mps2,az_mps2,truth_t_s\n0,9.8,0,0,0\n",
        )
        .unwrap();
        std::fs::write(&rec, "t_s,ax_mps2,ay_mps2,az_mps2\n0,9.8,0,0\n").unwrap();
        let f = |p: &Path, x| {
            let log = FlightLog::read(p).unwrap();
            args(p, x).config(&log).map(|c| c.imu_anti_alias_fraction)
        };
        assert_eq!(f(&hil, None).unwrap(), 0.0);
        assert_eq!(f(&rec, None).unwrap(), 0.25);
        assert_eq!(f(&hil, Some(0.2)).unwrap(), 0.2);
        let e = f(&rec, Some(0.6)).unwrap_err().to_string();
        assert!(
            e.contains("--imu-anti-alias-fraction") && e.contains("0.6"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
