//! `sim-host report FILE --out-dir DIR`: PNG and SVG plots of a flight (`simulate --out`), a
//! HIL run (`run --out`) or a diagnosis (`diagnose --out-dir`: its folder or residuals.csv),
//! and an `index.html` linking them.
use crate::views::report::write_report;
use serde_json::json;
use std::path::Path;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// FLIGHT.csv, RUN.csv, or a diagnosis' residuals.csv (or its --out-dir folder).
    pub input: String,
    /// Where the plots and index.html go.
    #[arg(long)]
    pub out_dir: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let w = write_report(Path::new(&a.input), Path::new(&a.out_dir)).map_err(anyhow::Error::msg)?;
    if a.json {
        super::print_json(&json!({
            "kind": w.kind.name(),
            "figures": w.figures,
            "files": w.files,
            "index": Path::new(&a.out_dir).join("index.html").display().to_string(),
        }))?;
    } else {
        println!(
            "{} report: {} plots (PNG and SVG) in {}; open {}",
            w.kind.name(),
            w.figures.len(),
            a.out_dir,
            Path::new(&a.out_dir).join("index.html").display()
        );
    }
    Ok(())
}
