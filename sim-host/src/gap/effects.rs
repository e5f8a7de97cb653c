//! The effects a nominal model can lack, each an optional extension of a [`Scenario`] with a
//! few parameters and a prior. The diagnosis fits them; the generator of synthetic flights
//! draws them from the documented ranges (docs/gap-diagnosis.md lists both).
use super::fit::Param;
use crate::model::propulsion::PropulsionConfig;
use crate::model::sim::SiteConfig;
use crate::model::vehicle::{Vehicle, VehicleConfig, PRESET_FILES};
use crate::model::wind::WindConfig;
use crate::sensors::config::SensorsConfig;
use std::path::PathBuf;

/// Everything a flight and its log depend on. Effects edit a copy; they never fork the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The vehicle file as written (so effects can edit it).
    pub vehicle: VehicleConfig,
    /// Where the vehicle file's data files are (None: the embedded preset data).
    pub base_dir: Option<PathBuf>,
    pub site: SiteConfig,
    pub sensors: SensorsConfig,
    /// The logger's clock minus the model's, beyond what the alignment finds (s).
    pub time_offset_s: f64,
    /// Accelerometer delay relative to the logger's other streams (s).
    pub latency_s: f64,
}

impl Scenario {
    /// A scenario of a vehicle config at a site with a sensor suite.
    pub fn new(
        vehicle: VehicleConfig,
        base_dir: Option<PathBuf>,
        site: SiteConfig,
        sensors: SensorsConfig,
    ) -> Scenario {
        Scenario {
            vehicle,
            base_dir,
            site,
            sensors,
            time_offset_s: 0.0,
            latency_s: 0.0,
        }
    }

    /// The checked vehicle the model flies.
    pub fn build_vehicle(&self) -> Result<Vehicle, String> {
        let dir = self.base_dir.clone();
        let mut read = |name: &str| -> Result<String, String> {
            match &dir {
                Some(d) => std::fs::read_to_string(d.join(name))
                    .map_err(|e| format!("cannot read {}: {e}", d.join(name).display())),
                None => PRESET_FILES
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, t)| t.to_string())
                    .ok_or_else(|| format!("no embedded file {name}")),
            }
        };
        Vehicle::from_config(&self.vehicle, &mut read).map_err(|(s, r)| format!("{s}: {r}"))
    }
}

/// The effects, by the names the report uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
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

/// One parameter of an effect: its prior for the fit and the range synthetic flights draw
/// its magnitude from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    pub name: &'static str,
    pub unit: &'static str,
    pub prior_mean: f64,
    pub prior_sigma: f64,
    pub lower: f64,
    pub upper: f64,
    /// Synthetic magnitudes are drawn uniformly in [min, max] with a random sign when
    /// `signed` (a direction parameter draws uniformly over the circle instead).
    pub draw_min: f64,
    pub draw_max: f64,
    pub signed: bool,
}

const fn p(
    name: &'static str,
    unit: &'static str,
    prior: (f64, f64),
    bounds: (f64, f64),
    draw: (f64, f64),
    signed: bool,
) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        prior_mean: prior.0,
        prior_sigma: prior.1,
        lower: bounds.0,
        upper: bounds.1,
        draw_min: draw.0,
        draw_max: draw.1,
        signed,
    }
}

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

    pub fn as_str(self) -> &'static str {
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

    pub fn from_name(s: &str) -> Option<EffectName> {
        Self::ALL.into_iter().find(|e| e.as_str() == s)
    }

    /// The parameters, their priors and their synthetic ranges.
    pub fn specs(self) -> Vec<ParamSpec> {
        use EffectName::*;
        const INF: f64 = f64::INFINITY;
        match self {
            // A discharge-coefficient error and an initial-pressure error (relative); with the
            // thesis' simplified thrust as nominal the effect also switches to the
            // thermodynamic model.
            ThrustCurve => vec![
                p("cd_scale", "1", (1.0, 0.1), (0.5, 1.5), (0.08, 0.2), true),
                p("pressure_scale", "1", (1.0, 0.1), (0.5, 1.5), (0.0, 0.0), false),
            ],
            // Steady wind toward north and east (m/s, the air's velocity); synthetic flights
            // add Dryden gusts of W20 = the mean speed.
            Wind => vec![
                p("north_mps", "m/s", (0.0, 3.0), (-20.0, 20.0), (1.5, 6.0), true),
                p("east_mps", "m/s", (0.0, 3.0), (-20.0, 20.0), (0.0, 0.0), false),
            ],
            CgOffset => vec![
                p("y_m", "m", (0.0, 0.005), (-0.05, 0.05), (0.002, 0.010), true),
                p("z_m", "m", (0.0, 0.005), (-0.05, 0.05), (0.0, 0.0), false),
            ],
            ThrustMisalignment => vec![
                p("pitch_deg", "deg", (0.0, 1.5), (-10.0, 10.0), (0.5, 3.0), true),
                p("yaw_deg", "deg", (0.0, 1.5), (-10.0, 10.0), (0.0, 0.0), false),
            ],
            // The same mounting offset on all four canards: a roll moment.
            FinMisalignment => vec![p(
                "roll_deg",
                "deg",
                (0.0, 1.5),
                (-10.0, 10.0),
                (0.5, 3.0),
                true,
            )],
            Drag => vec![p("scale", "1", (1.0, 0.2), (0.2, 4.0), (0.15, 0.4), true)],
            AccelBias => vec![
                p("x_mps2", "m/s^2", (0.0, 0.3), (-5.0, 5.0), (0.1, 0.5), true),
                p("y_mps2", "m/s^2", (0.0, 0.3), (-5.0, 5.0), (0.0, 0.0), false),
                p("z_mps2", "m/s^2", (0.0, 0.3), (-5.0, 5.0), (0.0, 0.0), false),
            ],
            AccelScale => vec![p("scale_error", "1", (0.0, 0.03), (-0.3, 0.3), (0.01, 0.05), true)],
            // The whole IMU board turned (accelerometer, gyro and magnetometer alike).
            SensorMisalignment => vec![
                p("x_deg", "deg", (0.0, 2.0), (-10.0, 10.0), (0.0, 0.0), false),
                p("y_deg", "deg", (0.0, 2.0), (-10.0, 10.0), (1.0, 4.0), true),
                p("z_deg", "deg", (0.0, 2.0), (-10.0, 10.0), (0.0, 0.0), false),
            ],
            TimeOffset => vec![p(
                "latency_s",
                "s",
                (0.0, 0.1),
                (-1.0, 1.0),
                (0.05, 0.5),
                false,
            )],
            RailFriction => vec![p("mu", "1", (0.0, 0.2), (0.0, INF), (0.1, 0.4), false)],
        }
    }

    /// The fit's parameters.
    pub fn fit_params(self) -> Vec<Param> {
        self.specs()
            .iter()
            .map(|s| Param::new(s.name, s.prior_mean, s.prior_sigma, s.lower, s.upper))
            .collect()
    }

    pub fn param_unit(self, name: &str) -> &'static str {
        self.specs()
            .iter()
            .find(|s| s.name == name)
            .map_or("", |s| s.unit)
    }

    /// Whether the effect can show in a scenario's flight at all (rail friction needs an
    /// inclined rail, a fin offset needs fins).
    pub fn applicable(self, sc: &Scenario) -> bool {
        match self {
            EffectName::RailFriction => sc.site.rail_elevation_deg < 89.0,
            EffectName::FinMisalignment => sc.vehicle.fins.is_some(),
            _ => true,
        }
    }

    /// Apply the effect with parameter values `v` (in [`EffectName::specs`] order).
    pub fn apply(self, v: &[f64], sc: &mut Scenario) -> Result<(), String> {
        let n = self.specs().len();
        if v.len() != n {
            return Err(format!(
                "{}: {n} parameters expected, got {}",
                self.as_str(),
                v.len()
            ));
        }
        match self {
            EffectName::ThrustCurve => apply_thrust_curve(v[0], v[1], sc)?,
            EffectName::Wind => {
                let mean = match &sc.site.wind {
                    WindConfig::Steady {
                        ned_mps: Some(w), ..
                    } => *w,
                    WindConfig::None => [0.0; 3],
                    _ => {
                        return Err(
                            "wind: the nominal site already has a non-steady wind".to_string()
                        )
                    }
                };
                sc.site.wind = WindConfig::Steady {
                    speed_mps: None,
                    from_deg: None,
                    ned_mps: Some([mean[0] + v[0], mean[1] + v[1], mean[2]]),
                };
            }
            EffectName::CgOffset => {
                let o = &mut sc.vehicle.structure.cg_offset_m;
                o[0] += v[0];
                o[1] += v[1];
            }
            EffectName::ThrustMisalignment => {
                let o = &mut sc.vehicle.structure.thrust_misalignment_deg;
                o[0] += v[0];
                o[1] += v[1];
            }
            EffectName::FinMisalignment => {
                let f = sc
                    .vehicle
                    .fins
                    .as_mut()
                    .ok_or("fin_misalignment: the vehicle has no fins")?;
                for o in f.offset_deg.iter_mut() {
                    *o += v[0];
                }
            }
            EffectName::Drag => sc.vehicle.aero.drag_scale *= v[0],
            EffectName::AccelBias => {
                for k in 0..3 {
                    sc.sensors.accel.bias[k] += v[k];
                }
            }
            EffectName::AccelScale => {
                let g = sc.sensors.accel.scale();
                sc.sensors.accel.scale_factor_ppm = None;
                sc.sensors.accel.scale_factor = Some([
                    g.x * (1.0 + v[0]),
                    g.y * (1.0 + v[0]),
                    g.z * (1.0 + v[0]),
                ]);
            }
            EffectName::SensorMisalignment => {
                let th = [v[0].to_radians(), v[1].to_radians(), v[2].to_radians()];
                sc.sensors.accel.misalignment_rad = Some(th);
                sc.sensors.accel.misalignment_matrix = None;
                sc.sensors.gyro.misalignment_rad = Some(th);
                sc.sensors.gyro.misalignment_matrix = None;
                sc.sensors.mag.misalignment_rad = Some(th);
                sc.sensors.mag.misalignment_matrix = None;
            }
            EffectName::TimeOffset => sc.latency_s += v[0],
            EffectName::RailFriction => sc.site.rail_friction_coefficient += v[0],
        }
        Ok(())
    }
}

/// The ELEKTRON I tank and nozzle (preset `elektron-1`), used when the thesis' simplified
/// thrust is replaced by the thermodynamic model: Table 5.1's 12.6 l tank, the 10 mm nozzle.
const TANK_VOLUME_M3: f64 = 0.0126;
const NOZZLE_DIAMETER_M: f64 = 0.0100;
const DISCHARGE_COEFFICIENT: f64 = 0.98;

fn apply_thrust_curve(cd_scale: f64, p_scale: f64, sc: &mut Scenario) -> Result<(), String> {
    let water = match &sc.vehicle.propulsion {
        PropulsionConfig::Water(w) => w.clone(),
        PropulsionConfig::WaterThesis(t) => {
            // Same water, the exit pressure as the tank's initial (absolute) pressure.
            let template = crate::model::vehicle::preset_text("elektron-1")
                .ok_or("thrust_curve: the elektron-1 preset is missing")?;
            let v: VehicleConfig = toml::from_str(template).map_err(|e| e.to_string())?;
            let PropulsionConfig::Water(mut w) = v.propulsion else {
                return Err("thrust_curve: the elektron-1 preset is not a water rocket".into());
            };
            w.tank_volume_m3 = TANK_VOLUME_M3;
            w.water_volume_m3 = t.water_mass_kg / 1000.0;
            w.initial_pressure_pa = t.exit_pressure_pa;
            w.pressure_is_gauge = false;
            w.nozzle_diameter_m = NOZZLE_DIAMETER_M;
            w.discharge_coefficient = DISCHARGE_COEFFICIENT;
            w.nozzle_from_nose_m = t.nozzle_from_nose_m;
            w
        }
        _ => {
            return Err(
                "thrust_curve: only for water rockets (the nominal is not one)".to_string(),
            )
        }
    };
    let mut w = water;
    w.discharge_coefficient = (w.discharge_coefficient * cd_scale).min(1.0);
    w.initial_pressure_pa *= p_scale;
    sc.vehicle.propulsion = PropulsionConfig::Water(w);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(name: &str) -> Scenario {
        let v: VehicleConfig =
            toml::from_str(crate::model::vehicle::preset_text(name).unwrap()).unwrap();
        Scenario::new(
            v,
            None,
            SiteConfig::default(),
            SensorsConfig::default(),
        )
    }

    #[test]
    fn every_effect_applies_at_its_prior_and_builds() {
        for e in EffectName::ALL {
            let mut sc = scenario("elektron-1");
            let v: Vec<f64> = e.specs().iter().map(|s| s.prior_mean).collect();
            e.apply(&v, &mut sc).unwrap();
            sc.build_vehicle().unwrap();
            assert_eq!(EffectName::from_name(e.as_str()), Some(e));
        }
    }

    #[test]
    fn effects_change_the_scenario_where_documented() {
        let mut sc = scenario("elektron-1");
        EffectName::FinMisalignment.apply(&[2.0], &mut sc).unwrap();
        assert_eq!(sc.vehicle.fins.as_ref().unwrap().offset_deg, [2.0; 4]);
        EffectName::Wind.apply(&[1.0, -2.0], &mut sc).unwrap();
        assert_eq!(
            sc.site.wind,
            WindConfig::Steady {
                speed_mps: None,
                from_deg: None,
                ned_mps: Some([1.0, -2.0, 0.0])
            }
        );
        EffectName::AccelScale.apply(&[0.02], &mut sc).unwrap();
        assert_eq!(sc.sensors.accel.scale_factor, Some([1.02; 3]));
        EffectName::TimeOffset.apply(&[0.3], &mut sc).unwrap();
        assert_eq!(sc.latency_s, 0.3);
        assert!(EffectName::Wind.apply(&[1.0], &mut sc).is_err());
    }

    #[test]
    fn thrust_curve_replaces_the_thesis_thrust_by_the_thermodynamic_model() {
        let mut sc = scenario("elektron-1-thesis");
        assert!(matches!(
            sc.vehicle.propulsion,
            PropulsionConfig::WaterThesis(_)
        ));
        EffectName::ThrustCurve.apply(&[1.0, 1.0], &mut sc).unwrap();
        let PropulsionConfig::Water(w) = &sc.vehicle.propulsion else {
            panic!("not thermodynamic");
        };
        assert_eq!(w.water_volume_m3, 0.0027);
        assert_eq!(w.initial_pressure_pa, 1.0e6);
        sc.build_vehicle().unwrap();
    }

    #[test]
    fn rail_friction_needs_an_inclined_rail() {
        let mut sc = scenario("elektron-1");
        assert!(!EffectName::RailFriction.applicable(&sc));
        sc.site.rail_elevation_deg = 85.0;
        assert!(EffectName::RailFriction.applicable(&sc));
    }
}
