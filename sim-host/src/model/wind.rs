//! Wind field: the air's velocity relative to the rotating Earth, in local NED.
//!
//! The atmosphere rotates with the Earth, so the air-relative velocity is the Earth-relative
//! velocity minus this wind (the thesis' eq. 3.50 assumed still air; ERRATA and the NESC
//! cases 7-8 need both terms). Turbulence (Dryden, MIL-F-8785C low altitude) adds to the
//! mean wind behind the same type: [`Wind::Turbulent`], advanced once per physics step by the
//! flight and held within a step, so the derivative stays a pure function of the state.
use nalgebra::{Matrix2, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Wind configuration as it appears in a site file (`[wind]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WindConfig {
    /// Still air.
    #[default]
    None,
    /// Steady wind: either `speed_mps` blowing FROM `from_deg` (meteorological, clockwise
    /// from north), or an explicit `ned_mps = [n, e, d]` (the air's velocity).
    Steady {
        #[serde(default)]
        speed_mps: Option<f64>,
        #[serde(default)]
        from_deg: Option<f64>,
        #[serde(default)]
        ned_mps: Option<[f64; 3]>,
    },
    /// Wind against altitude above MSL: rows `[alt_m, north_mps, east_mps, down_mps]`,
    /// linear between rows, held constant beyond the ends.
    Profile { points: Vec<[f64; 4]> },
}

/// Checked wind field used by the model.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Wind {
    #[default]
    None,
    Steady(Vector3<f64>),
    Profile {
        alt_m: Vec<f64>,
        ned_mps: Vec<Vector3<f64>>,
    },
    /// A mean wind (any of the above) plus a Dryden gust realisation.
    Turbulent(Box<Turbulent>),
}

/// A mean wind and the Dryden gust that adds to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Turbulent {
    pub mean: Wind,
    pub dryden: Dryden,
}

impl Wind {
    /// Check a wind configuration; errors name the key.
    pub fn from_config(cfg: &WindConfig) -> Result<Self, String> {
        match cfg {
            WindConfig::None => Ok(Wind::None),
            WindConfig::Steady {
                speed_mps,
                from_deg,
                ned_mps,
            } => match (speed_mps, from_deg, ned_mps) {
                (None, None, Some(v)) => {
                    if v.iter().any(|x| !x.is_finite()) {
                        return Err("ned_mps: must be finite".into());
                    }
                    Ok(Wind::Steady(Vector3::new(v[0], v[1], v[2])))
                }
                (Some(s), Some(d), None) => {
                    if !s.is_finite() || *s < 0.0 {
                        return Err(format!("speed_mps: must be >= 0, got {s}"));
                    }
                    if !d.is_finite() {
                        return Err("from_deg: must be finite".into());
                    }
                    Ok(Wind::Steady(Self::from_speed_direction(*s, *d)))
                }
                _ => Err(
                    "speed_mps: a steady wind needs either speed_mps and from_deg, or ned_mps"
                        .into(),
                ),
            },
            WindConfig::Profile { points } => {
                if points.is_empty() {
                    return Err(
                        "points: at least one [alt_m, north_mps, east_mps, down_mps] row".into(),
                    );
                }
                for (i, p) in points.iter().enumerate() {
                    if p.iter().any(|x| !x.is_finite()) {
                        return Err(format!("points[{i}]: must be finite"));
                    }
                    if i > 0 && p[0] <= points[i - 1][0] {
                        return Err(format!("points[{i}]: altitude must increase"));
                    }
                }
                Ok(Wind::Profile {
                    alt_m: points.iter().map(|p| p[0]).collect(),
                    ned_mps: points
                        .iter()
                        .map(|p| Vector3::new(p[1], p[2], p[3]))
                        .collect(),
                })
            }
        }
    }

    /// Air velocity in NED of a wind of `speed` blowing from `from_deg` (clockwise from north).
    pub fn from_speed_direction(speed_mps: f64, from_deg: f64) -> Vector3<f64> {
        let (s, c) = from_deg.to_radians().sin_cos();
        Vector3::new(-speed_mps * c, -speed_mps * s, 0.0)
    }

    /// The air's velocity relative to the Earth, NED, at an altitude above MSL.
    #[inline]
    pub fn ned_mps(&self, alt_m: f64) -> Vector3<f64> {
        match self {
            Wind::None => Vector3::zeros(),
            Wind::Steady(v) => *v,
            Wind::Turbulent(t) => t.mean.ned_mps(alt_m) + t.dryden.gust_ned_mps,
            Wind::Profile {
                alt_m: h,
                ned_mps: w,
            } => {
                let n = h.len();
                if alt_m <= h[0] {
                    return w[0];
                }
                if alt_m >= h[n - 1] {
                    return w[n - 1];
                }
                let i = h.partition_point(|&x| x <= alt_m) - 1;
                let f = (alt_m - h[i]) / (h[i + 1] - h[i]);
                w[i] + (w[i + 1] - w[i]) * f
            }
        }
    }

    /// Advance the gust by one physics step of `dt_s` (no-op without turbulence), at the
    /// vehicle's airspeed and height above the ground.
    pub fn advance(&mut self, dt_s: f64, airspeed_mps: f64, alt_m: f64, height_agl_m: f64) {
        if let Wind::Turbulent(t) = self {
            let mean = t.mean.ned_mps(alt_m);
            t.dryden.advance(dt_s, airspeed_mps, height_agl_m, &mean);
        }
    }
}

/// `[turbulence]` of a site file: Dryden gusts per MIL-F-8785C at low altitude.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceConfig {
    /// Wind speed at 20 ft (6.1 m) above the ground, W20 (MIL-F-8785C 3.7.2.3: sigma_w = 0.1 W20;
    /// light 15 kt, moderate 30 kt, severe 45 kt).
    pub w20_mps: f64,
    /// Seed of the gust's ChaCha8 stream (same seed, same gusts).
    #[serde(default)]
    pub seed: u64,
    /// Airspeed floor of the filters' time constants L/V (m/s), so they stay defined on the pad.
    #[serde(default = "default_min_airspeed_mps")]
    pub min_airspeed_mps: f64,
}

fn default_min_airspeed_mps() -> f64 {
    1.0
}

/// Metres per foot.
const FT_M: f64 = 0.3048;
/// MIL-F-8785C 3.7.3.4: the low-altitude model holds from 10 ft (floor) to 1000 ft.
pub const DRYDEN_MIN_HEIGHT_M: f64 = 10.0 * FT_M;
/// Above this the model holds the 1000 ft values (the specification blends to the
/// medium/high-altitude model between 1000 and 2000 ft; not modelled).
pub const DRYDEN_MAX_HEIGHT_M: f64 = 1000.0 * FT_M;

/// Dryden turbulence intensities and scale lengths at low altitude (MIL-F-8785C 3.7.2.3,
/// figure 10): h in ft clamped to [10, 1000];
/// L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
/// sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4. Returns
/// ([sigma_u, sigma_v, sigma_w] in m/s, [L_u, L_v, L_w] in m). (MIL-HDBK-1797 writes the
/// lateral spectrum with 2 L_v, L_v = L_u / 2: the same spectrum.)
pub fn dryden_low_altitude(height_agl_m: f64, w20_mps: f64) -> ([f64; 3], [f64; 3]) {
    let h_ft = (height_agl_m.clamp(DRYDEN_MIN_HEIGHT_M, DRYDEN_MAX_HEIGHT_M)) / FT_M;
    let k = 0.177 + 0.000823 * h_ft;
    let sigma_w = 0.1 * w20_mps;
    let sigma_uv = sigma_w / k.powf(0.4);
    let l_uv_m = h_ft / k.powf(1.2) * FT_M;
    let l_w_m = h_ft * FT_M;
    ([sigma_uv, sigma_uv, sigma_w], [l_uv_m, l_uv_m, l_w_m])
}

/// The noise integrals of the second-order filter, without cancellation for small y:
/// `order = 1`: 1 - e^-y (1 + y) = sum_k>=2 (-1)^k (k-1) y^k / k!;
/// `order = 2`: 2 - e^-y (2 + 2y + y^2) = sum_k>=3 -(-1)^k (k-1)(k-2) y^k / k!.
fn one_minus_exp_poly(y: f64, order: u32) -> f64 {
    if y >= 0.5 {
        return match order {
            1 => 1.0 - (-y).exp() * (1.0 + y),
            _ => 2.0 - (-y).exp() * (2.0 + 2.0 * y + y * y),
        };
    }
    let mut sum = 0.0;
    let mut term = 1.0; // y^k / k!
    for k in 1..=20_u32 {
        term *= y / k as f64;
        let kf = k as f64;
        let c = match order {
            1 => kf - 1.0,
            _ => -(kf - 1.0) * (kf - 2.0),
        };
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        sum += sign * c * term;
    }
    sum
}

/// A Dryden gust realisation in the turbulence axes of MIL-F-8785C at low altitude: u along
/// the horizontal mean wind (north when calm), v horizontal to its right, w down.
///
/// Exact discrete-time forms of the Dryden shaping filters (frozen field crossed at the
/// airspeed V, T = L/V), driven by seeded Gaussian white noise:
/// - longitudinal, Phi_u = sigma^2 (2L/pi) / (1 + (L Omega)^2): first-order Gauss-Markov,
///   x+ = a x + sqrt(1 - a^2) n, a = exp(-dt/T), u = sigma x (correlation exp(-xi/L));
/// - lateral and vertical, Phi = sigma^2 (L/pi) (1 + 3 (L Omega)^2) / (1 + (L Omega)^2)^2:
///   the filter (1 + sqrt3 T s) / (1 + T s)^2 as two states x1' = -x1/T + sqrt(1/T) n,
///   x2' = (x1 - x2)/T, output sigma (sqrt3 x1 + (1 - sqrt3) x2) of unit stationary variance
///   (correlation (1 - xi/(2L)) exp(-xi/L)), stepped with its exact transition matrix and
///   noise covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct Dryden {
    pub w20_mps: f64,
    pub min_airspeed_mps: f64,
    /// Normalised states: u (unit variance), and (x1, x2) of v and of w.
    x_u: f64,
    x_v: Vector2<f64>,
    x_w: Vector2<f64>,
    rng: ChaCha8Rng,
    /// The gust now (NED, m/s), held until the next `advance`.
    pub gust_ned_mps: Vector3<f64>,
    /// The gust in turbulence axes [u, v, w] (m/s).
    pub gust_uvw_mps: [f64; 3],
}

impl Dryden {
    /// A realisation started from its stationary distribution (unit-variance states) with a
    /// zero gust until the first `advance`.
    pub fn new(cfg: &TurbulenceConfig) -> Result<Dryden, String> {
        if !(cfg.w20_mps.is_finite() && cfg.w20_mps >= 0.0) {
            return Err(format!("w20_mps: must be >= 0, got {}", cfg.w20_mps));
        }
        if !(cfg.min_airspeed_mps.is_finite() && cfg.min_airspeed_mps > 0.0) {
            return Err(format!(
                "min_airspeed_mps: must be > 0, got {}",
                cfg.min_airspeed_mps
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(0x6475_7374); // "dust": apart from the sensors' streams
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        // Stationary covariance of (x1, x2): [[1/2, 1/4], [1/4, 1/4]].
        let stationary = |n1: f64, n2: f64| {
            let x1 = n1 * 0.5_f64.sqrt();
            // x2 | x1: mean x1/2, variance 1/4 - 1/8 = 1/8.
            Vector2::new(x1, 0.5 * x1 + n2 * 0.125_f64.sqrt())
        };
        let x_u = n();
        let x_v = stationary(n(), n());
        let x_w = stationary(n(), n());
        Ok(Dryden {
            w20_mps: cfg.w20_mps,
            min_airspeed_mps: cfg.min_airspeed_mps,
            x_u,
            x_v,
            x_w,
            rng,
            gust_ned_mps: Vector3::zeros(),
            gust_uvw_mps: [0.0; 3],
        })
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// One step of the second-order filter with T = L/V: x+ = Phi x + chol(Qd) n.
    fn step_transverse(&mut self, x: Vector2<f64>, dt_s: f64, t_s: f64) -> Vector2<f64> {
        let lam = 1.0 / t_s;
        let e = (-lam * dt_s).exp();
        let phi = Matrix2::new(e, 0.0, lam * dt_s * e, e);
        // Qd = lam * int_0^dt e^{-2 lam tau} [[1, lam tau], [lam tau, (lam tau)^2]] dtau.
        let y = 2.0 * lam * dt_s;
        let q11 = -0.5 * (-y).exp_m1();
        let q12 = 0.25 * one_minus_exp_poly(y, 1);
        let q22 = 0.125 * one_minus_exp_poly(y, 2);
        let l11 = q11.max(0.0).sqrt();
        let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
        let l22 = (q22 - l21 * l21).max(0.0).sqrt();
        let (n1, n2) = (self.normal(), self.normal());
        phi * x + Vector2::new(l11 * n1, l21 * n1 + l22 * n2)
    }

    /// Advance by `dt_s` at airspeed V (floored) and height h above the ground (clamped to
    /// the specification's range), with the mean wind (NED) giving the turbulence axes.
    pub fn advance(
        &mut self,
        dt_s: f64,
        airspeed_mps: f64,
        height_agl_m: f64,
        mean_wind_ned_mps: &Vector3<f64>,
    ) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let v = if airspeed_mps.is_finite() {
            airspeed_mps.max(self.min_airspeed_mps)
        } else {
            self.min_airspeed_mps
        };
        let h = if height_agl_m.is_finite() {
            height_agl_m
        } else {
            DRYDEN_MIN_HEIGHT_M
        };
        let (sigma, l) = dryden_low_altitude(h, self.w20_mps);
        let a = (-dt_s * v / l[0]).exp();
        let n = self.normal();
        self.x_u = a * self.x_u + (-(-2.0 * dt_s * v / l[0]).exp_m1()).sqrt() * n;
        self.x_v = self.step_transverse(self.x_v, dt_s, l[1] / v);
        self.x_w = self.step_transverse(self.x_w, dt_s, l[2] / v);
        let s3 = 3.0_f64.sqrt();
        let out = |x: &Vector2<f64>| s3 * x.x + (1.0 - s3) * x.y;
        let uvw = [
            sigma[0] * self.x_u,
            sigma[1] * out(&self.x_v),
            sigma[2] * out(&self.x_w),
        ];
        // Turbulence axes: u along the horizontal mean wind, v to its right, w down.
        let horiz = Vector3::new(mean_wind_ned_mps.x, mean_wind_ned_mps.y, 0.0);
        let e_u = if horiz.norm() > 1e-9 {
            horiz / horiz.norm()
        } else {
            Vector3::x()
        };
        let e_w = Vector3::z();
        let e_v = e_w.cross(&e_u);
        self.gust_uvw_mps = uvw;
        self.gust_ned_mps = e_u * uvw[0] + e_v * uvw[1] + e_w * uvw[2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wind_from_the_west_blows_east() {
        // NESC case 7: 20 ft/s from the west is NED (0, +20, 0) ft/s.
        let v = Wind::from_speed_direction(6.096, 270.0);
        assert!((v - Vector3::new(0.0, 6.096, 0.0)).norm() < 1e-12);
        let n = Wind::from_speed_direction(5.0, 0.0);
        assert!((n - Vector3::new(-5.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn profile_interpolates_and_holds() {
        // NESC case 8: W_E = 0.003 h - 6.096 m/s (h in m).
        let w = Wind::from_config(&WindConfig::Profile {
            points: vec![
                [0.0, 0.0, -6.096, 0.0],
                [9144.0, 0.0, 0.003 * 9144.0 - 6.096, 0.0],
            ],
        })
        .unwrap();
        for h in [0.0, 100.0, 2032.0, 5000.0, 9144.0] {
            assert!((w.ned_mps(h).y - (0.003 * h - 6.096)).abs() < 1e-12);
        }
        assert_eq!(w.ned_mps(-50.0), w.ned_mps(0.0));
        assert_eq!(w.ned_mps(1e5), w.ned_mps(9144.0));
    }

    #[test]
    fn bad_configs_name_the_key() {
        let e = Wind::from_config(&WindConfig::Profile {
            points: vec![[1.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0]],
        });
        assert!(e.unwrap_err().contains("points[1]"));
        let e = Wind::from_config(&WindConfig::Steady {
            speed_mps: Some(-1.0),
            from_deg: Some(0.0),
            ned_mps: None,
        });
        assert!(e.unwrap_err().contains("speed_mps"));
        assert!(Wind::from_config(&WindConfig::Steady {
            speed_mps: None,
            from_deg: None,
            ned_mps: None
        })
        .is_err());
    }

    fn dryden(w20: f64, seed: u64) -> Dryden {
        Dryden::new(&TurbulenceConfig {
            w20_mps: w20,
            seed,
            min_airspeed_mps: 1.0,
        })
        .unwrap()
    }

    #[test]
    fn dryden_low_altitude_intensities_and_scales_follow_mil_f_8785c() {
        // h = 100 ft: k = 0.177 + 0.0823 = 0.2593.
        let (s, l) = dryden_low_altitude(100.0 * FT_M, 10.0);
        let k: f64 = 0.2593;
        assert!((s[2] - 1.0).abs() < 1e-12);
        assert!((s[0] - 1.0 / k.powf(0.4)).abs() < 1e-12 && s[0] == s[1]);
        assert!((l[2] - 100.0 * FT_M).abs() < 1e-12);
        assert!((l[0] - 100.0 / k.powf(1.2) * FT_M).abs() < 1e-9 && l[0] == l[1]);
        // Floor at 10 ft, held above 1000 ft.
        assert_eq!(
            dryden_low_altitude(0.0, 10.0),
            dryden_low_altitude(3.048, 10.0)
        );
        assert_eq!(
            dryden_low_altitude(5e3, 10.0),
            dryden_low_altitude(304.8, 10.0)
        );
    }

    /// Sample statistics of a long realisation at a fixed airspeed and height: per axis the
    /// variance and the autocorrelation at lags of 0.5 L, L and 2 L.
    fn stats(seed: u64) -> ([f64; 3], [[f64; 3]; 3], [f64; 3], f64) {
        let (v, h, dt) = (40.0, 10.0, 0.005);
        let mut d = dryden(8.0, seed);
        let (_, l) = dryden_low_altitude(h, 8.0);
        let n = 2_000_000;
        let mean = Vector3::new(3.0, 4.0, 0.0);
        let mut xs = vec![[0.0; 3]; n];
        for x in xs.iter_mut() {
            d.advance(dt, v, h, &mean);
            *x = d.gust_uvw_mps;
        }
        let mut var = [0.0; 3];
        let mut rho = [[0.0; 3]; 3];
        for a in 0..3 {
            let m = xs.iter().map(|x| x[a]).sum::<f64>() / n as f64;
            var[a] = xs.iter().map(|x| (x[a] - m).powi(2)).sum::<f64>() / n as f64;
            for (j, f) in [0.5, 1.0, 2.0].iter().enumerate() {
                let lag = (f * l[a] / v / dt).round() as usize;
                let c = (0..n - lag)
                    .map(|i| (xs[i][a] - m) * (xs[i + lag][a] - m))
                    .sum::<f64>()
                    / (n - lag) as f64;
                rho[a][j] = c / var[a];
            }
        }
        let (s, _) = dryden_low_altitude(h, 8.0);
        // Direction: u along the mean wind (3, 4)/5 in NED.
        let g = d.gust_ned_mps;
        let u = d.gust_uvw_mps;
        let dir_err = (g.x - (0.6 * u[0] - 0.8 * u[1])).abs()
            + (g.y - (0.8 * u[0] + 0.6 * u[1])).abs()
            + (g.z - u[2]).abs();
        (var, rho, s.map(|x| x * x), dir_err)
    }

    #[test]
    fn dryden_realisation_has_the_specified_variance_and_correlation() {
        let (var, rho, sigma2, dir_err) = stats(7);
        for a in 0..3 {
            assert!(
                (var[a] / sigma2[a] - 1.0).abs() < 0.06,
                "axis {a}: variance {} vs sigma^2 {}",
                var[a],
                sigma2[a]
            );
        }
        // u: exp(-xi/L); v, w: (1 - xi/(2L)) exp(-xi/L).
        for (j, f) in [0.5_f64, 1.0, 2.0].iter().enumerate() {
            let ru = (-f).exp();
            let rt = (1.0 - f / 2.0) * (-f).exp();
            assert!(
                (rho[0][j] - ru).abs() < 0.04,
                "u lag {f}L: {} vs {ru}",
                rho[0][j]
            );
            for (a, r) in rho.iter().enumerate().skip(1) {
                assert!(
                    (r[j] - rt).abs() < 0.04,
                    "axis {a} lag {f}L: {} vs {rt}",
                    r[j]
                );
            }
        }
        assert!(dir_err < 1e-12);
    }

    #[test]
    fn dryden_is_deterministic_with_its_seed() {
        let run = |seed| {
            let mut d = dryden(5.0, seed);
            let mut w = Wind::Turbulent(Box::new(Turbulent {
                mean: Wind::Steady(Vector3::new(0.0, 2.0, 0.0)),
                dryden: d.clone(),
            }));
            let mut out = Vec::new();
            for i in 0..1000 {
                w.advance(1e-3, 30.0, 400.0, 100.0 + i as f64 * 0.03);
                d.advance(
                    1e-3,
                    30.0,
                    100.0 + i as f64 * 0.03,
                    &Vector3::new(0.0, 2.0, 0.0),
                );
                out.push(w.ned_mps(400.0));
                assert_eq!(
                    w.ned_mps(400.0),
                    Vector3::new(0.0, 2.0, 0.0) + d.gust_ned_mps
                );
            }
            out
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        assert!(Dryden::new(&TurbulenceConfig {
            w20_mps: -1.0,
            seed: 0,
            min_airspeed_mps: 1.0
        })
        .unwrap_err()
        .contains("w20_mps"));
    }
}
