#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod datum;
mod ecef;
mod ellipsoid;
mod enu;
mod error;
mod geodetic;
mod grid_local;
mod isometric;
mod lambert;
mod projection;

pub use datum::{Datum, HelmertShift};
pub use ecef::Ecef;
pub use ellipsoid::Ellipsoid;
pub use enu::{Enu, LocalFrame};
pub use error::Error;
pub use geodetic::Geodetic;
pub use grid_local::GridToLocal;
pub use isometric::{isometric_latitude, latitude_from_isometric};
pub use lambert::{LambertConic, Projected};
pub use projection::{AreaOfUse, LambertProjection};
