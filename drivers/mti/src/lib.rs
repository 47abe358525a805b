//! Xsens MTi (Xbus) for relais, `no_std` and allocation-free: frames, typed messages,
//! MTData2 packets at all four precisions, the legacy MTData of the 2007-era MTi, and
//! [`ImuSample`] for the rest of the workspace ([`Attitude`], its time and orientation
//! alone, for firmware that needs no more); an `embedded-io` [`FrameReader`]; with the
//! `std` feature, a serial-port `Device` (wake, configure, stream with timeouts).
//!
//! Frames are `FA BID MID LEN [EXT_hi EXT_lo] DATA… CS`; the sum of every byte after the
//! preamble is ≡ 0 (mod 256); LEN 255 announces a big-endian 16-bit length. Every
//! multi-byte field is big-endian.
//!
//! ```
//! use relais_mti::{Decoder, ImuSample, Message};
//! // An MTData2 frame with PacketCounter 17 and a unit quaternion (Float32).
//! let frame = [
//!     0xFA, 0xFF, 0x36, 0x18, 0x10, 0x20, 0x02, 0x00, 0x11, 0x20, 0x10, 0x10, 0x3F, 0x80,
//!     0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x71,
//! ];
//! let mut samples = Vec::new();
//! Decoder::new().feed(&frame, |f| {
//!     if let Ok(Message::MtData2(payload)) = Message::decode(&f) {
//!         samples.push(ImuSample::from_mtdata2(payload));
//!     }
//! });
//! let s = samples[0]?;
//! assert_eq!(s.packet_counter, Some(17));
//! assert!(s.orientation.unwrap().r_ig.angle() < 1e-12);
//! # Ok::<(), relais_mti::SampleError>(())
//! ```
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod attitude;
#[cfg(feature = "std")]
mod device;
mod frame;
mod legacy;
mod message;
mod mtdata2;
mod reader;
mod sample;
mod wire;
mod xdi;

pub use attitude::Attitude;
#[cfg(feature = "std")]
pub use device::{Device, DeviceError, OwnedFrame};
pub use frame::{
    encode, frame_len, Decoder, DecoderStats, Frame, FrameError, BID_MASTER, MAX_PAYLOAD, PREAMBLE,
};
pub use legacy::{mode as output_mode, settings as output_settings, LegacyConfig, LegacyError};
pub use message::{
    mid, Baudrate, ErrorCode, FirmwareRevision, Message, MessageError, OutputConfiguration,
    OutputEntry, MAX_OUTPUTS, RATE_MAX,
};
pub use mtdata2::{
    packets, CalendarTime, GnssPvt, GnssSatInfo, MtData2Error, MtData2Writer, Packet, Packets,
    Reals, UtcTime, Value, MAX_REALS,
};
pub use reader::FrameReader;
pub use sample::{ImuSample, Orientation, SampleError};
pub use xdi::{CoordinateFrame, DataId, Layout, Precision, Quantity};
