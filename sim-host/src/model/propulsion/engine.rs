//! Rocket engines: liquid engines with constant mass flow ([`RocketEngine`]) and tabulated
//! thrust curves ([`ThrustCurve`]).

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::eng_file::{parse_eng, trapezoid_impulse_ns, EngHeader};
use super::grains::{GrainStack, GrainsConfig};
use super::{
    check_diag_inertia, check_finite, check_non_negative, check_positive, MassProps, Phase,
    PropState, PropulsionOutput, G0_MPS2, PROP_STATES, P_SL_PA,
};

// =======================================================================================
// Liquid engines

/// `type = "rocket_engine"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RocketEngineConfig {
    pub engine_count: u32,
    /// Per engine, at sea level (p_a = 101325 Pa).
    pub thrust_sl_n: f64,
    /// Sea-level specific impulse.
    pub isp_s: f64,
    pub burn_time_s: f64,
    /// Nozzle exit area, per engine.
    pub exit_area_m2: f64,
    /// Nozzle exit pressure, only for the logs (the thrust does not need it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_pressure_pa: Option<f64>,
    /// Default: mdot * burn_time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub propellant_mass_kg: Option<f64>,
    pub propellant_cg_from_nose_m: f64,
    /// Diagonal (roll, pitch, yaw) about the propellant's c.g. at full load; scales with
    /// the mass. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub propellant_inertia_kgm2: Option<[f64; 3]>,
    pub nozzle_from_nose_m: f64,
}

/// `n` identical engines burning at constant mass flow from a point-mass propellant load.
#[derive(Clone, Debug, PartialEq)]
pub struct RocketEngine {
    engine_count: f64,
    thrust_sl_n: f64,
    exit_area_m2: f64,
    exit_pressure_pa: f64,
    burn_time_s: f64,
    /// all engines together
    mass_flow_kgps: f64,
    propellant_mass_kg: f64,
    propellant_cg_from_nose_m: f64,
    propellant_inertia_full_kgm2: Matrix3<f64>,
    nozzle_from_nose_m: f64,
}

impl RocketEngine {
    pub fn new(cfg: &RocketEngineConfig) -> Result<Self, String> {
        if cfg.engine_count == 0 {
            return Err("engine_count: must be >= 1, got 0".into());
        }
        let n = f64::from(cfg.engine_count);
        let thrust_sl_n = check_positive("thrust_sl_n", cfg.thrust_sl_n)?;
        let isp_s = check_positive("isp_s", cfg.isp_s)?;
        let burn_time_s = check_positive("burn_time_s", cfg.burn_time_s)?;
        let exit_area_m2 = check_non_negative("exit_area_m2", cfg.exit_area_m2)?;
        let exit_pressure_pa = match cfg.exit_pressure_pa {
            Some(p) => check_non_negative("exit_pressure_pa", p)?,
            None => f64::NAN,
        };
        let mass_flow_kgps = n * mass_flow_from_isp_kgps(thrust_sl_n, isp_s);
        let propellant_mass_kg = match cfg.propellant_mass_kg {
            Some(m) => check_positive("propellant_mass_kg", m)?,
            None => mass_flow_kgps * burn_time_s,
        };
        let propellant_inertia_full_kgm2 = match cfg.propellant_inertia_kgm2 {
            Some(i) => check_diag_inertia("propellant_inertia_kgm2", i)?,
            None => Matrix3::zeros(),
        };
        Ok(Self {
            engine_count: n,
            thrust_sl_n,
            exit_area_m2,
            exit_pressure_pa,
            burn_time_s,
            mass_flow_kgps,
            propellant_mass_kg,
            propellant_cg_from_nose_m: check_finite(
                "propellant_cg_from_nose_m",
                cfg.propellant_cg_from_nose_m,
            )?,
            propellant_inertia_full_kgm2,
            nozzle_from_nose_m: check_finite("nozzle_from_nose_m", cfg.nozzle_from_nose_m)?,
        })
    }

    /// Mass flow of all engines together (kg/s).
    pub fn mass_flow_kgps(&self) -> f64 {
        self.mass_flow_kgps
    }

    pub fn propellant_mass_kg(&self) -> f64 {
        self.propellant_mass_kg
    }

    /// Thrust of all engines at ambient pressure p_a (while burning).
    /// Eq. 3.69 referred to sea level: T = n [T_sl + (p_sl - p_a) A_e].
    pub fn thrust_at_n(&self, p_ambient_pa: f64) -> f64 {
        (self.engine_count * (self.thrust_sl_n + (P_SL_PA - p_ambient_pa) * self.exit_area_m2))
            .max(0.0)
    }

    pub fn initial_state(&self) -> PropState {
        [self.propellant_mass_kg, 0.0]
    }

    pub fn burned_out(&self, t_s: f64, state: &PropState) -> bool {
        t_s >= self.burn_time_s || state[0] <= 0.0
    }

    pub fn evaluate(&self, t_s: f64, state: &PropState, p_ambient_pa: f64) -> PropulsionOutput {
        if t_s < 0.0 {
            return PropulsionOutput::idle(Phase::Off, p_ambient_pa);
        }
        if self.burned_out(t_s, state) {
            return PropulsionOutput::idle(Phase::BurnedOut, p_ambient_pa);
        }
        let thrust_n = self.thrust_at_n(p_ambient_pa);
        PropulsionOutput {
            thrust_n,
            d_state: [-self.mass_flow_kgps, 0.0],
            phase: Phase::Burning,
            mass_flow_kgps: self.mass_flow_kgps,
            // Eq. 3.70: V_eq = T / mdot.
            exit_velocity_mps: thrust_n / self.mass_flow_kgps,
            exit_pressure_pa: self.exit_pressure_pa,
        }
    }

    pub fn propellant_mass_props(&self, state: &PropState) -> MassProps {
        let m = state[0].clamp(0.0, self.propellant_mass_kg);
        MassProps {
            mass_kg: m,
            cg_from_nose_m: self.propellant_cg_from_nose_m,
            inertia_kgm2: self.propellant_inertia_full_kgm2 * (m / self.propellant_mass_kg),
        }
    }

    pub fn propellant_mass_props_rate(
        &self,
        _state: &PropState,
        d_state: &PropState,
    ) -> (f64, f64, Matrix3<f64>) {
        let dm = d_state[0];
        (
            dm,
            0.0,
            self.propellant_inertia_full_kgm2 * (dm / self.propellant_mass_kg),
        )
    }

    pub fn nozzle_from_nose_m(&self) -> f64 {
        self.nozzle_from_nose_m
    }
}

/// Eq. 3.71 solved for the mass flow: mdot = T / (Isp g0).
pub fn mass_flow_from_isp_kgps(thrust_n: f64, isp_s: f64) -> f64 {
    thrust_n / (isp_s * G0_MPS2)
}

// =======================================================================================
// Thrust curves

/// `type = "thrust_curve"`: exactly one of `eng_file` and `points`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustCurveConfig {
    /// RASP file, relative to the vehicle file; the caller reads it and passes its text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eng_file: Option<String>,
    /// Inline curve `[[t_s, thrust_n], ...]`, times increasing; (0, 0) implied if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    /// Overrides the RASP header's propellant mass; required with inline points unless
    /// `grains` are given; not allowed with `grains` (then the grains' mass is used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub propellant_mass_kg: Option<f64>,
    /// Burning-grain geometry for the mass properties.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grains: Option<GrainsConfig>,
    /// Point propellant's c.g. when there are no grains (required then).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub propellant_cg_from_nose_m: Option<f64>,
    /// Diagonal (roll, pitch, yaw) inertia at full load when there are no grains; scales
    /// with the mass. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub propellant_inertia_kgm2: Option<[f64; 3]>,
    pub nozzle_from_nose_m: f64,
}

#[derive(Clone, Debug, PartialEq)]
enum PropellantShape {
    /// Point mass at a fixed c.g., inertia proportional to the mass.
    Point {
        cg_from_nose_m: f64,
        inertia_full_kgm2: Matrix3<f64>,
    },
    Grains(GrainStack),
}

/// Thrust linear between the curve's points, zero outside; mass flow proportional to the
/// thrust with the exhaust velocity v_e = I_total / m_prop (RocketPy's `SolidMotor`), so
/// the propellant is used up exactly at the last point.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustCurve {
    /// (t_s, thrust_n), first at t = 0, times strictly increasing
    points: Vec<(f64, f64)>,
    burn_time_s: f64,
    total_impulse_ns: f64,
    propellant_mass_kg: f64,
    exhaust_velocity_mps: f64,
    header: Option<EngHeader>,
    shape: PropellantShape,
    nozzle_from_nose_m: f64,
}

impl ThrustCurve {
    pub fn new(cfg: &ThrustCurveConfig, eng_text: Option<&str>) -> Result<Self, String> {
        let (points, header) = match (&cfg.eng_file, &cfg.points) {
            (Some(_), Some(_)) => {
                return Err("points: give either eng_file or points, not both".into());
            }
            (None, None) => return Err("eng_file: one of eng_file or points is required".into()),
            (Some(name), None) => {
                let text = eng_text
                    .ok_or_else(|| format!("eng_file: the text of {name:?} was not supplied"))?;
                let eng = parse_eng(text).map_err(|e| format!("eng_file: {name}: {e}"))?;
                (eng.points, Some(eng.header))
            }
            (None, Some(p)) => (check_inline_points(p)?, None),
        };
        let burn_time_s = points.last().map_or(0.0, |p| p.0);
        let total_impulse_ns = trapezoid_impulse_ns(&points);
        if total_impulse_ns <= 0.0 {
            return Err(format!(
                "{}: the total impulse must be > 0, got {total_impulse_ns}",
                if header.is_some() {
                    "eng_file"
                } else {
                    "points"
                }
            ));
        }

        let (shape, propellant_mass_kg) = match &cfg.grains {
            Some(g) => {
                if cfg.propellant_mass_kg.is_some() {
                    return Err("propellant_mass_kg: not allowed with grains (the grains' \
                                mass is the propellant mass)"
                        .into());
                }
                if cfg.propellant_cg_from_nose_m.is_some() {
                    return Err("propellant_cg_from_nose_m: not allowed with grains (use \
                                grains.cg_from_nose_m)"
                        .into());
                }
                if cfg.propellant_inertia_kgm2.is_some() {
                    return Err("propellant_inertia_kgm2: not allowed with grains (the \
                                grains' geometry gives the inertia)"
                        .into());
                }
                let stack = GrainStack::new(g)?;
                let m = stack.initial_mass_kg();
                (PropellantShape::Grains(stack), m)
            }
            None => {
                let m = match (cfg.propellant_mass_kg, &header) {
                    (Some(m), _) => check_positive("propellant_mass_kg", m)?,
                    (None, Some(h)) => {
                        check_positive("eng_file: header propellant_kg", h.propellant_mass_kg)?
                    }
                    (None, None) => {
                        return Err("propellant_mass_kg: required with inline points \
                                    (no RASP header) unless grains are given"
                            .into());
                    }
                };
                let cg = cfg.propellant_cg_from_nose_m.ok_or_else(|| {
                    "propellant_cg_from_nose_m: required when no grains are given".to_string()
                })?;
                let inertia = match cfg.propellant_inertia_kgm2 {
                    Some(i) => check_diag_inertia("propellant_inertia_kgm2", i)?,
                    None => Matrix3::zeros(),
                };
                let shape = PropellantShape::Point {
                    cg_from_nose_m: check_finite("propellant_cg_from_nose_m", cg)?,
                    inertia_full_kgm2: inertia,
                };
                (shape, m)
            }
        };

        Ok(Self {
            points,
            burn_time_s,
            total_impulse_ns,
            propellant_mass_kg,
            exhaust_velocity_mps: total_impulse_ns / propellant_mass_kg,
            header,
            shape,
            nozzle_from_nose_m: check_finite("nozzle_from_nose_m", cfg.nozzle_from_nose_m)?,
        })
    }

    /// The RASP header, when the curve came from a file (e.g. for the motor's dry mass,
    /// `total_mass_kg - propellant_mass_kg`, which belongs to the dry vehicle).
    pub fn header(&self) -> Option<&EngHeader> {
        self.header.as_ref()
    }

    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    pub fn burn_time_s(&self) -> f64 {
        self.burn_time_s
    }

    pub fn total_impulse_ns(&self) -> f64 {
        self.total_impulse_ns
    }

    pub fn propellant_mass_kg(&self) -> f64 {
        self.propellant_mass_kg
    }

    /// v_e = I_total / m_prop.
    pub fn exhaust_velocity_mps(&self) -> f64 {
        self.exhaust_velocity_mps
    }

    /// Thrust linear between points, zero before 0 and after the last point.
    pub fn thrust_n(&self, t_s: f64) -> f64 {
        if !(t_s >= 0.0 && t_s <= self.burn_time_s) {
            return 0.0;
        }
        // First point with time > t (>= 1 because points[0].0 == 0 <= t).
        let i = self.points.partition_point(|p| p.0 <= t_s);
        if i >= self.points.len() {
            return self.points[self.points.len() - 1].1; // t == last time
        }
        let (t0, f0) = self.points[i - 1];
        let (t1, f1) = self.points[i];
        f0 + (f1 - f0) * (t_s - t0) / (t1 - t0)
    }

    pub fn initial_state(&self) -> PropState {
        [self.propellant_mass_kg, 0.0]
    }

    pub fn burned_out(&self, t_s: f64) -> bool {
        t_s >= self.burn_time_s
    }

    pub fn evaluate(&self, t_s: f64, _state: &PropState, p_ambient_pa: f64) -> PropulsionOutput {
        if t_s < 0.0 {
            return PropulsionOutput::idle(Phase::Off, p_ambient_pa);
        }
        if self.burned_out(t_s) {
            return PropulsionOutput::idle(Phase::BurnedOut, p_ambient_pa);
        }
        let thrust_n = self.thrust_n(t_s);
        // mdot = T / v_e, v_e = I_total / m_prop (RocketPy SolidMotor).
        let mdot = thrust_n / self.exhaust_velocity_mps;
        let mut d_state = [0.0; PROP_STATES];
        d_state[0] = -mdot;
        PropulsionOutput {
            thrust_n,
            d_state,
            phase: Phase::Burning,
            mass_flow_kgps: mdot,
            exit_velocity_mps: if mdot > 0.0 {
                self.exhaust_velocity_mps
            } else {
                0.0
            },
            exit_pressure_pa: f64::NAN,
        }
    }

    pub fn propellant_mass_props(&self, state: &PropState) -> MassProps {
        match &self.shape {
            PropellantShape::Grains(g) => g.mass_props(state[0]),
            PropellantShape::Point {
                cg_from_nose_m,
                inertia_full_kgm2,
            } => {
                let m = state[0].clamp(0.0, self.propellant_mass_kg);
                MassProps {
                    mass_kg: m,
                    cg_from_nose_m: *cg_from_nose_m,
                    inertia_kgm2: inertia_full_kgm2 * (m / self.propellant_mass_kg),
                }
            }
        }
    }

    /// Both of the above with one grain regression solve.
    pub fn propellant_mass_props_and_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (MassProps, (f64, f64, Matrix3<f64>)) {
        match &self.shape {
            PropellantShape::Grains(g) => g.mass_props_and_rate(state[0], d_state[0]),
            PropellantShape::Point { .. } => (
                self.propellant_mass_props(state),
                self.propellant_mass_props_rate(state, d_state),
            ),
        }
    }

    pub fn propellant_mass_props_rate(
        &self,
        state: &PropState,
        d_state: &PropState,
    ) -> (f64, f64, Matrix3<f64>) {
        match &self.shape {
            PropellantShape::Grains(g) => g.mass_props_rate(state[0], d_state[0]),
            PropellantShape::Point {
                inertia_full_kgm2, ..
            } => (
                d_state[0],
                0.0,
                inertia_full_kgm2 * (d_state[0] / self.propellant_mass_kg),
            ),
        }
    }

    pub fn nozzle_from_nose_m(&self) -> f64 {
        self.nozzle_from_nose_m
    }
}

/// Inline points: finite, t >= 0 strictly increasing, F >= 0; (0, 0) prepended if absent.
fn check_inline_points(points: &[[f64; 2]]) -> Result<Vec<(f64, f64)>, String> {
    if points.is_empty() {
        return Err("points: must not be empty".into());
    }
    let mut out = Vec::with_capacity(points.len() + 1);
    for (k, &[t, f]) in points.iter().enumerate() {
        check_non_negative(&format!("points[{k}] time"), t)?;
        check_non_negative(&format!("points[{k}] thrust"), f)?;
        if let Some(&(t_prev, _)) = out.last() {
            if t <= t_prev {
                return Err(format!(
                    "points[{k}]: time {t} s is not after the previous point's {t_prev} s"
                ));
            }
        }
        out.push((t, f));
    }
    if out[out.len() - 1].0 <= 0.0 {
        return Err("points: the curve must extend past t = 0 s".into());
    }
    if out[0].0 > 0.0 {
        out.insert(0, (0.0, 0.0));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const M1670: &str = include_str!("../../../tests/data/rocketpy-calisto/Cesaroni_M1670.eng");

    pub(crate) fn falcon9() -> RocketEngineConfig {
        RocketEngineConfig {
            engine_count: 9,
            thrust_sl_n: 845e3,
            isp_s: 282.0,
            burn_time_s: 162.0,
            exit_area_m2: 0.97,
            exit_pressure_pa: None,
            propellant_mass_kg: None,
            propellant_cg_from_nose_m: 30.0,
            propellant_inertia_kgm2: Some([1.0e6, 5.0e7, 5.0e7]),
            nozzle_from_nose_m: 47.0,
        }
    }

    fn m1670_file() -> ThrustCurveConfig {
        ThrustCurveConfig {
            eng_file: Some("Cesaroni_M1670.eng".into()),
            points: None,
            propellant_mass_kg: None,
            grains: None,
            propellant_cg_from_nose_m: Some(2.0),
            propellant_inertia_kgm2: None,
            nozzle_from_nose_m: 2.4,
        }
    }

    fn calisto_grains() -> GrainsConfig {
        GrainsConfig {
            count: 5,
            density_kgpm3: 1815.0,
            outer_radius_m: 0.033,
            initial_inner_radius_m: 0.015,
            height_m: 0.120,
            separation_m: 0.005,
            cg_from_nose_m: 2.4 - 0.397,
        }
    }

    /// RK4 of the propellant state with a fixed step; returns the final state.
    fn rk4_state(
        f: impl Fn(f64, &PropState) -> PropState,
        s0: PropState,
        dt: f64,
        t_end: f64,
    ) -> PropState {
        let mut s = s0;
        let steps = (t_end / dt).round() as usize;
        let add = |s: &PropState, k: &PropState, h: f64| [s[0] + h * k[0], s[1] + h * k[1]];
        for i in 0..steps {
            let t = i as f64 * dt;
            let k1 = f(t, &s);
            let k2 = f(t + dt / 2.0, &add(&s, &k1, dt / 2.0));
            let k3 = f(t + dt / 2.0, &add(&s, &k2, dt / 2.0));
            let k4 = f(t + dt, &add(&s, &k3, dt));
            for j in 0..PROP_STATES {
                s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
        s
    }

    #[test]
    fn falcon9_mass_flow_and_altitude_correction() {
        let e = RocketEngine::new(&falcon9()).unwrap();
        let mdot = 9.0 * 845e3 / (282.0 * 9.80665);
        assert!((e.mass_flow_kgps() - mdot).abs() < 1e-9 * mdot);
        println!(
            "Falcon 9: mdot {:.2} kg/s, propellant {:.0} kg, T_sl {:.0} N, T_vac {:.0} N",
            e.mass_flow_kgps(),
            e.propellant_mass_kg(),
            e.thrust_at_n(P_SL_PA),
            e.thrust_at_n(0.0)
        );
        assert!((e.propellant_mass_kg() - mdot * 162.0).abs() < 1e-6);
        let sl = e.evaluate(10.0, &e.initial_state(), P_SL_PA);
        let vac = e.evaluate(10.0, &e.initial_state(), 0.0);
        assert_eq!(sl.phase, Phase::Burning);
        assert!((sl.thrust_n - 9.0 * 845e3).abs() < 1e-6);
        assert!((vac.thrust_n - sl.thrust_n - 9.0 * P_SL_PA * 0.97).abs() < 1e-6);
        let mid = e.evaluate(10.0, &e.initial_state(), 50_000.0);
        assert!(mid.thrust_n > sl.thrust_n && mid.thrust_n < vac.thrust_n);
        assert_eq!(sl.d_state, [-mdot, 0.0]);
        assert_eq!(sl.mass_flow_kgps, vac.mass_flow_kgps);
        // Eq. 3.70/3.71: V_eq = T / mdot = Isp g0 at sea level.
        assert!((sl.exit_velocity_mps - 282.0 * G0_MPS2).abs() < 1e-9);
        assert!(sl.exit_pressure_pa.is_nan());
    }

    #[test]
    fn falcon9_stops_at_burn_time_or_when_empty() {
        let e = RocketEngine::new(&falcon9()).unwrap();
        let s0 = e.initial_state();
        assert_eq!(e.evaluate(-0.1, &s0, P_SL_PA).phase, Phase::Off);
        assert_eq!(e.evaluate(-0.1, &s0, P_SL_PA).thrust_n, 0.0);
        assert!(!e.burned_out(161.9, &s0));
        let late = e.evaluate(162.0, &s0, P_SL_PA);
        assert_eq!(
            (late.phase, late.thrust_n, late.d_state),
            (Phase::BurnedOut, 0.0, [0.0; 2])
        );
        assert!(e.burned_out(162.0, &s0));
        let empty = e.evaluate(100.0, &[0.0, 0.0], P_SL_PA);
        assert_eq!((empty.phase, empty.thrust_n), (Phase::BurnedOut, 0.0));
        // Less propellant than the burn time needs: stops when it is gone.
        let mut c = falcon9();
        c.propellant_mass_kg = Some(100e3);
        let e = RocketEngine::new(&c).unwrap();
        let s = rk4_state(
            |t, s| e.evaluate(t, s, P_SL_PA).d_state,
            e.initial_state(),
            1e-3,
            100.0,
        );
        assert!(s[0] <= 0.0 && s[0] > -e.mass_flow_kgps() * 1e-3, "{s:?}");
        assert!(e.burned_out(50.0, &s));
    }

    #[test]
    fn falcon9_mass_props_scale_with_mass() {
        let e = RocketEngine::new(&falcon9()).unwrap();
        let full = e.propellant_mass_props(&e.initial_state());
        assert_eq!(full.cg_from_nose_m, 30.0);
        assert_eq!(full.inertia_kgm2[(1, 1)], 5.0e7);
        let half = e.propellant_mass_props(&[0.5 * e.propellant_mass_kg(), 0.0]);
        assert!((half.inertia_kgm2[(1, 1)] - 2.5e7).abs() < 1e-6);
        let out = e.evaluate(1.0, &e.initial_state(), P_SL_PA);
        let (dm, dcg, di) = e.propellant_mass_props_rate(&e.initial_state(), &out.d_state);
        assert_eq!(dm, -e.mass_flow_kgps());
        assert_eq!(dcg, 0.0);
        assert!((di[(1, 1)] - 5.0e7 * dm / e.propellant_mass_kg()).abs() < 1e-9);
        assert_eq!(e.nozzle_from_nose_m(), 47.0);
    }

    #[test]
    fn rocket_engine_config_errors_name_the_key() {
        let mut c = falcon9();
        c.engine_count = 0;
        assert_eq!(
            RocketEngine::new(&c).unwrap_err(),
            "engine_count: must be >= 1, got 0"
        );
        let mut c = falcon9();
        c.isp_s = -1.0;
        assert_eq!(
            RocketEngine::new(&c).unwrap_err(),
            "isp_s: must be > 0, got -1"
        );
        let mut c = falcon9();
        c.thrust_sl_n = f64::INFINITY;
        assert_eq!(
            RocketEngine::new(&c).unwrap_err(),
            "thrust_sl_n: must be a finite number, got inf"
        );
        let mut c = falcon9();
        c.propellant_inertia_kgm2 = Some([1.0, -2.0, 3.0]);
        assert_eq!(
            RocketEngine::new(&c).unwrap_err(),
            "propellant_inertia_kgm2[1]: must be >= 0, got -2"
        );
    }

    #[test]
    fn m1670_curve_impulse_and_mass_flow() {
        let m = ThrustCurve::new(&m1670_file(), Some(M1670)).unwrap();
        assert_eq!(m.propellant_mass_kg(), 3.101);
        assert!((m.total_impulse_ns() - 6026.35).abs() < 1e-9);
        assert_eq!(m.burn_time_s(), 3.9);
        assert_eq!(m.header().unwrap().total_mass_kg, 5.231);
        println!(
            "M1670: I {:.2} N s, v_e {:.2} m/s (header mass), burn {} s",
            m.total_impulse_ns(),
            m.exhaust_velocity_mps(),
            m.burn_time_s()
        );
        // Linear interpolation and zero outside.
        assert_eq!(m.thrust_n(-0.01), 0.0);
        assert_eq!(m.thrust_n(0.0), 0.0);
        assert!((m.thrust_n(0.0275) - 50.0).abs() < 1e-9);
        assert!((m.thrust_n(0.1) - 2000.0).abs() < 1e-9);
        assert!((m.thrust_n(0.75) - 1992.0).abs() < 1e-9);
        assert!((m.thrust_n(3.65) - 175.0).abs() < 1e-9);
        assert_eq!(m.thrust_n(3.9), 0.0);
        assert_eq!(m.thrust_n(4.0), 0.0);
        let s0 = m.initial_state();
        let out = m.evaluate(0.5, &s0, P_SL_PA);
        assert_eq!(out.phase, Phase::Burning);
        assert!((out.mass_flow_kgps - 1950.0 * 3.101 / 6026.35).abs() < 1e-12);
        assert_eq!(out.d_state[0], -out.mass_flow_kgps);
        assert_eq!(m.evaluate(4.0, &s0, P_SL_PA).phase, Phase::BurnedOut);
        assert_eq!(m.evaluate(-1.0, &s0, P_SL_PA).phase, Phase::Off);
        assert!(!m.burned_out(3.89) && m.burned_out(3.9));
        // Ambient pressure does not change a tabulated thrust.
        assert_eq!(m.evaluate(0.5, &s0, 0.0).thrust_n, out.thrust_n);
    }

    #[test]
    fn m1670_mass_goes_to_zero_at_burnout() {
        for grains in [false, true] {
            let mut c = m1670_file();
            if grains {
                c.grains = Some(calisto_grains());
                c.propellant_cg_from_nose_m = None;
            }
            let m = ThrustCurve::new(&c, Some(M1670)).unwrap();
            let s = rk4_state(
                |t, s| m.evaluate(t, s, P_SL_PA).d_state,
                m.initial_state(),
                1e-3,
                3.9,
            );
            assert!(s[0].abs() < 1e-6, "grains {grains}: {s:?}");
            let s = rk4_state(
                |t, s| m.evaluate(t, s, P_SL_PA).d_state,
                m.initial_state(),
                1e-3,
                5.0,
            );
            assert!(s[0].abs() < 1e-6);
            let mp = m.propellant_mass_props(&s);
            assert!(mp.mass_kg.abs() < 1e-6);
            assert!(mp.inertia_kgm2.norm() < 1e-6);
        }
    }

    #[test]
    fn m1670_with_calisto_grains() {
        let mut c = m1670_file();
        c.grains = Some(calisto_grains());
        c.propellant_cg_from_nose_m = None;
        let m = ThrustCurve::new(&c, Some(M1670)).unwrap();
        let m0 = 5.0 * 1815.0 * std::f64::consts::PI * (0.033f64.powi(2) - 0.015f64.powi(2)) * 0.12;
        assert!((m.propellant_mass_kg() - m0).abs() < 1e-12);
        assert!((m.propellant_mass_kg() - 2.956).abs() < 5e-4);
        println!(
            "M1670 with grains: m_prop {:.4} kg, v_e {:.2} m/s",
            m.propellant_mass_kg(),
            m.exhaust_velocity_mps()
        );
        let mp = m.propellant_mass_props(&m.initial_state());
        assert!((mp.cg_from_nose_m - 2.003).abs() < 1e-12);
        assert!((mp.inertia_kgm2[(1, 1)] - 0.09690).abs() < 1e-4);
        // Rate vs finite difference along the actual d_state, mid-burn.
        let s = [1.5, 0.0];
        let out = m.evaluate(1.0, &s, P_SL_PA);
        let (dm, _, di) = m.propellant_mass_props_rate(&s, &out.d_state);
        assert_eq!(dm, out.d_state[0]);
        let h = 1e-6;
        let fd = (m.propellant_mass_props(&[s[0] + h * dm, 0.0]).inertia_kgm2
            - m.propellant_mass_props(&[s[0] - h * dm, 0.0]).inertia_kgm2)
            / (2.0 * h);
        assert!((di - fd).norm() < 1e-6 * fd.norm());
    }

    #[test]
    fn inline_points_and_point_mass() {
        let c = ThrustCurveConfig {
            eng_file: None,
            points: Some(vec![[0.5, 100.0], [1.0, 100.0]]),
            propellant_mass_kg: Some(0.5),
            grains: None,
            propellant_cg_from_nose_m: Some(1.0),
            propellant_inertia_kgm2: Some([0.1, 0.2, 0.2]),
            nozzle_from_nose_m: 1.5,
        };
        let m = ThrustCurve::new(&c, None).unwrap();
        assert_eq!(m.points(), &[(0.0, 0.0), (0.5, 100.0), (1.0, 100.0)]);
        assert!((m.total_impulse_ns() - 75.0).abs() < 1e-12);
        assert_eq!(m.thrust_n(1.0), 100.0); // last point, then zero
        assert_eq!(m.thrust_n(1.0 + 1e-9), 0.0);
        let half = m.propellant_mass_props(&[0.25, 0.0]);
        assert!((half.inertia_kgm2[(1, 1)] - 0.1).abs() < 1e-15);
        assert_eq!(half.cg_from_nose_m, 1.0);
        let (dm, dcg, di) = m.propellant_mass_props_rate(&[0.25, 0.0], &[-0.5, 0.0]);
        assert_eq!((dm, dcg), (-0.5, 0.0));
        assert!((di[(1, 1)] + 0.2).abs() < 1e-15);
        assert_eq!(m.nozzle_from_nose_m(), 1.5);
    }

    #[test]
    fn thrust_curve_config_errors_name_the_key() {
        let err =
            |c: &ThrustCurveConfig, text: Option<&str>| ThrustCurve::new(c, text).unwrap_err();
        let mut c = m1670_file();
        assert!(err(&c, None).starts_with("eng_file: the text of"));
        let e = err(&c, Some("M 1 1 0 1 2 X\n0.1 5\n"));
        assert!(
            e.starts_with("eng_file: Cesaroni_M1670.eng: line 2: the last point"),
            "{e}"
        );
        c.points = Some(vec![[1.0, 1.0]]);
        assert_eq!(
            err(&c, Some(M1670)),
            "points: give either eng_file or points, not both"
        );
        c.eng_file = None;
        c.points = None;
        assert_eq!(
            err(&c, None),
            "eng_file: one of eng_file or points is required"
        );
        c.points = Some(vec![[0.1, 5.0], [0.05, 0.0]]);
        c.propellant_mass_kg = Some(1.0);
        assert!(err(&c, None).starts_with("points[1]: time 0.05 s is not after"));
        c.points = Some(vec![[0.1, -5.0]]);
        assert_eq!(err(&c, None), "points[0] thrust: must be >= 0, got -5");
        c.points = Some(vec![]);
        assert_eq!(err(&c, None), "points: must not be empty");
        c.points = Some(vec![[1.0, 0.0]]);
        assert!(err(&c, None).starts_with("points: the total impulse must be > 0"));
        c.points = Some(vec![[1.0, 10.0]]);
        c.propellant_mass_kg = None;
        assert!(err(&c, None).starts_with("propellant_mass_kg: required with inline points"));
        c.propellant_mass_kg = Some(0.0);
        assert_eq!(err(&c, None), "propellant_mass_kg: must be > 0, got 0");
        c.propellant_mass_kg = Some(1.0);
        c.propellant_cg_from_nose_m = None;
        assert_eq!(
            err(&c, None),
            "propellant_cg_from_nose_m: required when no grains are given"
        );
        let mut c = m1670_file();
        c.grains = Some(calisto_grains());
        assert!(
            err(&c, Some(M1670)).starts_with("propellant_cg_from_nose_m: not allowed with grains")
        );
        c.propellant_cg_from_nose_m = None;
        c.propellant_mass_kg = Some(3.0);
        assert!(err(&c, Some(M1670)).starts_with("propellant_mass_kg: not allowed with grains"));
        c.propellant_mass_kg = None;
        c.grains.as_mut().unwrap().outer_radius_m = 0.0;
        assert_eq!(
            err(&c, Some(M1670)),
            "grains.outer_radius_m: must be > 0, got 0"
        );
        let mut c = m1670_file();
        c.propellant_mass_kg = Some(2.5); // override of the header
        let m = ThrustCurve::new(&c, Some(M1670)).unwrap();
        assert_eq!(m.propellant_mass_kg(), 2.5);
        c.nozzle_from_nose_m = f64::NAN;
        assert!(err(&c, Some(M1670)).starts_with("nozzle_from_nose_m: must be a finite"));
    }
}
