//! The relais per-frame pipeline (SPEC §5): sensor time alignment, semi-automatic
//! initialisation, KLT tracking, RANSAC + OI pose, validation, GP-corrected assistance,
//! automatic re-initialisation and the supplementation state machine — with per-stage
//! timings, and a loosely coupled Kalman filter running beside it as the baseline the
//! thesis argued against.
//!
//! Frames: W world, C camera (x right, y down, z forward), I IMU, G IMU global;
//! R_CW = R_CI R_IG R_GW; metres, pixels, seconds.

pub mod coast;
pub mod coast_calibration;
mod config;
pub mod edge_vision;
mod ekf;
pub mod image_homography;
pub mod locate;
pub mod model_build;
pub mod model_file;
mod pipeline;
pub mod self_calibration;
mod sensors;
pub mod surf_features;
pub mod triangulate;
mod vision;

pub use config::{Calibration, Fallback, ModelPoint, Settings};
pub use ekf::{Ekf, EkfConfig};
pub use pipeline::{
    FrameRecord, Localizer, LocalizerError, Relocation, Timings, Uncertainty, VisionModel,
};
pub use relais_geodesy::GridToLocal;
pub use self_calibration::{Found, SelfCalibrationConfig, Unknowns};
pub use sensors::{gps_fixes, nmea_rejected, ImuTrack, InertialSample, WorldFix};
pub use vision::{reprojection_mse, ModelSupport, Tracked, Vision, SUPPORT_PX};
