//! The assistance error model (thesis §5.2.2): while vision is valid, the error of the
//! GPS + IMU pose against it is learned; while vision is lost, it is predicted and
//! corrects the assistance pose (eq. 5.9–5.10), with its predictive spread.
//!
//! Inputs x: GPS x, y in W (m) and the IMU's Euler angles (rad). Outputs: the position
//! error (vision − GPS: x, y, and the camera height above [`crate::SupervisorConfig`]'s
//! eye height, m) and the orientation error (Euler angles of R_CW,vision R_CW,IMUᵀ, rad),
//! each a GP of its own: metres and radians do not share a signal variance.

use relais_gp_predict::{
    CovarianceModel, FitOptions, GaussianProcess, GpConfig, Kernel, KernelKind, PriorMean,
};

/// Samples of the prediction window (thesis: the 5 most recent).
pub const GP_WINDOW: usize = 5;
/// GP inputs: GPS x, y (m) and the IMU's roll, pitch, yaw (rad).
pub const GP_INPUTS: usize = 5;
/// Samples the hyper-parameters are fitted on (one per GPS fix: about the last 30 s).
/// Hyper-parameters describe the error process, not the window: five samples cannot
/// tell a length scale, thirty can bound it.
pub const GP_FIT_HISTORY: usize = 30;
/// New samples between two fits (and the fewest the first fit waits for is twice this).
pub const GP_FIT_EVERY: usize = 5;

/// How the assistance error is predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorModel {
    /// No correction: the assistance pose is the raw GPS + IMU one (no spread known).
    Off,
    /// The mean of the window's errors, its spread their sample standard deviation.
    WindowMean,
    /// Gaussian-process regression (eq. 5.6–5.7) with [`ErrorSettings::covariance`].
    Process,
}

/// Settings of the assistance error model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ErrorSettings {
    /// The model (default [`ErrorModel::Process`]).
    pub model: ErrorModel,
    /// How the GP builds its covariance (default a stationary kernel; the thesis's
    /// eq. 5.8 is [`CovarianceModel::InputAutocovariance`]).
    pub covariance: CovarianceModel,
    /// The position error's kernel (signal variance and noise in m²): the starting point
    /// of the fit. A 4 m length scale on position: GPS errors decorrelate over a few
    /// metres of walking (multipath geometry changes).
    pub position_kernel: Kernel<GP_INPUTS>,
    /// The orientation error's kernel (variances in rad²).
    pub rotation_kernel: Kernel<GP_INPUTS>,
    /// Hyper-parameters fitted online on the last [`GP_FIT_HISTORY`] samples every
    /// [`GP_FIT_EVERY`] new ones (kernel covariance only; `None`: the kernels as given).
    pub fit: Option<FitOptions>,
}

impl Default for ErrorSettings {
    fn default() -> Self {
        let mut fit = FitOptions::default();
        // Each hyper-parameter within 10× of the kernels below.
        fit.max_factor = Some(10.0);
        ErrorSettings {
            model: ErrorModel::Process,
            covariance: CovarianceModel::Kernel,
            position_kernel: Kernel::new(
                KernelKind::SquaredExponential,
                1.0,
                [4.0, 4.0, 0.3, 0.3, 0.5],
                0.05,
            ),
            rotation_kernel: Kernel::new(
                KernelKind::SquaredExponential,
                1e-4,
                [4.0, 4.0, 0.3, 0.3, 0.5],
                5e-6,
            ),
            fit: Some(fit),
        }
    }
}

/// A predicted assistance error and its spread (σ of a new observation, per output).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorPrediction {
    /// Position error x, y, z, m.
    pub position: [f64; 3],
    /// Its σ per axis, m.
    pub position_std: [f64; 3],
    /// Euler-angle error, rad.
    pub rotation: [f64; 3],
    /// Its σ per angle, rad.
    pub rotation_std: [f64; 3],
}

type Window = GaussianProcess<GP_WINDOW, GP_INPUTS, 3>;
type History = GaussianProcess<GP_FIT_HISTORY, GP_INPUTS, 3>;

/// The learned assistance error: prediction windows and the fitting history.
#[derive(Debug, Clone)]
pub struct ErrorPredictor {
    settings: ErrorSettings,
    position: Window,
    rotation: Window,
    position_history: History,
    rotation_history: History,
    since_fit: usize,
    fits: u32,
}

fn window_config(kernel: Kernel<GP_INPUTS>, covariance: CovarianceModel) -> GpConfig<GP_INPUTS, 3> {
    let mut c = GpConfig::new(kernel);
    c.prior = PriorMean::WindowMean;
    c.model = covariance;
    c
}

impl ErrorPredictor {
    /// An empty model; `None` when a kernel is invalid.
    pub fn new(settings: ErrorSettings) -> Option<Self> {
        let window = |k| Window::new(window_config(k, settings.covariance)).ok();
        let history = |k| History::new(window_config(k, CovarianceModel::Kernel)).ok();
        Some(ErrorPredictor {
            position: window(settings.position_kernel)?,
            rotation: window(settings.rotation_kernel)?,
            position_history: history(settings.position_kernel)?,
            rotation_history: history(settings.rotation_kernel)?,
            settings,
            since_fit: 0,
            fits: 0,
        })
    }

    /// Learns one sample (non-finite ones are ignored) and refits when it is time.
    pub fn push(&mut self, x: [f64; GP_INPUTS], position: [f64; 3], rotation: [f64; 3]) {
        if self.position.push(x, position).is_err() || self.rotation.push(x, rotation).is_err() {
            return;
        }
        let _ = self.position_history.push(x, position);
        let _ = self.rotation_history.push(x, rotation);
        self.since_fit += 1;
        let first = self.fits == 0 && self.position_history.len() < 2 * GP_FIT_EVERY;
        if self.since_fit >= GP_FIT_EVERY && !first {
            self.refit();
        }
    }

    /// Fits both kernels from the configured ones on the history and installs them in
    /// the windows (a failed fit keeps the kernels in use).
    fn refit(&mut self) {
        self.since_fit = 0;
        let Some(options) = self
            .settings
            .fit
            .filter(|_| self.settings.covariance == CovarianceModel::Kernel)
        else {
            return;
        };
        let pairs = [
            (
                &mut self.position_history,
                &mut self.position,
                self.settings.position_kernel,
            ),
            (
                &mut self.rotation_history,
                &mut self.rotation,
                self.settings.rotation_kernel,
            ),
        ];
        for (history, window, start) in pairs {
            if history.set_kernel(start).is_err() {
                continue;
            }
            if let Ok(report) = history.fit(&options) {
                if window.set_kernel(report.kernel).is_ok() {
                    self.fits = self.fits.saturating_add(1);
                }
            }
        }
    }

    /// The predicted error at `x`; `None` with the model off, no sample yet, or a
    /// numerical failure.
    pub fn predict(&self, x: &[f64; GP_INPUTS]) -> Option<ErrorPrediction> {
        let (p, ps, r, rs) = match self.settings.model {
            ErrorModel::Off => return None,
            ErrorModel::WindowMean => {
                let (p, ps) = window_mean(&self.position)?;
                let (r, rs) = window_mean(&self.rotation)?;
                (p, ps, r, rs)
            }
            ErrorModel::Process => {
                let p = self.position.predict(x).ok()?;
                let r = self.rotation.predict(x).ok()?;
                (p.mean, p.std, r.mean, r.std)
            }
        };
        let all = p.iter().chain(&ps).chain(&r).chain(&rs);
        let finite = all.clone().all(|v| v.is_finite());
        finite.then_some(ErrorPrediction {
            position: p,
            position_std: ps,
            rotation: r,
            rotation_std: rs,
        })
    }

    /// The kernels in use (fitted or as configured): position, orientation.
    pub fn kernels(&self) -> (Kernel<GP_INPUTS>, Kernel<GP_INPUTS>) {
        (self.position.config().kernel, self.rotation.config().kernel)
    }

    /// Kernels installed by a fit so far (two per successful refit).
    pub fn fits(&self) -> u32 {
        self.fits
    }
}

/// The window's mean and sample σ per output (from a single sample, σ is the kernel's
/// noise).
fn window_mean(gp: &Window) -> Option<([f64; 3], [f64; 3])> {
    let n = gp.len();
    if n == 0 {
        return None;
    }
    if n == 1 {
        let (_, y) = gp.samples().next()?;
        return Some((*y, [libm::sqrt(gp.config().kernel.noise); 3]));
    }
    let mut mean = [0.0; 3];
    for (_, y) in gp.samples() {
        for (m, v) in mean.iter_mut().zip(y) {
            *m += v / n as f64;
        }
    }
    let mut var = [0.0; 3];
    for (_, y) in gp.samples() {
        for ((s, v), m) in var.iter_mut().zip(y).zip(&mean) {
            *s += (v - m) * (v - m) / (n - 1) as f64;
        }
    }
    Some((mean, var.map(libm::sqrt)))
}
