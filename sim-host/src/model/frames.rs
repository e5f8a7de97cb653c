//! Reference frames and their transforms (thesis section 3.1, eq. 3.1-3.5 and 3.12-3.18).
//!
//! Frames, as the thesis defines them:
//! - ECI: origin at the Earth's centre, `z` along the spin axis to the north pole, `x` in the
//!   equatorial plane. The run's t = 0 is the moment ECI and ECF coincide (the thesis'
//!   `t_J2000` is replaced by the run's epoch; nothing in a lift-off flight depends on the
//!   sidereal angle).
//! - ECF: Earth-fixed, `x` through (0 N, 0 E), `z` to the north pole; rotates about `z` at
//!   `omega_E` relative to ECI (eq. 3.1).
//! - EG: the thesis' launch-site frame: `x` up along the ellipsoid normal (geodetic vertical),
//!   `y` east, `z` north (eq. 3.2-3.3). Origin at the launch site.
//! - B (body): origin at the c.g., `x` to the nose, `y` to the right fin, `z` to the belly.
//! - NED: local geodetic north-east-down at the vehicle's current position, the frame the
//!   NESC check-cases and MAVLink reference Euler angles to.
//!
//! Matrices are named by what they map: `dcm_a_to_b * v_a = v_b`. Quaternions are Hamilton
//! quaternions `q = [q0, q1, q2, q3]` (scalar first) representing the rotation that maps body
//! coordinates into the reference frame: `v_ref = q (x) v_b (x) q*`, whose matrix is eq. 3.15
//! (per ERRATA.md, 3.15 is body-to-EG, the transpose of 3.4). The kinematics are eq. 3.13,
//! `q_dot = 1/2 q (x) [0, omega_b]`.
use nalgebra::{Matrix3, Quaternion, Vector3};

/// Earth rotation rate omega_E (WGS84), rad/s.
pub const OMEGA_EARTH_RADPS: f64 = 7.292115e-5;

/// Elementary rotation matrix R(x, a) of a frame about its x axis (passive, as in eq. 3.4).
pub fn rot_x(a_rad: f64) -> Matrix3<f64> {
    let (s, c) = a_rad.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// Elementary rotation matrix R(y, a) of a frame about its y axis (passive).
pub fn rot_y(a_rad: f64) -> Matrix3<f64> {
    let (s, c) = a_rad.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// Elementary rotation matrix R(z, a) of a frame about its z axis (passive).
pub fn rot_z(a_rad: f64) -> Matrix3<f64> {
    let (s, c) = a_rad.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// T_ECI^ECF for the Earth rotation angle Omega = omega_E t (eq. 3.1).
pub fn dcm_eci_to_ecf(earth_angle_rad: f64) -> Matrix3<f64> {
    rot_z(earth_angle_rad)
}

/// T_ECF^EG = R(y, -Phi) R(z, lambda) (eq. 3.2-3.3), with the geodetic latitude Phi.
pub fn dcm_ecf_to_eg(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sp, cp) = lat_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    Matrix3::new(cl * cp, cp * sl, sp, -sl, cl, 0.0, -cl * sp, -sl * sp, cp)
}

/// ECF to local geodetic north-east-down at geodetic latitude and longitude.
pub fn dcm_ecf_to_ned(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sp, cp) = lat_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    dcm_ecf_to_ned_trig(sp, cp, sl, cl)
}

/// [`dcm_ecf_to_ned`] from the sines and cosines of latitude (sp, cp) and longitude (sl, cl).
#[inline]
pub fn dcm_ecf_to_ned_trig(sp: f64, cp: f64, sl: f64, cl: f64) -> Matrix3<f64> {
    Matrix3::new(
        -sp * cl,
        -sp * sl,
        cp,
        -sl,
        cl,
        0.0,
        -cp * cl,
        -cp * sl,
        -sp,
    )
}

/// EG (up, east, north) to NED at the same point: a fixed permutation with a sign.
pub fn dcm_eg_to_ned() -> Matrix3<f64> {
    Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0)
}

/// T_EG^B = R(x, phi) R(y, theta) R(z, psi) from yaw, pitch, roll (eq. 3.4).
pub fn dcm_ref_to_b_from_euler(yaw_rad: f64, pitch_rad: f64, roll_rad: f64) -> Matrix3<f64> {
    rot_x(roll_rad) * rot_y(pitch_rad) * rot_z(yaw_rad)
}

/// 3-2-1 attitude quaternion (body to reference) from yaw, pitch, roll (eq. 3.12).
pub fn quat_from_euler(yaw_rad: f64, pitch_rad: f64, roll_rad: f64) -> Quaternion<f64> {
    let (sf, cf) = (0.5 * roll_rad).sin_cos();
    let (st, ct) = (0.5 * pitch_rad).sin_cos();
    let (sp, cp) = (0.5 * yaw_rad).sin_cos();
    Quaternion::new(
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    )
}

/// Body-to-reference rotation matrix from the quaternion (eq. 3.15, body to EG per ERRATA).
pub fn dcm_b_to_ref_from_quat(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (q0, q1, q2, q3) = (q.w, q.i, q.j, q.k);
    Matrix3::new(
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * (q1 * q2 - q0 * q3),
        2.0 * (q0 * q2 + q1 * q3),
        2.0 * (q0 * q3 + q1 * q2),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * (q2 * q3 - q0 * q1),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q0 * q1 + q2 * q3),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )
}

/// Yaw, pitch, roll (rad) from the body-to-reference quaternion (eq. 3.16-3.18).
pub fn euler_from_quat(q: &Quaternion<f64>) -> (f64, f64, f64) {
    let (q0, q1, q2, q3) = (q.w, q.i, q.j, q.k);
    let yaw = (2.0 * (q1 * q2 + q0 * q3)).atan2(q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3);
    let pitch = (2.0 * (q0 * q2 - q1 * q3)).clamp(-1.0, 1.0).asin();
    let roll = (2.0 * (q2 * q3 + q0 * q1)).atan2(q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3);
    (yaw, pitch, roll)
}

/// Yaw, pitch, roll (rad) of a reference-to-body matrix T_ref^B (the inverse of eq. 3.4).
pub fn euler_from_dcm_ref_to_b(t: &Matrix3<f64>) -> (f64, f64, f64) {
    let yaw = t[(0, 1)].atan2(t[(0, 0)]);
    let pitch = (-t[(0, 2)]).clamp(-1.0, 1.0).asin();
    let roll = t[(1, 2)].atan2(t[(2, 2)]);
    (yaw, pitch, roll)
}

/// Quaternion of a body-to-reference rotation matrix (Shepperd's method).
pub fn quat_from_dcm_b_to_ref(m: &Matrix3<f64>) -> Quaternion<f64> {
    let tr = m[(0, 0)] + m[(1, 1)] + m[(2, 2)];
    let q = if tr > 0.0 {
        let s = 2.0 * (1.0 + tr).sqrt();
        Quaternion::new(
            0.25 * s,
            (m[(2, 1)] - m[(1, 2)]) / s,
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(1, 0)] - m[(0, 1)]) / s,
        )
    } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
        let s = 2.0 * (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt();
        Quaternion::new(
            (m[(2, 1)] - m[(1, 2)]) / s,
            0.25 * s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
        )
    } else if m[(1, 1)] > m[(2, 2)] {
        let s = 2.0 * (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt();
        Quaternion::new(
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            0.25 * s,
            (m[(1, 2)] + m[(2, 1)]) / s,
        )
    } else {
        let s = 2.0 * (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt();
        Quaternion::new(
            (m[(1, 0)] - m[(0, 1)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
            (m[(1, 2)] + m[(2, 1)]) / s,
            0.25 * s,
        )
    };
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

/// Quaternion kinematics q_dot = 1/2 q (x) [0, omega] (eq. 3.13).
pub fn quat_derivative(q: &Quaternion<f64>, omega_b_radps: &Vector3<f64>) -> Quaternion<f64> {
    let (p, qq, r) = (omega_b_radps.x, omega_b_radps.y, omega_b_radps.z);
    Quaternion::new(
        0.5 * (-p * q.i - qq * q.j - r * q.k),
        0.5 * (p * q.w + r * q.j - qq * q.k),
        0.5 * (qq * q.w - r * q.i + p * q.k),
        0.5 * (r * q.w + qq * q.i - p * q.j),
    )
}

/// Euler-angle rates from body rates, (phi_dot, theta_dot, psi_dot) (eq. 3.11).
pub fn euler_rates(
    pitch_rad: f64,
    roll_rad: f64,
    omega_b_radps: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let (st, ct) = pitch_rad.sin_cos();
    if ct.abs() < 1e-12 {
        return None;
    }
    let (sf, cf) = roll_rad.sin_cos();
    let m = Matrix3::new(ct, sf * st, cf * st, 0.0, cf * ct, -sf * ct, 0.0, sf, cf) / ct;
    Some(m * omega_b_radps)
}

/// Wrap an angle to (-pi, pi].
pub fn wrap_pi(a_rad: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut x = (a_rad + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if x <= -std::f64::consts::PI {
        x += two_pi;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn assert_orthonormal(m: &Matrix3<f64>) {
        let e = (m * m.transpose() - Matrix3::identity()).abs().max();
        assert!(e < 1e-14, "not orthonormal: {e}");
        assert!((m.determinant() - 1.0).abs() < 1e-14);
    }

    fn angles() -> Vec<(f64, f64, f64)> {
        let mut v = Vec::new();
        for &y in &[-2.9, -1.0, 0.0, 0.3, 2.5] {
            for &p in &[-1.4, -0.5, 0.0, 0.7, 1.5] {
                for &r in &[-3.0, -0.2, 0.0, 1.1, 2.8] {
                    v.push((y, p, r));
                }
            }
        }
        v
    }

    #[test]
    fn every_transform_is_orthonormal_and_round_trips() {
        for (a, b, c) in angles() {
            for m in [
                dcm_eci_to_ecf(a),
                dcm_ecf_to_eg(b, a),
                dcm_ecf_to_ned(b, c),
                dcm_ref_to_b_from_euler(a, b, c),
                dcm_b_to_ref_from_quat(&quat_from_euler(a, b, c)),
                dcm_eg_to_ned(),
            ] {
                assert_orthonormal(&m);
                let v = Vector3::new(1.0, -2.0, 3.0);
                assert!((m.transpose() * (m * v) - v).norm() < 1e-13);
            }
        }
    }

    #[test]
    fn quaternion_matrix_is_the_transpose_of_eq_3_4() {
        // ERRATA: eq. 3.15 is body-to-EG, i.e. (T_EG^B)^T with T_EG^B from eq. 3.4.
        for (y, p, r) in angles() {
            let t_eg_to_b = dcm_ref_to_b_from_euler(y, p, r);
            let from_q = dcm_b_to_ref_from_quat(&quat_from_euler(y, p, r));
            assert!((from_q - t_eg_to_b.transpose()).abs().max() < 1e-14);
        }
    }

    #[test]
    fn euler_quaternion_round_trip_eq_3_12_and_3_16_to_3_18() {
        for (y, p, r) in angles() {
            let q = quat_from_euler(y, p, r);
            assert!((q.norm() - 1.0).abs() < 1e-15);
            let (y2, p2, r2) = euler_from_quat(&q);
            if p.abs() < 1.45 {
                assert!(wrap_pi(y2 - y).abs() < 1e-12, "{y} {y2}");
                assert!((p2 - p).abs() < 1e-12);
                assert!(wrap_pi(r2 - r).abs() < 1e-12);
            }
            let (y3, p3, r3) = euler_from_dcm_ref_to_b(&dcm_ref_to_b_from_euler(y, p, r));
            if p.abs() < 1.45 {
                assert!(wrap_pi(y3 - y).abs() < 1e-12);
                assert!((p3 - p).abs() < 1e-12);
                assert!(wrap_pi(r3 - r).abs() < 1e-12);
            }
            let q2 = quat_from_dcm_b_to_ref(&dcm_b_to_ref_from_quat(&q));
            let same = (q2.coords - q.coords)
                .norm()
                .min((q2.coords + q.coords).norm());
            assert!(same < 1e-13);
        }
    }

    #[test]
    fn elementary_rotations_have_the_thesis_sign() {
        // R(z, psi) of eq. 3.1: a frame turned by +Omega about z sees a fixed x axis at -Omega.
        let v = rot_z(FRAC_PI_2) * Vector3::x();
        assert!((v - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
        // Eq. 3.3 first row: the EG x axis (up) expressed in ECF is the ellipsoid normal.
        let m = dcm_ecf_to_eg(0.5, 1.0);
        let up_ecf = m.transpose() * Vector3::x();
        let expect = Vector3::new(
            0.5f64.cos() * 1f64.cos(),
            0.5f64.cos() * 1f64.sin(),
            0.5f64.sin(),
        );
        assert!((up_ecf - expect).norm() < 1e-15);
        // EG: y east, z north; NED: x north, y east, z down.
        let ned = dcm_ecf_to_ned(0.5, 1.0) * m.transpose();
        assert!((ned - dcm_eg_to_ned()).abs().max() < 1e-15);
    }

    #[test]
    fn quaternion_kinematics_match_eq_3_13_and_the_euler_rates_eq_3_11() {
        // Integrate a constant body rate with tiny Euler steps; compare with the exact
        // rotation about a fixed axis, and the Euler-angle rates with finite differences.
        let omega = Vector3::new(0.3, -0.2, 0.5);
        let mut q = quat_from_euler(0.1, 0.2, 0.3);
        let h = 1e-5;
        let q_start = q;
        for _ in 0..100_000 {
            let d = quat_derivative(&q, &omega);
            q = Quaternion::from(q.coords + d.coords * h);
            q = q.normalize();
        }
        // Exact: q(t) = q0 (x) exp(omega t / 2)
        let ang = omega.norm() * 1.0;
        let axis = omega / omega.norm();
        let dq = Quaternion::from_parts((0.5 * ang).cos(), axis * (0.5 * ang).sin());
        let exact = q_start * dq;
        assert!((exact.coords - q.coords).norm() < 1e-5);

        let (y, p, r) = (0.4, 0.3, -0.7);
        let q = quat_from_euler(y, p, r);
        let dt = 1e-6;
        let qn = Quaternion::from(q.coords + quat_derivative(&q, &omega).coords * dt).normalize();
        let (y2, p2, r2) = euler_from_quat(&qn);
        let rates = euler_rates(p, r, &omega).unwrap();
        assert!(((r2 - r) / dt - rates.x).abs() < 1e-5);
        assert!(((p2 - p) / dt - rates.y).abs() < 1e-5);
        assert!(((y2 - y) / dt - rates.z).abs() < 1e-5);
        assert!(euler_rates(FRAC_PI_2, 0.0, &omega).is_none());
    }

    #[test]
    fn wrap_pi_stays_in_range() {
        for k in -20..20 {
            let a = k as f64 * 0.9;
            let w = wrap_pi(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(
                ((a - w) / std::f64::consts::TAU).fract().abs() < 1e-9
                    || ((a - w) / std::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }
}
