#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod error;
mod level0;
mod patch;
mod pyramid;
mod solve;
mod track;

pub use error::KltError;
pub use pyramid::{Pixel, Pyramid, PyramidBuffer, Source, MAX_LEVELS};
pub use track::{track, KltConfig, Motion, Status, Track, CONSENSUS_MIN, MAX_WINDOW};

/// Pyramid levels the command line and the examples use unless told otherwise: level 0
/// and three halvings (OpenCV's `maxLevel = 3`), enough for motions of about 60 px with
/// the default window.
pub const DEFAULT_LEVELS: usize = 4;
