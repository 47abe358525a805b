#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod camera;
mod decompose;
mod distortion;
mod dlt;
mod error;
mod intrinsics;
mod pose;

pub use camera::Camera;
pub use decompose::{decompose_projection, Decomposition};
pub use distortion::Distortion;
pub use dlt::{calibrate_dlt, Calibration, MIN_CALIBRATION_POINTS};
pub use error::{CalibrationError, CameraError, ProjectError, UnprojectError};
pub use intrinsics::Intrinsics;
pub use pose::{rotation_angle, Pose};
