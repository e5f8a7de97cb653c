//! Aerodynamic forces and moments (thesis section 3.4.2, eq. 3.48-3.68, with ERRATA.md).
//!
//! Sign conventions (pinned by the tests below):
//! - alpha = atan2(w, u), beta = atan2(v, u) of the air-relative velocity in body axes
//!   (eq. 3.48-3.49); alpha > 0 when the air comes from below the belly (+z side).
//! - Forces in body axes: F = [-A, S, -N] (eq. 3.61) with the axial force A > 0 backward.
//!   The normal and side forces oppose the cross-flow: N = C_N_alpha (w/V) q S and
//!   F_y = C_Y_beta (v/V) q S with C_Y_beta < 0. (w/V equals alpha to first order, eq. 3.60,
//!   and stays bounded when the flow comes from behind; the thesis' side force S = +C_S beta
//!   with C_S_beta > 0 would push the vehicle further into the side-slip, so the side-force
//!   coefficient carries the standard sign.)
//! - Moment coefficients carry the standard aerospace signs: a stable vehicle has
//!   C_m_alpha < 0 (pitch) and C_n_beta > 0 (yaw), and damping derivatives C_l_p, C_m_q,
//!   C_n_r < 0. The thesis tables give magnitudes only; ERRATA requires the signs that restore
//!   and damp, and the presets write them with these signs.
//! - Damping is about the rate relative to the air mass (which turns with the Earth), in
//!   either form: `dimensionless` (p l_roll/(2V), q l_pitch/(2V), r l_yaw/(2V), the usual
//!   convention and NESC's brick) or `raw` (the thesis' eq. 3.66-3.68 with rad/s).
use super::barrowman::{self, MachTable};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[aero]` section of a vehicle file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroConfig {
    /// Reference area S (eq. 3.55-3.57), m^2.
    pub reference_area_m2: f64,
    /// Reference length l of the moments (eq. 3.63-3.65), m.
    pub reference_length_m: f64,
    /// Axial force / drag model.
    pub drag: DragConfig,
    /// Normal and side force model.
    #[serde(default)]
    pub lift: LiftConfig,
    /// Restoring moment coefficients (eq. 3.67-3.68 alpha/beta terms), per rad.
    #[serde(default)]
    pub static_moment: Option<StaticMomentConfig>,
    /// Damping moments (eq. 3.66-3.68 rate terms).
    #[serde(default)]
    pub damping: Option<DampingConfig>,
    /// Geometry for `lift = { type = "barrowman" }`.
    #[serde(default)]
    pub geometry: Option<barrowman::GeometryConfig>,
    /// Factor on the axial (drag) coefficients of the drag model (C_A0, C_A_alpha, C_A_beta,
    /// the Mach table's C_D or the sphere's C_D), default 1.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub drag_scale: f64,
}

fn one() -> f64 {
    1.0
}
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

/// Axial-force models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum DragConfig {
    /// C_A = C_A0 + |alpha| C_A_alpha + |beta| C_A_beta (eq. 3.58), along -x body.
    Constant {
        ca0: f64,
        #[serde(default)]
        ca_alpha: f64,
        #[serde(default)]
        ca_beta: f64,
    },
    /// Drag coefficient against Mach from `mach,cd` CSV files (OpenRocket / RocketPy), applied
    /// as axial force; `power_on_csv` while the motor produces thrust, `power_off_csv` after.
    MachTable {
        power_on_csv: String,
        #[serde(default)]
        power_off_csv: Option<String>,
    },
    /// Drag along the air-relative velocity D = q S C_D (the NESC sphere).
    AlongVelocity { cd: f64 },
}

/// Normal/side force models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LiftConfig {
    #[default]
    None,
    /// Constant slopes (eq. 3.59-3.60) acting at the c.p. (at the c.g. when not given, the
    /// thesis' coefficient form where the static moment comes from `static_moment`).
    Constant {
        cn_alpha: f64,
        /// Default: -cn_alpha (axisymmetric).
        #[serde(default)]
        cy_beta: Option<f64>,
        #[serde(default)]
        cp_from_nose_m: Option<f64>,
    },
    /// Normal-force slope and c.p. of each component from `[aero.geometry]` (Barrowman).
    /// Each component sees its own local flow, including the rotation, which gives the
    /// pitch and yaw damping the way RocketPy and OpenRocket get it.
    Barrowman,
}

/// Restoring moment coefficients, standard signs (stable: cm_alpha < 0, cn_beta > 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticMomentConfig {
    pub cm_alpha: f64,
    pub cn_beta: f64,
}

/// Which damping convention the coefficients use (ERRATA: eq. 3.66-3.68).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingForm {
    /// Rates normalised by l/(2V) per axis.
    Dimensionless,
    /// The thesis' raw rates in rad/s.
    Raw,
}

/// Damping derivatives (standard signs: negative damps), per axis lengths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingConfig {
    pub form: DampingForm,
    pub clp: f64,
    pub cmq: f64,
    pub cnr: f64,
    /// Roll reference length (diameter d, or span b for the brick); default reference_length_m.
    #[serde(default)]
    pub roll_length_m: Option<f64>,
    /// Pitch reference length (l, or chord c for the brick); default reference_length_m.
    #[serde(default)]
    pub pitch_length_m: Option<f64>,
    /// Yaw reference length; default reference_length_m.
    #[serde(default)]
    pub yaw_length_m: Option<f64>,
    /// Airspeed floor in the l/(2V) normalisation (NESC's brick clips V at 0.5 ft/s).
    #[serde(default = "default_min_airspeed")]
    pub min_airspeed_mps: f64,
}

fn default_min_airspeed() -> f64 {
    0.1524
}

/// Checked axial model.
#[derive(Clone, Debug)]
pub enum Drag {
    Constant {
        ca0: f64,
        ca_alpha: f64,
        ca_beta: f64,
    },
    MachTable {
        power_on: MachTable,
        power_off: MachTable,
    },
    AlongVelocity {
        cd: f64,
    },
}

/// Checked lift model; stations are converted to body x at evaluation (c.g. moves).
#[derive(Clone, Debug)]
pub enum Lift {
    None,
    Constant {
        cn_alpha: f64,
        cy_beta: f64,
        cp_from_nose_m: Option<f64>,
    },
    /// (cn_alpha_per_rad, cp_from_nose_m) per component.
    Components(Vec<(f64, f64)>),
}

/// Checked damping.
#[derive(Clone, Copy, Debug)]
pub struct Damping {
    pub form: DampingForm,
    pub clp: f64,
    pub cmq: f64,
    pub cnr: f64,
    pub l_roll_m: f64,
    pub l_pitch_m: f64,
    pub l_yaw_m: f64,
    pub min_airspeed_mps: f64,
}

/// The checked aerodynamic model.
#[derive(Clone, Debug)]
pub struct Aero {
    pub s_ref_m2: f64,
    pub l_ref_m: f64,
    pub drag: Drag,
    pub lift: Lift,
    pub static_moment: Option<(f64, f64)>,
    pub damping: Option<Damping>,
}

/// Flow quantities and the resulting loads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AeroOutput {
    pub alpha_rad: f64,
    pub beta_rad: f64,
    pub airspeed_mps: f64,
    pub mach: f64,
    pub qbar_pa: f64,
    pub force_b_n: Vector3<f64>,
    /// About the c.g.
    pub moment_b_nm: Vector3<f64>,
}

fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{name}: must be > 0, got {v}"))
    }
}

fn finite(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{name}: must be a finite number, got {v}"))
    }
}

impl Aero {
    /// Check the config. `read` loads a file named in it (relative to the vehicle file).
    pub fn from_config(
        cfg: &AeroConfig,
        read: &mut dyn FnMut(&str) -> Result<String, String>,
    ) -> Result<Aero, String> {
        let s_ref_m2 = positive("reference_area_m2", cfg.reference_area_m2)?;
        let l_ref_m = positive("reference_length_m", cfg.reference_length_m)?;
        let drag = match &cfg.drag {
            DragConfig::Constant {
                ca0,
                ca_alpha,
                ca_beta,
            } => Drag::Constant {
                ca0: {
                    let c = finite("drag.ca0", *ca0)?;
                    if c < 0.0 {
                        return Err(format!("drag.ca0: must be >= 0, got {c}"));
                    }
                    c
                },
                ca_alpha: finite("drag.ca_alpha", *ca_alpha)?,
                ca_beta: finite("drag.ca_beta", *ca_beta)?,
            },
            DragConfig::MachTable {
                power_on_csv,
                power_off_csv,
            } => {
                let on_text = read(power_on_csv).map_err(|e| format!("drag.power_on_csv: {e}"))?;
                let power_on = MachTable::parse_csv(&on_text)
                    .map_err(|e| format!("drag.power_on_csv: {power_on_csv}: {e}"))?;
                let power_off = match power_off_csv {
                    Some(p) => {
                        let t = read(p).map_err(|e| format!("drag.power_off_csv: {e}"))?;
                        MachTable::parse_csv(&t)
                            .map_err(|e| format!("drag.power_off_csv: {p}: {e}"))?
                    }
                    None => power_on.clone(),
                };
                Drag::MachTable {
                    power_on,
                    power_off,
                }
            }
            DragConfig::AlongVelocity { cd } => {
                let cd = finite("drag.cd", *cd)?;
                if cd < 0.0 {
                    return Err(format!("drag.cd: must be >= 0, got {cd}"));
                }
                Drag::AlongVelocity { cd }
            }
        };
        let k = cfg.drag_scale;
        if !(k.is_finite() && k >= 0.0) {
            return Err(format!("drag_scale: must be >= 0, got {k}"));
        }
        let drag = if k == 1.0 {
            drag
        } else {
            match drag {
                Drag::Constant {
                    ca0,
                    ca_alpha,
                    ca_beta,
                } => Drag::Constant {
                    ca0: ca0 * k,
                    ca_alpha: ca_alpha * k,
                    ca_beta: ca_beta * k,
                },
                Drag::MachTable {
                    power_on,
                    power_off,
                } => Drag::MachTable {
                    power_on: power_on.scaled(k),
                    power_off: power_off.scaled(k),
                },
                Drag::AlongVelocity { cd } => Drag::AlongVelocity { cd: cd * k },
            }
        };
        let lift = match &cfg.lift {
            LiftConfig::None => Lift::None,
            LiftConfig::Constant {
                cn_alpha,
                cy_beta,
                cp_from_nose_m,
            } => {
                let cn = finite("lift.cn_alpha", *cn_alpha)?;
                if cn < 0.0 {
                    return Err(format!("lift.cn_alpha: must be >= 0 (the normal force opposes the cross-flow), got {cn}"));
                }
                let cy = finite("lift.cy_beta", cy_beta.unwrap_or(-cn))?;
                if cy > 0.0 {
                    return Err(format!("lift.cy_beta: must be <= 0 (standard sign: the side force opposes the side-slip), got {cy}"));
                }
                if let Some(x) = cp_from_nose_m {
                    finite("lift.cp_from_nose_m", *x)?;
                }
                Lift::Constant {
                    cn_alpha: cn,
                    cy_beta: cy,
                    cp_from_nose_m: *cp_from_nose_m,
                }
            }
            LiftConfig::Barrowman => {
                let g = cfg.geometry.as_ref().ok_or_else(|| {
                    "lift: type \"barrowman\" needs an [aero.geometry] section".to_string()
                })?;
                // Barrowman's errors already name the key from `aero.geometry` on.
                let b = barrowman::barrowman(g)?;
                let d = g.body_diameter_m;
                // Barrowman's slopes are normalised by the body's cross-section.
                let scale = std::f64::consts::PI * d * d / 4.0 / s_ref_m2;
                Lift::Components(
                    b.components()
                        .iter()
                        .map(|&(cn, x)| (cn * scale, x))
                        .collect(),
                )
            }
        };
        let static_moment = match &cfg.static_moment {
            Some(m) => Some((
                finite("static_moment.cm_alpha", m.cm_alpha)?,
                finite("static_moment.cn_beta", m.cn_beta)?,
            )),
            None => None,
        };
        let damping = match &cfg.damping {
            Some(d) => Some(Damping {
                form: d.form,
                clp: finite("damping.clp", d.clp)?,
                cmq: finite("damping.cmq", d.cmq)?,
                cnr: finite("damping.cnr", d.cnr)?,
                l_roll_m: positive("damping.roll_length_m", d.roll_length_m.unwrap_or(l_ref_m))?,
                l_pitch_m: positive(
                    "damping.pitch_length_m",
                    d.pitch_length_m.unwrap_or(l_ref_m),
                )?,
                l_yaw_m: positive("damping.yaw_length_m", d.yaw_length_m.unwrap_or(l_ref_m))?,
                min_airspeed_mps: positive("damping.min_airspeed_mps", d.min_airspeed_mps)?,
            }),
            None => None,
        };
        Ok(Aero {
            s_ref_m2,
            l_ref_m,
            drag,
            lift,
            static_moment,
            damping,
        })
    }

    /// Aerodynamic loads about the c.g. at station `cg_from_nose_m`, given the air-relative
    /// velocity and the body rate relative to the air mass, both in body axes.
    #[inline]
    pub fn evaluate(
        &self,
        v_air_b_mps: &Vector3<f64>,
        omega_air_b_radps: &Vector3<f64>,
        density_kgpm3: f64,
        speed_of_sound_mps: f64,
        cg_from_nose_m: f64,
        power_on: bool,
    ) -> AeroOutput {
        self.evaluate_with::<true>(
            v_air_b_mps,
            omega_air_b_radps,
            density_kgpm3,
            speed_of_sound_mps,
            cg_from_nose_m,
            power_on,
        )
    }

    /// [`Self::evaluate`]; with `ANGLES = false` the output's `alpha_rad` and `beta_rad` are
    /// left at 0 (the forces and moments are the same, bit for bit).
    #[inline(always)]
    pub fn evaluate_with<const ANGLES: bool>(
        &self,
        v_air_b_mps: &Vector3<f64>,
        omega_air_b_radps: &Vector3<f64>,
        density_kgpm3: f64,
        speed_of_sound_mps: f64,
        cg_from_nose_m: f64,
        power_on: bool,
    ) -> AeroOutput {
        let (u, v, w) = (v_air_b_mps.x, v_air_b_mps.y, v_air_b_mps.z);
        let airspeed = v_air_b_mps.norm();
        // eq. 3.48-3.49
        let (alpha, beta) = if ANGLES {
            (w.atan2(u), v.atan2(u))
        } else {
            (0.0, 0.0)
        };
        let mach = airspeed / speed_of_sound_mps;
        // eq. 3.55-3.57: q = 1/2 rho v_air^2
        let qbar = 0.5 * density_kgpm3 * airspeed * airspeed;
        let mut out = AeroOutput {
            alpha_rad: alpha,
            beta_rad: beta,
            airspeed_mps: airspeed,
            mach,
            qbar_pa: qbar,
            ..Default::default()
        };
        if airspeed <= 0.0 {
            return out;
        }
        let qs = qbar * self.s_ref_m2;
        let (sa, sb) = (w / airspeed, v / airspeed);
        let mut f = Vector3::zeros();
        let mut m = Vector3::zeros();
        match &self.drag {
            // eq. 3.55, 3.58: the axial force A opposes the flow along the body axis, scaled by
            // u/V so that it turns round smoothly when the vehicle flies tail first (a rocket
            // falling backwards after apogee); the angle terms use the angle between the flow
            // and the axis line, so they stay small tail first too.
            Drag::Constant {
                ca0,
                ca_alpha,
                ca_beta,
            } => {
                // Nose first, these are |alpha| and |beta| (atan2(., |u|) = atan2(., u)).
                // Otherwise atan(|w| / |u|) = |atan2(w, |u|)|, half the cost of `atan2`.
                let (a_axis, b_axis) = if ANGLES && u.is_sign_positive() {
                    (alpha.abs(), beta.abs())
                } else if u != 0.0 {
                    let inv_u = 1.0 / u.abs();
                    ((w.abs() * inv_u).atan(), (v.abs() * inv_u).atan())
                } else {
                    (w.atan2(0.0).abs(), v.atan2(0.0).abs())
                };
                f.x -= (ca0 + ca_alpha * a_axis + ca_beta * b_axis) * qs * (u / airspeed);
            }
            Drag::MachTable {
                power_on: on,
                power_off: off,
            } => {
                let cd = if power_on { on.cd(mach) } else { off.cd(mach) };
                f.x -= cd * qs * (u / airspeed);
            }
            // D = q S C_D opposite to the air-relative velocity.
            Drag::AlongVelocity { cd } => f -= v_air_b_mps * (cd * qs / airspeed),
        }
        match &self.lift {
            Lift::None => {}
            // eq. 3.56-3.57, 3.59-3.62: F = [., C_Y_beta beta, -C_N_alpha alpha] q S at the c.p.
            Lift::Constant {
                cn_alpha,
                cy_beta,
                cp_from_nose_m,
            } => {
                let fl = Vector3::new(0.0, cy_beta * sb * qs, -cn_alpha * sa * qs);
                f += fl;
                if let Some(xcp) = cp_from_nose_m {
                    let r_cp = Vector3::new(cg_from_nose_m - xcp, 0.0, 0.0);
                    m += r_cp.cross(&fl);
                }
            }
            Lift::Components(parts) => {
                for &(cn, xcp) in parts {
                    let r = Vector3::new(cg_from_nose_m - xcp, 0.0, 0.0);
                    let vl = v_air_b_mps + omega_air_b_radps.cross(&r);
                    let vn = vl.norm();
                    if vn <= 0.0 {
                        continue;
                    }
                    let k = cn * qs / vn;
                    let fl = Vector3::new(0.0, -k * vl.y, -k * vl.z);
                    f += fl;
                    m += r.cross(&fl);
                }
            }
        }
        let ql = qs * self.l_ref_m;
        if let Some((cm_alpha, cn_beta)) = self.static_moment {
            // eq. 3.64-3.65, 3.67-3.68 restoring terms (standard signs)
            m.y += cm_alpha * sa * ql;
            m.z += cn_beta * sb * ql;
        }
        if let Some(d) = &self.damping {
            let (p, q, r) = (
                omega_air_b_radps.x,
                omega_air_b_radps.y,
                omega_air_b_radps.z,
            );
            match d.form {
                // eq. 3.63-3.68 with dimensionless rates (ERRATA), moment arm per axis
                DampingForm::Dimensionless => {
                    let v2 = 2.0 * airspeed.max(d.min_airspeed_mps);
                    m.x += d.clp * (p * d.l_roll_m / v2) * qs * d.l_roll_m;
                    m.y += d.cmq * (q * d.l_pitch_m / v2) * qs * d.l_pitch_m;
                    m.z += d.cnr * (r * d.l_yaw_m / v2) * qs * d.l_yaw_m;
                }
                // eq. 3.66-3.68 as printed: raw rates (rad/s) times l
                DampingForm::Raw => {
                    m.x += d.clp * p * ql;
                    m.y += d.cmq * q * ql;
                    m.z += d.cnr * r * ql;
                }
            }
        }
        out.force_b_n = f;
        out.moment_b_nm = m;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rocket(lift: Lift) -> Aero {
        Aero {
            s_ref_m2: 0.01,
            l_ref_m: 2.0,
            drag: Drag::Constant {
                ca0: 0.4,
                ca_alpha: 0.1,
                ca_beta: 0.1,
            },
            lift,
            static_moment: None,
            damping: None,
        }
    }

    #[test]
    fn alpha_and_beta_signs() {
        let a = rocket(Lift::None);
        let o = a.evaluate(
            &Vector3::new(40.0, 0.0, 2.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.alpha_rad > 0.0 && (o.alpha_rad - (2.0f64 / 40.0).atan()).abs() < 1e-15);
        let o = a.evaluate(
            &Vector3::new(40.0, 3.0, 0.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.beta_rad > 0.0 && o.alpha_rad == 0.0);
        assert!(o.force_b_n.x < 0.0, "axial force points backward");
    }

    #[test]
    fn normal_and_side_force_oppose_the_cross_flow_and_restore_with_cp_aft() {
        let a = rocket(Lift::Constant {
            cn_alpha: 2.0,
            cy_beta: -2.0,
            cp_from_nose_m: Some(1.5),
        });
        // c.g. at 1.0 m from the nose, c.p. 0.5 m behind it.
        let o = a.evaluate(
            &Vector3::new(40.0, 0.0, 2.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(
            o.force_b_n.z < 0.0,
            "alpha > 0 gives an upward (-z) normal force"
        );
        assert!(o.moment_b_nm.y < 0.0, "and a nose-down moment");
        let o = a.evaluate(
            &Vector3::new(40.0, 3.0, 0.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.force_b_n.y < 0.0, "beta > 0 gives a -y side force");
        assert!(
            o.moment_b_nm.z > 0.0,
            "and a nose-right (+r) moment toward the wind"
        );
    }

    #[test]
    fn static_coefficients_restore_and_damping_damps() {
        let mut a = rocket(Lift::None);
        a.static_moment = Some((-0.01, 0.01));
        a.damping = Some(Damping {
            form: DampingForm::Dimensionless,
            clp: -0.3,
            cmq: -0.3,
            cnr: -0.3,
            l_roll_m: 0.11,
            l_pitch_m: 2.0,
            l_yaw_m: 2.0,
            min_airspeed_mps: 0.15,
        });
        let o = a.evaluate(
            &Vector3::new(40.0, 1.0, 2.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.moment_b_nm.y < 0.0 && o.moment_b_nm.z > 0.0);
        let w = Vector3::new(1.0, 0.5, -0.7);
        let o = a.evaluate(&Vector3::new(40.0, 0.0, 0.0), &w, 1.2, 340.0, 1.0, false);
        // every damping moment opposes its rate
        for i in 0..3 {
            assert!(o.moment_b_nm[i] * w[i] < 0.0, "axis {i}");
        }
        // dimensionless roll damping: L = clp (p d / 2V) q S d
        let expect = -0.3 * (1.0 * 0.11 / 80.0) * (0.5 * 1.2 * 1600.0 * 0.01) * 0.11;
        assert!((o.moment_b_nm.x - expect).abs() < 1e-15);
        let mut raw = a.clone();
        raw.damping.as_mut().unwrap().form = DampingForm::Raw;
        let o = raw.evaluate(&Vector3::new(40.0, 0.0, 0.0), &w, 1.2, 340.0, 1.0, false);
        let expect = -0.3 * 1.0 * (0.5 * 1.2 * 1600.0 * 0.01) * 2.0;
        assert!((o.moment_b_nm.x - expect).abs() < 1e-12);
    }

    #[test]
    fn component_lift_damps_pitch_through_the_local_flow() {
        // One fin set 1 m behind the c.g.: a nose-up rate q > 0 moves the tail down (+z),
        // the tail sees air from below... the local normal force gives a nose-down moment.
        let a = rocket(Lift::Components(vec![(4.0, 2.0)]));
        let o = a.evaluate(
            &Vector3::new(40.0, 0.0, 0.0),
            &Vector3::new(0.0, 0.5, 0.0),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.moment_b_nm.y < 0.0);
        let o = a.evaluate(
            &Vector3::new(40.0, 0.0, 0.0),
            &Vector3::new(0.0, 0.0, 0.5),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(o.moment_b_nm.z < 0.0);
    }

    #[test]
    fn axial_force_opposes_the_flow_when_flying_tail_first() {
        // A rocket falling tail first (u < 0) must be slowed, not pushed, by its axial drag.
        let a = rocket(Lift::None);
        let fwd = a.evaluate(
            &Vector3::new(30.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        let back = a.evaluate(
            &Vector3::new(-30.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(fwd.force_b_n.x < 0.0 && back.force_b_n.x > 0.0);
        assert!(
            (fwd.force_b_n.x + back.force_b_n.x).abs() < 1e-12,
            "same magnitude both ways"
        );
        // broadside: no axial drag, only the angle terms' share scaled by u/V = 0
        let side = a.evaluate(
            &Vector3::new(0.0, 0.0, 30.0),
            &Vector3::zeros(),
            1.2,
            340.0,
            1.0,
            false,
        );
        assert!(side.force_b_n.x.abs() < 1e-12);
    }

    #[test]
    fn sphere_drag_is_along_the_airflow() {
        let a = Aero {
            s_ref_m2: 0.018241,
            l_ref_m: 0.1524,
            drag: Drag::AlongVelocity { cd: 0.1 },
            lift: Lift::None,
            static_moment: None,
            damping: None,
        };
        let v = Vector3::new(3.0, -4.0, 12.0);
        let o = a.evaluate(&v, &Vector3::zeros(), 1.0, 340.0, 0.0, false);
        let d = 0.5 * 169.0 * 0.018241 * 0.1;
        assert!((o.force_b_n + v / 13.0 * d).norm() < 1e-12);
        assert_eq!(o.moment_b_nm, Vector3::zeros());
        let o = a.evaluate(&Vector3::zeros(), &Vector3::zeros(), 1.0, 340.0, 0.0, false);
        assert_eq!(o.force_b_n, Vector3::zeros());
    }
}
