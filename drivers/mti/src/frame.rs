//! Xbus frame encoding and decoding.

/// The preamble.
pub const PREAMBLE: u8 = 0xFA;
/// The master / host bus identifier.
pub const BID_MASTER: u8 = 0xFF;
/// Largest payload the protocol allows (extended frames).
pub const MAX_PAYLOAD: usize = 2048;
const RAW: usize = MAX_PAYLOAD + 8;

/// Why a frame could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// The payload exceeds the maximum.
    TooLong {
        /// Bytes given.
        len: usize,
    },
    /// The output buffer is too short.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::TooLong { len } => write!(f, "payload of {len} bytes exceeds the maximum"),
            FrameError::BufferTooSmall { needed } => {
                write!(f, "buffer too small: {needed} bytes needed")
            }
        }
    }
}

impl core::error::Error for FrameError {}

/// Bytes of the frame carrying `len` payload bytes.
pub fn frame_len(len: usize) -> usize {
    len + if len >= 255 { 7 } else { 5 }
}

/// Encodes a frame into `out`; returns its length.
///
/// ```
/// use relais_mti::{encode, BID_MASTER};
/// let mut buf = [0u8; 8];
/// let n = encode(BID_MASTER, 0x30, &[], &mut buf)?; // GoToConfig
/// assert_eq!(&buf[..n], &[0xFA, 0xFF, 0x30, 0x00, 0xD1]);
/// # Ok::<(), relais_mti::FrameError>(())
/// ```
///
/// # Errors
/// [`FrameError::TooLong`] above [`MAX_PAYLOAD`], [`FrameError::BufferTooSmall`].
pub fn encode(bid: u8, mid: u8, data: &[u8], out: &mut [u8]) -> Result<usize, FrameError> {
    let len = data.len();
    if len > MAX_PAYLOAD {
        return Err(FrameError::TooLong { len });
    }
    let n = frame_len(len);
    if out.len() < n {
        return Err(FrameError::BufferTooSmall { needed: n });
    }
    out[0] = PREAMBLE;
    out[1] = bid;
    out[2] = mid;
    let start = if len >= 255 {
        out[3] = 0xFF;
        out[4] = (len >> 8) as u8;
        out[5] = (len & 0xFF) as u8;
        6
    } else {
        out[3] = len as u8;
        4
    };
    out[start..start + len].copy_from_slice(data);
    let sum = out[1..start + len]
        .iter()
        .fold(0u8, |a, b| a.wrapping_add(*b));
    out[start + len] = sum.wrapping_neg();
    Ok(n)
}

/// A decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame<'a> {
    /// Bus identifier.
    pub bid: u8,
    /// Message identifier.
    pub mid: u8,
    /// Payload.
    pub data: &'a [u8],
}

/// What the decoder returned, skipped and dropped, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Frames returned.
    pub frames: u64,
    /// Bytes not part of a returned frame.
    pub bytes_skipped: u64,
    /// Candidate frames with a bad checksum.
    pub bad_checksum: u64,
    /// Candidate frames announcing more than the maximum payload.
    pub too_long: u64,
    /// Candidate frames with an extended length below 255.
    pub bad_extended_length: u64,
}

/// Incremental Xbus decoder. After garbage or a damaged candidate frame it searches the
/// bytes it had taken, from the one after the failed preamble, for the next preamble — so
/// a frame hidden inside a false start is found and only the damaged frame is lost.
#[derive(Debug, Clone)]
pub struct Decoder {
    raw: [u8; RAW],
    raw_len: usize,
    /// Index in `replay` of the current candidate's preamble, if it began there.
    start_in_replay: Option<usize>,
    replay: [u8; RAW],
    replay_pos: usize,
    replay_end: usize,
    max_payload: usize,
    /// A frame found while resynchronising, held until the next byte confirms it.
    tentative: bool,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder accepting payloads up to [`MAX_PAYLOAD`].
    pub fn new() -> Self {
        Self::with_max_payload(MAX_PAYLOAD)
    }

    /// A decoder that rejects frames announcing more than `max_payload` bytes (capped at
    /// [`MAX_PAYLOAD`]).
    pub fn with_max_payload(max_payload: usize) -> Self {
        Decoder {
            raw: [0; RAW],
            raw_len: 0,
            start_in_replay: None,
            replay: [0; RAW],
            replay_pos: 0,
            replay_end: 0,
            max_payload: max_payload.min(MAX_PAYLOAD),
            tentative: false,
            stats: DecoderStats::default(),
        }
    }

    /// The counters.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// The end of the stream: a frame still waiting for confirmation is returned, and an
    /// incomplete candidate is searched again for the frames it may hide (a false
    /// preamble near the end can announce more bytes than the stream has).
    pub fn finish(&mut self, mut on_frame: impl FnMut(Frame<'_>)) {
        loop {
            if self.tentative {
                self.tentative = false;
                self.emit(&mut on_frame);
            } else if self.raw_len > 0 {
                self.reject();
                self.feed_with(&[], &mut on_frame);
            } else {
                return;
            }
        }
    }

    fn emit(&mut self, on_frame: &mut impl FnMut(Frame<'_>)) {
        let header = if self.raw[3] == 0xFF { 6 } else { 4 };
        let len = self.raw_len - header - 1;
        self.stats.frames += 1;
        self.raw_len = 0;
        self.start_in_replay = None;
        on_frame(Frame {
            bid: self.raw[1],
            mid: self.raw[2],
            data: &self.raw[header..header + len],
        });
    }

    /// Feeds bytes; `on_frame` receives every complete frame with a valid checksum.
    pub fn feed(&mut self, input: &[u8], mut on_frame: impl FnMut(Frame<'_>)) {
        self.feed_with(input, &mut on_frame);
    }

    fn feed_with(&mut self, input: &[u8], on_frame: &mut impl FnMut(Frame<'_>)) {
        let mut i = 0;
        loop {
            let (byte, from_replay_at) = if self.replay_pos < self.replay_end {
                let at = self.replay_pos;
                self.replay_pos += 1;
                (self.replay[at], Some(at))
            } else if i < input.len() {
                i += 1;
                (input[i - 1], None)
            } else {
                return;
            };
            self.step(byte, from_replay_at, on_frame);
        }
    }

    fn step(
        &mut self,
        byte: u8,
        from_replay_at: Option<usize>,
        on_frame: &mut impl FnMut(Frame<'_>),
    ) {
        if self.tentative {
            self.tentative = false;
            if byte == PREAMBLE {
                self.emit(on_frame);
            } else {
                // An 8-bit checksum passes by chance once in 256: a frame found while
                // resynchronising must be followed by a preamble.
                self.raw[self.raw_len] = byte;
                self.raw_len += 1;
                self.stats.bad_checksum += 1;
                self.reject();
                return;
            }
        }
        if self.raw_len == 0 {
            if byte == PREAMBLE {
                self.raw[0] = byte;
                self.raw_len = 1;
                self.start_in_replay = from_replay_at;
            } else {
                self.stats.bytes_skipped += 1;
            }
            return;
        }
        self.raw[self.raw_len] = byte;
        self.raw_len += 1;
        let n = self.raw_len;
        if n < 4 {
            return;
        }
        let (header, len) = if self.raw[3] == 0xFF {
            if n < 6 {
                return;
            }
            let ext = usize::from(self.raw[4]) << 8 | usize::from(self.raw[5]);
            if ext < 255 {
                self.stats.bad_extended_length += 1;
                self.reject();
                return;
            }
            (6, ext)
        } else {
            (4, usize::from(self.raw[3]))
        };
        if len > self.max_payload {
            self.stats.too_long += 1;
            self.reject();
            return;
        }
        let total = header + len + 1;
        if n < total {
            return;
        }
        let sum = self.raw[1..total]
            .iter()
            .fold(0u8, |a, b| a.wrapping_add(*b));
        if sum != 0 {
            self.stats.bad_checksum += 1;
            self.reject();
            return;
        }
        if self.start_in_replay.is_some() {
            self.tentative = true;
            return;
        }
        self.emit(on_frame);
    }

    /// Drops the candidate's preamble and searches the rest of its bytes again.
    fn reject(&mut self) {
        self.stats.bytes_skipped += 1;
        match self.start_in_replay {
            // All of the candidate is still in the replay buffer: resume after its start.
            Some(k)
                if self.replay_pos <= self.replay_end
                    && k < self.replay_pos
                    && self.replay_pos - k == self.raw_len =>
            {
                self.replay_pos = k + 1;
            }
            _ => {
                let rest = self.raw_len - 1;
                // The candidate's bytes, then what the replay buffer still held.
                let pending = self.replay_end - self.replay_pos;
                let mut tmp = [0u8; RAW];
                tmp[..rest].copy_from_slice(&self.raw[1..self.raw_len]);
                let keep = pending.min(RAW - rest);
                tmp[rest..rest + keep]
                    .copy_from_slice(&self.replay[self.replay_pos..self.replay_pos + keep]);
                self.replay[..rest + keep].copy_from_slice(&tmp[..rest + keep]);
                self.replay_pos = 0;
                self.replay_end = rest + keep;
            }
        }
        self.raw_len = 0;
        self.start_in_replay = None;
    }
}
