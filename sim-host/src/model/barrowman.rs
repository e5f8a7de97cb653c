//! Barrowman normal-force slopes and centre of pressure from the rocket's geometry, and
//! Mach-number tables of the drag coefficient.
//!
//! # Conventions
//! - SI units inside; every quantity carries its unit in its name.
//! - Stations lie along the rocket axis, measured from the NOSE TIP, positive toward the
//!   tail (`*_from_nose_m`). RocketPy's "tail_to_nose" coordinate `z` of a rocket whose
//!   nose tip sits at `z_tip` maps to the station `z_tip - z`.
//! - Every normal-force slope `cn_alpha_per_rad` is normalised by the reference area
//!   `pi d^2 / 4` of the body diameter `d` (= the nose base diameter).
//!
//! # Sources
//! - B66: J. S. Barrowman & J. A. Barrowman, "The theoretical prediction of the center of
//!   pressure", NARAM-8 R&D report, 1966: nose, conical transition and fin terms, and the
//!   fin-body interference factor `1 + R/(s + R)`.
//! - ORTD: S. Niskanen, "OpenRocket technical documentation" (2013), chapter "Aerodynamic
//!   properties of model rockets": the general body-component forms
//!   `CN_alpha = 2 (A(l) - A(0)) / A_ref` and `X = (l A(l) - V) / (A(l) - A(0))`, the
//!   subsonic single-fin form derived from Diederich's planform correlation (which is
//!   where the Mach number enters), and the fin-count efficiency for 5 to 8 fins.
//!
//! # Assumptions (those of Barrowman's method)
//! Small angle of attack, steady potential flow, rigid axisymmetric body, sharp nose tip,
//! flat-plate fins. Lift of cylindrical body tube sections is neglected: it is zero in
//! slender-body theory, and the Galejs/Hoerner cross-flow term OpenRocket adds
//! (`K A_plan / A_ref sin^2 alpha`) has zero slope at `alpha = 0`, so it would not change
//! `CN_alpha` at all; RocketPy neglects it too. Fin-fin and body-on-fin (`K_B(T)`)
//! interference beyond `K_T(B)` are neglected, as in B66 and ORTD.
//!
//! # Use by the dynamics
//! [`Barrowman::components`] gives each component's `(cn_alpha_per_rad, cp_from_nose_m)`
//! so the dynamics can evaluate each component's local angle of attack from the
//! air-relative velocity plus `omega x r` at that component's c.p. (which is what gives
//! pitch damping, as in RocketPy). The component normal force is
//! `N_i = q A_ref cn_alpha_i alpha_i`, with `A_ref` from [`Barrowman::reference_area_m2`].

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------
// Mach tables
// ---------------------------------------------------------------------------------------

/// A drag-coefficient curve `cd(Mach)`, linearly interpolated, held constant beyond its ends.
///
/// Constant extrapolation is what RocketPy does with its drag curves: its `Rocket` wraps
/// `power_off_drag`/`power_on_drag` in a `Function(..., interpolation="linear",
/// extrapolation="constant")`. Points are strictly increasing in Mach; there is at least
/// one point (a single point is a constant `cd`).
///
/// Deserialises from a list of `[mach, cd]` pairs, e.g. `cd = [[0.0, 0.45], [0.9, 0.6]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "Vec<[f64; 2]>")]
pub struct MachTable {
    mach: Vec<f64>,
    cd: Vec<f64>,
}

impl MachTable {
    /// The same table with every C_D multiplied by `k`.
    pub fn scaled(&self, k: f64) -> MachTable {
        MachTable {
            mach: self.mach.clone(),
            cd: self.cd.iter().map(|c| c * k).collect(),
        }
    }

    /// Table from `(mach, cd)` points; errors name the (1-based) point and the reason.
    pub fn from_points(points: &[(f64, f64)]) -> Result<Self, String> {
        let mut table = Self {
            mach: Vec::with_capacity(points.len()),
            cd: Vec::with_capacity(points.len()),
        };
        for (i, &(mach, cd)) in points.iter().enumerate() {
            table
                .push_checked(mach, cd, || format!("point {i}"))
                .map_err(|e| format!("point {}: {e}", i + 1))?;
        }
        table.finish()
    }

    /// Table from CSV text `mach,cd` (RocketPy/OpenRocket style): `#` starts a comment, blank
    /// lines are skipped, an optional header (both fields non-numeric) may be the first line.
    ///
    /// Errors name the 1-based line and the reason, e.g. `line 7: Mach 0.5 is not greater
    /// than Mach 0.5 on line 6 (Mach must be strictly increasing)`.
    pub fn parse_csv(text: &str) -> Result<Self, String> {
        let mut table = Self {
            mach: Vec::new(),
            cd: Vec::new(),
        };
        let mut seen_content = false;
        let mut last_data_line = 0;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let raw = if i == 0 {
                raw.trim_start_matches('\u{feff}')
            } else {
                raw
            };
            let line = match raw.find('#') {
                Some(p) => &raw[..p],
                None => raw,
            }
            .trim();
            if line.is_empty() {
                continue;
            }
            let first_content_line = !seen_content;
            seen_content = true;

            let mut fields = line.split(',').map(str::trim);
            let (mach_text, cd_text) = match (fields.next(), fields.next()) {
                (Some(m), Some(c)) if fields.next().is_none() => (m, c),
                _ => {
                    return Err(format!(
                        "line {line_no}: expected 2 comma-separated fields `mach,cd`, found {}",
                        line.split(',').count()
                    ))
                }
            };
            let (mach, cd) = match (mach_text.parse::<f64>(), cd_text.parse::<f64>()) {
                (Ok(m), Ok(c)) => (m, c),
                // A header such as `mach,cd` or `Mach Number,Drag Coefficient`.
                (Err(_), Err(_)) if first_content_line => continue,
                (Err(_), _) => {
                    return Err(format!(
                        "line {line_no}: Mach `{mach_text}` is not a number{}",
                        header_hint(first_content_line)
                    ))
                }
                (_, Err(_)) => {
                    return Err(format!(
                        "line {line_no}: cd `{cd_text}` is not a number{}",
                        header_hint(first_content_line)
                    ))
                }
            };
            table
                .push_checked(mach, cd, || format!("line {last_data_line}"))
                .map_err(|e| format!("line {line_no}: {e}"))?;
            last_data_line = line_no;
        }
        table.finish()
    }

    /// Drag coefficient at `mach`: linear interpolation, constant beyond the first/last point.
    ///
    /// No allocation: a binary search over the Mach column. A NaN Mach gives NaN.
    pub fn cd(&self, mach: f64) -> f64 {
        let n = self.mach.len();
        if mach.is_nan() {
            return f64::NAN;
        }
        if mach <= self.mach[0] {
            return self.cd[0];
        }
        if mach >= self.mach[n - 1] {
            return self.cd[n - 1];
        }
        // Here mach[0] < mach < mach[n-1], so n >= 2 and 1 <= hi <= n-1.
        let hi = self.mach.partition_point(|&m| m <= mach);
        let lo = hi - 1;
        let t = (mach - self.mach[lo]) / (self.mach[hi] - self.mach[lo]);
        self.cd[lo] + t * (self.cd[hi] - self.cd[lo])
    }

    /// The Mach column, strictly increasing.
    pub fn mach_values(&self) -> &[f64] {
        &self.mach
    }

    /// The cd column, one value per Mach value.
    pub fn cd_values(&self) -> &[f64] {
        &self.cd
    }

    fn push_checked(
        &mut self,
        mach: f64,
        cd: f64,
        previous: impl Fn() -> String,
    ) -> Result<(), String> {
        if !mach.is_finite() || mach < 0.0 {
            return Err(format!("Mach {mach} must be a finite number >= 0"));
        }
        if !cd.is_finite() || cd < 0.0 {
            return Err(format!("cd {cd} must be a finite number >= 0"));
        }
        if let Some(&prev) = self.mach.last() {
            if mach <= prev {
                return Err(format!(
                    "Mach {mach} is not greater than Mach {prev} on {} \
                     (Mach must be strictly increasing)",
                    previous()
                ));
            }
        }
        self.mach.push(mach);
        self.cd.push(cd);
        Ok(())
    }

    fn finish(self) -> Result<Self, String> {
        if self.mach.is_empty() {
            Err("no data: a Mach table needs at least one `mach,cd` point".to_string())
        } else {
            Ok(self)
        }
    }
}

fn header_hint(first_content_line: bool) -> &'static str {
    if first_content_line {
        ""
    } else {
        " (a header is allowed only as the first non-comment line)"
    }
}

impl TryFrom<Vec<[f64; 2]>> for MachTable {
    type Error = String;

    fn try_from(points: Vec<[f64; 2]>) -> Result<Self, String> {
        let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p[0], p[1])).collect();
        Self::from_points(&pairs)
    }
}

// ---------------------------------------------------------------------------------------
// Geometry configuration
// ---------------------------------------------------------------------------------------

/// Key prefix used in error messages: the geometry lives at `[aero.geometry]`.
const KEY: &str = "aero.geometry";

/// Highest Mach number at which the subsonic compressibility correction is evaluated.
///
/// Above it (transonic) the fins' value at this Mach number is held: the subsonic
/// Prandtl-Glauert form diverges toward Mach 1 and Barrowman's subsonic method does not
/// cover the transonic range (ORTD, "Velocity regions": subsonic is about M < 0.8).
pub const PRANDTL_GLAUERT_MAX_MACH: f64 = 0.8;

/// `[aero.geometry]`: the rocket's outer shape, as Barrowman's method needs it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// Body (and nose base) diameter; also the reference diameter, `A_ref = pi d^2 / 4`.
    pub body_diameter_m: f64,
    /// The nose cone, its tip at station 0.
    pub nose: NoseConfig,
    /// Conical shoulders and boattails, any number, in any order (`[[aero.geometry.transitions]]`).
    #[serde(default)]
    pub transitions: Vec<TransitionConfig>,
    /// Trapezoidal fin sets, any number (`[[aero.geometry.fins]]`).
    #[serde(default)]
    pub fins: Vec<FinSetConfig>,
}

/// Nose-cone profile; the c.p. fraction of each is listed at [`nose_cp_fraction`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoseShape {
    /// Cone, `r = R x/L`.
    #[serde(alias = "cone")]
    Conical,
    /// Tangent ogive of the given length and base radius.
    #[serde(alias = "tangent_ogive", alias = "tangent")]
    Ogive,
    /// Half ellipsoid, `r = R sqrt(1 - (1 - x/L)^2)`.
    #[serde(alias = "ellipsoid")]
    Elliptical,
    /// Paraboloid of revolution, `r = R sqrt(x/L)` (the model-rocketry "parabolic" nose, c.p.
    /// at L/2 as in RocketPy). OpenRocket's "parabolic series" is [`NoseShape::ParabolicSeries`].
    Parabolic,
    /// OpenRocket's parabolic series, `r = R (2x/L - K (x/L)^2) / (2 - K)`, with `parabolic_k = K`.
    ParabolicSeries,
    /// Power series, `r = R (x/L)^n`, with `power = n` in (0, 1].
    #[serde(alias = "power_series", alias = "powerseries")]
    Power,
    /// Haack series with C = 0 (LD-Haack, von Karman ogive).
    #[serde(alias = "vonkarman", alias = "ld_haack")]
    VonKarman,
    /// Haack series with C = 1/3 (LV-Haack).
    #[serde(alias = "lvhaack")]
    LvHaack,
    /// Haack series with `haack_c = C` in [0, 2/3].
    Haack,
}

/// `aero.geometry.nose`: shape and length; the nose base diameter is `body_diameter_m`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NoseConfig {
    /// Profile shape.
    pub shape: NoseShape,
    /// Length from the tip (station 0) to the base.
    pub length_m: f64,
    /// Exponent `n` for `shape = "power"` only.
    #[serde(default)]
    pub power: Option<f64>,
    /// Haack parameter `C` for `shape = "haack"` only.
    #[serde(default)]
    pub haack_c: Option<f64>,
    /// Parabolic-series parameter `K` for `shape = "parabolic_series"` only.
    #[serde(default)]
    pub parabolic_k: Option<f64>,
}

/// `[[aero.geometry.transitions]]`: a conical shoulder (growing) or boattail (shrinking).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionConfig {
    /// Station of the transition's fore end.
    pub top_from_nose_m: f64,
    /// Axial length.
    pub length_m: f64,
    /// Diameter at the fore end; must match the body ahead of it.
    pub fore_diameter_m: f64,
    /// Diameter at the aft end (0 allowed: a cone closing to a point).
    pub aft_diameter_m: f64,
}

/// `[[aero.geometry.fins]]`: a set of identical trapezoidal fins (tip chord parallel to the body).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FinSetConfig {
    /// Number of fins, 3 to 8, evenly spaced around the body.
    pub count: u32,
    /// Root chord (along the body).
    pub root_chord_m: f64,
    /// Tip chord (0 for a triangular fin).
    pub tip_chord_m: f64,
    /// Exposed span, from the body surface to the tip (Barrowman's semispan `s`).
    pub span_m: f64,
    /// Axial distance from the root leading edge to the tip leading edge (Barrowman's `X_R`).
    ///
    /// Default: from `sweep_angle_deg`, else 0. NOTE: RocketPy's default is different,
    /// `root_chord - tip_chord` (trailing edge perpendicular to the body); give it
    /// explicitly when copying a RocketPy rocket.
    #[serde(default)]
    pub sweep_length_m: Option<f64>,
    /// Leading-edge sweep angle from the body normal; `sweep_length = span tan(angle)`.
    #[serde(default)]
    pub sweep_angle_deg: Option<f64>,
    /// Station of the root chord's leading edge.
    pub leading_edge_from_nose_m: f64,
}

// ---------------------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------------------

/// Which part of the rocket a [`Component`] is; `index` is the position in the config list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentKind {
    /// The nose cone.
    Nose,
    /// `aero.geometry.transitions[index]`.
    Transition {
        /// Index in the config list.
        index: usize,
    },
    /// `aero.geometry.fins[index]`.
    Fins {
        /// Index in the config list.
        index: usize,
    },
}

/// One component's normal-force slope (incompressible) and centre of pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// What the component is.
    pub kind: ComponentKind,
    /// Normal-force slope at Mach 0, per radian, on `A_ref = pi d^2 / 4`.
    pub cn_alpha_per_rad: f64,
    /// Station of the component's centre of pressure.
    pub cp_from_nose_m: f64,
    fin_lift: Option<FinLift>,
}

/// Fin-set slope in the form `CN_alpha(beta) = numerator / (1 + sqrt(1 + (beta q)^2))`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FinLift {
    /// `K_T(B) * efficiency(N) * 4 N (s/d)^2`.
    numerator: f64,
    /// `2 l_m / (C_r + C_t)`.
    q: f64,
}

impl FinLift {
    /// K_T(B) 4N (s/d)^2 / (1 + sqrt(1 + (beta 2 l_m/(C_r+C_t))^2)): B66 at beta = 1, ORTD form.
    fn cn_alpha_per_rad(&self, beta: f64) -> f64 {
        let bq = beta * self.q;
        self.numerator / (1.0 + (1.0 + bq * bq).sqrt())
    }
}

impl Component {
    /// Slope at `mach`: fins by [`compressibility_beta`] inside the root (ORTD); bodies unchanged.
    ///
    /// Body components keep their Mach-0 value: slender-body `CN_alpha = 2 dA/A_ref` does not
    /// depend on Mach number at subsonic speeds (ORTD keeps it constant). (RocketPy divides
    /// its tail's slope by beta; at Mach 0 that makes no difference.)
    pub fn cn_alpha_at_mach(&self, mach: f64) -> f64 {
        match self.fin_lift {
            Some(fin) => fin.cn_alpha_per_rad(compressibility_beta(mach)),
            None => self.cn_alpha_per_rad,
        }
    }
}

/// Prandtl-Glauert factor beta = sqrt(1 - M^2), with M clamped to [0, PRANDTL_GLAUERT_MAX_MACH].
pub fn compressibility_beta(mach: f64) -> f64 {
    let m = mach.clamp(0.0, PRANDTL_GLAUERT_MAX_MACH);
    (1.0 - m * m).sqrt()
}

/// The Barrowman result: per-component slopes and c.p.s, and their totals.
#[derive(Debug, Clone, PartialEq)]
pub struct Barrowman {
    reference_diameter_m: f64,
    pairs: Vec<(f64, f64)>,
    details: Vec<Component>,
    cn_alpha_per_rad: f64,
    cp_from_nose_m: f64,
}

impl Barrowman {
    /// Per component `(cn_alpha_per_rad, cp_from_nose_m)`: nose, transitions, fins (config order).
    pub fn components(&self) -> &[(f64, f64)] {
        &self.pairs
    }

    /// The same components with their kind, in the same order as [`Barrowman::components`].
    pub fn component_details(&self) -> &[Component] {
        &self.details
    }

    /// Total CN_alpha = sum of the component slopes (B66; ORTD moment sum), per radian.
    pub fn cn_alpha_per_rad(&self) -> f64 {
        self.cn_alpha_per_rad
    }

    /// Total c.p. X = sum(CN_alpha_i X_i) / sum(CN_alpha_i) (B66; ORTD moment sum).
    pub fn cp_from_nose_m(&self) -> f64 {
        self.cp_from_nose_m
    }

    /// Total CN_alpha at `mach`, fins corrected as in [`Component::cn_alpha_at_mach`].
    ///
    /// Hook for a compressible model; the static values are the incompressible ones. The
    /// correction is Barrowman's/Diederich's: beta multiplies `2 l_m / (C_r + C_t)` inside
    /// the square root. A plain `1/beta` factor on the fins' slope would be wrong for
    /// low-aspect-ratio fins: `1/beta` is the 2-D airfoil correction, and finite fins feel
    /// it much less (Calisto's fins at Mach 0.8: +16 %, not +67 %). This is what OpenRocket
    /// and RocketPy do. Mach is clamped to [0, [`PRANDTL_GLAUERT_MAX_MACH`]].
    pub fn cn_alpha_at_mach(&self, mach: f64) -> f64 {
        self.details.iter().map(|c| c.cn_alpha_at_mach(mach)).sum()
    }

    /// Total c.p. at `mach` from the Mach-corrected slopes (the component c.p.s are held fixed).
    ///
    /// ORTD moves the fin c.p. aft of the quarter MAC above Mach 0.5; that is not modelled.
    pub fn cp_from_nose_at_mach_m(&self, mach: f64) -> f64 {
        let (sum_cn, sum_moment) = self.details.iter().fold((0.0, 0.0), |(n, m), c| {
            let cn = c.cn_alpha_at_mach(mach);
            (n + cn, m + cn * c.cp_from_nose_m)
        });
        sum_moment / sum_cn
    }

    /// Static margin (X_cp - X_cg) / d in calibers; positive is stable.
    pub fn static_margin_calibers(&self, cg_from_nose_m: f64) -> f64 {
        (self.cp_from_nose_m - cg_from_nose_m) / self.reference_diameter_m
    }

    /// Reference diameter d (the body diameter).
    pub fn reference_diameter_m(&self) -> f64 {
        self.reference_diameter_m
    }

    /// Reference area A_ref = pi d^2 / 4 on which every slope here is normalised.
    pub fn reference_area_m2(&self) -> f64 {
        PI * self.reference_diameter_m * self.reference_diameter_m / 4.0
    }
}

// ---------------------------------------------------------------------------------------
// The method
// ---------------------------------------------------------------------------------------

/// Barrowman's method: nose + transitions + fin sets; body tube lift neglected (B66, ORTD).
pub fn barrowman(geom: &GeometryConfig) -> Result<Barrowman, String> {
    let d = geom.body_diameter_m;
    positive(d, "body_diameter_m")?;

    let mut details = Vec::with_capacity(1 + geom.transitions.len() + geom.fins.len());

    // Nose.
    let nose = &geom.nose;
    positive(nose.length_m, "nose.length_m")?;
    let fraction = nose_cp_fraction(nose, d)?;
    details.push(Component {
        kind: ComponentKind::Nose,
        cn_alpha_per_rad: NOSE_CN_ALPHA_PER_RAD,
        cp_from_nose_m: fraction * nose.length_m,
        fin_lift: None,
    });

    // Transitions, checked in station order for overlap and continuity of the profile.
    for (i, t) in geom.transitions.iter().enumerate() {
        let key = |field: &str| format!("transitions[{i}].{field}");
        finite(t.top_from_nose_m, &key("top_from_nose_m"))?;
        positive(t.length_m, &key("length_m"))?;
        non_negative(t.fore_diameter_m, &key("fore_diameter_m"))?;
        non_negative(t.aft_diameter_m, &key("aft_diameter_m"))?;
        if t.fore_diameter_m == 0.0 && t.aft_diameter_m == 0.0 {
            return Err(format!(
                "{KEY}.{}: fore and aft diameters are both 0",
                key("aft_diameter_m")
            ));
        }
        if t.top_from_nose_m < nose.length_m - STATION_TOLERANCE_M {
            return Err(format!(
                "{KEY}.{}: {} m is inside the nose (which ends at {} m)",
                key("top_from_nose_m"),
                t.top_from_nose_m,
                nose.length_m
            ));
        }
    }
    let order = transitions_in_station_order(&geom.transitions);
    let mut diameter_ahead_m = d;
    let mut end_ahead: Option<(usize, f64)> = None;
    for &i in &order {
        let t = &geom.transitions[i];
        if let Some((j, end_m)) = end_ahead {
            if t.top_from_nose_m < end_m - STATION_TOLERANCE_M {
                return Err(format!(
                    "{KEY}.transitions[{i}].top_from_nose_m: {} m overlaps transitions[{j}], \
                     which ends at {end_m} m",
                    t.top_from_nose_m
                ));
            }
        }
        if (t.fore_diameter_m - diameter_ahead_m).abs() > DIAMETER_REL_TOLERANCE * d {
            return Err(format!(
                "{KEY}.transitions[{i}].fore_diameter_m: {} m does not match the body \
                 diameter ahead of it, {diameter_ahead_m} m (diameters, not radii)",
                t.fore_diameter_m
            ));
        }
        diameter_ahead_m = t.aft_diameter_m;
        end_ahead = Some((i, t.top_from_nose_m + t.length_m));
    }
    for (i, t) in geom.transitions.iter().enumerate() {
        details.push(Component {
            kind: ComponentKind::Transition { index: i },
            cn_alpha_per_rad: transition_cn_alpha_per_rad(t.fore_diameter_m, t.aft_diameter_m, d),
            cp_from_nose_m: t.top_from_nose_m
                + transition_cp_offset_m(t.length_m, t.fore_diameter_m, t.aft_diameter_m),
            fin_lift: None,
        });
    }

    // Fin sets.
    for (i, f) in geom.fins.iter().enumerate() {
        let key = |field: &str| format!("fins[{i}].{field}");
        if !(MIN_FIN_COUNT..=MAX_FIN_COUNT).contains(&f.count) {
            return Err(format!(
                "{KEY}.{}: must be {MIN_FIN_COUNT} to {MAX_FIN_COUNT} (got {}); Barrowman's \
                 fin-set form needs an axisymmetric set of 3 or more fins",
                key("count"),
                f.count
            ));
        }
        positive(f.root_chord_m, &key("root_chord_m"))?;
        non_negative(f.tip_chord_m, &key("tip_chord_m"))?;
        positive(f.span_m, &key("span_m"))?;
        non_negative(f.leading_edge_from_nose_m, &key("leading_edge_from_nose_m"))?;
        let sweep_m = match (f.sweep_length_m, f.sweep_angle_deg) {
            (Some(_), Some(_)) => {
                return Err(format!(
                    "{KEY}.{}: give either sweep_length_m or sweep_angle_deg, not both",
                    key("sweep_angle_deg")
                ))
            }
            (Some(len), None) => {
                finite(len, &key("sweep_length_m"))?;
                len
            }
            (None, Some(deg)) => {
                if !(deg.is_finite() && deg.abs() < 90.0) {
                    return Err(format!(
                        "{KEY}.{}: must be strictly between -90 and 90 (got {deg})",
                        key("sweep_angle_deg")
                    ));
                }
                f.span_m * deg.to_radians().tan()
            }
            (None, None) => 0.0,
        };
        let root_mid_m = f.leading_edge_from_nose_m + 0.5 * f.root_chord_m;
        let body_radius_m = 0.5 * body_diameter_at_m(geom, &order, root_mid_m);
        let fin_lift = fin_set_lift(
            f.count,
            f.root_chord_m,
            f.tip_chord_m,
            f.span_m,
            sweep_m,
            body_radius_m,
            d,
        );
        details.push(Component {
            kind: ComponentKind::Fins { index: i },
            cn_alpha_per_rad: fin_lift.cn_alpha_per_rad(1.0),
            cp_from_nose_m: f.leading_edge_from_nose_m
                + fin_cp_offset_m(f.root_chord_m, f.tip_chord_m, sweep_m),
            fin_lift: Some(fin_lift),
        });
    }

    let cn_alpha_per_rad: f64 = details.iter().map(|c| c.cn_alpha_per_rad).sum();
    if cn_alpha_per_rad.is_nan() || cn_alpha_per_rad <= 0.0 {
        return Err(format!(
            "{KEY}: total CN_alpha is {cn_alpha_per_rad} per rad (<= 0), so the centre of \
             pressure is undefined; the transitions cancel the nose (add fins?)"
        ));
    }
    let cp_from_nose_m = details
        .iter()
        .map(|c| c.cn_alpha_per_rad * c.cp_from_nose_m)
        .sum::<f64>()
        / cn_alpha_per_rad;
    Ok(Barrowman {
        reference_diameter_m: d,
        pairs: details
            .iter()
            .map(|c| (c.cn_alpha_per_rad, c.cp_from_nose_m))
            .collect(),
        details,
        cn_alpha_per_rad,
        cp_from_nose_m,
    })
}

/// Nose CN_alpha = 2 for any shape (B66 nose term; ORTD 2 (A(L) - A(0)) / A_ref with A(L) = A_ref).
pub const NOSE_CN_ALPHA_PER_RAD: f64 = 2.0;

const MIN_FIN_COUNT: u32 = 3;
const MAX_FIN_COUNT: u32 = 8;
/// Stations closer than this count as touching (transitions back to back, etc.).
const STATION_TOLERANCE_M: f64 = 1e-6;
/// A transition's fore diameter may differ from the body ahead by this fraction of `d`.
const DIAMETER_REL_TOLERANCE: f64 = 5e-3;

/// Nose c.p. as a fraction of its length, k = 1 - V/(A_base L) (ORTD X = (L A(L) - V)/A(L)).
///
/// Per shape, from that formula with the shape's exact volume:
/// - conical: 2/3 (B66 "X_N = 0.666 L_N"; V = A L/3).
/// - ogive (tangent): from the tangent-ogive volume, about 0.46 L at ordinary fineness;
///   it tends to 7/15 = 0.4667 as the fineness grows, which is B66's "X_N = 0.466 L_N"
///   (integrated numerically, as OpenRocket does; RocketPy uses the closed form).
/// - elliptical: 1/3 (V = 2/3 A L; RocketPy's 1/3).
/// - parabolic (paraboloid r ~ sqrt(x)): 1/2 (V = A L/2; RocketPy's 0.5).
/// - parabolic series K: 1 - (4/3 - K + K^2/5)/(2 - K)^2 (K = 1 gives 7/15).
/// - power n: 2n/(2n + 1) (V = A L/(2n + 1); RocketPy's form).
/// - von Karman (Haack C = 0): 1/2 (V = A L/2; RocketPy's 0.5).
/// - LV-Haack (C = 1/3): 7/16 = 0.4375; Haack C: 1/2 - 3C/16 (V/(A L) = 1/2 + 3C/16).
///   (RocketPy 1.x puts "lvhaack" at 0.563 L, which is V/(A L), not 1 - V/(A L).)
pub fn nose_cp_fraction(nose: &NoseConfig, body_diameter_m: f64) -> Result<f64, String> {
    let unused = |value: Option<f64>, field: &str, used: bool, shape: &str| match value {
        Some(_) if !used => Err(format!(
            "{KEY}.nose.{field}: only used with shape = \"{shape}\""
        )),
        _ => Ok(()),
    };
    unused(nose.power, "power", nose.shape == NoseShape::Power, "power")?;
    unused(
        nose.haack_c,
        "haack_c",
        nose.shape == NoseShape::Haack,
        "haack",
    )?;
    unused(
        nose.parabolic_k,
        "parabolic_k",
        nose.shape == NoseShape::ParabolicSeries,
        "parabolic_series",
    )?;
    let required = |value: Option<f64>, field: &str, shape: &str| -> Result<f64, String> {
        value.ok_or_else(|| format!("{KEY}.nose.{field}: required with shape = \"{shape}\""))
    };

    let fraction = match nose.shape {
        NoseShape::Conical => 2.0 / 3.0,
        NoseShape::Ogive => tangent_ogive_cp_fraction(nose.length_m, 0.5 * body_diameter_m),
        NoseShape::Elliptical => 1.0 / 3.0,
        NoseShape::Parabolic => 0.5,
        NoseShape::ParabolicSeries => {
            let k = required(nose.parabolic_k, "parabolic_k", "parabolic_series")?;
            if !(0.0..=1.0).contains(&k) {
                return Err(format!(
                    "{KEY}.nose.parabolic_k: must be in [0, 1] (got {k})"
                ));
            }
            1.0 - (4.0 / 3.0 - k + k * k / 5.0) / ((2.0 - k) * (2.0 - k))
        }
        NoseShape::Power => {
            let n = required(nose.power, "power", "power")?;
            if n.is_nan() || n <= 0.0 || n > 1.0 {
                return Err(format!("{KEY}.nose.power: must be in (0, 1] (got {n})"));
            }
            2.0 * n / (2.0 * n + 1.0)
        }
        NoseShape::VonKarman => haack_cp_fraction(0.0),
        NoseShape::LvHaack => haack_cp_fraction(1.0 / 3.0),
        NoseShape::Haack => {
            let c = required(nose.haack_c, "haack_c", "haack")?;
            if !(0.0..=2.0 / 3.0).contains(&c) {
                return Err(format!(
                    "{KEY}.nose.haack_c: must be in [0, 2/3] (got {c}); \
                     larger C bulges past the base"
                ));
            }
            haack_cp_fraction(c)
        }
    };
    Ok(fraction)
}

/// Tangent-ogive c.p. fraction 1 - V/(A L) (ORTD), V integrated along the profile.
///
/// The closed form `V = pi (L rho^2 - L^3/3 - (rho - R) rho^2 asin(L/rho))` (RocketPy's)
/// cancels catastrophically at high fineness, so the volume is integrated (composite
/// Simpson, 1024 intervals, error far below 1e-9 of L) from the cancellation-free radius
/// `r(u) = R - u^2 / (rho + sqrt(rho^2 - u^2))`, `u` measured forward from the base,
/// `rho = (R^2 + L^2) / (2R)` the ogive radius; OpenRocket also integrates numerically.
fn tangent_ogive_cp_fraction(length_m: f64, base_radius_m: f64) -> f64 {
    const INTERVALS: usize = 1024;
    let (l, r) = (length_m, base_radius_m);
    let rho = (r * r + l * l) / (2.0 * r);
    let area_over_pi = |u: f64| {
        let y = r - u * u / (rho + (rho * rho - u * u).max(0.0).sqrt());
        y * y
    };
    let h = l / INTERVALS as f64;
    let inner: f64 = (1..INTERVALS)
        .map(|i| area_over_pi(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    let volume_over_pi = (area_over_pi(0.0) + inner + area_over_pi(l)) * h / 3.0;
    1.0 - volume_over_pi / (r * r * l)
}

/// Haack-series c.p. fraction 1/2 - 3C/16 (from ORTD X = L - V/A with V/(A L) = 1/2 + 3C/16).
fn haack_cp_fraction(c: f64) -> f64 {
    0.5 - 3.0 * c / 16.0
}

/// Transition CN_alpha = 2 ((d_aft/d)^2 - (d_fore/d)^2) (B66 conical transition term).
pub fn transition_cn_alpha_per_rad(fore_diameter_m: f64, aft_diameter_m: f64, d_m: f64) -> f64 {
    let fore = fore_diameter_m / d_m;
    let aft = aft_diameter_m / d_m;
    2.0 * (aft * aft - fore * fore)
}

/// Transition c.p. behind its top: (L/3)(1 + (1 - d_f/d_a)/(1 - (d_f/d_a)^2)) (B66).
///
/// Written as (L/3)(1 + d_a/(d_a + d_f)), which is the same expression without the 0/0 of a
/// cylinder (d_f = d_a) or the division by a zero aft diameter.
pub fn transition_cp_offset_m(length_m: f64, fore_diameter_m: f64, aft_diameter_m: f64) -> f64 {
    length_m / 3.0 * (1.0 + aft_diameter_m / (aft_diameter_m + fore_diameter_m))
}

/// Fin c.p. aft of root LE, X_R/3 (Cr+2Ct)/(Cr+Ct) + (Cr+Ct - Cr Ct/(Cr+Ct))/6 (B66 fin term).
pub fn fin_cp_offset_m(root_chord_m: f64, tip_chord_m: f64, sweep_length_m: f64) -> f64 {
    let (cr, ct) = (root_chord_m, tip_chord_m);
    let sum = cr + ct;
    sweep_length_m / 3.0 * (cr + 2.0 * ct) / sum + (sum - cr * ct / sum) / 6.0
}

/// Fin set (1 + R/(s+R)) eta_N 4N (s/d)^2 / (1 + sqrt(1 + (2 l_m/(Cr+Ct))^2)) (B66; eta_N: ORTD).
///
/// `l_m` is the length of the mid-chord line, from the root's mid-chord to the tip's.
/// `eta_N` is 1 for 3 and 4 fins (B66) and OpenRocket's fin-fin interference efficiency
/// for more (0.948, 0.913, 0.854, 0.810 for 5 to 8 fins; ORTD from MIL-HDBK-762).
fn fin_set_lift(
    count: u32,
    root_chord_m: f64,
    tip_chord_m: f64,
    span_m: f64,
    sweep_length_m: f64,
    body_radius_m: f64,
    d_m: f64,
) -> FinLift {
    let efficiency = match count {
        5 => 0.948,
        6 => 0.913,
        7 => 0.854,
        8 => 0.810,
        _ => 1.0,
    };
    let n = f64::from(count);
    let mid_chord_dx_m = sweep_length_m + 0.5 * tip_chord_m - 0.5 * root_chord_m;
    let mid_chord_length_m = span_m.hypot(mid_chord_dx_m);
    let interference = 1.0 + body_radius_m / (span_m + body_radius_m);
    let s_over_d = span_m / d_m;
    FinLift {
        numerator: interference * efficiency * 4.0 * n * s_over_d * s_over_d,
        q: 2.0 * mid_chord_length_m / (root_chord_m + tip_chord_m),
    }
}

fn transitions_in_station_order(transitions: &[TransitionConfig]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..transitions.len()).collect();
    order.sort_by(|&a, &b| {
        transitions[a]
            .top_from_nose_m
            .total_cmp(&transitions[b].top_from_nose_m)
    });
    order
}

/// Body diameter at a station: the body diameter, changed linearly along each transition.
///
/// Used for the fin-body interference radius `R` at a fin set's root mid-chord, so fins
/// behind a shoulder see the wider body.
fn body_diameter_at_m(geom: &GeometryConfig, order: &[usize], station_m: f64) -> f64 {
    let mut diameter_m = geom.body_diameter_m;
    for &i in order {
        let t = &geom.transitions[i];
        let end_m = t.top_from_nose_m + t.length_m;
        if station_m >= end_m {
            diameter_m = t.aft_diameter_m;
        } else {
            if station_m > t.top_from_nose_m {
                let u = (station_m - t.top_from_nose_m) / t.length_m;
                diameter_m = t.fore_diameter_m + u * (t.aft_diameter_m - t.fore_diameter_m);
            }
            break;
        }
    }
    diameter_m
}

fn finite(value: f64, key: &str) -> Result<(), String> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "{KEY}.{key}: must be a finite number (got {value})"
        ))
    }
}

fn positive(value: f64, key: &str) -> Result<(), String> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(format!("{KEY}.{key}: must be > 0 (got {value})"))
    }
}

fn non_negative(value: f64, key: &str) -> Result<(), String> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(format!("{KEY}.{key}: must be >= 0 (got {value})"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CALISTO_POWER_ON_CSV: &str =
        include_str!("../../tests/data/rocketpy-calisto/powerOnDragCurve.csv");

    fn close(actual: f64, expected: f64, tol: f64, what: &str) {
        assert!(
            (actual - expected).abs() <= tol,
            "{what}: got {actual}, expected {expected} +- {tol}"
        );
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Root {
        aero: Aero,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Aero {
        geometry: GeometryConfig,
    }

    fn parse_geometry(text: &str) -> Result<GeometryConfig, String> {
        toml::from_str::<Root>(text)
            .map(|r| r.aero.geometry)
            .map_err(|e| e.to_string())
    }

    fn nose_only(shape: NoseShape, length_m: f64) -> NoseConfig {
        NoseConfig {
            shape,
            length_m,
            power: None,
            haack_c: None,
            parabolic_k: None,
        }
    }

    // ----- Mach tables ---------------------------------------------------------------

    #[test]
    fn calisto_power_on_drag_curve_interpolates_and_holds_its_ends() {
        let table = MachTable::parse_csv(CALISTO_POWER_ON_CSV).unwrap();
        // The file has 200 points, Mach 0.01 to 2.00 in steps of 0.01, no header.
        assert_eq!(table.mach_values().len(), 200);
        // Values read from the file by hand.
        close(table.cd(0.30), 0.381505764, 1e-12, "file point Mach 0.30");
        close(table.cd(1.00), 0.627445662, 1e-12, "file point Mach 1.00");
        close(
            table.cd(0.305),
            0.5 * (0.381505764 + 0.38112576),
            1e-12,
            "midway Mach 0.30 .. 0.31",
        );
        close(
            table.cd(0.855),
            0.5 * (0.429033915 + 0.434619667),
            1e-12,
            "midway Mach 0.85 .. 0.86",
        );
        close(
            table.cd(0.9325),
            0.486455115 + 0.25 * (0.506596622 - 0.486455115),
            1e-12,
            "a quarter of the way Mach 0.93 .. 0.94",
        );
        // Constant extrapolation, like RocketPy's drag Function.
        close(table.cd(0.0), 0.333865758, 1e-12, "below the first point");
        close(table.cd(0.005), 0.333865758, 1e-12, "below the first point");
        close(table.cd(2.0), 0.511890654, 1e-12, "last point");
        close(table.cd(3.5), 0.511890654, 1e-12, "beyond the last point");
        assert!(table.cd(f64::NAN).is_nan());
    }

    #[test]
    fn mach_table_accepts_header_comments_blank_lines_and_crlf() {
        let text = "\u{feff}# exported drag curve\r\nMach Number, Drag Coefficient\r\n\r\n\
                    0.0, 0.50 # subsonic\r\n  0.5 ,0.52\r\n# more\r\n1.0,0.80\r\n";
        let table = MachTable::parse_csv(text).unwrap();
        assert_eq!(table.mach_values(), &[0.0, 0.5, 1.0]);
        assert_eq!(table.cd_values(), &[0.50, 0.52, 0.80]);
        close(table.cd(0.75), 0.66, 1e-12, "interpolated");
        let single = MachTable::parse_csv("mach,cd\n0.3,0.45\n").unwrap();
        assert_eq!(single.cd(0.0), 0.45);
        assert_eq!(single.cd(5.0), 0.45);
    }

    #[test]
    fn mach_table_errors_name_the_line_and_the_reason() {
        let err = |text: &str| MachTable::parse_csv(text).unwrap_err();
        assert!(err("").contains("at least one"), "{}", err(""));
        assert!(err("# only a comment\nmach,cd\n").contains("at least one"));
        let e = err("0.1,0.4\n0.2,0.41\n0.2,0.42\n");
        assert!(
            e.starts_with("line 3:") && e.contains("strictly increasing"),
            "{e}"
        );
        assert!(e.contains("line 2"), "{e}");
        let e = err("0.1,0.4\n\n0.05,0.41\n");
        assert!(
            e.starts_with("line 3:") && e.contains("strictly increasing"),
            "{e}"
        );
        let e = err("0.1,0.4\n0.2\n");
        assert!(e.starts_with("line 2:") && e.contains("found 1"), "{e}");
        let e = err("0.1,0.4,7\n");
        assert!(e.starts_with("line 1:") && e.contains("found 3"), "{e}");
        let e = err("0.1,0.4\nmach,cd\n");
        assert!(
            e.starts_with("line 2:") && e.contains("first non-comment"),
            "{e}"
        );
        let e = err("0.1,abc\n");
        assert!(e.starts_with("line 1:") && e.contains("cd `abc`"), "{e}");
        let e = err("0.1,NaN\n");
        assert!(e.starts_with("line 1:") && e.contains("finite"), "{e}");
        let e = err("-0.1,0.4\n");
        assert!(e.starts_with("line 1:") && e.contains("Mach -0.1"), "{e}");
        let e = err("0.1,-0.4\n");
        assert!(e.starts_with("line 1:") && e.contains(">= 0"), "{e}");
        let e = MachTable::from_points(&[(0.2, 0.4), (0.1, 0.4)]).unwrap_err();
        assert!(e.starts_with("point 2:") && e.contains("point 1"), "{e}");
    }

    #[test]
    fn mach_table_deserialises_from_a_list_of_pairs() {
        #[derive(Deserialize)]
        struct Drag {
            cd: MachTable,
        }
        let drag: Drag = toml::from_str("cd = [[0.0, 0.4], [1.0, 0.6]]").unwrap();
        close(drag.cd.cd(0.5), 0.5, 1e-12, "toml table");
        let e = toml::from_str::<Drag>("cd = [[0.5, 0.4], [0.5, 0.6]]")
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("strictly increasing"), "{e}");
        assert!(toml::from_str::<Drag>("cd = []").is_err());
    }

    // ----- Nose shapes ---------------------------------------------------------------

    #[test]
    fn pure_cone_has_cn_alpha_2_at_two_thirds_of_its_length() {
        let geom = GeometryConfig {
            body_diameter_m: 0.1,
            nose: nose_only(NoseShape::Conical, 0.3),
            transitions: vec![],
            fins: vec![],
        };
        let b = barrowman(&geom).unwrap();
        assert_eq!(b.components().len(), 1);
        close(b.cn_alpha_per_rad(), 2.0, 1e-15, "cone CN_alpha");
        close(b.cp_from_nose_m(), 0.2, 1e-15, "cone c.p. at 2/3 L");
        assert_eq!(b.components()[0], (2.0, b.cp_from_nose_m()));
        // Compressibility does not touch body components.
        close(
            b.cn_alpha_at_mach(0.7),
            2.0,
            1e-15,
            "cone CN_alpha at Mach 0.7",
        );
    }

    /// Closed-form nose c.p. fractions against ORTD's X = (L A(L) - V)/A(L), integrating
    /// each profile's volume numerically from its radius r(x).
    #[test]
    fn nose_cp_fractions_match_the_volume_formula() {
        let r_base = 0.05;
        let length = 0.25;
        let profile = |nose: &NoseConfig, u: f64| -> f64 {
            // Radius / base radius at x/L = u, written independently of the closed forms.
            match nose.shape {
                NoseShape::Conical => u,
                NoseShape::Ogive => {
                    let rho = (r_base * r_base + length * length) / (2.0 * r_base);
                    let x = u * length;
                    ((rho * rho - (length - x).powi(2)).sqrt() + r_base - rho) / r_base
                }
                NoseShape::Elliptical => (1.0 - (1.0 - u).powi(2)).sqrt(),
                NoseShape::Parabolic => u.sqrt(),
                NoseShape::ParabolicSeries => {
                    let k = nose.parabolic_k.unwrap();
                    (2.0 * u - k * u * u) / (2.0 - k)
                }
                NoseShape::Power => u.powf(nose.power.unwrap()),
                NoseShape::VonKarman | NoseShape::LvHaack | NoseShape::Haack => {
                    let c = match nose.shape {
                        NoseShape::VonKarman => 0.0,
                        NoseShape::LvHaack => 1.0 / 3.0,
                        _ => nose.haack_c.unwrap(),
                    };
                    let theta = (1.0 - 2.0 * u).acos();
                    ((theta - (2.0 * theta).sin() / 2.0 + c * theta.sin().powi(3)) / PI).sqrt()
                }
            }
        };
        let mut cases = vec![
            (nose_only(NoseShape::Conical, length), Some(2.0 / 3.0)),
            (nose_only(NoseShape::Ogive, length), None),
            (nose_only(NoseShape::Elliptical, length), Some(1.0 / 3.0)),
            (nose_only(NoseShape::Parabolic, length), Some(0.5)),
            (nose_only(NoseShape::VonKarman, length), Some(0.5)),
            (nose_only(NoseShape::LvHaack, length), Some(0.4375)),
        ];
        let mut haack = nose_only(NoseShape::Haack, length);
        haack.haack_c = Some(0.2);
        cases.push((haack, None));
        let mut power = nose_only(NoseShape::Power, length);
        power.power = Some(0.75);
        cases.push((power, Some(1.5 / 2.5)));
        let mut series = nose_only(NoseShape::ParabolicSeries, length);
        series.parabolic_k = Some(1.0);
        cases.push((series, Some(7.0 / 15.0)));
        let mut series = nose_only(NoseShape::ParabolicSeries, length);
        series.parabolic_k = Some(0.5);
        cases.push((series, None));

        for (nose, published) in &cases {
            let fraction = nose_cp_fraction(nose, 2.0 * r_base).unwrap();
            let n = 200_000;
            let volume_over_al: f64 = (0..n)
                .map(|i| {
                    let r = profile(nose, (i as f64 + 0.5) / n as f64);
                    r * r / n as f64
                })
                .sum();
            close(fraction, 1.0 - volume_over_al, 2e-5, &format!("{:?}", nose));
            if let Some(value) = published {
                close(
                    fraction,
                    *value,
                    1e-12,
                    &format!("{:?} standard value", nose.shape),
                );
            }
        }
    }

    #[test]
    fn tangent_ogive_tends_to_barrowmans_0_466_when_slender() {
        let fraction = |fineness: f64| {
            let d = 0.1;
            nose_cp_fraction(&nose_only(NoseShape::Ogive, fineness * d), d).unwrap()
        };
        close(fraction(1000.0), 7.0 / 15.0, 1e-6, "fineness 1000");
        close(fraction(5.0), 0.466, 2e-3, "fineness 5, Barrowman's 0.466");
        assert!(fraction(2.0) < fraction(5.0) && fraction(5.0) < 7.0 / 15.0);
    }

    // ----- Published example: OpenRocket's "Estes Alpha III" ------------------------

    /// The Estes Alpha III of OpenRocket's unit tests (openrocket/openrocket,
    /// `core/test/net/sf/openrocket/aerodynamics/BarrowmanCalculatorTest.java`, tests
    /// `testCPSimpleDry` and `testCPSimpleWithMotor`, geometry from
    /// `TestRockets.makeEstesAlphaIII()`), whose Barrowman numbers are worked "by hand"
    /// there: ogive nose 70 mm long on a 24 mm body, 3 fins (root 50 mm, tip 30 mm, sweep
    /// 20 mm, span 50 mm) with their root leading edge at 220 mm.
    ///
    /// Published: nose c.p. 0.03235 m; 3-fin CN_alpha 24.146933 with c.p. 0.0193484 m aft
    /// of the root LE; total CN_alpha 26.146933 and c.p. 0.2235154 m. OpenRocket evaluates
    /// these at its default flight condition, Mach 0.3, so the fins are compared through
    /// `cn_alpha_at_mach(0.3)`: agreement to 1e-6 confirms the Diederich/Barrowman form
    /// with beta inside the root. The fin c.p. differs by 27 um because OpenRocket
    /// integrates the mean aerodynamic chord numerically; hence 5e-5 m on c.p.s.
    #[test]
    fn estes_alpha_iii_matches_openrockets_hand_calculation() {
        let geom = parse_geometry(
            r#"
            [aero.geometry]
            body_diameter_m = 0.024
            nose = { shape = "ogive", length_m = 0.07 }
            [[aero.geometry.fins]]
            count = 3
            root_chord_m = 0.05
            tip_chord_m = 0.03
            span_m = 0.05
            sweep_length_m = 0.02
            leading_edge_from_nose_m = 0.22
            "#,
        )
        .unwrap();
        let b = barrowman(&geom).unwrap();
        let [nose, fins] = b.component_details() else {
            panic!("expected nose and one fin set")
        };
        assert_eq!(nose.kind, ComponentKind::Nose);
        assert_eq!(fins.kind, ComponentKind::Fins { index: 0 });
        close(nose.cn_alpha_per_rad, 2.0, 0.0, "nose CN_alpha");
        close(nose.cp_from_nose_m, 0.03235, 5e-6, "nose c.p.");
        close(
            fins.cn_alpha_at_mach(0.3),
            24.146933,
            1e-6,
            "fins CN_alpha, Mach 0.3",
        );
        close(fins.cp_from_nose_m, 0.22 + 0.0193484, 5e-5, "fin c.p.");
        close(
            b.cn_alpha_at_mach(0.3),
            26.146933,
            1e-6,
            "total CN_alpha, Mach 0.3",
        );
        close(
            b.cp_from_nose_at_mach_m(0.3),
            0.2235154,
            5e-5,
            "total c.p., Mach 0.3",
        );
        // Incompressible (static) value, from the formula by hand:
        // (1 + 12/62) * 4*3*(50/24)^2 / (1 + sqrt(1 + (2*sqrt(50^2+10^2)/80)^2)).
        close(
            fins.cn_alpha_per_rad,
            23.725033,
            1e-6,
            "fins CN_alpha, Mach 0",
        );
    }

    // ----- RocketPy's Calisto --------------------------------------------------------

    /// RocketPy's tail-to-nose coordinate of Calisto's nose tip.
    const CALISTO_NOSE_TIP_Z_M: f64 = 1.278;

    fn calisto_station(z_m: f64) -> f64 {
        CALISTO_NOSE_TIP_Z_M - z_m
    }

    fn calisto() -> GeometryConfig {
        let text = format!(
            r#"
            [aero.geometry]
            body_diameter_m = 0.127   # radius 0.0635
            nose = {{ shape = "von_karman", length_m = 0.55829 }}

            [[aero.geometry.transitions]]   # RocketPy "tail": radius 0.0635 -> 0.0435
            top_from_nose_m = {tail_top}
            length_m = 0.060
            fore_diameter_m = 0.127
            aft_diameter_m = 0.087

            [[aero.geometry.fins]]
            count = 4
            root_chord_m = 0.120
            tip_chord_m = 0.060
            span_m = 0.110
            sweep_length_m = 0.060   # RocketPy's default, root - tip
            leading_edge_from_nose_m = {fin_le}
            "#,
            tail_top = calisto_station(-1.194656),
            fin_le = calisto_station(-1.04956),
        );
        parse_geometry(&text).unwrap()
    }

    /// Calisto's c.g. at t = 0 (full motor), as a station from the nose tip.
    fn calisto_cg_from_nose_m() -> f64 {
        // RocketPy coordinates grow toward the nose; so do the motor's, from the nozzle.
        let nozzle_z_m = -1.255;
        let parts = [
            (14.426, 0.0),               // rocket without motor
            (1.815, nozzle_z_m + 0.317), // motor dry mass
            (2.956, nozzle_z_m + 0.397), // grains
        ];
        let mass_kg: f64 = parts.iter().map(|p| p.0).sum();
        let z_cg_m = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / mass_kg;
        calisto_station(z_cg_m)
    }

    /// RocketPy reports 2.20 calibers at t = 0. Ours is 2.194: the tolerance is 0.01 cal,
    /// 0.005 for the two-decimal rounding of the reported value plus 0.005 for the one
    /// modelling difference: RocketPy gives Calisto's fins the NACA 0012 lift curve, whose
    /// slope at 0 (0.11 per 1 degree, 6.3025 /rad) replaces thin-airfoil 2 pi in the same
    /// Diederich form. Redoing the fins with that slope (below) gives 2.199.
    #[test]
    fn calisto_static_margin_matches_rocketpy() {
        let b = barrowman(&calisto()).unwrap();
        let c = b.components();
        assert_eq!(c.len(), 3);
        let (nose, tail, fins) = (c[0], c[1], c[2]);

        close(nose.0, 2.0, 0.0, "nose CN_alpha");
        close(nose.1, 0.5 * 0.55829, 1e-12, "nose c.p.");
        // 2 ((0.087/0.127)^2 - 1)
        close(tail.0, -1.061442, 1e-6, "tail CN_alpha");
        // 2.472656 + 0.02 (1 + 0.087/0.214)
        close(tail.1, 2.500787, 1e-6, "tail c.p.");
        // (1 + 63.5/173.5) 16 (110/127)^2 / (1 + sqrt(1 + (2 sqrt(110^2 + 30^2)/180)^2))
        close(fins.0, 6.272550, 1e-6, "fins CN_alpha");
        // 2.32756 + 0.06/3 (0.24/0.18) + (0.18 - 0.0072/0.18)/6
        close(fins.1, 2.32756 + 0.05, 1e-9, "fins c.p.");
        close(b.cn_alpha_per_rad(), 7.211108, 1e-6, "total CN_alpha");
        close(b.cp_from_nose_m(), 1.777426, 1e-6, "total c.p.");

        let cg = calisto_cg_from_nose_m();
        close(cg, 1.498801, 1e-6, "c.g.");
        let margin = b.static_margin_calibers(cg);
        close(margin, 2.20, 0.01, "static margin, calibers");

        // RocketPy's fin slope: Diederich's form with the airfoil's own 2-D slope.
        let (cr, ct, s, sweep, r, d): (f64, f64, f64, f64, f64, f64) =
            (0.120, 0.060, 0.110, 0.060, 0.0635, 0.127);
        let cl_alpha_2d = 0.11 / 0.017453293;
        let fin_area = 0.5 * (cr + ct) * s;
        let aspect = 2.0 * s * s / fin_area;
        let cos_gamma = (s / s.hypot(sweep + 0.5 * ct - 0.5 * cr)).abs();
        let fd = 2.0 * PI * aspect / (cl_alpha_2d * cos_gamma);
        let ref_area = PI * d * d / 4.0;
        let single = cl_alpha_2d * fd * (fin_area / ref_area) * cos_gamma
            / (2.0 + fd * (1.0 + 4.0 / (fd * fd)).sqrt());
        let fins_rocketpy = (1.0 + r / (s + r)) * 2.0 * single;
        // With 2 pi the same form is exactly ours.
        let fd_2pi = aspect / cos_gamma;
        let single_2pi = 2.0 * PI * fd_2pi * (fin_area / ref_area) * cos_gamma
            / (2.0 + fd_2pi * (1.0 + 4.0 / (fd_2pi * fd_2pi)).sqrt());
        close(
            (1.0 + r / (s + r)) * 2.0 * single_2pi,
            fins.0,
            1e-9,
            "Diederich, 2 pi",
        );
        let cn = nose.0 + tail.0 + fins_rocketpy;
        let cp = (nose.0 * nose.1 + tail.0 * tail.1 + fins_rocketpy * fins.1) / cn;
        close(
            (cp - cg) / d,
            2.20,
            0.005,
            "static margin with RocketPy's fin slope",
        );
    }

    #[test]
    fn sweep_angle_gives_the_same_fins_as_the_equivalent_sweep_length() {
        let mut by_angle = calisto();
        by_angle.fins[0].sweep_length_m = None;
        by_angle.fins[0].sweep_angle_deg = Some((0.060f64 / 0.110).atan().to_degrees());
        let a = barrowman(&by_angle).unwrap();
        let b = barrowman(&calisto()).unwrap();
        close(a.components()[2].0, b.components()[2].0, 1e-12, "CN_alpha");
        close(a.components()[2].1, b.components()[2].1, 1e-12, "c.p.");
        // Neither given: sweep 0, so the fin c.p. moves forward by 0.06/3 * 0.24/0.18.
        let mut unswept = calisto();
        unswept.fins[0].sweep_length_m = None;
        let u = barrowman(&unswept).unwrap();
        close(
            u.components()[2].1,
            b.components()[2].1 - 0.08 / 3.0,
            1e-12,
            "c.p.",
        );
    }

    #[test]
    fn compressibility_hook_corrects_fins_only_and_holds_above_mach_0_8() {
        let b = barrowman(&calisto()).unwrap();
        close(
            b.cn_alpha_at_mach(0.0),
            b.cn_alpha_per_rad(),
            1e-15,
            "Mach 0",
        );
        close(
            b.cp_from_nose_at_mach_m(0.0),
            b.cp_from_nose_m(),
            1e-12,
            "Mach 0",
        );
        let mut previous = b.cn_alpha_at_mach(0.0);
        for i in 1..=8 {
            let now = b.cn_alpha_at_mach(0.1 * f64::from(i));
            assert!(now > previous, "CN_alpha grows with Mach");
            previous = now;
        }
        assert_eq!(b.cn_alpha_at_mach(0.95), b.cn_alpha_at_mach(0.8));
        assert_eq!(b.cn_alpha_at_mach(3.0), b.cn_alpha_at_mach(0.8));
        let details = b.component_details();
        assert_eq!(
            details[0].cn_alpha_at_mach(0.8),
            details[0].cn_alpha_per_rad
        );
        assert_eq!(
            details[1].cn_alpha_at_mach(0.8),
            details[1].cn_alpha_per_rad
        );
        // Fins at Mach 0.8: beta = 0.6 inside the root, +16 %, not the 2-D 1/beta (+67 %).
        let ratio = details[2].cn_alpha_at_mach(0.8) / details[2].cn_alpha_per_rad;
        close(ratio, 1.1587, 1e-3, "fin slope ratio, Mach 0.8");
        // More slope aft moves the c.p. aft.
        assert!(b.cp_from_nose_at_mach_m(0.8) > b.cp_from_nose_m());
    }

    // ----- Transitions and fin details -----------------------------------------------

    /// Barrowman's conical-transition c.p. equals ORTD's (l A(l) - V)/(A(l) - A(0)).
    #[test]
    fn transition_cp_matches_the_volume_formula() {
        for (fore, aft) in [(0.1, 0.06), (0.06, 0.1), (0.1, 0.0), (0.02, 0.1)] {
            let (l, r1, r2): (f64, f64, f64) = (0.08, fore / 2.0, aft / 2.0);
            let volume = PI * l * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0;
            let (a0, al) = (PI * r1 * r1, PI * r2 * r2);
            let expected = (l * al - volume) / (al - a0);
            close(
                transition_cp_offset_m(l, fore, aft),
                expected,
                1e-12,
                &format!("transition {fore} -> {aft}"),
            );
            // Barrowman's printed form, (L/3)(1 + (1 - r)/(1 - r^2)), r = d_f/d_a.
            if aft > 0.0 {
                let ratio = fore / aft;
                let printed = l / 3.0 * (1.0 + (1.0 - ratio) / (1.0 - ratio * ratio));
                close(
                    transition_cp_offset_m(l, fore, aft),
                    printed,
                    1e-12,
                    "printed form",
                );
            }
        }
        // A shoulder lifts, a boattail pushes.
        assert!(transition_cn_alpha_per_rad(0.05, 0.1, 0.05) > 0.0);
        assert!(transition_cn_alpha_per_rad(0.1, 0.05, 0.1) < 0.0);
    }

    #[test]
    fn fins_behind_a_shoulder_see_the_wider_body_and_many_fins_lose_efficiency() {
        let text = r#"
            [aero.geometry]
            body_diameter_m = 0.054
            nose = { shape = "ogive", length_m = 0.2 }
            [[aero.geometry.transitions]]
            top_from_nose_m = 0.5
            length_m = 0.05
            fore_diameter_m = 0.054
            aft_diameter_m = 0.098
            [[aero.geometry.fins]]
            count = 4
            root_chord_m = 0.1
            tip_chord_m = 0.05
            span_m = 0.08
            leading_edge_from_nose_m = 1.0
            "#;
        let geom = parse_geometry(text).unwrap();
        let b = barrowman(&geom).unwrap();
        let fins = b.components()[2].0;
        let q = 2.0 * 0.08f64.hypot(0.025) / 0.15;
        let bare = 16.0 * (0.08f64 / 0.054).powi(2) / (1.0 + (1.0 + q * q).sqrt());
        close(
            fins,
            bare * (1.0 + 0.049 / 0.129),
            1e-9,
            "R = 49 mm behind the shoulder",
        );

        let mut six = geom.clone();
        six.fins[0].count = 6;
        let six_fins = barrowman(&six).unwrap().components()[2].0;
        close(
            six_fins / fins,
            6.0 / 4.0 * 0.913,
            1e-12,
            "6-fin efficiency",
        );
    }

    // ----- Config errors -------------------------------------------------------------

    #[test]
    fn bad_geometry_is_an_error_naming_the_key() {
        let base = calisto();
        let check = |geom: GeometryConfig, key: &str| {
            let e = barrowman(&geom).unwrap_err();
            assert!(
                e.starts_with(&format!("aero.geometry.{key}:")),
                "{key}: {e}"
            );
        };
        let mut g = base.clone();
        g.body_diameter_m = 0.0;
        check(g, "body_diameter_m");
        let mut g = base.clone();
        g.nose.length_m = f64::NAN;
        check(g, "nose.length_m");
        let mut g = base.clone();
        g.nose.power = Some(0.5);
        check(g, "nose.power");
        let mut g = base.clone();
        g.nose.shape = NoseShape::Power;
        check(g.clone(), "nose.power");
        g.nose.power = Some(1.5);
        check(g, "nose.power");
        let mut g = base.clone();
        g.nose.shape = NoseShape::Haack;
        g.nose.haack_c = Some(0.9);
        check(g, "nose.haack_c");
        let mut g = base.clone();
        g.nose.shape = NoseShape::ParabolicSeries;
        check(g, "nose.parabolic_k");
        let mut g = base.clone();
        g.fins[0].span_m = -0.11;
        check(g, "fins[0].span_m");
        let mut g = base.clone();
        g.fins[0].root_chord_m = 0.0;
        check(g, "fins[0].root_chord_m");
        let mut g = base.clone();
        g.fins[0].tip_chord_m = -0.01;
        check(g, "fins[0].tip_chord_m");
        let mut g = base.clone();
        g.fins[0].count = 2;
        check(g, "fins[0].count");
        let mut g = base.clone();
        g.fins[0].sweep_angle_deg = Some(30.0);
        check(g, "fins[0].sweep_angle_deg");
        let mut g = base.clone();
        g.fins[0].sweep_length_m = None;
        g.fins[0].sweep_angle_deg = Some(90.0);
        check(g, "fins[0].sweep_angle_deg");
        let mut g = base.clone();
        g.fins[0].leading_edge_from_nose_m = f64::INFINITY;
        check(g, "fins[0].leading_edge_from_nose_m");
        let mut g = base.clone();
        g.transitions[0].length_m = 0.0;
        check(g, "transitions[0].length_m");
        let mut g = base.clone();
        g.transitions[0].top_from_nose_m = 0.3;
        check(g, "transitions[0].top_from_nose_m");
        // Radii typed where diameters belong.
        let mut g = base.clone();
        g.transitions[0].fore_diameter_m = 0.0635;
        check(g, "transitions[0].fore_diameter_m");
        // Two transitions overlapping; the second listed first.
        let mut g = base.clone();
        let mut second = g.transitions[0].clone();
        second.top_from_nose_m += 0.03;
        second.fore_diameter_m = 0.087;
        second.aft_diameter_m = 0.05;
        g.transitions.insert(0, second);
        check(g, "transitions[0].top_from_nose_m");
        // A boattail to a point cancels the nose: no c.p.
        let g = GeometryConfig {
            body_diameter_m: 0.1,
            nose: nose_only(NoseShape::Conical, 0.3),
            transitions: vec![TransitionConfig {
                top_from_nose_m: 1.0,
                length_m: 0.2,
                fore_diameter_m: 0.1,
                aft_diameter_m: 0.0,
            }],
            fins: vec![],
        };
        let e = barrowman(&g).unwrap_err();
        assert!(e.starts_with("aero.geometry: total CN_alpha"), "{e}");
    }

    #[test]
    fn unknown_or_missing_keys_are_rejected_by_deserialisation() {
        let e = parse_geometry(
            "[aero.geometry]\nbody_diameter_m = 0.1\nbody_radius_m = 0.05\n\
             nose = { shape = \"conical\", length_m = 0.3 }\n",
        )
        .unwrap_err();
        assert!(e.contains("body_radius_m"), "{e}");
        let e = parse_geometry(
            "[aero.geometry]\nbody_diameter_m = 0.1\nnose = { shape = \"bullet\", length_m = 0.3 }\n",
        )
        .unwrap_err();
        assert!(e.contains("bullet"), "{e}");
        let e = parse_geometry("[aero.geometry]\nbody_diameter_m = 0.1\n").unwrap_err();
        assert!(e.contains("nose"), "{e}");
        let e = parse_geometry(
            "[aero.geometry]\nbody_diameter_m = 0.1\nnose = { shape = \"cone\", length_m = 0.3 }\n\
             [[aero.geometry.fins]]\ncount = 4\nroot_chord_m = 0.1\ntip_chord_m = 0.05\n\
             span_m = 0.08\nleading_edge_from_nose_m = 1.0\ncant_deg = 1.0\n",
        )
        .unwrap_err();
        assert!(e.contains("cant_deg"), "{e}");
        // Aliases and the defaults of the optional lists.
        let g = parse_geometry(
            "[aero.geometry]\nbody_diameter_m = 0.1\nnose = { shape = \"lvhaack\", length_m = 0.3 }\n",
        )
        .unwrap();
        assert_eq!(g.nose.shape, NoseShape::LvHaack);
        assert!(g.transitions.is_empty() && g.fins.is_empty());
    }
}
