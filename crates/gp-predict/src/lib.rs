#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod autocovariance;
mod correct;
mod error;
mod fit;
mod gp;
mod kernel;
mod linalg;
mod prediction;

pub use correct::{correct_pose, euler_correction, CorrectedPose};
pub use error::GpError;
pub use fit::{FitOptions, FitReport};
pub use gp::{CovarianceModel, GaussianProcess, GpConfig, Posterior, PriorMean};
pub use kernel::{Kernel, KernelKind};
pub use prediction::Prediction;
