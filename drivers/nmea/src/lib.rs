#![doc = include_str!("../README.md")]
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod decode;
mod fix;
mod framer;
#[cfg(feature = "std")]
mod receiver;
mod sentence;

pub use decode::{decode, DecodeError, Decoded};
pub use fix::decimal as f32_decimal;
pub use fix::{CovarianceSource, FixAssembler, GpsFix};
pub use framer::{Framed, Framer, FramerStats, Rejection, DEFAULT_MAX_LEN};
pub use nmea0183;
#[cfg(feature = "std")]
pub use receiver::{ReceivedSentence, Receiver, ReceiverError, Reconnecting};
pub use sentence::{parse_gst, parse_hdt, Gst, Hdt, ParseError, Sentence};
