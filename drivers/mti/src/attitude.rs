//! The time and orientation of a measurement frame alone, for consumers (sensor-hub
//! firmware) that need nothing else: the other packets are skipped undecoded, so their
//! decoders stay out of the image.

use crate::mtdata2::{check_packet, raw_packet, read_reals, MtData2Error, UtcTime};
use crate::sample::{Orientation, SampleError};
use crate::xdi::{CoordinateFrame, DataId, Quantity};

/// The time and orientation of one MTData2 measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Time of the sample, s: SampleTimeFine / 10⁴ (else SampleTime64's low 32 bits),
    /// else the UTC seconds of the day.
    pub time_s: Option<f64>,
    /// The orientation: from the quaternion, else the rotation matrix, else the Euler
    /// angles.
    pub orientation: Option<Orientation>,
}

impl Attitude {
    /// Decodes the time and orientation packets of an MTData2 payload and skips the
    /// others (their framing is checked, not their contents). For a payload
    /// [`crate::ImuSample::from_mtdata2`] accepts, the result is its `time_s()` and
    /// `orientation`.
    ///
    /// ```
    /// use relais_mti::{Attitude, CoordinateFrame, DataId, MtData2Writer, Precision, Quantity};
    /// let mut buf = [0u8; 64];
    /// let mut w = MtData2Writer::new(&mut buf);
    /// let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
    /// w.unsigned(id(Quantity::SampleTimeFine), 25_000)?;
    /// w.reals(id(Quantity::Quaternion), &[1.0, 0.0, 0.0, 0.0])?;
    /// let n = w.len();
    /// let a = Attitude::from_mtdata2(&buf[..n])?;
    /// assert_eq!(a.time_s, Some(2.5));
    /// assert!(a.orientation.is_some());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SampleError::MtData2`] for a truncated payload or a time or orientation packet of
    /// the wrong size or with a reserved frame; [`SampleError::BadOrientation`] when the
    /// quaternion or matrix is not a rotation.
    pub fn from_mtdata2(payload: &[u8]) -> Result<Attitude, SampleError> {
        let (mut fine, mut utc) = (None, None);
        let (mut quaternion, mut matrix, mut euler) = (None, None, None);
        let mut at = 0;
        while at < payload.len() {
            let (id, data, next) = raw_packet(payload, at)?;
            at = next;
            let Some(quantity) = id.quantity() else {
                continue;
            };
            let wanted = matches!(
                quantity,
                Quantity::SampleTimeFine
                    | Quantity::SampleTime64
                    | Quantity::UtcTime
                    | Quantity::Quaternion
                    | Quantity::RotationMatrix
                    | Quantity::EulerAngles
            );
            if !wanted {
                continue;
            }
            check_packet(id, quantity, data)?;
            let frame = id.frame().unwrap_or(CoordinateFrame::Enu);
            let reals = |out: &mut [f64]| read_reals(id, data, out);
            let unsigned = || data.iter().fold(0u64, |acc, b| (acc << 8) | u64::from(*b));
            match quantity {
                Quantity::SampleTimeFine => fine = Some(unsigned() as u32),
                Quantity::SampleTime64 => fine = fine.or(Some(unsigned() as u32)),
                Quantity::UtcTime => {
                    let bytes: &[u8; 12] = data.try_into().map_err(|_| bad_size(id, data))?;
                    utc = Some(UtcTime::from_bytes(bytes));
                }
                Quantity::Quaternion => {
                    let mut q = [0.0; 4];
                    reals(&mut q);
                    let o = Orientation::from_device_quaternion(q, frame);
                    quaternion = Some(o.ok_or(SampleError::BadOrientation)?);
                }
                Quantity::RotationMatrix => {
                    let mut m = [0.0; 9];
                    reals(&mut m);
                    let o = Orientation::from_device_matrix(m, frame);
                    matrix = Some(o.ok_or(SampleError::BadOrientation)?);
                }
                _ => {
                    let mut e = [0.0; 3];
                    reals(&mut e);
                    euler = Orientation::from_euler_deg(e, frame);
                }
            }
        }
        Ok(Attitude {
            time_s: fine
                .map(|t| f64::from(t) / 10_000.0)
                .or_else(|| utc.map(|u| u.seconds_of_day())),
            orientation: quaternion.or(matrix).or(euler),
        })
    }
}

fn bad_size(id: DataId, data: &[u8]) -> MtData2Error {
    MtData2Error::BadSize {
        id,
        size: data.len(),
    }
}
