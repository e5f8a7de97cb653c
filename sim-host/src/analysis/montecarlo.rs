//! Monte Carlo dispersion: fly the vehicle N times with its `[uncertainty]` inputs drawn
//! per run, and reduce apogee and landing statistics and the landing-dispersion ellipse.
//!
//! Determinism: run i draws from ChaCha8 seeded with the run seed on stream i (and a site
//! with turbulence gets the gust seed mixed from both), every run is independent, and the
//! reduction walks the runs in index order; so the same seed gives the same bits whatever
//! the number of threads.
//!
//! The flight is [`fly_to_landing`]: to the ground under the canopy when the vehicle has a
//! `[recovery]` section, ballistic otherwise.
use super::uncertainty::{self, Draw, UncertaintyConfig, INPUT_NAMES};
use crate::model::dynamics::Model;
use crate::model::earth::Geodetic;
use crate::model::frames::dcm_ecf_to_ned;
use crate::model::sequence::Commands;
use crate::model::sim::{fly, EventKind, Flight, FlyOptions, Integrator, SiteConfig, Until};
use crate::model::vehicle::{read_vehicle_file, Vehicle, VehicleConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::PathBuf;

/// What one run needs besides its index: the vehicle file, its uncertainties and the site.
#[derive(Clone, Debug)]
pub struct Setup {
    pub config: VehicleConfig,
    /// Where the vehicle file's data files are (None: the embedded preset data).
    pub base_dir: Option<PathBuf>,
    pub uncertainty: UncertaintyConfig,
    pub site: SiteConfig,
    /// Fixed-step RK4 rate.
    pub rate_hz: f64,
    /// Hard stop of a flight, s.
    pub max_time_s: f64,
}

/// One run's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub index: u64,
    pub draw: Draw,
    /// Err: the draw gave an invalid vehicle (the reason).
    pub outcome: Result<Outcome, String>,
}

/// A flight's results.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub apogee_m: f64,
    pub apogee_time_s: f64,
    pub max_speed_mps: f64,
    /// Landing point north and east of the launch site (m), time and speed; NaN if the
    /// flight did not come down before `max_time_s`.
    pub landing_north_m: f64,
    pub landing_east_m: f64,
    pub landing_time_s: f64,
    pub landing_speed_mps: f64,
    pub landed: bool,
}

/// The flight of one Monte Carlo run: from the rail to the ground (RK4), under the canopy
/// when the vehicle has a `[recovery]` section, ballistic otherwise.
pub fn fly_to_landing(model: Model, site: &SiteConfig, rate_hz: f64, max_time_s: f64) -> Flight {
    let opts = FlyOptions {
        integrator: Integrator::Rk4 { rate_hz },
        until: Until::Impact,
        output_interval_s: 1e9,
        max_time_s,
    };
    // Under the canopy when the vehicle has a `[recovery]` (deployed at apogee + its delay,
    // as `simulate` does without a board); ballistic otherwise.
    let mut flight = Flight::on_rail(model, site);
    flight.deploy_at_apogee();
    fly(flight, &opts, &mut |_| Commands::default(), &mut |_| {})
}

/// The ChaCha8 stream of run `index`.
pub fn run_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(index);
    r
}

/// Fly run `index` of the experiment seeded with `seed`.
pub fn run_one(setup: &Setup, seed: u64, index: u64) -> Run {
    let mut rng = run_rng(seed, index);
    let draw = setup.uncertainty.draw(&setup.config, &setup.site, &mut rng);
    let (cfg, mut site) = uncertainty::apply(&setup.uncertainty, &draw, &setup.config, &setup.site);
    if let Some(t) = &mut site.turbulence {
        t.seed = t.seed ^ seed.rotate_left(32) ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    let mut read = |name: &str| read_vehicle_file(setup.base_dir.as_deref(), name);
    let outcome = Vehicle::from_config(&cfg, &mut read)
        .map_err(|(sec, r)| format!("{sec}: {r}"))
        .and_then(|v| site.model(v))
        .map(|model| {
            outcome(
                &fly_to_landing(model, &site, setup.rate_hz, setup.max_time_s),
                &site,
            )
        });
    Run {
        index,
        draw,
        outcome,
    }
}

fn outcome(f: &Flight, site: &SiteConfig) -> Outcome {
    let s = &f.stats;
    let landed = f.event_time(EventKind::Impact).is_some();
    let (n, e) = if landed {
        let p = &f.model.planet;
        let g0 = Geodetic {
            lat_rad: site.lat_deg.to_radians(),
            lon_rad: site.lon_deg.to_radians(),
            alt_m: site.alt_m,
        };
        let g1 = Geodetic {
            lat_rad: s.impact_lat_rad,
            lon_rad: s.impact_lon_rad,
            alt_m: site.alt_m,
        };
        let d_ned = dcm_ecf_to_ned(g0.lat_rad, g0.lon_rad)
            * (p.geodetic_to_ecf(&g1) - p.geodetic_to_ecf(&g0));
        (d_ned.x, d_ned.y)
    } else {
        (f64::NAN, f64::NAN)
    };
    Outcome {
        apogee_m: s.apogee_msl_m - site.alt_m,
        apogee_time_s: f.event_time(EventKind::Apogee).unwrap_or(s.apogee_t_s),
        max_speed_mps: s.max_speed_mps,
        landing_north_m: n,
        landing_east_m: e,
        landing_time_s: f.event_time(EventKind::Impact).unwrap_or(f64::NAN),
        landing_speed_mps: if landed { s.impact_speed_mps } else { f64::NAN },
        landed,
    }
}

/// Fly runs 0..n on the current rayon pool, calling `progress` after each; the result is
/// in index order.
pub fn run_all(setup: &Setup, seed: u64, n: u64, progress: &(dyn Fn() + Sync)) -> Vec<Run> {
    (0..n)
        .into_par_iter()
        .map(|i| {
            let r = run_one(setup, seed, i);
            progress();
            r
        })
        .collect()
}

/// Sample statistics of one quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
}

impl Stat {
    /// Statistics of the values (summed in their order; percentiles by nearest rank).
    pub fn of(values: &[f64]) -> Option<Stat> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let mut s = values.to_vec();
        s.sort_by(f64::total_cmp);
        let pct = |p: f64| s[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Some(Stat {
            n,
            mean,
            sd: var.sqrt(),
            min: s[0],
            p05: pct(0.05),
            p50: pct(0.5),
            p95: pct(0.95),
            max: s[n - 1],
        })
    }
    fn json(&self) -> serde_json::Value {
        serde_json::json!({"n": self.n, "mean": self.mean, "sd": self.sd, "min": self.min,
            "p05": self.p05, "p50": self.p50, "p95": self.p95, "max": self.max})
    }
}

/// The landing-dispersion ellipse of the landing points (north, east).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    pub mean_north_m: f64,
    pub mean_east_m: f64,
    /// Sample covariance [nn, ne, ee], m^2.
    pub cov_m2: [f64; 3],
    /// 1-sigma semi-axes (m), major first.
    pub sigma_major_m: f64,
    pub sigma_minor_m: f64,
    /// Azimuth of the major axis, clockwise from north, in [0, 180) deg.
    pub major_azimuth_deg: f64,
    /// Scale of the semi-axes holding 95 % of a normal distribution: sqrt(chi2_2(0.95)).
    pub k95: f64,
}

/// sqrt of the 95 % quantile of chi-square with 2 degrees of freedom, -2 ln(0.05).
pub const K95: f64 = 2.447_746_830_680_816;

impl Ellipse {
    pub fn of(points_ne: &[(f64, f64)]) -> Option<Ellipse> {
        let n = points_ne.len();
        if n < 3 {
            return None;
        }
        let mn = points_ne.iter().map(|p| p.0).sum::<f64>() / n as f64;
        let me = points_ne.iter().map(|p| p.1).sum::<f64>() / n as f64;
        let (mut snn, mut sne, mut see) = (0.0, 0.0, 0.0);
        for &(a, b) in points_ne {
            snn += (a - mn) * (a - mn);
            sne += (a - mn) * (b - me);
            see += (b - me) * (b - me);
        }
        let d = (n - 1) as f64;
        let (snn, sne, see) = (snn / d, sne / d, see / d);
        // Eigen-decomposition of the 2 x 2 covariance.
        let tr = snn + see;
        let disc = (0.25 * (snn - see) * (snn - see) + sne * sne).sqrt();
        let (l1, l2) = (0.5 * tr + disc, (0.5 * tr - disc).max(0.0));
        // Major axis direction (north, east) = angle from north toward east.
        let az = 0.5 * (2.0 * sne).atan2(snn - see);
        Some(Ellipse {
            mean_north_m: mn,
            mean_east_m: me,
            cov_m2: [snn, sne, see],
            sigma_major_m: l1.sqrt(),
            sigma_minor_m: l2.sqrt(),
            major_azimuth_deg: az.to_degrees().rem_euclid(180.0),
            k95: K95,
        })
    }

    /// The 95 % ellipse as (east, north) points for a picture.
    pub fn outline_en(&self, k: f64, points: usize) -> Vec<(f64, f64)> {
        let az = self.major_azimuth_deg.to_radians();
        let (un, ue) = (az.cos(), az.sin());
        (0..=points)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / points as f64;
                let (a, b) = (
                    k * self.sigma_major_m * t.cos(),
                    k * self.sigma_minor_m * t.sin(),
                );
                let n = self.mean_north_m + a * un - b * ue;
                let e = self.mean_east_m + a * ue + b * un;
                (e, n)
            })
            .collect()
    }
}

/// The reduced experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub vehicle: String,
    /// The descent: "under the canopy" (the vehicle has a `[recovery]`) or "ballistic".
    pub descent: &'static str,
    pub runs: usize,
    pub seed: u64,
    pub declared: Vec<&'static str>,
    pub failed: Vec<(u64, String)>,
    pub not_landed: usize,
    pub apogee_m: Option<Stat>,
    pub apogee_time_s: Option<Stat>,
    pub max_speed_mps: Option<Stat>,
    pub landing_distance_m: Option<Stat>,
    pub landing_time_s: Option<Stat>,
    pub landing_speed_mps: Option<Stat>,
    pub ellipse: Option<Ellipse>,
}

/// Reduce the runs in index order.
pub fn summarize(setup: &Setup, seed: u64, runs: &[Run]) -> Summary {
    let (vehicle, declared) = (&setup.config.name, setup.uncertainty.declared());
    let ok: Vec<&Outcome> = runs
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok())
        .collect();
    let landed: Vec<&&Outcome> = ok.iter().filter(|o| o.landed).collect();
    let col = |f: &dyn Fn(&Outcome) -> f64, v: &[&Outcome]| -> Vec<f64> {
        v.iter().map(|o| f(o)).collect()
    };
    let landed_plain: Vec<&Outcome> = landed.iter().map(|o| **o).collect();
    let pts: Vec<(f64, f64)> = landed_plain
        .iter()
        .map(|o| (o.landing_north_m, o.landing_east_m))
        .collect();
    Summary {
        vehicle: vehicle.to_string(),
        descent: if setup.config.recovery.is_some() {
            "under the canopy"
        } else {
            "ballistic"
        },
        runs: runs.len(),
        seed,
        declared,
        failed: runs
            .iter()
            .filter_map(|r| r.outcome.as_ref().err().map(|e| (r.index, e.clone())))
            .collect(),
        not_landed: ok.len() - landed.len(),
        apogee_m: Stat::of(&col(&|o| o.apogee_m, &ok)),
        apogee_time_s: Stat::of(&col(&|o| o.apogee_time_s, &ok)),
        max_speed_mps: Stat::of(&col(&|o| o.max_speed_mps, &ok)),
        landing_distance_m: Stat::of(&col(
            &|o| o.landing_north_m.hypot(o.landing_east_m),
            &landed_plain,
        )),
        landing_time_s: Stat::of(&col(&|o| o.landing_time_s, &landed_plain)),
        landing_speed_mps: Stat::of(&col(&|o| o.landing_speed_mps, &landed_plain)),
        ellipse: Ellipse::of(&pts),
    }
}

impl Summary {
    pub fn json(&self) -> serde_json::Value {
        let st = |s: &Option<Stat>| s.map(|s| s.json());
        serde_json::json!({
            "vehicle": self.vehicle,
            "descent": self.descent,
            "runs": self.runs,
            "seed": self.seed,
            "uncertain_inputs": self.declared,
            "failed_runs": self.failed.iter().map(|(i, e)| serde_json::json!({"index": i, "reason": e})).collect::<Vec<_>>(),
            "not_landed": self.not_landed,
            "apogee_m": st(&self.apogee_m),
            "apogee_time_s": st(&self.apogee_time_s),
            "max_speed_mps": st(&self.max_speed_mps),
            "landing_distance_m": st(&self.landing_distance_m),
            "landing_time_s": st(&self.landing_time_s),
            "landing_speed_mps": st(&self.landing_speed_mps),
            "landing_ellipse": self.ellipse.map(|e| serde_json::json!({
                "mean_north_m": e.mean_north_m, "mean_east_m": e.mean_east_m,
                "cov_nn_m2": e.cov_m2[0], "cov_ne_m2": e.cov_m2[1], "cov_ee_m2": e.cov_m2[2],
                "sigma_major_m": e.sigma_major_m, "sigma_minor_m": e.sigma_minor_m,
                "major_azimuth_deg": e.major_azimuth_deg,
                "semi_major_95_m": e.k95 * e.sigma_major_m, "semi_minor_95_m": e.k95 * e.sigma_minor_m,
            })),
        })
    }

    /// The text summary (what stdout shows without `--json`).
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {} runs, seed {}, descent {}, uncertain: {}",
            self.vehicle,
            self.runs,
            self.seed,
            self.descent,
            if self.declared.is_empty() {
                "nothing".to_string()
            } else {
                self.declared.join(", ")
            }
        );
        if !self.failed.is_empty() {
            let _ = writeln!(
                s,
                "  {} runs gave an invalid vehicle, first: run {}: {}",
                self.failed.len(),
                self.failed[0].0,
                self.failed[0].1
            );
        }
        if self.not_landed > 0 {
            let _ = writeln!(
                s,
                "  {} runs did not land before the time limit",
                self.not_landed
            );
        }
        let _ = writeln!(
            s,
            "  {:<22} {:>10} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10}",
            "", "mean", "sd", "min", "p05", "p50", "p95", "max"
        );
        for (name, st) in [
            ("apogee (m)", &self.apogee_m),
            ("apogee time (s)", &self.apogee_time_s),
            ("max speed (m/s)", &self.max_speed_mps),
            ("landing distance (m)", &self.landing_distance_m),
            ("landing time (s)", &self.landing_time_s),
            ("landing speed (m/s)", &self.landing_speed_mps),
        ] {
            if let Some(t) = st {
                let _ = writeln!(
                    s,
                    "  {name:<22} {:>10.3} {:>9.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
                    t.mean, t.sd, t.min, t.p05, t.p50, t.p95, t.max
                );
            }
        }
        if let Some(e) = &self.ellipse {
            let _ = writeln!(
                s,
                "  landing ellipse: centre {:.3} m north, {:.3} m east; 1-sigma {:.3} x {:.3} m, 95 % {:.3} x {:.3} m, major axis at {:.2} deg from north",
                e.mean_north_m, e.mean_east_m, e.sigma_major_m, e.sigma_minor_m,
                e.k95 * e.sigma_major_m, e.k95 * e.sigma_minor_m, e.major_azimuth_deg
            );
        }
        s
    }
}

/// `runs.csv`: index, the drawn inputs, the outcome.
pub fn runs_csv(runs: &[Run]) -> String {
    let mut s = String::from("run");
    for n in INPUT_NAMES {
        let _ = write!(s, ",{n}");
    }
    s.push_str(",apogee_m,apogee_time_s,max_speed_mps,landing_north_m,landing_east_m,landing_time_s,landing_speed_mps,error\n");
    for r in runs {
        let _ = write!(s, "{}", r.index);
        for v in r.draw {
            let _ = write!(s, ",{v}");
        }
        match &r.outcome {
            Ok(o) => {
                let _ = writeln!(
                    s,
                    ",{},{},{},{},{},{},{},",
                    o.apogee_m,
                    o.apogee_time_s,
                    o.max_speed_mps,
                    o.landing_north_m,
                    o.landing_east_m,
                    o.landing_time_s,
                    o.landing_speed_mps
                );
            }
            Err(e) => {
                let _ = writeln!(s, ",,,,,,,,\"{}\"", e.replace('"', "'"));
            }
        }
    }
    s
}

/// Write runs.csv, summary.json and the pictures (apogee and landing-distance histograms,
/// landing points with the 95 % ellipse) into `dir`.
pub fn write_outputs(
    dir: &std::path::Path,
    runs: &[Run],
    summary: &Summary,
) -> Result<Vec<String>, String> {
    use super::plots::{Histogram, Landing};
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files = Vec::new();
    for (name, text) in [
        ("runs.csv", runs_csv(runs)),
        (
            "summary.json",
            serde_json::to_string_pretty(&summary.json()).map_err(|e| e.to_string())? + "\n",
        ),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        files.push(p.display().to_string());
    }
    let ok: Vec<&Outcome> = runs
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok())
        .collect();
    let landed: Vec<&Outcome> = ok.iter().copied().filter(|o| o.landed).collect();
    let bins = ((ok.len() as f64).sqrt() as usize).clamp(5, 60);
    files.extend(crate::plotting::svg_and_png(
        &dir.join("apogee_histogram"),
        (900, 480),
        &Histogram {
            title: format!("{}: apogee over {} runs", summary.vehicle, ok.len()),
            x_desc: "apogee above the site (m)".into(),
            values: ok.iter().map(|o| o.apogee_m).collect(),
            bins,
        },
    )?);
    if !landed.is_empty() {
        files.extend(crate::plotting::svg_and_png(
            &dir.join("landing_distance_histogram"),
            (900, 480),
            &Histogram {
                title: format!("{}: landing distance from the launch site", summary.vehicle),
                x_desc: "distance (m)".into(),
                values: landed
                    .iter()
                    .map(|o| o.landing_north_m.hypot(o.landing_east_m))
                    .collect(),
                bins,
            },
        )?);
        files.extend(crate::plotting::svg_and_png(
            &dir.join("landing_ellipse"),
            (760, 760),
            &Landing {
                title: format!(
                    "{}: landing points ({}) over {} runs",
                    summary.vehicle,
                    summary.descent,
                    landed.len()
                ),
                points_en_m: landed
                    .iter()
                    .map(|o| (o.landing_east_m, o.landing_north_m))
                    .collect(),
                ellipse_en_m: summary
                    .ellipse
                    .map(|e| e.outline_en(e.k95, 120))
                    .unwrap_or_default(),
                ellipse_label: "95 % ellipse".into(),
            },
        )?);
    }
    Ok(files)
}

#[cfg(test)]
mod tests;
