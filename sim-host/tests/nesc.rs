//! NASA's six-degree-of-freedom check-cases 1-10 (NASA/TM-2015-218675, atmospheric cases),
//! flown for 30 s and compared with the reference simulation 05 at every 0.1 s sample.
//! Reference data: tests/data/nesc/ (see its README for provenance and licence).
//! Tolerances: the "tight" tier of shared/nesc-check-cases/README.md §7 (agreement with the
//! consensus sims 04/05/06).
use nalgebra::Vector3;
use sim_host::model::dynamics::{Mode, Model, Rail};
use sim_host::model::earth::{Geodetic, GravityModel, Planet};
use sim_host::model::frames::wrap_pi;
use sim_host::model::sequence::Commands;
use sim_host::model::sim::{free_initial_state, Flight, InitialConditions};
use sim_host::model::vehicle::Vehicle;
use sim_host::model::wind::{Wind, WindConfig};

const FT: f64 = 0.3048;
const SLUG_FT3: f64 = 515.378_818;

struct Reference {
    cols: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Reference {
    fn load(case: u32) -> Reference {
        let path = format!(
            "{}/tests/data/nesc/Atmos_{case:02}_sim_05_0p1s.csv",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        let cols: Vec<String> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                l.split(',')
                    .map(|v| v.trim().parse::<f64>().unwrap())
                    .collect()
            })
            .collect();
        Reference { cols, rows }
    }
    /// Column by name, first occurrence (sim 05 repeats feVelocity_ft_s_Z at the end).
    fn col(&self, name: &str) -> usize {
        self.cols
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
}

fn sphere(cd: f64) -> Vehicle {
    // NESC cannonball_inertia.dml / cannonball_aero.dml: 1 slug, I = 3.6 slug ft^2, 6 in
    // diameter, S = 0.1963495 ft^2, drag along the airflow.
    let t = format!(
        r#"name = "nesc-sphere"
[structure]
mass_kg = 14.593903
cg_from_nose_m = 0.0
inertia_kgm2 = [4.880944, 4.880944, 4.880944]
length_m = 0.1524
diameter_m = 0.1524
[propulsion]
type = "none"
[aero]
reference_area_m2 = 0.018241465
reference_length_m = 0.1524
drag = {{ type = "along_velocity", cd = {cd} }}
"#
    );
    Vehicle::from_toml(&t, "nesc-sphere", None).unwrap()
}

fn brick(damp: f64) -> Vehicle {
    // NESC brick_inertia.dml / brick_aero.dml (Mod C): 5 lbm, CD = 0 in cases 2-3, damping
    // L = qSb Clp (p b/2V), M = qSc Cmq (q c/2V), N = qSb Cnr (r b/2V), V clipped at 0.5 ft/s.
    let t = format!(
        r#"name = "nesc-brick"
[structure]
mass_kg = 2.267962
cg_from_nose_m = 0.0
inertia_kgm2 = [0.002568217, 0.008421011, 0.009754656]
length_m = 0.2032
diameter_m = 0.1016
[propulsion]
type = "none"
[aero]
reference_area_m2 = 0.02064491
reference_length_m = 0.2032010
drag = {{ type = "constant", ca0 = 0.0 }}
damping = {{ form = "dimensionless", clp = {damp}, cmq = {damp}, cnr = {damp}, roll_length_m = 0.1015990, pitch_length_m = 0.2032010, yaw_length_m = 0.1015990, min_airspeed_mps = 0.1524 }}
"#
    );
    Vehicle::from_toml(&t, "nesc-brick", None).unwrap()
}

struct Tol {
    pos_m: f64,
    vel_mps: f64,
    euler_deg: f64,
    rate_dps: f64,
    density_rel: f64,
    gravity_mps2: f64,
}

const TIGHT_1_8: Tol = Tol {
    pos_m: 0.1 * FT,
    vel_mps: 0.01 * FT,
    euler_deg: 1e-4,
    rate_dps: 1e-6,
    density_rel: 1e-4,
    gravity_mps2: 1e-5 * FT,
};

fn tolerance(case: u32) -> Tol {
    match case {
        2 => Tol {
            euler_deg: 0.02,
            rate_dps: 0.01,
            ..TIGHT_1_8
        },
        3 => Tol {
            euler_deg: 0.15,
            rate_dps: 0.01,
            ..TIGHT_1_8
        },
        9 | 10 => Tol {
            pos_m: 1.0 * FT,
            vel_mps: 0.05 * FT,
            ..TIGHT_1_8
        },
        _ => TIGHT_1_8,
    }
}

#[derive(Debug, Default)]
struct MaxErr {
    pos_m: f64,
    alt_m: f64,
    vel_mps: f64,
    euler_deg: f64,
    rate_dps: f64,
    density_rel: f64,
    gravity_mps2: f64,
}

fn run_case(case: u32) -> MaxErr {
    let r = Reference::load(case);
    let vehicle = match case {
        1 => sphere(0.0),
        2 => brick(0.0),
        3 => brick(-1.0),
        _ => sphere(0.1),
    };
    let mut planet = Planet::wgs84();
    planet.gravity = GravityModel::J2; // README §4: J3/J4 off for these cases
    match case {
        4 => planet = Planet::sphere(6_371_007.180_9, false),
        5 => planet = Planet::sphere(6_371_007.180_9, true),
        _ => {}
    }
    let wind = match case {
        7 => Wind::Steady(Vector3::new(0.0, 20.0 * FT, 0.0)),
        8 => Wind::from_config(&WindConfig::Profile {
            points: vec![
                [0.0, 0.0, -20.0 * FT, 0.0],
                [10_000.0, 0.0, 0.003 * 10_000.0 - 20.0 * FT, 0.0],
            ],
        })
        .unwrap(),
        _ => Wind::None,
    };
    let model = Model {
        vehicle,
        planet,
        wind,
        rail: Rail {
            r0_ecf_m: Vector3::zeros(),
            dir_ecf: Vector3::z(),
            travel_m: 0.0,
            friction_coefficient: 0.0,
        },
        ground_alt_m: -1e9,
        hold: Default::default(),
    };
    let (h0, v_ned, euler, rates_dps): (f64, [f64; 3], [f64; 3], [f64; 3]) = match case {
        1 | 6 | 7 | 8 => (30_000.0, [0.0; 3], [0.0; 3], [0.0; 3]),
        2..=5 => (30_000.0, [0.0; 3], [0.0; 3], [10.0, 20.0, 30.0]),
        9 => (
            0.0,
            [0.0, 1000.0, -1000.0],
            [90.0, 0.0, 0.0],
            [0.0, -0.004_178_074_1, 0.0],
        ),
        10 => (
            0.0,
            [1000.0, 0.0, -1000.0],
            [0.0, 0.0, 0.0],
            [0.004_178_074_1, 0.0, 0.0],
        ),
        _ => unreachable!(),
    };
    // Cases 9-10 start with zero Earth-relative rates: their inertial rate is omega_E in body
    // axes, which the table gives as +-0.004178 deg/s; derive it exactly instead.
    let ic = InitialConditions {
        geodetic: Geodetic {
            lat_rad: 0.0,
            lon_rad: 0.0,
            alt_m: h0 * FT,
        },
        v_ned_mps: Vector3::new(v_ned[0] * FT, v_ned[1] * FT, v_ned[2] * FT),
        euler_ned_rad: [
            euler[0].to_radians(),
            euler[1].to_radians(),
            euler[2].to_radians(),
        ],
        omega_b_radps: Vector3::new(rates_dps[0], rates_dps[1], rates_dps[2]).map(f64::to_radians),
    };
    let mut x = free_initial_state(&model, &ic);
    if case >= 9 {
        let c = sim_host::model::frames::dcm_b_to_ref_from_quat(&x.q_b_to_eci());
        let w = c.transpose() * model.planet.omega_vec();
        x.0[6..9].copy_from_slice(w.as_slice());
    }
    let mut flight = Flight::with_state(model, x, Mode::Free);
    let (it, ix) = (r.col("time"), r.col("gePosition_ft_X"));
    let (ivn, ialt) = (r.col("feVelocity_ft_s_X"), r.col("altitudeMsl_ft"));
    let (iyaw, ip) = (
        r.col("eulerAngle_deg_Yaw"),
        r.col("bodyAngularRateWrtEi_deg_s_Roll"),
    );
    let (irho, ig) = (r.col("airDensity_slug_ft3"), r.col("localGravity_ft_s2"));
    let h = 1e-3;
    let mut n = 0u64;
    let mut e = MaxErr::default();
    for row in &r.rows {
        let t_ref = row[it];
        while (n as f64) * h < t_ref - 1e-6 {
            flight.step_rk4(h, &Commands::default());
            n += 1;
            flight.t_s = n as f64 * h;
        }
        assert!((flight.t_s - t_ref).abs() < 1e-6);
        let o = flight.observe();
        let ge = Vector3::new(row[ix], row[ix + 1], row[ix + 2]) * FT;
        e.pos_m = e.pos_m.max((o.r_ecf_m - ge).norm());
        e.alt_m = e.alt_m.max((o.alt_m - row[ialt] * FT).abs());
        let vn = Vector3::new(row[ivn], row[ivn + 1], row[ivn + 2]) * FT;
        e.vel_mps = e.vel_mps.max((o.v_ned_mps - vn).amax());
        // yaw, pitch, roll columns follow each other
        for k in 0..3 {
            let d = wrap_pi((o.euler_ned_deg[k] - row[iyaw + k]).to_radians()).to_degrees();
            e.euler_deg = e.euler_deg.max(d.abs());
        }
        for k in 0..3 {
            let d = o.omega_b_radps[k].to_degrees() - row[ip + k];
            e.rate_dps = e.rate_dps.max(d.abs());
        }
        let rho_ref = row[irho] * SLUG_FT3;
        e.density_rel = e
            .density_rel
            .max((o.loads.density_kgpm3 / rho_ref - 1.0).abs());
        e.gravity_mps2 = e
            .gravity_mps2
            .max((o.loads.gravity_eci_mps2.norm() - row[ig] * FT).abs());
    }
    assert!((flight.t_s - 30.0).abs() < 1e-6, "flew to {}", flight.t_s);
    e
}

fn check(case: u32) {
    let e = run_case(case);
    let t = tolerance(case);
    println!("NESC case {case}: {e:?}");
    assert!(
        e.pos_m <= t.pos_m,
        "case {case}: position {} m > {} m",
        e.pos_m,
        t.pos_m
    );
    assert!(
        e.alt_m <= t.pos_m,
        "case {case}: altitude {} m > {} m",
        e.alt_m,
        t.pos_m
    );
    assert!(
        e.vel_mps <= t.vel_mps,
        "case {case}: NED velocity {} m/s > {} m/s",
        e.vel_mps,
        t.vel_mps
    );
    assert!(
        e.euler_deg <= t.euler_deg,
        "case {case}: Euler {} deg > {} deg",
        e.euler_deg,
        t.euler_deg
    );
    assert!(
        e.rate_dps <= t.rate_dps,
        "case {case}: body rates {} deg/s > {} deg/s",
        e.rate_dps,
        t.rate_dps
    );
    assert!(
        e.gravity_mps2 <= t.gravity_mps2,
        "case {case}: gravity {} > {}",
        e.gravity_mps2,
        t.gravity_mps2
    );
    if case >= 4 {
        assert!(
            e.density_rel <= t.density_rel,
            "case {case}: density {} > {}",
            e.density_rel,
            t.density_rel
        );
    }
}

#[test]
fn case_01_dropped_sphere() {
    check(1);
}
#[test]
fn case_02_tumbling_brick_no_damping() {
    check(2);
}
#[test]
fn case_03_tumbling_brick_damping() {
    check(3);
}
#[test]
fn case_04_dropped_sphere_round_non_rotating() {
    check(4);
}
#[test]
fn case_05_dropped_sphere_round_rotating() {
    check(5);
}
#[test]
fn case_06_dropped_sphere_ellipsoidal() {
    check(6);
}
#[test]
fn case_07_dropped_sphere_steady_wind() {
    check(7);
}
#[test]
fn case_08_dropped_sphere_wind_shear() {
    check(8);
}
#[test]
fn case_09_eastward_cannonball() {
    check(9);
}
#[test]
fn case_10_northward_cannonball() {
    check(10);
}
