//! Sensitivity of the poles (thesis 4.4.1): the linear model's eigenvalues against the
//! airspeed, a scale of the inertia tensor, or the pitch-moment coefficient C_Mp_alpha, and
//! the short-period approximation they are checked against.
use super::linear::{self, Mode13, Trim, TrimSpec};
use crate::model::aero::{DampingForm, Lift};
use crate::model::dynamics::Model;
use crate::model::sim::SiteConfig;

/// The swept parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    /// Trim airspeed, m/s.
    Speed,
    /// Factor on the dry structure's inertia tensor (the thesis varied J11, J22, J33
    /// proportionally).
    Inertia,
    /// Magnitude of the pitch-moment slope C_Mp_alpha (applied with the restoring sign,
    /// C_m_alpha = -value; the yaw slope stays as the vehicle has it).
    CmAlpha,
}

impl Param {
    pub fn name(&self) -> &'static str {
        match self {
            Param::Speed => "speed_mps",
            Param::Inertia => "inertia_scale",
            Param::CmAlpha => "cm_alpha",
        }
    }
}

/// `NAME=FROM:TO:COUNT`, e.g. `speed=100:800:15` (COUNT values, ends included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    pub param: Param,
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

impl Sweep {
    pub fn parse(s: &str) -> Result<Sweep, String> {
        let err = || {
            format!(
                "--sweep `{s}`: expected NAME=FROM:TO:COUNT with NAME speed, inertia or cm_alpha \
                 (e.g. speed=100:800:15)"
            )
        };
        let (name, range) = s.split_once('=').ok_or_else(err)?;
        let param = match name.trim() {
            "speed" => Param::Speed,
            "inertia" => Param::Inertia,
            "cm_alpha" => Param::CmAlpha,
            _ => return Err(err()),
        };
        let parts: Vec<&str> = range.split(':').collect();
        if parts.len() != 3 {
            return Err(err());
        }
        let from: f64 = parts[0].trim().parse().map_err(|_| err())?;
        let to: f64 = parts[1].trim().parse().map_err(|_| err())?;
        let count: usize = parts[2].trim().parse().map_err(|_| err())?;
        if !(from.is_finite() && to.is_finite() && from > 0.0 && to > 0.0) || count < 2 {
            return Err(format!(
                "--sweep `{s}`: FROM and TO must be > 0 and COUNT >= 2"
            ));
        }
        Ok(Sweep {
            param,
            from,
            to,
            count,
        })
    }

    /// The swept values, evenly spaced, ends included.
    pub fn values(&self) -> Vec<f64> {
        (0..self.count)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.count - 1) as f64)
            .collect()
    }
}

/// The poles at one value of the swept parameter.
#[derive(Clone, Debug)]
pub struct Point {
    pub value: f64,
    pub modes: Vec<Mode13>,
    /// The short-period approximation at the same trim (for comparison).
    pub theory: Option<ShortPeriod>,
}

/// Apply a parameter value to a model (and the trim's speed).
pub fn apply(
    model: &Model,
    base: &TrimSpec,
    p: Param,
    value: f64,
) -> Result<(Model, TrimSpec), String> {
    let mut m = model.clone();
    let mut spec = *base;
    match p {
        Param::Speed => spec.speed_mps = value,
        Param::Inertia => m.vehicle.dry.inertia_kgm2 *= value,
        Param::CmAlpha => match m.vehicle.aero.static_moment {
            Some((_, cn_beta)) => m.vehicle.aero.static_moment = Some((-value, cn_beta)),
            None => {
                return Err(format!(
                    "--sweep cm_alpha: vehicle {} has no [aero] static_moment coefficients (its \
                     restoring moment comes from the geometry); sweep speed or inertia instead",
                    m.vehicle.name
                ))
            }
        },
    }
    Ok((m, spec))
}

/// Linearise at every value of the sweep.
pub fn sweep(
    model: &Model,
    site: &SiteConfig,
    base: &TrimSpec,
    sw: &Sweep,
    rel_step: f64,
) -> Result<Vec<Point>, String> {
    sw.values()
        .into_iter()
        .map(|v| {
            let (m, spec) = apply(model, base, sw.param, v)?;
            let (t, _, modes) = linear::state_space(&m, site, &spec, rel_step)
                .map_err(|e| format!("{} = {v}: {e}", sw.param.name()))?;
            Ok(Point {
                value: v,
                modes,
                theory: short_period(&t).ok(),
            })
        })
        .collect()
}

/// The short-period approximation of the pitch plane at a trim:
/// s^2 - (Z_w + M_q) s + (Z_w M_q - M_alpha) = 0, with (per unit mass and inertia)
/// Z_w = -(N_alpha + T - A) / (m U) (the force across the path per unit w: the normal-force
/// slope, and thrust less drag turning with the body), M_q the pitch-damping derivative and
/// M_alpha the restoring moment slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShortPeriod {
    pub z_w_per_s: f64,
    pub m_q_per_s: f64,
    pub m_alpha_per_s2: f64,
    /// sqrt(Z_w M_q - M_alpha), rad/s.
    pub natural_frequency_radps: f64,
    pub damping_ratio: f64,
}

impl ShortPeriod {
    /// The pair's eigenvalue with im >= 0 (re, im); im = 0 when over-damped.
    pub fn pole(&self) -> (f64, f64) {
        let w = self.natural_frequency_radps;
        let z = self.damping_ratio;
        if z < 1.0 {
            (-z * w, w * (1.0 - z * z).sqrt())
        } else {
            (-z * w + w * (z * z - 1.0).sqrt(), 0.0)
        }
    }
}

/// The short-period derivatives of the trim's model (constant coefficients or Barrowman
/// components; the canards at zero deflection add nothing).
pub fn short_period(t: &Trim) -> Result<ShortPeriod, String> {
    let veh = &t.model.vehicle;
    let aero = &veh.aero;
    let u = t.spec.speed_mps;
    let qs = t.qbar_pa * aero.s_ref_m2;
    let ql = qs * aero.l_ref_m;
    let x_cg = t.cg_from_nose_m;
    let j = t.inertia_kgm2[1];
    let m = t.mass_kg;
    let (mut n_alpha, mut m_alpha, mut m_q) = (0.0, 0.0, 0.0);
    match &aero.lift {
        Lift::None => {}
        Lift::Constant {
            cn_alpha,
            cp_from_nose_m,
            ..
        } => {
            n_alpha += cn_alpha * qs;
            if let Some(xcp) = cp_from_nose_m {
                m_alpha += cn_alpha * qs * (x_cg - xcp);
            }
        }
        Lift::Components(parts) => {
            for &(cn, xcp) in parts {
                let r = x_cg - xcp;
                n_alpha += cn * qs;
                m_alpha += cn * qs * r;
                m_q -= cn * qs * r * r / u;
            }
        }
    }
    if let Some((cm_alpha, _)) = aero.static_moment {
        m_alpha += cm_alpha * ql;
    }
    if let Some(d) = &aero.damping {
        m_q += match d.form {
            DampingForm::Raw => d.cmq * ql,
            DampingForm::Dimensionless => {
                d.cmq * qs * d.l_pitch_m * d.l_pitch_m / (2.0 * u.max(d.min_airspeed_mps))
            }
        };
    }
    let axial = match &aero.drag {
        crate::model::aero::Drag::Constant { ca0, .. } => ca0 * qs,
        _ => 0.0,
    };
    let z_w = -(n_alpha + t.thrust_n - axial) / (m * u);
    let (m_q, m_alpha) = (m_q / j, m_alpha / j);
    let w2 = z_w * m_q - m_alpha;
    if w2.is_nan() || w2 <= 0.0 {
        return Err("no short-period oscillation: the static margin is not restoring".into());
    }
    let w = w2.sqrt();
    Ok(ShortPeriod {
        z_w_per_s: z_w,
        m_q_per_s: m_q,
        m_alpha_per_s2: m_alpha,
        natural_frequency_radps: w,
        damping_ratio: -(z_w + m_q) / (2.0 * w),
    })
}

/// The poles as CSV: `PARAM,mode,kind,motion,re_per_s,im_radps,natural_frequency_radps,
/// damping_ratio` (both members of a pair), then the short-period theory rows (mode
/// `theory`).
pub fn csv(param: Param, points: &[Point]) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "{},mode,kind,motion,re_per_s,im_radps,natural_frequency_radps,damping_ratio\n",
        param.name()
    );
    for p in points {
        for (i, m) in p.modes.iter().enumerate() {
            for sign in if m.im > 0.0 {
                &[1.0, -1.0][..]
            } else {
                &[1.0][..]
            } {
                let _ = writeln!(
                    s,
                    "{},{i},{},{},{},{},{},{}",
                    p.value,
                    m.kind,
                    m.motion,
                    m.re,
                    sign * m.im,
                    m.natural_frequency_radps(),
                    m.damping_ratio()
                );
            }
        }
        if let Some(th) = &p.theory {
            let (re, im) = th.pole();
            let _ = writeln!(
                s,
                "{},theory,short-period approximation,pitch,{re},{im},{},{}",
                p.value, th.natural_frequency_radps, th.damping_ratio
            );
        }
    }
    s
}

/// Write `poles_PARAM.csv` and the pole map `poles_PARAM.svg` / `.png` into `dir`; the map
/// shows the poles near the imaginary axis (oscillatory pairs, the pitch and yaw poles, any
/// unstable pole) and names the ones it leaves out (as the thesis' figures 4.10-4.12 did).
pub fn write_outputs(
    dir: &std::path::Path,
    vehicle: &str,
    sw: &Sweep,
    points: &[Point],
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let stem = dir.join(format!("poles_{}", sw.param.name()));
    let csv_path = stem.with_extension("csv");
    std::fs::write(&csv_path, csv(sw.param, points))
        .map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let mut files = vec![csv_path.display().to_string()];
    let shown = |m: &Mode13| {
        m.kind == "oscillatory pair"
            || m.re > 0.0
            || m.motion.contains("pitch")
            || m.motion.contains("yaw")
    };
    let (mut x0, mut x1, mut y1) = (0.0f64, 0.0f64, 0.0f64);
    for p in points {
        for m in p
            .modes
            .iter()
            .filter(|m| m.kind != "integrator" && m.kind != "quaternion norm")
        {
            if shown(m) {
                x0 = x0.min(m.re);
                x1 = x1.max(m.re);
                y1 = y1.max(m.im);
            }
        }
    }
    let span = (x1 - x0).max(y1).max(1e-3);
    let (x0, x1) = (x0 - 0.1 * span, x1 + 0.1 * span);
    let y1 = y1.max(0.1 * span) * 1.15;
    let mut omitted: Vec<String> = Vec::new();
    let mut pts = Vec::new();
    for p in points {
        let mut poles = Vec::new();
        for m in p
            .modes
            .iter()
            .filter(|m| m.kind != "integrator" && m.kind != "quaternion norm")
        {
            poles.push((m.re, m.im));
            if m.im > 0.0 {
                poles.push((m.re, -m.im));
            }
            if m.re < x0 && !omitted.iter().any(|o| o.starts_with(&m.motion)) {
                omitted.push(m.motion.clone());
            }
        }
        let theory = p
            .theory
            .map(|t| {
                let (re, im) = t.pole();
                vec![(re, im), (re, -im)]
            })
            .unwrap_or_default();
        pts.push((p.value, poles, theory));
    }
    let omitted = omitted
        .iter()
        .map(|m| {
            let res: Vec<f64> = points
                .iter()
                .flat_map(|p| {
                    p.modes
                        .iter()
                        .filter(|x| &x.motion == m && x.re < x0)
                        .map(|x| x.re)
                })
                .collect();
            let lo = res.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = res.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            format!("{m} poles {lo:.3}..{hi:.3} 1/s")
        })
        .collect::<Vec<_>>()
        .join(", ");
    let map = super::plots::PoleMap {
        title: format!("{vehicle}: poles against {}", sw.param.name()),
        param: sw.param.name().to_string(),
        points: pts,
        x_range: (x0, x1),
        y_range: (-y1, y1),
        omitted,
    };
    files.extend(crate::plotting::svg_and_png(&stem, (900, 640), &map)?);
    Ok(files)
}
