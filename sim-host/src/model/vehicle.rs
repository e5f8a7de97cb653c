//! The vehicle: its TOML schema, the checked form the model uses, and its mass properties.
//!
//! Stations are measured along the body axis from the nose tip, positive toward the tail
//! (`*_from_nose_m`); the body frame's origin is the current c.g., so a station `s` sits at
//! body `x = cg_from_nose_m - s`.
use super::aero::{Aero, AeroConfig};
use super::fins::{Fins, FinsConfig};
use super::propulsion::{MassProps, PropState, Propulsion, PropulsionConfig};
use super::recovery::{Recovery, RecoveryConfig};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A vehicle file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Built-in site this vehicle flies from when the run names none.
    #[serde(default)]
    pub default_site: Option<String>,
    pub structure: StructureConfig,
    pub propulsion: PropulsionConfig,
    pub aero: AeroConfig,
    #[serde(default)]
    pub fins: Option<FinsConfig>,
    #[serde(default)]
    pub tvc: Option<TvcConfig>,
    /// `[recovery]`: the parachute (model/recovery.rs); without it the vehicle falls freely.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery: Option<RecoveryConfig>,
    /// Sensor error models for HIL runs; the model does not read them (see `sensors`).
    #[serde(default)]
    pub sensors: Option<toml::Value>,
    /// Uncertain inputs for Monte Carlo (`sim-host montecarlo`, `analysis::uncertainty`);
    /// the model does not read them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<toml::Value>,
}

/// `[structure]`: the dry vehicle (everything but propellant, water and tank air).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureConfig {
    pub mass_kg: f64,
    pub cg_from_nose_m: f64,
    /// Principal moments about the dry c.g.: [J11 (roll, x), J22 (pitch, y), J33 (yaw, z)].
    pub inertia_kgm2: [f64; 3],
    /// Products of inertia [J12, J13, J23] (the tensor's off-diagonal entries), default 0.
    #[serde(default)]
    pub products_of_inertia_kgm2: [f64; 3],
    pub length_m: f64,
    pub diameter_m: f64,
    /// Where the IMU sits (for the accelerometer's lever arm); default: the dry c.g.
    #[serde(default)]
    pub imu_from_nose_m: Option<f64>,
    /// Forward (upper) rail button: the vehicle leaves the rail when it passes the rail's
    /// end. Without it the vehicle is guided until its tail has moved the rail's length.
    #[serde(default)]
    pub rail_button_from_nose_m: Option<f64>,
    /// Lateral offset of the dry c.g. off the body axis, body [y, z] (the "uneven mass"):
    /// thrust, aerodynamic and fin forces acting on the axis then have a moment about the
    /// c.g. Default [0, 0].
    #[serde(default, skip_serializing_if = "is_zero2")]
    pub cg_offset_m: [f64; 2],
    /// Fixed thrust-axis misalignment [pitch d_theta, yaw d_psi] in degrees, the signs of the
    /// TVC angles (eq. 3.72): a positive pitch pushes the tail toward +z and pitches the nose
    /// up. Default [0, 0].
    #[serde(default, skip_serializing_if = "is_zero2")]
    pub thrust_misalignment_deg: [f64; 2],
}

fn is_zero2(v: &[f64; 2]) -> bool {
    *v == [0.0, 0.0]
}

/// `[tvc]`: gimballed nozzle (eq. 3.72-3.73).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TvcConfig {
    pub gimbal_from_nose_m: f64,
    pub max_deflection_deg: f64,
}

/// The checked thrust-vector control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tvc {
    pub gimbal_from_nose_m: f64,
    pub max_deflection_rad: f64,
}

/// The checked vehicle the model flies.
#[derive(Clone, Debug)]
pub struct Vehicle {
    pub name: String,
    pub description: String,
    pub default_site: Option<String>,
    pub dry: MassProps,
    pub length_m: f64,
    pub diameter_m: f64,
    pub imu_from_nose_m: f64,
    pub rail_button_from_nose_m: Option<f64>,
    /// The dry c.g.'s lateral offset off the body axis, body [y, z].
    pub dry_cg_offset_yz_m: [f64; 2],
    /// Fixed thrust misalignment [d_theta (pitch), d_psi (yaw)].
    pub thrust_misalignment_rad: [f64; 2],
    pub propulsion: Propulsion,
    pub aero: Aero,
    pub fins: Option<Fins>,
    pub tvc: Option<Tvc>,
    /// The parachute, if the vehicle carries one.
    pub recovery: Option<Recovery>,
    /// The vehicle file's `[sensors]` table, passed through unread.
    pub sensors: Option<toml::Value>,
}

/// A vehicle-file error: which file, which key, why.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub key: String,
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file, self.reason)
        } else {
            write!(f, "{}: key `{}`: {}", self.file, self.key, self.reason)
        }
    }
}

impl std::error::Error for ConfigError {}

/// Built-in vehicle presets: (name, TOML text).
pub const PRESETS: &[(&str, &str)] = &[
    ("elektron-1", include_str!("../../presets/elektron-1.toml")),
    (
        "elektron-1-thesis",
        include_str!("../../presets/elektron-1-thesis.toml"),
    ),
    ("falcon9-ft", include_str!("../../presets/falcon9-ft.toml")),
    ("calisto", include_str!("../../presets/calisto.toml")),
];

/// Data files the presets refer to, embedded so a preset needs no files on disk.
pub const PRESET_FILES: &[(&str, &str)] = &[
    (
        "data/calisto/powerOnDragCurve.csv",
        include_str!("../../presets/data/calisto/powerOnDragCurve.csv"),
    ),
    (
        "data/calisto/powerOffDragCurve.csv",
        include_str!("../../presets/data/calisto/powerOffDragCurve.csv"),
    ),
    (
        "data/calisto/Cesaroni_M1670.eng",
        include_str!("../../presets/data/calisto/Cesaroni_M1670.eng"),
    ),
];

/// The TOML text of a preset.
pub fn preset_text(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Where a TOML parse error points: (dotted key, "line N: message"). The key is the
/// `[table]` / `[[array]]` header the error is under (with the array index), the `key = ...`
/// at the start of the error's line, and the field an "unknown field" / "missing field"
/// message names.
pub(crate) fn toml_error(text: &str, e: &toml::de::Error) -> (String, String) {
    let msg = e.message().trim().replace('\n', "; ");
    let Some(span) = e.span() else {
        return (String::new(), msg);
    };
    let bytes = text.as_bytes();
    let pos = span.start.min(bytes.len());
    let line_no = bytes[..pos].iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = bytes[..pos]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let line_end = bytes[pos..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |i| pos + i);
    // Both ends sit next to a '\n' (or at the ends of the text): char boundaries.
    let line = text[line_start..line_end].trim();
    let mut parts: Vec<String> = Vec::new();
    let header = text[..line_end]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['));
    if let Some(h) = header {
        let array = h.starts_with("[[");
        let name = h
            .trim_start_matches('[')
            .split(']')
            .next()
            .unwrap_or("")
            .trim();
        if !name.is_empty() {
            if array {
                let n = text[..line_end]
                    .lines()
                    .filter(|l| {
                        let l = l.trim();
                        l.starts_with("[[")
                            && l.trim_start_matches('[').split(']').next().map(str::trim)
                                == Some(name)
                    })
                    .count();
                parts.push(format!("{name}[{}]", n.saturating_sub(1)));
            } else {
                parts.push(name.to_string());
            }
        }
    }
    if !line.starts_with('[') {
        if let Some((k, _)) = line.split_once('=') {
            let k = k.trim();
            if !k.is_empty() && !k.contains(char::is_whitespace) && !k.starts_with('#') {
                parts.push(k.to_string());
            }
        }
    }
    for prefix in ["unknown field `", "missing field `"] {
        if let Some(rest) = msg.strip_prefix(prefix) {
            if let Some(field) = rest.split('`').next() {
                if parts.last().map(String::as_str) != Some(field) {
                    parts.push(field.to_string());
                }
            }
        }
    }
    (parts.join("."), format!("line {line_no}: {msg}"))
}

/// Read a file a vehicle file names: relative to `base_dir`, or from the embedded preset
/// data when `base_dir` is `None`.
pub fn read_vehicle_file(base_dir: Option<&Path>, name: &str) -> Result<String, String> {
    match base_dir {
        Some(dir) => std::fs::read_to_string(dir.join(name))
            .map_err(|e| format!("cannot read {}: {e}", dir.join(name).display())),
        None => PRESET_FILES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| t.to_string())
            .ok_or_else(|| format!("no embedded file {name}")),
    }
}

fn split_key(reason: &str) -> (String, String) {
    // Sub-model errors are "key: reason"; keep the key separate for the message.
    match reason.split_once(": ") {
        Some((k, r)) if !k.contains(' ') || k.starts_with("geometry.") => {
            (k.to_string(), r.to_string())
        }
        _ => (String::new(), reason.to_string()),
    }
}

impl Vehicle {
    /// Load a preset by name or a TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Vehicle, ConfigError> {
        if let Some(text) = preset_text(name_or_path) {
            return Self::from_toml(text, &format!("preset {name_or_path}"), None);
        }
        let path = Path::new(name_or_path);
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: name_or_path.to_string(),
            key: String::new(),
            reason: if preset_text(name_or_path).is_none() && !path.exists() {
                format!(
                    "not a preset ({}) and not a readable file: {e}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                )
            } else {
                e.to_string()
            },
        })?;
        Self::from_toml(
            &text,
            name_or_path,
            Some(path.parent().unwrap_or(Path::new(".")).to_path_buf()),
        )
    }

    /// Parse and check a vehicle file. Files it names are read relative to `base_dir`, or
    /// from the embedded preset data when `base_dir` is `None`.
    pub fn from_toml(
        text: &str,
        file: &str,
        base_dir: Option<PathBuf>,
    ) -> Result<Vehicle, ConfigError> {
        let cfg: VehicleConfig = toml::from_str(text).map_err(|e| {
            let (key, reason) = toml_error(text, &e);
            ConfigError {
                file: file.to_string(),
                key,
                reason,
            }
        })?;
        let mut read = |name: &str| read_vehicle_file(base_dir.as_deref(), name);
        Self::from_config(&cfg, &mut read).map_err(|(section, reason)| {
            let (k, r) = split_key(&reason);
            ConfigError {
                file: file.to_string(),
                key: if k.is_empty() {
                    section
                } else if k.starts_with(&format!("{section}.")) {
                    k
                } else {
                    format!("{section}.{k}")
                },
                reason: r,
            }
        })
    }

    /// Check a parsed config; errors are (section, "key: reason").
    pub fn from_config(
        cfg: &VehicleConfig,
        read: &mut dyn FnMut(&str) -> Result<String, String>,
    ) -> Result<Vehicle, (String, String)> {
        let s = &cfg.structure;
        let st = |r: String| ("structure".to_string(), r);
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{k}: must be > 0, got {v}"))
            }
        };
        pos("mass_kg", s.mass_kg).map_err(st)?;
        pos("length_m", s.length_m).map_err(st)?;
        pos("diameter_m", s.diameter_m).map_err(st)?;
        // Stations lie on the body: from the nose tip (0) to the tail (length_m).
        let on_body = |k: &str, v: f64| {
            if v.is_finite() && (0.0..=s.length_m).contains(&v) {
                Ok(v)
            } else {
                Err(format!(
                    "{k}: must be on the body, in [0, length_m = {}], got {v}",
                    s.length_m
                ))
            }
        };
        on_body("cg_from_nose_m", s.cg_from_nose_m).map_err(st)?;
        if let Some(x) = s.imu_from_nose_m {
            on_body("imu_from_nose_m", x).map_err(st)?;
        }
        if let Some(x) = s.rail_button_from_nose_m {
            on_body("rail_button_from_nose_m", x).map_err(st)?;
        }
        if let Some(f) = &cfg.fins {
            on_body("station_from_nose_m", f.station_from_nose_m)
                .map_err(|e| ("fins".to_string(), e))?;
        }
        for (i, e) in s.cg_offset_m.iter().enumerate() {
            if !(e.is_finite() && e.abs() < 0.5 * s.diameter_m) {
                return Err(st(format!(
                    "cg_offset_m[{i}]: must lie inside the body (|offset| < diameter_m / 2 = {}), got {e}",
                    0.5 * s.diameter_m
                )));
            }
        }
        for (i, a) in s.thrust_misalignment_deg.iter().enumerate() {
            if !(a.is_finite() && a.abs() < 45.0) {
                return Err(st(format!(
                    "thrust_misalignment_deg[{i}]: must be a finite angle below 45 deg, got {a}"
                )));
            }
        }
        for (i, j) in s.inertia_kgm2.iter().enumerate() {
            pos(&format!("inertia_kgm2[{i}]"), *j).map_err(st)?;
        }
        let [j11, j22, j33] = s.inertia_kgm2;
        let [j12, j13, j23] = s.products_of_inertia_kgm2;
        let inertia = Matrix3::new(j11, j12, j13, j12, j22, j23, j13, j23, j33);
        // A physical tensor is positive definite and obeys the triangle inequalities.
        if inertia.cholesky().is_none() || j11 > j22 + j33 || j22 > j11 + j33 || j33 > j11 + j22 {
            return Err(st("inertia_kgm2: not a physical inertia tensor (needs positive definite, each moment <= sum of the other two)".into()));
        }
        let eng_text = match &cfg.propulsion {
            PropulsionConfig::ThrustCurve(c) => match &c.eng_file {
                Some(f) => Some(
                    read(f).map_err(|e| ("propulsion".to_string(), format!("eng_file: {e}")))?,
                ),
                None => None,
            },
            _ => None,
        };
        let propulsion = Propulsion::from_config(&cfg.propulsion, eng_text.as_deref())
            .map_err(|e| ("propulsion".to_string(), e))?;
        let aero = Aero::from_config(&cfg.aero, read).map_err(|e| ("aero".to_string(), e))?;
        let fins = match &cfg.fins {
            Some(f) => Some(Fins::from_config(f).map_err(|e| ("fins".to_string(), e))?),
            None => None,
        };
        let tvc = match &cfg.tvc {
            Some(t) => {
                if !t.gimbal_from_nose_m.is_finite() {
                    return Err(("tvc".into(), "gimbal_from_nose_m: must be finite".into()));
                }
                if !(t.max_deflection_deg.is_finite()
                    && t.max_deflection_deg >= 0.0
                    && t.max_deflection_deg < 90.0)
                {
                    return Err((
                        "tvc".into(),
                        format!(
                            "max_deflection_deg: must be in [0, 90), got {}",
                            t.max_deflection_deg
                        ),
                    ));
                }
                Some(Tvc {
                    gimbal_from_nose_m: t.gimbal_from_nose_m,
                    max_deflection_rad: t.max_deflection_deg.to_radians(),
                })
            }
            None => None,
        };
        let recovery = match &cfg.recovery {
            Some(r) => Some(
                Recovery::from_config(r, s.length_m).map_err(|e| ("recovery".to_string(), e))?,
            ),
            None => None,
        };
        Ok(Vehicle {
            name: cfg.name.clone(),
            description: cfg.description.clone(),
            default_site: cfg.default_site.clone(),
            rail_button_from_nose_m: s.rail_button_from_nose_m,
            dry_cg_offset_yz_m: s.cg_offset_m,
            thrust_misalignment_rad: s.thrust_misalignment_deg.map(f64::to_radians),
            dry: MassProps {
                mass_kg: s.mass_kg,
                cg_from_nose_m: s.cg_from_nose_m,
                inertia_kgm2: inertia,
            },
            length_m: s.length_m,
            diameter_m: s.diameter_m,
            imu_from_nose_m: s.imu_from_nose_m.unwrap_or(s.cg_from_nose_m),
            propulsion,
            aero,
            fins,
            tvc,
            recovery,
            sensors: cfg.sensors.clone(),
        })
    }

    /// The lateral c.g. offset's extra parallel-axis inertia and its rate, for a propellant of
    /// mass `m_p` on the axis at station `x_p` (rates `dm_p`, `dx_p`).
    fn lateral_offset_inertia(
        &self,
        m_p: f64,
        x_p: f64,
        dm_p: f64,
        dx_p: f64,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let d = &self.dry;
        let [ey, ez] = self.dry_cg_offset_yz_m;
        let m = d.mass_kg + m_p;
        // Positions in body axes from the nose tip (x = -station), and the total c.g.
        let p_d = Vector3::new(-d.cg_from_nose_m, ey, ez);
        let p_p = Vector3::new(-x_p, 0.0, 0.0);
        let p = (p_d * d.mass_kg + p_p * m_p) / m;
        let dp_p = Vector3::new(-dx_p, 0.0, 0.0);
        let dp = (p_p * dm_p + dp_p * m_p - p * dm_p) / m;
        // |r|^2 I - r r^T and its rate.
        let t = |r: &Vector3<f64>| Matrix3::identity() * r.norm_squared() - r * r.transpose();
        let dt = |r: &Vector3<f64>, dr: &Vector3<f64>| {
            Matrix3::identity() * (2.0 * r.dot(dr)) - dr * r.transpose() - r * dr.transpose()
        };
        let full = t(&p_d) * d.mass_kg + t(&p_p) * m_p - t(&p) * m;
        let d_full = t(&p_p) * dm_p + dt(&p_p, &dp_p) * m_p - t(&p) * dm_p - dt(&p, &dp) * m;
        // The axial-only version (what `mass_props` already added).
        let ax = |v: &Vector3<f64>| Vector3::new(v.x, 0.0, 0.0);
        let axial = t(&ax(&p_d)) * d.mass_kg + t(&p_p) * m_p - t(&ax(&p)) * m;
        let d_axial =
            t(&p_p) * dm_p + dt(&p_p, &dp_p) * m_p - t(&ax(&p)) * dm_p - dt(&ax(&p), &ax(&dp)) * m;
        (full - axial, d_full - d_axial)
    }

    /// The total c.g.'s lateral offset off the body axis, body [y, z], for a total mass
    /// `mass_kg` (the propellant sits on the axis).
    #[inline]
    pub fn cg_offset_yz_m(&self, mass_kg: f64) -> [f64; 2] {
        let k = self.dry.mass_kg / mass_kg;
        [
            k * self.dry_cg_offset_yz_m[0],
            k * self.dry_cg_offset_yz_m[1],
        ]
    }

    /// Total mass properties about the current c.g. and the rate of the inertia tensor
    /// (for the J_dot omega term), from the propellant state and its derivative.
    #[inline(always)]
    pub fn mass_props(&self, prop: &PropState, d_prop: &PropState) -> (MassProps, Matrix3<f64>) {
        let (p, (dm_p, dx_p, dj_p)) = self.propulsion.propellant_mass_props_and_rate(prop, d_prop);
        let d = &self.dry;
        let m = d.mass_kg + p.mass_kg;
        let inv_m = 1.0 / m;
        let x_cg = (d.mass_kg * d.cg_from_nose_m + p.mass_kg * p.cg_from_nose_m) * inv_m;
        // Parallel-axis shift along x: J += m dx^2 diag(0, 1, 1).
        let shift = d.mass_kg * d.cg_from_nose_m.powi(2) + p.mass_kg * p.cg_from_nose_m.powi(2)
            - m * x_cg * x_cg;
        let mut j = d.inertia_kgm2 + p.inertia_kgm2;
        j[(1, 1)] += shift;
        j[(2, 2)] += shift;
        // d/dt of the same expression (the dry part is constant).
        let dm = dm_p;
        let dx_cg = (dm_p * p.cg_from_nose_m + p.mass_kg * dx_p - dm * x_cg) * inv_m;
        let d_shift = dm_p * p.cg_from_nose_m.powi(2) + 2.0 * p.mass_kg * p.cg_from_nose_m * dx_p
            - dm * x_cg * x_cg
            - 2.0 * m * x_cg * dx_cg;
        let mut j_dot = dj_p;
        j_dot[(1, 1)] += d_shift;
        j_dot[(2, 2)] += d_shift;
        if self.dry_cg_offset_yz_m != [0.0, 0.0] {
            // The lateral offset's part of the parallel-axis theorem (the axial part is above):
            // sum_i m_i (|d_i|^2 I - d_i d_i^T) over dry and propellant, d_i from the total
            // c.g., minus the axial-only terms already added.
            let (jl, djl) = self.lateral_offset_inertia(p.mass_kg, p.cg_from_nose_m, dm_p, dx_p);
            j += jl;
            j_dot += djl;
        }
        (
            MassProps {
                mass_kg: m,
                cg_from_nose_m: x_cg,
                inertia_kgm2: j,
            },
            j_dot,
        )
    }
}
