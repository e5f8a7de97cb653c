//! Reading the project's CSV files for the views: a flight log (`simulate --out`), a HIL run
//! log (`run --out`, the flight's columns prefixed `truth_`) and a diagnosis' residuals
//! (`diagnose --out-dir`, `residuals.csv`). Columns are found by name; `#` lines (a recorded
//! log's metadata) are skipped; errors name the file, the line and the reason.
use super::{EventDetector, Origin, Point};
use crate::gap::log::LogError;
use nalgebra::{Quaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// What a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `simulate --out`: the model's flight log.
    Flight,
    /// `run --out`: sensors as sent, the board's commands, the truth.
    Run,
    /// `diagnose --out-dir`: residuals per channel before and after the selected effects.
    Residuals,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Flight => "flight",
            Kind::Run => "hil-run",
            Kind::Residuals => "diagnosis",
        }
    }
}

/// A CSV by columns: numbers (NaN for an empty field) and the text columns kept as text.
#[derive(Clone, Debug)]
pub struct Table {
    pub file: String,
    pub kind: Kind,
    pub header: Vec<String>,
    index: HashMap<String, usize>,
    /// Numeric columns, one Vec per header column (NaN where empty or text).
    pub cols: Vec<Vec<f64>>,
    /// Text columns (`mode`, `truth_mode`, `channel`, `phase`): column index -> values.
    pub text: HashMap<usize, Vec<String>>,
    /// The file line of each row (from 1), for errors.
    pub lines: Vec<usize>,
}

const TEXT_COLUMNS: [&str; 4] = ["mode", "truth_mode", "channel", "phase"];

fn err(file: &str, line: usize, reason: impl Into<String>) -> LogError {
    LogError {
        file: file.to_string(),
        line,
        reason: reason.into(),
    }
}

impl Table {
    pub fn read(path: &Path) -> Result<Table, LogError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&file, 0, format!("cannot read: {e}")))?;
        Table::parse(&text, &file)
    }

    pub fn parse(text: &str, file: &str) -> Result<Table, LogError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
            .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
        let (hline, h) = lines
            .next()
            .ok_or_else(|| err(file, 1, "empty file: no header"))?;
        let header: Vec<String> = h.split(',').map(|s| s.trim().to_string()).collect();
        let index: HashMap<String, usize> = header
            .iter()
            .enumerate()
            .map(|(i, c)| (c.clone(), i))
            .collect();
        let has = |c: &str| index.contains_key(c);
        let kind = if has("frame_seq") && has("truth_t_s") {
            Kind::Run
        } else if has("x_ecf_m") && has("q0") && has("t_s") {
            Kind::Flight
        } else if has("residual_before") && has("channel") {
            Kind::Residuals
        } else if has("ax_mps2") {
            return Err(err(
                file,
                hline,
                "a recorded sensor log without the model's truth: the views show flights (simulate --out), HIL runs (run --out) and diagnoses (diagnose --out-dir, residuals.csv); diagnose this log first",
            ));
        } else {
            return Err(err(
                file,
                hline,
                "unknown columns: expected a flight log (t_s, x_ecf_m, ...), a HIL run log (frame_seq, truth_t_s, ...) or a diagnosis' residuals.csv (channel, residual_before, ...)",
            ));
        };
        let text_cols: Vec<usize> = TEXT_COLUMNS
            .iter()
            .filter_map(|c| index.get(*c).copied())
            .collect();
        let mut cols = vec![Vec::new(); header.len()];
        let mut texts: HashMap<usize, Vec<String>> =
            text_cols.iter().map(|&i| (i, Vec::new())).collect();
        let mut line_of = Vec::new();
        for (ln, l) in lines {
            let fields: Vec<&str> = l.split(',').collect();
            if fields.len() != header.len() {
                return Err(err(
                    file,
                    ln,
                    format!(
                        "{} fields, the header has {} (a cut or edited row?)",
                        fields.len(),
                        header.len()
                    ),
                ));
            }
            for (i, f) in fields.iter().enumerate() {
                let f = f.trim();
                if let Some(t) = texts.get_mut(&i) {
                    t.push(f.to_string());
                    cols[i].push(f64::NAN);
                    continue;
                }
                let v = if f.is_empty() {
                    f64::NAN
                } else {
                    f.parse::<f64>().map_err(|_| {
                        err(
                            file,
                            ln,
                            format!("column `{}`: `{f}` is not a number", header[i]),
                        )
                    })?
                };
                cols[i].push(v);
            }
            line_of.push(ln);
        }
        if line_of.is_empty() {
            return Err(err(file, hline, "no rows after the header"));
        }
        Ok(Table {
            file: file.to_string(),
            kind,
            header,
            index,
            cols,
            text: texts,
            lines: line_of,
        })
    }

    pub fn len(&self) -> usize {
        self.lines.len()
    }

    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// A numeric column by name.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.index.get(name).map(|&i| self.cols[i].as_slice())
    }

    /// A text column by name.
    pub fn text_col(&self, name: &str) -> Option<&[String]> {
        self.index
            .get(name)
            .and_then(|i| self.text.get(i))
            .map(|v| v.as_slice())
    }

    /// A required numeric column, or an error naming it.
    pub fn need(&self, name: &str) -> Result<&[f64], LogError> {
        self.col(name)
            .ok_or_else(|| err(&self.file, 1, format!("missing column `{name}`")))
    }

    /// The flight's display points: every row of a flight log, or of a run log (its truth,
    /// the sensors as sent, the commands). Residuals have none.
    pub fn points(&self) -> Result<Vec<Point>, LogError> {
        let pre = if self.kind == Kind::Run { "truth_" } else { "" };
        if self.kind == Kind::Residuals {
            return Ok(Vec::new());
        }
        let c = |n: &str| self.need(&format!("{pre}{n}"));
        let (t, x_eci, y_eci, z_eci) = (c("t_s")?, c("x_eci_m")?, c("y_eci_m")?, c("z_eci_m")?);
        let (x_ecf, y_ecf, z_ecf) = (c("x_ecf_m")?, c("y_ecf_m")?, c("z_ecf_m")?);
        let (lat, lon, alt) = (c("lat_deg")?, c("lon_deg")?, c("alt_m")?);
        let speed = c("speed_mps")?;
        let (mach, qbar, thrust, mass) = (c("mach")?, c("qbar_pa")?, c("thrust_n")?, c("mass_kg")?);
        let eg = [c("yaw_eg_deg")?, c("pitch_eg_deg")?, c("roll_eg_deg")?];
        let q = [c("q0")?, c("q1")?, c("q2")?, c("q3")?];
        let fin = [
            c("fin_a_deg")?,
            c("fin_b_deg")?,
            c("fin_c_deg")?,
            c("fin_d_deg")?,
        ];
        let atm = [c("temperature_k")?, c("pressure_pa")?, c("density_kgpm3")?];
        let sf = [
            c("specific_force_x_mps2")?,
            c("specific_force_y_mps2")?,
            c("specific_force_z_mps2")?,
        ];
        let om = [c("p_radps")?, c("q_radps")?, c("r_radps")?];
        let mode = self
            .text_col(&format!("{pre}mode"))
            .ok_or_else(|| err(&self.file, 1, format!("missing column `{pre}mode`")))?;
        let run = |n: &str| {
            if self.kind == Kind::Run {
                self.need(n).map(Some)
            } else {
                Ok(None)
            }
        };
        let t_sent = run("t_s")?;
        let acc = [run("ax_mps2")?, run("ay_mps2")?, run("az_mps2")?];
        let gyr = [run("gx_radps")?, run("gy_radps")?, run("gz_radps")?];
        let mag = [run("mx_ut")?, run("my_ut")?, run("mz_ut")?];
        let baro = run("p_pa")?;
        let cmd = [
            run("cmd_fin_a_deg")?,
            run("cmd_fin_b_deg")?,
            run("cmd_fin_c_deg")?,
            run("cmd_fin_d_deg")?,
        ];
        let flags = run("board_flags")?;
        let late = run("tick_lateness_us")?;
        let origin = Origin::new(Vector3::new(x_ecf[0], y_ecf[0], z_ecf[0]), lat[0], lon[0]);
        let f = |v: f64| v as f32;
        let opt = |v: f64| (!v.is_nan()).then_some(v as f32);
        let v3 = |c: &[Option<&[f64]>; 3], i: usize| -> Option<[f32; 3]> {
            let [a, b, d] = *c;
            Some([opt(a?[i])?, opt(b?[i])?, opt(d?[i])?])
        };
        let mut out = Vec::with_capacity(self.len());
        for i in 0..self.len() {
            let r_eci = Vector3::new(x_eci[i], y_eci[i], z_eci[i]);
            let r_ecf = Vector3::new(x_ecf[i], y_ecf[i], z_ecf[i]);
            if !(r_eci.iter().chain(r_ecf.iter()).all(|x| x.is_finite())) {
                return Err(err(
                    &self.file,
                    self.lines[i],
                    "position columns empty or not finite",
                ));
            }
            let qb = Quaternion::new(q[0][i], q[1][i], q[2][i], q[3][i]);
            let q_ned = super::q_b_to_ned(&qb, &r_eci, &r_ecf, lat[i], lon[i]);
            let mode_i = match mode[i].as_str() {
                "rail" => 0,
                "free" => 1,
                "landed" => 2,
                other => {
                    return Err(err(
                        &self.file,
                        self.lines[i],
                        format!("column `{pre}mode`: `{other}` is not rail, free or landed"),
                    ))
                }
            };
            // The command in force: all four fins, or none (before the board's first).
            let cmd_i = match cmd {
                [Some(a), Some(b), Some(cc), Some(d)] => [a[i], b[i], cc[i], d[i]]
                    .iter()
                    .all(|x| !x.is_nan())
                    .then(|| [f(a[i]), f(b[i]), f(cc[i]), f(d[i])]),
                _ => None,
            };
            out.push(Point {
                t: t_sent.map(|t| t[i]).unwrap_or(t[i]),
                neu: origin.neu_m(&r_ecf).map(f),
                alt: f(alt[i]),
                speed: f(speed[i]),
                mach: f(mach[i]),
                qbar: f(qbar[i]),
                thrust: f(thrust[i]),
                mass: f(mass[i]),
                eg: [f(eg[0][i]), f(eg[1][i]), f(eg[2][i])],
                q_ned: q_ned.map(f),
                fin: [f(fin[0][i]), f(fin[1][i]), f(fin[2][i]), f(fin[3][i])],
                cmd: cmd_i,
                flags: flags.and_then(|c| opt(c[i])).map(|x| x as u8),
                atm: [f(atm[0][i]), f(atm[1][i]), f(atm[2][i])],
                acc: v3(&acc, i),
                gyr: v3(&gyr, i),
                mag: v3(&mag, i),
                baro: baro.and_then(|c| opt(c[i])),
                acc_t: [f(sf[0][i]), f(sf[1][i]), f(sf[2][i])],
                gyr_t: [f(om[0][i]), f(om[1][i]), f(om[2][i])],
                baro_t: f(atm[1][i]),
                late_us: late.and_then(|c| opt(c[i])),
                mode: mode_i,
            });
        }
        Ok(out)
    }
}

/// The events of a recorded flight's points.
pub fn events_of(points: &[Point]) -> Vec<super::Event> {
    let mut d = EventDetector::default();
    points.iter().flat_map(|p| d.push(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_file_line_and_reason() {
        let e = Table::parse("a,b\n1,2\n", "x.csv").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.reason.contains("unknown columns"), "{e}");
        let e = Table::parse("t_s,ax_mps2\n0,1\n", "s.csv").unwrap_err();
        assert!(e.reason.contains("diagnose this log first"), "{e}");
        let e = Table::parse(
            "# k=v\nchannel,t_since_launch_s,phase,residual_before,residual_after\nax,0,pad,1\n",
            "r.csv",
        )
        .unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("r.csv", 3));
        assert!(e.reason.contains("4 fields, the header has 5"), "{e}");
        let e = Table::parse(
            "channel,t_since_launch_s,phase,residual_before,residual_after\nax,zero,pad,1,2\n",
            "r.csv",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("r.csv:2: column `t_since_launch_s`: `zero` is not a number"),
            "{e}"
        );
        let t = Table::parse(
            "channel,t_since_launch_s,phase,residual_before,residual_after\nax,0.5,pad,1,2\n",
            "r.csv",
        )
        .unwrap();
        assert_eq!(t.kind, Kind::Residuals);
        assert_eq!(t.col("residual_after").unwrap(), [2.0]);
        assert_eq!(t.text_col("phase").unwrap(), ["pad"]);
    }

    #[test]
    fn a_flight_log_reads_back_as_the_points_of_its_records() {
        use crate::cli::flightlog::FlightLog;
        use crate::model::sim::{fly, FlyOptions, Until};
        let (flight, _) = crate::cli::simulate::build_flight("elektron-1", None).unwrap();
        let opts = FlyOptions {
            until: Until::Impact,
            output_interval_s: 0.05,
            ..Default::default()
        };
        let mut log = FlightLog::new(Vec::new()).unwrap();
        let mut direct = Vec::new();
        let mut origin = None;
        fly(flight, &opts, &mut |_| Default::default(), &mut |r| {
            log.write(r).unwrap();
            let o = *origin.get_or_insert_with(|| Origin::new(r.r_ecf_m, r.lat_deg, r.lon_deg));
            direct.push(Point::of_record(r, &o));
        });
        let text = String::from_utf8(log.finish().unwrap()).unwrap();
        let t = Table::parse(&text, "flight.csv").unwrap();
        assert_eq!(t.kind, Kind::Flight);
        let read = t.points().unwrap();
        assert_eq!(read.len(), direct.len());
        for (a, b) in read.iter().zip(&direct) {
            assert_eq!(a.t, b.t);
            assert_eq!(a.neu, b.neu);
            assert_eq!(a.eg, b.eg);
            for k in 0..4 {
                assert!((a.q_ned[k] - b.q_ned[k]).abs() < 1e-6, "{a:?} {b:?}");
            }
            assert_eq!((a.mode, a.thrust, a.atm), (b.mode, b.thrust, b.atm));
        }
        let names: Vec<String> = events_of(&read).into_iter().map(|e| e.name).collect();
        assert_eq!(
            names,
            ["liftoff", "rail exit", "burnout", "apogee", "impact"]
        );
    }
}
