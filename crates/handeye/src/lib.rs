#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod axxb;
mod error;
mod gps;
mod imu_camera;
mod refine;
mod robot_world;
pub mod so3;

pub use axxb::{hand_eye, HandEye, HandEyeMethod, Rigid, TSAI_OPENCV_RANGE_DEG};
pub use error::CalibError;
pub use gps::{register_thesis, register_umeyama, register_umeyama_2d, rotation_of, Registration};
pub use imu_camera::{
    imu_camera_gravity, imu_camera_thesis, theta_gw, ImuCamera, OnlineRgw, OrientationPair,
};
pub use refine::{refine_hand_eye, refine_imu_camera};
pub use robot_world::{robot_world_li, robot_world_shah, RobotWorld};
