//! The thesis's empirical-autocovariance models (eq. 5.8): a Toeplitz covariance over
//! the window's samples in time order, the query being the next sample.
//!
//! Eq. 5.8 normalises lag ℓ by N − ℓ; that Toeplitz matrix need not be positive
//! definite. When it is not (even with jitter), the biased estimate (÷ N), which always
//! is positive semi-definite, takes its place.

use crate::linalg::{factor_with_jitter, solve_lower, solve_upper};
use crate::prediction::{finite, Prediction};
use crate::{GpError, Kernel};

/// A window of samples in time order, as the autocovariance models read it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Window<const N: usize, const D: usize, const M: usize> {
    /// Inputs, the first `n` used.
    pub(crate) xs: [[f64; D]; N],
    /// Outputs, the first `n` used.
    pub(crate) ys: [[f64; M]; N],
    /// Samples in the window.
    pub(crate) n: usize,
    /// The prior mean per output.
    pub(crate) prior: [f64; M],
    /// The kernel (its variance, length scales and noise).
    pub(crate) kernel: Kernel<D>,
    /// The Cholesky jitter.
    pub(crate) jitter: f64,
}

/// The factor of the training covariance c(|i − j|) + noise δ_ij over `n` samples, and
/// whether the biased autocovariance had to be used.
fn factor<const N: usize>(
    n: usize,
    c: &dyn Fn(usize, bool) -> f64,
    noise: f64,
    jitter: f64,
) -> Result<([[f64; N]; N], bool), GpError> {
    let build = |biased: bool| {
        let mut k = [[0.0; N]; N];
        for (i, row) in k.iter_mut().enumerate().take(n) {
            for (j, v) in row.iter_mut().enumerate().take(n) {
                *v = c(i.abs_diff(j), biased);
            }
            row[i] += noise;
        }
        k
    };
    let mut k = build(false);
    if factor_with_jitter(&mut k, n, jitter).is_ok() {
        return Ok((k, false));
    }
    k = build(true);
    factor_with_jitter(&mut k, n, jitter.max(1e-12))?;
    Ok((k, true))
}

/// Mean (added to the prior) and latent variance of the next sample given the factor
/// `k`, the lag covariance `c` and the centred outputs.
fn next_sample<const N: usize>(
    k: &[[f64; N]; N],
    n: usize,
    c: &dyn Fn(usize) -> f64,
    centred: &[f64; N],
) -> (f64, f64) {
    let mut alpha = *centred;
    solve_lower(k, n, &mut alpha);
    solve_upper(k, n, &mut alpha);
    let mut kappa: [f64; N] = core::array::from_fn(|i| if i < n { c(n - i) } else { 0.0 });
    let mean: f64 = (0..n).map(|i| kappa[i] * alpha[i]).sum();
    solve_lower(k, n, &mut kappa);
    let v2: f64 = kappa[..n].iter().map(|v| v * v).sum();
    (mean, (c(0) - v2).max(0.0))
}

/// The window's outputs minus the prior mean, per output.
fn centred_outputs<const N: usize, const D: usize, const M: usize>(
    w: &Window<N, D, M>,
) -> ([[f64; N]; M], [f64; M]) {
    let (n, ys, prior) = (w.n, &w.ys, w.prior);
    let centred = core::array::from_fn(|m| {
        core::array::from_fn(|i| if i < n { ys[i][m] - prior[m] } else { 0.0 })
    });
    (centred, prior)
}

/// [`crate::CovarianceModel::InputAutocovariance`]: eq. 5.8 over the inputs, the query
/// `x` appended to the window's inputs.
pub(crate) fn predict_input<const N: usize, const D: usize, const M: usize>(
    w: &Window<N, D, M>,
    x: &[f64; D],
) -> Result<Prediction<M>, GpError> {
    let n = w.n;
    if n == 0 {
        return Err(GpError::Empty);
    }
    let (kernel, xs) = (w.kernel, &w.xs);
    // The inputs in units of the length scales, the query last (index n).
    let input = |i: usize| -> [f64; D] {
        let v = if i < n { &xs[i] } else { x };
        core::array::from_fn(|d| v[d] / kernel.length_scales[d])
    };
    let dot = |a: &[f64; D], b: &[f64; D]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let autocov = |lag: usize, biased: bool| -> f64 {
        let pairs = n + 1 - lag;
        let s: f64 = (0..pairs).map(|i| dot(&input(i), &input(i + lag))).sum();
        s / if biased { n + 1 } else { pairs } as f64
    };
    let zero_lag = autocov(0, false);
    // Identical (all-zero) inputs correlate fully, as a kernel's identical inputs do.
    let c = |lag: usize, biased: bool| -> f64 {
        let rho = if zero_lag > 0.0 {
            autocov(lag, biased) / zero_lag
        } else {
            1.0
        };
        kernel.variance * rho
    };
    let (k, biased) = factor::<N>(n, &c, kernel.noise, w.jitter)?;
    let (centred, prior) = centred_outputs(w);
    let mut out = Prediction {
        mean: prior,
        std: [0.0; M],
        std_latent: [0.0; M],
    };
    for m in 0..M {
        let (mean, latent) = next_sample(&k, n, &|lag| c(lag, biased), &centred[m]);
        out.mean[m] += mean;
        out.std_latent[m] = libm::sqrt(latent);
        out.std[m] = libm::sqrt(latent + kernel.noise);
    }
    finite(out)
}

/// [`crate::CovarianceModel::OutputAutocovariance`]: per output, the autocovariance of
/// its own window; the query's inputs are not used.
pub(crate) fn predict_output<const N: usize, const D: usize, const M: usize>(
    w: &Window<N, D, M>,
) -> Result<Prediction<M>, GpError> {
    let n = w.n;
    if n == 0 {
        return Err(GpError::Empty);
    }
    let noise = w.kernel.noise;
    let (centred, prior) = centred_outputs(w);
    let mut out = Prediction {
        mean: prior,
        std: [0.0; M],
        std_latent: [0.0; M],
    };
    for m in 0..M {
        let y = &centred[m];
        let autocov = |lag: usize, biased: bool| -> f64 {
            if lag >= n {
                return 0.0;
            }
            let s: f64 = (0..n - lag).map(|k| y[k] * y[k + lag]).sum();
            s / if biased { n } else { n - lag } as f64
        };
        let (k, biased) = factor::<N>(n, &autocov, noise, w.jitter)?;
        let (mean, latent) = next_sample(&k, n, &|lag| autocov(lag, biased), y);
        out.mean[m] += mean;
        out.std_latent[m] = libm::sqrt(latent);
        out.std[m] = libm::sqrt(latent + noise);
    }
    finite(out)
}
