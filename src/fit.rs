//! Bounded nonlinear least squares (Levenberg–Marquardt) and the information criteria that
//! decide whether a fitted extension of a model is worth its parameters.
//!
//! Why our own: the problems are tiny (1–6 parameters) but each residual evaluation is a whole
//! engine simulation, so what matters is few evaluations, box bounds (a time constant must
//! stay positive) and Jacobian columns evaluated in parallel. argmin's Gauss–Newton has no
//! bounds; the `levenberg-marquardt` crate neither. The method is Marquardt (1963) with the
//! damping update of Nielsen (1999); bounds are handled by projection, parameters are scaled
//! to their bound width so one damping fits all.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Options of [`fit_bounded`].
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Maximum number of accepted or rejected LM iterations.
    pub max_iter: usize,
    /// Forward-difference step, as a fraction of each parameter's bound width.
    pub fd_step: f64,
    /// Stop when the relative decrease of the sum of squares falls below this.
    pub rel_tol: f64,
    /// After an accepted step, update the Jacobian by Broyden's rank-one secant formula
    /// instead of new finite differences (one residual evaluation per iteration instead of
    /// 1 + k); a fresh finite-difference Jacobian is taken when a step is rejected.
    pub broyden: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { max_iter: 12, fd_step: 0.01, rel_tol: 1e-4, broyden: false }
    }
}

/// Result of a fit.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted parameters.
    pub x: Vec<f64>,
    /// Sum of squared residuals at `x` (residuals are already divided by their noise σ, so
    /// this is χ²).
    pub chi2: f64,
    /// χ² at the start point.
    pub chi2_start: f64,
    /// Standard errors from the Gauss–Newton covariance (JᵀJ)⁻¹ (NaN where singular).
    pub std_err: Vec<f64>,
    /// Residual evaluations used.
    pub evaluations: usize,
    /// LM iterations.
    pub iterations: usize,
}

/// Minimise Σ r(x)² over the box `bounds` from `x0` by Levenberg–Marquardt.
///
/// `residual` returns the weighted residual vector (same length for every x) or an error
/// message (a failed simulation), which the fit treats as an infinitely bad point. The
/// Jacobian is built from forward differences whose columns are evaluated in parallel;
/// each column is computed independently and collected in order, so the result does not
/// depend on the thread count.
pub fn fit_bounded<F>(residual: F, x0: &[f64], bounds: &[(f64, f64)], opts: &FitOptions) -> Result<FitResult, String>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
{
    let k = x0.len();
    assert_eq!(bounds.len(), k, "one bound per parameter");
    let width: Vec<f64> = bounds.iter().map(|(lo, hi)| hi - lo).collect();
    let clamp = |x: &mut [f64]| {
        for (xi, (lo, hi)) in x.iter_mut().zip(bounds) {
            *xi = xi.clamp(*lo, *hi);
        }
    };
    let mut x = x0.to_vec();
    clamp(&mut x);
    // The start residual and the first Jacobian's perturbed runs are independent: in parallel.
    let (r_start, perturbed) =
        rayon::join(|| residual(&x), || perturbed_residuals(&residual, &x, &width, bounds, opts.fd_step));
    let mut r = r_start?;
    let chi2_of = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut chi2 = chi2_of(&r);
    let chi2_start = chi2;
    let mut evaluations = 1;
    let mut lambda = 1e-3;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut jac = jacobian_from(&r, perturbed)?;
    evaluations += k;
    let mut jac_is_secant = false;
    while iterations < opts.max_iter {
        iterations += 1;
        // Scaled normal equations (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr.
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * DVector::from_column_slice(&r);
        let mut a = jtj.clone();
        for i in 0..k {
            a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
        }
        let Some(delta) = a.lu().solve(&(-g.clone())) else { break };
        let mut x_new: Vec<f64> = x.iter().zip(delta.iter()).map(|(xi, d)| xi + d).collect();
        clamp(&mut x_new);
        if x_new.iter().zip(&x).all(|(a, b)| a == b) {
            break; // stuck against the bounds
        }
        let trial = residual(&x_new);
        evaluations += 1;
        let chi2_new = trial.as_ref().map(|r| chi2_of(r)).unwrap_or(f64::INFINITY);
        // Gain ratio: actual over predicted decrease (Nielsen's update).
        let step: DVector<f64> = DVector::from_iterator(k, x_new.iter().zip(&x).map(|(a, b)| a - b));
        let predicted = -(step.dot(&g) * 2.0 + (&jac * &step).norm_squared());
        let rho = (chi2 - chi2_new) / predicted.max(1e-300);
        if chi2_new < chi2 && rho > 0.0 {
            let rel = (chi2 - chi2_new) / chi2.max(1e-300);
            let r_new = trial?;
            x = x_new;
            chi2 = chi2_new;
            lambda *= (1.0_f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
            if rel < opts.rel_tol {
                break;
            }
            if opts.broyden {
                // J ← J + (Δr − J δ) δᵀ / (δᵀδ)  (Broyden 1965).
                let dr = DVector::from_iterator(r.len(), r_new.iter().zip(&r).map(|(a, b)| a - b));
                let u = (dr - &jac * &step) / step.norm_squared().max(1e-300);
                jac += &u * step.transpose();
                jac_is_secant = true;
                r = r_new;
            } else {
                r = r_new;
                jac = jacobian(&residual, &x, &r, &width, bounds, opts.fd_step)?;
                evaluations += k;
            }
        } else if jac_is_secant {
            // The secant Jacobian may be what misled the step: take a true one.
            jac = jacobian(&residual, &x, &r, &width, bounds, opts.fd_step)?;
            evaluations += k;
            jac_is_secant = false;
        } else {
            lambda *= nu;
            nu *= 2.0;
            if lambda > 1e8 {
                break;
            }
        }
    }
    let jtj = jac.transpose() * &jac;
    let std_err = match jtj.try_inverse() {
        Some(inv) => (0..k).map(|i| inv[(i, i)].max(0.0).sqrt()).collect(),
        None => vec![f64::NAN; k],
    };
    Ok(FitResult { x, chi2, chi2_start, std_err, evaluations, iterations })
}

/// Forward-difference Jacobian, columns in parallel; the step points into the box.
fn jacobian<F>(
    residual: &F,
    x: &[f64],
    r0: &[f64],
    width: &[f64],
    bounds: &[(f64, f64)],
    fd_step: f64,
) -> Result<DMatrix<f64>, String>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
{
    let perturbed = perturbed_residuals(residual, x, width, bounds, fd_step);
    jacobian_from(r0, perturbed)
}

/// Residuals at x + h_i e_i for every i (in parallel), each with its step h_i; the step points
/// into the box.
fn perturbed_residuals<F>(
    residual: &F,
    x: &[f64],
    width: &[f64],
    bounds: &[(f64, f64)],
    fd_step: f64,
) -> Vec<Result<(f64, Vec<f64>), String>>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
{
    (0..x.len())
        .into_par_iter()
        .map(|i| {
            let mut h = fd_step * width[i];
            if x[i] + h > bounds[i].1 {
                h = -h;
            }
            let mut xp = x.to_vec();
            xp[i] += h;
            Ok((h, residual(&xp)?))
        })
        .collect()
}

/// Forward differences (r(x + h_i e_i) − r(x))/h_i as the columns of the Jacobian.
fn jacobian_from(r0: &[f64], perturbed: Vec<Result<(f64, Vec<f64>), String>>) -> Result<DMatrix<f64>, String> {
    let mut jac = DMatrix::zeros(r0.len(), perturbed.len());
    for (i, p) in perturbed.into_iter().enumerate() {
        let (h, rp) = p?;
        if rp.len() != r0.len() {
            return Err(format!("residual length changed from {} to {}", r0.len(), rp.len()));
        }
        jac.set_column(i, &DVector::from_iterator(r0.len(), rp.iter().zip(r0).map(|(a, b)| (a - b) / h)));
    }
    Ok(jac)
}

/// Bayesian information criterion of a Gaussian fit: BIC = χ² + k ln n (Schwarz 1978), with
/// χ² the noise-weighted sum of squares, k parameters and n data points. Lower is better; a
/// mechanism is accepted when it lowers the BIC.
pub fn bic(chi2: f64, k: usize, n: usize) -> f64 {
    chi2 + k as f64 * (n.max(1) as f64).ln()
}

/// Akaike information criterion χ² + 2k (Akaike 1974), reported beside the BIC.
pub fn aic(chi2: f64, k: usize) -> f64 {
    chi2 + 2.0 * k as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_exponential_decay_parameters_within_bounds() {
        // y = a exp(−t/τ), a = 2, τ = 0.7, no noise.
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.05).collect();
        let data: Vec<f64> = t.iter().map(|t| 2.0 * (-t / 0.7).exp()).collect();
        let res = |p: &[f64]| Ok(t.iter().zip(&data).map(|(t, d)| p[0] * (-t / p[1]).exp() - d).collect());
        let fit = fit_bounded(
            res,
            &[1.0, 0.2],
            &[(0.0, 5.0), (0.05, 3.0)],
            &FitOptions { max_iter: 50, ..Default::default() },
        )
        .unwrap();
        assert!((fit.x[0] - 2.0).abs() < 1e-3, "{:?}", fit.x);
        assert!((fit.x[1] - 0.7).abs() < 1e-3, "{:?}", fit.x);
        assert!(fit.chi2 < 1e-6 * fit.chi2_start);
    }

    #[test]
    fn broyden_updates_reach_the_same_optimum_with_fewer_evaluations() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.05).collect();
        let data: Vec<f64> = t.iter().map(|t| 2.0 * (-t / 0.7).exp()).collect();
        let res = |p: &[f64]| Ok(t.iter().zip(&data).map(|(t, d)| p[0] * (-t / p[1]).exp() - d).collect());
        let b = &[(0.0, 5.0), (0.05, 3.0)];
        let fd = fit_bounded(res, &[1.5, 0.5], b, &FitOptions { max_iter: 50, ..Default::default() }).unwrap();
        let br = fit_bounded(res, &[1.5, 0.5], b, &FitOptions { max_iter: 50, broyden: true, ..Default::default() })
            .unwrap();
        assert!((br.x[0] - 2.0).abs() < 2e-3 && (br.x[1] - 0.7).abs() < 2e-3, "{:?}", br.x);
        assert!(br.evaluations <= fd.evaluations, "{} vs {}", br.evaluations, fd.evaluations);
    }

    #[test]
    fn respects_bounds_when_the_optimum_is_outside() {
        // Minimum of (x − 3)² at 3, but the box is [0, 1]: the fit ends on the bound.
        let res = |p: &[f64]| Ok(vec![p[0] - 3.0]);
        let fit = fit_bounded(res, &[0.5], &[(0.0, 1.0)], &FitOptions::default()).unwrap();
        assert_eq!(fit.x[0], 1.0);
    }

    #[test]
    fn a_failing_trial_point_is_rejected_not_fatal() {
        // The residual fails for x > 1.5; the optimum (1) is reachable.
        let res = |p: &[f64]| if p[0] > 1.5 { Err("solver failed".to_string()) } else { Ok(vec![10.0 * (p[0] - 1.0)]) };
        let fit = fit_bounded(res, &[0.0], &[(-5.0, 5.0)], &FitOptions { max_iter: 40, ..Default::default() }).unwrap();
        assert!((fit.x[0] - 1.0).abs() < 1e-6, "{:?}", fit.x);
    }

    #[test]
    fn bic_penalises_parameters_by_log_n() {
        assert!((bic(10.0, 2, 100) - (10.0 + 2.0 * 100f64.ln())).abs() < 1e-12);
        assert_eq!(aic(10.0, 2), 14.0);
    }
}
