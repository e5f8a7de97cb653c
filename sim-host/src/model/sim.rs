//! Flying the model: launch site and initial state, the fixed-step and adaptive drivers,
//! flight events, the per-sample record and the flight summary. No I/O here.
use super::dynamics::{Inputs, Loads, Mode, Model, Rail, State};
use super::earth::{Geodetic, GravityModel, Planet};
use super::fins::{Actuators, FIN_COUNT};
use super::frames::{self, dcm_eci_to_ecf, quat_from_dcm_b_to_ref, quat_from_euler};
use super::integrate::{rk4_step, DormandPrince, Tolerance};
use super::sequence::Commands;
use super::vehicle::Vehicle;
use super::wind::{Dryden, TurbulenceConfig, Turbulent, Wind, WindConfig};
use nalgebra::{Matrix3, Quaternion, Vector3};
use serde::{Deserialize, Serialize};

/// `[planet]` of a site file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanetConfig {
    /// "wgs84" or "sphere".
    #[serde(default = "default_shape")]
    pub shape: String,
    /// Radius for `shape = "sphere"` (default WGS84's mean radius R_m = 6371008.8 m, Table 3.1).
    #[serde(default)]
    pub sphere_radius_m: Option<f64>,
    #[serde(default = "yes")]
    pub rotating: bool,
    #[serde(default)]
    pub gravity: Option<GravityModel>,
}

fn default_shape() -> String {
    "wgs84".into()
}
fn yes() -> bool {
    true
}

impl Default for PlanetConfig {
    fn default() -> Self {
        PlanetConfig {
            shape: default_shape(),
            sphere_radius_m: None,
            rotating: true,
            gravity: None,
        }
    }
}

impl PlanetConfig {
    pub fn build(&self) -> Result<Planet, String> {
        let mut p = match self.shape.as_str() {
            "wgs84" => {
                if self.sphere_radius_m.is_some() {
                    return Err("planet.sphere_radius_m: only for shape = \"sphere\"".into());
                }
                Planet::wgs84()
            }
            "sphere" => {
                let r = self.sphere_radius_m.unwrap_or(6_371_008.8);
                if !(r.is_finite() && r > 0.0) {
                    return Err(format!("planet.sphere_radius_m: must be > 0, got {r}"));
                }
                Planet::sphere(r, self.rotating)
            }
            o => {
                return Err(format!(
                    "planet.shape: must be \"wgs84\" or \"sphere\", got \"{o}\""
                ))
            }
        };
        if !self.rotating {
            p.omega_radps = 0.0;
        }
        if let Some(g) = self.gravity {
            p.gravity = g;
        }
        Ok(p)
    }
}

/// A launch site and the run's environment (`--site FILE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteConfig {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Ground altitude above the ellipsoid (or sphere).
    pub alt_m: f64,
    pub rail_length_m: f64,
    /// Rail direction: azimuth clockwise from north, elevation above the horizon.
    pub rail_azimuth_deg: f64,
    pub rail_elevation_deg: f64,
    #[serde(default)]
    pub initial_roll_deg: f64,
    /// Date of the flight (YYYY-MM-DD), for the magnetic field model.
    #[serde(default = "default_date")]
    pub date: String,
    #[serde(default)]
    pub rail_friction_coefficient: f64,
    #[serde(default)]
    pub planet: PlanetConfig,
    #[serde(default)]
    pub wind: WindConfig,
    /// `[turbulence]`: Dryden gusts (MIL-F-8785C, low altitude) on top of the mean wind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turbulence: Option<TurbulenceConfig>,
}

fn default_date() -> String {
    "2017-05-18".into()
}

impl Default for SiteConfig {
    /// The built-in site: a field near Prague (CTU), vertical 2 m launch rail, still air.
    fn default() -> Self {
        SiteConfig {
            lat_deg: 50.1,
            lon_deg: 14.4,
            alt_m: 300.0,
            rail_length_m: 2.0,
            rail_azimuth_deg: 0.0,
            rail_elevation_deg: 90.0,
            initial_roll_deg: 0.0,
            date: default_date(),
            rail_friction_coefficient: 0.0,
            planet: PlanetConfig::default(),
            wind: WindConfig::None,
            turbulence: None,
        }
    }
}

impl SiteConfig {
    /// Parse a site file; errors name the key.
    pub fn from_toml(text: &str, file: &str) -> Result<SiteConfig, String> {
        let s: SiteConfig =
            toml::from_str(text).map_err(|e| match super::vehicle::toml_error(text, &e) {
                (k, r) if k.is_empty() => format!("{file}: {r}"),
                (k, r) => format!("{file}: key `{k}`: {r}"),
            })?;
        s.check().map_err(|e| format!("{file}: key `{e}"))?;
        Ok(s)
    }

    fn check(&self) -> Result<(), String> {
        if !(self.lat_deg.is_finite() && self.lat_deg.abs() <= 90.0) {
            return Err(format!(
                "lat_deg`: must be in [-90, 90], got {}",
                self.lat_deg
            ));
        }
        if !(self.lon_deg.is_finite() && self.lon_deg.abs() <= 360.0) {
            return Err(format!(
                "lon_deg`: must be in [-360, 360], got {}",
                self.lon_deg
            ));
        }
        if !self.alt_m.is_finite() {
            return Err("alt_m`: must be finite".into());
        }
        if !(self.rail_length_m.is_finite() && self.rail_length_m >= 0.0) {
            return Err(format!(
                "rail_length_m`: must be >= 0, got {}",
                self.rail_length_m
            ));
        }
        if !(self.rail_elevation_deg > 0.0 && self.rail_elevation_deg <= 90.0) {
            return Err(format!(
                "rail_elevation_deg`: must be in (0, 90], got {}",
                self.rail_elevation_deg
            ));
        }
        if !(self.rail_friction_coefficient.is_finite() && self.rail_friction_coefficient >= 0.0) {
            return Err("rail_friction_coefficient`: must be >= 0".into());
        }
        if let Some(t) = &self.turbulence {
            Dryden::new(t).map_err(|e| format!("turbulence.{}", e.replacen(": ", "`: ", 1)))?;
        }
        if parse_date(&self.date).is_none() {
            return Err(format!("date`: must be YYYY-MM-DD, got \"{}\"", self.date));
        }
        Ok(())
    }

    /// Build the model for a vehicle at this site.
    pub fn model(&self, vehicle: Vehicle) -> Result<Model, String> {
        self.check().map_err(|e| format!("key `{e}"))?;
        let planet = self.planet.build()?;
        let mut wind = Wind::from_config(&self.wind).map_err(|e| format!("wind.{e}"))?;
        if let Some(t) = &self.turbulence {
            let dryden = Dryden::new(t).map_err(|e| format!("turbulence.{e}"))?;
            wind = Wind::Turbulent(Box::new(Turbulent { mean: wind, dryden }));
        }
        let (az, el) = (
            self.rail_azimuth_deg.to_radians(),
            self.rail_elevation_deg.to_radians(),
        );
        // The c.g. starts above the rail's foot by the distance from the tail to the c.g.
        let tail_to_cg = (vehicle.length_m - vehicle.dry.cg_from_nose_m).max(0.0);
        let ground = Geodetic {
            lat_rad: self.lat_deg.to_radians(),
            lon_rad: self.lon_deg.to_radians(),
            alt_m: self.alt_m,
        };
        let c_ned_to_ecf = frames::dcm_ecf_to_ned(ground.lat_rad, ground.lon_rad).transpose();
        let dir_ned = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), -el.sin());
        let dir_ecf = c_ned_to_ecf * dir_ned;
        let r0 = planet.geodetic_to_ecf(&ground) + dir_ecf * tail_to_cg;
        // Guided until the forward rail button passes the rail's end (tail at the rail's foot).
        let travel_m = match vehicle.rail_button_from_nose_m {
            Some(b) => (self.rail_length_m - (vehicle.length_m - b)).max(0.0),
            None => self.rail_length_m,
        };
        Ok(Model {
            vehicle,
            planet,
            wind,
            rail: Rail {
                r0_ecf_m: r0,
                dir_ecf,
                travel_m,
                friction_coefficient: self.rail_friction_coefficient,
            },
            ground_alt_m: self.alt_m,
            hold: Default::default(),
        })
    }

    /// Initial state on the rail: nose along the rail, the given roll, turning with the Earth.
    pub fn initial_state(&self, model: &Model) -> State {
        let g = model.planet.ecf_to_geodetic(&model.rail.r0_ecf_m);
        let q_b_to_ned = quat_from_euler(
            self.rail_azimuth_deg.to_radians(),
            self.rail_elevation_deg.to_radians(),
            self.initial_roll_deg.to_radians(),
        );
        let c_b_to_ned = frames::dcm_b_to_ref_from_quat(&q_b_to_ned);
        let c_ned_to_ecf = frames::dcm_ecf_to_ned(g.lat_rad, g.lon_rad).transpose();
        // At t = 0 ECI and ECF coincide.
        let c_b_to_eci = c_ned_to_ecf * c_b_to_ned;
        let q = quat_from_dcm_b_to_ref(&c_b_to_eci);
        let r = model.rail.r0_ecf_m;
        let w = model.planet.omega_vec();
        let v = w.cross(&r);
        let omega_b = c_b_to_eci.transpose() * w;
        State::new(v, r, omega_b, q, model.vehicle.propulsion.initial_state())
    }
}

/// Built-in launch sites: (name, TOML text).
pub const SITE_PRESETS: &[(&str, &str)] = &[
    ("default", include_str!("../../presets/sites/default.toml")),
    (
        "spaceport-america",
        include_str!("../../presets/sites/spaceport-america.toml"),
    ),
    (
        "cape-canaveral",
        include_str!("../../presets/sites/cape-canaveral.toml"),
    ),
];

impl SiteConfig {
    /// A built-in site by name, or a site file by path (the caller's only file access).
    pub fn load(name_or_path: &str) -> Result<SiteConfig, String> {
        if let Some((n, t)) = SITE_PRESETS.iter().find(|(n, _)| *n == name_or_path) {
            return SiteConfig::from_toml(t, &format!("site preset {n}"));
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| {
            format!(
                "{name_or_path}: not a built-in site ({}) and not a readable file: {e}",
                SITE_PRESETS
                    .iter()
                    .map(|p| p.0)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        SiteConfig::from_toml(&text, name_or_path)
    }
}

/// Parse YYYY-MM-DD into (year, month, day).
pub fn parse_date(s: &str) -> Option<(i32, u32, u32)> {
    let mut it = s.split('-');
    let y = it.next()?.parse().ok()?;
    let m: u32 = it.next()?.parse().ok()?;
    let d: u32 = it.next()?.parse().ok()?;
    if it.next().is_some() || !(1..=12).contains(&m) || !(1..=31).contains(&d) {
        return None;
    }
    Some((y, m, d))
}

/// Free-flight initial conditions (the NESC check-cases start this way).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialConditions {
    pub geodetic: Geodetic,
    /// Earth-relative velocity, NED.
    pub v_ned_mps: Vector3<f64>,
    /// 3-2-1 Euler angles relative to local NED: yaw, pitch, roll.
    pub euler_ned_rad: [f64; 3],
    /// Body rates relative to inertial space, body axes.
    pub omega_b_radps: Vector3<f64>,
}

/// Build the state of free-flight initial conditions at t = 0 (ECI = ECF).
pub fn free_initial_state(model: &Model, ic: &InitialConditions) -> State {
    let r = model.planet.geodetic_to_ecf(&ic.geodetic);
    let c_ned_to_ecf = frames::dcm_ecf_to_ned(ic.geodetic.lat_rad, ic.geodetic.lon_rad).transpose();
    let v = c_ned_to_ecf * ic.v_ned_mps + model.planet.omega_vec().cross(&r);
    let c_b_to_ned = frames::dcm_b_to_ref_from_quat(&quat_from_euler(
        ic.euler_ned_rad[0],
        ic.euler_ned_rad[1],
        ic.euler_ned_rad[2],
    ));
    let q = quat_from_dcm_b_to_ref(&(c_ned_to_ecf * c_b_to_ned));
    State::new(
        v,
        r,
        ic.omega_b_radps,
        q,
        model.vehicle.propulsion.initial_state(),
    )
}

/// Named flight events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Liftoff,
    RailExit,
    WaterExhausted,
    Burnout,
    Apogee,
    /// The parachute's ejection (model/recovery.rs).
    Deploy,
    Impact,
}

impl EventKind {
    pub const ALL: [EventKind; 7] = [
        EventKind::Liftoff,
        EventKind::RailExit,
        EventKind::WaterExhausted,
        EventKind::Burnout,
        EventKind::Apogee,
        EventKind::Deploy,
        EventKind::Impact,
    ];

    pub const fn name(&self) -> &'static str {
        match self {
            EventKind::Liftoff => "liftoff",
            EventKind::RailExit => "rail_exit",
            EventKind::WaterExhausted => "water_exhausted",
            EventKind::Burnout => "burnout",
            EventKind::Apogee => "apogee",
            EventKind::Deploy => "deploy",
            EventKind::Impact => "impact",
        }
    }
}

/// An event at a run time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub kind: EventKind,
    pub t_s: f64,
}

const MAX_EVENTS: usize = 8;

/// Running extremes and event values of a flight.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub max_speed_mps: f64,
    pub max_speed_t_s: f64,
    pub max_accel_mps2: f64,
    pub max_specific_force_mps2: f64,
    pub max_mach: f64,
    pub max_qbar_pa: f64,
    pub apogee_msl_m: f64,
    pub apogee_t_s: f64,
    pub rail_exit_speed_mps: f64,
    pub impact_speed_mps: f64,
    pub impact_lat_rad: f64,
    pub impact_lon_rad: f64,
}

/// What the recovery system did (model/recovery.rs): when it was commanded and ejected, the
/// flight state at the ejection and at touchdown.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RecoveryState {
    /// Offline, no board: the host commands the deployment at apogee.
    pub deploy_at_apogee: bool,
    /// When the deployment was commanded (run time).
    pub command_t_s: Option<f64>,
    /// When the canopy leaves the head: the command plus the mechanism's delay.
    pub ejection_t_s: Option<f64>,
    /// Whether the ejection has happened (its event is in the flight's events).
    pub ejected: bool,
    /// At the ejection (the end of the step it fell in): altitude MSL, airspeed, speed over
    /// the ground.
    pub ejection_alt_m: f64,
    pub ejection_airspeed_mps: f64,
    pub ejection_speed_mps: f64,
    /// Vertical speed at touchdown, down positive.
    pub touchdown_descent_rate_mps: f64,
}

/// Which integrator drives a flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Fixed-step RK4 at the given rate.
    Rk4 { rate_hz: f64 },
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince(Tolerance),
}

/// A flight in progress: the model, its state, the mode and what has happened.
#[derive(Clone, Debug)]
pub struct Flight {
    pub model: Model,
    pub t_s: f64,
    pub x: State,
    pub mode: Mode,
    pub actuators: Actuators,
    pub inputs: Inputs,
    events: [Option<Event>; MAX_EVENTS],
    n_events: usize,
    pub stats: Stats,
    /// The parachute's deployment (inert without a `[recovery]` section).
    pub recovery: RecoveryState,
    /// Loads at the start of the last step (from its first derivative evaluation).
    pub loads: Loads,
    lifted_off: bool,
    water_done: bool,
    burned_out: bool,
    climbing: bool,
    dp: Option<DormandPrince>,
}

fn vertical_speed(l: &Loads) -> f64 {
    -l.v_ned_mps.z
}

impl Flight {
    /// A flight starting on the rail of `site`.
    pub fn on_rail(model: Model, site: &SiteConfig) -> Flight {
        let x = site.initial_state(&model);
        Self::with_state(model, x, Mode::Rail)
    }

    /// A flight from any state and mode at t = 0.
    pub fn with_state(model: Model, x: State, mode: Mode) -> Flight {
        let loads = model.derivative(0.0, &x, mode, &Inputs::default()).1;
        let lifted_off = mode == Mode::Free;
        let mut f = Flight {
            model,
            t_s: 0.0,
            x,
            mode,
            actuators: Actuators::default(),
            inputs: Inputs::default(),
            events: [None; MAX_EVENTS],
            n_events: 0,
            stats: Stats {
                apogee_msl_m: loads.alt_m,
                ..Default::default()
            },
            loads,
            recovery: RecoveryState::default(),
            lifted_off,
            water_done: false,
            burned_out: false,
            climbing: true,
            dp: None,
        };
        f.update_stats(&loads);
        f
    }

    /// Events so far, in order.
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.events[..self.n_events].iter().flatten()
    }

    /// The time of an event, if it happened.
    pub fn event_time(&self, k: EventKind) -> Option<f64> {
        self.events().find(|e| e.kind == k).map(|e| e.t_s)
    }

    fn push_event(&mut self, kind: EventKind, t_s: f64) {
        if self.n_events < MAX_EVENTS && self.event_time(kind).is_none() {
            self.events[self.n_events] = Some(Event { kind, t_s });
            self.n_events += 1;
        }
    }

    /// Whether the flight has ended (on the ground).
    pub fn finished(&self) -> bool {
        self.mode == Mode::Landed
    }

    fn update_stats(&mut self, l: &Loads) {
        let speed = l.v_ned_mps.norm();
        let s = &mut self.stats;
        if speed > s.max_speed_mps {
            s.max_speed_mps = speed;
            s.max_speed_t_s = self.t_s;
        }
        // Kinematic acceleration relative to the Earth (as RocketPy reports it).
        let w = self.model.planet.omega_vec();
        let r = self.x.r_eci_m();
        let v_rel = self.x.v_eci_mps() - w.cross(&r);
        let a_rel = l.accel_eci_mps2 - 2.0 * w.cross(&v_rel) - w.cross(&w.cross(&r));
        s.max_accel_mps2 = s.max_accel_mps2.max(a_rel.norm());
        s.max_specific_force_mps2 = s
            .max_specific_force_mps2
            .max(l.specific_force_b_mps2.norm());
        s.max_mach = s.max_mach.max(l.mach);
        s.max_qbar_pa = s.max_qbar_pa.max(l.qbar_pa);
        if self.lifted_off && l.alt_m > s.apogee_msl_m && self.climbing {
            s.apogee_msl_m = l.alt_m;
            s.apogee_t_s = self.t_s;
        }
    }

    /// Command the parachute's deployment at run time `t_s` (the board's DEPLOY output, or the
    /// host at apogee): the canopy ejects `deploy_delay_s` later. Only the first command
    /// counts; false (and nothing happens) when the vehicle has no `[recovery]` or it was
    /// already commanded. No allocation.
    pub fn command_deploy(&mut self, t_s: f64) -> bool {
        let Some(rec) = &self.model.vehicle.recovery else {
            return false;
        };
        if self.recovery.command_t_s.is_some() {
            return false;
        }
        self.recovery.command_t_s = Some(t_s);
        self.recovery.ejection_t_s = Some(t_s + rec.deploy_delay_s);
        self.inputs.canopy_ejection_t_s = self.recovery.ejection_t_s;
        true
    }

    /// The recovery's outcome, if the vehicle carries a parachute: the deployment, the
    /// descent and the landing point relative to the launch site.
    pub fn recovery_report(&self) -> Option<super::recovery::RecoveryReport> {
        let rec = self.model.vehicle.recovery.as_ref()?;
        let r = &self.recovery;
        let m = &self.model;
        let landed = self.finished();
        let g = m.ground_alt_m;
        let pad = m.planet.ecf_to_geodetic(&m.rail.r0_ecf_m);
        let ground_atm = super::atmosphere::ussa76(g);
        let g0 = m.planet.gravitation(&m.rail.r0_ecf_m).norm();
        let (north, east) = if landed {
            let p = m.planet.geodetic_to_ecf(&super::earth::Geodetic {
                lat_rad: self.stats.impact_lat_rad,
                lon_rad: self.stats.impact_lon_rad,
                alt_m: g,
            });
            let base = m
                .planet
                .geodetic_to_ecf(&super::earth::Geodetic { alt_m: g, ..pad });
            let ned = frames::dcm_ecf_to_ned(pad.lat_rad, pad.lon_rad) * (p - base);
            (Some(ned.x), Some(ned.y))
        } else {
            (None, None)
        };
        let ej = r.ejected;
        Some(super::recovery::RecoveryReport {
            command_time_s: r.command_t_s,
            deploy_time_s: r.ejection_t_s.filter(|_| ej),
            deploy_altitude_m: ej.then_some(r.ejection_alt_m - g),
            deploy_airspeed_mps: ej.then_some(r.ejection_airspeed_mps),
            deploy_speed_mps: ej.then_some(r.ejection_speed_mps),
            too_early: ej && r.ejection_airspeed_mps > rec.max_deploy_airspeed_mps,
            never: !ej,
            descent_rate_mps: landed.then_some(r.touchdown_descent_rate_mps),
            terminal_descent_rate_mps: rec.terminal_descent_rate_mps(
                m.vehicle.dry.mass_kg,
                g0,
                ground_atm.density_kgpm3,
            ),
            landing_lat_deg: landed.then(|| self.stats.impact_lat_rad.to_degrees()),
            landing_lon_deg: landed.then(|| self.stats.impact_lon_rad.to_degrees()),
            landing_north_m: north,
            landing_east_m: east,
            landing_distance_m: north.zip(east).map(|(n, e)| n.hypot(e)),
        })
    }

    /// Offline without a board: let the host command the deployment at apogee.
    pub fn deploy_at_apogee(&mut self) {
        self.recovery.deploy_at_apogee = true;
    }

    /// Set the commanded fin deflections and TVC angles for the next steps; the actuators
    /// move toward them as the flight steps.
    pub fn command(&mut self, c: &Commands) -> Commands {
        *c
    }

    /// One fixed RK4 step of `h_s` with the commands held (zero-order hold). No allocation.
    pub fn step_rk4(&mut self, h_s: f64, cmd: &Commands) {
        if self.finished() {
            self.t_s += h_s;
            return;
        }
        self.apply_commands(cmd, h_s);
        let (t0, x0, mode, u) = (self.t_s, self.x, self.mode, self.inputs);
        let model = &self.model;
        // Every stage without the loads: the step's start loads are the last step's end
        // loads (same state; `finish_step` reads only what the commands do not change from
        // them: altitude, airspeed, rail travel).
        let mut f = |t: f64, x: &State| model.stage_derivative(t, x, mode, &u);
        let x1 = rk4_step(&mut f, t0, &x0, h_s);
        self.finish_step(t0, x0, t0 + h_s, x1, None);
    }

    /// One adaptive Dormand-Prince step of at most `h_max_s`. Returns the step taken.
    pub fn step_adaptive(&mut self, tol: Tolerance, h_max_s: f64, cmd: &Commands) -> f64 {
        if self.finished() {
            self.t_s += h_max_s;
            return h_max_s;
        }
        let mut dp = self.dp.take().unwrap_or_else(|| {
            let r = self.x.r_eci_m();
            DormandPrince::new(tol, 1e-4, [r.x, r.y, r.z])
        });
        let (t0, x0, mode) = (self.t_s, self.x, self.mode);
        let h_lim = h_max_s;
        // Commands held over the step; actuators advanced by the step actually taken.
        let u = {
            let mut a = self.actuators;
            if let Some(f) = &self.model.vehicle.fins {
                a.step(f, &cmd.fin_rad, h_lim.min(dp.h_s));
            }
            Inputs {
                fin_delta_rad: a.delta_rad,
                tvc_pitch_rad: cmd.tvc_pitch_rad,
                tvc_yaw_rad: cmd.tvc_yaw_rad,
                canopy_ejection_t_s: self.recovery.ejection_t_s,
            }
        };
        let model = &self.model;
        // The loads at the step's end come from its last (FSAL) stage.
        let mut l1: Option<Loads> = None;
        dp.keep_dense_output = mode == Mode::Rail;
        let (mut h, mut x1) = {
            let mut f = |t: f64, x: &State, endpoint: bool| {
                if endpoint {
                    let (d, l) = model.derivative(t, x, mode, &u);
                    l1 = Some(l);
                    d
                } else {
                    model.stage_derivative(t, x, mode, &u)
                }
            };
            dp.step_with(&mut f, t0, &x0, h_lim)
        };
        // End the step on the rail exit, found on the step's dense output (no re-step; the
        // step size the controller chose is kept for the next step).
        if mode == Mode::Rail {
            let travel = model.rail.travel_m;
            let s0 = model.rail_s_m(t0, &x0);
            let s1 = model.rail_s_m(t0 + h, &x1);
            if s1 > travel + 1e-6 && s0 < travel {
                if let Some(theta) = rail_exit_theta(model, &dp, t0, h, s0, s1) {
                    if let Some(x_exit) = dp.dense_output(theta) {
                        h *= theta;
                        x1 = x_exit;
                        l1 = None;
                        dp.reset();
                    }
                }
            }
        }
        if let Some(fins) = &self.model.vehicle.fins {
            self.actuators.step(fins, &cmd.fin_rad, h);
        }
        self.inputs = u;
        // self.loads already holds the loads at (t0, x0) from the previous step's end.
        let mode_before = self.mode;
        self.finish_step(t0, x0, t0 + h, x1, l1);
        if self.mode != mode_before {
            dp.reset();
        }
        self.dp = Some(dp);
        h
    }

    fn apply_commands(&mut self, cmd: &Commands, h_s: f64) {
        if let Some(f) = &self.model.vehicle.fins {
            self.actuators.step(f, &cmd.fin_rad, h_s);
        }
        self.inputs = Inputs {
            fin_delta_rad: self.actuators.delta_rad,
            tvc_pitch_rad: cmd.tvc_pitch_rad,
            tvc_yaw_rad: cmd.tvc_yaw_rad,
            canopy_ejection_t_s: self.recovery.ejection_t_s,
        };
    }

    /// Bookkeeping after a step: events, mode changes, extremes. `l1`: the loads at
    /// (t1, x1) if the step already has them.
    fn finish_step(&mut self, t0: f64, x0: State, t1: f64, x1: State, l1: Option<Loads>) {
        let l0 = self.loads;
        // Turbulence: one gust draw per step, held over the next one (the step's own end
        // loads then saw the old gust, so they are evaluated again).
        let turbulent = matches!(self.model.wind, Wind::Turbulent(_));
        if turbulent {
            let agl = l0.alt_m - self.model.ground_alt_m;
            self.model
                .wind
                .advance(t1 - t0, l0.airspeed_mps, l0.alt_m, agl);
        }
        let mut l1 = match l1 {
            Some(l) if !turbulent => l,
            _ => self.model.derivative(t1, &x1, self.mode, &self.inputs).1,
        };
        self.t_s = t1;
        self.x = x1;
        let interp = |a: f64, b: f64| {
            if (b - a).abs() > 0.0 {
                ((0.0 - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                1.0
            }
        };
        if self.mode == Mode::Rail {
            let rail_dir = self.model.rail.dir_ecf;
            let w = self.model.planet.omega_vec();
            let c = dcm_eci_to_ecf(self.model.planet.omega_radps * t1);
            let v_rel_ecf = c * (x1.v_eci_mps() - w.cross(&x1.r_eci_m()));
            let v_s = rail_dir.dot(&v_rel_ecf);
            let lifting = l1.rail_accel_mps2 > 0.0 && v_s > 0.0;
            if !self.lifted_off && !lifting {
                // Still on the pad: the vehicle turns rigidly with the Earth. Put the state
                // back on the pad exactly, so roundoff cannot let it creep down the rail.
                let r = c.transpose() * self.model.rail.r0_ecf_m;
                let v = w.cross(&r);
                self.x.0[0..3].copy_from_slice(v.as_slice());
                self.x.0[3..6].copy_from_slice(r.as_slice());
                l1 = self
                    .model
                    .derivative(t1, &self.x, self.mode, &self.inputs)
                    .1;
            } else if !self.lifted_off {
                self.lifted_off = true;
                let a = l1.rail_accel_mps2;
                let t_lift = if a > 0.0 {
                    (t1 - v_s / a).clamp(t0, t1)
                } else {
                    t0
                };
                self.push_event(EventKind::Liftoff, t_lift);
            }
            if l1.rail_s_m >= self.model.rail.travel_m {
                let f = (self.model.rail.travel_m - l0.rail_s_m) / (l1.rail_s_m - l0.rail_s_m);
                let f = if f.is_finite() {
                    f.clamp(0.0, 1.0)
                } else {
                    1.0
                };
                self.push_event(EventKind::RailExit, t0 + f * (t1 - t0));
                self.stats.rail_exit_speed_mps = l1.v_ned_mps.norm();
                self.mode = Mode::Free;
            }
        }
        // Propulsion phases.
        let prop = x1.prop();
        if !self.water_done {
            if let (Some(super::propulsion::Phase::WaterPhase), Some(p1)) = (l0.phase, l1.phase) {
                if p1 != super::propulsion::Phase::WaterPhase {
                    self.water_done = true;
                    self.push_event(EventKind::WaterExhausted, t1);
                }
            }
        }
        if !self.burned_out && self.model.vehicle.propulsion.burned_out(t1, &prop) {
            self.burned_out = true;
            self.push_event(EventKind::Burnout, t1);
        }
        // Apogee: the vertical speed changes sign after lift-off (cubic Hermite for the altitude).
        let (vz0, vz1) = (vertical_speed(&l0), vertical_speed(&l1));
        if self.lifted_off && self.climbing && vz0 > 0.0 && vz1 <= 0.0 && self.mode != Mode::Rail {
            self.climbing = false;
            let f = interp(vz0, vz1);
            let h = t1 - t0;
            let (h00, h10, h01, h11) = (
                2.0 * f.powi(3) - 3.0 * f * f + 1.0,
                f.powi(3) - 2.0 * f * f + f,
                -2.0 * f.powi(3) + 3.0 * f * f,
                f.powi(3) - f * f,
            );
            let alt = h00 * l0.alt_m + h10 * h * vz0 + h01 * l1.alt_m + h11 * h * vz1;
            self.stats.apogee_msl_m = alt.max(l0.alt_m).max(l1.alt_m);
            self.stats.apogee_t_s = t0 + f * h;
            self.push_event(EventKind::Apogee, t0 + f * h);
            if self.recovery.deploy_at_apogee {
                self.command_deploy(t0 + f * h);
            }
        }
        // The canopy leaves the head (its drag is in the next steps' derivatives).
        if let (false, Some(t_ej)) = (self.recovery.ejected, self.recovery.ejection_t_s) {
            if t1 >= t_ej && self.mode != Mode::Landed {
                self.recovery.ejected = true;
                self.push_event(EventKind::Deploy, t_ej.max(t0));
                self.recovery.ejection_alt_m = l1.alt_m;
                self.recovery.ejection_airspeed_mps = l1.airspeed_mps;
                self.recovery.ejection_speed_mps = l1.v_ned_mps.norm();
            }
        }
        // Ground contact ends the flight.
        if self.mode == Mode::Free
            && self.lifted_off
            && vz1 < 0.0
            && l1.alt_m <= self.model.ground_alt_m
        {
            let g = self.model.ground_alt_m;
            let f = interp(l0.alt_m - g, l1.alt_m - g);
            self.push_event(EventKind::Impact, t0 + f * (t1 - t0));
            self.stats.impact_speed_mps = l1.v_ned_mps.norm();
            self.stats.impact_lat_rad = l1.lat_rad;
            self.stats.impact_lon_rad = l1.lon_rad;
            self.recovery.touchdown_descent_rate_mps = l1.v_ned_mps.z;
            self.mode = Mode::Landed;
        }
        let _ = x0;
        self.loads = l1;
        self.update_stats(&l1);
    }

    /// Everything worth logging about the current state.
    pub fn observe(&self) -> Record {
        let m = &self.model;
        let (_, l) = m.derivative(self.t_s, &self.x, self.mode, &self.inputs);
        let q = self.x.q_b_to_eci();
        let c_b_to_eci = frames::dcm_b_to_ref_from_quat(&q);
        let c_eci_to_ecf = dcm_eci_to_ecf(m.planet.omega_radps * self.t_s);
        let c_b_to_ecf = c_eci_to_ecf * c_b_to_eci;
        let c_b_to_ned = frames::dcm_ecf_to_ned(l.lat_rad, l.lon_rad) * c_b_to_ecf;
        let (yaw_n, pitch_n, roll_n) = frames::euler_from_dcm_ref_to_b(&c_b_to_ned.transpose());
        let g0 = m.planet.ecf_to_geodetic(&m.rail.r0_ecf_m);
        let c_b_to_eg = frames::dcm_ecf_to_eg(g0.lat_rad, g0.lon_rad) * c_b_to_ecf;
        let (yaw_g, pitch_g, roll_g) = frames::euler_from_dcm_ref_to_b(&c_b_to_eg.transpose());
        let omega_rel = self.x.omega_b_radps() - c_b_to_eci.transpose() * m.planet.omega_vec();
        Record {
            t_s: self.t_s,
            r_eci_m: self.x.r_eci_m(),
            v_eci_mps: self.x.v_eci_mps(),
            r_ecf_m: c_eci_to_ecf * self.x.r_eci_m(),
            lat_deg: l.lat_rad.to_degrees(),
            lon_deg: l.lon_rad.to_degrees(),
            alt_m: l.alt_m,
            v_ned_mps: l.v_ned_mps,
            euler_ned_deg: [
                yaw_n.to_degrees(),
                pitch_n.to_degrees(),
                roll_n.to_degrees(),
            ],
            euler_eg_deg: [
                yaw_g.to_degrees(),
                pitch_g.to_degrees(),
                roll_g.to_degrees(),
            ],
            q_b_to_eci: q,
            omega_b_radps: self.x.omega_b_radps(),
            omega_rel_b_radps: omega_rel,
            loads: l,
            fin_deg: self.actuators.delta_rad.map(f64::to_degrees),
            tvc_deg: [
                self.inputs.tvc_pitch_rad.to_degrees(),
                self.inputs.tvc_yaw_rad.to_degrees(),
            ],
            mode: self.mode,
        }
    }

    /// Earth-fixed rotation body-to-ECF (for sensors).
    pub fn dcm_b_to_ecf(&self) -> Matrix3<f64> {
        dcm_eci_to_ecf(self.model.planet.omega_radps * self.t_s)
            * frames::dcm_b_to_ref_from_quat(&self.x.q_b_to_eci())
    }
}

/// Where in the last step of `dp` (from t0, of size h, rail travel s0 at its start and s1 at
/// its end) the rail travel reaches the rail's end: the fraction theta of the step, by
/// regula falsi (Illinois) on the dense output, at or just past the end (within 1 nm) so that
/// the step ending there leaves the rail.
fn rail_exit_theta(
    model: &Model,
    dp: &DormandPrince,
    t0: f64,
    h: f64,
    s0: f64,
    s1: f64,
) -> Option<f64> {
    let travel = model.rail.travel_m;
    let g = |theta: f64| -> Option<f64> {
        let x = dp.dense_output(theta)?;
        Some(model.rail_s_m(t0 + theta * h, &x) - travel)
    };
    let (mut lo, mut g_lo, mut hi, mut g_hi) = (0.0, s0 - travel, 1.0, s1 - travel);
    let mut last_side = 0;
    for _ in 0..60 {
        if g_hi <= 1e-9 || hi - lo <= 1e-15 {
            break;
        }
        let mut theta = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(theta > lo && theta < hi) {
            theta = 0.5 * (lo + hi);
        }
        let g_theta = g(theta)?;
        if g_theta >= 0.0 {
            (hi, g_hi) = (theta, g_theta);
            if last_side == 1 {
                g_lo *= 0.5;
            }
            last_side = 1;
        } else {
            (lo, g_lo) = (theta, g_theta);
            if last_side == -1 {
                g_hi *= 0.5;
            }
            last_side = -1;
        }
    }
    Some(hi)
}

/// One logged sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    pub t_s: f64,
    pub r_eci_m: Vector3<f64>,
    pub v_eci_mps: Vector3<f64>,
    pub r_ecf_m: Vector3<f64>,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_m: f64,
    pub v_ned_mps: Vector3<f64>,
    /// Yaw, pitch, roll relative to local NED (3-2-1).
    pub euler_ned_deg: [f64; 3],
    /// Yaw, pitch, roll relative to the thesis' EG frame at the launch site (eq. 3.16-3.18).
    pub euler_eg_deg: [f64; 3],
    pub q_b_to_eci: Quaternion<f64>,
    /// Inertial body rates.
    pub omega_b_radps: Vector3<f64>,
    /// Body rates relative to the Earth.
    pub omega_rel_b_radps: Vector3<f64>,
    pub loads: Loads,
    pub fin_deg: [f64; FIN_COUNT],
    pub tvc_deg: [f64; 2],
    pub mode: Mode,
}

/// When an offline flight stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Until {
    Apogee,
    Impact,
    Time(f64),
}

/// Options of an offline flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyOptions {
    pub integrator: Integrator,
    pub until: Until,
    /// Output sample interval (records passed to the sink).
    pub output_interval_s: f64,
    /// Hard stop whatever happens.
    pub max_time_s: f64,
}

impl Default for FlyOptions {
    fn default() -> Self {
        FlyOptions {
            integrator: Integrator::Rk4 { rate_hz: 1000.0 },
            until: Until::Impact,
            output_interval_s: 0.01,
            max_time_s: 3600.0,
        }
    }
}

/// Fly a flight offline to `opts.until`, calling `sink` with a record every output interval,
/// and `commands(t)` for the commands (e.g. a sequence). Returns the finished flight.
pub fn fly(
    mut flight: Flight,
    opts: &FlyOptions,
    commands: &mut dyn FnMut(f64) -> Commands,
    sink: &mut dyn FnMut(&Record),
) -> Flight {
    let stop_t = match opts.until {
        Until::Time(t) => t.min(opts.max_time_s),
        _ => opts.max_time_s,
    };
    let dt_out = opts.output_interval_s.max(1e-6);
    let mut next_out = 0.0;
    let mut k_out: u64 = 0;
    let done = |f: &Flight| match opts.until {
        Until::Apogee => f.event_time(EventKind::Apogee).is_some() || f.finished(),
        Until::Impact => f.finished(),
        Until::Time(_) => false,
    };
    sink(&flight.observe());
    k_out += 1;
    next_out += dt_out;
    // A state that is no longer finite will not become so again: stop there.
    let diverged = |f: &Flight| !f.x.0.iter().all(|v| v.is_finite());
    match opts.integrator {
        Integrator::Rk4 { rate_hz } => {
            let h = 1.0 / rate_hz;
            let mut n: u64 = 0;
            while flight.t_s < stop_t - 1e-12 && !done(&flight) && !diverged(&flight) {
                let cmd = commands(flight.t_s);
                flight.step_rk4(h, &cmd);
                n += 1;
                flight.t_s = n as f64 * h; // no drift of the clock
                if flight.t_s >= next_out - 1e-9 || done(&flight) {
                    sink(&flight.observe());
                    k_out += 1;
                    next_out = k_out as f64 * dt_out;
                }
            }
        }
        Integrator::DormandPrince(tol) => {
            while flight.t_s < stop_t - 1e-12 && !done(&flight) && !diverged(&flight) {
                let cmd = commands(flight.t_s);
                let h_max = (next_out - flight.t_s).min(stop_t - flight.t_s).max(1e-9);
                flight.step_adaptive(tol, h_max, &cmd);
                if flight.t_s >= next_out - 1e-9 || done(&flight) {
                    sink(&flight.observe());
                    if flight.t_s >= next_out - 1e-9 {
                        k_out += 1;
                        next_out = k_out as f64 * dt_out;
                    }
                }
            }
        }
    }
    flight
}
