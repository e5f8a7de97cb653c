//! Propulsion sub-models: what pushes the vehicle and what it burns or blows out.
//!
//! Four models share one interface ([`Propulsion`]), selected by the vehicle file's
//! `[propulsion]` table (`type = "rocket_engine" | "thrust_curve" | "water_thesis" | "water" | "none"`):
//!
//! * [`RocketEngine`]: liquid engines with constant mass flow and the ambient-pressure
//!   correction of thesis eq. 3.69 (Falcon 9).
//! * [`ThrustCurve`]: a tabulated thrust curve (RASP `.eng` file or inline points), mass
//!   flow proportional to thrust, optional burning-grain geometry (RocketPy's `SolidMotor`).
//! * [`WaterThesis`]: the thesis' simplified water thrust `T = (p_e - p_a) A_e`.
//! * [`WaterRocket`]: the thermodynamic water rocket (polytropic water phase, isentropic
//!   air pulse).
//!
//! Everything is SI. Stations are measured along the rocket axis from the nose tip,
//! positive toward the tail (`*_from_nose_m`). The model does no I/O: the caller reads a
//! RASP file and passes its text. Configuration errors are `Err(String)` naming the key;
//! the caller prefixes the file and section. `evaluate` does not allocate.
//!
//! The propulsion state ([`PropState`]) is integrated by the caller together with the rest
//! of the flight state:
//!
//! | model | `state[0]` | `state[1]` |
//! |---|---|---|
//! | `rocket_engine` | propellant mass (kg) | unused (0) |
//! | `thrust_curve` | propellant mass (kg) | unused (0) |
//! | `water_thesis` | water mass (kg) | unused (0) |
//! | `water` | water mass (kg) | tank air mass (kg) |

pub mod eng_file;
pub mod engine;
pub mod grains;
pub mod water;

#[cfg(test)]
mod tests;

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

pub use eng_file::{parse_eng, EngFile, EngHeader};
pub use engine::{RocketEngine, RocketEngineConfig, ThrustCurve, ThrustCurveConfig};
pub use grains::{GrainStack, GrainsConfig};
pub use water::{WaterRocket, WaterRocketConfig, WaterThesis, WaterThesisConfig};

/// Number of propulsion state variables carried in the flight state (integrated by the caller's RK4 / Dormand-Prince).
pub const PROP_STATES: usize = 2;
/// Propulsion state, see the module documentation for what each model keeps in it.
pub type PropState = [f64; PROP_STATES];

/// Standard gravity used in the definition of specific impulse (thesis eq. 3.71).
pub const G0_MPS2: f64 = 9.80665;
/// Standard sea-level pressure: the reference of sea-level thrust and of gauge pressures.
pub const P_SL_PA: f64 = 101_325.0;
/// Specific gas constant of dry air.
pub const R_AIR_JPKGK: f64 = 287.05;
/// Ratio of specific heats of air.
pub const GAMMA_AIR: f64 = 1.4;

/// Mass properties of one part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MassProps {
    pub mass_kg: f64,
    pub cg_from_nose_m: f64,
    /// about the part's own c.g., body axes (x = nose axis)
    pub inertia_kgm2: Matrix3<f64>,
}

/// What the propulsion is doing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phase {
    /// Before ignition (t < 0) or no propulsion at all.
    #[default]
    Off,
    /// Rocket engine or thrust curve producing thrust.
    Burning,
    /// Water rocket expelling water.
    WaterPhase,
    /// Water rocket blowing down its tank air after the water is gone.
    AirPulse,
    /// Nothing is produced any more (at the ambient pressure given).
    BurnedOut,
}

/// Result of one evaluation of the propulsion model.
#[derive(Clone, Copy, Debug, Default)]
pub struct PropulsionOutput {
    /// thrust along the nozzle axis (N), >= 0
    pub thrust_n: f64,
    /// time derivative of the propulsion state
    pub d_state: PropState,
    pub phase: Phase,
    /// mass flow leaving the nozzle (kg/s), >= 0, for logs
    pub mass_flow_kgps: f64,
    /// exhaust velocity at the exit plane (m/s) for logs; where the model does not resolve
    /// the exit plane (`rocket_engine`, `thrust_curve`) the equivalent exhaust velocity
    /// V_eq = T / mdot (eq. 3.70); 0 when nothing flows
    pub exit_velocity_mps: f64,
    /// static pressure at the exit plane (Pa) for logs; the ambient pressure for a liquid or
    /// subsonic jet and when nothing flows; NaN where the model does not know it
    /// (`thrust_curve`, `rocket_engine` without `exit_pressure_pa`)
    pub exit_pressure_pa: f64,
}

impl PropulsionOutput {
    /// Nothing produced: zero thrust and zero state derivative.
    pub(crate) fn idle(phase: Phase, p_ambient_pa: f64) -> Self {
        Self {
            thrust_n: 0.0,
            d_state: [0.0; PROP_STATES],
            phase,
            mass_flow_kgps: 0.0,
            exit_velocity_mps: 0.0,
            exit_pressure_pa: p_ambient_pa,
        }
    }
}

/// The `[propulsion]` table of a vehicle file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PropulsionConfig {
    /// No propulsion (a glider, a drop test). A struct variant without fields so that
    /// unknown keys are rejected here too.
    None {},
    /// Liquid engines, thesis eqs. 3.69-3.71.
    RocketEngine(RocketEngineConfig),
    /// Tabulated thrust curve (RASP file or inline points).
    ThrustCurve(ThrustCurveConfig),
    /// Thesis' simplified water thrust T = (p_e - p_a) A_e.
    WaterThesis(WaterThesisConfig),
    /// Thermodynamic water rocket.
    Water(WaterRocketConfig),
}

/// A propulsion model built from its configuration.
#[derive(Clone, Debug)]
pub enum Propulsion {
    None,
    RocketEngine(RocketEngine),
    ThrustCurve(ThrustCurve),
    WaterThesis(WaterThesis),
    Water(WaterRocket),
}

impl Propulsion {
    /// Build and check the model. `eng_text` is the text of the RASP file named by a
    /// `thrust_curve`'s `eng_file` (the caller resolves the path and reads it).
    pub fn from_config(cfg: &PropulsionConfig, eng_text: Option<&str>) -> Result<Self, String> {
        Ok(match cfg {
            PropulsionConfig::None {} => Propulsion::None,
            PropulsionConfig::RocketEngine(c) => Propulsion::RocketEngine(RocketEngine::new(c)?),
            PropulsionConfig::ThrustCurve(c) => {
                Propulsion::ThrustCurve(ThrustCurve::new(c, eng_text)?)
            }
            PropulsionConfig::WaterThesis(c) => Propulsion::WaterThesis(WaterThesis::new(c)?),
            PropulsionConfig::Water(c) => Propulsion::Water(WaterRocket::new(c)?),
        })
    }

    /// Propulsion state at ignition.
    pub fn initial_state(&self) -> PropState {
        match self {
            Propulsion::None => [0.0; PROP_STATES],
            Propulsion::RocketEngine(m) => m.initial_state(),
            Propulsion::ThrustCurve(m) => m.initial_state(),
            Propulsion::WaterThesis(m) => m.initial_state(),
            Propulsion::Water(m) => m.initial_state(),
        }
    }

    /// t_s: time since ignition (the caller ignites at t = 0 of the run); p_ambient_pa from the atmosphere.
    pub fn evaluate(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> PropulsionOutput {
        match self {
            Propulsion::None => PropulsionOutput::idle(Phase::Off, p_ambient_pa),
            Propulsion::RocketEngine(m) => m.evaluate(t_s, state, p_ambient_pa),
            Propulsion::ThrustCurve(m) => m.evaluate(t_s, state, p_ambient_pa),
            Propulsion::WaterThesis(m) => m.evaluate(t_s, state, p_ambient_pa),
            Propulsion::Water(m) => m.evaluate(t_s, state, p_ambient_pa),
        }
    }

    /// Mass properties of what is aboard and consumable (propellant / water / tank air) — NOT the dry vehicle.
    pub fn propellant_mass_props(&self, state: &PropState) -> MassProps {
        match self {
            Propulsion::None => MassProps::default(),
            Propulsion::RocketEngine(m) => m.propellant_mass_props(state),
            Propulsion::ThrustCurve(m) => m.propellant_mass_props(state),
            Propulsion::WaterThesis(m) => m.propellant_mass_props(state),
            Propulsion::Water(m) => m.propellant_mass_props(state),
        }
    }

    /// d/dt of the propellant mass, c.g. and inertia tensor given d_state (for the J_dot omega term).
    /// Analytic derivatives of [`Self::propellant_mass_props`] along `d_state`.
    pub fn propellant_mass_props_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (f64 /*dm/dt*/, f64 /*d cg/dt*/, Matrix3<f64>) {
        match self {
            Propulsion::None => (0.0, 0.0, Matrix3::zeros()),
            Propulsion::RocketEngine(m) => m.propellant_mass_props_rate(state, d_state),
            Propulsion::ThrustCurve(m) => m.propellant_mass_props_rate(state, d_state),
            Propulsion::WaterThesis(m) => m.propellant_mass_props_rate(state, d_state),
            Propulsion::Water(m) => m.propellant_mass_props_rate(state, d_state),
        }
    }

    /// [`Self::propellant_mass_props`] and [`Self::propellant_mass_props_rate`] together
    /// (the grain stack solves its regression once for both, the water rocket shares its
    /// column geometry).
    #[inline(always)]
    pub fn propellant_mass_props_and_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (MassProps, (f64, f64, Matrix3<f64>)) {
        match self {
            Propulsion::ThrustCurve(m) => m.propellant_mass_props_and_rate(state, d_state),
            Propulsion::Water(m) => m.propellant_mass_props_and_rate(state, d_state),
            _ => (
                self.propellant_mass_props(state),
                self.propellant_mass_props_rate(state, d_state),
            ),
        }
    }

    /// Nozzle exit station (where thrust acts when there is no gimbal). 0 for `None`.
    pub fn nozzle_from_nose_m(&self) -> f64 {
        match self {
            Propulsion::None => 0.0,
            Propulsion::RocketEngine(m) => m.nozzle_from_nose_m(),
            Propulsion::ThrustCurve(m) => m.nozzle_from_nose_m(),
            Propulsion::WaterThesis(m) => m.nozzle_from_nose_m(),
            Propulsion::Water(m) => m.nozzle_from_nose_m(),
        }
    }

    /// True when nothing more will ever be produced (for the burnout event).
    ///
    /// Without an ambient pressure the water rocket compares its tank with
    /// [`water::BURNOUT_REFERENCE_PA`] (sea level + 5 kPa); see [`Self::burned_out_at`] for
    /// the exact test at a given ambient pressure. `evaluate` stays exact either way, so the
    /// caller should keep evaluating the propulsion after the event.
    pub fn burned_out(&self, t_s: f64, state: &PropState) -> bool {
        match self {
            Propulsion::None => true,
            Propulsion::RocketEngine(m) => m.burned_out(t_s, state),
            Propulsion::ThrustCurve(m) => m.burned_out(t_s),
            Propulsion::WaterThesis(m) => m.burned_out(t_s, state),
            Propulsion::Water(m) => m.burned_out_at(t_s, state, water::BURNOUT_REFERENCE_PA),
        }
    }

    /// Like [`Self::burned_out`], but the water rocket's tank is compared with the given
    /// ambient pressure: true exactly when `evaluate(t_s, state, p_ambient_pa)` would report
    /// [`Phase::BurnedOut`] (and for the other models the same as `burned_out`).
    pub fn burned_out_at(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> bool {
        match self {
            Propulsion::Water(m) => m.burned_out_at(t_s, state, p_ambient_pa),
            _ => self.burned_out(t_s, state),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Configuration checks shared by the sub-models. Messages: "key: must be > 0, got -1".

/// `value` must be finite and > 0.
pub(crate) fn check_positive(key: &str, value: f64) -> Result<f64, String> {
    if !value.is_finite() {
        Err(format!("{key}: must be a finite number, got {value}"))
    } else if value <= 0.0 {
        Err(format!("{key}: must be > 0, got {value}"))
    } else {
        Ok(value)
    }
}

/// `value` must be finite and >= 0.
pub(crate) fn check_non_negative(key: &str, value: f64) -> Result<f64, String> {
    if !value.is_finite() {
        Err(format!("{key}: must be a finite number, got {value}"))
    } else if value < 0.0 {
        Err(format!("{key}: must be >= 0, got {value}"))
    } else {
        Ok(value)
    }
}

/// `value` must be finite.
pub(crate) fn check_finite(key: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("{key}: must be a finite number, got {value}"))
    }
}

/// Diagonal inertia from three numbers (x = roll axis), each finite and >= 0.
pub(crate) fn check_diag_inertia(key: &str, value: [f64; 3]) -> Result<Matrix3<f64>, String> {
    for (i, v) in value.iter().enumerate() {
        check_non_negative(&format!("{key}[{i}]"), *v)?;
    }
    Ok(Matrix3::from_diagonal(&value.into()))
}
