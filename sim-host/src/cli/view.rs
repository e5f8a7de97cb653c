//! `sim-host view FILE`: the live dashboard's page for a recorded or simulated flight (a
//! flight log from `simulate --out` or a HIL run log from `run --out`), with a time slider.
use crate::views::dashboard::Dashboard;
use crate::views::table::{events_of, Kind, Table};
use serde_json::json;
use std::path::Path;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// FLIGHT.csv (simulate --out) or RUN.csv (run --out).
    pub input: String,
    /// Serve the page on this address (port 0: any free one).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// Print one JSON object (the URL, rows, events) once serving.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let t = Table::read(Path::new(&a.input))?;
    if t.kind == Kind::Residuals {
        anyhow::bail!(
            "{}: a diagnosis' residuals have no flight to show; `sim-host report {} --out-dir DIR` plots them",
            a.input,
            a.input
        );
    }
    let points = t.points()?;
    let events = events_of(&points);
    let meta = json!({
        "mode": "recorded",
        "title": a.input,
        "kind": t.kind.name(),
    });
    let d = Dashboard::start(&a.addr, meta, None)?;
    let (n, n_events) = (points.len(), events.len());
    d.hub.load(points, events);
    if a.json {
        super::print_json(
            &json!({"url": d.url(), "rows": n, "events": n_events, "kind": t.kind.name()}),
        )?;
    } else {
        println!(
            "{} ({}, {n} rows, {n_events} events): open {} (Ctrl-C to stop)",
            a.input,
            t.kind.name(),
            d.url()
        );
    }
    d.serve_forever();
    Ok(())
}
