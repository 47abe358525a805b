//! MTData2 (MID 0x36) payloads: a sequence of `XDI(u16 BE) SIZE(u8) DATA[SIZE]` packets.

use crate::wire::{read_real, write_real, Be};
use crate::xdi::{DataId, Layout, Precision, Quantity};

/// Most real numbers one packet holds (a rotation matrix).
pub const MAX_REALS: usize = 9;

/// Why an MTData2 payload or packet could not be read or written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MtData2Error {
    /// The payload ends inside a packet header or its data.
    Truncated {
        /// Offset of the packet in the payload.
        offset: usize,
    },
    /// A known identifier with a data size its layout does not allow.
    BadSize {
        /// The identifier.
        id: DataId,
        /// Bytes announced.
        size: usize,
    },
    /// The reserved coordinate-frame value `0xC` on a quantity that has a frame.
    ReservedFrame {
        /// The identifier.
        id: DataId,
    },
    /// A value outside the range of its fixed-point format, or not finite.
    OutOfRange {
        /// The identifier.
        id: DataId,
    },
    /// The value given does not match the identifier's layout.
    WrongLayout {
        /// The identifier.
        id: DataId,
    },
    /// The output buffer is full.
    BufferTooSmall,
}

impl core::fmt::Display for MtData2Error {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MtData2Error::Truncated { offset } => {
                write!(
                    f,
                    "MTData2 payload truncated in the packet at byte {offset}"
                )
            }
            MtData2Error::BadSize { id, size } => {
                write!(f, "XDI 0x{:04X} with {size} data bytes", id.0)
            }
            MtData2Error::ReservedFrame { id } => {
                write!(f, "XDI 0x{:04X} uses the reserved coordinate frame", id.0)
            }
            MtData2Error::OutOfRange { id } => {
                write!(f, "value out of the range of XDI 0x{:04X}", id.0)
            }
            MtData2Error::WrongLayout { id } => {
                write!(f, "value does not fit the layout of XDI 0x{:04X}", id.0)
            }
            MtData2Error::BufferTooSmall => write!(f, "MTData2 buffer too small"),
        }
    }
}

impl core::error::Error for MtData2Error {}

/// Up to [`MAX_REALS`] decoded real numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reals {
    values: [f64; MAX_REALS],
    len: usize,
}

impl Reals {
    /// The numbers.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// The first `N` numbers, if there are exactly `N`.
    pub fn array<const N: usize>(&self) -> Option<[f64; N]> {
        if self.len != N {
            return None;
        }
        let mut out = [0.0; N];
        out.copy_from_slice(&self.values[..N]);
        Some(out)
    }
}

/// A UTC calendar date and time of day to the second, laid out as in the MTi's UtcTime
/// and GnssPvt records: the year big-endian, then month, day, hour, minute, second.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CalendarTime {
    /// Year.
    pub year: u16,
    /// Month 1–12.
    pub month: u8,
    /// Day 1–31.
    pub day: u8,
    /// Hour 0–23.
    pub hour: u8,
    /// Minute 0–59.
    pub minute: u8,
    /// Second 0–60.
    pub second: u8,
}

impl CalendarTime {
    /// Decodes the 7 wire bytes.
    pub fn from_bytes(b: &[u8; 7]) -> CalendarTime {
        CalendarTime {
            year: u16::from_be_bytes([b[0], b[1]]),
            month: b[2],
            day: b[3],
            hour: b[4],
            minute: b[5],
            second: b[6],
        }
    }

    /// The 7 wire bytes.
    pub fn to_bytes(&self) -> [u8; 7] {
        let [y0, y1] = self.year.to_be_bytes();
        [
            y0,
            y1,
            self.month,
            self.day,
            self.hour,
            self.minute,
            self.second,
        ]
    }

    /// Whole seconds since the start of the UTC day.
    pub fn seconds_of_day(&self) -> f64 {
        f64::from(self.hour) * 3600.0 + f64::from(self.minute) * 60.0 + f64::from(self.second)
    }
}

/// The 7 calendar bytes at `at` of a record.
fn calendar_at<const N: usize>(b: &[u8; N], at: usize) -> CalendarTime {
    let mut c = [0u8; 7];
    c.copy_from_slice(&b[at..at + 7]);
    CalendarTime::from_bytes(&c)
}

/// UTC time of a sample (XDI 0x1010).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UtcTime {
    /// Nanoseconds within the second.
    pub nanos: u32,
    /// Date and time of day.
    pub calendar: CalendarTime,
    /// Validity flags (bits 0..2).
    pub flags: u8,
}

impl UtcTime {
    /// Decodes the 12 wire bytes.
    pub fn from_bytes(b: &[u8; 12]) -> UtcTime {
        UtcTime {
            nanos: b.be_u32(0),
            calendar: calendar_at(b, 4),
            flags: b[11],
        }
    }

    /// The 12 wire bytes.
    pub fn to_bytes(&self) -> [u8; 12] {
        let mut b = [0u8; 12];
        b[..4].copy_from_slice(&self.nanos.to_be_bytes());
        b[4..11].copy_from_slice(&self.calendar.to_bytes());
        b[11] = self.flags;
        b
    }

    /// Seconds since the start of the UTC day.
    pub fn seconds_of_day(&self) -> f64 {
        self.calendar.seconds_of_day() + f64::from(self.nanos) * 1e-9
    }
}

/// The 94-byte GNSS PVT record (XDI 0x7010), u-blox NAV-PVT-like. Units as on the wire:
/// degrees ×1e-7, millimetres, mm/s, heading degrees ×1e-5, DOPs ×0.01.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[allow(missing_docs)]
pub struct GnssPvt {
    pub itow_ms: u32,
    /// Date and time of day (UTC).
    pub calendar: CalendarTime,
    pub valid: u8,
    pub time_accuracy_ns: u32,
    pub nano: i32,
    pub fix_type: u8,
    pub flags: u8,
    pub num_sv: u8,
    pub reserved: u8,
    pub lon_1e7: i32,
    pub lat_1e7: i32,
    pub height_mm: i32,
    pub height_msl_mm: i32,
    pub horizontal_accuracy_mm: u32,
    pub vertical_accuracy_mm: u32,
    pub vel_n_mm_s: i32,
    pub vel_e_mm_s: i32,
    pub vel_d_mm_s: i32,
    pub ground_speed_mm_s: i32,
    pub heading_motion_1e5: i32,
    pub speed_accuracy_mm_s: u32,
    pub heading_accuracy_1e5: u32,
    pub heading_vehicle_1e5: i32,
    pub gdop: u16,
    pub pdop: u16,
    pub tdop: u16,
    pub vdop: u16,
    pub hdop: u16,
    pub ndop: u16,
    pub edop: u16,
}

impl GnssPvt {
    /// Decodes the 94 wire bytes.
    pub fn from_bytes(b: &[u8; 94]) -> GnssPvt {
        GnssPvt {
            itow_ms: b.be_u32(0),
            calendar: calendar_at(b, 4),
            valid: b[11],
            time_accuracy_ns: b.be_u32(12),
            nano: b.be_i32(16),
            fix_type: b[20],
            flags: b[21],
            num_sv: b[22],
            reserved: b[23],
            lon_1e7: b.be_i32(24),
            lat_1e7: b.be_i32(28),
            height_mm: b.be_i32(32),
            height_msl_mm: b.be_i32(36),
            horizontal_accuracy_mm: b.be_u32(40),
            vertical_accuracy_mm: b.be_u32(44),
            vel_n_mm_s: b.be_i32(48),
            vel_e_mm_s: b.be_i32(52),
            vel_d_mm_s: b.be_i32(56),
            ground_speed_mm_s: b.be_i32(60),
            heading_motion_1e5: b.be_i32(64),
            speed_accuracy_mm_s: b.be_u32(68),
            heading_accuracy_1e5: b.be_u32(72),
            heading_vehicle_1e5: b.be_i32(76),
            gdop: b.be_u16(80),
            pdop: b.be_u16(82),
            tdop: b.be_u16(84),
            vdop: b.be_u16(86),
            hdop: b.be_u16(88),
            ndop: b.be_u16(90),
            edop: b.be_u16(92),
        }
    }

    /// Latitude, degrees.
    pub fn lat_deg(&self) -> f64 {
        f64::from(self.lat_1e7) * 1e-7
    }

    /// Longitude, degrees.
    pub fn lon_deg(&self) -> f64 {
        f64::from(self.lon_1e7) * 1e-7
    }
}

/// GNSS satellite information (XDI 0x7020): a header and `num_svs` 4-byte records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GnssSatInfo<'a> {
    /// Time of week, ms.
    pub itow_ms: u32,
    /// Satellites announced.
    pub num_svs: u8,
    /// The records (`gnssId, svId, cno, flags`), as many as the packet holds.
    pub records: &'a [u8],
}

impl GnssSatInfo<'_> {
    /// The satellite records as `[gnss_id, sv_id, cno, flags]`.
    pub fn satellites(&self) -> impl Iterator<Item = [u8; 4]> + '_ {
        self.records
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
    }
}

/// A decoded packet value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// Real numbers, already converted from the wire precision.
    Reals(Reals),
    /// An unsigned integer.
    Unsigned(u64),
    /// UTC time.
    UtcTime(UtcTime),
    /// GNSS PVT record.
    GnssPvt(GnssPvt),
    /// GNSS satellite information.
    GnssSatInfo(GnssSatInfo<'a>),
    /// Undecoded bytes: raw sensor words, or an unknown identifier's data.
    Bytes(&'a [u8]),
}

/// One MTData2 packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packet<'a> {
    /// The identifier.
    pub id: DataId,
    /// The quantity; `None` for identifiers this crate does not know (their data is
    /// given as [`Value::Bytes`]).
    pub quantity: Option<Quantity>,
    /// The value.
    pub value: Value<'a>,
}

impl<'a> Packet<'a> {
    /// Decodes the data of one packet.
    ///
    /// # Errors
    /// [`MtData2Error::BadSize`] when a known identifier carries a size its layout does
    /// not allow, [`MtData2Error::ReservedFrame`] for the reserved frame bits.
    pub fn decode(id: DataId, data: &'a [u8]) -> Result<Packet<'a>, MtData2Error> {
        let Some(quantity) = id.quantity() else {
            return Ok(Packet {
                id,
                quantity: None,
                value: Value::Bytes(data),
            });
        };
        check_packet(id, quantity, data)?;
        let bad = MtData2Error::BadSize {
            id,
            size: data.len(),
        };
        let value = match quantity.layout() {
            Layout::Reals(n) => {
                let mut values = [0.0; MAX_REALS];
                read_reals(id, data, &mut values[..n.min(MAX_REALS)]);
                Value::Reals(Reals { values, len: n })
            }
            Layout::Unsigned(_) => {
                Value::Unsigned(data.iter().fold(0u64, |acc, b| (acc << 8) | u64::from(*b)))
            }
            Layout::UtcTime => {
                Value::UtcTime(UtcTime::from_bytes(data.try_into().map_err(|_| bad)?))
            }
            Layout::GnssPvt => {
                Value::GnssPvt(GnssPvt::from_bytes(data.try_into().map_err(|_| bad)?))
            }
            Layout::GnssSatInfo => {
                if data.len() < 8 || (data.len() - 8) % 4 != 0 {
                    return Err(bad);
                }
                Value::GnssSatInfo(GnssSatInfo {
                    itow_ms: data.be_u32(0),
                    num_svs: data[4],
                    records: &data[8..],
                })
            }
            Layout::Bytes => Value::Bytes(data),
        };
        Ok(Packet {
            id,
            quantity: Some(quantity),
            value,
        })
    }

    /// The real numbers, if the value is real-valued.
    pub fn reals(&self) -> Option<&[f64]> {
        match &self.value {
            Value::Reals(r) => Some(r.as_slice()),
            _ => None,
        }
    }
}

/// The packets of an MTData2 payload, in order. Yields an error once and stops when the
/// payload is malformed.
///
/// ```
/// use relais_mti::{packets, Quantity, Value};
/// // PacketCounter 17, then an unknown identifier 0x0F00 with two bytes.
/// let payload = [0x10, 0x20, 0x02, 0x00, 0x11, 0x0F, 0x00, 0x02, 0xAA, 0xBB];
/// let mut it = packets(&payload);
/// let p = it.next().unwrap()?;
/// assert_eq!((p.quantity, p.value), (Some(Quantity::PacketCounter), Value::Unsigned(17)));
/// assert_eq!(it.next().unwrap()?.quantity, None);
/// assert!(it.next().is_none());
/// # Ok::<(), relais_mti::MtData2Error>(())
/// ```
pub fn packets(payload: &[u8]) -> Packets<'_> {
    Packets {
        payload,
        offset: 0,
        failed: false,
    }
}

/// The checks of a known quantity's packet: a frame where the quantity has one
/// ([`MtData2Error::ReservedFrame`]), the size its layout and precision give
/// ([`MtData2Error::BadSize`]).
pub(crate) fn check_packet(
    id: DataId,
    quantity: Quantity,
    data: &[u8],
) -> Result<(), MtData2Error> {
    if quantity.has_frame() && id.frame().is_none() {
        return Err(MtData2Error::ReservedFrame { id });
    }
    match id.data_size() {
        Some(size) if size != data.len() => Err(MtData2Error::BadSize {
            id,
            size: data.len(),
        }),
        _ => Ok(()),
    }
}

/// The first `out.len()` reals of a packet at its identifier's precision (as many as
/// `data` holds; the rest of `out` untouched).
pub(crate) fn read_reals(id: DataId, data: &[u8], out: &mut [f64]) {
    let precision = id.precision();
    for (v, bytes) in out.iter_mut().zip(data.chunks_exact(precision.size())) {
        *v = read_real(precision, bytes);
    }
}

/// The packet at byte `at` of an MTData2 payload, undecoded: its identifier, its data and
/// the offset of the next packet. [`MtData2Error::Truncated`] when its header or data
/// runs past the payload.
pub(crate) fn raw_packet(
    payload: &[u8],
    at: usize,
) -> Result<(DataId, &[u8], usize), MtData2Error> {
    let truncated = MtData2Error::Truncated { offset: at };
    let rest = payload.get(at..).ok_or(truncated)?;
    if rest.len() < 3 {
        return Err(truncated);
    }
    let id = DataId(rest.be_u16(0));
    let size = usize::from(rest[2]);
    let data = rest.get(3..3 + size).ok_or(truncated)?;
    Ok((id, data, at + 3 + size))
}

/// Iterator returned by [`packets`].
#[derive(Debug, Clone)]
pub struct Packets<'a> {
    payload: &'a [u8],
    offset: usize,
    failed: bool,
}

impl<'a> Iterator for Packets<'a> {
    type Item = Result<Packet<'a>, MtData2Error>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed || self.offset >= self.payload.len() {
            return None;
        }
        let (id, data, next) = match raw_packet(self.payload, self.offset) {
            Ok(p) => p,
            Err(e) => {
                self.failed = true;
                return Some(Err(e));
            }
        };
        self.offset = next;
        let packet = Packet::decode(id, data);
        if packet.is_err() {
            self.failed = true;
        }
        Some(packet)
    }
}

/// Writes MTData2 packets into a caller buffer.
///
/// ```
/// use relais_mti::{packets, CoordinateFrame, DataId, MtData2Writer, Precision, Quantity};
/// let mut buf = [0u8; 64];
/// let mut w = MtData2Writer::new(&mut buf);
/// w.unsigned(DataId::new(Quantity::PacketCounter, CoordinateFrame::Enu, Precision::Float32), 7)?;
/// let quat = DataId::new(Quantity::Quaternion, CoordinateFrame::Ned, Precision::Fp1632);
/// w.reals(quat, &[1.0, 0.0, 0.0, 0.0])?;
/// let n = w.len();
/// let p = packets(&buf[..n]).nth(1).unwrap()?;
/// assert_eq!(p.reals(), Some(&[1.0, 0.0, 0.0, 0.0][..]));
/// # Ok::<(), relais_mti::MtData2Error>(())
/// ```
#[derive(Debug)]
pub struct MtData2Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> MtData2Writer<'a> {
    /// A writer filling `buf` from its start.
    pub fn new(buf: &'a mut [u8]) -> Self {
        MtData2Writer { buf, len: 0 }
    }

    /// Bytes written.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing was written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The payload written so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    fn header(&mut self, id: DataId, size: usize) -> Result<&mut [u8], MtData2Error> {
        let size_byte = u8::try_from(size).map_err(|_| MtData2Error::BadSize { id, size })?;
        let end = self.len + 3 + size;
        let out = self
            .buf
            .get_mut(self.len..end)
            .ok_or(MtData2Error::BufferTooSmall)?;
        out[..2].copy_from_slice(&id.0.to_be_bytes());
        out[2] = size_byte;
        self.len = end;
        Ok(&mut out[3..])
    }

    /// Writes a real-valued packet at the identifier's precision.
    ///
    /// # Errors
    /// [`MtData2Error::WrongLayout`] when `id` is not real-valued with `values.len()`
    /// numbers, [`MtData2Error::OutOfRange`] for a value its format cannot hold,
    /// [`MtData2Error::BufferTooSmall`].
    pub fn reals(&mut self, id: DataId, values: &[f64]) -> Result<(), MtData2Error> {
        match id.quantity().map(Quantity::layout) {
            Some(Layout::Reals(n)) if n == values.len() => {}
            _ => return Err(MtData2Error::WrongLayout { id }),
        }
        let precision: Precision = id.precision();
        let step = precision.size();
        let start = self.len;
        let out = self.header(id, values.len() * step)?;
        for (k, v) in values.iter().enumerate() {
            if write_real(precision, *v, &mut out[k * step..(k + 1) * step]).is_err() {
                self.len = start;
                return Err(MtData2Error::OutOfRange { id });
            }
        }
        Ok(())
    }

    /// Writes an unsigned-integer packet (counter, sample time, status, pressure).
    ///
    /// # Errors
    /// [`MtData2Error::WrongLayout`] when `id` is not an integer quantity,
    /// [`MtData2Error::OutOfRange`] when `value` does not fit, [`MtData2Error::BufferTooSmall`].
    pub fn unsigned(&mut self, id: DataId, value: u64) -> Result<(), MtData2Error> {
        let Some(Layout::Unsigned(n)) = id.quantity().map(Quantity::layout) else {
            return Err(MtData2Error::WrongLayout { id });
        };
        if n < 8 && value >> (8 * n) != 0 {
            return Err(MtData2Error::OutOfRange { id });
        }
        let out = self.header(id, n)?;
        out.copy_from_slice(&value.to_be_bytes()[8 - n..]);
        Ok(())
    }

    /// Writes a UTC time packet.
    ///
    /// # Errors
    /// [`MtData2Error::BufferTooSmall`].
    pub fn utc_time(&mut self, time: &UtcTime) -> Result<(), MtData2Error> {
        let id = DataId(Quantity::UtcTime.base_id());
        self.header(id, 12)?.copy_from_slice(&time.to_bytes());
        Ok(())
    }

    /// Writes a packet with arbitrary data (unknown or raw identifiers).
    ///
    /// # Errors
    /// [`MtData2Error::BadSize`] above 255 bytes, [`MtData2Error::BufferTooSmall`].
    pub fn raw(&mut self, id: DataId, data: &[u8]) -> Result<(), MtData2Error> {
        self.header(id, data.len())?.copy_from_slice(data);
        Ok(())
    }
}
