//! Residual plots of a diagnosis (`diagnose --out-dir DIR`): per channel, the residual
//! against time since launch before and after the selected effects, the phase boundaries
//! marked (SVG, plotters), and the same numbers as CSV for a spreadsheet.
use super::log::Channel;
use super::residuals::Phases;
use plotters::prelude::*;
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
        plot_one(&path, s, phases, &after_label).map_err(|e| format!("{}: {e}", path.display()))?;
        files.push(path.display().to_string());
    }
    Ok(files)
}

fn plot_one(
    path: &Path,
    s: &ChannelSeries,
    phases: &Phases,
    after_label: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let (t0, t1) = s
        .rows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.0), b.max(r.0))
        });
    let ymax = s
        .rows
        .iter()
        .map(|r| r.2.abs().max(r.3.abs()))
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.1;
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{} residual (log - model)", s.channel.name()),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-3), -ymax..ymax)?;
    chart
        .configure_mesh()
        .x_desc("time since launch (s)")
        .y_desc(s.channel.name())
        .draw()?;
    for (name, t) in [
        ("rail exit", phases.rail_exit_s),
        ("water out", phases.water_out_s),
        ("thrust end", phases.air_pulse_end_s),
        ("apogee", phases.apogee_s),
    ] {
        if t > t0 && t < t1 {
            chart.draw_series(LineSeries::new(
                [(t, -ymax), (t, ymax)],
                BLACK.mix(0.3).stroke_width(1),
            ))?;
            chart.draw_series(std::iter::once(Text::new(
                name,
                (t, ymax * 0.92),
                ("sans-serif", 11),
            )))?;
        }
    }
    chart
        .draw_series(LineSeries::new(
            s.rows.iter().map(|r| (r.0, r.2)),
            RED.mix(0.8),
        ))?
        .label("before: nominal model")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    chart
        .draw_series(LineSeries::new(
            s.rows.iter().map(|r| (r.0, r.3)),
            BLUE.mix(0.8),
        ))?
        .label(after_label.to_string())
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
