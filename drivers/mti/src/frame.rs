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
    /// Candidate frames cut short by the end of the stream.
    pub truncated: u64,
    /// Candidates with a valid checksum dropped for a valid frame that begins inside them
    /// (a false preamble in junk whose checksum passed by chance).
    pub overlapped: u64,
}

/// Bytes the decoder holds: a candidate frame and the frames that may begin inside it.
const BUF: usize = 2 * RAW;
/// Bytes past a candidate and the frame inside it over which their readings are compared:
/// room for the frame after them.
const LOOKAHEAD: usize = RAW;

/// What the bytes from a preamble hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Candidate {
    /// Not all of the frame has arrived.
    NeedMore,
    /// Not a frame, and why.
    Invalid(Invalid),
    /// A frame of `total` bytes whose payload starts at `header`.
    Valid { header: usize, total: usize },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Invalid {
    Checksum,
    TooLong,
    ExtendedLength,
}

/// The frame that `b` (starting with a preamble) begins with, if any.
fn candidate(b: &[u8], max_payload: usize) -> Candidate {
    if b.len() < 4 {
        return Candidate::NeedMore;
    }
    let (header, len) = if b[3] == 0xFF {
        if b.len() < 6 {
            return Candidate::NeedMore;
        }
        let ext = usize::from(b[4]) << 8 | usize::from(b[5]);
        if ext < 255 {
            return Candidate::Invalid(Invalid::ExtendedLength);
        }
        (6, ext)
    } else {
        (4, usize::from(b[3]))
    };
    if len > max_payload {
        return Candidate::Invalid(Invalid::TooLong);
    }
    let total = header + len + 1;
    if b.len() < total {
        return Candidate::NeedMore;
    }
    if b[1..total].iter().fold(0u8, |a, x| a.wrapping_add(*x)) != 0 {
        return Candidate::Invalid(Invalid::Checksum);
    }
    Candidate::Valid { header, total }
}

/// Whether a valid candidate is kept.
enum Verdict {
    Keep,
    /// A valid frame begins inside it: it is dropped and the search resumes after its
    /// preamble.
    Overlapped,
    NeedMore,
}

/// How much more the stream may bring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// More bytes will come.
    Stream,
    /// The line is quiet for now: a complete frame is not held back for bytes after it.
    Idle,
    /// The stream has ended.
    End,
}

/// Incremental Xbus decoder that loses no frame to junk between frames.
///
/// A preamble may be false (0xFA in junk, in idle bytes, in a damaged frame) and an 8-bit
/// checksum passes by chance once in 256, so a valid candidate is returned at once only
/// when no valid frame begins inside it. When one does, the two readings are compared
/// over the bytes that follow (the candidate and the frames after it, or the inner frame
/// and the frames after that) and the one explaining more frames wins (on a tie, the
/// candidate if a valid frame follows it directly); if the candidate
/// loses, the search resumes at the byte after its preamble and finds the frame it
/// overlapped. A frame without a 0xFA byte after its preamble is returned as soon as its
/// checksum byte arrives; one with such a byte waits until the candidate starting there
/// is decided (at most its announced length, bounded by [`Decoder::with_max_payload`], or
/// until [`Decoder::idle`] when the line falls quiet). No decoder is right every time:
/// the same bytes can be a frame holding a chance frame, or junk with a false preamble and
/// then a frame; the share lost to such readings is measured in docs/benchmarks.md.
/// Memory: 4.2 KiB, no allocation.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; BUF],
    len: usize,
    max_payload: usize,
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
    /// [`MAX_PAYLOAD`]); a lower bound also bounds how long a frame may be held back.
    pub fn with_max_payload(max_payload: usize) -> Self {
        Decoder {
            buf: [0; BUF],
            len: 0,
            max_payload: max_payload.min(MAX_PAYLOAD),
            stats: DecoderStats::default(),
        }
    }

    /// The counters.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Feeds bytes; `on_frame` receives every complete frame with a valid checksum.
    pub fn feed(&mut self, input: &[u8], mut on_frame: impl FnMut(Frame<'_>)) {
        let mut rest = input;
        while !rest.is_empty() {
            let n = rest.len().min(BUF - self.len);
            self.buf[self.len..self.len + n].copy_from_slice(&rest[..n]);
            self.len += n;
            rest = &rest[n..];
            self.scan(Mode::Stream, &mut on_frame);
        }
    }

    /// The line fell quiet (a read timed out): a complete frame held back for the bytes
    /// after it is decided without them; an incomplete one keeps waiting.
    pub fn idle(&mut self, mut on_frame: impl FnMut(Frame<'_>)) {
        self.scan(Mode::Idle, &mut on_frame);
    }

    /// The end of the stream: what is held is decided with no more bytes to come (a
    /// candidate cut short is searched again for the frames it may hide).
    pub fn finish(&mut self, mut on_frame: impl FnMut(Frame<'_>)) {
        self.scan(Mode::End, &mut on_frame);
    }

    /// Decides what `buf` holds as far as it can, then keeps the undecided bytes.
    fn scan(&mut self, mode: Mode, on_frame: &mut impl FnMut(Frame<'_>)) {
        let mut at = 0;
        while at < self.len {
            let Some(p) = self.buf[at..self.len].iter().position(|b| *b == PREAMBLE) else {
                self.stats.bytes_skipped += (self.len - at) as u64;
                at = self.len;
                break;
            };
            self.stats.bytes_skipped += p as u64;
            at += p;
            match candidate(&self.buf[at..self.len], self.max_payload) {
                Candidate::NeedMore if mode != Mode::End => break,
                Candidate::NeedMore => {
                    self.stats.truncated += 1;
                    self.stats.bytes_skipped += 1;
                    at += 1;
                }
                Candidate::Invalid(why) => {
                    match why {
                        Invalid::Checksum => self.stats.bad_checksum += 1,
                        Invalid::TooLong => self.stats.too_long += 1,
                        Invalid::ExtendedLength => self.stats.bad_extended_length += 1,
                    }
                    self.stats.bytes_skipped += 1;
                    at += 1;
                }
                Candidate::Valid { header, total } => match self.verdict(at, total, mode) {
                    Verdict::NeedMore => break,
                    Verdict::Overlapped => {
                        self.stats.overlapped += 1;
                        self.stats.bytes_skipped += 1;
                        at += 1;
                    }
                    Verdict::Keep => {
                        self.stats.frames += 1;
                        on_frame(Frame {
                            bid: self.buf[at + 1],
                            mid: self.buf[at + 2],
                            data: &self.buf[at + header..at + total - 1],
                        });
                        at += total;
                    }
                },
            }
        }
        self.buf.copy_within(at..self.len, 0);
        self.len -= at;
        if self.len == BUF {
            // Unreachable: every decision needs at most BUF bytes from a candidate's start.
            self.stats.bytes_skipped += 1;
            self.buf.copy_within(1..BUF, 0);
            self.len -= 1;
        }
    }

    /// Whether the valid candidate of `total` bytes at `at` is a frame. Kept when no valid
    /// frame begins inside it; when one does, the reading that explains more frames wins:
    /// the candidate and what follows it, or the inner frame and what follows that
    /// (counted over the bytes held, [`LOOKAHEAD`] past both). On as many frames, the
    /// candidate wins when a valid frame or the end of the stream follows it directly (a
    /// run of payload bytes that passes as a frame by chance sits inside a frame that is
    /// followed by the next), the inner frame otherwise (a false preamble in junk cut into
    /// it).
    fn verdict(&self, at: usize, total: usize, mode: Mode) -> Verdict {
        let held = &self.buf[..self.len];
        let next = at + total;
        let mut inner_end = None;
        for j in (at + 1..next).filter(|j| held[*j] == PREAMBLE) {
            match candidate(&held[j..], self.max_payload) {
                Candidate::Valid { total, .. } => {
                    inner_end = Some(j + total);
                    break;
                }
                Candidate::NeedMore if mode == Mode::Stream => return Verdict::NeedMore,
                _ => {}
            }
        }
        let Some(inner_end) = inner_end else {
            return Verdict::Keep;
        };
        // Both readings are judged on the same bytes whatever the chunks they came in:
        // up to LOOKAHEAD past both frames (the end of the stream if sooner).
        let horizon = (next.max(inner_end) + LOOKAHEAD).min(at + BUF);
        if mode == Mode::Stream && held.len() < horizon {
            return Verdict::NeedMore;
        }
        let seen = &held[..horizon.min(held.len())];
        let keep = 1 + self.greedy(seen, next);
        let drop = self.greedy(seen, at + 1);
        // On a tie, the candidate when a valid frame (or the end of the stream) follows it
        // directly.
        let followed = match seen.get(next) {
            Some(&PREAMBLE) => {
                matches!(
                    candidate(&seen[next..], self.max_payload),
                    Candidate::Valid { .. }
                )
            }
            Some(_) => false,
            None => mode == Mode::End && next == held.len(),
        };
        if keep > drop || (keep == drop && followed) {
            Verdict::Keep
        } else {
            Verdict::Overlapped
        }
    }

    /// Frames a plain first-fit reading finds in `seen` from `from`.
    fn greedy(&self, seen: &[u8], from: usize) -> usize {
        let (mut x, mut n) = (from, 0);
        while let Some(p) = seen
            .get(x..)
            .and_then(|h| h.iter().position(|b| *b == PREAMBLE))
        {
            x += p;
            match candidate(&seen[x..], self.max_payload) {
                Candidate::Valid { total, .. } => {
                    n += 1;
                    x += total;
                }
                _ => x += 1,
            }
        }
        n
    }
}
