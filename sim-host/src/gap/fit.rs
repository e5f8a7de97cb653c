//! Least-squares fitting of effect parameters: Levenberg-Marquardt from the
//! `levenberg-marquardt` crate (MINPACK's algorithm) over a residual function that flies the
//! model, with forward-difference Jacobians, Gaussian priors as extra residual rows, box
//! bounds by clamping, and the parameter covariance from the Jacobian at the optimum.
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use std::cell::RefCell;

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    /// Prior (Gaussian): mean and standard deviation; also the starting value and the scale
    /// of the finite-difference step.
    pub prior_mean: f64,
    pub prior_sigma: f64,
    /// Box bounds (the residual function sees the clamped value).
    pub lower: f64,
    pub upper: f64,
}

impl Param {
    pub fn new(name: &str, prior_mean: f64, prior_sigma: f64, lower: f64, upper: f64) -> Param {
        Param {
            name: name.to_string(),
            prior_mean,
            prior_sigma,
            lower,
            upper,
        }
    }

    fn clamp(&self, v: f64) -> f64 {
        v.clamp(self.lower, self.upper)
    }
}

/// The result of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub params: Vec<f64>,
    /// One-sigma uncertainties (square roots of the covariance's diagonal), inflated by the
    /// `inflation` given to [`fit`].
    pub sigma: Vec<f64>,
    /// Sum of squared data residuals (without the prior rows).
    pub chi2_data: f64,
    /// Sum of squared prior residuals.
    pub chi2_prior: f64,
    /// Number of residual evaluations (model flights).
    pub evals: usize,
    /// Whether LM reported success.
    pub converged: bool,
    /// Parameter correlation matrix (row-major, `k x k`).
    pub correlation: Vec<f64>,
}

struct Problem<'a> {
    f: &'a dyn Fn(&[f64]) -> Option<Vec<f64>>,
    params: &'a [Param],
    x: DVector<f64>,
    n_data: usize,
    /// Residuals at `x` (data then prior rows), if computed.
    cache: RefCell<Option<(DVector<f64>, DVector<f64>)>>,
    evals: RefCell<usize>,
    /// The best point evaluated (sum of squares, scaled parameters): where a failed search
    /// (the model could not be flown somewhere) is left.
    best: RefCell<Option<(f64, DVector<f64>)>>,
}

impl Problem<'_> {
    /// Physical parameters from the scaled ones (x_i = (p_i - mean_i) / sigma_i).
    fn physical(&self, x: &DVector<f64>) -> Vec<f64> {
        self.params
            .iter()
            .zip(x.iter())
            .map(|(p, xi)| p.clamp(p.prior_mean + xi * p.prior_sigma))
            .collect()
    }

    fn eval(&self, x: &DVector<f64>) -> Option<DVector<f64>> {
        *self.evals.borrow_mut() += 1;
        let p = self.physical(x);
        let r = (self.f)(&p)?;
        if r.len() != self.n_data || !r.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut out = DVector::zeros(self.n_data + self.params.len());
        out.rows_mut(0, self.n_data).copy_from_slice(&r);
        for (i, (pp, xi)) in self.params.iter().zip(p.iter()).enumerate() {
            out[self.n_data + i] = (xi - pp.prior_mean) / pp.prior_sigma;
        }
        let ss = out.norm_squared();
        let mut b = self.best.borrow_mut();
        if b.as_ref().is_none_or(|(s0, _)| ss < *s0) {
            *b = Some((ss, x.clone()));
        }
        Some(out)
    }

    fn cached(&self) -> Option<DVector<f64>> {
        if let Some((x, r)) = self.cache.borrow().as_ref() {
            if *x == self.x {
                return Some(r.clone());
            }
        }
        let r = self.eval(&self.x)?;
        *self.cache.borrow_mut() = Some((self.x.clone(), r.clone()));
        Some(r)
    }
}

/// MINPACK's convergence tolerances: the relative reduction of the sum of squares (`ftol`)
/// and the relative step (`xtol`, in prior-sigma units) below which a fit stops. A sum of
/// squares of 3,000 (a well-fitted flight) is then settled to 0.3, far inside the BIC margins
/// that decide (10 and 20); at 1e-6 the fits took longer for no change the benchmark saw
/// (BENCHMARKS.md).
const FTOL: f64 = 1e-4;
const XTOL: f64 = 1e-4;

/// Forward-difference step in scaled units (a fraction of the prior sigma).
const FD_STEP: f64 = 1e-3;

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.cached()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.cached()?;
        let k = self.x.len();
        let mut j = DMatrix::zeros(r0.len(), k);
        for i in 0..k {
            let mut x = self.x.clone();
            // Step away from a bound the parameter sits on.
            let p = &self.params[i];
            let phys = p.prior_mean + x[i] * p.prior_sigma;
            let h = if phys + FD_STEP * p.prior_sigma > p.upper {
                -FD_STEP
            } else {
                FD_STEP
            };
            x[i] += h;
            let r = self.eval(&x)?;
            j.set_column(i, &((r - &r0) / h));
        }
        Some(j)
    }
}

/// Fit `params` to minimise the squared residuals `f(p)` (already divided by their noise)
/// plus the priors. `inflation` multiplies the covariance (e.g. the residuals' correlation
/// length in samples, and the misfit per degree of freedom). `max_iterations` bounds the
/// evaluations at `max_iterations (k + 1)` (MINPACK's patience). Returns `None` when the model
/// cannot be evaluated at the prior mean.
pub fn fit(
    f: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    params: &[Param],
    inflation: f64,
    max_iterations: usize,
) -> Option<Fit> {
    let start: Vec<f64> = params.iter().map(|p| p.prior_mean).collect();
    let n_data = f(&start)?.len();
    let problem = Problem {
        f,
        params,
        x: DVector::zeros(params.len()),
        n_data,
        cache: RefCell::new(None),
        evals: RefCell::new(1),
        best: RefCell::new(None),
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(max_iterations.max(1))
        .with_ftol(FTOL)
        .with_xtol(XTOL)
        .minimize(problem);
    let mut problem = problem;
    let converged = report.termination.was_successful();
    if problem.cached().is_none() {
        let best = problem.best.borrow().as_ref().map(|b| b.1.clone());
        problem.set_params(&best?);
    }
    let r = problem.cached()?;
    let chi2_data = r.rows(0, n_data).norm_squared();
    let chi2_prior = r.rows(n_data, params.len()).norm_squared();
    let k = params.len();
    let mut sigma = vec![f64::INFINITY; k];
    let mut correlation = vec![0.0; k * k];
    if let Some(j) = problem.jacobian() {
        // A parameter clamped at a bound has a zero column; a tiny ridge keeps the others'
        // covariance defined (the clamped one's variance is then huge, its sigma capped at
        // its prior's below).
        let jtj = j.transpose() * &j + DMatrix::identity(k, k) * 1e-12;
        if let Some(cov) = jtj.try_inverse() {
            for a in 0..k {
                sigma[a] = ((cov[(a, a)] * inflation).sqrt() * params[a].prior_sigma)
                    .min(params[a].prior_sigma * inflation.sqrt().max(1.0));
                for b in 0..k {
                    correlation[a * k + b] = cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt();
                }
            }
        }
    }
    let evals = *problem.evals.borrow();
    Some(Fit {
        params: problem.physical(&problem.x),
        sigma,
        chi2_data,
        chi2_prior,
        evals,
        converged,
        correlation,
    })
}

/// Wilson score interval (95 %) of a proportion `k / n`: (estimate, low, high).
pub fn wilson_95(k: usize, n: usize) -> (f64, f64, f64) {
    if n == 0 {
        return (0.0, 0.0, 1.0);
    }
    let z = 1.959_963_984_540_054f64;
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    (p, (centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_line_with_its_uncertainty() {
        // y = a + b t with known noise-free data: LM recovers a, b exactly; the covariance of
        // unit-noise residuals over 101 points at t in [0, 1] is the textbook one.
        let t: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.0 - 3.0 * t).collect();
        let f = |p: &[f64]| {
            Some(
                t.iter()
                    .zip(&y)
                    .map(|(t, y)| y - (p[0] + p[1] * t))
                    .collect(),
            )
        };
        let params = [
            Param::new("a", 0.0, 100.0, -1e3, 1e3),
            Param::new("b", 0.0, 100.0, -1e3, 1e3),
        ];
        let fit = fit(&f, &params, 1.0, 200).unwrap();
        assert!((fit.params[0] - 2.0).abs() < 1e-4, "{fit:?}");
        assert!((fit.params[1] + 3.0).abs() < 1e-4, "{fit:?}");
        // Var(b) = 1 / sum (t - tbar)^2 = 1 / 8.585 for this grid (weak priors add ~1e-4).
        let sxx: f64 = t.iter().map(|t| (t - 0.5).powi(2)).sum();
        assert!((fit.sigma[1] - (1.0 / sxx).sqrt()).abs() / (1.0 / sxx).sqrt() < 1e-3);
        assert!(fit.converged);
    }

    #[test]
    fn the_prior_pulls_an_unconstrained_parameter_to_its_mean() {
        // The data do not depend on p[1]: it stays at its prior mean with its prior sigma.
        let f = |p: &[f64]| Some(vec![p[0] - 1.0, p[0] - 1.0]);
        let params = [
            Param::new("a", 0.0, 10.0, -1e3, 1e3),
            Param::new("free", 0.5, 0.2, -1e3, 1e3),
        ];
        let fit = fit(&f, &params, 1.0, 200).unwrap();
        assert!((fit.params[1] - 0.5).abs() < 1e-9);
        assert!((fit.sigma[1] - 0.2).abs() < 1e-6, "{fit:?}");
    }

    #[test]
    fn bounds_clamp_the_parameter() {
        let f = |p: &[f64]| Some(vec![p[0] - 5.0]);
        let params = [Param::new("a", 0.0, 1.0, -1.0, 2.0)];
        let fit = fit(&f, &params, 1.0, 200).unwrap();
        assert!((fit.params[0] - 2.0).abs() < 1e-9, "{fit:?}");
    }

    #[test]
    fn wilson_interval_matches_the_reference() {
        // Reference: Wilson (1927) score interval; 45/50 gives [0.786, 0.957] (e.g. the
        // statsmodels `proportion_confint(45, 50, method="wilson")` values 0.7864, 0.9565).
        let (p, lo, hi) = wilson_95(45, 50);
        assert!((p - 0.9).abs() < 1e-12);
        assert!(
            (lo - 0.7864).abs() < 1e-3 && (hi - 0.9565).abs() < 1e-3,
            "{lo} {hi}"
        );
        assert_eq!(wilson_95(0, 0), (0.0, 0.0, 1.0));
    }
}
