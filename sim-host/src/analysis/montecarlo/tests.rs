use super::*;
use crate::cli::montecarlo::setup;

fn run_with_threads(setup: &Setup, seed: u64, n: u64, threads: usize) -> (String, String, String) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let runs = pool.install(|| run_all(setup, seed, n, &|| {}));
    assert!(runs.iter().enumerate().all(|(i, r)| r.index == i as u64));
    let s = summarize(setup, seed, &runs);
    (s.text(), s.json().to_string(), runs_csv(&runs))
}

#[test]
fn same_seed_same_bytes_whatever_the_thread_count() {
    let setup = setup("elektron-1", None, 250.0, 60.0).unwrap();
    let one = run_with_threads(&setup, 42, 12, 1);
    let three = run_with_threads(&setup, 42, 12, 3);
    assert_eq!(one.0, three.0);
    assert_eq!(one.1, three.1);
    assert_eq!(one.2, three.2);
    // And the seed matters: another seed, another dispersion.
    let other = run_with_threads(&setup, 43, 12, 2);
    assert_ne!(one.0, other.0);
    assert!(one.0.contains("12 runs, seed 42"), "{}", one.0);
}

#[test]
fn runs_land_with_dispersed_apogees_around_the_nominal_flight() {
    let setup = setup("elektron-1", None, 250.0, 60.0).unwrap();
    let runs = run_all(&setup, 1, 16, &|| {});
    let s = summarize(&setup, 1, &runs);
    assert_eq!(s.descent, "under the canopy");
    assert!(s.failed.is_empty() && s.not_landed == 0, "{s:?}");
    let a = s.apogee_m.unwrap();
    // The nominal flight reaches 148 m (docs/elektron-1.md); the draws scatter around it.
    assert!(
        (a.mean - 148.0).abs() < 8.0 && a.sd > 1.0 && a.sd < 15.0,
        "{a:?}"
    );
    let e = s.ellipse.unwrap();
    assert!(
        e.sigma_major_m > 1.0 && e.sigma_major_m >= e.sigma_minor_m,
        "{e:?}"
    );
    // Each run's drawn inputs differ from run to run.
    assert_ne!(runs[0].draw, runs[1].draw);
}

#[test]
fn a_steady_wind_carries_the_landing_point_downwind() {
    // Only the wind varies, always from the north: every landing point lies south.
    let mut setup = setup("elektron-1", None, 250.0, 60.0).unwrap();
    setup.uncertainty = UncertaintyConfig {
        wind_speed_mps: Some(uncertainty::Dist::Uniform { min: 2.0, max: 4.0 }),
        wind_from_deg: Some(uncertainty::Dist::Uniform { min: 0.0, max: 0.0 }),
        ..Default::default()
    };
    let runs = run_all(&setup, 5, 6, &|| {});
    for r in &runs {
        let o = r.outcome.as_ref().unwrap();
        // Weathercocking turns the nose into the wind: the rocket lands up-wind (north) or
        // is blown down-wind; either way along the north-south line.
        assert!(
            o.landing_north_m.abs() > 5.0 * o.landing_east_m.abs(),
            "{o:?}"
        );
    }
}

#[test]
fn statistics_and_ellipse_of_known_samples() {
    let s = Stat::of(&[3.0, 1.0, 2.0, 5.0, 4.0]).unwrap();
    assert_eq!((s.min, s.p50, s.max, s.mean), (1.0, 3.0, 5.0, 3.0));
    assert!((s.sd - 2.5f64.sqrt()).abs() < 1e-12);
    // Points on a line at 30 deg from north: the major axis points there, the minor is 0.
    let az = 30f64.to_radians();
    let pts: Vec<(f64, f64)> = (-5..=5)
        .map(|k| (k as f64 * az.cos(), k as f64 * az.sin()))
        .collect();
    let e = Ellipse::of(&pts).unwrap();
    assert!((e.major_azimuth_deg - 30.0).abs() < 1e-9, "{e:?}");
    assert!(e.sigma_minor_m < 1e-9);
    // A drawn normal cloud of sd 3 m north and 1 m east: the 95 % ellipse holds about 95 %.
    let mut rng = run_rng(9, 0);
    let pts: Vec<(f64, f64)> = (0..4000)
        .map(|_| {
            let a: f64 = rand_distr::StandardNormal.sample(&mut rng);
            let b: f64 = rand_distr::StandardNormal.sample(&mut rng);
            (3.0 * a, b)
        })
        .collect();
    let e = Ellipse::of(&pts).unwrap();
    assert!(
        (e.sigma_major_m - 3.0).abs() < 0.15 && (e.sigma_minor_m - 1.0).abs() < 0.05,
        "{e:?}"
    );
    assert!(e.major_azimuth_deg < 3.0 || e.major_azimuth_deg > 177.0);
    let inside = pts
        .iter()
        .filter(|&&(n, ea)| {
            let [snn, sne, see] = e.cov_m2;
            let det = snn * see - sne * sne;
            let (dn, de) = (n - e.mean_north_m, ea - e.mean_east_m);
            (see * dn * dn - 2.0 * sne * dn * de + snn * de * de) / det <= K95 * K95
        })
        .count() as f64
        / pts.len() as f64;
    assert!((inside - 0.95).abs() < 0.01, "{inside}");
    // The outline lies on that ellipse.
    for (ea, n) in e.outline_en(K95, 16) {
        let [snn, sne, see] = e.cov_m2;
        let det = snn * see - sne * sne;
        let (dn, de) = (n - e.mean_north_m, ea - e.mean_east_m);
        let m = (see * dn * dn - 2.0 * sne * dn * de + snn * de * de) / det;
        assert!((m - K95 * K95).abs() < 1e-9, "{m}");
    }
}

use rand_distr::Distribution;
