//! The std front end: a receiver on a serial port, a file or any byte stream, with
//! timeouts, and [`Reconnecting`], which reopens a port that went away.

use std::io::{ErrorKind, Read};
use std::time::{Duration, Instant};

use crate::{decode, Decoded, FixAssembler, Framed, Framer, FramerStats, GpsFix};

/// What went wrong reading the receiver.
#[derive(Debug)]
#[non_exhaustive]
pub enum ReceiverError {
    /// The port could not be opened.
    Open(String),
    /// The stream failed (other than a timeout).
    Io(std::io::Error),
    /// The stream ended: the end of a file, or the device went away.
    Ended,
    /// Nothing complete arrived within the time given.
    Timeout,
}

impl core::fmt::Display for ReceiverError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ReceiverError::Open(e) => write!(f, "cannot open the port: {e}"),
            ReceiverError::Io(e) => write!(f, "receiver I/O: {e}"),
            ReceiverError::Ended => write!(f, "stream ended"),
            ReceiverError::Timeout => write!(f, "nothing received in time"),
        }
    }
}

impl std::error::Error for ReceiverError {}

/// One accepted sentence and what it decoded to.
#[derive(Debug, Clone)]
pub struct ReceivedSentence {
    /// The sentence text (from `$` to the checksum).
    pub text: String,
    /// Its decoded value (`None` when the decoder refused it).
    pub decoded: Option<Decoded>,
}

/// A GPS receiver on a byte stream.
#[derive(Debug)]
pub struct Receiver<R> {
    reader: R,
    framer: Framer,
    assembler: FixAssembler,
    chunk: Vec<u8>,
    /// Bytes read but not yet framed, and the next one to frame.
    buffered: usize,
    next: usize,
    ended: bool,
}

impl Receiver<Box<dyn serialport::SerialPort>> {
    /// Opens `path` at `baud` (8N1); `poll` bounds a blocking read.
    ///
    /// # Errors
    /// [`ReceiverError::Open`].
    pub fn open(path: &str, baud: u32, poll: Duration) -> Result<Self, ReceiverError> {
        serialport::new(path, baud)
            .timeout(poll)
            .open()
            .map(Receiver::new)
            .map_err(|e| ReceiverError::Open(format!("{path}: {e}")))
    }
}

impl<R: Read> Receiver<R> {
    /// A receiver reading `reader` (a port, a file, a socket).
    pub fn new(reader: R) -> Self {
        Receiver {
            reader,
            framer: Framer::new(),
            assembler: FixAssembler::new(),
            chunk: vec![0; 256],
            buffered: 0,
            next: 0,
            ended: false,
        }
    }

    /// The framer's counters.
    pub fn stats(&self) -> &FramerStats {
        self.framer.stats()
    }

    /// The next accepted sentence, waiting at most `timeout`.
    ///
    /// # Errors
    /// [`ReceiverError::Timeout`], [`ReceiverError::Ended`], [`ReceiverError::Io`].
    pub fn next_sentence(&mut self, timeout: Duration) -> Result<ReceivedSentence, ReceiverError> {
        let deadline = Instant::now() + timeout;
        loop {
            while self.next < self.buffered {
                let b = self.chunk[self.next];
                self.next += 1;
                if let Some(Framed::Sentence(s)) = self.framer.push(b) {
                    return Ok(ReceivedSentence {
                        text: s.to_string(),
                        decoded: decode(s).ok(),
                    });
                }
            }
            if self.ended {
                return Err(ReceiverError::Ended);
            }
            if Instant::now() >= deadline {
                return Err(ReceiverError::Timeout);
            }
            match self.reader.read(&mut self.chunk) {
                Ok(0) => self.ended = true,
                Ok(n) => {
                    self.buffered = n;
                    self.next = 0;
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) => {}
                Err(e) if gone(&e) => self.ended = true,
                Err(e) => return Err(ReceiverError::Io(e)),
            }
        }
    }

    /// The next fix (one epoch's sentences assembled), waiting at most `timeout`. At the
    /// end of the stream the last epoch is returned, then [`ReceiverError::Ended`].
    ///
    /// # Errors
    /// As [`Receiver::next_sentence`].
    pub fn next_fix(&mut self, timeout: Duration) -> Result<GpsFix, ReceiverError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next_sentence(left) {
                Ok(ReceivedSentence {
                    decoded: Some(d), ..
                }) => {
                    if let Some(fix) = self.assembler.push(&d) {
                        return Ok(fix);
                    }
                }
                Ok(_) => {}
                Err(ReceiverError::Ended) => {
                    return self.assembler.finish().ok_or(ReceiverError::Ended);
                }
                Err(e) => return Err(e),
            }
        }
    }
}

fn gone(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        ErrorKind::BrokenPipe
            | ErrorKind::ConnectionReset
            | ErrorKind::NotConnected
            | ErrorKind::UnexpectedEof
    ) || e.raw_os_error() == Some(5)
}

/// A receiver on a serial port that reopens the port when it goes away (a USB receiver
/// unplugged and plugged back), retrying every `retry` until the caller's deadline.
#[derive(Debug)]
pub struct Reconnecting {
    path: String,
    baud: u32,
    poll: Duration,
    retry: Duration,
    receiver: Option<Receiver<Box<dyn serialport::SerialPort>>>,
    /// Whether the port was ever opened (a first failure is the caller's to see).
    opened: bool,
    reconnections: u64,
}

impl Reconnecting {
    /// A receiver for `path` at `baud`; the port is opened on first use.
    pub fn new(path: &str, baud: u32, poll: Duration, retry: Duration) -> Self {
        Reconnecting {
            path: path.to_string(),
            baud,
            poll,
            retry,
            receiver: None,
            opened: false,
            reconnections: 0,
        }
    }

    /// Times the port went away (and was, or is being, reopened).
    pub fn reconnections(&self) -> u64 {
        self.reconnections
    }

    /// The next fix, reopening the port as needed, waiting at most `timeout`.
    ///
    /// # Errors
    /// [`ReceiverError::Open`] when the port cannot be opened the first time (it does not
    /// exist, or is not ours to open); [`ReceiverError::Timeout`] when no fix arrived
    /// (reopening after the port went away is retried until then); [`ReceiverError::Io`].
    pub fn next_fix(&mut self, timeout: Duration) -> Result<GpsFix, ReceiverError> {
        self.with_receiver(timeout, |r, left| r.next_fix(left))
    }

    /// The next accepted sentence, reopening the port as needed; as [`Reconnecting::next_fix`].
    ///
    /// # Errors
    /// As [`Reconnecting::next_fix`].
    pub fn next_sentence(&mut self, timeout: Duration) -> Result<ReceivedSentence, ReceiverError> {
        self.with_receiver(timeout, |r, left| r.next_sentence(left))
    }

    fn with_receiver<T>(
        &mut self,
        timeout: Duration,
        mut f: impl FnMut(
            &mut Receiver<Box<dyn serialport::SerialPort>>,
            Duration,
        ) -> Result<T, ReceiverError>,
    ) -> Result<T, ReceiverError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(ReceiverError::Timeout);
            }
            let receiver = match &mut self.receiver {
                Some(r) => r,
                None => match Receiver::open(&self.path, self.baud, self.poll) {
                    Ok(r) => {
                        self.opened = true;
                        self.receiver.insert(r)
                    }
                    Err(e) if !self.opened => return Err(e),
                    Err(_) => {
                        std::thread::sleep(self.retry.min(left));
                        continue;
                    }
                },
            };
            match f(receiver, left) {
                Err(ReceiverError::Ended) => {
                    self.receiver = None;
                    self.reconnections += 1;
                }
                other => return other,
            }
        }
    }
}
