//! The planet: WGS84 ellipsoid or a sphere, rotating or not, and its gravitation with the
//! zonal harmonics J2-J4 (thesis section 3.4.1, eq. 3.31-3.39 with ERRATA.md).
use super::frames::{dcm_ecf_to_ned, OMEGA_EARTH_RADPS};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// WGS84 semi-major axis a (Table 3.1), m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening f (Table 3.1).
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 gravitational parameter mu (Table 3.1 as corrected by ERRATA), m^3/s^2.
pub const WGS84_MU_M3PS2: f64 = 3.986_004_418e14;
/// Zonal harmonic J2 (the NESC check-cases' value).
pub const J2: f64 = 1.082_629_82e-3;
/// Zonal harmonic J3 (MATLAB's zonal-harmonic gravity block, WGS84 defaults; thesis -2.54e-6).
pub const J3: f64 = -2.532_153_068e-6;
/// Zonal harmonic J4 (MATLAB's zonal-harmonic gravity block, WGS84 defaults; thesis -1.61e-6).
pub const J4: f64 = -1.610_987_610e-6;

/// Which gravitation field the planet has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GravityModel {
    /// mu / r^2 toward the centre.
    Spherical,
    /// J2 only (eq. 3.36-3.38).
    J2,
    /// J2, J3 and J4 (eq. 3.32-3.33 in Cartesian form).
    #[default]
    J2J4,
}

/// Shape of the reference surface that altitude and latitude refer to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Ellipsoid of semi-major axis a and flattening f.
    Ellipsoid { a_m: f64, f: f64 },
    /// Sphere of radius R; geodetic and geocentric latitude coincide.
    Sphere { radius_m: f64 },
}

/// The planet as configured for a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planet {
    pub shape: Shape,
    pub mu_m3ps2: f64,
    /// Rotation rate about ECI z; 0 for a non-rotating planet.
    pub omega_radps: f64,
    pub gravity: GravityModel,
    /// Reference radius of the harmonic expansion (a = 6378137 m per ERRATA).
    pub gravity_reference_radius_m: f64,
}

impl Default for Planet {
    fn default() -> Self {
        Self::wgs84()
    }
}

/// Geodetic coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geodetic {
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub alt_m: f64,
}

/// Sines and cosines of the geodetic latitude and longitude (for the NED DCM).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeodeticTrig {
    pub sin_lat: f64,
    pub cos_lat: f64,
    pub sin_lon: f64,
    pub cos_lon: f64,
}

/// Within this distance of the ellipsoid one pass of Bowring's iteration is exact to
/// 1.3e-15 rad; farther out [`Planet::ecf_to_geodetic_trig`] takes a second.
const ONE_PASS_BOWRING_MAX_ALT_M: f64 = 1_000.0;

impl Planet {
    /// Rotating WGS84 Earth with J2-J4.
    pub fn wgs84() -> Self {
        Planet {
            shape: Shape::Ellipsoid {
                a_m: WGS84_A_M,
                f: WGS84_F,
            },
            mu_m3ps2: WGS84_MU_M3PS2,
            omega_radps: OMEGA_EARTH_RADPS,
            gravity: GravityModel::J2J4,
            gravity_reference_radius_m: WGS84_A_M,
        }
    }

    /// Sphere of the given radius with mu/r^2 gravitation.
    pub fn sphere(radius_m: f64, rotating: bool) -> Self {
        Planet {
            shape: Shape::Sphere { radius_m },
            mu_m3ps2: WGS84_MU_M3PS2,
            omega_radps: if rotating { OMEGA_EARTH_RADPS } else { 0.0 },
            gravity: GravityModel::Spherical,
            gravity_reference_radius_m: WGS84_A_M,
        }
    }

    /// Angular velocity of ECF relative to ECI, in ECI (or ECF) axes.
    pub fn omega_vec(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.omega_radps)
    }

    /// ECF position of geodetic coordinates.
    pub fn geodetic_to_ecf(&self, g: &Geodetic) -> Vector3<f64> {
        let (sp, cp) = g.lat_rad.sin_cos();
        let (sl, cl) = g.lon_rad.sin_cos();
        match self.shape {
            Shape::Ellipsoid { a_m, f } => {
                let e2 = f * (2.0 - f);
                let n = a_m / (1.0 - e2 * sp * sp).sqrt();
                Vector3::new(
                    (n + g.alt_m) * cp * cl,
                    (n + g.alt_m) * cp * sl,
                    (n * (1.0 - e2) + g.alt_m) * sp,
                )
            }
            Shape::Sphere { radius_m } => {
                let r = radius_m + g.alt_m;
                Vector3::new(r * cp * cl, r * cp * sl, r * sp)
            }
        }
    }

    /// Geodetic coordinates of an ECF position (Bowring's iteration, twice: exact to rounding
    /// for points outside the ellipsoid's central region).
    pub fn ecf_to_geodetic(&self, r: &Vector3<f64>) -> Geodetic {
        let (g, _) = self.ecf_to_geodetic_trig(r, true);
        g
    }

    /// Geodetic altitude and the sines and cosines of latitude and longitude of an ECF
    /// position, without a trigonometric function: cos(lambda) = x / w, sin(lambda) = y / w,
    /// and the latitude's from the direction (w, z_n) of the surface normal.
    /// `angles = false` leaves `lat_rad` and `lon_rad` at 0 (they cost two `atan2`).
    #[inline(always)]
    pub fn ecf_to_geodetic_trig(&self, r: &Vector3<f64>, angles: bool) -> (Geodetic, GeodeticTrig) {
        let (x, y, z) = (r.x, r.y, r.z);
        let w = (x * x + y * y).sqrt();
        let hypot_inv = |p: f64, q: f64| 1.0 / (p * p + q * q).sqrt();
        // alt, the normal's direction (w_n, z_n) (radial on a sphere) and 1 / |(w_n, z_n)|.
        let (alt_m, w_n, z_n, k_n) = match self.shape {
            Shape::Sphere { radius_m } => {
                let r_m = r.norm();
                (r_m - radius_m, w, z, 1.0 / r_m)
            }
            Shape::Ellipsoid { a_m: a, f } => {
                let e2 = f * (2.0 - f);
                let b = a * (1.0 - f);
                let ep2 = (a * a - b * b) / (b * b);
                if w < 1e-9 * a {
                    // On the spin axis.
                    let g = Geodetic {
                        lat_rad: std::f64::consts::FRAC_PI_2.copysign(z),
                        lon_rad: 0.0,
                        alt_m: z.abs() - b,
                    };
                    let trig = GeodeticTrig {
                        sin_lat: 1.0f64.copysign(z),
                        cos_lat: 0.0,
                        sin_lon: 0.0,
                        cos_lon: 1.0,
                    };
                    return (g, trig);
                }
                // Bowring's iteration (1976) on the parametric latitude beta from
                // tan(beta) = a z / (b w): tan(phi) = (z + e'^2 b sin^3 beta) /
                // (w - e^2 a cos^3 beta), then tan(beta) = (1 - f) tan(phi). One pass is exact
                // to 1.3e-15 rad (8 nm) within 1 km of the ellipsoid, the error growing as h^2
                // (1.4e-13 rad at 10 km); a second pass, taken when the first altitude is
                // farther out, is exact to rounding from -10 km to 10 000 km (tests against
                // Zhu's closed form below).
                // sqrt(a^2 z^2 + b^2 w^2) from x^2 + y^2, not from w, so that neither square
                // root waits for the other.
                let w2 = x * x + y * y;
                let k = 1.0 / (a * a * z * z + b * b * w2).sqrt();
                let (sin_beta, cos_beta) = (a * z * k, b * w * k);
                let mut z_n = z + ep2 * b * sin_beta.powi(3);
                let mut w_n = w - e2 * a * cos_beta.powi(3);
                // h = w cos(phi) + z sin(phi) - a sqrt(1 - e^2 sin^2(phi))
                //   = (w w_n + z z_n - a sqrt(w_n^2 + (1 - e^2) z_n^2)) / |(w_n, z_n)|
                let altitude = |z_n: f64, w_n: f64| {
                    let k = hypot_inv(z_n, w_n);
                    let root = (w_n * w_n + (1.0 - e2) * z_n * z_n).sqrt();
                    ((w * w_n + z * z_n - a * root) * k, k)
                };
                let (mut alt, mut k_n) = altitude(z_n, w_n);
                if alt.abs() > ONE_PASS_BOWRING_MAX_ALT_M {
                    let k = hypot_inv((1.0 - f) * z_n, w_n);
                    let (sin_beta, cos_beta) = ((1.0 - f) * z_n * k, w_n * k);
                    z_n = z + ep2 * b * sin_beta.powi(3);
                    w_n = w - e2 * a * cos_beta.powi(3);
                    (alt, k_n) = altitude(z_n, w_n);
                }
                (alt, w_n, z_n, k_n)
            }
        };
        let trig = if w > 0.0 {
            let inv_w = 1.0 / w;
            GeodeticTrig {
                sin_lat: z_n * k_n,
                cos_lat: w_n * k_n,
                sin_lon: y * inv_w,
                cos_lon: x * inv_w,
            }
        } else {
            // On the axis of a sphere.
            GeodeticTrig {
                sin_lat: if z == 0.0 { 0.0 } else { 1.0f64.copysign(z) },
                cos_lat: if z == 0.0 { 1.0 } else { 0.0 },
                sin_lon: 0.0,
                cos_lon: 1.0,
            }
        };
        let g = Geodetic {
            lat_rad: if angles { z_n.atan2(w_n) } else { 0.0 },
            lon_rad: if angles { y.atan2(x) } else { 0.0 },
            alt_m,
        };
        (g, trig)
    }

    /// Gravitation (mass attraction only) at a position, in the same axes as the position;
    /// valid in ECI and ECF alike since the zonal field is symmetric about z.
    /// Cartesian form of the zonal expansion (eq. 3.32-3.39; ERRATA: reference radius a).
    #[inline(always)]
    pub fn gravitation(&self, r: &Vector3<f64>) -> Vector3<f64> {
        let r2 = r.norm_squared();
        let inv_r = 1.0 / r2.sqrt();
        let mu_r2 = self.mu_m3ps2 * inv_r * inv_r;
        let mu_r3 = mu_r2 * inv_r;
        if self.gravity == GravityModel::Spherical {
            return -mu_r3 * r;
        }
        let s = r.z * inv_r;
        let s2 = s * s;
        let ar = self.gravity_reference_radius_m * inv_r;
        let ar2 = ar * ar;
        // Legendre polynomials P_n(s) and their derivatives P_n'(s), n = 2..4.
        let p2 = 1.5 * s2 - 0.5;
        let dp2 = 3.0 * s;
        // Radial-type factor sum_n J_n (a/r)^n [(n+1) P_n + s P_n'] and axial sum J_n (a/r)^n P_n'.
        let mut radial = J2 * ar2 * (3.0 * p2 + s * dp2);
        let mut axial = J2 * ar2 * dp2;
        if self.gravity == GravityModel::J2J4 {
            let ar3 = ar2 * ar;
            let ar4 = ar2 * ar2;
            let p3 = 0.5 * s * (5.0 * s2 - 3.0);
            let dp3 = 7.5 * s2 - 1.5;
            let p4 = (35.0 * s2 * s2 - 30.0 * s2 + 3.0) / 8.0;
            let dp4 = 0.5 * s * (35.0 * s2 - 15.0);
            radial += J3 * ar3 * (4.0 * p3 + s * dp3) + J4 * ar4 * (5.0 * p4 + s * dp4);
            axial += J3 * ar3 * dp3 + J4 * ar4 * dp4;
        }
        let k = -mu_r3 * (1.0 - radial);
        Vector3::new(k * r.x, k * r.y, k * r.z - mu_r2 * axial)
    }

    /// Gravitational potential V with g = grad V (for tests and energy checks).
    pub fn potential(&self, r: &Vector3<f64>) -> f64 {
        let rn = r.norm();
        let s = r.z / rn;
        let ar = self.gravity_reference_radius_m / rn;
        let p2 = 1.5 * s * s - 0.5;
        let p3 = 0.5 * s * (5.0 * s * s - 3.0);
        let p4 = (35.0 * s.powi(4) - 30.0 * s * s + 3.0) / 8.0;
        let sum = match self.gravity {
            GravityModel::Spherical => 0.0,
            GravityModel::J2 => J2 * ar.powi(2) * p2,
            GravityModel::J2J4 => {
                J2 * ar.powi(2) * p2 + J3 * ar.powi(3) * p3 + J4 * ar.powi(4) * p4
            }
        };
        self.mu_m3ps2 / rn * (1.0 - sum)
    }

    /// Gravitation in local NED at a geodetic point (the `gravity` subcommand's output).
    pub fn gravitation_ned(&self, g: &Geodetic) -> Vector3<f64> {
        let r = self.geodetic_to_ecf(g);
        dcm_ecf_to_ned(g.lat_rad, g.lon_rad) * self.gravitation(&r)
    }

    /// ECF to NED at the geodetic point of `r_ecf`.
    pub fn dcm_ecf_to_ned_at(&self, g: &Geodetic) -> Matrix3<f64> {
        dcm_ecf_to_ned(g.lat_rad, g.lon_rad)
    }
}

/// Geocentric latitude from geodetic, tan(Phi_g) = tan(Phi_c)/(1-f)^2 (eq. 3.31).
pub fn geocentric_from_geodetic_lat(lat_geodetic_rad: f64, f: f64) -> f64 {
    ((1.0 - f).powi(2) * lat_geodetic_rad.tan()).atan()
}

#[cfg(test)]
mod tests {
    use super::*;

    const FT: f64 = 0.3048;

    /// Zhu's (1993) closed form, the conversion this module used before Bowring's iteration.
    fn zhu_1993(r: &Vector3<f64>) -> (f64, f64) {
        let (a, f) = (WGS84_A_M, WGS84_F);
        let e2 = f * (2.0 - f);
        let b = a * (1.0 - f);
        let ep2 = (a * a - b * b) / (b * b);
        let (w2, z) = (r.x * r.x + r.y * r.y, r.z);
        let w = w2.sqrt();
        let z2 = z * z;
        let f_ = 54.0 * b * b * z2;
        let g = w2 + (1.0 - e2) * z2 - e2 * (a * a - b * b);
        let c = e2 * e2 * f_ * w2 / (g * g * g);
        let s = (1.0 + c + (c * c + 2.0 * c).sqrt()).cbrt();
        let p = f_ / (3.0 * (s + 1.0 / s + 1.0).powi(2) * g * g);
        let q = (1.0 + 2.0 * e2 * e2 * p).sqrt();
        let r0 = -(p * e2 * w) / (1.0 + q)
            + (0.5 * a * a * (1.0 + 1.0 / q)
                - p * (1.0 - e2) * z2 / (q * (1.0 + q))
                - 0.5 * p * w2)
                .max(0.0)
                .sqrt();
        let u = ((w - e2 * r0).powi(2) + z2).sqrt();
        let v = ((w - e2 * r0).powi(2) + (1.0 - e2) * z2).sqrt();
        let z0 = b * b * z / (a * v);
        ((z + ep2 * z0).atan2(w), u * (1.0 - b * b / (a * v)))
    }

    #[test]
    fn bowring_iteration_agrees_with_zhu_closed_form_to_rounding() {
        let p = Planet::wgs84();
        for lat_deg in [
            -89.99, -45.0, 0.0, 0.001, 10.0, 28.5, 50.1, 67.0, 85.0, 89.999,
        ] {
            for alt_m in [
                -10_000.0f64,
                -999.0,
                0.0,
                300.0,
                999.0,
                3_000.0,
                80_000.0,
                1.0e6,
                1.0e7,
            ] {
                // One pass of the iteration within 1 km of the ellipsoid (1.3e-15 rad at
                // most there, by the error's h^2 growth), two farther out (rounding).
                let tol_rad = if alt_m.abs() < 1_000.0 { 2e-15 } else { 1e-15 };
                let g = Geodetic {
                    lat_rad: f64::to_radians(lat_deg),
                    lon_rad: 0.7,
                    alt_m,
                };
                let r = p.geodetic_to_ecf(&g);
                let (lat_zhu, alt_zhu) = zhu_1993(&r);
                let (b, trig) = p.ecf_to_geodetic_trig(&r, true);
                assert!((b.lat_rad - lat_zhu).abs() < tol_rad, "{lat_deg} {alt_m}");
                // a few ulp of 6.4e6 m
                assert!((b.alt_m - alt_zhu).abs() < 1e-8, "{lat_deg} {alt_m}");
                assert!((b.alt_m - alt_m).abs() < 1e-8, "{lat_deg} {alt_m}");
                let (sl, cl) = b.lat_rad.sin_cos();
                let (so, co) = b.lon_rad.sin_cos();
                assert!((trig.sin_lat - sl).abs() < tol_rad && (trig.cos_lat - cl).abs() < tol_rad);
                assert!((trig.sin_lon - so).abs() < 1e-15 && (trig.cos_lon - co).abs() < 1e-15);
                assert_eq!(p.ecf_to_geodetic_trig(&r, false).0.alt_m, b.alt_m);
            }
        }
    }

    #[test]
    fn geodetic_round_trip_on_wgs84_and_sphere() {
        for planet in [Planet::wgs84(), Planet::sphere(6_371_007.180_9, true)] {
            for &lat in &[-89.9f64, -60.0, -33.3, 0.0, 1e-6, 15.0, 49.9, 89.99] {
                for &lon in &[-179.0f64, -30.0, 0.0, 14.4, 120.0] {
                    for &alt in &[-100.0, 0.0, 300.0, 9144.0, 400e3, 1.0e6] {
                        let g = Geodetic {
                            lat_rad: lat.to_radians(),
                            lon_rad: lon.to_radians(),
                            alt_m: alt,
                        };
                        let back = planet.ecf_to_geodetic(&planet.geodetic_to_ecf(&g));
                        assert!((back.lat_rad - g.lat_rad).abs() < 1e-11, "lat {lat} {alt}");
                        assert!((back.lon_rad - g.lon_rad).abs() < 1e-12);
                        assert!(
                            (back.alt_m - g.alt_m).abs() < 1e-6,
                            "alt {lat} {alt} {}",
                            back.alt_m
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn j2_gravitation_matches_nesc_localgravity() {
        // NESC check-case README §4: J2 field on the equator, 30 000 ft: 32.1065360 ft/s^2;
        // at h = 0: 32.1988102 ft/s^2 (sims 03-06 log 32.10653595 and 32.19881021).
        let mut p = Planet::wgs84();
        p.gravity = GravityModel::J2;
        for (h_ft, expect) in [(30_000.0, 32.106_535_95), (0.0, 32.198_810_21)] {
            let r = p.geodetic_to_ecf(&Geodetic {
                lat_rad: 0.0,
                lon_rad: 0.0,
                alt_m: h_ft * FT,
            });
            let g = p.gravitation(&r).norm() / FT;
            assert!((g - expect).abs() < 1e-6, "{g} vs {expect}");
        }
        // Sphere, mu/r^2 (case 4: 32.12631207 ft/s^2 at 30 000 ft above R = 6371007.1809 m).
        let s = Planet::sphere(6_371_007.180_9, false);
        let r = s.geodetic_to_ecf(&Geodetic {
            lat_rad: 0.0,
            lon_rad: 0.0,
            alt_m: 30_000.0 * FT,
        });
        assert!((s.gravitation(&r).norm() / FT - 32.126_312_07).abs() < 1e-6);
    }

    #[test]
    fn gravitation_against_wgs84_normal_gravity_at_equator_and_pole() {
        // WGS84 normal gravity (NIMA TR8350.2, 3rd ed., Table 3.4): gamma_e = 9.7803253359,
        // gamma_p = 9.8321849378 m/s^2. At the pole there is no centrifugal term, so the
        // gravitation equals gamma_p; on the equator gravitation = gamma_e + omega^2 a.
        // Tolerance: the normal field's J4 (-2.37e-6) and higher terms differ from the Earth's
        // J4 used here (-1.61e-6): 5 dJ4 g ~ 4e-5 m/s^2; J3 adds ~ 7 J3 g ~ 2e-4 at the pole.
        let p = Planet::wgs84();
        let eq = p.geodetic_to_ecf(&Geodetic {
            lat_rad: 0.0,
            lon_rad: 0.0,
            alt_m: 0.0,
        });
        let g_eq = p.gravitation(&eq).norm();
        let gamma_e = 9.780_325_335_9 + OMEGA_EARTH_RADPS.powi(2) * WGS84_A_M;
        assert!((g_eq - gamma_e).abs() < 5e-5, "{g_eq} vs {gamma_e}");
        let pole = p.geodetic_to_ecf(&Geodetic {
            lat_rad: std::f64::consts::FRAC_PI_2,
            lon_rad: 0.0,
            alt_m: 0.0,
        });
        let g_p = p.gravitation(&pole).norm();
        assert!((g_p - 9.832_184_937_8).abs() < 3e-4, "{g_p}");
        let mut p2 = p;
        p2.gravity = GravityModel::J2;
        // J2 alone misses the normal field's J4 term, 5 |J4| g = 1.17e-4 m/s^2 at the pole.
        assert!((p2.gravitation(&pole).norm() - 9.832_184_937_8).abs() < 1.5e-4);
    }

    #[test]
    fn gravitation_is_the_gradient_of_the_potential() {
        for model in [
            GravityModel::Spherical,
            GravityModel::J2,
            GravityModel::J2J4,
        ] {
            let mut p = Planet::wgs84();
            p.gravity = model;
            for r in [
                Vector3::new(6.4e6, 1.0e5, 2.0e5),
                Vector3::new(3.0e6, -2.0e6, 5.2e6),
                Vector3::new(1.0e5, 2.0e5, -6.36e6),
            ] {
                let g = p.gravitation(&r);
                let h = 1.0;
                for i in 0..3 {
                    let mut e = Vector3::zeros();
                    e[i] = h;
                    let d = (p.potential(&(r + e)) - p.potential(&(r - e))) / (2.0 * h);
                    assert!(
                        (d - g[i]).abs() < 1e-7,
                        "{model:?} axis {i}: {d} vs {}",
                        g[i]
                    );
                }
            }
        }
    }

    #[test]
    fn j2_only_agrees_with_thesis_cartesian_eq_3_36_to_3_38() {
        let mut p = Planet::wgs84();
        p.gravity = GravityModel::J2;
        let r = Vector3::new(3.1e6, -2.2e6, 5.0e6);
        let rn: f64 = r.norm();
        let k = WGS84_MU_M3PS2 / (rn * rn);
        let a = (WGS84_A_M / rn).powi(2);
        let zr2 = (r.z / rn).powi(2);
        let gx = -k * (1.0 + 1.5 * J2 * a * (1.0 - 5.0 * zr2)) * r.x / rn;
        let gy = -k * (1.0 + 1.5 * J2 * a * (1.0 - 5.0 * zr2)) * r.y / rn;
        let gz = -k * (1.0 + 1.5 * J2 * a * (3.0 - 5.0 * zr2)) * r.z / rn;
        let g = p.gravitation(&r);
        assert!((g - Vector3::new(gx, gy, gz)).norm() < 1e-12);
    }

    #[test]
    fn ned_gravitation_points_down_with_small_north_component() {
        let p = Planet::wgs84();
        let g = p.gravitation_ned(&Geodetic {
            lat_rad: 45f64.to_radians(),
            lon_rad: 0.3,
            alt_m: 0.0,
        });
        assert!(g.z > 9.8 && g.z < 9.84);
        // Gravity (gravitation + centrifugal) is normal to the equipotential ellipsoid, so the
        // gravitation's north component balances the centrifugal one:
        // omega^2 (N + h) cos(lat) sin(lat) = 0.0170 m/s^2 at 45 deg (WGS84 N = 6388838 m).
        let expect_north = OMEGA_EARTH_RADPS.powi(2) * 6_388_838.0 * 0.5;
        assert!(
            (g.x - expect_north).abs() < 2e-4,
            "{} vs {expect_north}",
            g.x
        );
        assert!(g.y.abs() < 1e-12);
        assert!(geocentric_from_geodetic_lat(45f64.to_radians(), WGS84_F) < 45f64.to_radians());
    }
}
