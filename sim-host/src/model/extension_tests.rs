//! The optional model extensions of the gap diagnosis (lateral c.g. offset, thrust
//! misalignment, drag scale, Dryden turbulence, rail friction): their sign and frame
//! conventions (docs/CONVENTIONS.md) and that they change the flight the documented way.
use super::dynamics::{Mode, Model};
use super::sequence::Commands;
use super::sim::{fly, EventKind, Flight, FlyOptions, Integrator, SiteConfig, Until};
use super::vehicle::Vehicle;
use super::wind::TurbulenceConfig;

/// elektron-1 with extra `[structure]` / `[aero]` keys.
fn elektron(structure_extra: &str, aero_extra: &str) -> Vehicle {
    let base = super::vehicle::preset_text("elektron-1").unwrap();
    let t = base
        .replace(
            "rail_button_from_nose_m = 1.2\n",
            &format!("rail_button_from_nose_m = 1.2\n{structure_extra}\n"),
        )
        .replace(
            "reference_length_m = 2.08\n",
            &format!("reference_length_m = 2.08\n{aero_extra}\n"),
        );
    Vehicle::from_toml(&t, "test", None).unwrap()
}

/// The model of a vehicle at the default site, and a free flight from the rail's start at
/// t = 0.1 s (thrusting, at rest).
fn free_at_rest(v: Vehicle) -> (Model, Flight) {
    let site = SiteConfig::default();
    let model = site.model(v).unwrap();
    let x = site.initial_state(&model);
    let mut f = Flight::with_state(model.clone(), x, Mode::Free);
    f.t_s = 0.1;
    (model, f)
}

#[test]
fn cg_offset_toward_the_belly_pitches_the_nose_toward_the_belly_under_thrust() {
    let e = 0.005;
    let (model, f) = free_at_rest(elektron(&format!("cg_offset_m = [0.0, {e}]"), ""));
    let (_, l) = model.derivative(f.t_s, &f.x, Mode::Free, &f.inputs);
    // Thrust T on the axis, the c.g. at z = +e m_dry/m: M_y = -e_tot T (nose down, q_dot < 0).
    let e_tot = e * model.vehicle.dry.mass_kg / l.mass_kg;
    assert!(l.thrust_n > 50.0);
    let (_, lt) = free_at_rest(elektron("", ""))
        .0
        .derivative(0.1, &f.x, Mode::Free, &f.inputs);
    let (mp, _) = model.vehicle.mass_props(&f.x.prop(), &[0.0; 2]);
    let expected = -e_tot * (l.force_thrust_b_n.x + l.force_aero_b_n.x) / mp.inertia_kgm2[(1, 1)];
    assert!(l.omega_dot_b_radps2.y < 0.0);
    assert!(
        (l.omega_dot_b_radps2.y - expected).abs() < 0.02 * expected.abs(),
        "q_dot {} vs {expected}",
        l.omega_dot_b_radps2.y
    );
    // No yaw or roll from a pure z offset; and nothing at all without the offset.
    assert!(
        l.omega_dot_b_radps2.z.abs() < 1e-3 * expected.abs(),
        "r_dot {}",
        l.omega_dot_b_radps2.z
    );
    assert!(lt.omega_dot_b_radps2.norm() < 1e-3 * expected.abs());
    // +y offset: M_z = +e_tot T... r_axis = (0, -e, 0), F = (T, 0, 0): M = (0, 0, e T):
    // the nose yaws right, toward +y, toward the heavy side too.
    let (my, fy) = free_at_rest(elektron(&format!("cg_offset_m = [{e}, 0.0]"), ""));
    let (_, ly) = my.derivative(fy.t_s, &fy.x, Mode::Free, &fy.inputs);
    assert!(ly.omega_dot_b_radps2.z > 0.0);
    assert!(ly.omega_dot_b_radps2.y.abs() < 1e-3 * ly.omega_dot_b_radps2.z);
}

#[test]
fn cg_offset_adds_the_lateral_parallel_axis_terms() {
    let e = 0.008;
    let v0 = elektron("", "");
    let v = elektron(&format!("cg_offset_m = [0.0, {e}]"), "");
    let prop = v.propulsion.initial_state();
    let (m0, _) = v0.mass_props(&prop, &[0.0; 2]);
    let (m1, _) = v.mass_props(&prop, &[0.0; 2]);
    let (md, m) = (v.dry.mass_kg, m1.mass_kg);
    let mp = m - md;
    // Two bodies separated laterally by e: J_xx and J_yy gain m_d m_p / m e^2.
    let dj = md * mp / m * e * e;
    let d = m1.inertia_kgm2 - m0.inertia_kgm2;
    assert!((d[(0, 0)] - dj).abs() < 1e-12 && (d[(1, 1)] - dj).abs() < 1e-12);
    assert!(d[(2, 2)].abs() < 1e-12);
    // The product of inertia from the axial and lateral separations: -m_d m_p/m dx dz with
    // body dx = x_p - x_d (stations, body x = -station), dz = -e (from the dry c.g.).
    let water_cg = v.propulsion.propellant_mass_props(&prop).cg_from_nose_m;
    let dx = -(water_cg - v.dry.cg_from_nose_m);
    let j13 = -md * mp / m * dx * (-e);
    assert!((d[(0, 2)] - j13).abs() < 1e-12, "{} vs {j13}", d[(0, 2)]);
    assert_eq!(m0.cg_from_nose_m, m1.cg_from_nose_m);
}

#[test]
fn positive_thrust_misalignment_pitches_the_nose_up_like_tvc() {
    let (model, f) = free_at_rest(elektron("thrust_misalignment_deg = [2.0, 0.0]", ""));
    let (_, l) = model.derivative(f.t_s, &f.x, Mode::Free, &f.inputs);
    let t = l.thrust_n;
    let d = 2.0_f64.to_radians();
    assert!((l.force_thrust_b_n.z - t * d.sin()).abs() < 1e-9 * t);
    assert!((l.force_thrust_b_n.x - t * d.cos()).abs() < 1e-9 * t);
    // The nozzle is aft of the c.g.: a tail pushed toward +z turns the nose up (q_dot > 0).
    let arm = model.vehicle.propulsion.nozzle_from_nose_m() - l.cg_from_nose_m;
    assert!((l.moment_thrust_b_n_expected(arm, t, d) - l.moment_thrust_b_nm.y).abs() < 1e-9);
    assert!(l.omega_dot_b_radps2.y > 0.0);
    // Yaw: +d_psi pushes the tail toward +y and yaws the nose left (r_dot < 0).
    let (my, fy) = free_at_rest(elektron("thrust_misalignment_deg = [0.0, 2.0]", ""));
    let (_, ly) = my.derivative(fy.t_s, &fy.x, Mode::Free, &fy.inputs);
    assert!(ly.force_thrust_b_n.y > 0.0 && ly.omega_dot_b_radps2.z < 0.0);
}

trait Expected {
    fn moment_thrust_b_n_expected(&self, arm_m: f64, t_n: f64, d_rad: f64) -> f64;
}
impl Expected for super::dynamics::Loads {
    /// M_y = z F_x - x F_z with the nozzle at body x = -arm: arm T sin(d).
    fn moment_thrust_b_n_expected(&self, arm_m: f64, t_n: f64, d_rad: f64) -> f64 {
        arm_m * t_n * d_rad.sin()
    }
}

#[test]
fn drag_scale_multiplies_the_axial_force_only() {
    let (m0, f0) = free_at_rest(elektron("", ""));
    let (m1, _) = free_at_rest(elektron("", "drag_scale = 1.3"));
    let v = nalgebra::Vector3::new(30.0, 1.0, -2.0);
    let w = nalgebra::Vector3::new(0.1, 0.2, 0.0);
    let a0 = m0.vehicle.aero.evaluate(&v, &w, 1.2, 340.0, 1.1, false);
    let a1 = m1.vehicle.aero.evaluate(&v, &w, 1.2, 340.0, 1.1, false);
    assert!((a1.force_b_n.x / a0.force_b_n.x - 1.3).abs() < 1e-12);
    assert_eq!(a1.force_b_n.y, a0.force_b_n.y);
    assert_eq!(a1.force_b_n.z, a0.force_b_n.z);
    assert!(a0.force_b_n.x < 0.0);
    let _ = f0;
    // A bad value names the key.
    let base = super::vehicle::preset_text("elektron-1").unwrap();
    let t = base.replace(
        "reference_length_m = 2.08\n",
        "reference_length_m = 2.08\ndrag_scale = -1\n",
    );
    let e = Vehicle::from_toml(&t, "x.toml", None).unwrap_err();
    assert_eq!(e.key, "aero.drag_scale", "{e}");
}

/// elektron-1 flown at 1 kHz from the site's rail to apogee or impact.
fn flight_to(until: Until, site: &SiteConfig) -> Flight {
    let model = site.model(elektron("", "")).unwrap();
    let f = Flight::on_rail(model, site);
    let opts = FlyOptions {
        integrator: Integrator::Rk4 { rate_hz: 1000.0 },
        until,
        output_interval_s: 1.0,
        max_time_s: 60.0,
    };
    fly(f, &opts, &mut |_| Commands::default(), &mut |_| {})
}

#[test]
fn turbulence_is_seeded_and_moves_the_rocket() {
    let gusty = |seed| SiteConfig {
        turbulence: Some(TurbulenceConfig {
            w20_mps: 6.0,
            seed,
            min_airspeed_mps: 1.0,
        }),
        ..SiteConfig::default()
    };
    let a = flight_to(Until::Impact, &gusty(1));
    let b = flight_to(Until::Impact, &gusty(1));
    let c = flight_to(Until::Impact, &gusty(2));
    assert_eq!(a.x, b.x);
    assert_ne!(a.x, c.x);
    // Still air flies straight up; gusts push it off the vertical by apogee.
    let drift = |f: &Flight| {
        let r0 = f.model.rail.r0_ecf_m;
        let up = f.model.rail.dir_ecf;
        let d = f.observe().r_ecf_m - r0;
        (d - up * up.dot(&d)).norm()
    };
    let (calm, a, c) = (
        flight_to(Until::Apogee, &SiteConfig::default()),
        flight_to(Until::Apogee, &gusty(1)),
        flight_to(Until::Apogee, &gusty(2)),
    );
    eprintln!(
        "drift at apogee: calm {} gusty {} {}",
        drift(&calm),
        drift(&a),
        drift(&c)
    );
    assert!(drift(&calm) < 0.5, "calm drift {}", drift(&calm));
    assert!(
        drift(&a) > 2.0 && drift(&c) > 2.0,
        "gusty drifts {} {}",
        drift(&a),
        drift(&c)
    );
    // A bad turbulence table names the key.
    let e = SiteConfig::from_toml(
        "lat_deg = 50\nlon_deg = 14\nalt_m = 0\nrail_length_m = 2\nrail_azimuth_deg = 0\nrail_elevation_deg = 90\n[turbulence]\nw20_mps = -3\n",
        "s.toml",
    )
    .unwrap_err();
    assert!(e.contains("turbulence.w20_mps"), "{e}");
}

#[test]
fn rail_friction_slows_the_rocket_on_an_inclined_rail() {
    let site = |mu| SiteConfig {
        rail_elevation_deg: 60.0,
        rail_length_m: 3.0,
        rail_friction_coefficient: mu,
        ..SiteConfig::default()
    };
    let free = flight_to(Until::Impact, &site(0.0));
    let rough = flight_to(Until::Impact, &site(0.3));
    let exit = |f: &Flight| f.event_time(EventKind::RailExit).unwrap();
    // The normal load is g cos(60 deg) = 4.9 m/s^2: friction 0.3 takes 1.5 m/s^2 of the
    // ~15 m/s^2 along the rail: the exit comes later and slower.
    assert!(exit(&rough) > exit(&free));
    assert!(rough.stats.rail_exit_speed_mps < free.stats.rail_exit_speed_mps - 0.2);
}
