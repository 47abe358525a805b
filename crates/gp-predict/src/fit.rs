//! Hyper-parameter fitting: maximise the log marginal likelihood over the log of the
//! signal variance, the length scales and (optionally) the noise, by gradient ascent with
//! an adaptive step — a bounded number of iterations, no allocation.

use crate::gp::{posterior_with, CovarianceModel, GaussianProcess};
use crate::linalg::{solve_lower, solve_upper};
use crate::{GpError, Kernel};

/// Fitting settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FitOptions {
    /// Gradient evaluations at most (default 20).
    pub max_iterations: usize,
    /// Also fit the noise variance (default true; a zero noise stays zero).
    pub fit_noise: bool,
    /// Every hyper-parameter stays within [lower, upper] (default 1e-5 to 1e5, as
    /// scikit-learn's default bounds).
    pub bounds: (f64, f64),
    /// Every hyper-parameter also stays within this factor of its starting value
    /// (default `None`: only `bounds`). A prior in units the user knows: a window of a
    /// few samples cannot tell a 4 m length scale from a 400 m one.
    pub max_factor: Option<f64>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iterations: 20,
            fit_noise: true,
            bounds: (1e-5, 1e5),
            max_factor: None,
        }
    }
}

/// What fitting did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport<const D: usize> {
    /// The fitted kernel (also installed in the GP).
    pub kernel: Kernel<D>,
    /// Log marginal likelihood before and after.
    pub initial_log_marginal_likelihood: f64,
    /// Log marginal likelihood of the fitted kernel.
    pub log_marginal_likelihood: f64,
    /// Gradient evaluations made.
    pub iterations: usize,
    /// Whether the gradient (in log parameters) fell below 1e-6 before the budget ran out.
    pub converged: bool,
}

/// Log parameters: [ln σ², ln ℓ_1 … ln ℓ_D, ln σ_w²] (the last used when fitted).
fn to_params<const D: usize>(k: &Kernel<D>) -> ([f64; 10], usize) {
    let mut p = [0.0; 10];
    p[0] = libm::log(k.variance);
    for d in 0..D {
        p[1 + d] = libm::log(k.length_scales[d]);
    }
    p[1 + D] = if k.noise > 0.0 {
        libm::log(k.noise)
    } else {
        0.0
    };
    (p, 2 + D)
}

fn from_params<const D: usize>(base: &Kernel<D>, p: &[f64; 10], fit_noise: bool) -> Kernel<D> {
    let mut k = *base;
    k.variance = libm::exp(p[0]);
    for d in 0..D {
        k.length_scales[d] = libm::exp(p[1 + d]);
    }
    if fit_noise {
        k.noise = libm::exp(p[1 + D]);
    }
    k
}

/// Log marginal likelihood and its gradient in the log parameters.
fn lml_and_gradient<const N: usize, const D: usize, const M: usize>(
    gp: &GaussianProcess<N, D, M>,
    kernel: &Kernel<D>,
    fit_noise: bool,
) -> Result<(f64, [f64; 10]), GpError> {
    let post = posterior_with(gp, kernel)?;
    let (n, chol, alpha, xs) = (post.n, &post.chol, &post.alpha, &post.xs);
    // K⁻¹ column by column from the factor.
    let mut inv = [[0.0; N]; N];
    for c in 0..n {
        let mut e = [0.0; N];
        e[c] = 1.0;
        solve_lower(chol, n, &mut e);
        solve_upper(chol, n, &mut e);
        for r in 0..n {
            inv[r][c] = e[r];
        }
    }
    let mut grad = [0.0; 10];
    for i in 0..n {
        for j in 0..n {
            let aa: f64 = alpha.iter().map(|a| a[i] * a[j]).sum();
            let w = 0.5 * (aa - M as f64 * inv[i][j]);
            let (k, dl) = kernel.eval_with_gradient(&xs[i], &xs[j]);
            grad[0] += w * k;
            for d in 0..D {
                grad[1 + d] += w * dl[d];
            }
            if i == j && fit_noise {
                grad[1 + D] += w * kernel.noise;
            }
        }
    }
    Ok((post.log_marginal_likelihood(), grad))
}

impl<const N: usize, const D: usize, const M: usize> GaussianProcess<N, D, M> {
    /// Fits the kernel's hyper-parameters to the window by maximising the log marginal
    /// likelihood, installs the result and reports it. Steps that make the kernel matrix
    /// singular are rejected like steps that lower the likelihood.
    ///
    /// # Errors
    /// [`GpError::NotFittable`] for the autocovariance models or D > 8; [`GpError::Empty`];
    /// [`GpError::Singular`] when even the starting kernel cannot be factorised.
    pub fn fit(&mut self, options: &FitOptions) -> Result<FitReport<D>, GpError> {
        if self.config().model != CovarianceModel::Kernel || D > 8 {
            return Err(GpError::NotFittable);
        }
        let (lo, hi) = options.bounds;
        let factor_ok = options.max_factor.is_none_or(|f| f.is_finite() && f >= 1.0);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo && factor_ok) {
            return Err(GpError::InvalidKernel);
        }
        let fit_noise = options.fit_noise && self.config().kernel.noise > 0.0;
        let base = self.config().kernel;
        let (mut p, count) = to_params(&base);
        let active = if fit_noise { count } else { count - 1 };
        // Per log parameter: [lower, upper].
        let ln_factor = options.max_factor.map_or(f64::INFINITY, libm::log);
        let mut range = [(libm::log(lo), libm::log(hi)); 10];
        for (v, r) in p[..active].iter_mut().zip(range.iter_mut()) {
            *v = v.clamp(r.0, r.1);
            *r = ((*v - ln_factor).max(r.0), (*v + ln_factor).min(r.1));
        }
        let mut kernel = from_params(&base, &p, fit_noise);
        let (mut lml, mut grad) = lml_and_gradient(self, &kernel, fit_noise)?;
        let initial = lml;
        let mut step = 0.5;
        let mut iterations = 1;
        let mut converged = false;
        while iterations < options.max_iterations {
            let norm = libm::sqrt(grad[..active].iter().map(|g| g * g).sum::<f64>());
            if !(norm > 1e-6) {
                converged = true;
                break;
            }
            // Try a step along the normalised gradient; shrink until it improves.
            let mut accepted = false;
            while step > 1e-8 && iterations < options.max_iterations {
                let mut q = p;
                for ((v, g), r) in q[..active].iter_mut().zip(&grad[..active]).zip(&range) {
                    *v = (*v + step * g / norm).clamp(r.0, r.1);
                }
                let candidate = from_params(&base, &q, fit_noise);
                iterations += 1;
                match lml_and_gradient(self, &candidate, fit_noise) {
                    Ok((l, g)) if l > lml => {
                        (p, kernel, lml, grad) = (q, candidate, l, g);
                        step *= 1.6;
                        accepted = true;
                        break;
                    }
                    _ => step *= 0.3,
                }
            }
            if !accepted {
                converged = step <= 1e-8;
                break;
            }
        }
        self.set_kernel(kernel)?;
        Ok(FitReport {
            kernel,
            initial_log_marginal_likelihood: initial,
            log_marginal_likelihood: lml,
            iterations,
            converged,
        })
    }
}
