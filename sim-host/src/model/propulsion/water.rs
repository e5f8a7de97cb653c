//! Water rockets: the thesis' simplified thrust ([`WaterThesis`]) and the thermodynamic
//! model ([`WaterRocket`]).
//!
//! # Thermodynamic water rocket
//!
//! A tank of volume V_t (a cylinder of inner diameter D_t whose aft end is at the nozzle)
//! holds water and compressed air at p0, T0. State = [water mass m_w, tank air mass m_a].
//!
//! **Water phase** (m_w > 0). The air expands polytropically, p = p0 (V_air0 / V_air)^n with
//! V_air = V_t - m_w / rho_w, the air mass unchanged. Bernoulli from the water surface to
//! the nozzle exit, with the tank's cross-section A_t:
//! v_e = sqrt(2 (p - p_a) / (rho_w (1 - (A_e/A_t)^2))), mdot_w = C_d rho_w A_e v_e and
//! T = mdot_w v_e (a liquid jet leaves at p_e = p_a, so eq. 3.69 has no pressure term).
//! Neglected: the hydrostatic head of the water column and the vehicle's acceleration acting
//! on it (rho_w a h, about 1 % of the tank pressure for a = 40 m/s^2 and h = 0.3 m; the
//! interface passes no acceleration), unsteady flow in the tank, and the water's kinetic
//! energy in the nozzle. If p <= p_a the water stops (no back-flow is modelled): thrust 0.
//!
//! **Air pulse** (m_w <= 0). The state at water exhaustion is a fixed function of the
//! configuration and is precomputed: V_air = V_t, p_w_end = p0 (V_air0 / V_t)^n,
//! T_w_end = T0 (p_w_end / p0)^((n-1)/n), m_a = m_a0. The blow-down that follows is fast and
//! taken as isentropic with gamma = 1.4 whatever n was (n only stands for the heat the
//! water gives the air during the longer water phase): p = p_w_end (m_a / m_a0)^gamma,
//! T = p / (rho R), rho = m_a / V_t, R = 287.05 J/(kg K).
//! * choked while p / p_a > ((gamma+1)/2)^(gamma/(gamma-1)) (1.893):
//!   mdot = C_d A_e p sqrt(gamma / (R T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1))), exit at
//!   the throat v_e = sqrt(gamma R T_e), T_e = 2T/(gamma+1), p_e = p (2/(gamma+1))^(gamma/(gamma-1)),
//!   thrust = mdot v_e + (p_e - p_a) A_e (eq. 3.69);
//! * then subsonic, p_e = p_a: exit Mach from M^2 = 2/(gamma-1) ((p/p_a)^((gamma-1)/gamma) - 1),
//!   T_e = T (p_a/p)^((gamma-1)/gamma), v_e = M sqrt(gamma R T_e), rho_e = p_a / (R T_e),
//!   mdot = C_d A_e rho_e v_e, thrust = mdot v_e;
//! * it ends when p reaches p_a (thrust 0, [`Phase::BurnedOut`]). The air left in the tank
//!   then, m_a0 (p_a / p_w_end)^(1/gamma), stays aboard.
//!
//! The thrust drops at the water/air transition (the tank pressure is continuous, the jet
//! is not): just before, T = 2 C_d A_e (p - p_a) / (1 - (A_e/A_t)^2); just after, about
//! A_e (1.25 p - p_a) for C_d = 0.98. For ELEKTRON I at 10 bar absolute that is a drop of
//! about a third.
//!
//! **Mass properties.** The water is a solid cylinder of the tank's diameter sitting at the
//! tank's aft (nozzle) end: height h = V_w / A_t, c.g. at `nozzle_from_nose_m - h/2`,
//! pitch/yaw inertia m (3 r^2 + h^2) / 12 about its c.g. Roll inertia 0: the water does not
//! spin up with the tank (no viscous coupling is modelled). The tank air is a point mass at
//! the tank's centre.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::{
    check_finite, check_non_negative, check_positive, MassProps, Phase, PropState,
    PropulsionOutput, GAMMA_AIR, P_SL_PA, R_AIR_JPKGK,
};

/// Tank pressure below which `Propulsion::burned_out` (which has no ambient pressure)
/// declares a water rocket burned out: sea level + 5 kPa, above any sea-level weather. What
/// is left then is a tail of at most 2 C_d A_e 5 kPa (0.8 N for a 10 mm nozzle) lasting a
/// few ms, which `evaluate` still produces exactly.
pub const BURNOUT_REFERENCE_PA: f64 = P_SL_PA + 5000.0;

// =======================================================================================
// Thesis model

/// `type = "water_thesis"`: thesis Table 5.2 gives p_e = 1e6 Pa, A_e = 3.3e-5 m^2,
/// t_burn = 3 s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterThesisConfig {
    /// Absolute.
    pub exit_pressure_pa: f64,
    pub exit_area_m2: f64,
    pub burn_time_s: f64,
    pub water_mass_kg: f64,
    /// The water is a point mass here.
    pub water_cg_from_nose_m: f64,
    pub nozzle_from_nose_m: f64,
}

/// The thesis' simplified water thrust, T = (p_e - p_a) A_e for t < t_burn (eq. 3.69 with
/// the momentum term left out), the water leaving at the constant rate m_w0 / t_burn.
///
/// With the thesis' constants the thrust is (1e6 - 101325) 3.3e-5 = 29.7 N, below the
/// loaded ELEKTRON I's weight (about 3.8 kg, 37.6 N): this model implemented faithfully does
/// not lift off, and a preset using it has to scale something (pressure, area) to fly.
#[derive(Clone, Debug, PartialEq)]
pub struct WaterThesis {
    exit_pressure_pa: f64,
    exit_area_m2: f64,
    burn_time_s: f64,
    water_mass_kg: f64,
    water_cg_from_nose_m: f64,
    nozzle_from_nose_m: f64,
}

impl WaterThesis {
    pub fn new(cfg: &WaterThesisConfig) -> Result<Self, String> {
        Ok(Self {
            exit_pressure_pa: check_non_negative("exit_pressure_pa", cfg.exit_pressure_pa)?,
            exit_area_m2: check_positive("exit_area_m2", cfg.exit_area_m2)?,
            burn_time_s: check_positive("burn_time_s", cfg.burn_time_s)?,
            water_mass_kg: check_non_negative("water_mass_kg", cfg.water_mass_kg)?,
            water_cg_from_nose_m: check_finite("water_cg_from_nose_m", cfg.water_cg_from_nose_m)?,
            nozzle_from_nose_m: check_finite("nozzle_from_nose_m", cfg.nozzle_from_nose_m)?,
        })
    }

    pub fn initial_state(&self) -> PropState {
        [self.water_mass_kg, 0.0]
    }

    pub fn burned_out(&self, t_s: f64, _state: &PropState) -> bool {
        t_s >= self.burn_time_s
    }

    pub fn evaluate(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> PropulsionOutput {
        if t_s < 0.0 {
            return PropulsionOutput::idle(Phase::Off, p_ambient_pa);
        }
        if self.burned_out(t_s, state) {
            return PropulsionOutput::idle(Phase::BurnedOut, p_ambient_pa);
        }
        // Eq. 3.69 without the momentum term: T = (p_e - p_a) A_e.
        let thrust_n = ((self.exit_pressure_pa - p_ambient_pa) * self.exit_area_m2).max(0.0);
        let mdot = self.water_mass_kg / self.burn_time_s;
        PropulsionOutput {
            thrust_n,
            d_state: [-mdot, 0.0],
            phase: Phase::WaterPhase,
            mass_flow_kgps: mdot,
            // Eq. 3.70: V_eq = T / mdot.
            exit_velocity_mps: if mdot > 0.0 { thrust_n / mdot } else { 0.0 },
            exit_pressure_pa: self.exit_pressure_pa,
        }
    }

    pub fn propellant_mass_props(&self, state: &PropState) -> MassProps {
        MassProps {
            mass_kg: state[0].clamp(0.0, self.water_mass_kg),
            cg_from_nose_m: self.water_cg_from_nose_m,
            inertia_kgm2: Matrix3::zeros(),
        }
    }

    pub fn propellant_mass_props_rate(
        &self,
        _state: &PropState,
        d_state: &PropState,
    ) -> (f64, f64, Matrix3<f64>) {
        (d_state[0], 0.0, Matrix3::zeros())
    }

    pub fn nozzle_from_nose_m(&self) -> f64 {
        self.nozzle_from_nose_m
    }
}

// =======================================================================================
// Thermodynamic model

fn default_air_temperature_k() -> f64 {
    288.15
}
/// A short, smooth PET-bottle throat discharges with C_d about 0.97-0.99.
fn default_discharge_coefficient() -> f64 {
    0.98
}
fn default_polytropic_exponent() -> f64 {
    GAMMA_AIR
}
fn default_water_density_kgpm3() -> f64 {
    998.0
}

/// `type = "water"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterRocketConfig {
    /// ELEKTRON I: 12.6 l.
    pub tank_volume_m3: f64,
    /// ELEKTRON I: 2.7 l.
    pub water_volume_m3: f64,
    /// Absolute, or gauge (over 101325 Pa) when `pressure_is_gauge`.
    pub initial_pressure_pa: f64,
    pub pressure_is_gauge: bool,
    #[serde(default = "default_air_temperature_k")]
    pub initial_air_temperature_k: f64,
    pub nozzle_diameter_m: f64,
    /// Default 0.98: mass flow = C_d rho A_e v_e.
    #[serde(default = "default_discharge_coefficient")]
    pub discharge_coefficient: f64,
    /// Air expansion during the water phase, 1 (isothermal) to 1.4 (adiabatic, default).
    #[serde(default = "default_polytropic_exponent")]
    pub polytropic_exponent: f64,
    pub tank_inner_diameter_m: f64,
    /// The nozzle exit, which is also the tank's aft end.
    pub nozzle_from_nose_m: f64,
    #[serde(default = "default_water_density_kgpm3")]
    pub water_density_kgpm3: f64,
}

/// The thermodynamic water rocket (see the module documentation for the equations).
#[derive(Clone, Debug, PartialEq)]
pub struct WaterRocket {
    tank_volume_m3: f64,
    tank_area_m2: f64,
    tank_radius_m: f64,
    exit_area_m2: f64,
    discharge_coefficient: f64,
    polytropic_exponent: f64,
    water_density_kgpm3: f64,
    nozzle_from_nose_m: f64,
    tank_centre_from_nose_m: f64,
    p0_pa: f64,
    t0_k: f64,
    air_volume0_m3: f64,
    water_mass0_kg: f64,
    air_mass0_kg: f64,
    /// 2 / (rho_w (1 - (A_e/A_t)^2)): v_e^2 per pascal of over-pressure
    exit_velocity_sq_per_pa: f64,
    /// state at water exhaustion
    p_w_end_pa: f64,
    t_w_end_k: f64,
    /// ((gamma+1)/2)^(gamma/(gamma-1))
    critical_pressure_ratio: f64,
    /// sqrt(gamma / R) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
    choked_flow_factor: f64,
    /// (2/(gamma+1))^(gamma/(gamma-1))
    throat_pressure_ratio: f64,
}

impl WaterRocket {
    pub fn new(cfg: &WaterRocketConfig) -> Result<Self, String> {
        let v_t = check_positive("tank_volume_m3", cfg.tank_volume_m3)?;
        let v_w = check_non_negative("water_volume_m3", cfg.water_volume_m3)?;
        if v_w >= v_t {
            return Err(format!(
                "water_volume_m3: must be < tank_volume_m3 ({v_t}), got {v_w}"
            ));
        }
        let p_given = check_positive("initial_pressure_pa", cfg.initial_pressure_pa)?;
        let p0 = if cfg.pressure_is_gauge {
            p_given + P_SL_PA
        } else {
            p_given
        };
        let t0 = check_positive("initial_air_temperature_k", cfg.initial_air_temperature_k)?;
        let d_t = check_positive("tank_inner_diameter_m", cfg.tank_inner_diameter_m)?;
        let d_e = check_positive("nozzle_diameter_m", cfg.nozzle_diameter_m)?;
        if d_e >= d_t {
            return Err(format!(
                "nozzle_diameter_m: must be < tank_inner_diameter_m ({d_t}), got {d_e}"
            ));
        }
        let c_d = cfg.discharge_coefficient;
        if !(c_d > 0.0 && c_d <= 1.0) {
            return Err(format!(
                "discharge_coefficient: must be in (0, 1], got {c_d}"
            ));
        }
        let n = cfg.polytropic_exponent;
        if !((1.0..=GAMMA_AIR).contains(&n)) {
            return Err(format!(
                "polytropic_exponent: must be in [1, {GAMMA_AIR}] (isothermal to adiabatic), got {n}"
            ));
        }
        let rho_w = check_positive("water_density_kgpm3", cfg.water_density_kgpm3)?;
        let nozzle = check_finite("nozzle_from_nose_m", cfg.nozzle_from_nose_m)?;

        let tank_area_m2 = std::f64::consts::PI * 0.25 * d_t * d_t;
        let exit_area_m2 = std::f64::consts::PI * 0.25 * d_e * d_e;
        let area_ratio = exit_area_m2 / tank_area_m2;
        let air_volume0_m3 = v_t - v_w;
        // Ideal gas: m = p V / (R T).
        let air_mass0_kg = p0 * air_volume0_m3 / (R_AIR_JPKGK * t0);
        // Polytropic expansion to the whole tank.
        let p_w_end_pa = p0 * (air_volume0_m3 / v_t).powf(n);
        let t_w_end_k = t0 * (p_w_end_pa / p0).powf((n - 1.0) / n);
        let g = GAMMA_AIR;
        Ok(Self {
            tank_volume_m3: v_t,
            tank_area_m2,
            tank_radius_m: 0.5 * d_t,
            exit_area_m2,
            discharge_coefficient: c_d,
            polytropic_exponent: n,
            water_density_kgpm3: rho_w,
            nozzle_from_nose_m: nozzle,
            tank_centre_from_nose_m: nozzle - 0.5 * v_t / tank_area_m2,
            p0_pa: p0,
            t0_k: t0,
            air_volume0_m3,
            water_mass0_kg: v_w * rho_w,
            air_mass0_kg,
            exit_velocity_sq_per_pa: 2.0 / (rho_w * (1.0 - area_ratio * area_ratio)),
            p_w_end_pa,
            t_w_end_k,
            critical_pressure_ratio: ((g + 1.0) / 2.0).powf(g / (g - 1.0)),
            choked_flow_factor: (g / R_AIR_JPKGK).sqrt()
                * (2.0 / (g + 1.0)).powf((g + 1.0) / (2.0 * (g - 1.0))),
            throat_pressure_ratio: (2.0 / (g + 1.0)).powf(g / (g - 1.0)),
        })
    }

    /// Initial absolute tank pressure.
    pub fn p0_pa(&self) -> f64 {
        self.p0_pa
    }
    pub fn t0_k(&self) -> f64 {
        self.t0_k
    }
    pub fn water_mass0_kg(&self) -> f64 {
        self.water_mass0_kg
    }
    pub fn air_mass0_kg(&self) -> f64 {
        self.air_mass0_kg
    }
    pub fn exit_area_m2(&self) -> f64 {
        self.exit_area_m2
    }
    pub fn tank_area_m2(&self) -> f64 {
        self.tank_area_m2
    }
    pub fn tank_centre_from_nose_m(&self) -> f64 {
        self.tank_centre_from_nose_m
    }
    /// Tank pressure when the water is gone, p0 (V_air0 / V_t)^n.
    pub fn p_water_end_pa(&self) -> f64 {
        self.p_w_end_pa
    }
    /// Tank air temperature when the water is gone, T0 (p_w_end / p0)^((n-1)/n).
    pub fn t_water_end_k(&self) -> f64 {
        self.t_w_end_k
    }
    /// Air left aboard when the blow-down ends at p_a: m_a0 (p_a / p_w_end)^(1/gamma).
    pub fn final_air_mass_kg(&self, p_ambient_pa: f64) -> f64 {
        if p_ambient_pa >= self.p_w_end_pa {
            return self.air_mass0_kg;
        }
        self.air_mass0_kg * (p_ambient_pa / self.p_w_end_pa).powf(1.0 / GAMMA_AIR)
    }
    /// Thrust at ignition, 2 C_d A_e (p0 - p_a) / (1 - (A_e/A_t)^2).
    pub fn initial_thrust_n(&self, p_ambient_pa: f64) -> f64 {
        self.evaluate(0.0, &self.initial_state(), p_ambient_pa)
            .thrust_n
    }

    pub fn initial_state(&self) -> PropState {
        [self.water_mass0_kg, self.air_mass0_kg]
    }

    /// Absolute tank air pressure for a state.
    pub fn tank_pressure_pa(&self, state: &PropState) -> f64 {
        let m_w = state[0];
        if m_w > 0.0 {
            // Polytropic: p = p0 (V_air0 / V_air)^n, V_air = V_t - m_w / rho_w.
            let v_air =
                self.tank_volume_m3 - m_w.min(self.water_mass0_kg) / self.water_density_kgpm3;
            // x^n as exp(n ln x): a quarter faster than `powf` and within a few ulp of it.
            self.p0_pa * (self.polytropic_exponent * (self.air_volume0_m3 / v_air).ln()).exp()
        } else if state[1] > 0.0 {
            // Isentropic blow-down: p = p_w_end (m_a / m_a0)^gamma.
            self.p_w_end_pa * (state[1].min(self.air_mass0_kg) / self.air_mass0_kg).powf(GAMMA_AIR)
        } else {
            0.0
        }
    }

    /// True when the tank can push nothing out against `p_ambient_pa` (t >= 0).
    pub fn burned_out_at(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> bool {
        t_s >= 0.0 && self.tank_pressure_pa(state) <= p_ambient_pa
    }

    pub fn evaluate(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> PropulsionOutput {
        if t_s < 0.0 {
            return PropulsionOutput::idle(Phase::Off, p_ambient_pa);
        }
        if state[0] > 0.0 {
            self.water_phase(state, p_ambient_pa)
        } else {
            self.air_pulse(state, p_ambient_pa)
        }
    }

    fn water_phase(&self, state: &PropState, p_a: f64) -> PropulsionOutput {
        let p = self.tank_pressure_pa(state);
        if p <= p_a {
            return PropulsionOutput::idle(Phase::BurnedOut, p_a);
        }
        // Bernoulli: v_e = sqrt(2 (p - p_a) / (rho_w (1 - (A_e/A_t)^2))).
        let v_e = (self.exit_velocity_sq_per_pa * (p - p_a)).sqrt();
        // mdot_w = C_d rho_w A_e v_e.
        let mdot = self.discharge_coefficient * self.water_density_kgpm3 * self.exit_area_m2 * v_e;
        PropulsionOutput {
            // Eq. 3.69 with p_e = p_a: T = mdot v_e.
            thrust_n: mdot * v_e,
            d_state: [-mdot, 0.0],
            phase: Phase::WaterPhase,
            mass_flow_kgps: mdot,
            exit_velocity_mps: v_e,
            exit_pressure_pa: p_a,
        }
    }

    fn air_pulse(&self, state: &PropState, p_a: f64) -> PropulsionOutput {
        let m_a = state[1].min(self.air_mass0_kg);
        if m_a.is_nan() || m_a <= 0.0 {
            return PropulsionOutput::idle(Phase::BurnedOut, p_a);
        }
        let density_ratio = m_a / self.air_mass0_kg;
        // Isentropic: p = p_w_end (m_a / m_a0)^gamma.
        let p = self.p_w_end_pa * density_ratio.powf(GAMMA_AIR);
        if p <= p_a {
            return PropulsionOutput::idle(Phase::BurnedOut, p_a);
        }
        // T = p / (rho R) = T_w_end (p / p_w_end) / (rho / rho_w_end).
        let t = self.t_w_end_k * (p / self.p_w_end_pa) / density_ratio;
        let g = GAMMA_AIR;
        let c_d_a_e = self.discharge_coefficient * self.exit_area_m2;
        let (mdot, v_e, p_e, thrust_n) = if p > self.critical_pressure_ratio * p_a {
            // Choked: mdot = C_d A_e p sqrt(gamma/(R T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1))).
            let mdot = c_d_a_e * p * self.choked_flow_factor / t.sqrt();
            // Exit at the throat: v_e = sqrt(gamma R T_e), T_e = 2 T / (gamma+1).
            let v_e = (g * R_AIR_JPKGK * t * 2.0 / (g + 1.0)).sqrt();
            let p_e = p * self.throat_pressure_ratio;
            // Eq. 3.69: T = mdot v_e + (p_e - p_a) A_e.
            (mdot, v_e, p_e, mdot * v_e + (p_e - p_a) * self.exit_area_m2)
        } else {
            // Subsonic, p_e = p_a: T_e / T = (p_a / p)^((gamma-1)/gamma).
            let te_over_t = (p_a / p).powf((g - 1.0) / g);
            // M^2 = 2/(gamma-1) ((p/p_a)^((gamma-1)/gamma) - 1).
            let mach_sq = 2.0 / (g - 1.0) * (1.0 / te_over_t - 1.0);
            let t_e = t * te_over_t;
            let v_e = (mach_sq * g * R_AIR_JPKGK * t_e).sqrt();
            let rho_e = p_a / (R_AIR_JPKGK * t_e);
            let mdot = c_d_a_e * rho_e * v_e;
            (mdot, v_e, p_a, mdot * v_e)
        };
        PropulsionOutput {
            thrust_n,
            d_state: [0.0, -mdot],
            phase: Phase::AirPulse,
            mass_flow_kgps: mdot,
            exit_velocity_mps: v_e,
            exit_pressure_pa: p_e,
        }
    }

    /// Water and air masses as carried in the mass properties (clamped to what is possible).
    fn masses(&self, state: &PropState) -> (f64, f64) {
        (
            state[0].clamp(0.0, self.water_mass0_kg),
            state[1].clamp(0.0, self.air_mass0_kg),
        )
    }

    pub fn propellant_mass_props(&self, state: &PropState) -> MassProps {
        self.propellant_mass_props_and_rate(state, &[0.0; 2]).0
    }

    /// Analytic time derivative of [`Self::propellant_mass_props`] along `d_state`.
    pub fn propellant_mass_props_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (f64, f64, Matrix3<f64>) {
        self.propellant_mass_props_and_rate(state, d_state).1
    }

    /// Water column (a solid cylinder on the nozzle) and tank air (at the tank's centre): their
    /// mass, c.g. and inertia, and the analytic time derivative of those along `d_state`.
    #[inline(always)]
    pub fn propellant_mass_props_and_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (MassProps, (f64, f64, Matrix3<f64>)) {
        let (m_w, m_a) = self.masses(state);
        let z_a = self.tank_centre_from_nose_m;
        let m = m_w + m_a;
        if m.is_nan() || m <= 0.0 {
            let empty = MassProps {
                mass_kg: 0.0,
                cg_from_nose_m: z_a,
                inertia_kgm2: Matrix3::zeros(),
            };
            return (empty, (0.0, 0.0, Matrix3::zeros()));
        }
        // A clamped mass does not change.
        let dm_w = if state[0] > 0.0 && state[0] <= self.water_mass0_kg {
            d_state[0]
        } else {
            0.0
        };
        let dm_a = if state[1] > 0.0 && state[1] <= self.air_mass0_kg {
            d_state[1]
        } else {
            0.0
        };
        let r2 = self.tank_radius_m * self.tank_radius_m;
        let per_column_kg = 1.0 / (self.water_density_kgpm3 * self.tank_area_m2);
        let h = m_w * per_column_kg;
        let dh = dm_w * per_column_kg;
        let z_w = self.nozzle_from_nose_m - 0.5 * h;
        let dz_w = -0.5 * dh;
        let inv_m = 1.0 / m;
        let z = (m_w * z_w + m_a * z_a) * inv_m;
        let dm = dm_w + dm_a;
        let dz = (dm_w * z_w + m_w * dz_w + dm_a * z_a - z * dm) * inv_m;
        // Solid water cylinder m (3 r^2 + h^2)/12 plus the parallel-axis terms.
        let own_per_kg = (3.0 * r2 + h * h) * (1.0 / 12.0);
        let i_pitch = m_w * own_per_kg + m_w * (z_w - z).powi(2) + m_a * (z_a - z).powi(2);
        let d_i_own = dm_w * own_per_kg + m_w * h * dh * (1.0 / 6.0);
        let d_i_parallel = dm_w * (z_w - z).powi(2)
            + 2.0 * m_w * (z_w - z) * (dz_w - dz)
            + dm_a * (z_a - z).powi(2)
            - 2.0 * m_a * (z_a - z) * dz;
        let di = d_i_own + d_i_parallel;
        let props = MassProps {
            mass_kg: m,
            cg_from_nose_m: z,
            inertia_kgm2: Matrix3::from_diagonal(&[0.0, i_pitch, i_pitch].into()),
        };
        (
            props,
            (dm, dz, Matrix3::from_diagonal(&[0.0, di, di].into())),
        )
    }

    pub fn nozzle_from_nose_m(&self) -> f64 {
        self.nozzle_from_nose_m
    }
}

#[cfg(test)]
#[path = "water_tests.rs"]
mod tests;
