//! The std front end: an MTi on a serial port (or any `Read + Write` stream) — wake it,
//! switch between configuration and measurement, configure outputs and baud rate, and
//! stream samples with timeouts. An unplugged cable ends in [`DeviceError::Disconnected`],
//! never a hang.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use crate::frame::{Decoder, DecoderStats, BID_MASTER};
use crate::message::{mid, Baudrate, ErrorCode, Message, MessageError, OutputConfiguration};
use crate::sample::{ImuSample, SampleError};
use crate::LegacyConfig;

/// What went wrong talking to the device.
#[derive(Debug)]
#[non_exhaustive]
pub enum DeviceError {
    /// The port could not be opened or configured.
    Open(String),
    /// The stream failed (other than a timeout).
    Io(std::io::Error),
    /// The stream ended or the device went away (cable unplugged).
    Disconnected,
    /// No answer within the time given.
    Timeout,
    /// The device answered with an Error message.
    Device(ErrorCode),
    /// A frame that is not a valid message.
    Message(MessageError),
    /// A measurement frame that is not a valid sample.
    Sample(SampleError),
}

impl core::fmt::Display for DeviceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DeviceError::Open(e) => write!(f, "cannot open the port: {e}"),
            DeviceError::Io(e) => write!(f, "serial I/O: {e}"),
            DeviceError::Disconnected => write!(f, "device disconnected"),
            DeviceError::Timeout => write!(f, "no answer from the device in time"),
            DeviceError::Device(code) => match code.description() {
                Some(d) => write!(f, "device error 0x{:02X} ({d})", code.0),
                None => write!(f, "device error 0x{:02X}", code.0),
            },
            DeviceError::Message(e) => write!(f, "{e}"),
            DeviceError::Sample(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DeviceError {}

/// A frame owned by the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwnedFrame {
    /// Bus identifier.
    pub bid: u8,
    /// Message identifier.
    pub mid: u8,
    /// Payload.
    pub data: Vec<u8>,
}

impl OwnedFrame {
    /// The typed message.
    ///
    /// # Errors
    /// [`MessageError`] when the payload does not fit the MID.
    pub fn message(&self) -> Result<Message<'_>, MessageError> {
        Message::decode(&crate::Frame {
            bid: self.bid,
            mid: self.mid,
            data: &self.data,
        })
    }
}

/// An MTi on a byte stream. Samples from MTData2 frames, or from legacy MTData frames
/// when a [`LegacyConfig`] is set.
#[derive(Debug)]
pub struct Device<P> {
    port: P,
    decoder: Decoder,
    pending: VecDeque<OwnedFrame>,
    legacy: Option<LegacyConfig>,
    chunk: Vec<u8>,
}

impl Device<Box<dyn serialport::SerialPort>> {
    /// Opens `path` at `baud` (8N1). `poll` is the port's read timeout: the longest a read
    /// blocks before the deadline of the caller is re-checked.
    ///
    /// # Errors
    /// [`DeviceError::Open`].
    pub fn open(path: &str, baud: u32, poll: Duration) -> Result<Self, DeviceError> {
        let port = serialport::new(path, baud)
            .timeout(poll)
            .open()
            .map_err(|e| DeviceError::Open(format!("{path}: {e}")))?;
        Ok(Device::new(port))
    }

    /// Changes the device's baud rate, then the port's (the device switches after its ack).
    ///
    /// # Errors
    /// As [`Device::request`], and [`DeviceError::Io`] if the port refuses the rate.
    pub fn change_baudrate(
        &mut self,
        baud: Baudrate,
        timeout: Duration,
    ) -> Result<(), DeviceError> {
        self.request(&Message::SetBaudrate(baud), mid::BAUDRATE_ACK, timeout)?;
        self.port
            .set_baud_rate(baud.bps())
            .map_err(|e| DeviceError::Io(e.into()))
    }
}

impl<P: Read + Write> Device<P> {
    /// A device on an open stream.
    pub fn new(port: P) -> Self {
        Device {
            port,
            decoder: Decoder::new(),
            pending: VecDeque::new(),
            legacy: None,
            chunk: vec![0; 512],
        }
    }

    /// Decode MTData (0x32) frames with this layout (2004–2009 devices).
    pub fn set_legacy_layout(&mut self, layout: Option<LegacyConfig>) {
        self.legacy = layout;
    }

    /// The decoder's counters.
    pub fn stats(&self) -> &DecoderStats {
        self.decoder.stats()
    }

    /// The stream.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// Sends one message.
    ///
    /// # Errors
    /// [`DeviceError::Io`], [`DeviceError::Disconnected`].
    pub fn send(&mut self, msg: &Message<'_>) -> Result<(), DeviceError> {
        let mut buf = [0u8; crate::MAX_PAYLOAD + 7];
        let n = msg
            .encode(BID_MASTER, &mut buf)
            .map_err(|e| DeviceError::Io(std::io::Error::new(ErrorKind::InvalidInput, e)))?;
        self.port.write_all(&buf[..n]).map_err(io_error)?;
        self.port.flush().map_err(io_error)
    }

    /// The next frame, waiting at most `timeout`.
    ///
    /// # Errors
    /// [`DeviceError::Timeout`], [`DeviceError::Disconnected`], [`DeviceError::Io`].
    pub fn next_frame(&mut self, timeout: Duration) -> Result<OwnedFrame, DeviceError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(f) = self.pending.pop_front() {
                return Ok(f);
            }
            if Instant::now() >= deadline {
                return Err(DeviceError::Timeout);
            }
            match self.port.read(&mut self.chunk) {
                Ok(0) => return Err(DeviceError::Disconnected),
                Ok(n) => {
                    let pending = &mut self.pending;
                    self.decoder.feed(&self.chunk[..n], |f| {
                        pending.push_back(OwnedFrame {
                            bid: f.bid,
                            mid: f.mid,
                            data: f.data.to_vec(),
                        })
                    });
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    // The line is quiet: a complete frame held back for the bytes after it
                    // (a reply, the last sample) is decided now.
                    let pending = &mut self.pending;
                    self.decoder.idle(|f| {
                        pending.push_back(OwnedFrame {
                            bid: f.bid,
                            mid: f.mid,
                            data: f.data.to_vec(),
                        })
                    });
                }
                Err(e) => return Err(io_error(e)),
            }
        }
    }

    /// Sends `msg` and waits for the frame with `ack_mid`, skipping measurement data;
    /// an Error message from the device is returned as [`DeviceError::Device`].
    ///
    /// # Errors
    /// As [`Device::next_frame`], and [`DeviceError::Device`].
    pub fn request(
        &mut self,
        msg: &Message<'_>,
        ack_mid: u8,
        timeout: Duration,
    ) -> Result<OwnedFrame, DeviceError> {
        self.send(msg)?;
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let f = self.next_frame(left)?;
            if f.mid == ack_mid {
                return Ok(f);
            }
            if f.mid == mid::ERROR {
                if let Ok(Message::Error(code)) = f.message() {
                    return Err(DeviceError::Device(code));
                }
            }
        }
    }

    /// Answers a power-up WakeUp (within its 500 ms window) so the device stays in
    /// configuration; returns whether one was seen within `timeout`.
    ///
    /// # Errors
    /// [`DeviceError::Disconnected`], [`DeviceError::Io`].
    pub fn wait_wake_up(&mut self, timeout: Duration) -> Result<bool, DeviceError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next_frame(left) {
                Ok(f) if f.mid == mid::WAKE_UP => {
                    self.send(&Message::WakeUpAck)?;
                    return Ok(true);
                }
                Ok(_) => {}
                Err(DeviceError::Timeout) => return Ok(false),
                Err(e) => return Err(e),
            }
        }
    }

    /// Switches to configuration mode, retrying the request (a device streaming at a high
    /// rate can miss one) until `timeout`.
    ///
    /// # Errors
    /// As [`Device::request`].
    pub fn go_to_config(&mut self, timeout: Duration) -> Result<(), DeviceError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let attempt = left.min(Duration::from_millis(250));
            match self.request(&Message::GoToConfig, mid::GO_TO_CONFIG_ACK, attempt) {
                Err(DeviceError::Timeout) if Instant::now() < deadline => {}
                other => return other.map(|_| ()),
            }
        }
    }

    /// Switches to measurement mode.
    ///
    /// # Errors
    /// As [`Device::request`].
    pub fn go_to_measurement(&mut self, timeout: Duration) -> Result<(), DeviceError> {
        self.request(
            &Message::GoToMeasurement,
            mid::GO_TO_MEASUREMENT_ACK,
            timeout,
        )
        .map(|_| ())
    }

    /// The device identifier (in configuration mode).
    ///
    /// # Errors
    /// As [`Device::request`], [`DeviceError::Message`] for a malformed answer.
    pub fn device_id(&mut self, timeout: Duration) -> Result<u32, DeviceError> {
        let f = self.request(&Message::ReqDeviceId, mid::DEVICE_ID, timeout)?;
        match f.message().map_err(DeviceError::Message)? {
            Message::DeviceId(id) => Ok(id),
            _ => Err(DeviceError::Message(MessageError::BadLength {
                mid: f.mid,
                len: f.data.len(),
            })),
        }
    }

    /// Sets the MTData2 outputs (in configuration mode); returns what the device accepted.
    ///
    /// # Errors
    /// As [`Device::request`], [`DeviceError::Message`] for a malformed answer.
    pub fn set_output_configuration(
        &mut self,
        outputs: &OutputConfiguration,
        timeout: Duration,
    ) -> Result<OutputConfiguration, DeviceError> {
        let msg = Message::SetOutputConfiguration(outputs.clone());
        let f = self.request(&msg, mid::OUTPUT_CONFIGURATION, timeout)?;
        match f.message().map_err(DeviceError::Message)? {
            Message::OutputConfiguration(accepted) => Ok(accepted),
            _ => Err(DeviceError::Message(MessageError::BadLength {
                mid: f.mid,
                len: f.data.len(),
            })),
        }
    }

    /// The next measurement, waiting at most `timeout`; other frames are skipped.
    ///
    /// # Errors
    /// As [`Device::next_frame`], [`DeviceError::Sample`] for a malformed measurement
    /// (the stream stays usable).
    pub fn next_sample(&mut self, timeout: Duration) -> Result<ImuSample, DeviceError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let f = self.next_frame(left)?;
            match (f.mid, self.legacy) {
                (mid::MT_DATA2, _) => {
                    return ImuSample::from_mtdata2(&f.data).map_err(DeviceError::Sample)
                }
                (mid::MT_DATA, Some(layout)) => {
                    return layout
                        .decode(&f.data)
                        .map_err(|e| DeviceError::Sample(SampleError::Legacy(e)))
                }
                (mid::ERROR, _) => {
                    if let Ok(Message::Error(code)) = f.message() {
                        return Err(DeviceError::Device(code));
                    }
                }
                _ => {}
            }
        }
    }
}

fn io_error(e: std::io::Error) -> DeviceError {
    match e.kind() {
        ErrorKind::BrokenPipe
        | ErrorKind::ConnectionReset
        | ErrorKind::NotConnected
        | ErrorKind::UnexpectedEof => DeviceError::Disconnected,
        // A pseudo-terminal or USB adapter that went away reports EIO.
        _ if e.raw_os_error() == Some(5) => DeviceError::Disconnected,
        _ => DeviceError::Io(e),
    }
}
