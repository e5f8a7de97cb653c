//! Burning grain stack of a solid motor (BATES grains, as RocketPy's `SolidMotor`).
//!
//! `count` identical hollow cylinders of outer radius r_o, initial inner radius r_i0 and
//! initial height h_0, stacked along the axis with gaps `separation_m`. Each grain burns on
//! its inner surface and on both ends at the same regression x: r_i = r_i0 + x,
//! h = h_0 - 2x, so one grain's volume is V(x) = pi (r_o^2 - r_i^2) h. The regression for a
//! given propellant mass is found from V(x) = m / (N rho) by a safeguarded Newton iteration
//! (V is strictly decreasing on [0, x_max], x_max = min(r_o - r_i0, h_0 / 2)).
//!
//! The grains burn symmetrically about their own centres and those centres do not move, so
//! the stack's c.g. is fixed (as in RocketPy). Inertia about the stack c.g. (RocketPy's
//! `propellant_I_11`, `propellant_I_33`), grain mass m_g = m / N:
//!
//! * roll: I_xx = N m_g (r_o^2 + r_i^2) / 2
//! * pitch/yaw: I_yy = I_zz = N m_g ((r_o^2 + r_i^2) / 4 + h^2 / 12) + m_g sum_k d_k^2,
//!   d_k = (k - (N - 1) / 2)(h_0 + separation) the grain centres' offsets, so
//!   sum_k d_k^2 = (h_0 + s)^2 N (N^2 - 1) / 12.

use std::f64::consts::PI;

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::{check_finite, check_non_negative, check_positive, MassProps};

/// `grains = { ... }` of a `thrust_curve`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainsConfig {
    pub count: u32,
    pub density_kgpm3: f64,
    pub outer_radius_m: f64,
    pub initial_inner_radius_m: f64,
    pub height_m: f64,
    pub separation_m: f64,
    /// c.g. of the grain stack (fixed during the burn).
    pub cg_from_nose_m: f64,
}

/// A checked grain stack with its precomputed constants.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainStack {
    count: f64,
    density_kgpm3: f64,
    outer_radius_m: f64,
    initial_inner_radius_m: f64,
    initial_height_m: f64,
    cg_from_nose_m: f64,
    /// regression at which the grains are consumed
    max_regression_m: f64,
    /// sum of the squared offsets of the grain centres from the stack c.g.
    sum_offset_sq_m2: f64,
    initial_mass_kg: f64,
}

impl GrainStack {
    /// Check the configuration; keys in errors are prefixed with `grains.`.
    pub fn new(cfg: &GrainsConfig) -> Result<Self, String> {
        if cfg.count == 0 {
            return Err("grains.count: must be >= 1, got 0".into());
        }
        let density = check_positive("grains.density_kgpm3", cfg.density_kgpm3)?;
        let r_o = check_positive("grains.outer_radius_m", cfg.outer_radius_m)?;
        let r_i = check_non_negative("grains.initial_inner_radius_m", cfg.initial_inner_radius_m)?;
        if r_i >= r_o {
            return Err(format!(
                "grains.initial_inner_radius_m: must be < outer_radius_m ({r_o}), got {r_i}"
            ));
        }
        let h = check_positive("grains.height_m", cfg.height_m)?;
        let s = check_non_negative("grains.separation_m", cfg.separation_m)?;
        let cg = check_finite("grains.cg_from_nose_m", cfg.cg_from_nose_m)?;
        let n = f64::from(cfg.count);
        let mut stack = GrainStack {
            count: n,
            density_kgpm3: density,
            outer_radius_m: r_o,
            initial_inner_radius_m: r_i,
            initial_height_m: h,
            cg_from_nose_m: cg,
            max_regression_m: (r_o - r_i).min(0.5 * h),
            sum_offset_sq_m2: (h + s).powi(2) * n * (n * n - 1.0) / 12.0,
            initial_mass_kg: 0.0,
        };
        stack.initial_mass_kg = n * density * stack.grain_volume_m3(0.0);
        Ok(stack)
    }

    /// Propellant mass of the unburnt stack, N rho pi (r_o^2 - r_i0^2) h_0.
    pub fn initial_mass_kg(&self) -> f64 {
        self.initial_mass_kg
    }

    /// One grain's volume at regression x: V = pi (r_o^2 - (r_i0 + x)^2)(h_0 - 2x).
    pub fn grain_volume_m3(&self, x_m: f64) -> f64 {
        let r_i = self.initial_inner_radius_m + x_m;
        PI * (self.outer_radius_m.powi(2) - r_i * r_i) * (self.initial_height_m - 2.0 * x_m)
    }

    /// dV/dx = -2 pi (r_i h + r_o^2 - r_i^2), the (negative) burning area.
    fn grain_volume_slope_m2(&self, x_m: f64) -> f64 {
        let r_i = self.initial_inner_radius_m + x_m;
        let h = self.initial_height_m - 2.0 * x_m;
        -2.0 * PI * (r_i * h + self.outer_radius_m.powi(2) - r_i * r_i)
    }

    /// Regression x such that N rho V(x) = mass (safeguarded Newton on the cubic).
    pub fn regression_m(&self, mass_kg: f64) -> f64 {
        let x_max = self.max_regression_m;
        if mass_kg.is_nan() || mass_kg >= self.initial_mass_kg {
            return 0.0; // full (or NaN: treat as unburnt rather than propagate)
        }
        if mass_kg <= 0.0 {
            return x_max;
        }
        let target = mass_kg / (self.count * self.density_kgpm3);
        let (mut lo, mut hi) = (0.0, x_max);
        // Linear first guess in the burnt fraction.
        let mut x = x_max * (1.0 - mass_kg / self.initial_mass_kg);
        for _ in 0..60 {
            let f = self.grain_volume_m3(x) - target;
            if f > 0.0 {
                lo = x; // too much left: burn further
            } else {
                hi = x;
            }
            let slope = self.grain_volume_slope_m2(x);
            let mut next = x - f / slope;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - x).abs() <= 1e-14 * x_max {
                return next;
            }
            x = next;
        }
        x
    }

    /// Mass properties of the stack holding `mass_kg` of propellant.
    pub fn mass_props(&self, mass_kg: f64) -> MassProps {
        let m = mass_kg.clamp(0.0, self.initial_mass_kg);
        self.mass_props_at(m, self.regression_m(m))
    }

    /// [`Self::mass_props`] and [`Self::mass_props_rate`] together, with one regression solve.
    pub fn mass_props_and_rate(
        &self,
        mass_kg: f64,
        dm_dt: f64,
    ) -> (MassProps, (f64, f64, Matrix3<f64>)) {
        let m = mass_kg.clamp(0.0, self.initial_mass_kg);
        let x = self.regression_m(m);
        // The rate's branch below holds only where the clamp left the mass alone.
        (
            self.mass_props_at(m, x),
            self.mass_props_rate_at(mass_kg, x, dm_dt),
        )
    }

    /// Mass properties of `m` (within [0, initial]) at its regression `x`.
    fn mass_props_at(&self, m: f64, x: f64) -> MassProps {
        let r_o2 = self.outer_radius_m.powi(2);
        let r_i = self.initial_inner_radius_m + x;
        let h = self.initial_height_m - 2.0 * x;
        let m_g = m / self.count;
        let i_roll = m * 0.5 * (r_o2 + r_i * r_i);
        let i_pitch = m * ((r_o2 + r_i * r_i) / 4.0 + h * h / 12.0) + m_g * self.sum_offset_sq_m2;
        MassProps {
            mass_kg: m,
            cg_from_nose_m: self.cg_from_nose_m,
            inertia_kgm2: Matrix3::from_diagonal(&[i_roll, i_pitch, i_pitch].into()),
        }
    }

    /// (dm/dt, dcg/dt, dI/dt) for a mass rate `dm_dt` (analytic: the chain rule through
    /// dx/dm = 1 / (N rho dV/dx)).
    pub fn mass_props_rate(&self, mass_kg: f64, dm_dt: f64) -> (f64, f64, Matrix3<f64>) {
        if !(mass_kg > 0.0 && mass_kg <= self.initial_mass_kg) {
            return (dm_dt, 0.0, Matrix3::zeros());
        }
        self.mass_props_rate_at(mass_kg, self.regression_m(mass_kg), dm_dt)
    }

    /// [`Self::mass_props_rate`] at the regression `x` of `mass_kg`.
    fn mass_props_rate_at(&self, mass_kg: f64, x: f64, dm_dt: f64) -> (f64, f64, Matrix3<f64>) {
        if !(mass_kg > 0.0 && mass_kg <= self.initial_mass_kg) {
            return (dm_dt, 0.0, Matrix3::zeros());
        }
        let r_o2 = self.outer_radius_m.powi(2);
        let r_i = self.initial_inner_radius_m + x;
        let h = self.initial_height_m - 2.0 * x;
        let dx_dm = 1.0 / (self.count * self.density_kgpm3 * self.grain_volume_slope_m2(x));
        // I_xx = m (r_o^2 + r_i^2) / 2, dr_i/dx = 1
        let d_roll_dm = 0.5 * (r_o2 + r_i * r_i) + mass_kg * r_i * dx_dm;
        // I_yy = m ((r_o^2 + r_i^2)/4 + h^2/12) + (m/N) S, dh/dx = -2
        let d_pitch_dm = (r_o2 + r_i * r_i) / 4.0
            + h * h / 12.0
            + self.sum_offset_sq_m2 / self.count
            + mass_kg * (r_i / 2.0 - h / 3.0) * dx_dm;
        let d_roll = d_roll_dm * dm_dt;
        let d_pitch = d_pitch_dm * dm_dt;
        (
            dm_dt,
            0.0,
            Matrix3::from_diagonal(&[d_roll, d_pitch, d_pitch].into()),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RocketPy's Calisto motor grains (README of the test data); c.g. arbitrary here.
    pub(crate) fn calisto() -> GrainsConfig {
        GrainsConfig {
            count: 5,
            density_kgpm3: 1815.0,
            outer_radius_m: 0.033,
            initial_inner_radius_m: 0.015,
            height_m: 0.120,
            separation_m: 0.005,
            cg_from_nose_m: 2.0,
        }
    }

    #[test]
    fn calisto_grain_mass_and_inertia_at_ignition() {
        let g = GrainStack::new(&calisto()).unwrap();
        let m0 = 5.0 * 1815.0 * PI * (0.033f64.powi(2) - 0.015f64.powi(2)) * 0.120;
        assert!((g.initial_mass_kg() - m0).abs() < 1e-12);
        assert!(
            (g.initial_mass_kg() - 2.956).abs() < 5e-4,
            "{}",
            g.initial_mass_kg()
        );
        // Hand calculation, numbers written out:
        // m_g = 0.59118 kg; (r_o^2 + r_i^2) = 1.314e-3 m^2; h^2/12 = 1.2e-3 m^2;
        // offsets -0.25 -0.125 0 0.125 0.25 m -> sum d^2 = 0.15625 m^2.
        let m_g = m0 / 5.0;
        let i_roll = 5.0 * m_g * 0.5 * 1.314e-3;
        let i_pitch = 5.0 * m_g * (1.314e-3 / 4.0 + 1.2e-3) + m_g * 0.15625;
        let mp = g.mass_props(m0);
        println!(
            "Calisto grains at ignition: m {:.4} kg, I_roll {:.6e}, I_pitch {:.6e} kg m^2",
            mp.mass_kg,
            mp.inertia_kgm2[(0, 0)],
            mp.inertia_kgm2[(1, 1)]
        );
        assert!((mp.inertia_kgm2[(0, 0)] - i_roll).abs() < 1e-12);
        assert!((mp.inertia_kgm2[(1, 1)] - i_pitch).abs() < 1e-12);
        assert!((mp.inertia_kgm2[(2, 2)] - i_pitch).abs() < 1e-12);
        assert!((i_pitch - 0.09690).abs() < 1e-4, "{i_pitch}");
        assert_eq!(mp.cg_from_nose_m, 2.0);
    }

    #[test]
    fn regression_inverts_volume_and_burns_out_radially() {
        let g = GrainStack::new(&calisto()).unwrap();
        // Web 18 mm < half height 60 mm: the grains burn through radially at x = 18 mm.
        assert!((g.max_regression_m - 0.018).abs() < 1e-15);
        for k in 0..=100 {
            let m = g.initial_mass_kg() * f64::from(k) / 100.0;
            let x = g.regression_m(m);
            assert!((0.0..=g.max_regression_m).contains(&x));
            let m_back = 5.0 * 1815.0 * g.grain_volume_m3(x);
            assert!((m_back - m).abs() < 1e-9, "k {k}: {m_back} vs {m}");
        }
        assert_eq!(g.regression_m(g.initial_mass_kg() * 2.0), 0.0);
        assert_eq!(g.regression_m(-1.0), g.max_regression_m);
        let empty = g.mass_props(0.0);
        assert_eq!(empty.mass_kg, 0.0);
        assert_eq!(empty.inertia_kgm2, Matrix3::zeros());
    }

    #[test]
    fn rate_matches_finite_difference() {
        let g = GrainStack::new(&calisto()).unwrap();
        for frac in [0.95, 0.7, 0.4, 0.1, 0.01] {
            let m = g.initial_mass_kg() * frac;
            let dm = -0.8;
            let (_, dcg, di) = g.mass_props_rate(m, dm);
            assert_eq!(dcg, 0.0);
            let eps = 1e-6;
            let fd = (g.mass_props(m + dm * eps).inertia_kgm2
                - g.mass_props(m - dm * eps).inertia_kgm2)
                / (2.0 * eps);
            for i in 0..3 {
                let tol = 1e-6 * fd[(i, i)].abs().max(1e-6);
                assert!(
                    (di[(i, i)] - fd[(i, i)]).abs() < tol,
                    "frac {frac} axis {i}"
                );
            }
        }
    }

    #[test]
    fn config_errors_name_the_key() {
        let mut c = calisto();
        c.count = 0;
        assert_eq!(
            GrainStack::new(&c).unwrap_err(),
            "grains.count: must be >= 1, got 0"
        );
        let mut c = calisto();
        c.initial_inner_radius_m = 0.04;
        assert_eq!(
            GrainStack::new(&c).unwrap_err(),
            "grains.initial_inner_radius_m: must be < outer_radius_m (0.033), got 0.04"
        );
        let mut c = calisto();
        c.height_m = -1.0;
        assert_eq!(
            GrainStack::new(&c).unwrap_err(),
            "grains.height_m: must be > 0, got -1"
        );
        let mut c = calisto();
        c.density_kgpm3 = f64::NAN;
        assert!(GrainStack::new(&c)
            .unwrap_err()
            .starts_with("grains.density_kgpm3:"));
    }
}
