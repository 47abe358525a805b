#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod error;
mod gradient;
mod harris;
mod homography;
mod image;
mod integral;
#[cfg(feature = "std")]
pub mod io;
mod lanes;
mod matching;
mod refine;
mod strongest;
pub mod surf;
mod zone;

pub use error::ImageError;
pub use harris::{
    best_corners, corners_in_zone, harris_response, Corner, CornerMeasure, Gradient, HarrisConfig,
};
pub use homography::{
    estimate_homography, homography_dlt, transfer_error, Homography, HomographyError,
    HomographyEstimate,
};
pub use image::{ImageView, ImageViewMut};
pub use integral::IntegralImage;
pub use matching::{match_descriptors, Match, MatchConfig};
pub use refine::{refine_corner, RefineConfig};
pub use zone::Zone;
