//! The catalogue of effects a nominal model can lack (docs/gap-effects.md), and the
//! [`Scenario`] they edit: everything a flight and its log depend on. An effect only edits
//! the scenario's configuration (vehicle TOML form, site, sensors, log timing); it never
//! forks the model's code path.
//!
//! Effect specs on the command line are `NAME[:k=v,...]`; parameters not given are drawn
//! from the effect's synthetic range (a magnitude a user would meet) by [`EffectSpec::resolve`].
use crate::model::propulsion::{PropulsionConfig, WaterRocketConfig};
use crate::model::sim::SiteConfig;
use crate::model::vehicle::{preset_text, read_vehicle_file, Vehicle, VehicleConfig};
use crate::model::wind::{TurbulenceConfig, WindConfig};
use crate::sensors::SensorsConfig;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

/// Everything a flight and its log depend on.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The vehicle file's TOML form (so that effects can edit it).
    pub vehicle: VehicleConfig,
    /// Where files the vehicle names are read from (`None`: the embedded preset data).
    pub vehicle_dir: Option<PathBuf>,
    pub site: SiteConfig,
    pub sensors: SensorsConfig,
    /// Logger clock offset: the log's `t_s` of ignition (t = 0 of the flight).
    pub time_offset_s: f64,
    /// Latency of the IMU samples (accelerometer and gyro) on top of the sensors' own: a
    /// sample logged at t carries the truth of t - latency_s.
    pub latency_s: f64,
    /// Seed of the scenario's random sub-models (the turbulence realisation).
    pub seed: u64,
}

impl Scenario {
    /// A scenario from a vehicle (preset name or TOML path), a site (built-in name or path;
    /// default: the vehicle's `default_site`, else `default`) and the sensors (default: the
    /// vehicle's `[sensors]` table, else the built-in suite). Clock offset and latency 0.
    pub fn load(
        vehicle: &str,
        site: Option<&str>,
        sensors: Option<SensorsConfig>,
    ) -> Result<Scenario, String> {
        let (text, file, dir) = match preset_text(vehicle) {
            Some(t) => (t.to_string(), format!("preset {vehicle}"), None),
            None => {
                let t = std::fs::read_to_string(vehicle).map_err(|e| {
                    format!("{vehicle}: not a preset and not a readable vehicle file: {e}")
                })?;
                let dir = std::path::Path::new(vehicle)
                    .parent()
                    .unwrap_or(std::path::Path::new("."))
                    .to_path_buf();
                (t, vehicle.to_string(), Some(dir))
            }
        };
        // Check the file the way the model does (errors name file, key and reason).
        Vehicle::from_toml(&text, &file, dir.clone()).map_err(|e| e.to_string())?;
        let cfg: VehicleConfig = toml::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
        let site_name = site
            .map(str::to_string)
            .or_else(|| cfg.default_site.clone())
            .unwrap_or_else(|| "default".into());
        let site = SiteConfig::load(&site_name)?;
        let sensors = match (sensors, &cfg.sensors) {
            (Some(s), _) => s,
            (None, Some(v)) => v
                .clone()
                .try_into()
                .map_err(|e| format!("{file}: key `sensors`: {e}"))?,
            (None, None) => SensorsConfig::default(),
        };
        Ok(Scenario {
            vehicle: cfg,
            vehicle_dir: dir,
            site,
            sensors,
            time_offset_s: 0.0,
            latency_s: 0.0,
            seed: 0,
        })
    }

    /// The checked vehicle of the scenario.
    pub fn build_vehicle(&self) -> Result<Vehicle, String> {
        let dir = self.vehicle_dir.as_deref();
        let mut read = |name: &str| read_vehicle_file(dir, name);
        Vehicle::from_config(&self.vehicle, &mut read).map_err(|(section, reason)| {
            format!("vehicle {}: {section}: {reason}", self.vehicle.name)
        })
    }
}

/// The effects' names, as the report uses them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EffectName {
    ThrustCurve,
    Wind,
    CgOffset,
    ThrustMisalignment,
    FinMisalignment,
    Drag,
    AccelBias,
    AccelScale,
    SensorMisalignment,
    TimeOffset,
    RailFriction,
}

/// One parameter of an effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    pub key: &'static str,
    pub unit: &'static str,
    /// Prior of the fit: mean and standard deviation.
    pub prior_mean: f64,
    pub prior_sigma: f64,
    /// The value that leaves the nominal model unchanged.
    pub neutral: f64,
    pub doc: &'static str,
}

const fn p(
    key: &'static str,
    unit: &'static str,
    prior_mean: f64,
    prior_sigma: f64,
    neutral: f64,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        key,
        unit,
        prior_mean,
        prior_sigma,
        neutral,
        doc,
    }
}

const THRUST_CURVE: &[ParamSpec] = &[
    p(
        "cd_scale",
        "1",
        1.0,
        0.05,
        1.0,
        "factor on the nozzle's discharge coefficient",
    ),
    p(
        "p0_scale",
        "1",
        1.0,
        0.05,
        1.0,
        "factor on the initial (absolute) tank pressure",
    ),
];
const WIND: &[ParamSpec] = &[
    p(
        "north_mps",
        "m/s",
        0.0,
        3.0,
        0.0,
        "steady wind's velocity toward the north",
    ),
    p(
        "east_mps",
        "m/s",
        0.0,
        3.0,
        0.0,
        "steady wind's velocity toward the east",
    ),
    p(
        "w20_mps",
        "m/s",
        0.0,
        3.0,
        0.0,
        "Dryden turbulence's W20 (sigma_w = 0.1 W20)",
    ),
];
const CG_OFFSET: &[ParamSpec] = &[
    p(
        "y_m",
        "m",
        0.0,
        0.006,
        0.0,
        "dry c.g. offset toward body +y (fin A, right)",
    ),
    p(
        "z_m",
        "m",
        0.0,
        0.006,
        0.0,
        "dry c.g. offset toward body +z (belly, fin B)",
    ),
];
const THRUST_MISALIGNMENT: &[ParamSpec] = &[
    p(
        "pitch_deg",
        "deg",
        0.0,
        2.0,
        0.0,
        "thrust pitch angle (+: tail to +z, nose up)",
    ),
    p(
        "yaw_deg",
        "deg",
        0.0,
        2.0,
        0.0,
        "thrust yaw angle (+: tail to +y, nose left)",
    ),
];
const FIN_MISALIGNMENT: &[ParamSpec] = &[p(
    "offset_deg",
    "deg",
    0.0,
    2.0,
    0.0,
    "fixed offset on all four fins (+: rolls negatively)",
)];
const DRAG: &[ParamSpec] = &[p(
    "scale",
    "1",
    1.0,
    0.2,
    1.0,
    "factor on the drag coefficients",
)];
const ACCEL_BIAS: &[ParamSpec] = &[
    p(
        "x_mps2",
        "m/s^2",
        0.0,
        0.3,
        0.0,
        "accelerometer bias, sensor x",
    ),
    p(
        "y_mps2",
        "m/s^2",
        0.0,
        0.3,
        0.0,
        "accelerometer bias, sensor y",
    ),
    p(
        "z_mps2",
        "m/s^2",
        0.0,
        0.3,
        0.0,
        "accelerometer bias, sensor z",
    ),
];
const ACCEL_SCALE: &[ParamSpec] = &[
    p(
        "x",
        "1",
        0.0,
        0.03,
        0.0,
        "accelerometer scale-factor error, x (0.01 = 1 %)",
    ),
    p(
        "y",
        "1",
        0.0,
        0.03,
        0.0,
        "accelerometer scale-factor error, y",
    ),
    p(
        "z",
        "1",
        0.0,
        0.03,
        0.0,
        "accelerometer scale-factor error, z",
    ),
];
const SENSOR_MISALIGNMENT: &[ParamSpec] = &[
    p(
        "x_deg",
        "deg",
        0.0,
        2.5,
        0.0,
        "IMU rotation vector about body x (roll)",
    ),
    p(
        "y_deg",
        "deg",
        0.0,
        2.5,
        0.0,
        "IMU rotation vector about body y (pitch)",
    ),
    p(
        "z_deg",
        "deg",
        0.0,
        2.5,
        0.0,
        "IMU rotation vector about body z (yaw)",
    ),
];
const TIME_OFFSET: &[ParamSpec] = &[
    p(
        "latency_s",
        "s",
        0.0,
        0.2,
        0.0,
        "IMU (accelerometer, gyro) latency",
    ),
    p(
        "clock_offset_s",
        "s",
        0.0,
        30.0,
        0.0,
        "extra logger clock offset",
    ),
];
const RAIL_FRICTION: &[ParamSpec] = &[p(
    "mu",
    "1",
    0.0,
    0.2,
    0.0,
    "Coulomb friction coefficient on the rail",
)];

impl EffectName {
    pub const ALL: [EffectName; 11] = [
        EffectName::ThrustCurve,
        EffectName::Wind,
        EffectName::CgOffset,
        EffectName::ThrustMisalignment,
        EffectName::FinMisalignment,
        EffectName::Drag,
        EffectName::AccelBias,
        EffectName::AccelScale,
        EffectName::SensorMisalignment,
        EffectName::TimeOffset,
        EffectName::RailFriction,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            EffectName::ThrustCurve => "thrust_curve",
            EffectName::Wind => "wind",
            EffectName::CgOffset => "cg_offset",
            EffectName::ThrustMisalignment => "thrust_misalignment",
            EffectName::FinMisalignment => "fin_misalignment",
            EffectName::Drag => "drag",
            EffectName::AccelBias => "accel_bias",
            EffectName::AccelScale => "accel_scale",
            EffectName::SensorMisalignment => "sensor_misalignment",
            EffectName::TimeOffset => "time_offset",
            EffectName::RailFriction => "rail_friction",
        }
    }

    /// The effect of a name; an unknown name is an error listing the valid ones.
    pub fn parse(s: &str) -> Result<EffectName, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|e| e.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown effect `{s}` (valid: {})",
                    Self::ALL.map(|e| e.as_str()).join(", ")
                )
            })
    }

    /// The parameters, in the order [`EffectName::apply`] takes them.
    pub fn params(&self) -> &'static [ParamSpec] {
        match self {
            EffectName::ThrustCurve => THRUST_CURVE,
            EffectName::Wind => WIND,
            EffectName::CgOffset => CG_OFFSET,
            EffectName::ThrustMisalignment => THRUST_MISALIGNMENT,
            EffectName::FinMisalignment => FIN_MISALIGNMENT,
            EffectName::Drag => DRAG,
            EffectName::AccelBias => ACCEL_BIAS,
            EffectName::AccelScale => ACCEL_SCALE,
            EffectName::SensorMisalignment => SENSOR_MISALIGNMENT,
            EffectName::TimeOffset => TIME_OFFSET,
            EffectName::RailFriction => RAIL_FRICTION,
        }
    }

    /// The parameter values that leave the scenario as it is (`apply` of these is a no-op,
    /// except `thrust_curve` on a simplified-thrust vehicle, which switches the model).
    pub fn neutral(&self) -> Vec<f64> {
        self.params().iter().map(|p| p.neutral).collect()
    }

    /// The physical mechanism the effect changes (one line, for reports and docs).
    pub fn mechanism(&self) -> &'static str {
        match self {
            EffectName::ThrustCurve => "thrust: the thermodynamic (polytropic) water rocket instead of the thesis' T = (p_e - p_a) A_e, or a discharge-coefficient / initial-pressure error of the thermodynamic one",
            EffectName::Wind => "air-relative velocity: steady wind plus Dryden gusts (MIL-F-8785C low altitude): weathercocking, drift, lateral specific force",
            EffectName::CgOffset => "moment of thrust, aerodynamic and fin forces about a c.g. off the body axis: the rocket turns toward the heavy side",
            EffectName::ThrustMisalignment => "thrust direction tilted in the body: a side force and a moment at the nozzle",
            EffectName::FinMisalignment => "fixed fin offset: a roll moment (and the roll rate the gyro and magnetometer see)",
            EffectName::Drag => "axial aerodynamic force: coast deceleration, apogee",
            EffectName::AccelBias => "accelerometer reading: a constant offset per axis (seen on the pad)",
            EffectName::AccelScale => "accelerometer reading: a gain error per axis (largest under thrust)",
            EffectName::SensorMisalignment => "IMU axes rotated from the body: the pad's gravity and the thrust leak into the lateral axes",
            EffectName::TimeOffset => "log timing: IMU latency relative to the other streams, and the logger's clock offset",
            EffectName::RailFriction => "Coulomb friction on the rail's normal load: later lift-off, lower rail-exit speed (needs a normal load: an inclined rail or lateral loads)",
        }
    }

    /// The documented synthetic range (what [`EffectName::draw`] draws from).
    pub fn synthetic_range(&self) -> &'static str {
        match self {
            EffectName::ThrustCurve => "simplified nominal: the switch alone (cd_scale = p0_scale = 1); thermodynamic nominal: cd_scale U(0.85, 0.97) and p0_scale 1 +/- U(0.03, 0.10)",
            EffectName::Wind => "speed U(1, 6) m/s from a direction U(0, 360) deg; W20 = speed x U(0.8, 1.5)",
            EffectName::CgOffset => "magnitude U(2, 10) mm in a direction U(0, 360) deg in the body y-z plane",
            EffectName::ThrustMisalignment => "magnitude U(0.5, 3) deg in a direction U(0, 360) deg",
            EffectName::FinMisalignment => "magnitude U(0.5, 3) deg, random sign",
            EffectName::Drag => "U(0.7, 1.4), at least 10 % from 1",
            EffectName::AccelBias => "each axis U(0.1, 0.5) m/s^2, random sign",
            EffectName::AccelScale => "each axis U(1, 5) %, random sign",
            EffectName::SensorMisalignment => "rotation of U(1, 4) deg about a random axis",
            EffectName::TimeOffset => "latency U(0.05, 0.5) s; clock offset U(0, 30) s",
            EffectName::RailFriction => "mu U(0.1, 0.4)",
        }
    }

    /// Draw parameter values from the synthetic range (the scenario tells what the nominal
    /// is, for `thrust_curve`).
    pub fn draw(&self, scenario: &Scenario, rng: &mut impl Rng) -> Vec<f64> {
        let sign = |r: &mut dyn rand::RngCore| if r.random::<bool>() { 1.0 } else { -1.0 };
        let polar = |r: &mut dyn rand::RngCore, lo: f64, hi: f64| {
            let m = r.random_range(lo..hi);
            let a = r.random_range(0.0..std::f64::consts::TAU);
            vec![m * a.cos(), m * a.sin()]
        };
        match self {
            EffectName::ThrustCurve => match scenario.vehicle.propulsion {
                PropulsionConfig::WaterThesis(_) => vec![1.0, 1.0],
                _ => {
                    let cd = rng.random_range(0.85..0.97);
                    let dp = rng.random_range(0.03..0.10) * sign(rng);
                    vec![cd, 1.0 + dp]
                }
            },
            EffectName::Wind => {
                let s = rng.random_range(1.0..6.0);
                let from = rng.random_range(0.0..360.0_f64);
                let v = crate::model::wind::Wind::from_speed_direction(s, from);
                let w20 = s * rng.random_range(0.8..1.5);
                vec![v.x, v.y, w20]
            }
            EffectName::CgOffset => polar(rng, 0.002, 0.010),
            EffectName::ThrustMisalignment => polar(rng, 0.5, 3.0),
            EffectName::FinMisalignment => vec![rng.random_range(0.5..3.0) * sign(rng)],
            EffectName::Drag => {
                let k = if rng.random::<bool>() {
                    rng.random_range(0.7..0.9)
                } else {
                    rng.random_range(1.1..1.4)
                };
                vec![k]
            }
            EffectName::AccelBias => (0..3)
                .map(|_| rng.random_range(0.1..0.5) * sign(rng))
                .collect(),
            EffectName::AccelScale => (0..3)
                .map(|_| rng.random_range(0.01..0.05) * sign(rng))
                .collect(),
            EffectName::SensorMisalignment => {
                // A uniformly random axis: a normalised Gaussian vector.
                let v: Vec<f64> = (0..3)
                    .map(|_| {
                        rand_distr::Distribution::<f64>::sample(&rand_distr::StandardNormal, rng)
                    })
                    .collect();
                let n = (v.iter().map(|x| x * x).sum::<f64>()).sqrt().max(1e-12);
                let m = rng.random_range(1.0..4.0);
                v.iter().map(|x| x / n * m).collect()
            }
            EffectName::TimeOffset => {
                vec![rng.random_range(0.05..0.5), rng.random_range(0.0..30.0)]
            }
            EffectName::RailFriction => vec![rng.random_range(0.1..0.4)],
        }
    }

    /// Apply the effect with `params` (in [`EffectName::params`] order) to a scenario.
    pub fn apply(&self, params: &[f64], s: &mut Scenario) -> Result<(), String> {
        let name = self.as_str();
        let spec = self.params();
        if params.len() != spec.len() {
            return Err(format!(
                "{name}: takes {} parameters ({}), got {}",
                spec.len(),
                spec.iter().map(|p| p.key).collect::<Vec<_>>().join(", "),
                params.len()
            ));
        }
        for (p, v) in spec.iter().zip(params) {
            if !v.is_finite() {
                return Err(format!("{name}: key `{}`: must be finite, got {v}", p.key));
            }
        }
        // The neutral values change nothing (the thesis' thrust switch aside).
        if *self != EffectName::ThrustCurve && params.iter().zip(spec).all(|(v, p)| *v == p.neutral)
        {
            return Ok(());
        }
        let bad = |key: &str, reason: String| format!("{name}: key `{key}`: {reason}");
        match self {
            EffectName::ThrustCurve => {
                let (cd, p0) = (params[0], params[1]);
                if !(cd > 0.0 && cd <= 1.2) {
                    return Err(bad("cd_scale", format!("must be in (0, 1.2], got {cd}")));
                }
                if !(p0 > 0.2 && p0 < 5.0) {
                    return Err(bad("p0_scale", format!("must be in (0.2, 5), got {p0}")));
                }
                let diameter_m = s.vehicle.structure.diameter_m;
                let mut w = match &s.vehicle.propulsion {
                    PropulsionConfig::Water(w) => w.clone(),
                    PropulsionConfig::WaterThesis(t) => thermodynamic_of_thesis(t, diameter_m),
                    _ => {
                        return Err(format!(
                            "{name}: needs a water rocket (`water` or `water_thesis` propulsion), vehicle `{}` has another",
                            s.vehicle.name
                        ))
                    }
                };
                w.discharge_coefficient = (w.discharge_coefficient * cd).min(1.0);
                w.initial_pressure_pa *= p0;
                s.vehicle.propulsion = PropulsionConfig::Water(w);
            }
            EffectName::Wind => {
                let (n, e, w20) = (params[0], params[1], params[2]);
                if w20 < 0.0 {
                    return Err(bad("w20_mps", format!("must be >= 0, got {w20}")));
                }
                // Adds to a steady mean wind the site may have.
                let base = match &s.site.wind {
                    WindConfig::None => [0.0; 3],
                    WindConfig::Steady { .. } => {
                        let v = crate::model::wind::Wind::from_config(&s.site.wind)
                            .map_err(|e| format!("{name}: site wind: {e}"))?
                            .ned_mps(0.0);
                        [v.x, v.y, v.z]
                    }
                    WindConfig::Profile { .. } => {
                        return Err(format!(
                            "{name}: the site has a wind profile; give it a steady wind or none"
                        ))
                    }
                };
                if n != 0.0 || e != 0.0 || base != [0.0; 3] {
                    s.site.wind = WindConfig::Steady {
                        speed_mps: None,
                        from_deg: None,
                        ned_mps: Some([base[0] + n, base[1] + e, base[2]]),
                    };
                }
                if w20 > 0.0 {
                    s.site.turbulence = Some(TurbulenceConfig {
                        w20_mps: w20,
                        seed: s.seed,
                        min_airspeed_mps: 1.0,
                    });
                }
            }
            EffectName::CgOffset => {
                let o = &mut s.vehicle.structure.cg_offset_m;
                o[0] += params[0];
                o[1] += params[1];
                let r = 0.5 * s.vehicle.structure.diameter_m;
                if o[0].abs() >= r || o[1].abs() >= r {
                    return Err(bad(
                        "y_m",
                        format!("the offset must stay inside the body (radius {r} m)"),
                    ));
                }
            }
            EffectName::ThrustMisalignment => {
                if s.vehicle.tvc.is_some() {
                    return Err(format!(
                        "{name}: vehicle `{}` has a [tvc] gimbal; its misalignment is a TVC offset (not modelled)",
                        s.vehicle.name
                    ));
                }
                let m = &mut s.vehicle.structure.thrust_misalignment_deg;
                m[0] += params[0];
                m[1] += params[1];
                if m[0].abs() >= 45.0 || m[1].abs() >= 45.0 {
                    return Err(bad("pitch_deg", "must stay below 45 deg".into()));
                }
            }
            EffectName::FinMisalignment => {
                let Some(f) = &mut s.vehicle.fins else {
                    return Err(format!(
                        "{name}: vehicle `{}` has no [fins] to misalign",
                        s.vehicle.name
                    ));
                };
                for o in f.offset_deg.iter_mut() {
                    *o += params[0];
                }
                if f.offset_deg.iter().any(|o| o.abs() >= 45.0) {
                    return Err(bad("offset_deg", "must stay below 45 deg".into()));
                }
            }
            EffectName::Drag => {
                if params[0] < 0.0 {
                    return Err(bad("scale", format!("must be >= 0, got {}", params[0])));
                }
                s.vehicle.aero.drag_scale *= params[0];
            }
            EffectName::AccelBias => {
                for (b, v) in s.sensors.accel.bias.iter_mut().zip(params) {
                    *b += v;
                }
            }
            EffectName::AccelScale => {
                let a = &mut s.sensors.accel;
                if params.iter().any(|k| *k <= -1.0) {
                    return Err(bad("x", "a scale error must be > -1".into()));
                }
                match (&mut a.scale_factor, &mut a.scale_factor_ppm) {
                    (Some(g), _) => {
                        for (g, k) in g.iter_mut().zip(params) {
                            *g *= 1.0 + k;
                        }
                    }
                    (None, ppm) => {
                        let base = ppm.unwrap_or([0.0; 3]);
                        *ppm = Some([
                            base[0] + params[0] * 1e6,
                            base[1] + params[1] * 1e6,
                            base[2] + params[2] * 1e6,
                        ]);
                    }
                }
            }
            EffectName::SensorMisalignment => {
                let theta = [
                    params[0].to_radians(),
                    params[1].to_radians(),
                    params[2].to_radians(),
                ];
                if theta.iter().map(|x| x * x).sum::<f64>().sqrt() > 0.5 {
                    return Err(bad("x_deg", "the rotation must stay below ~28 deg".into()));
                }
                let rot = nalgebra::Rotation3::new(nalgebra::Vector3::from(theta));
                // C = R(theta)^T after any existing C (sensors/config.rs).
                let c = rot.matrix().transpose();
                s.sensors.accel.turn(&c);
                s.sensors.gyro.turn(&c);
                s.sensors.mag.turn(&c);
            }
            EffectName::TimeOffset => {
                if params[0] < 0.0 {
                    return Err(bad("latency_s", format!("must be >= 0, got {}", params[0])));
                }
                s.latency_s += params[0];
                s.time_offset_s += params[1];
            }
            EffectName::RailFriction => {
                if params[0] < 0.0 {
                    return Err(bad("mu", format!("must be >= 0, got {}", params[0])));
                }
                s.site.rail_friction_coefficient += params[0];
            }
        }
        Ok(())
    }
}

impl fmt::Display for EffectName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The thermodynamic water rocket a `water_thesis` vehicle stands for: the same water and
/// pressure (absolute), in the 12.6 l ELEKTRON I tank (thesis Table 5.1) with the
/// `elektron-1` preset's nozzle (10 mm, C_d 0.98), adiabatic expansion, and a tank 5 mm
/// narrower than the body.
pub fn thermodynamic_of_thesis(
    t: &crate::model::propulsion::WaterThesisConfig,
    body_diameter_m: f64,
) -> WaterRocketConfig {
    WaterRocketConfig {
        tank_volume_m3: 0.0126,
        water_volume_m3: t.water_mass_kg / 998.0,
        initial_pressure_pa: t.exit_pressure_pa,
        pressure_is_gauge: false,
        initial_air_temperature_k: 288.15,
        nozzle_diameter_m: 0.010,
        discharge_coefficient: 0.98,
        polytropic_exponent: 1.4,
        tank_inner_diameter_m: (body_diameter_m - 0.005).max(0.5 * body_diameter_m),
        nozzle_from_nose_m: t.nozzle_from_nose_m,
        water_density_kgpm3: 998.0,
    }
}

/// An effect with all its parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    pub name: EffectName,
    /// Parameter values by key (every key of the effect).
    pub params: BTreeMap<String, f64>,
}

impl Effect {
    /// The parameter values in [`EffectName::params`] order.
    pub fn values(&self) -> Vec<f64> {
        self.name
            .params()
            .iter()
            .map(|p| self.params.get(p.key).copied().unwrap_or(p.neutral))
            .collect()
    }

    pub fn from_values(name: EffectName, values: &[f64]) -> Effect {
        Effect {
            name,
            params: name
                .params()
                .iter()
                .zip(values)
                .map(|(p, v)| (p.key.to_string(), *v))
                .collect(),
        }
    }

    pub fn apply(&self, s: &mut Scenario) -> Result<(), String> {
        self.name.apply(&self.values(), s)
    }
}

/// An effect as given on the command line: some parameters, the rest to be drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectSpec {
    pub name: EffectName,
    pub given: BTreeMap<String, f64>,
}

impl EffectSpec {
    /// Parse `NAME[:k=v,...]`. Errors name the effect, the key and the reason; an unknown
    /// effect or key lists the valid ones.
    pub fn parse(text: &str) -> Result<EffectSpec, String> {
        let text = text.trim();
        let (name, rest) = match text.split_once(':') {
            Some((n, r)) => (n.trim(), Some(r)),
            None => (text, None),
        };
        let name = EffectName::parse(name)?;
        let keys: Vec<&str> = name.params().iter().map(|p| p.key).collect();
        let mut given = BTreeMap::new();
        for kv in rest.into_iter().flat_map(|r| r.split(',')) {
            let kv = kv.trim();
            if kv.is_empty() {
                continue;
            }
            let Some((k, v)) = kv.split_once('=') else {
                return Err(format!("{name}: `{kv}`: expected key=value"));
            };
            let (k, v) = (k.trim(), v.trim());
            if !keys.contains(&k) {
                return Err(format!(
                    "{name}: unknown key `{k}` (valid: {})",
                    keys.join(", ")
                ));
            }
            let x: f64 = v
                .parse()
                .map_err(|_| format!("{name}: key `{k}`: `{v}` is not a number"))?;
            if !x.is_finite() {
                return Err(format!("{name}: key `{k}`: must be finite, got {v}"));
            }
            if given.insert(k.to_string(), x).is_some() {
                return Err(format!("{name}: key `{k}`: given twice"));
            }
        }
        Ok(EffectSpec { name, given })
    }

    /// All parameters: the given ones, the others drawn from the synthetic range.
    pub fn resolve(&self, scenario: &Scenario, rng: &mut impl Rng) -> Effect {
        let drawn = self.name.draw(scenario, rng);
        let params = self
            .name
            .params()
            .iter()
            .zip(drawn)
            .map(|(p, d)| {
                (
                    p.key.to_string(),
                    self.given.get(p.key).copied().unwrap_or(d),
                )
            })
            .collect();
        Effect {
            name: self.name,
            params,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn scenario(v: &str) -> Scenario {
        Scenario::load(v, None, None).unwrap()
    }

    #[test]
    fn names_round_trip_and_unknown_ones_list_the_valid() {
        for e in EffectName::ALL {
            assert_eq!(EffectName::parse(e.as_str()).unwrap(), e);
            let j = serde_json::to_string(&e).unwrap();
            assert_eq!(j, format!("\"{}\"", e.as_str()));
        }
        let e = EffectName::parse("gusts").unwrap_err();
        assert!(e.contains("gusts") && e.contains("rail_friction") && e.contains("thrust_curve"));
    }

    #[test]
    fn specs_parse_and_errors_name_effect_key_and_reason() {
        let s = EffectSpec::parse("wind:north_mps=2,east_mps=-1.5").unwrap();
        assert_eq!(s.name, EffectName::Wind);
        assert_eq!(s.given["north_mps"], 2.0);
        assert_eq!(s.given["east_mps"], -1.5);
        assert!(EffectSpec::parse("drag").unwrap().given.is_empty());
        let e = EffectSpec::parse("drag:k=2").unwrap_err();
        assert!(
            e.contains("drag") && e.contains("`k`") && e.contains("scale"),
            "{e}"
        );
        let e = EffectSpec::parse("drag:scale=abc").unwrap_err();
        assert!(
            e.contains("drag") && e.contains("scale") && e.contains("not a number"),
            "{e}"
        );
        let e = EffectSpec::parse("drag:scale").unwrap_err();
        assert!(e.contains("key=value"), "{e}");
        let e = EffectSpec::parse("drag:scale=1,scale=2").unwrap_err();
        assert!(e.contains("twice"), "{e}");
        let e = EffectSpec::parse("drag:scale=inf").unwrap_err();
        assert!(e.contains("finite"), "{e}");
        let mut sc = scenario("elektron-1");
        let e = EffectName::Drag.apply(&[-1.0], &mut sc).unwrap_err();
        assert!(
            e.contains("drag") && e.contains("scale") && e.contains(">= 0"),
            "{e}"
        );
        let e = EffectName::Drag.apply(&[1.0, 2.0], &mut sc).unwrap_err();
        assert!(e.contains("takes 1"), "{e}");
    }

    #[test]
    fn neutral_parameters_leave_the_scenario_alone() {
        for v in ["elektron-1", "elektron-1-thesis"] {
            for e in EffectName::ALL {
                let mut s = scenario(v);
                let before = s.clone();
                e.apply(&e.neutral(), &mut s).unwrap();
                if e == EffectName::ThrustCurve && v == "elektron-1-thesis" {
                    assert_ne!(s, before);
                } else {
                    assert_eq!(s, before, "{e} on {v}");
                }
            }
        }
    }

    #[test]
    fn thrust_curve_switches_the_thesis_thrust_to_the_elektron_1_water_model() {
        let mut s = scenario("elektron-1-thesis");
        EffectName::ThrustCurve.apply(&[1.0, 1.0], &mut s).unwrap();
        // The elektron-1 preset's water rocket, with the thesis' 2.7 kg of water (the
        // preset's 2.7 l at 998 kg/m^3 is 2.6946 kg).
        let PropulsionConfig::Water(mut w) = s.vehicle.propulsion.clone() else {
            panic!()
        };
        assert!((w.water_volume_m3 * 998.0 - 2.7).abs() < 1e-12);
        w.water_volume_m3 = 0.0027;
        assert_eq!(
            PropulsionConfig::Water(w),
            scenario("elektron-1").vehicle.propulsion
        );
        s.build_vehicle().unwrap();
        // On a thermodynamic vehicle: discharge coefficient and pressure scaled.
        let mut s = scenario("elektron-1");
        EffectName::ThrustCurve.apply(&[0.9, 1.05], &mut s).unwrap();
        let PropulsionConfig::Water(w) = &s.vehicle.propulsion else {
            panic!()
        };
        assert!((w.discharge_coefficient - 0.98 * 0.9).abs() < 1e-12);
        assert!((w.initial_pressure_pa - 1.05e6).abs() < 1e-6);
        let mut f = scenario("falcon9-ft");
        let e = EffectName::ThrustCurve
            .apply(&[1.0, 1.0], &mut f)
            .unwrap_err();
        assert!(e.contains("water"), "{e}");
    }

    #[test]
    fn every_effect_edits_what_it_names() {
        let mut s = scenario("elektron-1");
        s.seed = 9;
        EffectName::Wind.apply(&[1.0, -2.0, 3.0], &mut s).unwrap();
        assert_eq!(
            s.site.wind,
            WindConfig::Steady {
                speed_mps: None,
                from_deg: None,
                ned_mps: Some([1.0, -2.0, 0.0])
            }
        );
        assert_eq!(s.site.turbulence.as_ref().unwrap().w20_mps, 3.0);
        assert_eq!(s.site.turbulence.as_ref().unwrap().seed, 9);
        EffectName::CgOffset
            .apply(&[0.003, -0.004], &mut s)
            .unwrap();
        assert_eq!(s.vehicle.structure.cg_offset_m, [0.003, -0.004]);
        EffectName::ThrustMisalignment
            .apply(&[1.0, -2.0], &mut s)
            .unwrap();
        assert_eq!(s.vehicle.structure.thrust_misalignment_deg, [1.0, -2.0]);
        EffectName::FinMisalignment.apply(&[1.5], &mut s).unwrap();
        assert_eq!(s.vehicle.fins.as_ref().unwrap().offset_deg, [1.5; 4]);
        EffectName::Drag.apply(&[1.2], &mut s).unwrap();
        assert_eq!(s.vehicle.aero.drag_scale, 1.2);
        EffectName::AccelBias
            .apply(&[0.1, 0.2, -0.3], &mut s)
            .unwrap();
        assert_eq!(s.sensors.accel.bias, [0.1, 0.2, -0.3]);
        EffectName::AccelScale
            .apply(&[0.01, 0.0, -0.02], &mut s)
            .unwrap();
        assert_eq!(
            s.sensors.accel.scale_factor_ppm,
            Some([10_000.0, 0.0, -20_000.0])
        );
        EffectName::SensorMisalignment
            .apply(&[0.0, 0.0, 20.0], &mut s)
            .unwrap();
        // A triad turned +20 deg about z: C = R^T, its x axis leans toward the body's y.
        let m = s.sensors.gyro.misalignment_matrix.unwrap();
        let (sn, cs) = 20.0_f64.to_radians().sin_cos();
        assert!((m[0][0] - cs).abs() < 1e-12 && (m[0][1] - sn).abs() < 1e-12);
        assert!((m[1][0] + sn).abs() < 1e-12 && (m[2][2] - 1.0).abs() < 1e-12);
        let e = EffectName::SensorMisalignment
            .apply(&[0.0, 0.0, 90.0], &mut s)
            .unwrap_err();
        assert!(
            e.contains("sensor_misalignment") && e.contains("28 deg"),
            "{e}"
        );
        EffectName::TimeOffset.apply(&[0.2, 5.0], &mut s).unwrap();
        assert_eq!((s.latency_s, s.time_offset_s), (0.2, 5.0));
        EffectName::RailFriction.apply(&[0.25], &mut s).unwrap();
        assert_eq!(s.site.rail_friction_coefficient, 0.25);
        s.build_vehicle().unwrap();
    }

    #[test]
    fn draws_fall_in_the_documented_ranges() {
        let s = scenario("elektron-1");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let w = EffectName::Wind.draw(&s, &mut rng);
            let speed = w[0].hypot(w[1]);
            assert!((1.0..6.0).contains(&speed) && w[2] >= 0.8 * speed && w[2] <= 1.5 * speed);
            let c = EffectName::CgOffset.draw(&s, &mut rng);
            assert!((0.002..0.010).contains(&c[0].hypot(c[1])));
            let d = EffectName::Drag.draw(&s, &mut rng)[0];
            assert!((0.7..0.9).contains(&d) || (1.1..1.4).contains(&d));
            let m = EffectName::SensorMisalignment.draw(&s, &mut rng);
            let n = m.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((1.0..4.0 + 1e-9).contains(&n));
            for b in EffectName::AccelBias.draw(&s, &mut rng) {
                assert!((0.1..0.5).contains(&b.abs()));
            }
        }
        // Given keys are kept, the rest drawn.
        let spec = EffectSpec::parse("wind:w20_mps=0").unwrap();
        let e = spec.resolve(&s, &mut rng);
        assert_eq!(e.params["w20_mps"], 0.0);
        assert!(e.params["north_mps"].hypot(e.params["east_mps"]) >= 1.0);
        assert_eq!(Effect::from_values(e.name, &e.values()), e);
    }
}
