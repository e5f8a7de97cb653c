//! Alignment of a recorded flight: launch in the logger's clock, the gaps of every stream, and
//! the pad level and noise floor of every channel.
//!
//! Launch is where the accelerometer's axial specific force (`ax_mps2`) leaves its pad level:
//! the pad's median and robust sigma (1.4826 MAD) from the stream's first
//! [`AlignConfig::first_pad_s`], launch at the first excursion beyond
//! `max(launch_sigma sigma, launch_min_mps2)` that lasts [`AlignConfig::sustain_s`] (and at
//! least [`SUSTAIN_MIN_SAMPLES`] samples), refined back to where the signal left
//! `onset_sigma sigma` (linear interpolation between the two samples around that crossing).
//! When the accelerometer does not start on the pad (its first window is not a quiet `|a| ~ g`
//! level: it starts in flight), the barometer's pressure leaving its pad level gives launch,
//! and the accelerometer's late start is reported as a gap. A log whose accelerometer starts
//! already in thrust at the log's first row (the project's HIL run logs, whose `t_s = 0` is
//! ignition) has launch at that first row.
use super::log::{median_mad_sigma, Channel, FlightLog, LogError, Series, Stream};

/// Standard gravity, for the pad-level plausibility check.
pub const G0_MPS2: f64 = 9.80665;
/// An excursion must hold for at least this many consecutive samples.
pub const SUSTAIN_MIN_SAMPLES: usize = 3;
/// Fewest samples a pad window needs.
pub const PAD_MIN_SAMPLES: usize = 8;

/// Tuning of the alignment (the defaults are what `diagnose` uses).
#[derive(Clone, Debug)]
pub struct AlignConfig {
    /// The first pad estimate uses each stream's first this many seconds.
    pub first_pad_s: f64,
    /// The pad statistics (mean, noise) use up to this long before launch...
    pub pad_window_s: f64,
    /// ...ending this long before it.
    pub pad_guard_s: f64,
    /// Excursion threshold: this many pad sigmas...
    pub launch_sigma: f64,
    /// ...and at least this much (m/s^2 for the accelerometer).
    pub launch_min_mps2: f64,
    /// ...(Pa for the barometer).
    pub launch_min_pa: f64,
    /// The excursion must last this long.
    pub sustain_s: f64,
    /// The onset is where the signal leaves this many sigmas.
    pub onset_sigma: f64,
    /// A pad accelerometer reads `|a|` within this fraction of g...
    pub pad_g_tol: f64,
    /// ...with a robust sigma below this (m/s^2).
    pub pad_max_sigma_mps2: f64,
    /// An accelerometer reading above this many g at its start is already in thrust.
    pub thrust_g: f64,
    /// A dropout is an interval longer than this many median sample periods.
    pub gap_factor: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            first_pad_s: 1.0,
            pad_window_s: 5.0,
            pad_guard_s: 0.05,
            launch_sigma: 8.0,
            launch_min_mps2: 2.0,
            launch_min_pa: 5.0,
            sustain_s: 0.02,
            onset_sigma: 3.0,
            pad_g_tol: 0.2,
            pad_max_sigma_mps2: 1.0,
            thrust_g: 2.0,
            gap_factor: 3.0,
        }
    }
}

/// What launch was found from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LaunchSource {
    /// The accelerometer leaving its pad level.
    Accel,
    /// The barometer leaving its pad level (the accelerometer did not start on the pad).
    /// Later than the true launch by the time to climb the detection threshold, which the
    /// square-root extrapolation of the first drop (constant-acceleration climb) shrinks to a
    /// few of the barometer's sample periods.
    Baro,
    /// The log starts with the accelerometer already in thrust: launch is its first sample.
    LogStart,
}

/// Why a stream has no samples over a time span.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapKind {
    /// The stream starts after the log's first row.
    StartsLate,
    /// Samples missing inside the stream.
    Dropout,
    /// The stream ends before the log's last row.
    EndsEarly,
    /// The stream's columns are there but it has no sample at all.
    NoSamples,
}

/// A span without samples of one stream, in the log clock.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Gap {
    pub stream: Stream,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub kind: GapKind,
}

/// Where a channel's noise floor comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// The samples on the pad before launch.
    Pad,
    /// No pad samples: successive differences over the whole stream (MAD of the first
    /// differences / sqrt 2; white noise only, an underestimate for correlated noise).
    Differences,
}

/// The pad level and noise floor of one channel.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChannelPad {
    pub channel: Channel,
    /// Mean on the pad (after rejecting samples beyond 5 robust sigmas), None without a pad.
    pub pad_mean: Option<f64>,
    /// Noise standard deviation: see [`noise_floor`].
    pub noise_rms: Option<f64>,
    pub noise_source: Option<NoiseSource>,
    /// Samples used on the pad.
    pub pad_samples: usize,
}

/// The alignment of one log.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Alignment {
    /// Launch in the logger's clock (s): the logger's clock offset.
    pub launch_time_s: f64,
    pub launch_source: LaunchSource,
    /// The file line of the sample launch was found at.
    pub launch_line: usize,
    /// The accelerometer has no sample before launch (it is reported as a gap).
    pub accel_started_after_launch: bool,
    /// Gaps of every stream, in time order per stream (log clock).
    pub gaps: Vec<Gap>,
    /// One per channel of the streams the log has.
    pub channels: Vec<ChannelPad>,
}

impl Alignment {
    /// Time since launch of a log time.
    pub fn since_launch_s(&self, t_log_s: f64) -> f64 {
        t_log_s - self.launch_time_s
    }

    /// Log time of a time since launch.
    pub fn log_time_s(&self, t_since_launch_s: f64) -> f64 {
        t_since_launch_s + self.launch_time_s
    }

    pub fn channel(&self, channel: Channel) -> Option<&ChannelPad> {
        self.channels.iter().find(|c| c.channel == channel)
    }

    pub fn noise_rms(&self, channel: Channel) -> Option<f64> {
        self.channel(channel).and_then(|c| c.noise_rms)
    }

    pub fn pad_mean(&self, channel: Channel) -> Option<f64> {
        self.channel(channel).and_then(|c| c.pad_mean)
    }

    /// Whether a log time lies inside a gap of `stream`.
    pub fn in_gap(&self, stream: Stream, t_log_s: f64) -> bool {
        self.gaps
            .iter()
            .any(|g| g.stream == stream && g.t_start_s < t_log_s && t_log_s < g.t_end_s)
    }
}

/// The smallest step between distinct values (the quantisation), 0 if one value only.
fn smallest_step(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    s.windows(2)
        .map(|w| w[1] - w[0])
        .reduce(f64::min)
        .unwrap_or(0.0)
}

/// The noise floor and mean of pad samples: the median and robust sigma first, then the mean
/// and standard deviation of the samples within 5 robust sigmas of the median (efficient for
/// Gaussian noise, blind to outliers), floored at the quantisation noise `step / sqrt 12`.
pub fn noise_floor(v: &[f64]) -> Option<(f64, f64)> {
    let (med, sig) = median_mad_sigma(v)?;
    let step = smallest_step(v);
    let inl: Vec<f64> = if sig > 0.0 {
        v.iter()
            .copied()
            .filter(|x| (x - med).abs() <= 5.0 * sig)
            .collect()
    } else {
        v.to_vec()
    };
    let n = inl.len() as f64;
    let mean = inl.iter().sum::<f64>() / n;
    let var = if inl.len() > 1 {
        inl.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Some((mean, var.sqrt().max(step / 12f64.sqrt())))
}

/// White noise from successive differences: 1.4826 MAD(diff) / sqrt 2.
fn difference_noise(v: &[f64]) -> Option<f64> {
    if v.len() < PAD_MIN_SAMPLES {
        return None;
    }
    let d: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
    let (_, s) = median_mad_sigma(&d)?;
    Some((s / 2f64.sqrt()).max(smallest_step(v) / 12f64.sqrt()))
}

fn median_period(t: &[f64]) -> Option<f64> {
    let d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    super::log::median(&d).filter(|p| *p > 0.0)
}

/// A launch candidate on one channel.
#[derive(Debug)]
struct Detection {
    t_s: f64,
    index: usize,
}

/// Why a channel shows no launch.
#[derive(Debug)]
enum NoLaunch {
    /// Its first window is not a pad (index of the first sample).
    NotPad(String),
    /// It never leaves its pad level.
    Never(String),
}

/// How far `x` lies beyond the pad level `med` in direction `dir` (0: either way).
fn excursion(x: f64, med: f64, dir: f64) -> f64 {
    if dir == 0.0 {
        (x - med).abs()
    } else {
        (x - med) * dir
    }
}

/// The first sustained excursion of `v` beyond its pad level, refined to the onset.
/// `dir` is +1 (rises), -1 (drops) or 0 (either). `sqrt_extrapolate` takes the onset back by
/// fitting sqrt(excursion) linear in time (a constant-acceleration climb seen by a baro).
fn detect(
    t: &[f64],
    v: &[f64],
    cfg: &AlignConfig,
    min_excursion: f64,
    dir: f64,
    sqrt_extrapolate: bool,
) -> Result<Detection, NoLaunch> {
    let t0 = t[0];
    let n_first = t.partition_point(|x| *x < t0 + cfg.first_pad_s);
    if n_first < PAD_MIN_SAMPLES {
        return Err(NoLaunch::NotPad(format!(
            "only {n_first} samples in its first {} s",
            cfg.first_pad_s
        )));
    }
    let Some((med, sig)) = median_mad_sigma(&v[..n_first]) else {
        return Err(NoLaunch::NotPad("no samples".into()));
    };
    let sig = sig.max(smallest_step(&v[..n_first]) / 12f64.sqrt());
    let thr = (cfg.launch_sigma * sig).max(min_excursion);
    let exc = |x: f64| excursion(x, med, dir);
    let period = median_period(t).unwrap_or(0.0);
    let need = SUSTAIN_MIN_SAMPLES.max((cfg.sustain_s / period.max(1e-12)).ceil() as usize);
    let found = (0..v.len().saturating_sub(need - 1))
        .find(|&i| v[i..i + need].iter().all(|x| exc(*x) > thr));
    let Some(i) = found else {
        return Err(NoLaunch::Never(format!(
            "never leaves its pad level {med:.6} by more than {thr:.6} (8 robust sigmas or the minimum) for {need} samples"
        )));
    };
    if i < PAD_MIN_SAMPLES {
        return Err(NoLaunch::NotPad(format!(
            "its excursion starts at its sample {i}, with no pad before it"
        )));
    }
    // Pad statistics again, from the samples before the excursion.
    let (med, sig) = median_mad_sigma(&v[..i]).unwrap_or((med, sig));
    let sig = sig.max(smallest_step(&v[..i]) / 12f64.sqrt());
    let exc = |x: f64| excursion(x, med, dir);
    let onset = cfg.onset_sigma * sig;
    let mut j = i;
    while j > 0 && exc(v[j - 1]) > onset {
        j -= 1;
    }
    if j == 0 {
        return Err(NoLaunch::NotPad(
            "it is beyond its pad level from its first sample".into(),
        ));
    }
    let (e0, e1) = (exc(v[j - 1]), exc(v[j]));
    let frac = if e1 > e0 {
        ((onset - e0) / (e1 - e0)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let mut t_l = t[j - 1] + frac * (t[j] - t[j - 1]);
    if sqrt_extrapolate {
        // Least squares of sqrt(excursion) on t over the onset run up to a few samples past
        // the threshold crossing; its zero is the climb's start.
        let end = (i + need + 2).min(v.len());
        let pts: Vec<(f64, f64)> = (j..end)
            .map(|k| (t[k], exc(v[k]).max(0.0).sqrt()))
            .collect();
        if pts.len() >= 3 {
            let n = pts.len() as f64;
            let (mt, my) = (
                pts.iter().map(|p| p.0).sum::<f64>() / n,
                pts.iter().map(|p| p.1).sum::<f64>() / n,
            );
            let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
            if sxx > 0.0 && sxy > 0.0 {
                let slope = sxy / sxx;
                let t_zero = mt - my / slope;
                // Not before the pad's last quiet stretch, not after the onset crossing.
                t_l = t_zero.clamp(t[j - 1] - (t[i] - t[j - 1]), t_l);
            }
        }
    }
    Ok(Detection { t_s: t_l, index: j })
}

fn line_of(log: &FlightLog, s: &Series, i: usize) -> usize {
    s.row.get(i).map(|r| log.line_of_row(*r)).unwrap_or(0)
}

/// The gaps of one stream against the log's rows.
pub fn stream_gaps(log: &FlightLog, s: &Series, gap_factor: f64) -> Vec<Gap> {
    let (first, last) = (log.rows_t_s[0], *log.rows_t_s.last().unwrap_or(&0.0));
    let gap = |a: f64, b: f64, kind| Gap {
        stream: s.stream,
        t_start_s: a,
        t_end_s: b,
        kind,
    };
    if s.is_empty() {
        return vec![gap(first, last, GapKind::NoSamples)];
    }
    let mut out = Vec::new();
    // One sample: no period to judge by; the rows' median period stands in.
    let period = median_period(&s.t_s)
        .or_else(|| median_period(&log.rows_t_s))
        .unwrap_or(0.0);
    let limit = gap_factor * period;
    if s.t_s[0] - first > limit {
        out.push(gap(first, s.t_s[0], GapKind::StartsLate));
    }
    for w in s.t_s.windows(2) {
        if w[1] - w[0] > limit {
            out.push(gap(w[0], w[1], GapKind::Dropout));
        }
    }
    let end = *s.t_s.last().unwrap_or(&last);
    if last - end > limit {
        out.push(gap(end, last, GapKind::EndsEarly));
    }
    out
}

fn pad_of(log: &FlightLog, launch_s: f64, cfg: &AlignConfig) -> Vec<ChannelPad> {
    let mut out = Vec::new();
    for s in &log.streams {
        let a = s
            .t_s
            .partition_point(|t| *t < launch_s - cfg.pad_window_s - cfg.pad_guard_s);
        let b = s.t_s.partition_point(|t| *t < launch_s - cfg.pad_guard_s);
        for (k, ch) in s.stream.channels().iter().enumerate() {
            let pad: Vec<f64> = (a..b)
                .filter(|i| !s.clipped[k][*i])
                .map(|i| s.values[k][i])
                .collect();
            let (pad_mean, noise, src) = if pad.len() >= PAD_MIN_SAMPLES {
                let (m, n) = noise_floor(&pad).map_or((None, None), |(m, n)| (Some(m), Some(n)));
                (m, n, Some(NoiseSource::Pad))
            } else {
                let all: Vec<f64> = (0..s.len())
                    .filter(|i| !s.clipped[k][*i])
                    .map(|i| s.values[k][i])
                    .collect();
                let n = difference_noise(&all);
                (None, n, n.map(|_| NoiseSource::Differences))
            };
            out.push(ChannelPad {
                channel: *ch,
                pad_mean,
                noise_rms: noise,
                noise_source: src,
                pad_samples: if src == Some(NoiseSource::Pad) {
                    pad.len()
                } else {
                    0
                },
            });
        }
    }
    out
}

/// Whether the accelerometer's first window is a pad: a quiet `|a| ~ g`.
fn accel_pad_check(a: &Series, cfg: &AlignConfig) -> Result<(), String> {
    let t0 = a.t_s[0];
    let n = a.t_s.partition_point(|t| *t < t0 + cfg.first_pad_s);
    let norm: Vec<f64> = (0..n)
        .map(|i| (0..3).map(|k| a.values[k][i].powi(2)).sum::<f64>().sqrt())
        .collect();
    let Some((g, _)) = median_mad_sigma(&norm) else {
        return Err("no samples".into());
    };
    let (_, sx) = median_mad_sigma(&a.values[0][..n]).unwrap_or((0.0, f64::INFINITY));
    if (g - G0_MPS2).abs() > cfg.pad_g_tol * G0_MPS2 {
        return Err(format!(
            "its first {} s read |a| = {g:.3} m/s^2, not the pad's g",
            cfg.first_pad_s
        ));
    }
    if sx > cfg.pad_max_sigma_mps2 {
        return Err(format!(
            "its first {} s vary by {sx:.3} m/s^2 (robust sigma), not a pad",
            cfg.first_pad_s
        ));
    }
    Ok(())
}

/// Align a log: launch, clock offset, gaps, pad levels and noise floors.
pub fn align(log: &FlightLog, cfg: &AlignConfig) -> Result<Alignment, LogError> {
    let fail = |line: usize, reason: String| LogError {
        file: log.file.clone(),
        line,
        reason,
    };
    let accel = log.accel();
    let baro = log.stream(Stream::Baro).filter(|b| !b.is_empty());
    // Accelerometer first.
    let accel_try: Result<Detection, String> = if accel.is_empty() {
        Err("the accelerometer has no samples".into())
    } else {
        accel_pad_check(accel, cfg)
            .map_err(|e| {
                format!(
                    "the accelerometer does not start on the pad (line {}): {e}",
                    line_of(log, accel, 0)
                )
            })
            .and_then(|()| {
                detect(
                    &accel.t_s,
                    &accel.values[0],
                    cfg,
                    cfg.launch_min_mps2,
                    0.0,
                    false,
                )
                .map_err(|e| match e {
                    NoLaunch::NotPad(m) | NoLaunch::Never(m) => {
                        format!(
                            "the accelerometer's ax_mps2 (from line {}): {m}",
                            line_of(log, accel, 0)
                        )
                    }
                })
            })
    };
    let baro_try: Option<Result<Detection, String>> = baro.map(|b| {
        detect(&b.t_s, &b.values[0], cfg, cfg.launch_min_pa, -1.0, true).map_err(|e| match e {
            NoLaunch::NotPad(m) | NoLaunch::Never(m) => {
                format!(
                    "the barometer's p_pa (from line {}): {m}",
                    line_of(log, b, 0)
                )
            }
        })
    });
    let (launch_s, source, line) = match (&accel_try, &baro_try) {
        (Ok(_), Some(Ok(b))) if accel.t_s[0] >= b.t_s => {
            let bs = baro.unwrap_or(accel);
            (b.t_s, LaunchSource::Baro, line_of(log, bs, b.index))
        }
        (Ok(a), _) => (a.t_s, LaunchSource::Accel, line_of(log, accel, a.index)),
        (Err(_), Some(Ok(b))) => {
            let bs = baro.unwrap_or(accel);
            (b.t_s, LaunchSource::Baro, line_of(log, bs, b.index))
        }
        (Err(ea), b) => {
            // A log (e.g. a HIL run) that starts with the accelerometer in thrust.
            let in_thrust = !accel.is_empty()
                && (accel.t_s[0] - log.rows_t_s[0]) <= median_period(&accel.t_s).unwrap_or(0.0)
                && (0..SUSTAIN_MIN_SAMPLES.min(accel.len())).all(|i| {
                    (0..3)
                        .map(|k| accel.values[k][i].powi(2))
                        .sum::<f64>()
                        .sqrt()
                        > cfg.thrust_g * G0_MPS2
                });
            if in_thrust {
                (accel.t_s[0], LaunchSource::LogStart, line_of(log, accel, 0))
            } else {
                let mut reason = format!("no launch found: {ea}");
                match b {
                    Some(Err(eb)) => reason.push_str(&format!("; {eb}")),
                    _ => reason.push_str("; no barometer to find it by"),
                }
                let line = if accel.is_empty() {
                    log.line_of_row(0)
                } else {
                    line_of(log, accel, 0)
                };
                return Err(fail(line, reason));
            }
        }
    };
    let accel_started_after_launch = accel.is_empty() || accel.t_s[0] >= launch_s;
    let mut gaps = Vec::new();
    for s in &log.streams {
        gaps.extend(stream_gaps(log, s, cfg.gap_factor));
    }
    Ok(Alignment {
        launch_time_s: launch_s,
        launch_source: source,
        launch_line: line,
        accel_started_after_launch,
        gaps,
        channels: pad_of(log, launch_s, cfg),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gap::testgen::Gen;

    #[test]
    fn launch_within_one_sample_on_a_noisy_pad() {
        let cfg = AlignConfig::default();
        for seed in 0..20 {
            // Launch at an arbitrary point between two samples.
            let g = Gen {
                seed,
                launch_s: 4.0 + 0.000137 * seed as f64 * 7.0,
                ..Gen::default()
            };
            let a = align(&g.log(), &cfg).unwrap();
            assert_eq!(a.launch_source, LaunchSource::Accel);
            assert!(!a.accel_started_after_launch);
            let err = a.launch_time_s - g.launch_s;
            assert!(
                err.abs() <= 1.0 / g.accel_hz,
                "seed {seed}: launch off by {err} s"
            );
            assert!((a.since_launch_s(g.launch_s + 1.0) - 1.0).abs() <= 1.0 / g.accel_hz);
            assert_eq!(a.log_time_s(a.since_launch_s(7.25)), 7.25);
        }
    }

    #[test]
    fn noise_floor_and_pad_level_match_the_injected_ones() {
        let g = Gen::default();
        let a = align(&g.log(), &AlignConfig::default()).unwrap();
        let within = |ch: Channel, sigma: f64, tol: f64| {
            let n = a.noise_rms(ch).unwrap();
            assert!(
                ((n - sigma) / sigma).abs() < tol,
                "{ch}: noise {n} vs injected {sigma}"
            );
            assert_eq!(a.channel(ch).unwrap().noise_source, Some(NoiseSource::Pad));
        };
        for ch in [Channel::Ax, Channel::Ay, Channel::Az] {
            within(ch, g.sigma_accel_mps2, 0.05);
        }
        for ch in [Channel::Gx, Channel::Gy, Channel::Gz] {
            within(ch, g.sigma_gyro_radps, 0.05);
        }
        within(Channel::P, g.sigma_baro_pa, 0.15);
        assert!((a.pad_mean(Channel::Ax).unwrap() - G0_MPS2).abs() < 0.01);
        assert!(a.pad_mean(Channel::Ay).unwrap().abs() < 0.01);
        assert!((a.pad_mean(Channel::P).unwrap() - crate::gap::testgen::P0_PA).abs() < 0.5);
        // A 5 s pad window ending 0.05 s before launch, at 500 Hz.
        let n = a.channel(Channel::Ax).unwrap().pad_samples;
        assert!((2499..=2501).contains(&n), "{n} pad samples");
        assert!(a.noise_rms(Channel::Mx).is_none());
    }

    #[test]
    fn a_late_accelerometer_is_a_gap_and_the_baro_gives_launch() {
        let g = Gen {
            accel_late_s: Some(1.0),
            ..Gen::default()
        };
        let log = g.log();
        let a = align(&log, &AlignConfig::default()).unwrap();
        assert_eq!(a.launch_source, LaunchSource::Baro);
        assert!(a.accel_started_after_launch);
        let err = a.launch_time_s - g.launch_s;
        assert!(err.abs() < 5.0 / g.baro_hz, "baro launch off by {err} s");
        let late: Vec<&Gap> = a
            .gaps
            .iter()
            .filter(|x| x.stream == Stream::Accel)
            .collect();
        assert_eq!(late.len(), 1, "{:?}", a.gaps);
        assert_eq!(late[0].kind, GapKind::StartsLate);
        assert_eq!(late[0].t_start_s, 0.0);
        assert_eq!(late[0].t_end_s, log.accel().t_s[0]);
        assert!((late[0].t_end_s - (g.launch_s + 1.0)).abs() < 0.003);
        // No pad for the accelerometer: its noise from successive differences.
        let ax = a.channel(Channel::Ax).unwrap();
        assert_eq!(ax.noise_source, Some(NoiseSource::Differences));
        assert!(ax.pad_mean.is_none());
        let n = ax.noise_rms.unwrap();
        assert!((n / g.sigma_accel_mps2 - 1.0).abs() < 0.15, "{n}");
        // Other streams keep their pad.
        assert_eq!(
            a.channel(Channel::Gx).unwrap().noise_source,
            Some(NoiseSource::Pad)
        );
    }

    #[test]
    fn baro_launch_is_a_few_baro_periods_from_the_truth() {
        let cfg = AlignConfig::default();
        let mut errs = Vec::new();
        for seed in 0..60 {
            let g = Gen {
                seed,
                accel_late_s: Some(0.5),
                launch_s: 4.0 + 0.0031 * seed as f64,
                ..Gen::default()
            };
            let a = align(&g.log(), &cfg).unwrap();
            assert_eq!(a.launch_source, LaunchSource::Baro);
            errs.push(a.launch_time_s - g.launch_s);
        }
        errs.sort_by(f64::total_cmp);
        // Measured: from -0.054 to +0.078 s, median +0.008 s (50 Hz baro, 1.3 Pa noise);
        // without the square-root extrapolation all late, median +0.090 s.
        let worst = errs[0].abs().max(errs[59].abs());
        assert!(worst < 5.0 / 50.0, "worst baro launch error {worst} s");
        assert!(
            errs[30].abs() < 1.0 / 50.0,
            "median baro launch error {} s",
            errs[30]
        );
    }

    #[test]
    fn dropouts_and_late_starts_are_gaps() {
        let g = Gen {
            gyro_dropout_s: Some((6.0, 6.3)),
            ..Gen::default()
        };
        let log = g.log();
        let a = align(&log, &AlignConfig::default()).unwrap();
        assert_eq!(a.gaps.len(), 1, "{:?}", a.gaps);
        let gap = &a.gaps[0];
        assert_eq!((gap.stream, gap.kind), (Stream::Gyro, GapKind::Dropout));
        assert!((gap.t_start_s - 6.0).abs() <= 0.002 && (gap.t_end_s - 6.3).abs() <= 0.002);
        assert!(a.in_gap(Stream::Gyro, 6.1) && !a.in_gap(Stream::Accel, 6.1));
        // A stream that ends early and one without samples.
        let text = "t_s,ax_mps2,ay_mps2,az_mps2,p_pa,mx_ut,my_ut,mz_ut\n";
        let mut t = text.to_string();
        for i in 0..100 {
            let p = if i < 50 { "95000" } else { "" };
            t.push_str(&format!("{},9.8,0,0,{p},,,\n", i as f64 * 0.01));
        }
        let log = FlightLog::parse(&t, "e.csv").unwrap();
        let gaps: Vec<Gap> = log
            .streams
            .iter()
            .flat_map(|s| stream_gaps(&log, s, 3.0))
            .collect();
        assert_eq!(gaps.len(), 2, "{gaps:?}");
        assert_eq!(
            (gaps[0].stream, gaps[0].kind),
            (Stream::Mag, GapKind::NoSamples)
        );
        assert_eq!(
            (gaps[1].stream, gaps[1].kind),
            (Stream::Baro, GapKind::EndsEarly)
        );
        assert_eq!((gaps[1].t_start_s, gaps[1].t_end_s), (0.49, 0.99));
    }

    #[test]
    fn no_launch_names_the_line_and_why() {
        let mut t = "# date=2020-05-01\nt_s,ax_mps2,ay_mps2,az_mps2\n".to_string();
        for i in 0..2000 {
            t.push_str(&format!(
                "{},{},0,0\n",
                100.0 + i as f64 * 0.002,
                9.81 + 0.01 * ((i % 5) as f64 - 2.0)
            ));
        }
        let e = align(
            &FlightLog::parse(&t, "pad.csv").unwrap(),
            &AlignConfig::default(),
        )
        .unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(
            e.to_string()
                .starts_with("pad.csv:3: no launch found: the accelerometer's ax_mps2"),
            "{e}"
        );
        assert!(
            e.reason.contains("never leaves its pad level") && e.reason.contains("no barometer"),
            "{e}"
        );
        // Starting in coast (|a| far from g) without a baro.
        let mut t = "t_s,ax_mps2,ay_mps2,az_mps2\n".to_string();
        for i in 0..2000 {
            t.push_str(&format!(
                "{},{},0,0\n",
                i as f64 * 0.002,
                -1.0 + 0.01 * ((i % 5) as f64)
            ));
        }
        let e = align(
            &FlightLog::parse(&t, "coast.csv").unwrap(),
            &AlignConfig::default(),
        )
        .unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.reason.contains("does not start on the pad"), "{e}");
    }

    #[test]
    fn a_log_starting_in_thrust_has_launch_at_its_first_row() {
        let mut t = "t_s,ax_mps2,ay_mps2,az_mps2\n".to_string();
        for i in 0..1000 {
            let ax = if i < 60 { 100.0 } else { -2.0 };
            t.push_str(&format!("{},{ax},0.01,0\n", 0.002 + i as f64 * 0.002));
        }
        let a = align(
            &FlightLog::parse(&t, "hil.csv").unwrap(),
            &AlignConfig::default(),
        )
        .unwrap();
        assert_eq!(a.launch_source, LaunchSource::LogStart);
        assert_eq!((a.launch_time_s, a.launch_line), (0.002, 2));
        assert!(a.accel_started_after_launch);
        assert_eq!(
            a.channel(Channel::Ax).unwrap().noise_source,
            Some(NoiseSource::Differences)
        );
    }

    #[test]
    fn noise_floor_is_robust_and_floored_at_the_quantisation() {
        let v: Vec<f64> = (0..1000)
            .map(|i| {
                if i == 10 {
                    1e6
                } else {
                    ((i % 2) as f64) * 2.0 - 1.0
                }
            })
            .collect();
        let (m, s) = noise_floor(&v).unwrap();
        assert!(m.abs() < 0.01 && (s - 1.0).abs() < 0.01, "{m} {s}");
        let (m, s) = noise_floor(&[3.0; 50]).unwrap();
        assert_eq!((m, s), (3.0, 0.0));
        let q: Vec<f64> = (0..100)
            .map(|i| if i % 50 == 0 { 0.5 } else { 0.0 })
            .collect();
        let (_, s) = noise_floor(&q).unwrap();
        assert!((s - 0.5 / 12f64.sqrt()).abs() < 1e-12, "{s}");
    }
}
