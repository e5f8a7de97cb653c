//! Recovery: the parachute the ELEKTRON I head carries (thesis 5.1: "the head of the model is
//! equipped with parachute and ejection mechanism"; the thesis does not model the descent).
//!
//! The deployment, in three times:
//! - the **deploy command** `t_cmd` (the board raises its DEPLOY output, or offline the host
//!   commands it at apogee),
//! - the **ejection** `t_ej = t_cmd + t_delay` (the mechanism's delay: the canopy leaves the
//!   head),
//! - the canopy **opens** over `t_open`: its drag area grows linearly from 0 at `t_ej` to the
//!   full `(C_D S)_0` at `t_ej + t_open`.
//!
//! The canopy's drag acts along the air-relative velocity `v_air` (the canopy flies in the same
//! air as the vehicle), `F = -1/2 rho |v_air| v_air (C_D S)(t)`, at the attachment point on the
//! body axis (the shock cord's anchor, by default the nose tip), so it also turns the vehicle
//! to hang below the canopy. No I/O here.
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[recovery]` of a vehicle file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoveryConfig {
    /// The fully open canopy's drag area C_D * S, m^2.
    pub canopy_cd_area_m2: f64,
    /// From the deploy command to the ejection (the mechanism's delay), s.
    pub deploy_delay_s: f64,
    /// From the ejection to the fully open canopy (linear drag-area ramp), s.
    pub opening_time_s: f64,
    /// Airspeed at the ejection above which the deployment counts as too early (the canopy
    /// or its cord would be at risk), m/s.
    pub max_deploy_airspeed_mps: f64,
    /// Where the shock cord is anchored, m from the nose tip (default 0: the head).
    #[serde(default)]
    pub attach_from_nose_m: f64,
}

/// The checked recovery system the model flies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recovery {
    pub canopy_cd_area_m2: f64,
    pub deploy_delay_s: f64,
    pub opening_time_s: f64,
    pub max_deploy_airspeed_mps: f64,
    pub attach_from_nose_m: f64,
}

impl Recovery {
    /// Check a `[recovery]` section against a body of `length_m`; errors name the key.
    pub fn from_config(c: &RecoveryConfig, length_m: f64) -> Result<Recovery, String> {
        let nonneg = |k: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(format!("{k}: must be a finite number >= 0, got {v}"))
            }
        };
        if !(c.canopy_cd_area_m2.is_finite() && c.canopy_cd_area_m2 > 0.0) {
            return Err(format!(
                "canopy_cd_area_m2: must be > 0, got {}",
                c.canopy_cd_area_m2
            ));
        }
        if !(c.max_deploy_airspeed_mps.is_finite() && c.max_deploy_airspeed_mps > 0.0) {
            return Err(format!(
                "max_deploy_airspeed_mps: must be > 0, got {}",
                c.max_deploy_airspeed_mps
            ));
        }
        if !(c.attach_from_nose_m.is_finite() && (0.0..=length_m).contains(&c.attach_from_nose_m)) {
            return Err(format!(
                "attach_from_nose_m: must be on the body, in [0, length_m = {length_m}], got {}",
                c.attach_from_nose_m
            ));
        }
        Ok(Recovery {
            canopy_cd_area_m2: c.canopy_cd_area_m2,
            deploy_delay_s: nonneg("deploy_delay_s", c.deploy_delay_s)?,
            opening_time_s: nonneg("opening_time_s", c.opening_time_s)?,
            max_deploy_airspeed_mps: c.max_deploy_airspeed_mps,
            attach_from_nose_m: c.attach_from_nose_m,
        })
    }

    /// Drag area `(C_D S)(t)` a time `since_ejection_s` after the ejection: 0 before it, a
    /// linear ramp over `opening_time_s`, then the full canopy, m^2.
    #[inline]
    pub fn cd_area_m2(&self, since_ejection_s: f64) -> f64 {
        if since_ejection_s <= 0.0 {
            0.0
        } else if since_ejection_s >= self.opening_time_s {
            self.canopy_cd_area_m2
        } else {
            self.canopy_cd_area_m2 * since_ejection_s / self.opening_time_s
        }
    }

    /// Steady descent rate under the full canopy where the drag equals the weight,
    /// `v = sqrt(2 m g / (rho (C_D S)_0))`, m/s.
    pub fn terminal_descent_rate_mps(&self, mass_kg: f64, g_mps2: f64, density_kgpm3: f64) -> f64 {
        (2.0 * mass_kg * g_mps2 / (density_kgpm3 * self.canopy_cd_area_m2)).sqrt()
    }
}

/// What a flight's recovery came to (`Flight::recovery_report`), for the run summaries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RecoveryReport {
    /// When the deployment was commanded, s (None: never).
    pub command_time_s: Option<f64>,
    /// When the canopy left the head, s.
    pub deploy_time_s: Option<f64>,
    /// Altitude above the site at the ejection, m.
    pub deploy_altitude_m: Option<f64>,
    /// Airspeed and speed over the ground at the ejection, m/s.
    pub deploy_airspeed_mps: Option<f64>,
    pub deploy_speed_mps: Option<f64>,
    /// The deployment came too early: the airspeed at the ejection was above
    /// `max_deploy_airspeed_mps`.
    pub too_early: bool,
    /// The flight reached the ground (or ended) without an ejection.
    pub never: bool,
    /// Vertical speed at touchdown, down positive, m/s (None before touchdown).
    pub descent_rate_mps: Option<f64>,
    /// The full canopy's steady descent rate at the site's air density, m/s.
    pub terminal_descent_rate_mps: f64,
    /// Landing point: latitude, longitude, and north / east of the launch site, m.
    pub landing_lat_deg: Option<f64>,
    pub landing_lon_deg: Option<f64>,
    pub landing_north_m: Option<f64>,
    pub landing_east_m: Option<f64>,
    /// Horizontal distance from the launch site, m.
    pub landing_distance_m: Option<f64>,
}

/// The canopy's drag in body axes, `F = -1/2 rho |v_air| v_air (C_D S)`, N, for the
/// air-relative velocity `v_air_b_mps` (body axes) and the drag area `cd_area_m2`.
#[inline]
pub fn canopy_drag_b_n(
    cd_area_m2: f64,
    density_kgpm3: f64,
    v_air_b_mps: &Vector3<f64>,
) -> Vector3<f64> {
    -0.5 * density_kgpm3 * v_air_b_mps.norm() * cd_area_m2 * v_air_b_mps
}

/// The moment of the canopy's pull about the c.g., N m: the force acts at the attachment
/// station `attach_from_nose_m` on the body axis, at body `x = cg_from_nose_m - station`.
#[inline]
pub fn canopy_moment_b_nm(
    force_b_n: &Vector3<f64>,
    attach_from_nose_m: f64,
    cg_from_nose_m: f64,
) -> Vector3<f64> {
    Vector3::new(cg_from_nose_m - attach_from_nose_m, 0.0, 0.0).cross(force_b_n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec() -> Recovery {
        Recovery::from_config(
            &RecoveryConfig {
                canopy_cd_area_m2: 0.6,
                deploy_delay_s: 0.5,
                opening_time_s: 0.4,
                max_deploy_airspeed_mps: 15.0,
                attach_from_nose_m: 0.0,
            },
            2.0,
        )
        .unwrap()
    }

    #[test]
    fn drag_area_ramps_linearly_from_the_ejection_to_the_full_canopy() {
        let r = rec();
        assert_eq!(r.cd_area_m2(-1.0), 0.0);
        assert_eq!(r.cd_area_m2(0.0), 0.0);
        assert!((r.cd_area_m2(0.1) - 0.15).abs() < 1e-15);
        assert!((r.cd_area_m2(0.2) - 0.3).abs() < 1e-15);
        assert_eq!(r.cd_area_m2(0.4), 0.6);
        assert_eq!(r.cd_area_m2(100.0), 0.6);
        // An instant opening is a step.
        let mut r0 = r;
        r0.opening_time_s = 0.0;
        assert_eq!(r0.cd_area_m2(1e-9), 0.6);
    }

    #[test]
    fn drag_opposes_the_air_relative_velocity_with_the_square_of_the_speed() {
        let v = Vector3::new(3.0, -4.0, 0.0); // 5 m/s
        let f = canopy_drag_b_n(0.6, 1.2, &v);
        // |F| = 1/2 rho V^2 CdA = 0.5 * 1.2 * 25 * 0.6 = 9 N, against v.
        assert!((f.norm() - 9.0).abs() < 1e-12);
        assert!((f.normalize() + v.normalize()).norm() < 1e-12);
        let f2 = canopy_drag_b_n(0.6, 1.2, &(v * 2.0));
        assert!((f2.norm() - 36.0).abs() < 1e-12);
        assert_eq!(
            canopy_drag_b_n(0.6, 1.2, &Vector3::zeros()),
            Vector3::zeros()
        );
    }

    #[test]
    fn a_pull_at_the_nose_turns_the_nose_toward_the_pull() {
        // c.g. 0.8 m aft of the nose; the canopy pulls toward body +z (the belly) at the nose:
        // the nose swings down toward +z, a negative pitch moment (q_dot < 0).
        let m = canopy_moment_b_nm(&Vector3::new(0.0, 0.0, 10.0), 0.0, 0.8);
        assert!((m - Vector3::new(0.0, -8.0, 0.0)).norm() < 1e-12, "{m}");
        // Toward +y (right): the nose yaws right, r_dot > 0.
        let m = canopy_moment_b_nm(&Vector3::new(0.0, 10.0, 0.0), 0.0, 0.8);
        assert!((m - Vector3::new(0.0, 0.0, 8.0)).norm() < 1e-12, "{m}");
        // Attached at the c.g.: no moment.
        assert_eq!(
            canopy_moment_b_nm(&Vector3::new(1.0, 2.0, 3.0), 0.8, 0.8),
            Vector3::zeros()
        );
    }

    #[test]
    fn terminal_descent_rate_balances_drag_and_weight() {
        let r = rec();
        let v = r.terminal_descent_rate_mps(1.134, 9.81, 1.2);
        let drag = 0.5 * 1.2 * v * v * 0.6;
        assert!((drag - 1.134 * 9.81).abs() < 1e-9);
    }

    #[test]
    fn bad_sections_name_the_key() {
        let mut c = RecoveryConfig {
            canopy_cd_area_m2: 0.0,
            deploy_delay_s: 0.5,
            opening_time_s: 0.4,
            max_deploy_airspeed_mps: 15.0,
            attach_from_nose_m: 0.0,
        };
        assert!(Recovery::from_config(&c, 2.0)
            .unwrap_err()
            .starts_with("canopy_cd_area_m2"));
        c.canopy_cd_area_m2 = 0.6;
        c.deploy_delay_s = -1.0;
        assert!(Recovery::from_config(&c, 2.0)
            .unwrap_err()
            .starts_with("deploy_delay_s"));
        c.deploy_delay_s = 0.5;
        c.opening_time_s = f64::NAN;
        assert!(Recovery::from_config(&c, 2.0)
            .unwrap_err()
            .starts_with("opening_time_s"));
        c.opening_time_s = 0.4;
        c.attach_from_nose_m = 3.0;
        assert!(Recovery::from_config(&c, 2.0)
            .unwrap_err()
            .starts_with("attach_from_nose_m"));
        c.attach_from_nose_m = 0.0;
        c.max_deploy_airspeed_mps = 0.0;
        assert!(Recovery::from_config(&c, 2.0)
            .unwrap_err()
            .starts_with("max_deploy_airspeed_mps"));
    }
}
