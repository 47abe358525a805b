//! The supplementation state machine of relais (SPEC §5, thesis ch. 5), `no_std` and
//! allocation-free: vision by default; when a vision pose fails validation the assistance
//! pose (GPS position + IMU orientation, corrected by a Gaussian process trained while
//! vision was valid, with R_GW refined online) takes over; after a delay automatic
//! re-initialisation is attempted; a pose at every frame after the first.
//!
//! The supervisor does not see images: the caller runs the vision subsystem the state asks
//! for and passes its result, so firmware can run the assistance side alone.
//!
//! ```
//! use nalgebra::{Rotation3, Vector2, Vector3};
//! use relais_handeye::ImuCamera;
//! use relais_camera_model::Pose;
//! use relais_supply_fsm::{GpsFix, Source, State, Supervisor, SupervisorConfig, VisionResult};
//!
//! let calib = ImuCamera::identity();
//! let mut s = Supervisor::new(SupervisorConfig::default(), &calib)?;
//! let pose = Pose::new(Rotation3::identity(), -Vector3::new(0.0, 0.0, 1.6));
//! s.imu(0.0, Rotation3::identity());
//! s.gps(GpsFix { t: 0.0, xy: Vector2::new(0.3, -0.2), covariance: None });
//! let good = VisionResult { pose: Some(pose), points: 30, reprojection_mse: 1.0 };
//! assert_eq!(s.frame(0.0, Some(good)).state, State::VisionDominant);
//! // Vision fails: the assistance pose is shown.
//! s.imu(0.1, Rotation3::identity());
//! let out = s.frame(0.1, Some(VisionResult { pose: None, points: 0, reprojection_mse: 0.0 }));
//! assert_eq!((out.state, out.source), (State::AssistDominant, Source::Assistance));
//! # Ok::<(), relais_supply_fsm::FsmError>(())
//! ```
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod assistance;
mod config;
mod error;
mod learning;
mod output;
mod state;
mod supervisor;
mod validation;

pub use assistance::{
    ErrorModel, ErrorPrediction, ErrorPredictor, ErrorSettings, GP_FIT_EVERY, GP_FIT_HISTORY,
    GP_INPUTS, GP_WINDOW,
};
pub use config::SupervisorConfig;
pub use error::FsmError;
pub use output::{GpsFix, Output, Source, TransitionRecord};
pub use state::{State, Transition};
pub use supervisor::Supervisor;
pub use validation::{
    validate, GpsSigmaSource, MotionPrediction, Reference, Rejection, ValidationConfig,
    VisionResult,
};
