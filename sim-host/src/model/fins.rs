//! Steerable canards A-D (thesis section 3.4.3) and their actuators.
//!
//! The text lost figure 3.11, so the project fixes the layout (pinned by tests):
//! - Looking forward from the tail (+x into the page, +y right, +z down), fin A sticks out
//!   along +y (the "right fin" of the body frame), B along +z (belly), C along -y, D along -z:
//!   A -> B -> C -> D is the positive roll sense about +x.
//! - A positive deflection turns a fin right-handed about its outward span axis s. The
//!   leading edge then points along s x x, and so does the fin's force:
//!   A: -z (up), B: +y, C: +z, D: -y. A and C give normal (z) force, B and D side (y) force.
//! - So with the canards ahead of the c.g.: delta_A - delta_C > 0 pitches the nose up,
//!   delta_B - delta_D > 0 yaws it right, and equal positive deflections on all four roll the
//!   vehicle negatively (about -x).
//!
//! Each fin's force is `C_N_delta delta q_local S_fin` (plus an optional axial drag
//! `C_A_delta |delta| q_local S_fin`), with the local dynamic pressure from the air-relative
//! velocity at the fin, or the thesis' constant dynamic pressure when configured.
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Number of canards.
pub const FIN_COUNT: usize = 4;

/// Outward span axis of fins A, B, C, D in body axes.
pub const SPAN_AXIS_B: [[f64; 3]; FIN_COUNT] = [
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, -1.0],
];

/// How the fins' dynamic pressure is found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinPressure {
    /// 1/2 rho |v_air + omega x r_fin|^2 at each fin.
    Local,
    /// The thesis' simplification: a constant dynamic pressure (`constant_qbar_pa`).
    Constant,
}

/// `[fins]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinsConfig {
    /// Station of the fins' geometric centres.
    pub station_from_nose_m: f64,
    /// Distance from the body axis to each fin's geometric centre.
    pub radial_offset_m: f64,
    /// Planform area of one fin.
    pub area_m2: f64,
    /// Normal-force slope per fin, per rad of deflection, on the fin's own area.
    pub cn_delta_per_rad: f64,
    #[serde(default)]
    pub ca_delta_per_rad: f64,
    #[serde(default = "default_pressure")]
    pub dynamic_pressure: FinPressure,
    #[serde(default)]
    pub constant_qbar_pa: Option<f64>,
    pub max_deflection_deg: f64,
    /// Actuator rate limit.
    pub rate_limit_dps: f64,
    /// Actuator first-order lag; 0 for none.
    #[serde(default)]
    pub time_constant_s: f64,
    /// Fixed mounting offsets of fins A-D, added to the actuator angles (a misaligned fin
    /// drives roll); default 0.
    #[serde(default)]
    pub offset_deg: [f64; FIN_COUNT],
}

fn default_pressure() -> FinPressure {
    FinPressure::Local
}

/// Checked fin set.
#[derive(Clone, Debug, PartialEq)]
pub struct Fins {
    pub station_from_nose_m: f64,
    pub radial_offset_m: f64,
    pub area_m2: f64,
    pub cn_delta_per_rad: f64,
    pub ca_delta_per_rad: f64,
    pub constant_qbar_pa: Option<f64>,
    pub max_deflection_rad: f64,
    pub rate_limit_radps: f64,
    pub time_constant_s: f64,
    pub offset_rad: [f64; FIN_COUNT],
}

/// Forces and moments of the four fins.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FinLoads {
    pub force_b_n: Vector3<f64>,
    pub moment_b_nm: Vector3<f64>,
}

impl Fins {
    pub fn from_config(c: &FinsConfig) -> Result<Fins, String> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{k}: must be > 0, got {v}"))
            }
        };
        if !c.station_from_nose_m.is_finite() {
            return Err("station_from_nose_m: must be finite".into());
        }
        let constant_qbar_pa = match c.dynamic_pressure {
            FinPressure::Local => None,
            FinPressure::Constant => Some(pos(
                "constant_qbar_pa",
                c.constant_qbar_pa
                    .ok_or("constant_qbar_pa: required when dynamic_pressure = \"constant\"")?,
            )?),
        };
        if !(c.time_constant_s.is_finite() && c.time_constant_s >= 0.0) {
            return Err(format!(
                "time_constant_s: must be >= 0, got {}",
                c.time_constant_s
            ));
        }
        if !c.cn_delta_per_rad.is_finite()
            || !c.ca_delta_per_rad.is_finite()
            || c.ca_delta_per_rad < 0.0
        {
            return Err(
                "cn_delta_per_rad / ca_delta_per_rad: must be finite, ca_delta_per_rad >= 0".into(),
            );
        }
        Ok(Fins {
            station_from_nose_m: c.station_from_nose_m,
            radial_offset_m: pos("radial_offset_m", c.radial_offset_m)?,
            area_m2: pos("area_m2", c.area_m2)?,
            cn_delta_per_rad: c.cn_delta_per_rad,
            ca_delta_per_rad: c.ca_delta_per_rad,
            constant_qbar_pa,
            max_deflection_rad: pos("max_deflection_deg", c.max_deflection_deg)?.to_radians(),
            rate_limit_radps: pos("rate_limit_dps", c.rate_limit_dps)?.to_radians(),
            time_constant_s: c.time_constant_s,
            offset_rad: {
                if let Some(i) = c
                    .offset_deg
                    .iter()
                    .position(|o| !(o.is_finite() && o.abs() < 45.0))
                {
                    return Err(format!(
                        "offset_deg[{i}]: must be a finite angle below 45 deg, got {}",
                        c.offset_deg[i]
                    ));
                }
                c.offset_deg.map(f64::to_radians)
            },
        })
    }

    /// Position of fin `i` relative to the c.g., body axes.
    #[inline]
    pub fn r_fin_b(&self, i: usize, cg_from_nose_m: f64) -> Vector3<f64> {
        let s = SPAN_AXIS_B[i];
        Vector3::new(
            cg_from_nose_m - self.station_from_nose_m,
            s[1] * self.radial_offset_m,
            s[2] * self.radial_offset_m,
        )
    }

    /// Loads of the four fins at deflections `delta_rad` (thesis 3.4.3; moments r_fin x F).
    #[inline(always)]
    pub fn loads(
        &self,
        delta_rad: &[f64; FIN_COUNT],
        v_air_b_mps: &Vector3<f64>,
        omega_air_b_radps: &Vector3<f64>,
        density_kgpm3: f64,
        cg_from_nose_m: f64,
    ) -> FinLoads {
        let mut out = FinLoads::default();
        for (i, &d_act) in delta_rad.iter().enumerate() {
            let d = d_act + self.offset_rad[i];
            if d == 0.0 && self.ca_delta_per_rad == 0.0 {
                continue;
            }
            let r = self.r_fin_b(i, cg_from_nose_m);
            let qbar = match self.constant_qbar_pa {
                Some(q) => q,
                None => {
                    0.5 * density_kgpm3 * (v_air_b_mps + omega_air_b_radps.cross(&r)).norm_squared()
                }
            };
            let s = Vector3::from(SPAN_AXIS_B[i]);
            let lift_dir = s.cross(&Vector3::x());
            let qs = qbar * self.area_m2;
            let f = lift_dir * (self.cn_delta_per_rad * d * qs)
                - Vector3::x() * (self.ca_delta_per_rad * d.abs() * qs);
            out.force_b_n += f;
            out.moment_b_nm += r.cross(&f);
        }
        out
    }
}

/// Actuator state of the four fins: a first-order lag behind the (limited) command,
/// moving no faster than the rate limit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuators {
    pub delta_rad: [f64; FIN_COUNT],
}

impl Actuators {
    /// Advance by `dt_s` toward the commanded deflections (zero-order hold over the step).
    #[inline]
    pub fn step(&mut self, fins: &Fins, cmd_rad: &[f64; FIN_COUNT], dt_s: f64) {
        for (d, &c) in self.delta_rad.iter_mut().zip(cmd_rad.iter()) {
            let target = if c.is_finite() {
                c.clamp(-fins.max_deflection_rad, fins.max_deflection_rad)
            } else {
                0.0
            };
            let wanted = if fins.time_constant_s > 0.0 {
                // exact first-order response over the step
                (target - *d) * (1.0 - (-dt_s / fins.time_constant_s).exp())
            } else {
                target - *d
            };
            let max_move = fins.rate_limit_radps * dt_s;
            *d += wanted.clamp(-max_move, max_move);
            *d = d.clamp(-fins.max_deflection_rad, fins.max_deflection_rad);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canards() -> Fins {
        Fins {
            station_from_nose_m: 0.4,
            radial_offset_m: 0.08,
            area_m2: 0.002,
            cn_delta_per_rad: 3.0,
            ca_delta_per_rad: 0.0,
            constant_qbar_pa: None,
            max_deflection_rad: 15f64.to_radians(),
            rate_limit_radps: 300f64.to_radians(),
            time_constant_s: 0.0,
            offset_rad: [0.0; 4],
        }
    }

    fn load(d: [f64; 4]) -> FinLoads {
        canards().loads(
            &d,
            &Vector3::new(40.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            1.2,
        )
    }

    #[test]
    fn layout_a_right_b_belly_c_left_d_top() {
        let f = canards();
        assert!(f.r_fin_b(0, 1.2).y > 0.0 && f.r_fin_b(1, 1.2).z > 0.0);
        assert!(f.r_fin_b(2, 1.2).y < 0.0 && f.r_fin_b(3, 1.2).z < 0.0);
        assert!(f.r_fin_b(0, 1.2).x > 0.0, "canards are ahead of the c.g.");
    }

    #[test]
    fn positive_deflection_sense_per_fin() {
        let d = 0.1;
        assert!(
            load([d, 0.0, 0.0, 0.0]).force_b_n.z < 0.0,
            "A pushes up (-z)"
        );
        assert!(load([0.0, d, 0.0, 0.0]).force_b_n.y > 0.0, "B pushes +y");
        assert!(load([0.0, 0.0, d, 0.0]).force_b_n.z > 0.0, "C pushes +z");
        assert!(load([0.0, 0.0, 0.0, d]).force_b_n.y < 0.0, "D pushes -y");
        // A/C give only normal force, B/D only side force
        assert_eq!(load([d, 0.0, 0.0, 0.0]).force_b_n.y, 0.0);
        assert_eq!(load([0.0, d, 0.0, 0.0]).force_b_n.z, 0.0);
    }

    #[test]
    fn pitch_yaw_and_roll_from_combinations() {
        let d = 0.1;
        let p = load([d, 0.0, -d, 0.0]);
        assert!(
            p.moment_b_nm.y > 0.0 && p.moment_b_nm.x.abs() < 1e-15,
            "A - C pitches nose up"
        );
        let y = load([0.0, d, 0.0, -d]);
        assert!(
            y.moment_b_nm.z > 0.0 && y.moment_b_nm.x.abs() < 1e-15,
            "B - D yaws nose right"
        );
        let r = load([d, d, d, d]);
        assert!(
            r.moment_b_nm.x < 0.0 && r.force_b_n.norm() < 1e-12,
            "all positive: pure negative roll"
        );
        // magnitude: 4 fins * k * delta * radial offset
        let k = 3.0 * 0.5 * 1.2 * 1600.0 * 0.002;
        assert!((r.moment_b_nm.x + 4.0 * k * d * 0.08).abs() < 1e-12);
    }

    #[test]
    fn force_scales_with_local_dynamic_pressure_unless_constant() {
        let f = canards();
        let slow = f.loads(
            &[0.1, 0.0, 0.0, 0.0],
            &Vector3::new(20.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            1.2,
        );
        let fast = f.loads(
            &[0.1, 0.0, 0.0, 0.0],
            &Vector3::new(40.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            1.2,
        );
        assert!((fast.force_b_n.z / slow.force_b_n.z - 4.0).abs() < 1e-12);
        let mut c = f.clone();
        c.constant_qbar_pa = Some(500.0);
        let a = c.loads(
            &[0.1, 0.0, 0.0, 0.0],
            &Vector3::new(20.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            1.2,
        );
        let b = c.loads(
            &[0.1, 0.0, 0.0, 0.0],
            &Vector3::new(40.0, 0.0, 0.0),
            &Vector3::zeros(),
            0.3,
            1.2,
        );
        assert_eq!(a, b);
        assert!((a.force_b_n.z + 3.0 * 0.1 * 500.0 * 0.002).abs() < 1e-15);
    }

    #[test]
    fn a_mounting_offset_acts_like_a_held_deflection() {
        let mut f = canards();
        f.offset_rad = [0.02; 4];
        let v = Vector3::new(40.0, 0.0, 0.0);
        let off = f.loads(&[0.0; 4], &v, &Vector3::zeros(), 1.2, 1.2);
        let cmd = canards().loads(&[0.02; 4], &v, &Vector3::zeros(), 1.2, 1.2);
        assert_eq!(off, cmd);
        assert!(off.moment_b_nm.x < 0.0);
    }

    #[test]
    fn actuator_rate_limit_lag_and_travel_limit() {
        let f = canards();
        let mut a = Actuators::default();
        a.step(&f, &[1.0, -0.01, 0.0, f64::NAN], 0.01);
        // 300 deg/s * 10 ms = 3 deg
        assert!((a.delta_rad[0] - 3f64.to_radians()).abs() < 1e-12);
        assert!((a.delta_rad[1] + 0.01).abs() < 1e-15);
        assert_eq!(
            a.delta_rad[3], 0.0,
            "a non-finite command is treated as neutral"
        );
        for _ in 0..100 {
            a.step(&f, &[1.0, 0.0, 0.0, 0.0], 0.01);
        }
        assert!((a.delta_rad[0] - f.max_deflection_rad).abs() < 1e-15);
        let mut lag = f.clone();
        lag.time_constant_s = 0.05;
        lag.rate_limit_radps = 100.0;
        let mut a = Actuators::default();
        a.step(&lag, &[0.1, 0.0, 0.0, 0.0], 0.05);
        assert!((a.delta_rad[0] - 0.1 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }
}
