//! Recorded flight logs (`docs/flight-log.md`): leading `# key=value` metadata, a header, then
//! rows of `t_s` and the sensor columns, an empty field for a missing sample. The project's own
//! HIL run logs (`sim-host run --out RUN.csv`) read as they are: their extra columns are ignored.
//!
//! The format holds numbers only (no quoting), so the reader splits lines itself: that keeps
//! the exact line of every error, lets the `#` metadata lines be parsed rather than skipped,
//! and makes a file cut at any byte either parse its complete rows or name the cut line.
use crate::cli::flightlog::push_number;
use std::fmt;
use std::path::Path;

/// A bad log: `FILE:LINE: reason` (lines from 1).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogError {
    pub file: String,
    pub line: usize,
    pub reason: String,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.reason)
    }
}

impl std::error::Error for LogError {}

/// A sensor stream: its channels share sample times; streams have their own rates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stream {
    Accel,
    Gyro,
    Mag,
    Baro,
}

impl Stream {
    pub const ALL: [Stream; 4] = [Stream::Accel, Stream::Gyro, Stream::Mag, Stream::Baro];

    pub fn name(self) -> &'static str {
        match self {
            Stream::Accel => "accel",
            Stream::Gyro => "gyro",
            Stream::Mag => "mag",
            Stream::Baro => "baro",
        }
    }

    pub fn channels(self) -> &'static [Channel] {
        match self {
            Stream::Accel => &[Channel::Ax, Channel::Ay, Channel::Az],
            Stream::Gyro => &[Channel::Gx, Channel::Gy, Channel::Gz],
            Stream::Mag => &[Channel::Mx, Channel::My, Channel::Mz],
            Stream::Baro => &[Channel::P],
        }
    }

    /// The metadata key giving the sensor's full-scale range (see [`Metadata`]).
    pub fn range_key(self) -> &'static str {
        match self {
            Stream::Accel => "accel_range_mps2",
            Stream::Gyro => "gyro_range_radps",
            Stream::Mag => "mag_range_ut",
            Stream::Baro => "baro_range_pa",
        }
    }
}

impl fmt::Display for Stream {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for Stream {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A log channel, named as its column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    Ax,
    Ay,
    Az,
    Gx,
    Gy,
    Gz,
    Mx,
    My,
    Mz,
    P,
}

impl Channel {
    pub const ALL: [Channel; 10] = [
        Channel::Ax,
        Channel::Ay,
        Channel::Az,
        Channel::Gx,
        Channel::Gy,
        Channel::Gz,
        Channel::Mx,
        Channel::My,
        Channel::Mz,
        Channel::P,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Channel::Ax => "ax_mps2",
            Channel::Ay => "ay_mps2",
            Channel::Az => "az_mps2",
            Channel::Gx => "gx_radps",
            Channel::Gy => "gy_radps",
            Channel::Gz => "gz_radps",
            Channel::Mx => "mx_ut",
            Channel::My => "my_ut",
            Channel::Mz => "mz_ut",
            Channel::P => "p_pa",
        }
    }

    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name() == name)
    }

    pub fn stream(self) -> Stream {
        match self {
            Channel::Ax | Channel::Ay | Channel::Az => Stream::Accel,
            Channel::Gx | Channel::Gy | Channel::Gz => Stream::Gyro,
            Channel::Mx | Channel::My | Channel::Mz => Stream::Mag,
            Channel::P => Stream::Baro,
        }
    }

    /// Index of the channel within its stream.
    pub fn index_in_stream(self) -> usize {
        self.stream()
            .channels()
            .iter()
            .position(|c| *c == self)
            .unwrap_or(0)
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for Channel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// The leading `# key=value` lines. Every key is optional; unknown keys are kept (in order,
/// for writing back) and otherwise ignored.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metadata {
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub alt_m: Option<f64>,
    /// `YYYY-MM-DD`.
    pub date: Option<String>,
    pub rail_azimuth_deg: Option<f64>,
    pub rail_elevation_deg: Option<f64>,
    /// Full-scale ranges: a sample with `|v| >= range (1 - 1e-3)` is clipped.
    pub accel_range_mps2: Option<f64>,
    pub gyro_range_radps: Option<f64>,
    pub mag_range_ut: Option<f64>,
    /// The barometer's output range `[min, max]`, written `baro_range_pa=MIN:MAX`.
    pub baro_range_pa: Option<[f64; 2]>,
    pub extra: Vec<(String, String)>,
}

/// Relative tolerance of a metadata range: the extreme code of an ADC sits below the nominal
/// range by up to one resolution step (well under 0.1 % of full scale for 10-bit and finer).
pub const RANGE_REL_TOL: f64 = 1e-3;

/// The extreme-magnitude rule (no range given): a channel's samples at its largest magnitude
/// are clipped when that exact value repeats in a run of at least this many consecutive
/// samples, and it lies at least [`CLIP_MIN_OUTLIER_SIGMA`] robust standard deviations from
/// the channel's median (so a quantised quiet channel, whose extreme code repeats naturally,
/// is not flagged).
pub const CLIP_MIN_RUN: usize = 3;
pub const CLIP_MIN_OUTLIER_SIGMA: f64 = 8.0;

/// How a stream's clipped samples were found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClipRule {
    /// A `*_range_*` metadata key.
    Range,
    /// The repeated extreme magnitude (see [`CLIP_MIN_RUN`]).
    RepeatedExtreme,
}

/// One stream's samples, in the logger's clock.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub stream: Stream,
    /// Sample times (log clock, s), non-decreasing.
    pub t_s: Vec<f64>,
    /// The row (index into [`FlightLog::rows_t_s`]) of each sample.
    pub row: Vec<usize>,
    /// One vector per channel of [`Stream::channels`], parallel to `t_s`.
    pub values: Vec<Vec<f64>>,
    /// Per channel and sample: at the sensor's range limit (fits exclude these).
    pub clipped: Vec<Vec<bool>>,
    pub clip_rule: ClipRule,
}

impl Series {
    fn empty(stream: Stream) -> Series {
        let n = stream.channels().len();
        Series {
            stream,
            t_s: Vec::new(),
            row: Vec::new(),
            values: vec![Vec::new(); n],
            clipped: vec![Vec::new(); n],
            clip_rule: ClipRule::RepeatedExtreme,
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The values of `channel` (None when it is not of this stream).
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        (channel.stream() == self.stream).then(|| self.values[channel.index_in_stream()].as_slice())
    }

    pub fn channel_clipped(&self, channel: Channel) -> Option<&[bool]> {
        (channel.stream() == self.stream)
            .then(|| self.clipped[channel.index_in_stream()].as_slice())
    }

    /// Any channel of sample `i` clipped.
    pub fn sample_clipped(&self, i: usize) -> bool {
        self.clipped.iter().any(|c| c[i])
    }
}

/// A recorded flight.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightLog {
    /// The name errors are reported against.
    pub file: String,
    pub meta: Metadata,
    /// The time of every data row (log clock, s), and its line in the file (0 when built in
    /// memory).
    pub rows_t_s: Vec<f64>,
    pub rows_line: Vec<usize>,
    /// The accelerometer (always present, possibly without samples), then the optional
    /// streams whose columns the log has, in [`Stream::ALL`] order.
    pub streams: Vec<Series>,
    /// A `sim-host run --out` RUN.csv: its header carries the ground truth (`truth_t_s`),
    /// and its sensor values are the ones sent (no logger anti-alias filter).
    pub hil_run: bool,
}

fn err(file: &str, line: usize, reason: impl Into<String>) -> LogError {
    LogError {
        file: file.to_string(),
        line,
        reason: reason.into(),
    }
}

fn parse_meta_number(file: &str, line: usize, key: &str, v: &str) -> Result<f64, LogError> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(err(
            file,
            line,
            format!("metadata {key}: not finite: {v:?}"),
        )),
        Err(_) => Err(err(
            file,
            line,
            format!("metadata {key}: not a number: {v:?}"),
        )),
    }
}

fn valid_date(d: &str) -> bool {
    let b = d.as_bytes();
    if b.len() != 10 || b[4] != b'-' || b[7] != b'-' {
        return false;
    }
    let digits = |s: &str| s.bytes().all(|c| c.is_ascii_digit());
    if !(digits(&d[0..4]) && digits(&d[5..7]) && digits(&d[8..10])) {
        return false;
    }
    let (y, m, day): (u32, u32, u32) = (
        d[0..4].parse().unwrap_or(0),
        d[5..7].parse().unwrap_or(0),
        d[8..10].parse().unwrap_or(0),
    );
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return false,
    };
    (1..=days).contains(&day)
}

impl Metadata {
    fn set(&mut self, file: &str, line: usize, key: &str, v: &str) -> Result<(), LogError> {
        let num = |v: &str| parse_meta_number(file, line, key, v);
        let positive = |v: &str| {
            let x = num(v)?;
            if x > 0.0 {
                Ok(x)
            } else {
                Err(err(
                    file,
                    line,
                    format!("metadata {key}: must be > 0, got {v}"),
                ))
            }
        };
        match key {
            "lat_deg" => {
                let x = num(v)?;
                if !(-90.0..=90.0).contains(&x) {
                    return Err(err(
                        file,
                        line,
                        format!("metadata lat_deg: {x} outside [-90, 90]"),
                    ));
                }
                self.lat_deg = Some(x);
            }
            "lon_deg" => {
                let x = num(v)?;
                if !(-180.0..=360.0).contains(&x) {
                    return Err(err(
                        file,
                        line,
                        format!("metadata lon_deg: {x} outside [-180, 360]"),
                    ));
                }
                self.lon_deg = Some(x);
            }
            "alt_m" => self.alt_m = Some(num(v)?),
            "date" => {
                if !valid_date(v) {
                    return Err(err(
                        file,
                        line,
                        format!("metadata date: {v:?} is not a YYYY-MM-DD date"),
                    ));
                }
                self.date = Some(v.to_string());
            }
            "rail_azimuth_deg" => self.rail_azimuth_deg = Some(num(v)?),
            "rail_elevation_deg" => {
                let x = num(v)?;
                if !(0.0..=90.0).contains(&x) {
                    return Err(err(
                        file,
                        line,
                        format!("metadata rail_elevation_deg: {x} outside [0, 90]"),
                    ));
                }
                self.rail_elevation_deg = Some(x);
            }
            "accel_range_mps2" => self.accel_range_mps2 = Some(positive(v)?),
            "gyro_range_radps" => self.gyro_range_radps = Some(positive(v)?),
            "mag_range_ut" => self.mag_range_ut = Some(positive(v)?),
            "baro_range_pa" => {
                let (a, b) = v.split_once(':').ok_or_else(|| {
                    err(
                        file,
                        line,
                        format!("metadata baro_range_pa: expected MIN:MAX, got {v:?}"),
                    )
                })?;
                let (lo, hi) = (num(a.trim())?, num(b.trim())?);
                if lo >= hi {
                    return Err(err(
                        file,
                        line,
                        format!("metadata baro_range_pa: MIN {lo} not below MAX {hi}"),
                    ));
                }
                self.baro_range_pa = Some([lo, hi]);
            }
            _ => self.extra.push((key.to_string(), v.to_string())),
        }
        Ok(())
    }

    /// The `key=value` pairs in writing order (known keys first, then the unknown ones).
    pub fn pairs(&self) -> Vec<(String, String)> {
        let text = |x: f64| {
            let mut s = String::new();
            push_number(&mut s, x);
            s
        };
        let numbers = |keys: &[(&str, Option<f64>)]| -> Vec<(String, String)> {
            keys.iter()
                .filter_map(|(k, v)| v.map(|x| (k.to_string(), text(x))))
                .collect()
        };
        let mut out = numbers(&[
            ("lat_deg", self.lat_deg),
            ("lon_deg", self.lon_deg),
            ("alt_m", self.alt_m),
        ]);
        if let Some(d) = &self.date {
            out.push(("date".to_string(), d.clone()));
        }
        out.extend(numbers(&[
            ("rail_azimuth_deg", self.rail_azimuth_deg),
            ("rail_elevation_deg", self.rail_elevation_deg),
            (Stream::Accel.range_key(), self.accel_range_mps2),
            (Stream::Gyro.range_key(), self.gyro_range_radps),
            (Stream::Mag.range_key(), self.mag_range_ut),
        ]));
        if let Some([lo, hi]) = self.baro_range_pa {
            out.push((
                Stream::Baro.range_key().to_string(),
                format!("{}:{}", text(lo), text(hi)),
            ));
        }
        out.extend(self.extra.iter().cloned());
        out
    }

    fn range(&self, stream: Stream) -> Option<[f64; 2]> {
        match stream {
            Stream::Accel => self.accel_range_mps2.map(|r| [-r, r]),
            Stream::Gyro => self.gyro_range_radps.map(|r| [-r, r]),
            Stream::Mag => self.mag_range_ut.map(|r| [-r, r]),
            Stream::Baro => self.baro_range_pa,
        }
    }
}

/// Median of a slice (NaN-free), by sorting a copy. Empty gives None.
pub(crate) fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// Median and the MAD scaled to a Gaussian standard deviation (1.4826 MAD).
pub(crate) fn median_mad_sigma(v: &[f64]) -> Option<(f64, f64)> {
    let m = median(v)?;
    let dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    Some((m, 1.4826 * median(&dev)?))
}

/// Flag the samples at the range limit of one channel.
fn flag_clipped(values: &[f64], range: Option<[f64; 2]>) -> Vec<bool> {
    if let Some([lo, hi]) = range {
        let tol = RANGE_REL_TOL * (hi - lo) * 0.5;
        return values
            .iter()
            .map(|&v| v >= hi - tol || v <= lo + tol)
            .collect();
    }
    let mut out = vec![false; values.len()];
    let Some((med, sigma)) = median_mad_sigma(values) else {
        return out;
    };
    let m = values.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    for extreme in [m, -m] {
        if sigma <= 0.0 || (extreme - med).abs() < CLIP_MIN_OUTLIER_SIGMA * sigma {
            continue;
        }
        let longest = values
            .split(|v| *v != extreme)
            .map(<[f64]>::len)
            .max()
            .unwrap_or(0);
        if longest >= CLIP_MIN_RUN {
            for (o, v) in out.iter_mut().zip(values) {
                *o |= *v == extreme;
            }
        }
    }
    out
}

fn finish_series(s: &mut Series, meta: &Metadata) {
    let range = meta.range(s.stream);
    s.clip_rule = if range.is_some() {
        ClipRule::Range
    } else {
        ClipRule::RepeatedExtreme
    };
    s.clipped = s.values.iter().map(|v| flag_clipped(v, range)).collect();
}

/// Split a line into fields (no quoting in this format), trimming blanks around each.
fn fields(line: &str) -> Vec<&str> {
    line.split(',').map(str::trim).collect()
}

impl FlightLog {
    /// Parse a log's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<FlightLog, LogError> {
        let mut meta = Metadata::default();
        let mut header: Option<(usize, Vec<&str>)> = None;
        let mut lines = text
            .split('\n')
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let mut seen_keys: Vec<String> = Vec::new();
        let mut last_line = 1;
        // Metadata and the header.
        for (n, l) in lines.by_ref() {
            last_line = n;
            let t = l.trim();
            if t.is_empty() {
                continue;
            }
            if let Some(rest) = t.strip_prefix('#') {
                let (k, v) = rest.split_once('=').ok_or_else(|| {
                    err(
                        file,
                        n,
                        format!("malformed metadata line {t:?}: expected # key=value"),
                    )
                })?;
                let (k, v) = (k.trim(), v.trim());
                if k.is_empty() || !k.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_') {
                    return Err(err(
                        file,
                        n,
                        format!("malformed metadata key {k:?}: letters, digits and _ only"),
                    ));
                }
                if seen_keys.iter().any(|s| s == k) {
                    return Err(err(file, n, format!("duplicate metadata key {k}")));
                }
                seen_keys.push(k.to_string());
                meta.set(file, n, k, v)?;
                continue;
            }
            header = Some((n, fields(t)));
            break;
        }
        let Some((header_line, names)) = header else {
            return Err(err(
                file,
                last_line,
                "no header: the log has no column names (and no rows)",
            ));
        };
        if names.iter().all(|f| f.parse::<f64>().is_ok()) {
            return Err(err(
                file,
                header_line,
                "no header: the first line is numbers, expected column names starting with t_s",
            ));
        }
        for (i, a) in names.iter().enumerate() {
            if a.is_empty() {
                return Err(err(
                    file,
                    header_line,
                    format!("header: column {} has no name", i + 1),
                ));
            }
            if names[..i].contains(a) {
                return Err(err(
                    file,
                    header_line,
                    format!("header: duplicate column {a}"),
                ));
            }
        }
        let col = |name: &str| names.iter().position(|c| *c == name);
        let t_col =
            col("t_s").ok_or_else(|| err(file, header_line, "header: missing t_s column"))?;
        // Per stream present: the column of each of its channels.
        let mut layout: Vec<(Stream, Vec<usize>)> = Vec::new();
        for stream in Stream::ALL {
            let cols: Vec<Option<usize>> =
                stream.channels().iter().map(|c| col(c.name())).collect();
            let present = cols.iter().filter(|c| c.is_some()).count();
            if present == 0 && stream != Stream::Accel {
                continue;
            }
            if present < cols.len() {
                let missing: Vec<&str> = stream
                    .channels()
                    .iter()
                    .zip(&cols)
                    .filter(|(_, c)| c.is_none())
                    .map(|(ch, _)| ch.name())
                    .collect();
                return Err(err(
                    file,
                    header_line,
                    format!(
                        "header: missing {} column{} {}",
                        stream,
                        if missing.len() > 1 { "s" } else { "" },
                        missing.join(", ")
                    ),
                ));
            }
            layout.push((stream, cols.into_iter().flatten().collect()));
        }
        let mut streams: Vec<Series> = layout.iter().map(|(s, _)| Series::empty(*s)).collect();
        let mut rows_t_s = Vec::new();
        let mut rows_line = Vec::new();
        let mut vals: Vec<f64> = Vec::with_capacity(3);
        for (n, l) in lines {
            let t = l.trim();
            if t.is_empty() {
                continue;
            }
            if t.starts_with('#') {
                return Err(err(
                    file,
                    n,
                    "metadata line after the header (# lines go before it)",
                ));
            }
            let f = fields(t);
            if f.len() != names.len() {
                return Err(err(
                    file,
                    n,
                    format!("{} fields, the header has {}", f.len(), names.len()),
                ));
            }
            let number = |i: usize| -> Result<Option<f64>, LogError> {
                let s = f[i];
                if s.is_empty() {
                    return Ok(None);
                }
                match s.parse::<f64>() {
                    Ok(x) if x.is_finite() => Ok(Some(x)),
                    Ok(_) => Err(err(file, n, format!("{}: not finite: {s:?}", names[i]))),
                    Err(_) => Err(err(file, n, format!("{}: not a number: {s:?}", names[i]))),
                }
            };
            let t_s = number(t_col)?.ok_or_else(|| err(file, n, "t_s is empty"))?;
            if let Some(&prev) = rows_t_s.last() {
                if t_s < prev {
                    return Err(err(
                        file,
                        n,
                        format!("time goes backwards: t_s {t_s} after {prev}"),
                    ));
                }
            }
            let row = rows_t_s.len();
            for ((stream, cols), series) in layout.iter().zip(streams.iter_mut()) {
                vals.clear();
                for &c in cols {
                    if let Some(x) = number(c)? {
                        vals.push(x);
                    }
                }
                if vals.is_empty() {
                    continue;
                }
                if vals.len() < cols.len() {
                    return Err(err(
                        file,
                        n,
                        format!(
                            "{stream} sample partly filled: {} of its {} fields empty",
                            cols.len() - vals.len(),
                            cols.len()
                        ),
                    ));
                }
                series.t_s.push(t_s);
                series.row.push(row);
                for (v, x) in series.values.iter_mut().zip(&vals) {
                    v.push(*x);
                }
            }
            rows_t_s.push(t_s);
            rows_line.push(n);
        }
        if rows_t_s.is_empty() {
            return Err(err(file, header_line, "empty log: a header but no rows"));
        }
        for s in &mut streams {
            finish_series(s, &meta);
        }
        Ok(FlightLog {
            file: file.to_string(),
            meta,
            rows_t_s,
            rows_line,
            streams,
            hil_run: col("truth_t_s").is_some(),
        })
    }

    /// Read and parse a log file.
    pub fn read(path: &Path) -> Result<FlightLog, LogError> {
        let name = path.display().to_string();
        let text = std::fs::read(path).map_err(|e| err(&name, 0, format!("cannot read: {e}")))?;
        let text = String::from_utf8(text).map_err(|e| {
            let line = 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            err(&name, line, "not UTF-8 text")
        })?;
        FlightLog::parse(&text, &name)
    }

    /// Build a log in memory from its streams (e.g. a generator's): the rows are the union
    /// of the sample times, equal times sharing a row; the clipped flags are recomputed from
    /// `meta` as [`parse`](Self::parse) would. An accelerometer series is added (empty) if
    /// missing. Errors name line 0 (no file).
    pub fn from_streams(
        file: &str,
        meta: Metadata,
        mut streams: Vec<Series>,
    ) -> Result<FlightLog, LogError> {
        if !streams.iter().any(|s| s.stream == Stream::Accel) {
            streams.push(Series::empty(Stream::Accel));
        }
        streams.sort_by_key(|s| s.stream);
        for (i, s) in streams.iter().enumerate() {
            if i > 0 && streams[i - 1].stream == s.stream {
                return Err(err(file, 0, format!("stream {} given twice", s.stream)));
            }
            if s.values.len() != s.stream.channels().len()
                || s.values.iter().any(|v| v.len() != s.t_s.len())
            {
                return Err(err(
                    file,
                    0,
                    format!("stream {}: values not parallel to t_s", s.stream),
                ));
            }
            if s.t_s.windows(2).any(|w| w[1] < w[0]) {
                return Err(err(
                    file,
                    0,
                    format!("stream {}: time goes backwards", s.stream),
                ));
            }
            if s.t_s
                .iter()
                .chain(s.values.iter().flatten())
                .any(|x| !x.is_finite())
            {
                return Err(err(
                    file,
                    0,
                    format!("stream {}: a value is not finite", s.stream),
                ));
            }
        }
        let mut rows_t_s: Vec<f64> = streams.iter().flat_map(|s| s.t_s.iter().copied()).collect();
        rows_t_s.sort_by(f64::total_cmp);
        rows_t_s.dedup();
        if rows_t_s.is_empty() {
            return Err(err(file, 0, "empty log: no samples"));
        }
        for s in &mut streams {
            s.row = s
                .t_s
                .iter()
                .map(|t| rows_t_s.partition_point(|r| r < t))
                .collect();
            finish_series(s, &meta);
        }
        Ok(FlightLog {
            file: file.to_string(),
            meta,
            rows_line: vec![0; rows_t_s.len()],
            rows_t_s,
            streams,
            hil_run: false,
        })
    }

    /// A stream's series (None when the log has no columns for it).
    pub fn stream(&self, stream: Stream) -> Option<&Series> {
        self.streams.iter().find(|s| s.stream == stream)
    }

    /// The accelerometer's series (always present, maybe without samples).
    pub fn accel(&self) -> &Series {
        &self.streams[0]
    }

    /// The log's text: metadata, the header of the streams present, one line per row; numbers
    /// in their shortest exact form, so parsing the text gives this log back bit for bit
    /// (columns other than the sensors' are not kept).
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for (k, v) in self.meta.pairs() {
            out.push_str(&format!("# {k}={v}\n"));
        }
        let mut header = vec!["t_s"];
        for s in &self.streams {
            header.extend(s.stream.channels().iter().map(|c| c.name()));
        }
        out.push_str(&header.join(","));
        out.push('\n');
        let mut next: Vec<usize> = vec![0; self.streams.len()];
        let mut line = String::with_capacity(256);
        for (row, t) in self.rows_t_s.iter().enumerate() {
            line.clear();
            push_number(&mut line, *t);
            for (s, k) in self.streams.iter().zip(next.iter_mut()) {
                let here = *k < s.len() && s.row[*k] == row;
                for v in &s.values {
                    line.push(',');
                    if here {
                        push_number(&mut line, v[*k]);
                    }
                }
                if here {
                    *k += 1;
                }
            }
            out.push_str(&line);
            out.push('\n');
        }
        out
    }

    /// Write the log to `path` ([`to_text`](Self::to_text)).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_text())
    }

    /// The file line of a row (0 for in-memory logs).
    pub fn line_of_row(&self, row: usize) -> usize {
        self.rows_line.get(row).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = "\
# lat_deg=48.0
# lon_deg=11.5
# alt_m=520
# date=2011-07-14
# rail_azimuth_deg=90
# rail_elevation_deg=85
# logger=homemade v2
t_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps,p_pa,note
10.000,9.81,0.01,-0.02,0.001,0,0,95000.5,x
10.002,9.80,0.00,-0.01,,,,,
10.004,9.82,0.02,-0.02,0.002,0,0,,
10.006,,,,0.001,0.001,0,95000.1,late
";

    fn bad(text: &str) -> LogError {
        FlightLog::parse(text, "f.csv").expect_err("should fail")
    }

    #[test]
    fn parses_metadata_streams_and_missing_samples() {
        let log = FlightLog::parse(EXAMPLE, "ex.csv").unwrap();
        assert_eq!(log.meta.lat_deg, Some(48.0));
        assert_eq!(log.meta.lon_deg, Some(11.5));
        assert_eq!(log.meta.alt_m, Some(520.0));
        assert_eq!(log.meta.date.as_deref(), Some("2011-07-14"));
        assert_eq!(log.meta.rail_azimuth_deg, Some(90.0));
        assert_eq!(log.meta.rail_elevation_deg, Some(85.0));
        assert_eq!(
            log.meta.extra,
            vec![("logger".to_string(), "homemade v2".to_string())]
        );
        assert_eq!(log.rows_t_s, vec![10.0, 10.002, 10.004, 10.006]);
        assert_eq!(log.rows_line, vec![9, 10, 11, 12]);
        let a = log.accel();
        assert_eq!(a.t_s, vec![10.0, 10.002, 10.004]);
        assert_eq!(a.channel(Channel::Ax).unwrap(), &[9.81, 9.80, 9.82]);
        assert_eq!(a.channel(Channel::Az).unwrap(), &[-0.02, -0.01, -0.02]);
        let g = log.stream(Stream::Gyro).unwrap();
        assert_eq!(g.t_s, vec![10.0, 10.004, 10.006]);
        assert_eq!(g.row, vec![0, 2, 3]);
        let b = log.stream(Stream::Baro).unwrap();
        assert_eq!(b.t_s, vec![10.0, 10.006]);
        assert_eq!(b.channel(Channel::P).unwrap(), &[95000.5, 95000.1]);
        assert!(log.stream(Stream::Mag).is_none());
        assert!(a.channel(Channel::P).is_none());
        assert!(log
            .streams
            .iter()
            .all(|s| s.clipped.iter().flatten().all(|c| !c)));
    }

    #[test]
    fn the_documented_example_parses() {
        let doc = include_str!("../../../docs/flight-log.md");
        let block = doc.split("```").nth(1).unwrap().trim_start_matches('\n');
        let log = FlightLog::parse(block, "docs/flight-log.md").unwrap();
        assert_eq!(log.meta.accel_range_mps2, Some(156.9));
        assert_eq!(log.meta.extra.len(), 1);
        assert_eq!(log.rows_t_s.len(), 7);
        let n = |s: Stream| log.stream(s).unwrap().len();
        assert_eq!(
            (
                n(Stream::Accel),
                n(Stream::Gyro),
                n(Stream::Mag),
                n(Stream::Baro)
            ),
            (6, 7, 3, 2)
        );
    }

    #[test]
    fn round_trip_is_exact() {
        let log = FlightLog::parse(EXAMPLE, "ex.csv").unwrap();
        let text = log.to_text();
        let back = FlightLog::parse(&text, "ex.csv").unwrap();
        assert_eq!(back.meta, log.meta);
        assert_eq!(back.rows_t_s, log.rows_t_s);
        assert_eq!(back.streams, log.streams);
        // Writing again gives the same text; the extra column is dropped.
        assert_eq!(back.to_text(), text);
        assert!(!text.contains("note"));
        // Through a file too.
        let p = std::env::temp_dir().join(format!("gap-log-rt-{}.csv", std::process::id()));
        log.write(&p).unwrap();
        let f = FlightLog::read(&p).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(f.streams, log.streams);
        // Every known key round-trips, in the documented order.
        let t = "# zz=1\n# baro_range_pa=30000:125000.5\n# mag_range_ut=4900\n# gyro_range_radps=34.9\n# accel_range_mps2=156.9\n# rail_elevation_deg=85\n# date=2020-02-29\n# lat_deg=-33.5\nt_s,ax_mps2,ay_mps2,az_mps2\n0,1,2,3\n";
        let m = FlightLog::parse(t, "m.csv").unwrap();
        let text = m.to_text();
        assert!(text.starts_with("# lat_deg=-33.5\n# date=2020-02-29\n# rail_elevation_deg=85\n# accel_range_mps2=156.9\n# gyro_range_radps=34.9\n# mag_range_ut=4900\n# baro_range_pa=30000:125000.5\n# zz=1\n"), "{text}");
        assert_eq!(FlightLog::parse(&text, "m.csv").unwrap().meta, m.meta);
        // Awkward values survive bit for bit.
        let vals = [0.1 + 0.2, -1e-300, 123456789.12345679, 5e-324, -0.0];
        let s = Series {
            stream: Stream::Baro,
            t_s: vec![0.0, 1.0, 2.0, 3.0, 4.0],
            row: vec![],
            values: vec![vals.to_vec()],
            clipped: vec![],
            clip_rule: ClipRule::RepeatedExtreme,
        };
        let log = FlightLog::from_streams("mem", Metadata::default(), vec![s]).unwrap();
        let back = FlightLog::parse(&log.to_text(), "mem").unwrap();
        let p = back
            .stream(Stream::Baro)
            .unwrap()
            .channel(Channel::P)
            .unwrap();
        for (a, b) in p.iter().zip(vals) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn from_streams_merges_equal_times_into_rows() {
        let mk = |stream: Stream, t: Vec<f64>| {
            let n = t.len();
            Series {
                values: vec![vec![1.0; n]; stream.channels().len()],
                stream,
                t_s: t,
                row: vec![],
                clipped: vec![],
                clip_rule: ClipRule::Range,
            }
        };
        let log = FlightLog::from_streams(
            "mem",
            Metadata::default(),
            vec![
                mk(Stream::Baro, vec![0.0, 0.02]),
                mk(Stream::Accel, vec![0.0, 0.01, 0.02, 0.03]),
            ],
        )
        .unwrap();
        assert_eq!(log.rows_t_s, vec![0.0, 0.01, 0.02, 0.03]);
        assert_eq!(log.streams[0].stream, Stream::Accel);
        assert_eq!(log.stream(Stream::Baro).unwrap().row, vec![0, 2]);
        let text = log.to_text();
        assert_eq!(text.lines().nth(2).unwrap(), "0.01,1,1,1,");
        let back = FlightLog::parse(&text, "mem").unwrap();
        assert_eq!(back.streams, log.streams);
        let e = FlightLog::from_streams(
            "mem",
            Metadata::default(),
            vec![mk(Stream::Accel, vec![1.0, 0.5])],
        )
        .unwrap_err();
        assert!(e.reason.contains("backwards"), "{e}");
    }

    #[test]
    fn errors_name_the_line_and_the_reason() {
        let h = "t_s,ax_mps2,ay_mps2,az_mps2\n";
        let cases: Vec<(String, usize, &str)> = vec![
            (String::new(), 1, "no header"),
            ("# date=2020-01-01\n".into(), 2, "no header"),
            ("1,2,3,4\n".into(), 1, "no header"),
            ("ax_mps2,ay_mps2,az_mps2\n1,2,3\n".into(), 1, "missing t_s"),
            (
                "t_s,ax_mps2,az_mps2\n".into(),
                1,
                "missing accel column ay_mps2",
            ),
            (
                "t_s,ax_mps2,ay_mps2,az_mps2,gx_radps\n".into(),
                1,
                "missing gyro columns gy_radps, gz_radps",
            ),
            (
                format!("{h}0,1,2,3\n0.1,1,x2,3\n"),
                3,
                "ay_mps2: not a number: \"x2\"",
            ),
            (
                format!("{h}0,1,2,3\n0.1,1,2\n"),
                3,
                "3 fields, the header has 4",
            ),
            (format!("{h}0,1,2,3\n0.1,1,2,3,4\n"), 3, "5 fields"),
            (
                format!("{h}0,1,2,3\n-0.1,1,2,3\n"),
                3,
                "time goes backwards",
            ),
            (h.to_string(), 1, "empty log"),
            (format!("\n\n{h}\n"), 3, "empty log"),
            (format!("{h}0,NaN,2,3\n"), 2, "ax_mps2: not finite"),
            (format!("{h}0,1,inf,3\n"), 2, "ay_mps2: not finite"),
            (format!("{h}nan,1,2,3\n"), 2, "t_s: not finite"),
            (format!("{h},1,2,3\n"), 2, "t_s is empty"),
            (format!("{h}0,1,,3\n"), 2, "accel sample partly filled"),
            (
                format!("# lat_deg=north\n{h}"),
                1,
                "metadata lat_deg: not a number",
            ),
            (
                format!("# date=2011-02-30\n{h}"),
                1,
                "not a YYYY-MM-DD date",
            ),
            (format!("# hello\n{h}"), 1, "malformed metadata line"),
            (format!("# a b=1\n{h}"), 1, "malformed metadata key"),
            (
                format!("# alt_m=1\n# alt_m=2\n{h}"),
                2,
                "duplicate metadata key alt_m",
            ),
            (
                format!("# rail_elevation_deg=95\n{h}"),
                1,
                "rail_elevation_deg: 95 outside",
            ),
            (format!("# accel_range_mps2=-3\n{h}"), 1, "must be > 0"),
            (format!("# baro_range_pa=5\n{h}"), 1, "expected MIN:MAX"),
            (
                format!("{h}0,1,2,3\n# late=1\n"),
                3,
                "metadata line after the header",
            ),
            (
                "t_s,ax_mps2,ay_mps2,az_mps2,t_s\n".into(),
                1,
                "duplicate column t_s",
            ),
            (
                "t_s,,ax_mps2,ay_mps2,az_mps2\n".into(),
                1,
                "column 2 has no name",
            ),
        ];
        for (text, line, reason) in cases {
            let e = bad(&text);
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(
                e.reason.contains(reason),
                "{text:?}: {e} (wanted {reason:?})"
            );
            assert_eq!(e.to_string(), format!("f.csv:{line}: {}", e.reason));
        }
    }

    #[test]
    fn crlf_blank_lines_and_spaces_are_accepted() {
        let t = "# alt_m = 12 \r\n\r\nt_s, ax_mps2 ,ay_mps2,az_mps2\r\n0, 9.8 ,0,0\r\n\r\n1,9.8,0,0\r\n";
        let log = FlightLog::parse(t, "w.csv").unwrap();
        assert_eq!(log.meta.alt_m, Some(12.0));
        assert_eq!(log.accel().t_s, vec![0.0, 1.0]);
        assert_eq!(log.rows_line, vec![4, 6]);
    }

    fn series_text(header: &str, rows: impl Iterator<Item = String>) -> String {
        let mut s = header.to_string();
        for r in rows {
            s.push_str(&r);
            s.push('\n');
        }
        s
    }

    #[test]
    fn clipping_from_the_range_key_and_from_the_repeated_extreme() {
        // A thrust pulse saturating at 156.9 m/s^2 for 5 samples.
        let ax: Vec<f64> = (0..200)
            .map(|i| match i {
                100..=104 => 156.9,
                99 | 105 => 120.0 + (i as f64) * 0.01,
                _ => 9.81 + 0.05 * ((i * 7919 % 13) as f64 - 6.0) / 6.0,
            })
            .collect();
        let rows = |ax: &[f64]| {
            ax.iter()
                .enumerate()
                .map(|(i, a)| format!("{},{a},0.1,{}", i as f64 * 0.002, -0.1 * ((i % 3) as f64)))
                .collect::<Vec<_>>()
        };
        let h = "t_s,ax_mps2,ay_mps2,az_mps2\n";
        let log = FlightLog::parse(&series_text(h, rows(&ax).into_iter()), "c.csv").unwrap();
        let c = log.accel().channel_clipped(Channel::Ax).unwrap();
        let flagged: Vec<usize> = (0..c.len()).filter(|&i| c[i]).collect();
        assert_eq!(flagged, vec![100, 101, 102, 103, 104]);
        assert_eq!(log.accel().clip_rule, ClipRule::RepeatedExtreme);
        // ay is constant (MAD 0) and az a 3-level quantised pattern: never flagged.
        assert!(log.accel().clipped[1].iter().all(|c| !c));
        assert!(log.accel().clipped[2].iter().all(|c| !c));
        assert!(log.accel().sample_clipped(102) && !log.accel().sample_clipped(98));
        // A single peak (no plateau) is not clipping.
        let mut one = ax.clone();
        for v in &mut one[101..=104] {
            *v = 130.0;
        }
        let log = FlightLog::parse(&series_text(h, rows(&one).into_iter()), "c.csv").unwrap();
        assert!(log.accel().clipped[0].iter().all(|c| !c));
        // With the range key: samples within 0.1 % of 16 g, whatever the plateau.
        let text = format!(
            "# accel_range_mps2=156.96\n{}",
            series_text(h, rows(&one).into_iter())
        );
        let mut text2 = text.clone();
        text2.push_str("0.5,-156.9,0,0\n");
        let log = FlightLog::parse(&text2, "c.csv").unwrap();
        let c = &log.accel().clipped[0];
        assert_eq!(log.accel().clip_rule, ClipRule::Range);
        assert_eq!(
            (0..c.len()).filter(|&i| c[i]).collect::<Vec<_>>(),
            vec![100, 200]
        );
        // Baro range.
        let b = "# baro_range_pa=30000:125000\nt_s,ax_mps2,ay_mps2,az_mps2,p_pa\n0,1,2,3,30000\n1,1,2,3,95000\n";
        let log = FlightLog::parse(b, "b.csv").unwrap();
        assert_eq!(
            log.stream(Stream::Baro).unwrap().clipped[0],
            vec![true, false]
        );
    }

    /// A RUN.csv written by the project's own HIL run (`sim-host run --out`) reads directly.
    #[test]
    fn reads_and_aligns_a_hil_run_log() {
        #[derive(clap::Parser)]
        struct W {
            #[command(flatten)]
            a: crate::cli::run::Args,
        }
        use clap::Parser;
        let p = std::env::temp_dir().join(format!("gap-log-run-{}.csv", std::process::id()));
        let w = W::try_parse_from([
            "run",
            "--vehicle",
            "elektron-1",
            "--mode",
            "lockstep",
            "--duration-s",
            "1",
            "--quiet",
            "--out",
            p.to_str().unwrap(),
        ])
        .unwrap();
        let (setup, _) = crate::cli::run::setup(&w.a).unwrap();
        let r = crate::hil::run(setup).unwrap();
        assert!(r.log_error.is_none());
        let text = std::fs::read_to_string(&p).unwrap();
        let log = FlightLog::read(&p).unwrap();
        std::fs::remove_file(&p).ok();
        let n_rows = text.lines().count() - 1;
        assert_eq!(log.rows_t_s.len(), n_rows);
        assert!(n_rows >= 400, "{n_rows} rows");
        assert_eq!(log.streams.len(), 4);
        // The rows are the run's frames (500 Hz); every stream has samples at its own rate.
        for s in &log.streams {
            assert!(s.len() > 10, "{}: {} samples", s.stream, s.len());
            assert!(s.t_s.windows(2).all(|w| w[1] > w[0]));
        }
        let accel = log.accel();
        let gyro = log.stream(Stream::Gyro).unwrap();
        let baro = log.stream(Stream::Baro).unwrap();
        assert!(baro.len() < accel.len());
        // The values are the logged ones: check the first row against its text.
        let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        let row0 = accel.row[0];
        let line = text.lines().nth(row0 + 1).unwrap();
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(accel.values[0][0], f[1].parse::<f64>().unwrap());
        assert_eq!(log.rows_t_s[0], first[0].parse::<f64>().unwrap());
        assert!(gyro.values[2].iter().all(|x| x.is_finite()));
        // Pressure at the site is that of the ground, p_pa in Pa.
        assert!(baro.values[0]
            .iter()
            .all(|p| (50_000.0..110_000.0).contains(p)));
        // A HIL run starts at ignition, in thrust: launch is its first row, no gaps.
        let a = crate::gap::align::align(&log, &Default::default()).unwrap();
        assert_eq!(a.launch_source, crate::gap::align::LaunchSource::LogStart);
        assert_eq!((a.launch_time_s, a.launch_line), (log.rows_t_s[0], 2));
        assert!(a.gaps.is_empty(), "{:?}", a.gaps);
        assert!(
            a.channels
                .iter()
                .all(|c| c.noise_rms.is_some_and(|n| n > 0.0)),
            "{:?}",
            a.channels
        );
    }

    mod fuzz {
        use super::super::*;
        use proptest::prelude::*;

        const TOKENS: &[&str] = &[
            "truth_t_s",
            ",",
            ",",
            ",",
            "\n",
            "\n",
            "\r\n",
            "#",
            "=",
            " ",
            "0",
            "1.5",
            "-2e3",
            "9.81",
            "NaN",
            "inf",
            "-",
            ".",
            "e",
            "x",
            "date",
            "2020-02-29",
            "lat_deg",
            "accel_range_mps2",
            "baro_range_pa",
            "5:9",
            "\u{e9}",
        ];

        /// The format's own words: the sensor columns, `t_s` and the tokens above.
        fn tokens() -> Vec<&'static str> {
            let mut t: Vec<&'static str> = Channel::ALL.iter().map(|c| c.name()).collect();
            t.push("t_s");
            t.extend_from_slice(TOKENS);
            t
        }

        /// (dt, accel, gyro, baro) per row.
        type Row = (f64, [f64; 3], Option<[f64; 3]>, Option<f64>);

        fn valid_log(rows: &[Row]) -> String {
            let mut s = "# lat_deg=48.1\n# site=x\nt_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps,p_pa,truth_mode\n".to_string();
            let mut t = 0.0;
            for (dt, a, g, p) in rows {
                t += dt;
                s.push_str(&format!("{t},{},{},{},", a[0], a[1], a[2]));
                match g {
                    Some(g) => s.push_str(&format!("{},{},{},", g[0], g[1], g[2])),
                    None => s.push_str(",,,"),
                }
                if let Some(p) = p {
                    s.push_str(&format!("{p}"));
                }
                s.push_str(",rail\n");
            }
            s
        }

        proptest! {
            #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

            /// Random text from the format's own tokens and arbitrary bytes: Ok or Err, never a
            /// panic, and an error always names a line of the text.
            #[test]
            fn random_text_never_panics(toks in proptest::collection::vec(proptest::sample::select(tokens()), 0..80),
                                        bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
                let mut s: String = toks.concat();
                s.push_str(&String::from_utf8_lossy(&bytes));
                match FlightLog::parse(&s, "r.csv") {
                    Ok(log) => {
                        prop_assert!(!log.rows_t_s.is_empty());
                        let _ = log.to_text();
                    }
                    Err(e) => prop_assert!(e.line >= 1 && e.line <= s.split('\n').count(), "{e}"),
                }
            }

            /// A valid log cut at any byte parses its complete rows (the cut row may parse as a
            /// shorter number), or errs naming the cut line (or the header for "empty log").
            #[test]
            fn truncated_logs_parse_their_complete_rows_or_name_the_cut_line(
                rows in proptest::collection::vec(
                    (0.0..0.01f64, proptest::array::uniform3(-200.0..200.0f64),
                     proptest::option::of(proptest::array::uniform3(-30.0..30.0f64)),
                     proptest::option::of(30_000.0..110_000.0f64)), 1..30),
                cut_frac in 0.0..1.0f64,
            ) {
                let full = valid_log(&rows);
                let whole = FlightLog::parse(&full, "t.csv").unwrap();
                prop_assert_eq!(whole.rows_t_s.len(), rows.len());
                let mut cut = (cut_frac * full.len() as f64) as usize;
                while !full.is_char_boundary(cut) { cut -= 1; }
                let text = &full[..cut];
                let complete_lines = text.matches('\n').count();
                let header_line = 3;
                let complete_rows = complete_lines.saturating_sub(header_line);
                match FlightLog::parse(text, "t.csv") {
                    Ok(log) => {
                        let n = log.rows_t_s.len();
                        prop_assert!(n == complete_rows || n == complete_rows + 1, "{n} rows of {complete_rows}");
                        prop_assert_eq!(&log.rows_t_s[..complete_rows], &whole.rows_t_s[..complete_rows]);
                        let a = log.accel();
                        let k = a.row.partition_point(|r| *r < complete_rows);
                        prop_assert_eq!(&a.values[0][..k], &whole.accel().values[0][..k]);
                    }
                    Err(e) => {
                        let last = complete_lines + 1;
                        prop_assert!(e.line == last || (e.reason.starts_with("empty log") && e.line == header_line)
                            || (e.reason.starts_with("no header") && complete_lines < header_line), "{e}");
                    }
                }
            }
        }
    }
}
