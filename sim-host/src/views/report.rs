//! The flight report (`sim-host report FILE --out-dir DIR`): PNG and SVG plots of a flight,
//! a HIL run or a diagnosis, and an `index.html` that shows and links them.
use super::plot::{Chart, Line};
use super::table::{events_of, Kind, Table};
use super::{Event, Point};
use std::fmt::Write as _;
use std::path::Path;

/// A chart and its file stem.
pub struct Figure {
    pub name: String,
    pub chart: Chart,
}

fn series(points: &[Point], f: impl Fn(&Point) -> Option<f64>) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter_map(|p| f(p).map(|y| (p.t, y)))
        .collect()
}

fn time_chart(name: &str, title: &str, y_desc: &str, events: &[Event], lines: Vec<Line>) -> Figure {
    let mut chart = Chart::new(title, "time since ignition (s)", y_desc);
    chart.markers = events.iter().map(|e| (e.name.clone(), e.t)).collect();
    chart.lines = lines;
    Figure {
        name: name.to_string(),
        chart,
    }
}

const AXES: [&str; 3] = ["x (nose)", "y (fin A)", "z (belly)"];
const FINS: [&str; 4] = ["A", "B", "C", "D"];

/// The figures of a flight or a HIL run.
pub fn flight_figures(points: &[Point], events: &[Event], hil: bool) -> Vec<Figure> {
    let f = |x: f32| Some(x as f64);
    let mut figs = Vec::new();
    let mut traj = Chart::new(
        "trajectory: height against distance from the pad",
        "horizontal distance from the pad (m)",
        "height above the pad (m)",
    );
    traj.lines.push(Line::new(
        "flight path",
        1,
        points
            .iter()
            .map(|p| ((p.neu[0] as f64).hypot(p.neu[1] as f64), p.neu[2] as f64))
            .collect(),
    ));
    figs.push(Figure {
        name: "trajectory".into(),
        chart: traj,
    });
    let mut ground = Chart::new("ground trace", "east (m)", "north (m)");
    ground.lines.push(Line::new(
        "ground trace",
        0,
        points
            .iter()
            .map(|p| (p.neu[1] as f64, p.neu[0] as f64))
            .collect(),
    ));
    figs.push(Figure {
        name: "ground_trace".into(),
        chart: ground,
    });
    let one = |name: &str, title: &str, unit: &str, g: &dyn Fn(&Point) -> f32| {
        time_chart(
            name,
            title,
            unit,
            events,
            vec![Line::new(title, 1, series(points, |p| f(g(p))))],
        )
    };
    figs.push(one("altitude", "height above the pad", "m", &|p| p.neu[2]));
    figs.push(one("speed", "speed (Earth-relative)", "m/s", &|p| p.speed));
    figs.push(one("mach", "Mach number", "-", &|p| p.mach));
    figs.push(one("qbar", "dynamic pressure", "Pa", &|p| p.qbar));
    figs.push(one("thrust", "thrust", "N", &|p| p.thrust));
    figs.push(one("mass", "mass", "kg", &|p| p.mass));
    figs.push(time_chart(
        "attitude",
        "yaw, pitch, roll against the EG frame (thesis eq. 3.16-3.18)",
        "deg",
        events,
        ["yaw", "pitch", "roll"]
            .iter()
            .enumerate()
            .map(|(i, n)| Line::new(*n, i, series(points, |p| f(p.eg[i]))))
            .collect(),
    ));
    let mut fins: Vec<Line> = FINS
        .iter()
        .enumerate()
        .map(|(i, n)| Line::new(format!("fin {n} flown"), i, series(points, |p| f(p.fin[i]))))
        .collect();
    if hil {
        fins.extend(FINS.iter().enumerate().map(|(i, n)| Line {
            dots: true,
            ..Line::new(
                format!("fin {n} commanded"),
                i,
                series(points, |p| p.cmd.map(|c| c[i] as f64)),
            )
        }));
    }
    figs.push(time_chart(
        "fins",
        if hil {
            "fin deflections: as flown (lines) and the board's commands as received (dots)"
        } else {
            "fin deflections"
        },
        "deg",
        events,
        fins,
    ));
    for (name, title, unit, k) in [
        ("atmosphere_temperature", "air temperature", "K", 0),
        ("atmosphere_pressure", "static pressure", "Pa", 1),
        ("atmosphere_density", "air density", "kg/m^3", 2),
    ] {
        let mut c = Chart::new(
            format!("{title} against altitude"),
            format!("{title} ({unit})"),
            "altitude above MSL (m)",
        );
        c.lines.push(Line::new(
            title,
            2,
            points
                .iter()
                .map(|p| (p.atm[k] as f64, p.alt as f64))
                .collect(),
        ));
        figs.push(Figure {
            name: name.into(),
            chart: c,
        });
    }
    if hil {
        for i in 0..3 {
            figs.push(time_chart(
                &format!("accel_{}", ["x", "y", "z"][i]),
                &format!("accelerometer {}: as sent and truth", AXES[i]),
                "m/s^2",
                events,
                vec![
                    Line::new(
                        "truth (specific force at the IMU)",
                        0,
                        series(points, |p| f(p.acc_t[i])),
                    ),
                    Line {
                        dots: true,
                        ..Line::new("as sent", 1, series(points, |p| p.acc.map(|a| a[i] as f64)))
                    },
                ],
            ));
        }
        for i in 0..3 {
            figs.push(time_chart(
                &format!("gyro_{}", ["x", "y", "z"][i]),
                &format!("gyro {}: as sent and truth", AXES[i]),
                "rad/s",
                events,
                vec![
                    Line::new(
                        "truth (inertial body rate)",
                        0,
                        series(points, |p| f(p.gyr_t[i])),
                    ),
                    Line {
                        dots: true,
                        ..Line::new("as sent", 1, series(points, |p| p.gyr.map(|a| a[i] as f64)))
                    },
                ],
            ));
        }
        figs.push(time_chart(
            "baro",
            "barometer: as sent and truth",
            "Pa",
            events,
            vec![
                Line::new(
                    "truth (static pressure)",
                    0,
                    series(points, |p| f(p.baro_t)),
                ),
                Line {
                    dots: true,
                    ..Line::new("as sent", 1, series(points, |p| p.baro.map(f64::from)))
                },
            ],
        ));
        let late = series(points, |p| p.late_us.map(f64::from));
        if !late.is_empty() {
            figs.push(time_chart(
                "tick_lateness",
                "physics tick lateness at each frame (realtime)",
                "us",
                events,
                vec![Line {
                    dots: true,
                    ..Line::new("lateness", 3, late)
                }],
            ));
        }
    }
    figs
}

/// The figures of a HIL run's link: how many frames behind the command in force answers.
fn link_figures(t: &Table, events: &[Event]) -> Vec<Figure> {
    let (Some(ts), Some(fs), Some(cs)) = (t.col("t_s"), t.col("frame_seq"), t.col("cmd_seq"))
    else {
        return Vec::new();
    };
    let lag: Vec<(f64, f64)> = ts
        .iter()
        .zip(fs.iter().zip(cs))
        .filter(|(_, (_, c))| c.is_finite())
        .map(|(t, (f, c))| (*t, f - c))
        .collect();
    vec![time_chart(
        "command_lag",
        "frames between the frame sent and the one the command in force answers",
        "frames",
        events,
        vec![Line::new("frame_seq - cmd_seq", 4, lag)],
    )]
}

/// The figures of a diagnosis' residuals.csv: per channel, before and after.
pub fn residual_figures(t: &Table) -> Result<Vec<Figure>, String> {
    let chan = t
        .text_col("channel")
        .ok_or("residuals: no `channel` column")?;
    let phase = t.text_col("phase").ok_or("residuals: no `phase` column")?;
    let ts = t.need("t_since_launch_s").map_err(|e| e.to_string())?;
    let before = t.need("residual_before").map_err(|e| e.to_string())?;
    let after = t.need("residual_after").map_err(|e| e.to_string())?;
    let mut names: Vec<&str> = Vec::new();
    for c in chan {
        if !names.contains(&c.as_str()) {
            names.push(c);
        }
    }
    Ok(names
        .iter()
        .map(|name| {
            let rows: Vec<usize> = (0..t.len()).filter(|&i| chan[i] == *name).collect();
            let mut markers = Vec::new();
            for w in rows.windows(2) {
                if phase[w[1]] != phase[w[0]] {
                    markers.push((phase[w[1]].clone(), ts[w[1]]));
                }
            }
            let mut c = Chart::new(
                format!("{name} residual (log - model)"),
                "time since launch (s)",
                *name,
            );
            c.markers = markers;
            c.y_symmetric = true;
            c.lines = vec![
                Line::new(
                    "before: nominal model",
                    0,
                    rows.iter().map(|&i| (ts[i], before[i])).collect(),
                ),
                Line::new(
                    "after: with the selected effects",
                    1,
                    rows.iter().map(|&i| (ts[i], after[i])).collect(),
                ),
            ];
            Figure {
                name: format!("residuals_{name}"),
                chart: c,
            }
        })
        .collect())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// What `report` wrote.
pub struct Written {
    pub kind: Kind,
    pub figures: Vec<String>,
    pub files: Vec<String>,
}

/// Read `input` (a CSV, or a diagnosis' folder with residuals.csv) and write the report.
pub fn write_report(input: &Path, out_dir: &Path) -> Result<Written, String> {
    let file = if input.is_dir() {
        input.join("residuals.csv")
    } else {
        input.to_path_buf()
    };
    let t = Table::read(&file).map_err(|e| e.to_string())?;
    let (figs, events, summary) = match t.kind {
        Kind::Residuals => (residual_figures(&t)?, Vec::new(), Vec::new()),
        Kind::Flight | Kind::Run => {
            let pts = t.points().map_err(|e| e.to_string())?;
            let events = events_of(&pts);
            let mut figs = flight_figures(&pts, &events, t.kind == Kind::Run);
            if t.kind == Kind::Run {
                figs.extend(link_figures(&t, &events));
            }
            let max = |g: &dyn Fn(&Point) -> f32| pts.iter().map(g).fold(f32::MIN, f32::max);
            let summary = vec![
                (
                    "duration",
                    format!("{:.3} s", pts.last().map(|p| p.t).unwrap_or(0.0) - pts[0].t),
                ),
                (
                    "apogee above the pad",
                    format!("{:.1} m", max(&|p| p.neu[2])),
                ),
                ("max speed", format!("{:.1} m/s", max(&|p| p.speed))),
                ("max Mach", format!("{:.3}", max(&|p| p.mach))),
                (
                    "max dynamic pressure",
                    format!("{:.0} Pa", max(&|p| p.qbar)),
                ),
                ("max thrust", format!("{:.1} N", max(&|p| p.thrust))),
            ];
            (figs, events, summary)
        }
    };
    std::fs::create_dir_all(out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    let mut files = Vec::new();
    let mut names = Vec::new();
    for fig in figs.iter().filter(|f| f.chart.has_data()) {
        for (ext, png) in [("png", true), ("svg", false)] {
            let p = out_dir.join(format!("{}.{ext}", fig.name));
            if png {
                fig.chart.write_png(&p)?;
            } else {
                fig.chart.write_svg(&p)?;
            }
            files.push(p.display().to_string());
        }
        names.push(fig.name.clone());
    }
    let mut html = String::new();
    let title = format!("{} report: {}", t.kind.name(), file.display());
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>body{{font-family:sans-serif;margin:1.5em;max-width:1000px}}img{{width:100%;border:1px solid #ccc}}td{{padding:2px 10px}}figure{{margin:1.5em 0}}</style></head><body>\n<h1>{t}</h1>\n<p>{n} rows read from <code>{f}</code>. Click a plot for its SVG.</p>\n",
        t = esc(&title),
        n = t.len(),
        f = esc(&file.display().to_string())
    );
    if !summary.is_empty() {
        html.push_str("<h2>Summary</h2><table>\n");
        for (k, v) in &summary {
            let _ = writeln!(html, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(v));
        }
        html.push_str("</table>\n");
    }
    if !events.is_empty() {
        html.push_str("<h2>Events</h2><table>\n");
        for e in &events {
            let _ = writeln!(
                html,
                "<tr><td>{:.3} s</td><td>{}</td></tr>",
                e.t,
                esc(&e.name)
            );
        }
        html.push_str("</table>\n");
    }
    html.push_str("<h2>Plots</h2>\n<ul>\n");
    for (n, fig) in names.iter().zip(figs.iter().filter(|f| f.chart.has_data())) {
        let _ = writeln!(
            html,
            "<li><a href=\"#{n}\">{}</a></li>",
            esc(&fig.chart.title)
        );
    }
    html.push_str("</ul>\n");
    for n in &names {
        let _ = writeln!(
            html,
            "<figure id=\"{n}\"><a href=\"{n}.svg\"><img src=\"{n}.png\" alt=\"{n}\"></a><figcaption><a href=\"{n}.png\">{n}.png</a> · <a href=\"{n}.svg\">{n}.svg</a></figcaption></figure>"
        );
    }
    html.push_str("</body></html>\n");
    let index = out_dir.join("index.html");
    std::fs::write(&index, html).map_err(|e| format!("{}: {e}", index.display()))?;
    files.push(index.display().to_string());
    Ok(Written {
        kind: t.kind,
        figures: names,
        files,
    })
}
