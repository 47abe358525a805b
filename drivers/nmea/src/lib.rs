#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod decode;
mod fields;
mod fix;
mod framer;
#[cfg(feature = "std")]
mod receiver;
mod sentence;
mod sentences;

pub use decode::{decode, DecodeError, Decoded};
pub use fields::BadFields;
pub use fix::{CovarianceSource, FixAssembler, GpsFix};
pub use framer::{Framed, Framer, FramerStats, Rejection, DEFAULT_MAX_LEN};
#[cfg(feature = "std")]
pub use receiver::{ReceivedSentence, Receiver, ReceiverError, Reconnecting};
pub use sentence::{parse_gst, parse_hdt, Gst, Hdt, ParseError, Sentence};
pub use sentences::{
    mode_as_quality, parse_gga, parse_gll, parse_gns, parse_gsa, parse_gsv, parse_rmc, parse_vtg,
    parse_zda, Gga, Gll, Gns, Gsa, Gsv, Rmc, SatelliteInView, Vtg, Zda,
};
