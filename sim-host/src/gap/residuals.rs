//! Residuals between a recorded flight and a prediction: per channel and flight phase, their
//! RMS against the noise floor measured on the pad, and the time windows where they are
//! significant; and the shrinkage figures S and S*.
//!
//! The prediction is a closure `predict(channel, t_since_launch_s) -> Option<f64>`, called at
//! every sample time of the log (converted to time since launch by the [`Alignment`]); `None`
//! means the model has no value there (e.g. after its flight ended) and the sample is left out.
//! Clipped samples are left out, and nothing is smoothed or joined across a gap.
use super::align::Alignment;
use super::log::{Channel, FlightLog};

/// A flight phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Before launch.
    Pad,
    /// From launch to rail exit.
    Rail,
    /// The water phase after rail exit.
    Thrust,
    /// The air blow-down after the water.
    AirPulse,
    /// After the air pulse.
    Coast,
}

impl Phase {
    pub const ALL: [Phase; 5] = [
        Phase::Pad,
        Phase::Rail,
        Phase::Thrust,
        Phase::AirPulse,
        Phase::Coast,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Pad => "pad",
            Phase::Rail => "rail",
            Phase::Thrust => "thrust",
            Phase::AirPulse => "air_pulse",
            Phase::Coast => "coast",
        }
    }
}

/// Phase boundaries in time since launch (s), from the model's events.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Phases {
    pub rail_exit_s: f64,
    pub water_out_s: f64,
    pub air_pulse_end_s: f64,
    /// Not a phase boundary here (coast runs on past it); carried for splits such as the
    /// held-out "late coast" (see [`ChannelResiduals::rms_between`]).
    pub apogee_s: f64,
}

impl Phases {
    /// The phase at a time since launch: pad before 0, rail until rail exit (the rail wins
    /// when the water runs out on it), then thrust until the water is out, the air pulse until
    /// its end, coast after.
    pub fn phase(&self, t_since_launch_s: f64) -> Phase {
        let t = t_since_launch_s;
        if t < 0.0 {
            Phase::Pad
        } else if t < self.rail_exit_s {
            Phase::Rail
        } else if t < self.water_out_s {
            Phase::Thrust
        } else if t < self.air_pulse_end_s {
            Phase::AirPulse
        } else {
            Phase::Coast
        }
    }
}

/// Tuning of the significance windows.
#[derive(Clone, Debug)]
pub struct ResidualConfig {
    /// A sample is significant where the moving RMS of the residual exceeds this many noise
    /// sigmas.
    pub k_sigma: f64,
    /// Width of the centred moving RMS (s)...
    pub smooth_s: f64,
    /// ...and at least this many samples.
    pub smooth_min_samples: usize,
    /// A window must last at least this long (s; a run of n samples lasts n periods).
    pub min_duration_s: f64,
    /// Samples further apart than this many median periods are on two sides of a gap.
    pub gap_factor: f64,
}

impl Default for ResidualConfig {
    fn default() -> Self {
        ResidualConfig {
            k_sigma: 3.0,
            smooth_s: 0.05,
            smooth_min_samples: 5,
            min_duration_s: 0.05,
            gap_factor: 3.0,
        }
    }
}

/// The residuals (log minus prediction) of one channel at its usable samples.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelResiduals {
    pub channel: Channel,
    /// Time since launch (s).
    pub t_s: Vec<f64>,
    pub residual: Vec<f64>,
    pub phase: Vec<Phase>,
}

impl ChannelResiduals {
    /// RMS and count of the residuals with `t0 <= t < t1` (since launch); None if none.
    pub fn rms_between(&self, t0_s: f64, t1_s: f64) -> Option<(f64, usize)> {
        rms_of(
            self.t_s
                .iter()
                .zip(&self.residual)
                .filter(|(t, _)| **t >= t0_s && **t < t1_s)
                .map(|(_, r)| *r),
        )
    }

    /// RMS and count over one phase.
    pub fn rms_in(&self, phase: Phase) -> Option<(f64, usize)> {
        rms_of(
            self.phase
                .iter()
                .zip(&self.residual)
                .filter(|(p, _)| **p == phase)
                .map(|(_, r)| *r),
        )
    }
}

fn rms_of(it: impl Iterator<Item = f64>) -> Option<(f64, usize)> {
    let (mut s, mut n) = (0.0, 0usize);
    for r in it {
        s += r * r;
        n += 1;
    }
    (n > 0).then(|| ((s / n as f64).sqrt(), n))
}

/// The residuals of every channel the log has, at its non-clipped samples where `predict`
/// gives a value.
pub fn residuals<F>(
    log: &FlightLog,
    align: &Alignment,
    phases: &Phases,
    predict: F,
) -> Vec<ChannelResiduals>
where
    F: Fn(Channel, f64) -> Option<f64>,
{
    let mut out = Vec::new();
    for s in &log.streams {
        for (k, ch) in s.stream.channels().iter().enumerate() {
            let mut c = ChannelResiduals {
                channel: *ch,
                t_s: Vec::with_capacity(s.len()),
                residual: Vec::with_capacity(s.len()),
                phase: Vec::with_capacity(s.len()),
            };
            for i in 0..s.len() {
                if s.clipped[k][i] {
                    continue;
                }
                let t = align.since_launch_s(s.t_s[i]);
                if let Some(p) = predict(*ch, t).filter(|p| p.is_finite()) {
                    c.t_s.push(t);
                    c.residual.push(s.values[k][i] - p);
                    c.phase.push(phases.phase(t));
                }
            }
            out.push(c);
        }
    }
    out
}

/// Residual statistics of one channel over one phase.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhaseStats {
    pub channel: Channel,
    pub phase: Phase,
    pub n: usize,
    pub rms: f64,
    /// The pad noise floor (None when the alignment has none for the channel).
    pub noise_rms: Option<f64>,
    /// `rms / noise_rms` (None without a noise floor or with a zero one).
    pub normalised_rms: Option<f64>,
}

/// A time window where a channel's residual is significant.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Window {
    pub channel: Channel,
    pub phase: Phase,
    /// Since launch (s): the first and last significant sample.
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// RMS of the residual over the window's samples.
    pub rms: f64,
    pub noise_rms: f64,
}

/// Per channel and phase (phases without samples left out), in channel then phase order.
pub fn phase_stats(res: &[ChannelResiduals], align: &Alignment) -> Vec<PhaseStats> {
    let mut out = Vec::new();
    for c in res {
        let noise = align.noise_rms(c.channel);
        for phase in Phase::ALL {
            if let Some((rms, n)) = c.rms_in(phase) {
                out.push(PhaseStats {
                    channel: c.channel,
                    phase,
                    n,
                    rms,
                    noise_rms: noise,
                    normalised_rms: noise.filter(|s| *s > 0.0).map(|s| rms / s),
                });
            }
        }
    }
    out
}

/// The significant windows of one channel (none without a positive noise floor).
pub fn channel_windows(
    c: &ChannelResiduals,
    noise_rms: Option<f64>,
    cfg: &ResidualConfig,
) -> Vec<Window> {
    let Some(sigma) = noise_rms.filter(|s| *s > 0.0) else {
        return Vec::new();
    };
    let n = c.t_s.len();
    if n < 2 {
        return Vec::new();
    }
    let d: Vec<f64> = c.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    let Some(period) = super::log::median(&d).filter(|p| *p > 0.0) else {
        return Vec::new();
    };
    let width = cfg
        .smooth_min_samples
        .max((cfg.smooth_s / period).round() as usize);
    let half = width / 2;
    let thr2 = (cfg.k_sigma * sigma).powi(2);
    let mut out = Vec::new();
    // Segments between gaps.
    let mut start = 0;
    for end in 1..=n {
        if end < n && d[end - 1] <= cfg.gap_factor * period {
            continue;
        }
        let seg = start..end;
        start = end;
        let m = seg.len();
        let mut cum = vec![0.0; m + 1];
        for (k, i) in seg.clone().enumerate() {
            cum[k + 1] = cum[k] + c.residual[i].powi(2);
        }
        let sig: Vec<bool> = (0..m)
            .map(|k| {
                let (a, b) = (k.saturating_sub(half), (k + half + 1).min(m));
                (cum[b] - cum[a]) / (b - a) as f64 > thr2
            })
            .collect();
        // Runs of significant samples within one phase.
        let mut k = 0;
        while k < m {
            if !sig[k] {
                k += 1;
                continue;
            }
            let i0 = seg.start + k;
            let mut j = k;
            while j + 1 < m && sig[j + 1] && c.phase[seg.start + j + 1] == c.phase[i0] {
                j += 1;
            }
            let i1 = seg.start + j;
            let len = j - k + 1;
            if len as f64 * period >= cfg.min_duration_s - 1e-9 {
                let ms = (cum[j + 1] - cum[k]) / len as f64;
                out.push(Window {
                    channel: c.channel,
                    phase: c.phase[i0],
                    t_start_s: c.t_s[i0],
                    t_end_s: c.t_s[i1],
                    rms: ms.sqrt(),
                    noise_rms: sigma,
                });
            }
            k = j + 1;
        }
    }
    out
}

/// The residual analysis of one log against one prediction.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    pub residuals: Vec<ChannelResiduals>,
    pub per_phase: Vec<PhaseStats>,
    pub windows: Vec<Window>,
}

impl Analysis {
    pub fn stats(&self, channel: Channel, phase: Phase) -> Option<&PhaseStats> {
        self.per_phase
            .iter()
            .find(|s| s.channel == channel && s.phase == phase)
    }

    pub fn channel(&self, channel: Channel) -> Option<&ChannelResiduals> {
        self.residuals.iter().find(|c| c.channel == channel)
    }
}

/// Residuals, their statistics per channel and phase, and the significant windows.
pub fn analyse<F>(
    log: &FlightLog,
    align: &Alignment,
    phases: &Phases,
    predict: F,
    cfg: &ResidualConfig,
) -> Analysis
where
    F: Fn(Channel, f64) -> Option<f64>,
{
    let residuals = residuals(log, align, phases, predict);
    let per_phase = phase_stats(&residuals, align);
    let windows = residuals
        .iter()
        .flat_map(|c| channel_windows(c, align.noise_rms(c.channel), cfg))
        .collect();
    Analysis {
        residuals,
        per_phase,
        windows,
    }
}

/// Shrinkage S = 100 (1 - RMS_after / RMS_before), percent. None when `rms_before` is not
/// positive or either value is not finite.
pub fn shrinkage_pct(rms_before: f64, rms_after: f64) -> Option<f64> {
    (rms_before > 0.0 && rms_before.is_finite() && rms_after.is_finite())
        .then(|| 100.0 * (1.0 - rms_after / rms_before))
}

/// Noise-corrected shrinkage S* = 100 (1 - (RMS_after^2 - sigma^2) / (RMS_before^2 - sigma^2)),
/// percent: the share of the gap above the noise that closed. None when
/// `RMS_before^2 <= sigma^2` (the residual was already at the noise floor: no gap to shrink)
/// or a value is not finite. Above 100 when the fit brings the residual below the noise floor.
pub fn noise_corrected_shrinkage_pct(rms_before: f64, rms_after: f64, sigma: f64) -> Option<f64> {
    let gap_before = rms_before * rms_before - sigma * sigma;
    let gap_after = rms_after * rms_after - sigma * sigma;
    (gap_before > 0.0 && gap_before.is_finite() && gap_after.is_finite())
        .then(|| 100.0 * (1.0 - gap_after / gap_before))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gap::align::{align, AlignConfig};
    use crate::gap::testgen::{truth, Gen, BURN_S};

    fn phases() -> Phases {
        Phases {
            rail_exit_s: 0.05,
            water_out_s: BURN_S,
            air_pulse_end_s: BURN_S + 0.03,
            apogee_s: 1.2,
        }
    }

    #[test]
    fn phase_boundaries() {
        let p = phases();
        let got: Vec<Phase> = [-0.1, 0.0, 0.049, 0.05, 0.119, 0.12, 0.149, 0.15, 3.0]
            .iter()
            .map(|t| p.phase(*t))
            .collect();
        use Phase::*;
        assert_eq!(
            got,
            vec![Pad, Rail, Rail, Thrust, Thrust, AirPulse, AirPulse, Coast, Coast]
        );
        // Water out while still on the rail: rail, then the air pulse.
        let q = Phases {
            rail_exit_s: 0.2,
            ..p
        };
        assert_eq!((q.phase(0.13), q.phase(0.21)), (Rail, Coast));
    }

    #[test]
    fn windows_where_the_bump_is_and_nowhere_else() {
        let bump = (1.0, 1.3, 0.3); // 7.5 sigma on ay over 0.3 s of coast
        let g = Gen {
            bump_ay: Some(bump),
            gyro_dropout_s: Some((7.0, 7.2)),
            ..Gen::default()
        };
        let log = g.log();
        let a = align(&log, &AlignConfig::default()).unwrap();
        // The model is the generator's truth: only the bump (and the noise) is left.
        // (The model's clock is the true launch's, as a fitted time offset would make it.)
        let dt = a.launch_time_s - g.launch_s;
        let r = analyse(
            &log,
            &a,
            &phases(),
            |c, t| Some(truth(c, t + dt)),
            &ResidualConfig::default(),
        );
        assert_eq!(r.windows.len(), 1, "{:?}", r.windows);
        let w = &r.windows[0];
        assert_eq!((w.channel, w.phase), (Channel::Ay, Phase::Coast));
        let slack = 0.05; // the moving RMS's width
        assert!(
            (w.t_start_s - bump.0).abs() <= slack && (w.t_end_s - bump.1).abs() <= slack,
            "{w:?}"
        );
        assert!((w.rms - bump.2).abs() < 0.15 * bump.2, "{w:?}");
        assert_eq!(w.noise_rms, a.noise_rms(Channel::Ay).unwrap());
        // Every channel and phase without the bump sits at the noise floor.
        for s in &r.per_phase {
            let z = s.normalised_rms.unwrap();
            if s.channel == Channel::Ay && s.phase == Phase::Coast {
                assert!(z > 2.0, "{s:?}");
            } else if s.n >= 100 {
                assert!((0.85..1.15).contains(&z), "{s:?}");
            }
        }
        let pad = r.stats(Channel::Ax, Phase::Pad).unwrap();
        assert_eq!(
            pad.n,
            log.accel().len()
                - r.channel(Channel::Ax)
                    .unwrap()
                    .phase
                    .iter()
                    .filter(|p| **p != Phase::Pad)
                    .count()
        );
        assert!(r.stats(Channel::P, Phase::Rail).is_some_and(|s| s.n <= 3));
        // Held-out style sub-range RMS.
        let (rms, n) = r
            .channel(Channel::Ay)
            .unwrap()
            .rms_between(1.05, 1.25)
            .unwrap();
        assert!(n == 100 && (rms / 0.3 - 1.0).abs() < 0.1, "{rms} {n}");
    }

    #[test]
    fn clipped_samples_and_unpredicted_times_are_left_out() {
        let mut t = "# accel_range_mps2=50\nt_s,ax_mps2,ay_mps2,az_mps2\n".to_string();
        for i in 0..3000 {
            let tt = i as f64 * 0.002;
            let ax = if (2000..2050).contains(&i) {
                50.0
            } else {
                9.8 + 0.01 * ((i % 7) as f64 - 3.0)
            };
            t.push_str(&format!("{tt},{ax},0,0\n"));
        }
        let log = FlightLog::parse(&t, "c.csv").unwrap();
        let a = align(&log, &AlignConfig::default()).unwrap();
        assert!(
            (a.launch_time_s - 4.0).abs() <= 0.002,
            "{}",
            a.launch_time_s
        );
        let res = residuals(&log, &a, &phases(), |c, t| {
            (c == Channel::Ax && t < 1.0).then_some(9.8)
        });
        let ax = res.iter().find(|c| c.channel == Channel::Ax).unwrap();
        // 2000 pad samples and 500 in the first second, 50 of them clipped; later ones
        // unpredicted.
        assert_eq!(ax.t_s.len(), 2450);
        assert!(ax.residual.iter().all(|r| r.abs() < 0.05));
        assert!(res
            .iter()
            .find(|c| c.channel == Channel::Ay)
            .unwrap()
            .t_s
            .is_empty());
    }

    #[test]
    fn windows_do_not_bridge_gaps_and_need_a_noise_floor() {
        let mk = |t: Vec<f64>, r: Vec<f64>| ChannelResiduals {
            channel: Channel::Gz,
            phase: vec![Phase::Coast; t.len()],
            t_s: t,
            residual: r,
        };
        // 1 kHz, a 1.0 residual over [0.1, 0.2) with a 30 ms hole in the middle.
        let t: Vec<f64> = (0..500)
            .map(|i| i as f64 * 0.001)
            .filter(|t| !(0.135..0.165).contains(t))
            .collect();
        let r: Vec<f64> = t
            .iter()
            .map(|t| if (0.1..0.2).contains(t) { 1.0 } else { 0.0 })
            .collect();
        let c = mk(t, r);
        let cfg = ResidualConfig::default();
        let w = channel_windows(&c, Some(0.1), &cfg);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].t_end_s < 0.135 && w[1].t_start_s >= 0.165, "{w:?}");
        assert!(w[0].t_start_s > 0.07 && w[1].t_end_s < 0.23, "{w:?}");
        assert!(channel_windows(&c, None, &cfg).is_empty());
        assert!(channel_windows(&c, Some(0.0), &cfg).is_empty());
        // A 5-sample blip: significant over 47 smoothing positions, 47 ms, under 50 ms.
        let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.001).collect();
        let r: Vec<f64> = (0..500)
            .map(|i| if (200..205).contains(&i) { 1.0 } else { 0.0 })
            .collect();
        let blip = mk(t, r);
        assert!(channel_windows(&blip, Some(0.1), &cfg).is_empty());
        let short = ResidualConfig {
            min_duration_s: 0.02,
            ..cfg
        };
        let w = channel_windows(&blip, Some(0.1), &short);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            (w[0].t_end_s - w[0].t_start_s - 0.046).abs() < 1e-9,
            "{w:?}"
        );
    }

    #[test]
    fn shrinkage_on_hand_computed_numbers() {
        // S = 100 (1 - 2/5) = 60.
        assert!((shrinkage_pct(5.0, 2.0).unwrap() - 60.0).abs() < 1e-12);
        assert!((shrinkage_pct(4.0, 5.0).unwrap() + 25.0).abs() < 1e-12);
        assert_eq!(shrinkage_pct(0.0, 1.0), None);
        assert_eq!(shrinkage_pct(f64::NAN, 1.0), None);
        // S* = 100 (1 - (4 - 1) / (25 - 1)) = 87.5: noise 1, before 5, after 2.
        assert!((noise_corrected_shrinkage_pct(5.0, 2.0, 1.0).unwrap() - 87.5).abs() < 1e-12);
        // After at the noise floor: 100 %; below it: above 100 %.
        assert!((noise_corrected_shrinkage_pct(3.0, 1.0, 1.0).unwrap() - 100.0).abs() < 1e-12);
        assert!((noise_corrected_shrinkage_pct(3.0, 0.0, 1.0).unwrap() - 112.5).abs() < 1e-12);
        // No gap above the noise before: None, not NaN or infinity.
        assert_eq!(noise_corrected_shrinkage_pct(1.0, 0.5, 1.0), None);
        assert_eq!(noise_corrected_shrinkage_pct(0.8, 0.5, 1.0), None);
        assert_eq!(noise_corrected_shrinkage_pct(2.0, f64::INFINITY, 1.0), None);
    }
}
