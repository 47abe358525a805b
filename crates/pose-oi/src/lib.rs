#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod absolute_orientation;
mod compare;
mod covariance;
mod error;
mod homography_init;
mod oi;
mod p3p;
mod polynomial;
mod precompute;
mod refine;
mod robust;

pub use compare::{pose_trace, poses_agree, reprojection_stats, rotation_angle, ReprojectionStats};
pub use covariance::{pose_covariance, PoseCovariance};
pub use error::PoseError;
pub use oi::{solve_oi, solve_pose, Init, OiConfig, OiSolution, MAX_STARTS};
pub use p3p::{p3p, p3p_disambiguated, P3pSolutions};
/// The pose type lives with the camera model, so crates that only carry poses need no
/// solver.
pub use relais_camera_model::Pose;
pub use robust::{solve_robust, RobustConfig, RobustSolution};
