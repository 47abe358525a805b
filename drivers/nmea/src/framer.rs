//! Byte stream → NMEA 0183 sentences: resynchronisation on `$` / `!`, CR LF, LF-only or
//! CR-only line ends, a bounded line length and checksum verification (either hex case), with a
//! count of everything rejected and why. A sentence cut short never swallows the next
//! one: a start character inside a line restarts the line there.

/// Longest sentence accepted by default, from `$` to the last checksum digit. NMEA
/// allows 79 characters between `$` and CRLF; real receivers exceed it (Trimble's
/// 91-character GGA, Skytraq's 100-character PSTI, 132 in gpsd's logs).
pub const DEFAULT_MAX_LEN: usize = 160;

/// Why a line was not returned as a sentence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Rejection {
    /// The checksum does not match the characters between the start and `*`.
    BadChecksum,
    /// No `*hh` at the end of the line.
    MissingChecksum,
    /// Longer than the framer's maximum before its line end.
    TooLong,
    /// A new start character arrived before the line end (the line was cut short).
    Truncated,
    /// A byte outside printable ASCII inside the line.
    InvalidByte,
}

/// What the framer rejected and skipped so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Sentences returned.
    pub accepted: u64,
    /// Lines with a wrong checksum.
    pub bad_checksum: u64,
    /// Lines without a checksum.
    pub missing_checksum: u64,
    /// Lines over the length bound.
    pub too_long: u64,
    /// Lines cut short by a new start character.
    pub truncated: u64,
    /// Lines with a non-printable byte.
    pub invalid_byte: u64,
    /// Bytes outside any line (between sentences, before the first start).
    pub bytes_skipped: u64,
}

impl FramerStats {
    fn count(&mut self, r: Rejection) {
        match r {
            Rejection::BadChecksum => self.bad_checksum += 1,
            Rejection::MissingChecksum => self.missing_checksum += 1,
            Rejection::TooLong => self.too_long += 1,
            Rejection::Truncated => self.truncated += 1,
            Rejection::InvalidByte => self.invalid_byte += 1,
        }
    }

    /// Lines rejected, all reasons.
    pub fn rejected(&self) -> u64 {
        self.bad_checksum
            + self.missing_checksum
            + self.too_long
            + self.truncated
            + self.invalid_byte
    }
}

/// One framing outcome.
#[derive(Debug, PartialEq, Eq)]
pub enum Framed<'a> {
    /// A sentence with a valid checksum: from `$` (or `!`) to the last checksum digit.
    Sentence(&'a str),
    /// A rejected line.
    Rejected(Rejection),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Waiting for `$` or `!`.
    Idle,
    /// Inside a line.
    Line,
    /// Inside a line already over the bound: wait for its end.
    Overlong,
}

/// The framer, with a line buffer of `N` bytes (the length bound).
///
/// ```
/// use relais_nmea::{Framed, Framer, Rejection};
/// let mut framer = Framer::<160>::new();
/// let bytes = b"junk$GPGGA,cut short$GPHDT,274.07,T*03\n";
/// let mut out = Vec::new();
/// for &b in bytes {
///     match framer.push(b) {
///         Some(Framed::Sentence(s)) => out.push(s.to_string()),
///         Some(Framed::Rejected(r)) => assert_eq!(r, Rejection::Truncated),
///         None => {}
///     }
/// }
/// assert_eq!(out, ["$GPHDT,274.07,T*03"]);
/// assert_eq!(framer.stats().bytes_skipped, 4);
/// ```
#[derive(Debug, Clone)]
pub struct Framer<const N: usize = DEFAULT_MAX_LEN> {
    buf: [u8; N],
    len: usize,
    state: State,
    /// Whether the last byte ended a line with CR (an LF after it is that line end's).
    after_cr: bool,
    stats: FramerStats,
}

impl<const N: usize> Default for Framer<N> {
    fn default() -> Self {
        Self::new()
    }
}

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// Checks `line` (start character to the end, no line end): `*hh` closing it, XOR of
/// the characters between the start and `*` equal to hh.
fn verify(line: &[u8]) -> Result<(), Rejection> {
    let n = line.len();
    if n < 4 || line[n - 3] != b'*' {
        return Err(Rejection::MissingChecksum);
    }
    let (Some(h), Some(l)) = (hex(line[n - 2]), hex(line[n - 1])) else {
        return Err(Rejection::MissingChecksum);
    };
    let sum = line[1..n - 3].iter().fold(0u8, |a, b| a ^ b);
    if sum == (h << 4 | l) {
        Ok(())
    } else {
        Err(Rejection::BadChecksum)
    }
}

impl<const N: usize> Framer<N> {
    /// An empty framer.
    pub fn new() -> Self {
        Framer {
            buf: [0; N],
            len: 0,
            state: State::Idle,
            after_cr: false,
            stats: FramerStats::default(),
        }
    }

    /// What was accepted, rejected and skipped so far.
    pub fn stats(&self) -> &FramerStats {
        &self.stats
    }

    /// Feeds one byte; returns a sentence or a rejection when a line ends (or is cut).
    pub fn push(&mut self, byte: u8) -> Option<Framed<'_>> {
        match (self.state, byte) {
            (State::Idle, b'$' | b'!') => {
                self.start(byte);
                None
            }
            (State::Idle, b'\n') if self.after_cr => {
                // The LF of a CR LF line end.
                self.after_cr = false;
                None
            }
            (State::Idle, _) => {
                self.after_cr = false;
                self.stats.bytes_skipped += 1;
                None
            }
            (State::Line, b'$' | b'!') if self.len == 1 => {
                // `$$GPGGA…` (a Teseo's line start): the lone start character is skipped.
                self.stats.bytes_skipped += 1;
                self.start(byte);
                None
            }
            (State::Line | State::Overlong, b'$' | b'!') => {
                // A new sentence begins: the current one was cut short.
                let was_overlong = self.state == State::Overlong;
                self.start(byte);
                let r = if was_overlong {
                    Rejection::TooLong
                } else {
                    Rejection::Truncated
                };
                self.stats.count(r);
                Some(Framed::Rejected(r))
            }
            (State::Line | State::Overlong, b'\n' | b'\r') => {
                // CR LF, LF alone and CR alone all end a line.
                let overlong = self.state == State::Overlong;
                self.state = State::Idle;
                self.after_cr = byte == b'\r';
                let len = self.len;
                let result = if overlong {
                    Err(Rejection::TooLong)
                } else if self.buf[..len].iter().any(|b| !(0x20..0x7f).contains(b)) {
                    Err(Rejection::InvalidByte)
                } else {
                    verify(&self.buf[..len])
                };
                match result {
                    Ok(()) => {
                        self.stats.accepted += 1;
                        // Printable ASCII was checked: this is valid UTF-8.
                        core::str::from_utf8(&self.buf[..len])
                            .ok()
                            .map(Framed::Sentence)
                    }
                    Err(r) => {
                        self.stats.count(r);
                        Some(Framed::Rejected(r))
                    }
                }
            }
            (State::Overlong, _) => None,
            (State::Line, _) => {
                if self.len == N {
                    self.state = State::Overlong;
                } else {
                    self.buf[self.len] = byte;
                    self.len += 1;
                }
                None
            }
        }
    }

    /// The end of the stream: a line still open was cut short (counted, and returned).
    pub fn finish(&mut self) -> Option<Rejection> {
        let r = match self.state {
            State::Idle => return None,
            State::Line => Rejection::Truncated,
            State::Overlong => Rejection::TooLong,
        };
        self.state = State::Idle;
        self.len = 0;
        self.stats.count(r);
        Some(r)
    }

    fn start(&mut self, byte: u8) {
        self.state = State::Line;
        self.after_cr = false;
        self.len = 0;
        if N > 0 {
            self.buf[0] = byte;
            self.len = 1;
        }
    }
}
