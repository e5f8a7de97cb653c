//! The vehicle file's `[uncertainty]` table: one distribution per uncertain input, drawn
//! per Monte Carlo run and applied to the vehicle and the site.
//!
//! ```toml
//! [uncertainty]
//! mass_kg = { dist = "normal", sd = 0.010 }             # mean: the nominal value
//! wind_speed_mps = { dist = "uniform", min = 0.0, max = 3.0 }
//! ```
use crate::model::propulsion::PropulsionConfig;
use crate::model::sim::SiteConfig;
use crate::model::vehicle::{toml_error, VehicleConfig};
use crate::model::wind::WindConfig;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

/// A distribution: normal (standard deviation, mean defaulting to the nominal value) or
/// uniform on [min, max].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum Dist {
    Normal {
        #[serde(default)]
        mean: Option<f64>,
        sd: f64,
    },
    Uniform {
        min: f64,
        max: f64,
    },
}

impl Dist {
    fn check(&self, key: &str) -> Result<(), String> {
        match *self {
            Dist::Normal { mean, sd } => {
                if !(sd.is_finite() && sd >= 0.0) || mean.is_some_and(|m| !m.is_finite()) {
                    return Err(format!(
                        "{key}: normal needs a finite sd >= 0 (and a finite mean), got sd = {sd}"
                    ));
                }
            }
            Dist::Uniform { min, max } => {
                if !(min.is_finite() && max.is_finite() && min <= max) {
                    return Err(format!(
                        "{key}: uniform needs finite min <= max, got [{min}, {max}]"
                    ));
                }
            }
        }
        Ok(())
    }

    /// One draw; `nominal` is the normal's mean when the file gives none.
    pub fn draw(&self, nominal: f64, rng: &mut impl Rng) -> f64 {
        match *self {
            Dist::Normal { mean, sd } => {
                let z: f64 = StandardNormal.sample(rng);
                mean.unwrap_or(nominal) + sd * z
            }
            Dist::Uniform { min, max } => min + (max - min) * rng.random::<f64>(),
        }
    }
}

/// `[uncertainty]`. Each key is optional; absent inputs stay at their nominal values.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyConfig {
    /// Dry mass (`structure.mass_kg`).
    pub mass_kg: Option<Dist>,
    /// Water volume (`propulsion.water_volume_m3`, water rockets).
    pub water_volume_m3: Option<Dist>,
    /// Tank pressure (`propulsion.initial_pressure_pa`, water rockets; the file's gauge or
    /// absolute sense).
    pub initial_pressure_pa: Option<Dist>,
    /// Drag scale (`aero.drag_scale`).
    pub drag_scale: Option<Dist>,
    /// Steady wind speed at the site (replaces the site's wind).
    pub wind_speed_mps: Option<Dist>,
    /// Direction the steady wind blows from, clockwise from north.
    pub wind_from_deg: Option<Dist>,
    /// Lateral c.g. offset, drawn for y and z independently (`structure.cg_offset_m`).
    pub cg_offset_m: Option<Dist>,
    /// Thrust misalignment, drawn for pitch and yaw independently
    /// (`structure.thrust_misalignment_deg`).
    pub thrust_misalignment_deg: Option<Dist>,
}

/// The drawn inputs' names, in draw order (the columns of `runs.csv`).
pub const INPUT_NAMES: [&str; 10] = [
    "mass_kg",
    "water_volume_m3",
    "initial_pressure_pa",
    "drag_scale",
    "wind_speed_mps",
    "wind_from_deg",
    "cg_offset_y_m",
    "cg_offset_z_m",
    "thrust_misalignment_pitch_deg",
    "thrust_misalignment_yaw_deg",
];

/// One run's drawn inputs (all ten; undeclared ones at their nominal values).
pub type Draw = [f64; 10];

#[derive(Deserialize)]
struct FileWithUncertainty {
    #[serde(default)]
    uncertainty: Option<UncertaintyConfig>,
}

impl UncertaintyConfig {
    /// The `[uncertainty]` table of a vehicle file's text; errors name the file, the key
    /// and the line. `None` when the file has none.
    pub fn from_vehicle_toml(text: &str, file: &str) -> Result<Option<UncertaintyConfig>, String> {
        let f: FileWithUncertainty =
            toml::from_str(text).map_err(|e| match toml_error(text, &e) {
                (k, r) if k.is_empty() => format!("{file}: {r}"),
                (k, r) => format!("{file}: key `{k}`: {r}"),
            })?;
        if let Some(u) = &f.uncertainty {
            u.check()
                .map_err(|e| format!("{file}: key `uncertainty.{e}"))?;
        }
        Ok(f.uncertainty)
    }

    fn entries(&self) -> [(&'static str, Option<Dist>); 8] {
        [
            ("mass_kg", self.mass_kg),
            ("water_volume_m3", self.water_volume_m3),
            ("initial_pressure_pa", self.initial_pressure_pa),
            ("drag_scale", self.drag_scale),
            ("wind_speed_mps", self.wind_speed_mps),
            ("wind_from_deg", self.wind_from_deg),
            ("cg_offset_m", self.cg_offset_m),
            ("thrust_misalignment_deg", self.thrust_misalignment_deg),
        ]
    }

    fn check(&self) -> Result<(), String> {
        for (k, d) in self.entries() {
            if let Some(d) = d {
                d.check(k).map_err(|e| e.replacen(": ", "`: ", 1))?;
            }
        }
        Ok(())
    }

    /// The names of the declared inputs.
    pub fn declared(&self) -> Vec<&'static str> {
        self.entries()
            .iter()
            .filter(|(_, d)| d.is_some())
            .map(|(k, _)| *k)
            .collect()
    }

    /// Check that the vehicle has what the declared inputs vary.
    pub fn check_applicable(&self, cfg: &VehicleConfig) -> Result<(), String> {
        let water = matches!(cfg.propulsion, PropulsionConfig::Water(_));
        for (k, d) in [
            ("water_volume_m3", self.water_volume_m3),
            ("initial_pressure_pa", self.initial_pressure_pa),
        ] {
            if d.is_some() && !water {
                return Err(format!(
                    "uncertainty.{k}`: only for a `type = \"water\"` propulsion"
                ));
            }
        }
        Ok(())
    }

    /// Draw all inputs in the fixed order of [`INPUT_NAMES`]; the undeclared ones keep
    /// their nominal values and use no random numbers.
    pub fn draw(&self, cfg: &VehicleConfig, site: &SiteConfig, rng: &mut impl Rng) -> Draw {
        let n = nominal(cfg, site);
        let mut out = n;
        let mut take = |i: usize, d: Option<Dist>, out: &mut Draw| {
            if let Some(d) = d {
                out[i] = d.draw(n[i], rng);
            }
        };
        take(0, self.mass_kg, &mut out);
        take(1, self.water_volume_m3, &mut out);
        take(2, self.initial_pressure_pa, &mut out);
        take(3, self.drag_scale, &mut out);
        take(4, self.wind_speed_mps, &mut out);
        take(5, self.wind_from_deg, &mut out);
        take(6, self.cg_offset_m, &mut out);
        take(7, self.cg_offset_m, &mut out);
        take(8, self.thrust_misalignment_deg, &mut out);
        take(9, self.thrust_misalignment_deg, &mut out);
        out
    }
}

/// The nominal values of the inputs (the normal's default means).
pub fn nominal(cfg: &VehicleConfig, site: &SiteConfig) -> Draw {
    let (water, pressure) = match &cfg.propulsion {
        PropulsionConfig::Water(w) => (w.water_volume_m3, w.initial_pressure_pa),
        _ => (0.0, 0.0),
    };
    let (speed, from) = match &site.wind {
        WindConfig::Steady {
            speed_mps: Some(s),
            from_deg,
            ned_mps: None,
        } => (*s, from_deg.unwrap_or(0.0)),
        _ => (0.0, 0.0),
    };
    let s = &cfg.structure;
    [
        s.mass_kg,
        water,
        pressure,
        cfg.aero.drag_scale,
        speed,
        from,
        s.cg_offset_m[0],
        s.cg_offset_m[1],
        s.thrust_misalignment_deg[0],
        s.thrust_misalignment_deg[1],
    ]
}

/// Apply a draw to copies of the vehicle file and the site.
pub fn apply(
    u: &UncertaintyConfig,
    d: &Draw,
    cfg: &VehicleConfig,
    site: &SiteConfig,
) -> (VehicleConfig, SiteConfig) {
    let mut c = cfg.clone();
    let mut s = site.clone();
    c.structure.mass_kg = d[0];
    if let PropulsionConfig::Water(w) = &mut c.propulsion {
        w.water_volume_m3 = d[1];
        w.initial_pressure_pa = d[2];
    }
    c.aero.drag_scale = d[3];
    c.structure.cg_offset_m = [d[6], d[7]];
    c.structure.thrust_misalignment_deg = [d[8], d[9]];
    if u.wind_speed_mps.is_some() || u.wind_from_deg.is_some() {
        s.wind = WindConfig::Steady {
            speed_mps: Some(d[4].max(0.0)),
            from_deg: Some(d[5]),
            ned_mps: None,
        };
    }
    (c, s)
}

#[cfg(test)]
mod tests;
