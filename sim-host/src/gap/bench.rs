//! The blind benchmark of the diagnosis (`sim-host diagnose-bench`): synthetic flights with
//! one hidden effect, with two, and with none, magnitudes drawn from the catalogue's
//! documented ranges (docs/gap-effects.md), diagnosed without the truth, then scored.
use super::diagnose::{diagnose, CandidateOut, DiagnoseConfig, Diagnosis};
use super::effects::{Effect, EffectName, EffectSpec, Scenario};
use super::fit::wilson_95;
use super::log::FlightLog;
use super::synth::{synth, SynthSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One benchmark case and its outcome.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    pub index: usize,
    pub seed: u64,
    /// `single`, `pair` or `none`.
    pub kind: &'static str,
    pub truth: Vec<String>,
    /// The hidden effects with every parameter the generator drew.
    pub truth_effects: Vec<Effect>,
    pub selected: Vec<String>,
    /// The diagnosis' forward-selection rounds (why a hidden effect was not named).
    pub rounds: Vec<Vec<CandidateOut>>,
    pub indistinguishable: Vec<Vec<String>>,
    /// Truth effects named (top-ranked, or in the top-ranked's indistinguishable group).
    pub named: Vec<String>,
    /// Named only through a group.
    pub named_by_group: Vec<String>,
    /// (fitted - true) / reported sigma of each parameter of correctly named effects.
    pub z: Vec<f64>,
    pub held_out_pct: Vec<f64>,
    /// Wall time of the case: generating the flight and diagnosing it.
    pub seconds: f64,
    /// Wall time of the diagnosis alone (what a user waits for on a recorded log).
    pub diagnose_seconds: f64,
    /// Model flights the diagnosis flew (its cost, whatever the machine).
    pub flights: usize,
    pub error: Option<String>,
}

/// A proportion with its Wilson 95 % interval.
#[derive(Clone, Debug, Serialize)]
pub struct Rate {
    pub k: usize,
    pub n: usize,
    pub rate: f64,
    pub low: f64,
    pub high: f64,
}

fn rate(k: usize, n: usize) -> Rate {
    let (r, low, high) = wilson_95(k, n);
    Rate {
        k,
        n,
        rate: r,
        low,
        high,
    }
}

/// The benchmark's scores.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub cases: usize,
    pub seed: u64,
    pub top1_single: Rate,
    /// Of the singles counted named, how many only through an indistinguishable group.
    pub top1_single_by_group: usize,
    pub pair_both_named: Rate,
    pub false_alarms: Rate,
    /// truth -> (top-ranked selected or "none") -> count, singles and none flights.
    pub confusion: Vec<(String, String, usize)>,
    pub param_z_median_abs: Option<f64>,
    pub param_within_2_sigma: Rate,
    pub held_out_median_pct: Option<f64>,
    pub seconds_per_flight_median: f64,
    pub seconds_per_flight_max: f64,
    /// The diagnosis alone (without generating the flight).
    pub diagnose_seconds_median: f64,
    /// Per kind (`single`, `pair`, `none`, those with cases): the median seconds per flight,
    /// generated and diagnosed, and of the diagnosis alone.
    pub seconds_by_kind: Vec<KindSeconds>,
    pub failures: usize,
    pub results: Vec<CaseResult>,
}

/// Median seconds per flight of one kind of case.
#[derive(Clone, Debug, Serialize)]
pub struct KindSeconds {
    pub kind: &'static str,
    pub cases: usize,
    pub median_s: f64,
    pub diagnose_median_s: f64,
    /// The median number of model flights per diagnosis.
    pub flights_median: f64,
}

/// The bench's launch site: the built-in site with the rail tilted 5 degrees toward the
/// north (so that rail friction, which needs a normal load, can show).
pub fn bench_scenario() -> Result<Scenario, String> {
    let mut sc = Scenario::load("elektron-1", None, None)?;
    sc.site.rail_elevation_deg = 85.0;
    Ok(sc)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Which effects a diagnosis names: the top-ranked (first selected) and its group, plus every
/// other selected effect and its group.
fn named_by(d: &Diagnosis) -> (Vec<String>, Vec<String>) {
    let mut direct = d.selected.clone();
    let mut by_group = Vec::new();
    for s in &d.selected {
        for g in d.indistinguishable.iter().filter(|g| g.contains(s)) {
            for e in g {
                if !direct.contains(e) && !by_group.contains(e) {
                    by_group.push(e.clone());
                }
            }
        }
    }
    direct.dedup();
    (direct, by_group)
}

fn run_case(i: usize, seed: u64, kind: &'static str, effects: Vec<EffectName>) -> CaseResult {
    let t0 = std::time::Instant::now();
    let mut out = CaseResult {
        index: i,
        seed,
        kind,
        truth: effects.iter().map(|e| e.as_str().to_string()).collect(),
        truth_effects: Vec::new(),
        selected: Vec::new(),
        rounds: Vec::new(),
        indistinguishable: Vec::new(),
        named: Vec::new(),
        named_by_group: Vec::new(),
        z: Vec::new(),
        held_out_pct: Vec::new(),
        seconds: 0.0,
        diagnose_seconds: 0.0,
        flights: 0,
        error: None,
    };
    let r = (|| -> Result<(), String> {
        let sc = bench_scenario()?;
        let mut spec = SynthSpec::new(sc.clone(), "elektron-1", "default, rail 85 deg", seed);
        spec.effects = effects
            .iter()
            .map(|e| EffectSpec::parse(e.as_str()))
            .collect::<Result<_, _>>()?;
        let s = synth(&spec)?;
        out.truth_effects = s.truth.effects.clone();
        let log =
            FlightLog::parse(&s.csv(), &format!("bench-{i}.csv")).map_err(|e| e.to_string())?;
        let t_diagnose = std::time::Instant::now();
        let d = diagnose(&log, &sc, &DiagnoseConfig::default());
        out.diagnose_seconds = t_diagnose.elapsed().as_secs_f64();
        let d = d?;
        out.flights = d.flights;
        let (direct, group) = named_by(&d);
        // A single is named when it is the top-ranked effect or in its group.
        let top = d.selected.first().cloned();
        for t in &out.truth {
            let top_hit = top.as_ref() == Some(t);
            let in_top_group = top.as_ref().is_some_and(|tp| {
                d.indistinguishable
                    .iter()
                    .any(|g| g.contains(tp) && g.contains(t))
            });
            let named = if kind == "single" {
                top_hit || in_top_group
            } else {
                direct.contains(t) || group.contains(t)
            };
            if named {
                out.named.push(t.clone());
                if !(top_hit || direct.contains(t)) {
                    out.named_by_group.push(t.clone());
                }
            }
        }
        // Parameter recovery of directly named effects.
        for st in &d.steps {
            if let Some(te) = s.truth.effects.iter().find(|e| e.name.as_str() == st.added) {
                for p in &st.params {
                    if let Some(tv) = te.params.get(&p.name) {
                        if p.sigma > 0.0 && p.sigma.is_finite() {
                            out.z.push((p.value - tv) / p.sigma);
                        }
                    }
                }
            }
        }
        out.held_out_pct = d.held_out.iter().filter_map(|h| h.shrinkage_pct).collect();
        out.selected = d.selected;
        out.rounds = d.rounds;
        out.indistinguishable = d.indistinguishable;
        Ok(())
    })();
    out.error = r.err();
    out.seconds = t0.elapsed().as_secs_f64();
    out
}

/// A planned case: its seed, kind (`single`, `pair`, `none`) and hidden effects.
pub type Case = (u64, &'static str, Vec<EffectName>);

/// The cases of a run: half single effects (cycling through the applicable effects), a sixth
/// pairs, the rest effect-free, each with its own seed.
pub fn plan(cases: usize, seed: u64) -> Result<Vec<Case>, String> {
    let sc = bench_scenario()?;
    let names: Vec<EffectName> = EffectName::ALL
        .into_iter()
        .filter(|e| match e {
            EffectName::RailFriction => sc.site.rail_elevation_deg < 89.0,
            _ => true,
        })
        .collect();
    let n_single = cases / 2;
    let n_pair = cases / 6;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(cases);
    for i in 0..cases {
        let s: u64 = rng.random();
        if i < n_single {
            out.push((s, "single", vec![names[i % names.len()]]));
        } else if i < n_single + n_pair {
            let a = rng.random_range(0..names.len());
            let mut b = rng.random_range(0..names.len() - 1);
            if b >= a {
                b += 1;
            }
            out.push((s, "pair", vec![names[a], names[b]]));
        } else {
            out.push((s, "none", Vec::new()));
        }
    }
    Ok(out)
}

/// The plan's cases with their case numbers; `only` keeps those of one kind (same numbers and
/// seeds as in the full run, so that a kind's figures can be re-run alone).
pub fn cases_of_kind(
    cases: usize,
    seed: u64,
    only: Option<&str>,
) -> Result<Vec<(usize, Case)>, String> {
    Ok(plan(cases, seed)?
        .into_iter()
        .enumerate()
        .filter(|(_, c)| only.is_none_or(|k| c.1 == k))
        .collect())
}

/// Run the benchmark on `threads` threads (results do not depend on the count), calling
/// `progress(done, total)` after each case.
pub fn run_bench(
    cases: usize,
    seed: u64,
    threads: usize,
    only: Option<&str>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BenchReport, String> {
    let plan = cases_of_kind(cases, seed, only)?;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results = Mutex::new(Vec::with_capacity(cases));
    std::thread::scope(|sc| {
        for _ in 0..threads.max(1) {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= plan.len() {
                    break;
                }
                let (index, (s, kind, e)) = plan[i].clone();
                let r = run_case(index, s, kind, e);
                if let Ok(mut v) = results.lock() {
                    v.push(r);
                }
                progress(done.fetch_add(1, Ordering::SeqCst) + 1, plan.len());
            });
        }
    });
    let mut results = results
        .into_inner()
        .map_err(|_| "a bench thread panicked")?;
    results.sort_by_key(|r| r.index);
    Ok(score(cases, seed, results))
}

fn score(cases: usize, seed: u64, results: Vec<CaseResult>) -> BenchReport {
    let singles: Vec<&CaseResult> = results.iter().filter(|r| r.kind == "single").collect();
    let pairs: Vec<&CaseResult> = results.iter().filter(|r| r.kind == "pair").collect();
    let nones: Vec<&CaseResult> = results.iter().filter(|r| r.kind == "none").collect();
    let top1 = singles
        .iter()
        .filter(|r| r.error.is_none() && !r.named.is_empty())
        .count();
    let top1_group = singles
        .iter()
        .filter(|r| r.error.is_none() && !r.named_by_group.is_empty())
        .count();
    let both = pairs
        .iter()
        .filter(|r| r.error.is_none() && r.named.len() == 2)
        .count();
    let alarms = nones
        .iter()
        .filter(|r| !r.selected.is_empty() || r.error.is_some())
        .count();
    let mut conf: Vec<(String, String, usize)> = Vec::new();
    for r in singles.iter().chain(nones.iter()) {
        let t = r.truth.first().cloned().unwrap_or_else(|| "none".into());
        let p = if r.error.is_some() {
            "error".to_string()
        } else {
            r.selected.first().cloned().unwrap_or_else(|| "none".into())
        };
        match conf.iter_mut().find(|(a, b, _)| *a == t && *b == p) {
            Some(c) => c.2 += 1,
            None => conf.push((t, p, 1)),
        }
    }
    conf.sort();
    let mut z: Vec<f64> = results
        .iter()
        .flat_map(|r| r.z.iter().map(|z| z.abs()))
        .collect();
    let within = z.iter().filter(|z| **z <= 2.0).count();
    let nz = z.len();
    let mut held: Vec<f64> = results
        .iter()
        .filter(|r| r.kind != "none")
        .flat_map(|r| r.held_out_pct.iter().copied())
        .collect();
    let mut secs: Vec<f64> = results.iter().map(|r| r.seconds).collect();
    let smax = secs.iter().copied().fold(0.0, f64::max);
    let mut diag_secs: Vec<f64> = results.iter().map(|r| r.diagnose_seconds).collect();
    let seconds_by_kind = ["single", "pair", "none"]
        .into_iter()
        .filter_map(|kind| {
            let of = |f: fn(&CaseResult) -> f64| -> Vec<f64> {
                results.iter().filter(|r| r.kind == kind).map(f).collect()
            };
            let mut total = of(|r| r.seconds);
            let mut diag = of(|r| r.diagnose_seconds);
            let mut flights = of(|r| r.flights as f64);
            Some(KindSeconds {
                kind,
                cases: total.len(),
                median_s: median(&mut total)?,
                diagnose_median_s: median(&mut diag)?,
                flights_median: median(&mut flights)?,
            })
        })
        .collect();
    BenchReport {
        cases,
        seed,
        top1_single: rate(top1, singles.len()),
        top1_single_by_group: top1_group,
        pair_both_named: rate(both, pairs.len()),
        false_alarms: rate(alarms, nones.len()),
        confusion: conf,
        param_z_median_abs: median(&mut z),
        param_within_2_sigma: rate(within, nz),
        held_out_median_pct: median(&mut held),
        seconds_per_flight_median: median(&mut secs).unwrap_or(0.0),
        seconds_per_flight_max: smax,
        diagnose_seconds_median: median(&mut diag_secs).unwrap_or(0.0),
        seconds_by_kind,
        failures: results.iter().filter(|r| r.error.is_some()).count(),
        results,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_has_the_documented_mix_and_is_seeded() {
        let p = plan(300, 7).unwrap();
        assert_eq!(p.iter().filter(|c| c.1 == "single").count(), 150);
        assert_eq!(p.iter().filter(|c| c.1 == "pair").count(), 50);
        assert_eq!(p.iter().filter(|c| c.1 == "none").count(), 100);
        assert!(p.iter().filter(|c| c.1 == "pair").all(|c| c.2[0] != c.2[1]));
        assert_eq!(p, plan(300, 7).unwrap());
        assert_ne!(p, plan(300, 8).unwrap());
        // A kind alone keeps its case numbers and seeds.
        let pairs = cases_of_kind(300, 7, Some("pair")).unwrap();
        assert_eq!(pairs.len(), 50);
        for (i, c) in &pairs {
            assert_eq!(&p[*i], c);
        }
        assert_eq!(pairs[0].0, 150);
        assert_eq!(cases_of_kind(300, 7, None).unwrap().len(), 300);
    }

    #[test]
    fn scoring_counts_hits_groups_and_alarms() {
        let case = |kind: &'static str, truth: &[&str], sel: &[&str], named: &[&str]| CaseResult {
            index: 0,
            seed: 0,
            kind,
            truth: truth.iter().map(|s| s.to_string()).collect(),
            truth_effects: Vec::new(),
            selected: sel.iter().map(|s| s.to_string()).collect(),
            rounds: Vec::new(),
            indistinguishable: Vec::new(),
            named: named.iter().map(|s| s.to_string()).collect(),
            named_by_group: Vec::new(),
            z: vec![0.5, -3.0],
            held_out_pct: vec![80.0],
            seconds: 1.0,
            diagnose_seconds: 0.5,
            flights: 100,
            error: None,
        };
        let mut cases = vec![
            case("single", &["drag"], &["drag"], &["drag"]),
            case("single", &["wind"], &["drag"], &[]),
            case(
                "pair",
                &["drag", "wind"],
                &["drag", "wind"],
                &["drag", "wind"],
            ),
            case("none", &[], &["drag"], &[]),
        ];
        cases[1].seconds = 3.0;
        cases[1].diagnose_seconds = 2.5;
        cases[1].flights = 300;
        let r = score(4, 1, cases);
        // Per kind, the (upper) median of the generated-and-diagnosed and the diagnosis-alone
        // seconds.
        let by_kind: Vec<(&str, usize, f64, f64, f64)> = r
            .seconds_by_kind
            .iter()
            .map(|k| {
                (
                    k.kind,
                    k.cases,
                    k.median_s,
                    k.diagnose_median_s,
                    k.flights_median,
                )
            })
            .collect();
        assert_eq!(
            by_kind,
            [
                ("single", 2, 3.0, 2.5, 300.0),
                ("pair", 1, 1.0, 0.5, 100.0),
                ("none", 1, 1.0, 0.5, 100.0)
            ]
        );
        assert_eq!(r.diagnose_seconds_median, 0.5);
        assert_eq!((r.top1_single.k, r.top1_single.n), (1, 2));
        assert_eq!((r.pair_both_named.k, r.pair_both_named.n), (1, 1));
        assert_eq!((r.false_alarms.k, r.false_alarms.n), (1, 1));
        assert_eq!((r.param_within_2_sigma.k, r.param_within_2_sigma.n), (4, 8));
        assert!(r.confusion.contains(&("wind".into(), "drag".into(), 1)));
    }
}
