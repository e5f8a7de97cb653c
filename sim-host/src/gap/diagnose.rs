//! The diagnosis of a recorded flight: which unmodelled effects explain where it departs from
//! the nominal model, how far the gap shrinks once they are added, checked on held-out data.
//!
//! 1. Align the log (launch, clock offset, gaps, pad noise floor: [`super::align`]).
//! 2. Fly the nominal model and find where the residuals are significant
//!    ([`super::residuals`]).
//! 3. Fit every candidate effect (Levenberg-Marquardt, [`super::fit`]) with the launch-time
//!    refinement as a nuisance parameter, rank them by BIC with an effective sample count, add
//!    the best while its gain exceeds a threshold, and group candidates the data cannot tell
//!    apart.
//! 4. Residual RMS per channel and phase before and after, the shrinkage S and the
//!    noise-corrected S*.
//! 5. Refit on part of the data and evaluate on the rest.
use super::align::{align, AlignConfig, Alignment};
use super::effects::{EffectName, Scenario};
use super::fit::{fit, Param};
use super::log::{Channel, FlightLog, Stream};
use super::plots::ChannelSeries;
use super::predict::{fly_truths, SuiteErrors, Truths};
use super::residuals::{self, Phase, Phases};
use super::synth::{butterworth2_delay_s, imu_rate_hz};
use crate::model::sim::SiteConfig;
use crate::model::vehicle::VehicleConfig;
use serde::Serialize;
use std::cell::RefCell;
use std::rc::Rc;

/// Tuning of the diagnosis (documented defaults; `diagnose-bench` measured them).
#[derive(Clone, Debug)]
pub struct DiagnoseConfig {
    /// RK4 rate of the fitted model (the generator of synthetic logs flies finer). Under thrust
    /// [`super::predict`] sub-steps 4 to 8 times finer (at 500 Hz throughout, the pitch-over
    /// after an inclined rail is off enough to look like rail friction), and in a slow coast
    /// it takes double steps ([`super::predict::StepSchedule::FITTING`]).
    pub fit_rate_hz: f64,
    /// Data after apogee + this are not fitted (the fall is dominated by what the model does
    /// not try to capture: tumbling, the ground).
    pub fit_after_apogee_s: f64,
    /// Fitted from this long before launch (the pad shows sensor biases).
    pub fit_before_launch_s: f64,
    /// An effect is added when BIC drops by more than this.
    pub bic_threshold: f64,
    /// Candidates within this BIC (or this fraction of the best's gain) of the best cannot be
    /// told apart.
    pub indistinguishable_bic: f64,
    pub indistinguishable_frac: f64,
    /// At most this many effects are added.
    pub max_effects: usize,
    /// An effect must remove at least this fraction of the residual variance left above the
    /// noise floor.
    pub min_gain_frac: f64,
    /// The same for the effects after the first (what is left after the first is mostly
    /// the second effect plus the fitted model's own fidelity limits).
    pub min_gain_frac_later: f64,
    /// ...or at least this fraction of the excess in one channel.
    pub min_channel_gain_frac_later: f64,
    /// Streams faster than this are thinned (every n-th sample) for the fit.
    pub max_rate_hz: f64,
    /// After the first round every remaining candidate is fitted with the effects so far
    /// held; only this many of the strongest are then refitted jointly.
    pub shortlist: usize,
    /// The first round screens every candidate with the nominal's calibration nuisance held;
    /// this many of the strongest are then fitted with it free.
    pub shortlist_first: usize,
    /// Model-error floor added in quadrature to each stream's pad noise in the fit weights:
    /// the nominal model is not exact even without effects (integration, sub-models).
    pub floor_accel_mps2: f64,
    pub floor_gyro_radps: f64,
    pub floor_mag_ut: f64,
    pub floor_baro_pa: f64,
    /// IMU samples this close to launch, water-out and the end of thrust are not fitted.
    pub transient_s: f64,
    /// The logger's IMU anti-alias low-pass (a second-order Butterworth) as a fraction of the
    /// IMU's sample rate (0.25: a quarter, as `synth` and common loggers have it; 0: none,
    /// e.g. a HIL `RUN.csv`). The fitted model flies far below its cut-off, where the filter
    /// is a pure delay: its group delay `sqrt(2) / (2 pi f_c)` is added to the IMU's latency.
    pub imu_anti_alias_fraction: f64,
    /// MINPACK's patience per fit: at most `max_iterations (k + 1)` residual evaluations
    /// besides the Jacobians (k parameters; a Jacobian flies the model once per physical
    /// parameter).
    pub max_iterations: usize,
    /// The same for the conditional screen of the rounds after the first (it only ranks the
    /// candidates; the strongest are then refitted with `max_iterations`), in units of the
    /// parameter count of the fit with the nuisance free (a screen holds most of it). A real
    /// cap of as many Jacobians instead cost pairs (30/50 against 40/50 named) and saved no
    /// time (BENCHMARKS.md).
    pub screen_iterations: usize,
    pub align: AlignConfig,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        DiagnoseConfig {
            fit_rate_hz: 250.0,
            fit_after_apogee_s: 1.0,
            fit_before_launch_s: 1.0,
            bic_threshold: 20.0,
            indistinguishable_bic: 10.0,
            indistinguishable_frac: 0.1,
            max_effects: 3,
            shortlist: 3,
            shortlist_first: 4,
            max_rate_hz: 250.0,
            min_gain_frac: 0.2,
            min_gain_frac_later: 0.1,
            min_channel_gain_frac_later: 0.5,
            floor_accel_mps2: 0.05,
            floor_gyro_radps: 0.005,
            floor_mag_ut: 0.2,
            floor_baro_pa: 2.0,
            transient_s: 0.03,
            imu_anti_alias_fraction: 0.25,
            max_iterations: 12,
            screen_iterations: 4,
            align: AlignConfig::default(),
        }
    }
}

/// One usable sample of a stream, in time since launch.
#[derive(Clone, Copy, Debug)]
struct Sample {
    stream: Stream,
    t_s: f64,
    y: [f64; 3],
    /// Fit weight per channel (1 / sqrt(noise^2 + floor^2)); 0 excludes (clipped, missing).
    w: [f64; 3],
    /// 1 / noise per channel, for the noise-normalised residuals of S*.
    inv_noise: [f64; 3],
    phase: Phase,
}

/// A set of effects with their parameter values.
pub type EffectSet = Vec<(EffectName, Vec<f64>)>;

type TruthKey = (VehicleConfig, SiteConfig, [f64; 2]);

pub(crate) struct Engine<'a> {
    base: &'a Scenario,
    samples: Vec<Sample>,
    cfg: &'a DiagnoseConfig,
    t_end_s: f64,
    cache: RefCell<Vec<(TruthKey, Rc<Truths>)>>,
    flights: RefCell<usize>,
    /// The IMU anti-alias filter's group delay (added to the IMU's latency).
    imu_filter_delay_s: f64,
}

/// Which samples a residual vector covers.
#[derive(Clone, Copy)]
pub(crate) enum Subset {
    All,
    Streams(&'static [Stream]),
    Before(f64),
    After(f64),
    StreamsExcept(Stream),
    /// One channel (axis) of one stream.
    Channel(Stream, usize),
}

impl Subset {
    fn has(&self, s: &Sample) -> bool {
        match *self {
            Subset::All => true,
            Subset::Streams(v) => v.contains(&s.stream),
            Subset::StreamsExcept(x) => s.stream != x,
            Subset::Before(t) => s.t_s < t,
            Subset::After(t) => s.t_s >= t,
            Subset::Channel(x, _) => s.stream == x,
        }
    }

    /// Whether channel `k` of a sample in the subset is in it.
    fn has_channel(&self, k: usize) -> bool {
        !matches!(*self, Subset::Channel(_, c) if c != k)
    }
}

impl Engine<'_> {
    /// The deterministic sensor errors a scenario carries, plus its log-side latency and the
    /// IMU anti-alias filter's delay.
    fn suite_errors(&self, sc: &Scenario) -> SuiteErrors {
        let mut e = SuiteErrors::from_config(&sc.sensors);
        let imu_delay_s = sc.latency_s + self.imu_filter_delay_s;
        e.accel.latency_s += imu_delay_s;
        e.gyro.latency_s += imu_delay_s;
        e
    }

    fn scenario(
        &self,
        set: &[(EffectName, Vec<f64>)],
        nuisance: &[f64],
    ) -> Result<Scenario, String> {
        let mut sc = self.base.clone();
        apply_nuisance(nuisance, &mut sc);
        for (e, p) in set {
            e.apply(&full_values(*e, p), &mut sc)?;
        }
        Ok(sc)
    }

    fn truths(&self, sc: &Scenario) -> Result<Rc<Truths>, String> {
        let key = (
            sc.vehicle.clone(),
            sc.site.clone(),
            sc.sensors.imu_offset_yz_m,
        );
        if let Some((_, t)) = self.cache.borrow().iter().find(|(k, _)| *k == key) {
            return Ok(t.clone());
        }
        let vehicle = sc.build_vehicle()?;
        *self.flights.borrow_mut() += 1;
        let t = Rc::new(fly_truths(
            vehicle,
            &sc.site,
            &sc.sensors,
            self.cfg.fit_rate_hz,
            self.t_end_s,
        )?);
        let mut c = self.cache.borrow_mut();
        if c.len() >= 8 {
            c.remove(0);
        }
        c.push((key, t.clone()));
        Ok(t)
    }

    /// Raw residuals (log minus model) of the samples in `subset` for a scenario, with the
    /// log's launch at the alignment's + `tau_s`: (sample index, channel index, residual).
    /// The magnetometer's and barometer's constant offsets are profiled out (their hard iron
    /// and absolute accuracy are unknown and not effects; only their changes carry
    /// information).
    fn raw_residuals(
        &self,
        sc: &Scenario,
        tau_s: f64,
        subset: Subset,
    ) -> Option<Vec<(usize, usize, f64)>> {
        let tr = self.truths(sc).ok()?;
        let e = self.suite_errors(sc);
        let mut out = Vec::with_capacity(self.samples.len() * 3);
        // Weighted sums per (stream, channel) for the offsets.
        let mut sum = [[0.0f64; 3]; 4];
        let mut wsum = [[0.0f64; 3]; 4];
        for (i, s) in self
            .samples
            .iter()
            .enumerate()
            .filter(|(_, s)| subset.has(s))
        {
            let p = tr.reading(s.stream, &e, s.t_s - tau_s - sc.time_offset_s);
            for k in 0..s.stream.channels().len() {
                if s.w[k] > 0.0 && subset.has_channel(k) {
                    let r = s.y[k] - p[k];
                    out.push((i, k, r));
                    let w2 = s.w[k] * s.w[k];
                    sum[s.stream as usize][k] += w2 * r;
                    wsum[s.stream as usize][k] += w2;
                }
            }
        }
        for (i, k, r) in out.iter_mut() {
            let st = self.samples[*i].stream;
            if matches!(st, Stream::Mag | Stream::Baro) && wsum[st as usize][*k] > 0.0 {
                *r -= sum[st as usize][*k] / wsum[st as usize][*k];
            }
        }
        Some(out)
    }

    /// Residuals (fit-weighted, or noise-normalised) of the samples in `subset` for a
    /// scenario.
    pub(crate) fn residuals_of(
        &self,
        sc: &Scenario,
        tau_s: f64,
        subset: Subset,
        noise_units: bool,
    ) -> Option<Vec<f64>> {
        let raw = self.raw_residuals(sc, tau_s, subset)?;
        Some(
            raw.into_iter()
                .map(|(i, k, r)| {
                    let s = &self.samples[i];
                    r * if noise_units { s.inv_noise[k] } else { s.w[k] }
                })
                .collect(),
        )
    }

    /// The same for a fitted set.
    fn residuals(&self, fs: &FittedSet, subset: Subset, noise_units: bool) -> Option<Vec<f64>> {
        let sc = self.scenario(&fs.effects, &fs.nuisance).ok()?;
        self.residuals_of(&sc, fs.tau_s, subset, noise_units)
    }

    /// Per channel (stream and axis) with residuals above the noise (RMS over 1.5 noise
    /// units) under the current model (raw residuals `cur`): the fraction of that channel's
    /// excess residual variance that a candidate (raw residuals `cand`, over the same
    /// samples) removes. The largest over the channels (0 when none is above the noise).
    fn best_channel_gain(&self, cur: &[(usize, usize, f64)], cand: &[(usize, usize, f64)]) -> f64 {
        if cur.len() != cand.len() {
            return 0.0;
        }
        // [stream][axis]: (n, sum r^2 under cur, under cand), in noise units.
        let mut acc = [[(0usize, 0.0f64, 0.0f64); 3]; 4];
        for ((i, k, ra), (_, _, rb)) in cur.iter().zip(cand) {
            let smp = &self.samples[*i];
            let u = smp.inv_noise[*k];
            let c = &mut acc[smp.stream as usize][*k];
            c.0 += 1;
            c.1 += (ra * u).powi(2);
            c.2 += (rb * u).powi(2);
        }
        acc.iter()
            .flatten()
            .filter(|(n, ss, _)| *n > 0 && *ss / *n as f64 > 1.5 * 1.5)
            .map(|(n, ss_a, ss_b)| {
                let excess = ss_a - *n as f64;
                (ss_a - ss_b) / excess
            })
            .fold(0.0, f64::max)
    }

    /// Noise-normalised RMS of raw residuals (1 = at the noise floor).
    fn noise_rms(&self, raw: &[(usize, usize, f64)]) -> f64 {
        if raw.is_empty() {
            return 0.0;
        }
        let ss: f64 = raw
            .iter()
            .map(|(i, k, r)| (r * self.samples[*i].inv_noise[*k]).powi(2))
            .sum();
        (ss / raw.len() as f64).sqrt()
    }

    /// Raw residuals of a fitted set over all samples (`None` when it cannot be flown).
    fn raw_of(&self, set: &FittedSet) -> Option<Vec<(usize, usize, f64)>> {
        self.scenario(&set.effects, &set.nuisance)
            .ok()
            .and_then(|sc| self.raw_residuals(&sc, set.tau_s, Subset::All))
    }

    /// Fit-weighted residuals from raw ones (what the fit minimises).
    fn weighted(&self, raw: &[(usize, usize, f64)]) -> Vec<f64> {
        raw.iter()
            .map(|(i, k, r)| r * self.samples[*i].w[*k])
            .collect()
    }

    /// Fit `params` (turned into a scenario by `make`) and the launch refinement on
    /// `subset`: (the fit, with the refinement last).
    pub(crate) fn fit_scenario(
        &self,
        params: Vec<Param>,
        make: &dyn Fn(&[f64]) -> Option<Scenario>,
        subset: Subset,
        inflation: f64,
    ) -> Option<super::fit::Fit> {
        self.fit_scenario_with(params, make, subset, inflation, self.cfg.max_iterations)
    }

    /// [`Self::fit_scenario`] with at most `max_iterations` Levenberg-Marquardt iterations.
    fn fit_scenario_with(
        &self,
        mut params: Vec<Param>,
        make: &dyn Fn(&[f64]) -> Option<Scenario>,
        subset: Subset,
        inflation: f64,
        max_iterations: usize,
    ) -> Option<super::fit::Fit> {
        let k = params.len();
        params.push(Param::new("launch_shift_s", 0.0, 0.02, -0.2, 0.2));
        let f = |p: &[f64]| self.residuals_of(&make(&p[..k])?, p[k], subset, false);
        fit(&f, &params, inflation, max_iterations)
    }

    /// Fit the parameters of `effects` (all free, starting at `start` when given, else at
    /// their priors) and the launch refinement, on `subset`.
    fn fit_set(
        &self,
        effects: &[EffectName],
        start: Option<&FittedSet>,
        subset: Subset,
    ) -> Option<FittedSet> {
        self.fit_set_holding(None, false, effects, start, subset, self.cfg.max_iterations)
    }

    /// One effect alone on every sample, from `nom`, as a screen: with the calibration
    /// nuisance of `nom` held (but what the effect mirrors). Every candidate of the first
    /// round is screened so; the strongest are then fitted with the nuisance free from there.
    /// The effect that drives the roll (`fin_misalignment`) is also fitted to the gyro's roll
    /// axis alone first and then to everything from there, and the better of that and the
    /// direct fit is kept: the roll rate grows steadily with the fin offset, but what turns
    /// with the roll angle (the magnetometer, the lateral gyro and accelerometer axes on an
    /// inclined rail) wraps, and a direct fit can stop where those phases match at the wrong
    /// rate (docs/gap-diagnosis.md).
    fn screen_single(&self, e: EffectName, nom: &FittedSet) -> Option<FittedSet> {
        let fit = |start: Option<&FittedSet>, subset| {
            // Only the effect's own parameters (from `start` when it has them) are freed.
            self.fit_set_holding(
                Some(nom),
                true,
                &[e],
                start,
                subset,
                self.cfg.max_iterations,
            )
        };
        let direct = fit(Some(nom), Subset::All);
        if e != EffectName::FinMisalignment {
            return direct;
        }
        let staged = fit(Some(nom), Subset::Channel(Stream::Gyro, 0))
            .and_then(|g| fit(Some(&g), Subset::All));
        match (direct, staged) {
            (Some(d), Some(s)) => Some(if s.objective() < d.objective() { s } else { d }),
            (d, s) => d.or(s),
        }
    }

    /// The calibration nuisance and launch refinement of `fs` refitted with its effects held:
    /// what a screen then holds (a joint fit can stop with the nuisance short of its optimum,
    /// and a candidate screened against that would take the slack). No flight: the effects do
    /// not change. `fs` itself when the refit is no better.
    fn polish(&self, fs: &FittedSet) -> FittedSet {
        match self.fit_set_holding(
            Some(fs),
            false,
            &[],
            Some(fs),
            Subset::All,
            self.cfg.max_iterations,
        ) {
            Some(p) if p.objective() < fs.objective() => p,
            _ => fs.clone(),
        }
    }

    /// [`Self::fit_set`] with the effects of `hold` kept at its values (they and their
    /// sigmas are carried into the result, their parameters counted in its `k`), and with
    /// `hold_nuisance` its calibration nuisance too: the conditional fit that screens a
    /// candidate against what is already explained. Holding the 15 nuisance parameters (all
    /// but those the candidate mirrors, [`mirrored_nuisance`]) makes a screen's Jacobian one
    /// column per candidate parameter plus the launch shift instead of 16 more; the
    /// shortlisted candidates are then refitted with everything free.
    fn fit_set_holding(
        &self,
        hold: Option<&FittedSet>,
        hold_nuisance: bool,
        effects: &[EffectName],
        start: Option<&FittedSet>,
        subset: Subset,
        max_iterations: usize,
    ) -> Option<FittedSet> {
        let held_nuisance = hold.filter(|_| hold_nuisance).map(|h| h.nuisance.clone());
        let start_nuisance = start.map(|s| s.nuisance.as_slice());
        let start = start.map(|s| &s.effects);
        let mut params: Vec<Param> = Vec::new();
        let mut sizes = Vec::new();
        for e in effects {
            let mut ps: Vec<Param> = fit_params(*e);
            if let Some(st) = start.and_then(|s| s.iter().find(|(n, _)| n == e)) {
                for (p, v) in ps.iter_mut().zip(&st.1) {
                    // Start from the earlier fit: move the prior's centre there for the
                    // search, then judge against the true prior below.
                    p.prior_mean = *v;
                }
            }
            sizes.push(ps.len());
            params.extend(ps);
        }
        let k: usize = sizes.iter().sum();
        // The nuisance parameters fitted: all, or (held) those the effects mirror.
        let free_nuisance: Vec<usize> = match &held_nuisance {
            None => (0..NUISANCE).collect(),
            Some(_) => effects.iter().flat_map(|e| mirrored_nuisance(*e)).collect(),
        };
        let start_nuisance = held_nuisance
            .as_deref()
            .or(start_nuisance)
            .unwrap_or(&[0.0; NUISANCE]);
        let all_nuisance = nuisance_params();
        for i in &free_nuisance {
            let mut p = all_nuisance[*i].clone();
            p.prior_mean = start_nuisance[*i];
            params.push(p);
        }
        let n_free = params.len();
        let held: EffectSet = hold.map(|h| h.effects.clone()).unwrap_or_default();
        let split = |p: &[f64]| -> EffectSet {
            let mut set = held.clone();
            let mut i = 0;
            for (e, n) in effects.iter().zip(&sizes) {
                set.push((*e, p[i..i + n].to_vec()));
                i += n;
            }
            set
        };
        let start_nuisance = start_nuisance.to_vec();
        let nuisance_of = |p: &[f64]| -> Vec<f64> {
            let mut n = start_nuisance.clone();
            for (j, i) in free_nuisance.iter().enumerate() {
                n[*i] = p[k + j];
            }
            n
        };
        let make = |p: &[f64]| self.scenario(&split(p), &nuisance_of(p)).ok();
        // MINPACK's patience counts evaluations in units of (parameters + 1): with the nuisance
        // held, the same patience would be a real cap (a capped screen lost pairs,
        // BENCHMARKS.md), so it keeps the budget of the fit with the nuisance free.
        let patience = max_iterations * (k + NUISANCE + 2) / (n_free + 2);
        let r = self.fit_scenario_with(params, &make, subset, 1.0, patience)?;
        let set = split(&r.params[..k]);
        let nuisance = nuisance_of(&r.params);
        let tau = r.params[n_free];
        // Honest uncertainties: inflated by the misfit per sample and by the residuals'
        // correlation (n / n_eff).
        let r_fit = self.residuals_of(&make(&r.params[..n_free])?, tau, subset, false)?;
        let misfit = (r.chi2_data / r_fit.len().max(1) as f64).max(1.0);
        let infl = (misfit / effective_fraction(&r_fit)).sqrt();
        let mut sigma: Vec<Vec<f64>> = hold.map(|h| h.sigma.clone()).unwrap_or_default();
        sigma.extend(
            split(&r.sigma[..k])
                .into_iter()
                .skip(held.len())
                .map(|(_, s)| s.into_iter().map(|x| x * infl).collect::<Vec<f64>>()),
        );
        // Judge the priors at their true centres (the search may have moved them).
        let chi2_prior: f64 = set
            .iter()
            .flat_map(|(e, v)| fit_params(*e).into_iter().zip(v.clone()))
            .map(|(p, v)| ((v - p.prior_mean) / p.prior_sigma).powi(2))
            .sum::<f64>()
            + nuisance_params()
                .iter()
                .zip(&nuisance)
                .map(|(p, v)| ((v - p.prior_mean) / p.prior_sigma).powi(2))
                .sum::<f64>();
        let sc = self.scenario(&set, &nuisance).ok()?;
        let n = self.residuals_of(&sc, tau, subset, false)?.len();
        Some(FittedSet {
            nuisance,
            effects: set,
            sigma,
            tau_s: tau,
            chi2: r.chi2_data,
            chi2_prior,
            n,
            k: k + hold.map_or(0, |h| h.k),
        })
    }
}

/// Number of nuisance parameters every model carries.
const NUISANCE: usize = 15;

/// The nuisance parameters ([`nuisance_params`]) an effect mirrors (the same reading error
/// within the calibration's tolerance): a screen that holds the nuisance frees these with the
/// candidate, or the candidate takes their share too and looks larger than it is.
fn mirrored_nuisance(e: EffectName) -> std::ops::Range<usize> {
    match e {
        EffectName::AccelBias => 0..3,
        EffectName::AccelScale => 3..6,
        EffectName::SensorMisalignment => 6..9,
        _ => 0..0,
    }
}

/// The IMU's calibration residuals every model carries as nuisance parameters with the
/// calibrated tolerances as priors (accelerometer bias 0.02 m/s^2, scale 0.2 %, misalignment
/// 0.1 deg per axis; gyro bias 0.1 deg/s, scale 0.5 %), bounded at three sigmas: an effect is
/// only found where the data need more than the calibration leaves.
fn nuisance_params() -> Vec<Param> {
    let mut v = Vec::new();
    for a in ["x", "y", "z"] {
        v.push(Param::new(
            &format!("cal_bias_{a}_mps2"),
            0.0,
            0.02,
            -0.06,
            0.06,
        ));
    }
    for a in ["x", "y", "z"] {
        v.push(Param::new(
            &format!("cal_scale_{a}"),
            0.0,
            0.002,
            -0.006,
            0.006,
        ));
    }
    for a in ["x", "y", "z"] {
        let m = 0.1f64.to_radians();
        v.push(Param::new(
            &format!("cal_misalignment_{a}_rad"),
            0.0,
            m,
            -3.0 * m,
            3.0 * m,
        ));
    }
    let gb = 0.1f64.to_radians();
    for a in ["x", "y", "z"] {
        v.push(Param::new(
            &format!("cal_gyro_bias_{a}_radps"),
            0.0,
            gb,
            -3.0 * gb,
            3.0 * gb,
        ));
    }
    for a in ["x", "y", "z"] {
        v.push(Param::new(
            &format!("cal_gyro_scale_{a}"),
            0.0,
            0.005,
            -0.015,
            0.015,
        ));
    }
    v
}

fn apply_nuisance(n: &[f64], sc: &mut Scenario) {
    if n.len() < NUISANCE || n.iter().all(|x| *x == 0.0) {
        return;
    }
    let a = &mut sc.sensors.accel;
    for (b, d) in a.bias.iter_mut().zip(&n[0..3]) {
        *b += d;
    }
    let g = a.scale();
    a.scale_factor_ppm = None;
    a.scale_factor = Some([g.x * (1.0 + n[3]), g.y * (1.0 + n[4]), g.z * (1.0 + n[5])]);
    let r = nalgebra::Rotation3::new(nalgebra::Vector3::new(n[6], n[7], n[8]));
    a.turn(&r.matrix().transpose());
    let g = &mut sc.sensors.gyro;
    for (b, d) in g.bias.iter_mut().zip(&n[9..12]) {
        *b += d;
    }
    let s = g.scale();
    g.scale_factor_ppm = None;
    g.scale_factor = Some([
        s.x * (1.0 + n[12]),
        s.y * (1.0 + n[13]),
        s.z * (1.0 + n[14]),
    ]);
}

/// A fitted set of effects.
#[derive(Clone, Debug)]
struct FittedSet {
    effects: EffectSet,
    /// The calibration-tolerance nuisance parameters ([`nuisance_params`]).
    nuisance: Vec<f64>,
    sigma: Vec<Vec<f64>>,
    tau_s: f64,
    chi2: f64,
    chi2_prior: f64,
    n: usize,
    k: usize,
}

impl FittedSet {
    /// What the fit minimised: the data's chi-square plus the priors' penalty.
    fn objective(&self) -> f64 {
        self.chi2 + self.chi2_prior
    }

    /// BIC with an effective sample count: `f chi2 + k ln(f n)` (f = n_eff / n), plus the
    /// priors' penalty.
    fn bic(&self, f_eff: f64) -> f64 {
        f_eff * self.chi2 + self.chi2_prior + self.k as f64 * (f_eff * self.n as f64).max(1.0).ln()
    }
}

/// Lag-1 autocorrelation per channel run, pooled: `n_eff / n = (1 - rho) / (1 + rho)`.
pub(crate) fn effective_fraction(r: &[f64]) -> f64 {
    if r.len() < 3 {
        return 1.0;
    }
    let m = r.iter().sum::<f64>() / r.len() as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for w in r.windows(2) {
        num += (w[0] - m) * (w[1] - m);
    }
    for x in r {
        den += (x - m).powi(2);
    }
    if den <= 0.0 {
        return 1.0;
    }
    let rho = (num / den).clamp(0.0, 0.99);
    ((1.0 - rho) / (1.0 + rho)).clamp(0.005, 1.0)
}

/// RMS of a residual vector.
pub(crate) fn rms(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt()
}

pub(crate) use super::residuals::{
    noise_corrected_shrinkage_pct as shrinkage_star_pct, shrinkage_pct,
};

// ---- the report ----

#[derive(Clone, Debug, Serialize)]
pub struct GapOut {
    pub stream: String,
    pub t_start_s: f64,
    pub t_end_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct WhereOut {
    pub channel: String,
    pub phase: String,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub rms: f64,
    pub noise_rms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParamOut {
    pub name: String,
    pub unit: String,
    pub value: f64,
    pub sigma: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct EffectOut {
    pub name: String,
    pub params: Vec<ParamOut>,
    /// BIC of the nominal (or the model before this step) minus BIC with this effect.
    pub delta_bic: f64,
    /// Noise-corrected shrinkage S* over all fitted samples with this effect alone.
    pub shrinkage_pct: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct StepOut {
    pub added: String,
    /// Noise-normalised residual RMS over all fitted samples after this step (1 = at the
    /// noise floor).
    pub rms_noise: f64,
    pub delta_bic: f64,
    pub shrinkage_pct: Option<f64>,
    pub params: Vec<ParamOut>,
}

/// One candidate of a forward-selection round.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateOut {
    pub name: String,
    /// BIC gain over the effects already added (positive: better).
    pub delta_bic: f64,
    /// The fitted magnitude over the effect's materiality threshold (>= 1: material).
    pub magnitude_ratio: f64,
    /// Fraction of the residual variance above the noise floor that it removes.
    pub gain_frac: f64,
    /// The largest such fraction in one channel (rounds after the first).
    pub channel_gain_frac: f64,
    /// `added`, `indistinguishable` (from the one added), `not significant`, `not material`,
    /// `too small a gain`, or `weaker`.
    pub verdict: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct ChannelPhaseOut {
    pub channel: String,
    pub phase: String,
    pub n: usize,
    pub noise_rms: Option<f64>,
    pub rms_before: f64,
    pub rms_after: f64,
    pub shrinkage_pct: Option<f64>,
    pub shrinkage_star_pct: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct HeldOutOut {
    pub fit_on: String,
    pub evaluated_on: String,
    pub shrinkage_pct: Option<f64>,
}

/// The whole diagnosis (`diagnose --json` prints this object).
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub launch_time_s: f64,
    pub gaps: Vec<GapOut>,
    #[serde(rename = "where")]
    pub where_: Vec<WhereOut>,
    /// Every candidate fitted alone against the nominal, best first.
    pub effects: Vec<EffectOut>,
    /// The effects added, in order.
    pub selected: Vec<String>,
    /// Each forward-selection step.
    pub steps: Vec<StepOut>,
    /// Every candidate of every forward-selection round, with the verdict that kept it out
    /// or let it in (why an effect was not added).
    pub rounds: Vec<Vec<CandidateOut>>,
    /// Noise-corrected shrinkage S* of all fitted samples with the selected effects.
    pub shrinkage_pct: Option<f64>,
    pub channels: Vec<ChannelPhaseOut>,
    pub held_out: Vec<HeldOutOut>,
    pub indistinguishable: Vec<Vec<String>>,
    /// Noise-normalised residual RMS of the nominal model.
    pub rms_noise_nominal: f64,
    /// Model flights the diagnosis flew.
    pub flights: usize,
}

fn param_out(e: EffectName, v: &[f64], s: &[f64]) -> Vec<ParamOut> {
    fitted(e)
        .iter()
        .zip(v.iter().zip(s))
        .map(|(i, (v, s))| ParamOut {
            name: e.params()[*i].key.to_string(),
            unit: e.params()[*i].unit.to_string(),
            value: *v,
            sigma: *s,
        })
        .collect()
}

/// The parameters of an effect the fit frees (indices into [`EffectName::params`]); the rest
/// stay neutral: the turbulence intensity (a realisation cannot be fitted, only its mean
/// wind shows) and the clock offset (the alignment and the launch refinement find it).
pub fn fitted(e: EffectName) -> Vec<usize> {
    (0..e.params().len())
        .filter(|i| !matches!(e.params()[*i].key, "w20_mps" | "clock_offset_s"))
        .collect()
}

/// The fit's priors and bounds of an effect's freed parameters: the catalogue's prior, bounds
/// at 8 prior sigmas and where the parameter stops being physical.
pub fn fit_params(e: EffectName) -> Vec<Param> {
    fitted(e)
        .into_iter()
        .map(|i| {
            let p = &e.params()[i];
            let (mut lo, mut hi) = (
                p.prior_mean - 8.0 * p.prior_sigma,
                p.prior_mean + 8.0 * p.prior_sigma,
            );
            match p.key {
                "mu" | "latency_s" => lo = lo.max(0.0),
                "scale" | "cd_scale" | "p0_scale" => lo = lo.max(0.05),
                _ => {}
            }
            if p.key == "cd_scale" {
                hi = hi.min(1.2);
            }
            Param::new(p.key, p.prior_mean, p.prior_sigma, lo, hi)
        })
        .collect()
}

/// All of an effect's parameter values from the freed ones (the rest neutral).
pub fn full_values(e: EffectName, v: &[f64]) -> Vec<f64> {
    let mut all = e.neutral();
    for (i, x) in fitted(e).into_iter().zip(v) {
        all[i] = *x;
    }
    all
}

/// The smallest magnitude of each effect the diagnosis reports (docs/gap-diagnosis.md): below
/// it an effect is within what calibrated sensors and the model's own fidelity leave
/// (accelerometer bias 0.02 m/s^2, scale 0.2 %, misalignment 0.1 deg per axis), and it is not
/// worth acting on. About half the bottom of each synthetic range (docs/gap-effects.md).
pub fn materiality(e: EffectName) -> f64 {
    match e {
        EffectName::ThrustCurve => 0.015,
        EffectName::Wind => 0.7,
        EffectName::CgOffset => 0.001,
        EffectName::ThrustMisalignment => 0.3,
        EffectName::FinMisalignment => 0.3,
        EffectName::Drag => 0.05,
        EffectName::AccelBias => 0.05,
        EffectName::AccelScale => 0.006,
        EffectName::SensorMisalignment => 0.4,
        EffectName::TimeOffset => 0.025,
        EffectName::RailFriction => 0.05,
    }
}

/// An effect's magnitude in the units of [`materiality`]: the largest departure of a scale
/// from 1, or the norm of a vector's departure from neutral, counting only the parameters
/// the data determine (departures of more than two of their sigmas).
pub fn magnitude(e: EffectName, v: &[f64], sigma: &[f64]) -> f64 {
    let neutral: Vec<f64> = fitted(e).iter().map(|i| e.neutral()[*i]).collect();
    let d: Vec<f64> = v
        .iter()
        .zip(&neutral)
        .zip(sigma)
        .map(|((x, n), s)| if (x - n).abs() > 2.0 * s { x - n } else { 0.0 })
        .collect();
    match e {
        EffectName::ThrustCurve | EffectName::AccelScale => {
            d.iter().fold(0.0f64, |m, x| m.max(x.abs()))
        }
        _ => d.iter().map(|x| x * x).sum::<f64>().sqrt(),
    }
}

/// Whether an effect can show in this log of this scenario at all.
fn applicable(e: EffectName, sc: &Scenario, log: &FlightLog) -> bool {
    match e {
        EffectName::RailFriction => sc.site.rail_elevation_deg < 89.0,
        EffectName::FinMisalignment => sc.vehicle.fins.is_some(),
        EffectName::ThrustMisalignment => sc.vehicle.tvc.is_none(),
        EffectName::ThrustCurve => matches!(
            sc.vehicle.propulsion,
            crate::model::propulsion::PropulsionConfig::Water(_)
                | crate::model::propulsion::PropulsionConfig::WaterThesis(_)
        ),
        // The IMU's latency shows only against a stream that does not share it.
        EffectName::TimeOffset => log
            .streams
            .iter()
            .any(|s| matches!(s.stream, Stream::Baro | Stream::Mag) && !s.is_empty()),
        _ => true,
    }
}

fn channel_of(stream: Stream, k: usize) -> Channel {
    stream.channels()[k]
}

/// Diagnose a log against a nominal scenario.
pub fn diagnose(
    log: &FlightLog,
    nominal: &Scenario,
    cfg: &DiagnoseConfig,
) -> Result<Diagnosis, String> {
    diagnose_with_series(log, nominal, cfg).map(|d| d.0)
}

/// [`diagnose`], plus each channel's residuals before and after (for the plots) and the
/// nominal phases.
pub fn diagnose_with_series(
    log: &FlightLog,
    nominal: &Scenario,
    cfg: &DiagnoseConfig,
) -> Result<(Diagnosis, Vec<ChannelSeries>, Phases), String> {
    let (al, phases, apogee_s, eng) = prepare(log, nominal, cfg)?;

    // Nominal, with only the launch refinement.
    let nom = eng
        .fit_set(&[], None, Subset::All)
        .ok_or("the nominal model cannot be flown")?;
    let r_nom = eng.residuals(&nom, Subset::All, false).unwrap_or_default();
    let f_eff = effective_fraction(&r_nom);
    let noise_nom = eng.residuals(&nom, Subset::All, true).unwrap_or_default();
    let rms_nom = rms(&noise_nom);

    // Round 1: every candidate alone, screened with the nominal's calibration held; the
    // strongest are then fitted with everything free from there (the rest keep their screen:
    // a conditional fit, whose gain is a lower bound).
    let mut singles: Vec<(FittedSet, f64)> = Vec::new();
    for e in EffectName::ALL {
        if !applicable(e, nominal, log) {
            continue;
        }
        if let Some(fs) = eng.screen_single(e, &nom) {
            let d = nom.bic(f_eff) - fs.bic(f_eff);
            singles.push((fs, d));
        }
    }
    singles.sort_by(|a, b| b.1.total_cmp(&a.1));
    for (fs, d) in singles.iter_mut().take(cfg.shortlist_first) {
        let e = fs.effects[0].0;
        if let Some(full) = eng.fit_set(&[e], Some(fs), Subset::All) {
            if full.objective() < fs.objective() {
                *d = nom.bic(f_eff) - full.bic(f_eff);
                *fs = full;
            }
        }
    }
    singles.sort_by(|a, b| b.1.total_cmp(&a.1));
    let star_of = |fs: &FittedSet| -> Option<f64> {
        let r = eng.residuals(fs, Subset::All, true)?;
        shrinkage_star_pct(rms_nom, rms(&r), 1.0)
    };
    let effects_out: Vec<EffectOut> = singles
        .iter()
        .map(|(fs, d)| {
            let (e, v) = &fs.effects[0];
            EffectOut {
                name: e.as_str().to_string(),
                params: param_out(*e, v, &fs.sigma[0]),
                delta_bic: *d,
                shrinkage_pct: star_of(fs),
            }
        })
        .collect();

    // Forward selection.
    let mut current = nom.clone();
    let mut selected: Vec<EffectName> = Vec::new();
    let mut steps = Vec::new();
    let mut groups: Vec<Vec<String>> = Vec::new();
    let mut rounds: Vec<Vec<CandidateOut>> = Vec::new();
    while selected.len() < cfg.max_effects {
        // The current model's residuals, once per round (every candidate is judged
        // against them).
        if !selected.is_empty() {
            current = eng.polish(&current);
        }
        let raw_cur = eng.raw_of(&current);
        // The residuals' correlation after the effects so far (gusts leave long correlated
        // runs that must not count as independent evidence).
        let f_eff = if selected.is_empty() {
            f_eff
        } else {
            effective_fraction(&raw_cur.as_deref().map_or(Vec::new(), |r| eng.weighted(r)))
        };
        let switches = matches!(
            nominal.vehicle.propulsion,
            crate::model::propulsion::PropulsionConfig::WaterThesis(_)
        );
        let mut cands: Vec<(FittedSet, f64)> = Vec::new();
        if selected.is_empty() {
            cands = singles.clone();
        } else {
            // Screen every remaining candidate with the effects so far held at their values
            // (what is left to explain), then refit the strongest few jointly. Each starts
            // from its prior, not from its round-1 fit: that was fitted without the effects
            // selected since and can be far off (a drag scale of 0.13 bent to mimic a roll).
            let mut screened: Vec<(EffectName, FittedSet, f64)> = Vec::new();
            for e in EffectName::ALL {
                if selected.contains(&e) || !applicable(e, nominal, log) {
                    continue;
                }
                let Some(fs) = eng.fit_set_holding(
                    Some(&current),
                    true,
                    &[e],
                    None,
                    Subset::All,
                    cfg.screen_iterations,
                ) else {
                    continue;
                };
                let d = current.bic(f_eff) - fs.bic(f_eff);
                let (_, v) = fs.effects.last().expect("the candidate");
                let sg = fs.sigma.last().expect("its sigmas");
                let material = (e == EffectName::ThrustCurve && switches)
                    || magnitude(e, v, sg) >= materiality(e);
                if d > cfg.bic_threshold && material {
                    screened.push((e, fs, d));
                }
            }
            screened.sort_by(|a, b| b.2.total_cmp(&a.2));
            for (e, fs, _) in screened.into_iter().take(cfg.shortlist) {
                let mut set = selected.clone();
                set.push(e);
                // The joint refit, unless it ended worse than the conditional fit it started
                // from (a local minimum of the larger problem).
                let best = match eng.fit_set(&set, Some(&fs), Subset::All) {
                    Some(joint) if joint.bic(f_eff) < fs.bic(f_eff) => joint,
                    _ => fs,
                };
                let d = current.bic(f_eff) - best.bic(f_eff);
                cands.push((best, d));
            }
        }
        // Only effects of a material size compete (replacing the thesis' simplified thrust is
        // itself material), and only effects that close a real part of what is left above
        // the noise.
        let first_round = selected.is_empty();
        let min_gain_frac = if first_round {
            cfg.min_gain_frac
        } else {
            cfg.min_gain_frac_later
        };
        let rms_cur = raw_cur.as_deref().map_or(f64::NAN, |r| eng.noise_rms(r));
        let excess = rms_cur * rms_cur - 1.0;
        let mut round: Vec<(FittedSet, f64, CandidateOut)> = cands
            .into_iter()
            .map(|(fs, d)| {
                let (e, v) = fs.effects.last().expect("a candidate set has an effect");
                let s = fs.sigma.last().expect("one sigma row per effect");
                let magnitude_ratio = if *e == EffectName::ThrustCurve && switches {
                    f64::INFINITY
                } else {
                    magnitude(*e, v, s) / materiality(*e)
                };
                let raw = eng.raw_of(&fs);
                let r = raw.as_deref().map_or(f64::NAN, |r| eng.noise_rms(r));
                let gain_frac = (rms_cur * rms_cur - r * r) / excess;
                // After the first effect, one channel's worth of evidence is enough: what is
                // left elsewhere may be a gust realisation no effect can fit.
                let channel_gain_frac = match (first_round, &raw_cur, &raw) {
                    (false, Some(a), Some(b)) => eng.best_channel_gain(a, b),
                    _ => 0.0,
                };
                let enough = excess > 0.0
                    && (gain_frac >= min_gain_frac
                        || channel_gain_frac >= cfg.min_channel_gain_frac_later);
                let verdict = if d <= cfg.bic_threshold {
                    "not significant"
                } else if magnitude_ratio < 1.0 {
                    "not material"
                } else if !enough {
                    "too small a gain"
                } else {
                    "weaker"
                };
                let out = CandidateOut {
                    name: e.as_str().to_string(),
                    delta_bic: d,
                    magnitude_ratio,
                    gain_frac,
                    channel_gain_frac,
                    verdict: verdict.to_string(),
                };
                (fs, d, out)
            })
            .collect();
        round.sort_by(|a, b| b.1.total_cmp(&a.1));
        let best_i = round.iter().position(|c| c.2.verdict == "weaker");
        let Some(best_i) = best_i else {
            rounds.push(round.into_iter().map(|c| c.2).collect());
            break;
        };
        let (best, d_best) = (round[best_i].0.clone(), round[best_i].1);
        let margin = cfg
            .indistinguishable_bic
            .max(cfg.indistinguishable_frac * d_best);
        let name_of = |fs: &FittedSet| fs.effects.last().map(|(e, _)| *e);
        let mut group: Vec<String> = Vec::new();
        for (i, c) in round.iter_mut().enumerate() {
            if i == best_i {
                c.2.verdict = "added".to_string();
                group.push(c.2.name.clone());
            } else if c.2.verdict == "weaker" && d_best - c.1 <= margin {
                c.2.verdict = "indistinguishable".to_string();
                group.push(c.2.name.clone());
            }
        }
        if group.len() > 1 {
            groups.push(group);
        }
        rounds.push(round.into_iter().map(|c| c.2).collect());
        let added = name_of(&best).expect("a candidate set has an effect");
        let (_, v) = best.effects.last().expect("non-empty");
        let rms_noise = eng
            .residuals(&best, Subset::All, true)
            .map_or(f64::NAN, |r| rms(&r));
        steps.push(StepOut {
            rms_noise,
            added: added.as_str().to_string(),
            delta_bic: d_best,
            shrinkage_pct: star_of(&best),
            params: param_out(added, v, best.sigma.last().expect("non-empty")),
        });
        selected.push(added);
        current = best;
    }

    // Before and after, per channel and phase.
    let channels = channel_table(&eng, &nom, &current, &al);
    let r_after = eng
        .residuals(&current, Subset::All, true)
        .unwrap_or_default();
    let held_out = held_out(&eng, &selected, &current, &phases, apogee_s);
    let where_ = where_table(log, &al, &phases, &eng, &nom);
    let series = {
        let (b, a) = (
            eng.raw_of(&nom).unwrap_or_default(),
            eng.raw_of(&current).unwrap_or_default(),
        );
        let mut out: Vec<ChannelSeries> = Vec::new();
        for ((i, k, rb), (_, _, ra)) in b.iter().zip(&a) {
            let smp = &eng.samples[*i];
            let ch = channel_of(smp.stream, *k);
            let row = (smp.t_s, smp.phase.name(), *rb, *ra);
            match out.iter_mut().find(|c| c.channel == ch) {
                Some(c) => c.rows.push(row),
                None => out.push(ChannelSeries {
                    channel: ch,
                    rows: vec![row],
                }),
            }
        }
        out
    };
    let flights = *eng.flights.borrow();
    let d = Diagnosis {
        launch_time_s: al.launch_time_s + nom.tau_s,
        gaps: al
            .gaps
            .iter()
            .map(|g| GapOut {
                stream: g.stream.name().to_string(),
                t_start_s: g.t_start_s,
                t_end_s: g.t_end_s,
            })
            .collect(),
        where_,
        effects: effects_out,
        selected: selected.iter().map(|e| e.as_str().to_string()).collect(),
        steps,
        rounds,
        shrinkage_pct: if selected.is_empty() {
            None
        } else {
            shrinkage_star_pct(rms_nom, rms(&r_after), 1.0)
        },
        channels,
        held_out,
        indistinguishable: groups,
        rms_noise_nominal: rms_nom,
        flights,
    };
    Ok((d, series, phases))
}

/// Align a log and set up the fitting engine: (alignment, nominal phases, nominal apogee time,
/// engine).
pub(crate) fn prepare<'a>(
    log: &FlightLog,
    nominal: &'a Scenario,
    cfg: &'a DiagnoseConfig,
) -> Result<(Alignment, Phases, f64, Engine<'a>), String> {
    let al: Alignment = align(log, &cfg.align).map_err(|e| e.to_string())?;
    // Nominal flight once, long, for the phases and the fit window.
    let probe = fly_truths(
        nominal.build_vehicle()?,
        &nominal.site,
        &nominal.sensors,
        cfg.fit_rate_hz,
        120.0,
    )?;
    let pp = probe.phases;
    let apogee_s = pp.apogee_s.unwrap_or(probe.duration_s());
    let phases = Phases {
        rail_exit_s: pp.rail_exit_s.unwrap_or(0.0),
        water_out_s: pp.water_out_s.or(pp.thrust_end_s).unwrap_or(0.0),
        air_pulse_end_s: pp.thrust_end_s.unwrap_or(0.0),
        apogee_s,
    };
    let t_end_s = (apogee_s + cfg.fit_after_apogee_s).min(pp.impact_s.unwrap_or(f64::INFINITY));
    let samples = collect_samples(log, &al, &phases, cfg, t_end_s);
    if samples.is_empty() {
        return Err(format!(
            "{}: no usable samples between {} s before launch and {:.2} s after",
            log.file, cfg.fit_before_launch_s, t_end_s
        ));
    }
    let eng = Engine {
        base: nominal,
        samples,
        cfg,
        t_end_s: t_end_s + 0.5,
        cache: RefCell::new(Vec::new()),
        flights: RefCell::new(0),
        imu_filter_delay_s: if cfg.imu_anti_alias_fraction > 0.0 {
            butterworth2_delay_s(cfg.imu_anti_alias_fraction * imu_rate_hz(&nominal.sensors))
        } else {
            0.0
        },
    };

    Ok((al, phases, apogee_s, eng))
}

fn collect_samples(
    log: &FlightLog,
    al: &Alignment,
    phases: &Phases,
    cfg: &DiagnoseConfig,
    t_end_s: f64,
) -> Vec<Sample> {
    let mut out = Vec::new();
    for s in &log.streams {
        let floor = match s.stream {
            Stream::Accel => cfg.floor_accel_mps2,
            Stream::Gyro => cfg.floor_gyro_radps,
            Stream::Mag => cfg.floor_mag_ut,
            Stream::Baro => cfg.floor_baro_pa,
        };
        let chans = s.stream.channels();
        let noise: Vec<f64> = chans
            .iter()
            .map(|c| al.noise_rms(*c).unwrap_or(floor).max(1e-9))
            .collect();
        let span = s.t_s.last().zip(s.t_s.first()).map_or(0.0, |(b, a)| b - a);
        let rate = if span > 0.0 {
            (s.len() - 1) as f64 / span
        } else {
            0.0
        };
        let every = ((rate / cfg.max_rate_hz).ceil() as usize).max(1);
        for i in (0..s.len()).step_by(every) {
            let t = al.since_launch_s(s.t_s[i]);
            if t < -cfg.fit_before_launch_s || t > t_end_s || al.in_gap(s.stream, s.t_s[i]) {
                continue;
            }
            let mut smp = Sample {
                stream: s.stream,
                t_s: t,
                y: [0.0; 3],
                w: [0.0; 3],
                inv_noise: [0.0; 3],
                phase: phases.phase(t),
            };
            // The IMU's steps at launch and at the end of the water and of the air are not
            // fitted: their shape is the logger's anti-alias filter's, not the flight's.
            let transient = matches!(s.stream, Stream::Accel | Stream::Gyro)
                && [0.0, phases.water_out_s, phases.air_pulse_end_s]
                    .iter()
                    .any(|e| (t - e).abs() < cfg.transient_s);
            for (k, _) in chans.iter().enumerate() {
                smp.y[k] = s.values[k][i];
                if !transient && !s.clipped[k][i] && s.values[k][i].is_finite() {
                    smp.w[k] = 1.0 / (noise[k] * noise[k] + floor * floor).sqrt();
                    smp.inv_noise[k] = 1.0 / noise[k];
                }
            }
            out.push(smp);
        }
    }
    out
}

fn channel_table(
    eng: &Engine,
    nom: &FittedSet,
    after: &FittedSet,
    al: &Alignment,
) -> Vec<ChannelPhaseOut> {
    let raw = |set: &FittedSet| -> Vec<(Channel, Phase, f64)> {
        eng.raw_of(set)
            .unwrap_or_default()
            .into_iter()
            .map(|(i, k, r)| {
                let s = &eng.samples[i];
                (channel_of(s.stream, k), s.phase, r)
            })
            .collect()
    };
    let (b, a) = (raw(nom), raw(after));
    let mut keys: Vec<(Channel, Phase)> = b.iter().map(|(c, p, _)| (*c, *p)).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|(c, p)| {
            let pick = |v: &[(Channel, Phase, f64)]| -> Vec<f64> {
                v.iter()
                    .filter(|(cc, pp, _)| *cc == c && *pp == p)
                    .map(|x| x.2)
                    .collect()
            };
            let (rb, ra) = (pick(&b), pick(&a));
            let noise = al.noise_rms(c);
            let (xb, xa) = (rms(&rb), rms(&ra));
            ChannelPhaseOut {
                channel: c.name().to_string(),
                phase: p.name().to_string(),
                n: rb.len(),
                noise_rms: noise,
                rms_before: xb,
                rms_after: xa,
                shrinkage_pct: shrinkage_pct(xb, xa),
                shrinkage_star_pct: noise.and_then(|s| shrinkage_star_pct(xb, xa, s)),
            }
        })
        .collect()
}

fn held_out(
    eng: &Engine,
    selected: &[EffectName],
    current: &FittedSet,
    phases: &Phases,
    apogee_s: f64,
) -> Vec<HeldOutOut> {
    let mut out = Vec::new();
    if selected.is_empty() {
        return out;
    }
    // Thrust and early coast vs late coast: split halfway from the end of thrust to apogee.
    let split = phases.air_pulse_end_s + 0.5 * (apogee_s - phases.air_pulse_end_s);
    let has = |s: Subset| eng.samples.iter().any(|x| s.has(x));
    let mut try_split = |fit_on: Subset, eval_on: Subset, a: &str, b: &str| {
        if !(has(fit_on) && has(eval_on)) {
            return;
        }
        let (Some(nom), Some(fs)) = (
            eng.fit_set(&[], None, fit_on),
            eng.fit_set(selected, Some(current), fit_on),
        ) else {
            return;
        };
        let rb = eng.residuals(&nom, eval_on, true);
        let ra = eng.residuals(&fs, eval_on, true);
        if let (Some(rb), Some(ra)) = (rb, ra) {
            out.push(HeldOutOut {
                fit_on: a.to_string(),
                evaluated_on: b.to_string(),
                shrinkage_pct: shrinkage_star_pct(rms(&rb), rms(&ra), 1.0),
            });
        }
    };
    try_split(
        Subset::Before(split),
        Subset::After(split),
        "pad, rail, thrust, air pulse and early coast",
        "late coast",
    );
    try_split(
        Subset::Streams(&[Stream::Accel]),
        Subset::StreamsExcept(Stream::Accel),
        "accelerometer",
        "gyro, magnetometer and barometer",
    );
    out
}

fn where_table(
    log: &FlightLog,
    al: &Alignment,
    phases: &Phases,
    eng: &Engine,
    nom: &FittedSet,
) -> Vec<WhereOut> {
    let Ok(sc) = eng.scenario(&nom.effects, &nom.nuisance) else {
        return Vec::new();
    };
    let Ok(tr) = eng.truths(&sc) else {
        return Vec::new();
    };
    let e = eng.suite_errors(&sc);
    let shift = nom.tau_s + sc.time_offset_s;
    let predict = |c: Channel, t: f64| -> Option<f64> {
        (t >= -eng.cfg.fit_before_launch_s && t <= eng.t_end_s)
            .then(|| tr.reading(c.stream(), &e, t - shift)[c.index_in_stream()])
    };
    let an = residuals::analyse(
        log,
        al,
        phases,
        predict,
        &residuals::ResidualConfig::default(),
    );
    an.windows
        .into_iter()
        .map(|w| WhereOut {
            channel: w.channel.name().to_string(),
            phase: w.phase.name().to_string(),
            t_start_s: w.t_start_s,
            t_end_s: w.t_end_s,
            rms: w.rms,
            noise_rms: w.noise_rms,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_channel_subset_holds_one_axis_of_one_stream() {
        let sample = |stream| Sample {
            stream,
            t_s: 1.0,
            y: [0.0; 3],
            w: [1.0; 3],
            inv_noise: [1.0; 3],
            phase: Phase::Coast,
        };
        let roll = Subset::Channel(Stream::Gyro, 0);
        assert!(roll.has(&sample(Stream::Gyro)));
        assert!(!roll.has(&sample(Stream::Accel)) && !roll.has(&sample(Stream::Mag)));
        assert!(roll.has_channel(0) && !roll.has_channel(1) && !roll.has_channel(2));
        // Every other subset keeps all of a sample's channels.
        assert!((0..3).all(|k| Subset::All.has_channel(k)));
        assert!((0..3).all(|k| Subset::Streams(&[Stream::Gyro]).has_channel(k)));
    }

    #[test]
    fn a_screen_frees_the_nuisance_an_effect_mirrors() {
        // By name: the accelerometer's bias, scale and misalignment tolerances.
        let names = |e| -> Vec<String> {
            nuisance_params()[mirrored_nuisance(e)]
                .iter()
                .map(|p| p.name.clone())
                .collect()
        };
        assert_eq!(
            names(EffectName::AccelBias),
            ["cal_bias_x_mps2", "cal_bias_y_mps2", "cal_bias_z_mps2"]
        );
        assert_eq!(
            names(EffectName::AccelScale),
            ["cal_scale_x", "cal_scale_y", "cal_scale_z"]
        );
        assert_eq!(
            names(EffectName::SensorMisalignment),
            [
                "cal_misalignment_x_rad",
                "cal_misalignment_y_rad",
                "cal_misalignment_z_rad"
            ]
        );
        assert!(names(EffectName::Drag).is_empty() && names(EffectName::Wind).is_empty());
        // By what they do: the bias effect and its mirrored nuisance move the same reading.
        let base = crate::gap::bench::bench_scenario().unwrap();
        let b = [0.01, -0.02, 0.03];
        let mut by_effect = base.clone();
        EffectName::AccelBias.apply(&b, &mut by_effect).unwrap();
        let mut n = vec![0.0; NUISANCE];
        n[mirrored_nuisance(EffectName::AccelBias)].copy_from_slice(&b);
        let mut by_nuisance = base.clone();
        apply_nuisance(&n, &mut by_nuisance);
        let (e, n, b0) = (
            by_effect.sensors.accel.bias,
            by_nuisance.sensors.accel.bias,
            base.sensors.accel.bias,
        );
        for (k, bk) in b.iter().enumerate() {
            assert!((e[k] - n[k]).abs() < 1e-15 && (e[k] - b0[k] - bk).abs() < 1e-15);
        }
    }

    #[test]
    fn effective_fraction_of_white_and_correlated_series() {
        let white: Vec<f64> = (0..1000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert_eq!(effective_fraction(&white), 1.0);
        // AR(1) with rho = 0.9 built deterministically: n_eff / n ~ 0.1 / 1.9.
        let mut x = 0.0f64;
        let mut s = 12345u64;
        let v: Vec<f64> = (0..20000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                x = 0.9 * x + u;
                x
            })
            .collect();
        let f = effective_fraction(&v);
        assert!((f - 0.1 / 1.9).abs() < 0.01, "{f}");
    }
}
