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
use super::predict::{fly_truths, SuiteErrors, Truths};
use super::residuals::{self, Phase, Phases};
use crate::model::sim::SiteConfig;
use crate::model::vehicle::VehicleConfig;
use serde::Serialize;
use std::cell::RefCell;
use std::rc::Rc;

/// Tuning of the diagnosis (documented defaults; `diagnose-bench` measured them).
#[derive(Clone, Debug)]
pub struct DiagnoseConfig {
    /// RK4 rate of the fitted model (the generator of synthetic logs flies finer).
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
    /// Model-error floor added in quadrature to each stream's pad noise in the fit weights:
    /// the nominal model is not exact even without effects (integration, sub-models).
    pub floor_accel_mps2: f64,
    pub floor_gyro_radps: f64,
    pub floor_mag_ut: f64,
    pub floor_baro_pa: f64,
    /// Flights per candidate fit at most.
    pub max_evals: usize,
    pub align: AlignConfig,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        DiagnoseConfig {
            fit_rate_hz: 500.0,
            fit_after_apogee_s: 1.0,
            fit_before_launch_s: 1.0,
            bic_threshold: 20.0,
            indistinguishable_bic: 10.0,
            indistinguishable_frac: 0.1,
            max_effects: 3,
            floor_accel_mps2: 0.05,
            floor_gyro_radps: 0.005,
            floor_mag_ut: 0.2,
            floor_baro_pa: 2.0,
            max_evals: 120,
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
}

/// Which samples a residual vector covers.
#[derive(Clone, Copy)]
pub(crate) enum Subset {
    All,
    Streams(&'static [Stream]),
    Before(f64),
    After(f64),
    StreamsExcept(Stream),
}

impl Subset {
    fn has(&self, s: &Sample) -> bool {
        match *self {
            Subset::All => true,
            Subset::Streams(v) => v.contains(&s.stream),
            Subset::StreamsExcept(x) => s.stream != x,
            Subset::Before(t) => s.t_s < t,
            Subset::After(t) => s.t_s >= t,
        }
    }
}

impl Engine<'_> {
    fn scenario(&self, set: &[(EffectName, Vec<f64>)]) -> Result<Scenario, String> {
        let mut sc = self.base.clone();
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

    /// Residuals (fit-weighted, or noise-normalised) of the samples in `subset` for a
    /// scenario, with the log's launch at the alignment's + `tau_s`.
    pub(crate) fn residuals_of(
        &self,
        sc: &Scenario,
        tau_s: f64,
        subset: Subset,
        noise_units: bool,
    ) -> Option<Vec<f64>> {
        let tr = self.truths(sc).ok()?;
        let e = suite_errors(sc);
        let mut out = Vec::with_capacity(self.samples.len() * 3);
        for s in self.samples.iter().filter(|s| subset.has(s)) {
            let p = tr.reading(s.stream, &e, s.t_s - tau_s - sc.time_offset_s);
            for k in 0..s.stream.channels().len() {
                let w = if noise_units { s.inv_noise[k] } else { s.w[k] };
                if s.w[k] > 0.0 {
                    out.push((s.y[k] - p[k]) * w);
                }
            }
        }
        Some(out)
    }

    /// The same for a set of effects on the nominal.
    fn residuals(
        &self,
        set: &[(EffectName, Vec<f64>)],
        tau_s: f64,
        subset: Subset,
        noise_units: bool,
    ) -> Option<Vec<f64>> {
        let sc = self.scenario(set).ok()?;
        self.residuals_of(&sc, tau_s, subset, noise_units)
    }

    /// Fit `params` (turned into a scenario by `make`) and the launch refinement on
    /// `subset`: (the fit, with the refinement last).
    pub(crate) fn fit_scenario(
        &self,
        mut params: Vec<Param>,
        make: &dyn Fn(&[f64]) -> Option<Scenario>,
        subset: Subset,
        inflation: f64,
    ) -> Option<super::fit::Fit> {
        let k = params.len();
        params.push(Param::new("launch_shift_s", 0.0, 0.02, -0.2, 0.2));
        let f = |p: &[f64]| self.residuals_of(&make(&p[..k])?, p[k], subset, false);
        fit(&f, &params, inflation, self.cfg.max_evals)
    }

    /// Fit the parameters of `effects` (all free, starting at `start` when given, else at
    /// their priors) and the launch refinement, on `subset`.
    fn fit_set(
        &self,
        effects: &[EffectName],
        start: Option<&EffectSet>,
        subset: Subset,
    ) -> Option<FittedSet> {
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
        let split = |p: &[f64]| -> EffectSet {
            let mut set = Vec::new();
            let mut i = 0;
            for (e, n) in effects.iter().zip(&sizes) {
                set.push((*e, p[i..i + n].to_vec()));
                i += n;
            }
            set
        };
        let make = |p: &[f64]| self.scenario(&split(p)).ok();
        let r = self.fit_scenario(params, &make, subset, 1.0)?;
        let k: usize = sizes.iter().sum();
        let set = split(&r.params[..k]);
        let tau = r.params[k];
        let sigma: Vec<Vec<f64>> = split(&r.sigma[..k]).into_iter().map(|(_, s)| s).collect();
        // Judge the priors at their true centres (the search may have moved them).
        let chi2_prior: f64 = set
            .iter()
            .flat_map(|(e, v)| fit_params(*e).into_iter().zip(v.clone()))
            .map(|(p, v)| ((v - p.prior_mean) / p.prior_sigma).powi(2))
            .sum();
        let n = self.residuals(&set, tau, subset, false)?.len();
        Some(FittedSet {
            effects: set,
            sigma,
            tau_s: tau,
            chi2: r.chi2_data,
            chi2_prior,
            n,
            k,
        })
    }
}

/// The deterministic sensor errors a scenario carries, plus its log-side latency.
fn suite_errors(sc: &Scenario) -> SuiteErrors {
    let mut e = SuiteErrors::from_config(&sc.sensors);
    e.accel.latency_s += sc.latency_s;
    e.gyro.latency_s += sc.latency_s;
    e
}

/// A fitted set of effects.
#[derive(Clone, Debug)]
struct FittedSet {
    effects: EffectSet,
    sigma: Vec<Vec<f64>>,
    tau_s: f64,
    chi2: f64,
    chi2_prior: f64,
    n: usize,
    k: usize,
}

impl FittedSet {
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
    pub delta_bic: f64,
    pub shrinkage_pct: Option<f64>,
    pub params: Vec<ParamOut>,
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
    /// Noise-corrected shrinkage S* of all fitted samples with the selected effects.
    pub shrinkage_pct: Option<f64>,
    pub channels: Vec<ChannelPhaseOut>,
    pub held_out: Vec<HeldOutOut>,
    pub indistinguishable: Vec<Vec<String>>,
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
    let (al, phases, apogee_s, eng) = prepare(log, nominal, cfg)?;

    // Nominal, with only the launch refinement.
    let nom = eng
        .fit_set(&[], None, Subset::All)
        .ok_or("the nominal model cannot be flown")?;
    let r_nom = eng
        .residuals(&[], nom.tau_s, Subset::All, false)
        .unwrap_or_default();
    let f_eff = effective_fraction(&r_nom);
    let noise_nom = eng
        .residuals(&[], nom.tau_s, Subset::All, true)
        .unwrap_or_default();
    let rms_nom = rms(&noise_nom);

    // Round 1: every candidate alone.
    let mut singles: Vec<(FittedSet, f64)> = Vec::new();
    for e in EffectName::ALL {
        if !applicable(e, nominal, log) {
            continue;
        }
        if let Some(fs) = eng.fit_set(&[e], None, Subset::All) {
            let d = nom.bic(f_eff) - fs.bic(f_eff);
            singles.push((fs, d));
        }
    }
    singles.sort_by(|a, b| b.1.total_cmp(&a.1));
    let star_of = |fs: &FittedSet| -> Option<f64> {
        let r = eng.residuals(&fs.effects, fs.tau_s, Subset::All, true)?;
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
    while selected.len() < cfg.max_effects {
        let mut cands: Vec<(FittedSet, f64)> = Vec::new();
        for e in EffectName::ALL {
            if selected.contains(&e) || !applicable(e, nominal, log) {
                continue;
            }
            let fs = if selected.is_empty() {
                singles
                    .iter()
                    .find(|(f, _)| f.effects[0].0 == e)
                    .map(|(f, _)| f.clone())
            } else {
                let mut set = selected.clone();
                set.push(e);
                eng.fit_set(&set, Some(&current.effects), Subset::All)
            };
            if let Some(fs) = fs {
                let d = current.bic(f_eff) - fs.bic(f_eff);
                cands.push((fs, d));
            }
        }
        cands.sort_by(|a, b| b.1.total_cmp(&a.1));
        let Some((best, d_best)) = cands.first().cloned() else {
            break;
        };
        if d_best <= cfg.bic_threshold {
            break;
        }
        let margin = cfg
            .indistinguishable_bic
            .max(cfg.indistinguishable_frac * d_best);
        let name_of = |fs: &FittedSet| fs.effects.last().map(|(e, _)| *e);
        let group: Vec<String> = cands
            .iter()
            .filter(|(_, d)| *d > cfg.bic_threshold && d_best - *d <= margin)
            .filter_map(|(fs, _)| name_of(fs).map(|e| e.as_str().to_string()))
            .collect();
        if group.len() > 1 {
            groups.push(group);
        }
        let added = name_of(&best).expect("a candidate set has an effect");
        let (_, v) = best.effects.last().expect("non-empty");
        steps.push(StepOut {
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
        .residuals(&current.effects, current.tau_s, Subset::All, true)
        .unwrap_or_default();
    let held_out = held_out(&eng, &selected, &current, &phases, apogee_s);
    let where_ = where_table(log, &al, &phases, &eng, &nom);
    let flights = *eng.flights.borrow();
    Ok(Diagnosis {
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
        shrinkage_pct: if selected.is_empty() {
            None
        } else {
            shrinkage_star_pct(rms_nom, rms(&r_after), 1.0)
        },
        channels,
        held_out,
        indistinguishable: groups,
        flights,
    })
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
        for i in 0..s.len() {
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
            for (k, _) in chans.iter().enumerate() {
                smp.y[k] = s.values[k][i];
                if !s.clipped[k][i] && s.values[k][i].is_finite() {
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
        let Ok(sc) = eng.scenario(&set.effects) else {
            return Vec::new();
        };
        let Ok(tr) = eng.truths(&sc) else {
            return Vec::new();
        };
        let e = suite_errors(&sc);
        let mut v = Vec::new();
        for s in &eng.samples {
            let p = tr.reading(s.stream, &e, s.t_s - set.tau_s - sc.time_offset_s);
            for k in 0..s.stream.channels().len() {
                if s.w[k] > 0.0 {
                    v.push((channel_of(s.stream, k), s.phase, s.y[k] - p[k]));
                }
            }
        }
        v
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
            eng.fit_set(selected, Some(&current.effects), fit_on),
        ) else {
            return;
        };
        let rb = eng.residuals(&[], nom.tau_s, eval_on, true);
        let ra = eng.residuals(&fs.effects, fs.tau_s, eval_on, true);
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
    let Ok(sc) = eng.scenario(&nom.effects) else {
        return Vec::new();
    };
    let Ok(tr) = eng.truths(&sc) else {
        return Vec::new();
    };
    let e = suite_errors(&sc);
    let shift = nom.tau_s + sc.time_offset_s;
    let predict = |c: Channel, t: f64| -> Option<f64> {
        (t >= -eng.cfg.fit_before_launch_s && t <= eng.t_end_s)
            .then(|| tr.reading(c.stream(), &e, t - shift)[c.index_in_stream()])
    };
    let an = residuals::analyse(log, al, phases, predict, &residuals::ResidualConfig::default());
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
    fn effective_fraction_of_white_and_correlated_series() {
        let white: Vec<f64> = (0..1000).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        assert_eq!(effective_fraction(&white), 1.0);
        // AR(1) with rho = 0.9 built deterministically: n_eff / n ~ 0.1 / 1.9.
        let mut x = 0.0f64;
        let mut s = 12345u64;
        let v: Vec<f64> = (0..20000)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let u = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                x = 0.9 * x + u;
                x
            })
            .collect();
        let f = effective_fraction(&v);
        assert!((f - 0.1 / 1.9).abs() < 0.01, "{f}");
    }
}
