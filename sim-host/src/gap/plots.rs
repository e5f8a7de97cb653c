//! Residual plots of a diagnosis (`diagnose --out-dir DIR`): per channel, the residual
//! against time since launch before and after the selected effects, the phase boundaries
//! marked (SVG, plotters), and the same numbers as CSV for a spreadsheet.
use super::log::Channel;
use super::residuals::Phases;
use crate::views::plot::{Chart, Line};
use std::fmt::Write as _;
use std::path::Path;

/// One channel's residuals: (time since launch s, phase name, before, after).
pub struct ChannelSeries {
    pub channel: Channel,
    pub rows: Vec<(f64, &'static str, f64, f64)>,
}

/// Write `residuals.csv` and one `residuals_<channel>.svg` per channel into `dir`. Returns the
/// files written.
pub fn write_residual_plots(
    dir: &Path,
    series: &[ChannelSeries],
    phases: &Phases,
    selected: &[String],
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files = Vec::new();
    let mut csv = String::from("channel,t_since_launch_s,phase,residual_before,residual_after\n");
    for s in series {
        for (t, p, b, a) in &s.rows {
            let _ = writeln!(csv, "{},{t},{p},{b},{a}", s.channel.name());
        }
    }
    let csv_path = dir.join("residuals.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    files.push(csv_path.display().to_string());
    let after_label = if selected.is_empty() {
        "after (nothing added)".to_string()
    } else {
        format!("after: {}", selected.join(" + "))
    };
    // The text of the SVG is laid out with the charts' font (crate::plotting).
    crate::plotting::ensure_font()?;
    for s in series.iter().filter(|s| !s.rows.is_empty()) {
        let path = dir.join(format!("residuals_{}.svg", s.channel.name()));
        plot_one(&path, s, phases, &after_label)?;
        files.push(path.display().to_string());
    }
    Ok(files)
}

fn plot_one(
    path: &Path,
    s: &ChannelSeries,
    phases: &Phases,
    after_label: &str,
) -> Result<(), String> {
    let chart = Chart {
        markers: [
            ("rail exit", phases.rail_exit_s),
            ("water out", phases.water_out_s),
            ("thrust end", phases.air_pulse_end_s),
            ("apogee", phases.apogee_s),
        ]
        .into_iter()
        .map(|(n, t)| (n.to_string(), t))
        .collect(),
        y_symmetric: true,
        ..Chart::new(
            format!("{} residual (log - model)", s.channel.name()),
            "time since launch (s)",
            s.channel.name(),
        )
    }
    .line(Line::new(
        "before: nominal model",
        0,
        s.rows.iter().map(|r| (r.0, r.2)).collect(),
    ))
    .line(Line::new(
        after_label,
        1,
        s.rows.iter().map(|r| (r.0, r.3)).collect(),
    ));
    chart.write_svg(path)
}
