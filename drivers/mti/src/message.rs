//! Typed configuration, control and data messages (PROTOCOLS.md §2). A request and a
//! set share one MID (a request has no data); the acknowledgement is MID + 1.

use heapless::Vec;

use crate::frame::{encode, Frame, FrameError};
use crate::wire::Be;
use crate::xdi::DataId;

/// Message identifiers.
#[allow(missing_docs)]
pub mod mid {
    pub const REQ_DID: u8 = 0x00;
    pub const DEVICE_ID: u8 = 0x01;
    pub const REQ_PERIOD: u8 = 0x04;
    pub const PERIOD_ACK: u8 = 0x05;
    pub const GO_TO_MEASUREMENT: u8 = 0x10;
    pub const GO_TO_MEASUREMENT_ACK: u8 = 0x11;
    pub const REQ_FW_REV: u8 = 0x12;
    pub const FIRMWARE_REV: u8 = 0x13;
    pub const REQ_BAUDRATE: u8 = 0x18;
    pub const BAUDRATE_ACK: u8 = 0x19;
    pub const REQ_PRODUCT_CODE: u8 = 0x1C;
    pub const PRODUCT_CODE: u8 = 0x1D;
    pub const GO_TO_CONFIG: u8 = 0x30;
    pub const GO_TO_CONFIG_ACK: u8 = 0x31;
    pub const MT_DATA: u8 = 0x32;
    pub const MT_DATA2: u8 = 0x36;
    pub const WAKE_UP: u8 = 0x3E;
    pub const WAKE_UP_ACK: u8 = 0x3F;
    pub const RESET: u8 = 0x40;
    pub const RESET_ACK: u8 = 0x41;
    pub const ERROR: u8 = 0x42;
    pub const REQ_OUTPUT_CONFIGURATION: u8 = 0xC0;
    pub const OUTPUT_CONFIGURATION: u8 = 0xC1;
    pub const REQ_OUTPUT_MODE: u8 = 0xD0;
    pub const OUTPUT_MODE_ACK: u8 = 0xD1;
    pub const REQ_OUTPUT_SETTINGS: u8 = 0xD2;
    pub const OUTPUT_SETTINGS_ACK: u8 = 0xD3;
}

/// Most entries of an output configuration.
pub const MAX_OUTPUTS: usize = 32;

/// One output of an MTData2 configuration: an identifier and its rate in Hz
/// (`0xFFFF` = as fast as the device can, "Max").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputEntry {
    /// The identifier.
    pub id: DataId,
    /// Rate, Hz.
    pub rate_hz: u16,
}

/// Rate value meaning "every sample".
pub const RATE_MAX: u16 = 0xFFFF;

/// An MTData2 output configuration (at most [`MAX_OUTPUTS`] entries).
pub type OutputConfiguration = Vec<OutputEntry, MAX_OUTPUTS>;

/// Serial speeds and their SetBaudrate codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Baudrate {
    B4800,
    B9600,
    B19200,
    B38400,
    B57600,
    B115200,
    B230400,
    B460800,
    B921600,
    B2000000,
    B3500000,
    B4000000,
}

impl Baudrate {
    /// Bits per second.
    pub const fn bps(self) -> u32 {
        match self {
            Baudrate::B4800 => 4800,
            Baudrate::B9600 => 9600,
            Baudrate::B19200 => 19200,
            Baudrate::B38400 => 38400,
            Baudrate::B57600 => 57600,
            Baudrate::B115200 => 115_200,
            Baudrate::B230400 => 230_400,
            Baudrate::B460800 => 460_800,
            Baudrate::B921600 => 921_600,
            Baudrate::B2000000 => 2_000_000,
            Baudrate::B3500000 => 3_500_000,
            Baudrate::B4000000 => 4_000_000,
        }
    }

    /// The speed of `bps`, if the protocol has a code for it.
    pub fn from_bps(bps: u32) -> Option<Baudrate> {
        ALL_BAUDRATES.iter().copied().find(|b| b.bps() == bps)
    }

    /// The SetBaudrate code (921600 uses the legacy code 0x80 that every firmware accepts).
    pub const fn code(self) -> u8 {
        match self {
            Baudrate::B4800 => 0x0B,
            Baudrate::B9600 => 0x09,
            Baudrate::B19200 => 0x07,
            Baudrate::B38400 => 0x05,
            Baudrate::B57600 => 0x04,
            Baudrate::B115200 => 0x02,
            Baudrate::B230400 => 0x01,
            Baudrate::B460800 => 0x00,
            Baudrate::B921600 => 0x80,
            Baudrate::B2000000 => 0x0C,
            Baudrate::B3500000 => 0x0E,
            Baudrate::B4000000 => 0x0D,
        }
    }

    /// The speed of a code (both 0x0A and 0x80 are 921600).
    pub fn from_code(code: u8) -> Option<Baudrate> {
        if code == 0x0A {
            return Some(Baudrate::B921600);
        }
        ALL_BAUDRATES.iter().copied().find(|b| b.code() == code)
    }
}

const ALL_BAUDRATES: [Baudrate; 12] = [
    Baudrate::B4800,
    Baudrate::B9600,
    Baudrate::B19200,
    Baudrate::B38400,
    Baudrate::B57600,
    Baudrate::B115200,
    Baudrate::B230400,
    Baudrate::B460800,
    Baudrate::B921600,
    Baudrate::B2000000,
    Baudrate::B3500000,
    Baudrate::B4000000,
];

/// The code of an Error (0x42) message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ErrorCode(pub u8);

impl ErrorCode {
    /// What the code means, where documented.
    pub fn description(self) -> Option<&'static str> {
        Some(match self.0 {
            0x03 => "invalid period",
            0x04 => "invalid message",
            0x1E => "timer overflow",
            0x20 => "invalid baud rate",
            0x21 => "invalid parameter",
            0x28 => "device error",
            _ => return None,
        })
    }
}

/// Firmware revision: 3 bytes, or 11 with build and SVN numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub struct FirmwareRevision {
    pub major: u8,
    pub minor: u8,
    pub revision: u8,
    pub build: Option<u32>,
    pub svn: Option<u32>,
}

/// A typed Xbus message. Acknowledgements of a set carry no value (`None`); those of a
/// request carry the device's value.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
#[non_exhaustive]
pub enum Message<'a> {
    WakeUp,
    WakeUpAck,
    GoToConfig,
    GoToConfigAck,
    GoToMeasurement,
    GoToMeasurementAck,
    Reset,
    ResetAck,
    ReqDeviceId,
    DeviceId(u32),
    ReqProductCode,
    ProductCode(&'a str),
    ReqFirmwareRevision,
    FirmwareRevision(FirmwareRevision),
    ReqOutputConfiguration,
    SetOutputConfiguration(OutputConfiguration),
    OutputConfiguration(OutputConfiguration),
    /// Legacy OutputMode (u16).
    ReqOutputMode,
    SetOutputMode(u16),
    OutputModeAck(Option<u16>),
    /// Legacy OutputSettings (u32).
    ReqOutputSettings,
    SetOutputSettings(u32),
    OutputSettingsAck(Option<u32>),
    /// Legacy sample period in units of 1/115200 s (1152 = 100 Hz).
    ReqPeriod,
    SetPeriod(u16),
    PeriodAck(Option<u16>),
    ReqBaudrate,
    SetBaudrate(Baudrate),
    BaudrateAck(Option<Baudrate>),
    Error(ErrorCode),
    /// Legacy measurement data; decode with [`crate::LegacyConfig`].
    MtData(&'a [u8]),
    /// Measurement data; decode with [`crate::packets`] or [`crate::ImuSample`].
    MtData2(&'a [u8]),
    /// Any other message.
    Other {
        mid: u8,
        data: &'a [u8],
    },
}

/// Why a frame is not a valid message of its MID.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MessageError {
    /// The data length does not fit the message.
    BadLength {
        /// Message identifier.
        mid: u8,
        /// Bytes of data.
        len: usize,
    },
    /// A product code that is not ASCII.
    NotAscii,
    /// A baud-rate code the protocol does not define.
    UnknownBaudrate(u8),
}

impl core::fmt::Display for MessageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MessageError::BadLength { mid, len } => {
                write!(f, "message 0x{mid:02X} with {len} data bytes")
            }
            MessageError::NotAscii => write!(f, "product code is not ASCII"),
            MessageError::UnknownBaudrate(c) => write!(f, "unknown baud-rate code 0x{c:02X}"),
        }
    }
}

impl core::error::Error for MessageError {}

fn entries(data: &[u8]) -> Option<OutputConfiguration> {
    if data.len() % 4 != 0 {
        return None;
    }
    let mut out = OutputConfiguration::new();
    for c in data.chunks_exact(4) {
        out.push(OutputEntry {
            id: DataId(c.be_u16(0)),
            rate_hz: c.be_u16(2),
        })
        .ok()?;
    }
    Some(out)
}

impl<'a> Message<'a> {
    /// The typed message of a frame.
    ///
    /// ```
    /// use relais_mti::{Decoder, Message};
    /// let mut acks = 0;
    /// Decoder::new().feed(&[0xFA, 0xFF, 0x31, 0x00, 0xD0], |f| {
    ///     acks += usize::from(Message::decode(&f) == Ok(Message::GoToConfigAck));
    /// });
    /// assert_eq!(acks, 1);
    /// ```
    ///
    /// # Errors
    /// [`MessageError`] when the data do not fit the MID.
    pub fn decode(frame: &Frame<'a>) -> Result<Message<'a>, MessageError> {
        let d = frame.data;
        let m = frame.mid;
        let bad = MessageError::BadLength {
            mid: m,
            len: d.len(),
        };
        let empty = |msg: Message<'a>| if d.is_empty() { Ok(msg) } else { Err(bad) };
        let u16_of = |d: &[u8]| (d.len() == 2).then(|| d.be_u16(0));
        let u32_of = |d: &[u8]| (d.len() == 4).then(|| d.be_u32(0));
        match m {
            mid::WAKE_UP => empty(Message::WakeUp),
            mid::WAKE_UP_ACK => empty(Message::WakeUpAck),
            mid::GO_TO_CONFIG => empty(Message::GoToConfig),
            mid::GO_TO_CONFIG_ACK => empty(Message::GoToConfigAck),
            mid::GO_TO_MEASUREMENT => empty(Message::GoToMeasurement),
            mid::GO_TO_MEASUREMENT_ACK => empty(Message::GoToMeasurementAck),
            mid::RESET => empty(Message::Reset),
            mid::RESET_ACK => empty(Message::ResetAck),
            mid::REQ_DID => empty(Message::ReqDeviceId),
            mid::DEVICE_ID => u32_of(d).map(Message::DeviceId).ok_or(bad),
            mid::REQ_PRODUCT_CODE => empty(Message::ReqProductCode),
            mid::PRODUCT_CODE => {
                if d.len() > 20 {
                    return Err(bad);
                }
                if !d.is_ascii() {
                    return Err(MessageError::NotAscii);
                }
                let text = core::str::from_utf8(d).map_err(|_| MessageError::NotAscii)?;
                Ok(Message::ProductCode(text.trim_end_matches(['\0', ' '])))
            }
            mid::REQ_FW_REV => empty(Message::ReqFirmwareRevision),
            mid::FIRMWARE_REV => match d.len() {
                3 | 11 => Ok(Message::FirmwareRevision(FirmwareRevision {
                    major: d[0],
                    minor: d[1],
                    revision: d[2],
                    build: (d.len() == 11).then(|| d.be_u32(3)),
                    svn: (d.len() == 11).then(|| d.be_u32(7)),
                })),
                _ => Err(bad),
            },
            mid::REQ_OUTPUT_CONFIGURATION if d.is_empty() => Ok(Message::ReqOutputConfiguration),
            mid::REQ_OUTPUT_CONFIGURATION => {
                entries(d).map(Message::SetOutputConfiguration).ok_or(bad)
            }
            mid::OUTPUT_CONFIGURATION => entries(d).map(Message::OutputConfiguration).ok_or(bad),
            mid::REQ_OUTPUT_MODE if d.is_empty() => Ok(Message::ReqOutputMode),
            mid::REQ_OUTPUT_MODE => u16_of(d).map(Message::SetOutputMode).ok_or(bad),
            mid::OUTPUT_MODE_ACK if d.is_empty() => Ok(Message::OutputModeAck(None)),
            mid::OUTPUT_MODE_ACK => u16_of(d)
                .map(|v| Message::OutputModeAck(Some(v)))
                .ok_or(bad),
            mid::REQ_OUTPUT_SETTINGS if d.is_empty() => Ok(Message::ReqOutputSettings),
            mid::REQ_OUTPUT_SETTINGS => u32_of(d).map(Message::SetOutputSettings).ok_or(bad),
            mid::OUTPUT_SETTINGS_ACK if d.is_empty() => Ok(Message::OutputSettingsAck(None)),
            mid::OUTPUT_SETTINGS_ACK => u32_of(d)
                .map(|v| Message::OutputSettingsAck(Some(v)))
                .ok_or(bad),
            mid::REQ_PERIOD if d.is_empty() => Ok(Message::ReqPeriod),
            mid::REQ_PERIOD => u16_of(d).map(Message::SetPeriod).ok_or(bad),
            mid::PERIOD_ACK if d.is_empty() => Ok(Message::PeriodAck(None)),
            mid::PERIOD_ACK => u16_of(d).map(|v| Message::PeriodAck(Some(v))).ok_or(bad),
            mid::REQ_BAUDRATE | mid::BAUDRATE_ACK => match d {
                [] if m == mid::REQ_BAUDRATE => Ok(Message::ReqBaudrate),
                [] => Ok(Message::BaudrateAck(None)),
                [code] => {
                    let b =
                        Baudrate::from_code(*code).ok_or(MessageError::UnknownBaudrate(*code))?;
                    Ok(if m == mid::REQ_BAUDRATE {
                        Message::SetBaudrate(b)
                    } else {
                        Message::BaudrateAck(Some(b))
                    })
                }
                _ => Err(bad),
            },
            mid::ERROR => match d {
                [code] => Ok(Message::Error(ErrorCode(*code))),
                _ => Err(bad),
            },
            mid::MT_DATA => Ok(Message::MtData(d)),
            mid::MT_DATA2 => Ok(Message::MtData2(d)),
            _ => Ok(Message::Other { mid: m, data: d }),
        }
    }

    /// The message identifier.
    pub fn mid(&self) -> u8 {
        match self {
            Message::WakeUp => mid::WAKE_UP,
            Message::WakeUpAck => mid::WAKE_UP_ACK,
            Message::GoToConfig => mid::GO_TO_CONFIG,
            Message::GoToConfigAck => mid::GO_TO_CONFIG_ACK,
            Message::GoToMeasurement => mid::GO_TO_MEASUREMENT,
            Message::GoToMeasurementAck => mid::GO_TO_MEASUREMENT_ACK,
            Message::Reset => mid::RESET,
            Message::ResetAck => mid::RESET_ACK,
            Message::ReqDeviceId => mid::REQ_DID,
            Message::DeviceId(_) => mid::DEVICE_ID,
            Message::ReqProductCode => mid::REQ_PRODUCT_CODE,
            Message::ProductCode(_) => mid::PRODUCT_CODE,
            Message::ReqFirmwareRevision => mid::REQ_FW_REV,
            Message::FirmwareRevision(_) => mid::FIRMWARE_REV,
            Message::ReqOutputConfiguration | Message::SetOutputConfiguration(_) => {
                mid::REQ_OUTPUT_CONFIGURATION
            }
            Message::OutputConfiguration(_) => mid::OUTPUT_CONFIGURATION,
            Message::ReqOutputMode | Message::SetOutputMode(_) => mid::REQ_OUTPUT_MODE,
            Message::OutputModeAck(_) => mid::OUTPUT_MODE_ACK,
            Message::ReqOutputSettings | Message::SetOutputSettings(_) => mid::REQ_OUTPUT_SETTINGS,
            Message::OutputSettingsAck(_) => mid::OUTPUT_SETTINGS_ACK,
            Message::ReqPeriod | Message::SetPeriod(_) => mid::REQ_PERIOD,
            Message::PeriodAck(_) => mid::PERIOD_ACK,
            Message::ReqBaudrate | Message::SetBaudrate(_) => mid::REQ_BAUDRATE,
            Message::BaudrateAck(_) => mid::BAUDRATE_ACK,
            Message::Error(_) => mid::ERROR,
            Message::MtData(_) => mid::MT_DATA,
            Message::MtData2(_) => mid::MT_DATA2,
            Message::Other { mid, .. } => *mid,
        }
    }

    /// The name, as in PROTOCOLS.md §2.
    pub fn name(&self) -> &'static str {
        match self {
            Message::WakeUp => "WakeUp",
            Message::WakeUpAck => "WakeUpAck",
            Message::GoToConfig => "GoToConfig",
            Message::GoToConfigAck => "GoToConfigAck",
            Message::GoToMeasurement => "GoToMeasurement",
            Message::GoToMeasurementAck => "GoToMeasurementAck",
            Message::Reset => "Reset",
            Message::ResetAck => "ResetAck",
            Message::ReqDeviceId => "ReqDID",
            Message::DeviceId(_) => "DeviceID",
            Message::ReqProductCode => "ReqProductCode",
            Message::ProductCode(_) => "ProductCode",
            Message::ReqFirmwareRevision => "ReqFWRev",
            Message::FirmwareRevision(_) => "FirmwareRev",
            Message::ReqOutputConfiguration => "ReqOutputConfiguration",
            Message::SetOutputConfiguration(_) => "SetOutputConfiguration",
            Message::OutputConfiguration(_) => "OutputConfiguration",
            Message::ReqOutputMode => "ReqOutputMode",
            Message::SetOutputMode(_) => "SetOutputMode",
            Message::OutputModeAck(_) => "OutputMode",
            Message::ReqOutputSettings => "ReqOutputSettings",
            Message::SetOutputSettings(_) => "SetOutputSettings",
            Message::OutputSettingsAck(_) => "OutputSettings",
            Message::ReqPeriod => "ReqPeriod",
            Message::SetPeriod(_) => "SetPeriod",
            Message::PeriodAck(_) => "Period",
            Message::ReqBaudrate => "ReqBaudrate",
            Message::SetBaudrate(_) => "SetBaudrate",
            Message::BaudrateAck(_) => "Baudrate",
            Message::Error(_) => "Error",
            Message::MtData(_) => "MTData",
            Message::MtData2(_) => "MTData2",
            Message::Other { .. } => "Other",
        }
    }

    /// Encodes the message as a frame with bus identifier `bid` into `out`; returns the
    /// frame length.
    ///
    /// ```
    /// use relais_mti::{Baudrate, Message, BID_MASTER};
    /// let mut buf = [0u8; 16];
    /// let n = Message::SetBaudrate(Baudrate::B921600).encode(BID_MASTER, &mut buf)?;
    /// assert_eq!(&buf[..n], &[0xFA, 0xFF, 0x18, 0x01, 0x80, 0x68]);
    /// # Ok::<(), relais_mti::FrameError>(())
    /// ```
    ///
    /// # Errors
    /// [`FrameError`] when `out` is too short or the data too long.
    pub fn encode(&self, bid: u8, out: &mut [u8]) -> Result<usize, FrameError> {
        let mut small = [0u8; 4 * MAX_OUTPUTS];
        let data: &[u8] = match self {
            Message::DeviceId(v)
            | Message::SetOutputSettings(v)
            | Message::OutputSettingsAck(Some(v)) => {
                small[..4].copy_from_slice(&v.to_be_bytes());
                &small[..4]
            }
            Message::SetOutputMode(v)
            | Message::OutputModeAck(Some(v))
            | Message::SetPeriod(v)
            | Message::PeriodAck(Some(v)) => {
                small[..2].copy_from_slice(&v.to_be_bytes());
                &small[..2]
            }
            Message::SetBaudrate(b) | Message::BaudrateAck(Some(b)) => {
                small[0] = b.code();
                &small[..1]
            }
            Message::Error(code) => {
                small[0] = code.0;
                &small[..1]
            }
            Message::ProductCode(text) => text.as_bytes(),
            Message::FirmwareRevision(fw) => {
                small[..3].copy_from_slice(&[fw.major, fw.minor, fw.revision]);
                match (fw.build, fw.svn) {
                    (Some(b), Some(s)) => {
                        small[3..7].copy_from_slice(&b.to_be_bytes());
                        small[7..11].copy_from_slice(&s.to_be_bytes());
                        &small[..11]
                    }
                    _ => &small[..3],
                }
            }
            Message::SetOutputConfiguration(entries) | Message::OutputConfiguration(entries) => {
                for (k, e) in entries.iter().enumerate() {
                    small[4 * k..4 * k + 2].copy_from_slice(&e.id.0.to_be_bytes());
                    small[4 * k + 2..4 * k + 4].copy_from_slice(&e.rate_hz.to_be_bytes());
                }
                &small[..4 * entries.len()]
            }
            Message::MtData(d) | Message::MtData2(d) | Message::Other { data: d, .. } => d,
            _ => &[],
        };
        encode(bid, self.mid(), data, out)
    }
}
