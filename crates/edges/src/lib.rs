#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod cao;
mod moving_edge;
mod pose;
mod tracker;
mod wireframe;

pub use cao::{CaoError, CaoErrorKind, CaoModel, Circle, Cylinder, Face, FaceKind};
pub use moving_edge::{find_sites, MovingEdgeConfig, Site};
pub use pose::{
    estimate_pose, estimate_pose_hybrid, EdgePose, EdgePoseConfig, EdgePoseError, PointMatch,
};
/// The image type the tracker reads (8-bit grey, borrowed rows), from relais-features.
pub use relais_features::ImageView;
pub use tracker::{half_level, EdgeTracker, TrackerConfig, HYBRID_MIN_POINTS};
pub use wireframe::{Plane, Segment, Wireframe, WireframeError};
