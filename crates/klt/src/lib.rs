#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod affine;
mod config;
mod error;
mod gradient;
mod interpolate;
mod job;
mod level0;
mod point;
mod pyramid;
mod residual;
mod retry;
mod scratch;
mod solve;
mod track;
mod weights;
mod window;

pub use config::{KltConfig, Motion, Status, Track, CONSENSUS_MIN};
pub use error::KltError;
pub use pyramid::{Pixel, Pyramid, PyramidBuffer, Source, MAX_LEVELS};
/// The image views the pyramids are built from (relais-image's, which relais-features
/// re-exports too).
pub use relais_image::{ImageError, ImageView};
pub use scratch::KltScratch;
pub use track::{track, track_with};
pub use window::MAX_WINDOW;

/// Pyramid levels the command line and the examples use unless told otherwise: level 0
/// and three halvings (OpenCV's `maxLevel = 3`), enough for motions of about 60 px with
/// the default window.
pub const DEFAULT_LEVELS: usize = 4;
