//! Integrators: fixed-step classical RK4 (real time) and adaptive Dormand-Prince 5(4)
//! (offline accuracy). Both work on `State` and know nothing of the physics.
use super::dynamics::{State, N_STATES};

/// One classical Runge-Kutta 4 step of size h; the quaternion is renormalised afterwards.
#[inline]
#[allow(clippy::needless_range_loop)]
pub fn rk4_step(f: &mut impl FnMut(f64, &State) -> State, t: f64, x: &State, h: f64) -> State {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &x.add_scaled(&k1, 0.5 * h));
    let k3 = f(t + 0.5 * h, &x.add_scaled(&k2, 0.5 * h));
    let k4 = f(t + h, &x.add_scaled(&k3, h));
    let mut out = x.0;
    for i in 0..N_STATES {
        out[i] += h / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
    }
    let mut s = State(out);
    s.normalize_quaternion();
    s
}

/// Tolerances and step bounds of the adaptive integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub rtol: f64,
    pub atol: f64,
    pub h_min_s: f64,
    pub h_max_s: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            rtol: 1e-6,
            atol: 1e-6,
            h_min_s: 1e-9,
            h_max_s: 0.1,
        }
    }
}

// Dormand-Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: b - b_hat.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.6; their DOPRI5 `CONTD5`):
// the 4th-order continuous extension of the step.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

#[allow(clippy::needless_range_loop)]
fn comb(x: &State, h: f64, terms: &[(f64, &State)]) -> State {
    let mut out = x.0;
    for (c, k) in terms {
        for i in 0..N_STATES {
            out[i] += h * c * k.0[i];
        }
    }
    State(out)
}

/// What the dense output of the last accepted step needs: its start, size, end and stages.
#[derive(Clone, Debug)]
struct DenseStep {
    x0: State,
    h: f64,
    x1: State,
    k: [State; 6],
}

/// Adaptive Dormand-Prince 5(4) with FSAL and a PI-free standard step controller.
///
/// The error of each component is scaled by `atol + rtol * max(|x|, |x_new|)`, except that
/// the position uses its displacement from `r_ref` (an ECI position is ~6.4e6 m, so a
/// relative tolerance on it would allow metres of error).
#[derive(Clone, Debug)]
pub struct DormandPrince {
    pub tol: Tolerance,
    /// Suggested next step.
    pub h_s: f64,
    k_last: Option<State>,
    pub r_ref: [f64; 3],
    pub accepted: u64,
    pub rejected: u64,
    pub evaluations: u64,
    /// Keep the stages of each accepted step for [`Self::dense_output`].
    pub keep_dense_output: bool,
    dense: Option<DenseStep>,
}

impl DormandPrince {
    pub fn new(tol: Tolerance, h0_s: f64, r_ref: [f64; 3]) -> Self {
        DormandPrince {
            tol,
            h_s: h0_s,
            k_last: None,
            r_ref,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
            keep_dense_output: false,
            dense: None,
        }
    }

    /// Forget the FSAL derivative (after a discontinuity such as a mode change).
    pub fn reset(&mut self) {
        self.k_last = None;
        self.dense = None;
    }

    /// Take one accepted step from (t, x), at most `h_limit` long. Returns (h taken, x_new).
    pub fn step(
        &mut self,
        f: &mut impl FnMut(f64, &State) -> State,
        t: f64,
        x: &State,
        h_limit: f64,
    ) -> (f64, State) {
        self.step_with(&mut |t, x, _| f(t, x), t, x, h_limit)
    }

    /// The state at `t + theta h` (0 <= theta <= 1) of the last accepted step from `t`, by
    /// the method's 4th-order continuous extension; `None` unless `keep_dense_output` was set
    /// for that step. Exact at both ends.
    #[allow(clippy::needless_range_loop)]
    pub fn dense_output(&self, theta: f64) -> Option<State> {
        let d = self.dense.as_ref()?;
        let [k1, k3, k4, k5, k6, k7] = &d.k;
        let t1 = 1.0 - theta;
        let mut out = d.x0.0;
        for i in 0..N_STATES {
            let ydiff = d.x1.0[i] - d.x0.0[i];
            let bspl = d.h * k1.0[i] - ydiff;
            let r4 = ydiff - d.h * k7.0[i] - bspl;
            let r5 = d.h
                * (D1 * k1.0[i]
                    + D3 * k3.0[i]
                    + D4 * k4.0[i]
                    + D5 * k5.0[i]
                    + D6 * k6.0[i]
                    + D7 * k7.0[i]);
            out[i] += theta * (ydiff + t1 * (bspl + theta * (r4 + t1 * r5)));
        }
        Some(State(out))
    }

    #[allow(clippy::needless_range_loop)]
    /// [`Self::step`] with `f(t, x, endpoint)`: `endpoint` is true for the stage at the step's
    /// end (t + h, x_new), whose evaluation an accepted step keeps as the next step's first
    /// stage (FSAL), so that the caller can keep what it found there too.
    pub fn step_with(
        &mut self,
        f: &mut impl FnMut(f64, &State, bool) -> State,
        t: f64,
        x: &State,
        h_limit: f64,
    ) -> (f64, State) {
        let tol = self.tol;
        let mut h = self
            .h_s
            .min(h_limit)
            .min(tol.h_max_s)
            .max(tol.h_min_s.min(h_limit));
        let k1 = match self.k_last {
            Some(k) => k,
            None => {
                self.evaluations += 1;
                f(t, x, false)
            }
        };
        loop {
            let k2 = f(t + C2 * h, &comb(x, h, &[(A21, &k1)]), false);
            let k3 = f(t + C3 * h, &comb(x, h, &[(A31, &k1), (A32, &k2)]), false);
            let k4 = f(
                t + C4 * h,
                &comb(x, h, &[(A41, &k1), (A42, &k2), (A43, &k3)]),
                false,
            );
            let k5 = f(
                t + C5 * h,
                &comb(x, h, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
                false,
            );
            let k6 = f(
                t + h,
                &comb(
                    x,
                    h,
                    &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
                ),
                false,
            );
            let x_new = comb(
                x,
                h,
                &[(B1, &k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
            );
            let k7 = f(t + h, &x_new, true);
            self.evaluations += 6;
            let mut err2 = 0.0;
            for i in 0..N_STATES {
                let e = h
                    * (E1 * k1.0[i]
                        + E3 * k3.0[i]
                        + E4 * k4.0[i]
                        + E5 * k5.0[i]
                        + E6 * k6.0[i]
                        + E7 * k7.0[i]);
                let (a, b) = if (3..6).contains(&i) {
                    (x.0[i] - self.r_ref[i - 3], x_new.0[i] - self.r_ref[i - 3])
                } else {
                    (x.0[i], x_new.0[i])
                };
                let sc = tol.atol + tol.rtol * a.abs().max(b.abs());
                err2 += (e / sc).powi(2);
            }
            let err = (err2 / N_STATES as f64).sqrt();
            if err <= 1.0 || h <= tol.h_min_s {
                self.accepted += 1;
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                self.h_s = (h * fac).min(tol.h_max_s);
                // FSAL: k7 is the derivative at the new point. The quaternion is not
                // renormalised here: the error control bounds its norm drift, and keeping
                // k7 exact keeps the method's order.
                self.k_last = Some(k7);
                self.dense = if self.keep_dense_output {
                    Some(DenseStep {
                        x0: *x,
                        h,
                        x1: x_new,
                        k: [k1, k3, k4, k5, k6, k7],
                    })
                } else {
                    None
                };
                return (h, x_new);
            }
            self.rejected += 1;
            h *= (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, Vector3};

    /// Harmonic oscillator in the velocity/position slots, quaternion spinning at 1 rad/s.
    fn osc(_t: f64, x: &State) -> State {
        let mut d = [0.0; N_STATES];
        for i in 0..3 {
            d[i] = -x.0[3 + i];
            d[3 + i] = x.0[i];
        }
        let q = x.q_b_to_eci();
        let qd = crate::model::frames::quat_derivative(&q, &Vector3::new(0.0, 0.0, 1.0));
        d[9] = qd.w;
        d[10] = qd.i;
        d[11] = qd.j;
        d[12] = qd.k;
        State(d)
    }

    fn start() -> State {
        State::new(
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(1.0, 0.0, 0.5),
            Vector3::zeros(),
            Quaternion::identity(),
            [0.0; crate::model::propulsion::PROP_STATES],
        )
    }

    #[test]
    fn rk4_is_fourth_order() {
        let run = |h: f64| {
            let mut x = start();
            let n = (1.0 / h).round() as usize;
            let mut f = osc;
            for i in 0..n {
                x = rk4_step(&mut f, i as f64 * h, &x, h);
            }
            (x.0[3] - 1.0f64.cos()).abs()
        };
        let (e1, e2) = (run(0.01), run(0.005));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "order {order}");
    }

    #[test]
    fn dormand_prince_meets_its_tolerance_and_agrees_with_rk4() {
        let tol = Tolerance {
            rtol: 1e-10,
            atol: 1e-12,
            h_min_s: 1e-12,
            h_max_s: 1.0,
        };
        let mut dp = DormandPrince::new(tol, 1e-3, [0.0; 3]);
        let mut x = start();
        let mut t = 0.0;
        let mut f = osc;
        while t < 10.0 - 1e-12 {
            let (h, xn) = dp.step(&mut f, t, &x, 10.0 - t);
            t += h;
            x = xn;
        }
        assert!((t - 10.0).abs() < 1e-12);
        assert!(
            (x.0[3] - 10f64.cos()).abs() < 1e-8,
            "{}",
            x.0[3] - 10f64.cos()
        );
        // quaternion: rotation of 10 rad about z
        assert!((x.0[9] - 5f64.cos()).abs() < 1e-8);
        assert!(dp.rejected < dp.accepted);
        let mut y = start();
        for i in 0..10_000 {
            y = rk4_step(&mut f, i as f64 * 1e-3, &y, 1e-3);
        }
        for i in 0..13 {
            assert!((x.0[i] - y.0[i]).abs() < 1e-9, "component {i}");
        }
    }

    #[test]
    fn dense_output_is_fourth_order_inside_the_step_and_exact_at_its_ends() {
        // Loose enough that the steps below are accepted as asked.
        let tol = Tolerance {
            rtol: 1e-2,
            atol: 1e-2,
            h_min_s: 1e-9,
            h_max_s: 1.0,
        };
        let mut f = osc;
        let mut err_mid = |h: f64| {
            let mut dp = DormandPrince::new(tol, h, [0.0; 3]);
            dp.keep_dense_output = true;
            let (h_taken, x1) = dp.step(&mut f, 0.0, &start(), h);
            assert_eq!(h_taken, h);
            assert_eq!(dp.dense_output(0.0).unwrap(), start());
            let end = dp.dense_output(1.0).unwrap();
            for i in 0..N_STATES {
                assert!((end.0[i] - x1.0[i]).abs() <= 1e-15, "component {i}");
            }
            // x(t) = cos t, exact solution of the oscillator from start().
            let xm = dp.dense_output(0.4).unwrap();
            (xm.0[3] - (0.4 * h).cos()).abs()
        };
        let (e1, e2) = (err_mid(0.2), err_mid(0.1));
        assert!(e1 < 1e-5, "{e1}");
        // local error of a 4th-order interpolant: O(h^5)
        let order = (e1 / e2).log2();
        assert!(order > 4.5, "order {order}");
        // without the flag nothing is kept
        let mut dp = DormandPrince::new(tol, 0.1, [0.0; 3]);
        dp.step(&mut f, 0.0, &start(), 0.1);
        assert!(dp.dense_output(0.5).is_none());
    }
}
