//! Xsens MTi (Xbus) for relais, `no_std` and allocation-free. This first part is the
//! frame layer: an encoder and an incremental decoder that resynchronises after garbage
//! or a damaged frame, losing only that frame. Messages (MTData2, configuration) and the
//! serial front end follow (issue 7).
//!
//! Frames are `FA BID MID LEN [EXT_hi EXT_lo] DATA… CS`; the sum of every byte after the
//! preamble is ≡ 0 (mod 256); LEN 255 announces a big-endian 16-bit length.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod frame;

pub use frame::{
    encode, frame_len, Decoder, DecoderStats, Frame, FrameError, BID_MASTER, MAX_PAYLOAD, PREAMBLE,
};
