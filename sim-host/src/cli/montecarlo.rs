//! `sim-host montecarlo --vehicle V --runs N --seed S [--site S] [--threads T] [--rate-hz 1000]
//! [--out-dir DIR] [--json]`: Monte Carlo dispersion over the vehicle file's `[uncertainty]`
//! (docs/analysis.md). The summary on stdout depends only on the inputs and the seed;
//! the progress bar and the timing go to stderr.
use crate::analysis::montecarlo::{self, Setup};
use crate::analysis::uncertainty::UncertaintyConfig;
use crate::model::sim::SiteConfig;
use crate::model::vehicle::{preset_text, toml_error, Vehicle, VehicleConfig};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long)]
    pub vehicle: String,
    #[arg(long)]
    pub site: Option<String>,
    /// Number of flights.
    #[arg(long)]
    pub runs: u64,
    /// Seed of the experiment (run i draws from stream i).
    #[arg(long)]
    pub seed: u64,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// RK4 rate of each flight, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Hard stop of each flight, s.
    #[arg(long, default_value_t = 600.0)]
    pub max_time_s: f64,
    /// Write runs.csv, summary.json and the pictures here.
    #[arg(long)]
    pub out_dir: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[arg(long)]
    pub json: bool,
}

/// The vehicle file's text, its label for messages and the folder of its data files.
fn vehicle_text(name_or_path: &str) -> anyhow::Result<(String, String, Option<PathBuf>)> {
    if let Some(t) = preset_text(name_or_path) {
        return Ok((t.to_string(), format!("preset {name_or_path}"), None));
    }
    // Vehicle::load gives the error for a missing file and for every check.
    Vehicle::load(name_or_path)?;
    let text = std::fs::read_to_string(name_or_path)
        .map_err(|e| anyhow::anyhow!("{name_or_path}: {e}"))?;
    let dir = Path::new(name_or_path)
        .parent()
        .unwrap_or(Path::new("."))
        .to_path_buf();
    Ok((text, name_or_path.to_string(), Some(dir)))
}

/// Everything a run needs, from the command line's names.
pub fn setup(
    vehicle: &str,
    site: Option<&str>,
    rate_hz: f64,
    max_time_s: f64,
) -> anyhow::Result<Setup> {
    let (text, label, base_dir) = vehicle_text(vehicle)?;
    let v = Vehicle::from_toml(&text, &label, base_dir.clone())?;
    let config: VehicleConfig = toml::from_str(&text).map_err(|e| {
        let (k, r) = toml_error(&text, &e);
        anyhow::anyhow!("{label}: key `{k}`: {r}")
    })?;
    let uncertainty = UncertaintyConfig::from_vehicle_toml(&text, &label)
        .map_err(anyhow::Error::msg)?
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{label}: no [uncertainty] table: declare the uncertain inputs and their \
                 distributions there (docs/analysis.md)"
            )
        })?;
    uncertainty
        .check_applicable(&config)
        .map_err(|e| anyhow::anyhow!("{label}: key `{e}"))?;
    let site_name = site
        .map(str::to_string)
        .or_else(|| v.default_site.clone())
        .unwrap_or_else(|| "default".into());
    let site = SiteConfig::load(&site_name).map_err(anyhow::Error::msg)?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        anyhow::bail!("--rate-hz must be > 0, got {rate_hz}");
    }
    if !(max_time_s.is_finite() && max_time_s > 0.0) {
        anyhow::bail!("--max-time-s must be > 0, got {max_time_s}");
    }
    Ok(Setup {
        config,
        base_dir,
        uncertainty,
        site,
        rate_hz,
        max_time_s,
    })
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    if a.runs == 0 {
        anyhow::bail!("--runs must be >= 1");
    }
    let setup = setup(&a.vehicle, a.site.as_deref(), a.rate_hz, a.max_time_s)?;
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        anyhow::bail!("--threads must be >= 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::with_draw_target(
            Some(a.runs),
            indicatif::ProgressDrawTarget::stderr(),
        );
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} flights, {per_sec}, eta {eta}",
            )
            .map_err(|e| anyhow::anyhow!("progress bar: {e}"))?
            .progress_chars("=> "),
        );
        b
    };
    let t0 = Instant::now();
    let cpu0 = cpu_time_s();
    let runs = pool.install(|| montecarlo::run_all(&setup, a.seed, a.runs, &|| bar.inc(1)));
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_time_s() - cpu0;
    let summary = montecarlo::summarize(&setup, a.seed, &runs);
    eprintln!(
        "sim-host: {} flights in {wall:.2} s on {threads} threads: {:.1} flights/s, {:.1} flights/s per thread, {:.1} flights per CPU-second",
        a.runs,
        a.runs as f64 / wall,
        a.runs as f64 / wall / threads as f64,
        a.runs as f64 / cpu.max(1e-9)
    );
    let files = match &a.out_dir {
        Some(d) => {
            montecarlo::write_outputs(Path::new(d), &runs, &summary).map_err(anyhow::Error::msg)?
        }
        None => Vec::new(),
    };
    if a.json {
        let mut v = summary.json();
        v["files"] = serde_json::json!(files);
        return super::print_json(&v);
    }
    print!("{}", summary.text());
    for f in &files {
        println!("wrote {f}");
    }
    Ok(())
}

/// CPU time of the whole process (all threads), s.
fn cpu_time_s() -> f64 {
    // SAFETY: getrusage writes into the struct we pass; RUSAGE_SELF is always valid.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) } != 0 {
        return f64::NAN;
    }
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(ru.ru_utime) + t(ru.ru_stime)
}
