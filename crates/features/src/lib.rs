#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod gradient;
mod harris;
mod homography;
mod integral;
#[cfg(feature = "std")]
pub mod io;
mod matching;
mod refine;
mod strongest;
pub mod surf;
mod zone;

pub use harris::{
    best_corners, corners_in_zone, harris_response, Corner, CornerMeasure, Gradient, HarrisConfig,
};
pub use homography::{
    estimate_homography, homography_dlt, transfer_error, Homography, HomographyError,
    HomographyEstimate,
};
pub use integral::IntegralImage;
pub use matching::{match_descriptors, Match, MatchConfig};
pub use refine::{refine_corner, RefineConfig};
/// The image views live in relais-image (so crates that only need an image need nothing
/// else); re-exported here for the users of this crate.
pub use relais_image::{ImageError, ImageView, ImageViewMut};
pub use zone::Zone;
