#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod config;
mod error;
mod estimator;
mod iterations;
mod line;
mod plane;
mod rng;
mod run;
mod sample;

pub use config::{Config, Scoring};
pub use error::Error;
pub use estimator::{Estimator, MAX_SAMPLE_SIZE};
pub use iterations::required_iterations;
pub use line::{Line2, LineEstimator};
pub use plane::{Plane3, PlaneEstimator};
pub use rng::SplitMix64;
pub use run::{ransac, Estimate, StopReason};
