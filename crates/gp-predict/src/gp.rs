//! The sliding-window Gaussian process: training window, posterior, prediction
//! (eq. 5.6–5.7 of the thesis), log marginal likelihood.

use crate::autocovariance::Window;
use crate::linalg::{factor_with_jitter, solve_lower, solve_upper};
use crate::prediction::{finite, Prediction};
use crate::{GpError, Kernel};

/// The prior mean m subtracted from the outputs before the GP sees them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PriorMean<const M: usize> {
    /// m = 0: far from the data the prediction decays to zero.
    Zero,
    /// A fixed m.
    Constant([f64; M]),
    /// m = mean of the window's outputs: a biased error (GPS minus vision) is predicted
    /// as that bias far from the data instead of decaying to zero.
    WindowMean,
}

/// How cov(y_i, y_j) is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CovarianceModel {
    /// The stationary [`Kernel`] on the inputs (the standard, and the default).
    Kernel,
    /// The thesis's eq. 5.8 as written: cov(y_i, y_j) from the empirical autocovariance
    /// of the *inputs* x_n at the lag |i − j| (the inner product x_n · x_{n+|i−j|}
    /// averaged over the N − |i − j| pairs), the query appended as the sequence's next
    /// sample. The inputs are divided by the kernel's length scales (units), and the
    /// autocovariance is normalised by its lag-0 value and scaled by the kernel's signal
    /// variance, so that the predictive variance is in the outputs' units; the noise is
    /// the kernel's. The inputs are not centred, as in eq. 5.8: far from the origin every
    /// lag correlates almost fully and the prediction tends to the window's mean.
    InputAutocovariance,
    /// A variant of eq. 5.8 over the *outputs*: per output, the autocovariance of the
    /// window's prior-mean-subtracted outputs at the lag between sample indices; the
    /// query is the next sample in time and its inputs are not used. Lags beyond the
    /// window count as uncorrelated.
    OutputAutocovariance,
}

/// Settings of a [`GaussianProcess`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct GpConfig<const D: usize, const M: usize> {
    /// Covariance function and observation noise.
    pub kernel: Kernel<D>,
    /// Prior mean (default: the window mean).
    pub prior: PriorMean<M>,
    /// Added to the kernel diagonal for numerical stability (default 1e-10); raised
    /// tenfold, up to 1e-4 of the mean diagonal, while the matrix is not positive
    /// definite.
    pub jitter: f64,
    /// Covariance model (default the kernel).
    pub model: CovarianceModel,
}

impl<const D: usize, const M: usize> GpConfig<D, M> {
    /// Settings with the window-mean prior, jitter 1e-10 and the kernel model.
    pub fn new(kernel: Kernel<D>) -> Self {
        GpConfig {
            kernel,
            prior: PriorMean::WindowMean,
            jitter: 1e-10,
            model: CovarianceModel::Kernel,
        }
    }

    fn validate(&self) -> Result<(), GpError> {
        self.kernel.validate()?;
        if let PriorMean::Constant(m) = self.prior {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(GpError::NonFinite);
            }
        }
        if self.jitter.is_finite() && self.jitter >= 0.0 {
            Ok(())
        } else {
            Err(GpError::InvalidKernel)
        }
    }
}

/// Gaussian-process regression over a sliding window of the `N` most recent samples
/// (x ∈ R^D, y ∈ R^M); every output is an independent GP with the same covariance.
///
/// ```
/// use relais_gp_predict::{GaussianProcess, GpConfig, Kernel, KernelKind};
/// let kernel = Kernel::new(KernelKind::SquaredExponential, 1.0, [2.0], 0.01);
/// let mut gp = GaussianProcess::<5, 1, 1>::new(GpConfig::new(kernel))?;
/// for x in [0.0, 1.0, 2.0, 3.0, 4.0, 5.0] {
///     gp.push([x], [0.5 * x])?; // the oldest sample drops out at the sixth
/// }
/// assert_eq!(gp.len(), 5);
/// let p = gp.predict(&[4.5])?;
/// assert!((p.mean[0] - 2.25).abs() < 0.05 && p.std[0] < 0.2);
/// # Ok::<(), relais_gp_predict::GpError>(())
/// ```
#[derive(Debug, Clone)]
pub struct GaussianProcess<const N: usize, const D: usize, const M: usize> {
    config: GpConfig<D, M>,
    xs: [[f64; D]; N],
    ys: [[f64; M]; N],
    /// Index of the oldest sample.
    head: usize,
    len: usize,
}

/// The factorised posterior of a window (stationary kernel): reusable for many queries.
#[derive(Debug, Clone)]
pub struct Posterior<const N: usize, const D: usize, const M: usize> {
    kernel: Kernel<D>,
    pub(crate) xs: [[f64; D]; N],
    pub(crate) n: usize,
    /// Lower Cholesky factor of K + (σ_w² + jitter) I.
    pub(crate) chol: [[f64; N]; N],
    /// K⁻¹ (y_m − m_m) per output.
    pub(crate) alpha: [[f64; N]; M],
    prior: [f64; M],
    log_marginal_likelihood: f64,
    jitter: f64,
}

impl<const N: usize, const D: usize, const M: usize> GaussianProcess<N, D, M> {
    /// An empty window.
    ///
    /// # Errors
    /// [`GpError::InvalidKernel`], [`GpError::NonFinite`] for a bad constant prior.
    pub fn new(config: GpConfig<D, M>) -> Result<Self, GpError> {
        config.validate()?;
        Ok(GaussianProcess {
            config,
            xs: [[0.0; D]; N],
            ys: [[0.0; M]; N],
            head: 0,
            len: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &GpConfig<D, M> {
        &self.config
    }

    /// Replaces the kernel (after fitting elsewhere, say).
    ///
    /// # Errors
    /// [`GpError::InvalidKernel`].
    pub fn set_kernel(&mut self, kernel: Kernel<D>) -> Result<(), GpError> {
        kernel.validate()?;
        self.config.kernel = kernel;
        Ok(())
    }

    /// Adds a sample; when the window is full the oldest one drops out.
    ///
    /// # Errors
    /// [`GpError::NonFinite`]; the window is unchanged.
    pub fn push(&mut self, x: [f64; D], y: [f64; M]) -> Result<(), GpError> {
        if x.iter().chain(&y).any(|v| !v.is_finite()) {
            return Err(GpError::NonFinite);
        }
        if N == 0 {
            return Ok(());
        }
        let slot = (self.head + self.len) % N;
        self.xs[slot] = x;
        self.ys[slot] = y;
        if self.len < N {
            self.len += 1;
        } else {
            self.head = (self.head + 1) % N;
        }
        Ok(())
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }

    /// The samples, oldest first.
    pub fn samples(&self) -> impl Iterator<Item = (&[f64; D], &[f64; M])> {
        (0..self.len).map(move |i| {
            let k = (self.head + i) % N;
            (&self.xs[k], &self.ys[k])
        })
    }

    /// The window in time order.
    pub(crate) fn ordered(&self) -> ([[f64; D]; N], [[f64; M]; N]) {
        let mut xs = [[0.0; D]; N];
        let mut ys = [[0.0; M]; N];
        for (i, (x, y)) in self.samples().enumerate() {
            xs[i] = *x;
            ys[i] = *y;
        }
        (xs, ys)
    }

    /// The window as the autocovariance models read it.
    fn window(&self) -> Window<N, D, M> {
        let (xs, ys) = self.ordered();
        Window {
            xs,
            ys,
            n: self.len,
            prior: self.prior_mean(),
            kernel: self.config.kernel,
            jitter: self.config.jitter,
        }
    }

    pub(crate) fn prior_mean(&self) -> [f64; M] {
        match self.config.prior {
            PriorMean::Zero => [0.0; M],
            PriorMean::Constant(m) => m,
            PriorMean::WindowMean => {
                let mut m = [0.0; M];
                for (_, y) in self.samples() {
                    for (a, v) in m.iter_mut().zip(y) {
                        *a += v;
                    }
                }
                m.map(|v| v / self.len.max(1) as f64)
            }
        }
    }

    /// Factorises the window under the stationary kernel.
    ///
    /// # Errors
    /// [`GpError::Empty`], [`GpError::Singular`], [`GpError::NotFittable`] for the
    /// autocovariance models (no stationary posterior: use [`Self::predict`]).
    pub fn posterior(&self) -> Result<Posterior<N, D, M>, GpError> {
        if self.config.model != CovarianceModel::Kernel {
            return Err(GpError::NotFittable);
        }
        posterior_with(self, &self.config.kernel)
    }

    /// Predictive mean and standard deviations at `x` (eq. 5.6–5.7).
    ///
    /// # Errors
    /// [`GpError::Empty`], [`GpError::NonFinite`], [`GpError::Singular`],
    /// [`GpError::Overflow`].
    pub fn predict(&self, x: &[f64; D]) -> Result<Prediction<M>, GpError> {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(GpError::NonFinite);
        }
        match self.config.model {
            CovarianceModel::Kernel => self.posterior()?.predict(x),
            CovarianceModel::InputAutocovariance => {
                crate::autocovariance::predict_input(&self.window(), x)
            }
            CovarianceModel::OutputAutocovariance => {
                crate::autocovariance::predict_output(&self.window())
            }
        }
    }

    /// log p(y | X, θ), summed over the outputs.
    ///
    /// # Errors
    /// As [`Self::posterior`].
    pub fn log_marginal_likelihood(&self) -> Result<f64, GpError> {
        Ok(self.posterior()?.log_marginal_likelihood())
    }
}

/// The posterior of `gp`'s window under `kernel`.
pub(crate) fn posterior_with<const N: usize, const D: usize, const M: usize>(
    gp: &GaussianProcess<N, D, M>,
    kernel: &Kernel<D>,
) -> Result<Posterior<N, D, M>, GpError> {
    let n = gp.len;
    if n == 0 {
        return Err(GpError::Empty);
    }
    let (xs, ys) = gp.ordered();
    let prior = gp.prior_mean();
    let mut k = [[0.0; N]; N];
    for i in 0..n {
        for j in 0..=i {
            let v = kernel.eval(&xs[i], &xs[j]);
            k[i][j] = v;
            k[j][i] = v;
        }
        k[i][i] += kernel.noise;
    }
    let jitter = factor_with_jitter(&mut k, n, gp.config.jitter)?;
    let mut alpha = [[0.0; N]; M];
    let mut lml = 0.0;
    let log_det: f64 = (0..n).map(|i| libm::log(k[i][i])).sum();
    for m in 0..M {
        let mut a: [f64; N] =
            core::array::from_fn(|i| if i < n { ys[i][m] - prior[m] } else { 0.0 });
        let centred = a;
        solve_lower(&k, n, &mut a);
        solve_upper(&k, n, &mut a);
        let fit: f64 = (0..n).map(|i| centred[i] * a[i]).sum();
        lml += -0.5 * fit - log_det - 0.5 * n as f64 * libm::log(2.0 * core::f64::consts::PI);
        alpha[m] = a;
    }
    if !lml.is_finite() || alpha.iter().flatten().any(|v| !v.is_finite()) {
        return Err(GpError::Overflow);
    }
    Ok(Posterior {
        kernel: *kernel,
        xs,
        n,
        chol: k,
        alpha,
        prior,
        log_marginal_likelihood: lml,
        jitter,
    })
}

impl<const N: usize, const D: usize, const M: usize> Posterior<N, D, M> {
    /// Predictive mean and standard deviations at `x`.
    ///
    /// # Errors
    /// [`GpError::NonFinite`], [`GpError::Overflow`].
    pub fn predict(&self, x: &[f64; D]) -> Result<Prediction<M>, GpError> {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(GpError::NonFinite);
        }
        let n = self.n;
        let mut kappa = [0.0; N];
        for i in 0..n {
            kappa[i] = self.kernel.eval(x, &self.xs[i]);
        }
        let mut mean = self.prior;
        for (m, a) in mean.iter_mut().zip(&self.alpha) {
            *m += (0..n).map(|i| kappa[i] * a[i]).sum::<f64>();
        }
        solve_lower(&self.chol, n, &mut kappa);
        let v2: f64 = kappa[..n].iter().map(|v| v * v).sum();
        let latent = (self.kernel.eval(x, x) - v2).max(0.0);
        let s_latent = libm::sqrt(latent);
        let s = libm::sqrt(latent + self.kernel.noise);
        finite(Prediction {
            mean,
            std: [s; M],
            std_latent: [s_latent; M],
        })
    }

    /// log p(y | X, θ), summed over the outputs.
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.log_marginal_likelihood
    }

    /// The jitter that made the kernel matrix factorisable.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
}
