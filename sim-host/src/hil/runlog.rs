//! RUN.csv: one row per sensor frame. The sensor values as sent carry the recorded-flight
//! log's column names (`t_s`, `ax_mps2`, ..., `p_pa`; an empty field when that sensor had no
//! fresh sample in the frame) so `diagnose` reads a HIL run directly; then the board's
//! command in force; then the truth, with the flight log's columns prefixed `truth_`.
use super::session::RunRecord;
use crate::cli::flightlog::{push_number, push_record, COLUMNS};
use std::io::Write;

/// Sensor and command columns, before the truth.
pub const SENSOR_COLUMNS: &[&str] = &[
    "t_s",
    "ax_mps2",
    "ay_mps2",
    "az_mps2",
    "gx_radps",
    "gy_radps",
    "gz_radps",
    "mx_ut",
    "my_ut",
    "mz_ut",
    "p_pa",
    "baro_temp_c",
    "frame_seq",
    "cmd_seq",
    "cmd_fin_a_deg",
    "cmd_fin_b_deg",
    "cmd_fin_c_deg",
    "cmd_fin_d_deg",
    "board_flags",
    "tick_lateness_us",
];

/// Writes RUN.csv rows.
pub struct RunLog<W: Write> {
    out: W,
    line: String,
    pub rows: u64,
    /// A `fault_mask` column after `tick_lateness_us` (a run with `--faults`).
    faults: bool,
}

fn push_opt(line: &mut String, v: Option<f64>) {
    if let Some(x) = v {
        push_number(line, x);
    }
    line.push(',');
}

impl<W: Write> RunLog<W> {
    pub fn new(out: W) -> std::io::Result<Self> {
        Self::with_fault_column(out, false)
    }

    /// With `faults`, a `fault_mask` column (bit i set while scripted fault i is active)
    /// follows `tick_lateness_us`; without, the columns are exactly [`SENSOR_COLUMNS`].
    pub fn with_fault_column(mut out: W, faults: bool) -> std::io::Result<Self> {
        let truth: Vec<String> = COLUMNS.iter().map(|c| format!("truth_{c}")).collect();
        let extra = if faults { ",fault_mask" } else { "" };
        writeln!(
            out,
            "{}{extra},{}",
            SENSOR_COLUMNS.join(","),
            truth.join(",")
        )?;
        Ok(RunLog {
            out,
            line: String::with_capacity(4096),
            rows: 0,
            faults,
        })
    }

    pub fn write(&mut self, r: &RunRecord) -> std::io::Result<()> {
        let l = &mut self.line;
        l.clear();
        let s = &r.sample;
        push_number(l, s.t_s);
        l.push(',');
        for i in 0..3 {
            push_opt(l, s.accel_mps2.map(|a| a[i]));
        }
        for i in 0..3 {
            push_opt(l, s.gyro_radps.map(|a| a[i]));
        }
        for i in 0..3 {
            push_opt(l, s.mag_ut.map(|a| a[i]));
        }
        push_opt(l, s.pressure_pa);
        push_opt(l, s.temperature_c);
        l.push_str(&format!("{},", r.seq));
        match &r.cmd {
            Some(c) => {
                l.push_str(&format!("{},", c.seq));
                for f in c.fin_rad {
                    l.push_str(&format!("{},", (f as f64).to_degrees()));
                }
                l.push_str(&format!("{},", c.flags));
            }
            None => l.push_str(",,,,,,"),
        }
        push_number(l, r.lateness_us);
        l.push(',');
        if self.faults {
            l.push_str(&format!("{},", r.faults_active));
        }
        push_record(l, &r.truth);
        writeln!(self.out, "{l}")?;
        self.rows += 1;
        Ok(())
    }

    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}
