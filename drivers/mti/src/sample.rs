//! [`ImuSample`]: the values of one measurement frame, for the rest of the workspace.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::mtdata2::{packets, GnssPvt, MtData2Error, UtcTime, Value};
use crate::xdi::{CoordinateFrame, Quantity};

/// An orientation: R_IG maps vectors of the global frame G (`frame`) into the IMU
/// (sensor) frame I. The device reports the inverse, R_GS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orientation {
    /// Rotation from the global frame to the IMU frame.
    pub r_ig: UnitQuaternion<f64>,
    /// The global frame.
    pub frame: CoordinateFrame,
}

impl Orientation {
    /// From the device quaternion q_GS = (w, x, y, z) (rotates sensor vectors into G);
    /// `None` when it is not finite or far from unit norm (|‖q‖ − 1| > 1e-3).
    pub fn from_device_quaternion(q: [f64; 4], frame: CoordinateFrame) -> Option<Orientation> {
        let q = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
        let n = q.norm();
        if !n.is_finite() || (n - 1.0).abs() > 1e-3 {
            return None;
        }
        Some(Orientation {
            r_ig: UnitQuaternion::from_quaternion(q).inverse(),
            frame,
        })
    }

    /// From the device matrix entries a..i (column-major R_GS); `None` when they are not
    /// a rotation to 1e-3.
    pub fn from_device_matrix(m: [f64; 9], frame: CoordinateFrame) -> Option<Orientation> {
        // Column-major R_GS read row by row is R_GS transposed, that is R_IG.
        let r_ig = Matrix3::from_row_slice(&m);
        if !r_ig.iter().all(|v| v.is_finite())
            || (r_ig.transpose() * r_ig - Matrix3::identity()).abs().max() > 1e-3
            || (r_ig.determinant() - 1.0).abs() > 1e-3
        {
            return None;
        }
        let rotation = Rotation3::from_matrix(&r_ig);
        Some(Orientation {
            r_ig: UnitQuaternion::from_rotation_matrix(&rotation),
            frame,
        })
    }

    /// From roll, pitch, yaw in degrees (R_GS = Rz(yaw)·Ry(pitch)·Rx(roll)).
    pub fn from_euler_deg(rpy: [f64; 3], frame: CoordinateFrame) -> Option<Orientation> {
        if !rpy.iter().all(|v| v.is_finite()) {
            return None;
        }
        let [r, p, y] = rpy.map(f64::to_radians);
        let r_gs = UnitQuaternion::from_euler_angles(r, p, y);
        Some(Orientation {
            r_ig: r_gs.inverse(),
            frame,
        })
    }
}

/// One IMU measurement, from an MTData2 payload or a legacy MTData payload. Vectors are
/// in the sensor frame unless stated; fields the frame did not carry are `None`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// 16-bit packet counter (or the legacy sample counter).
    pub packet_counter: Option<u16>,
    /// Sample time in 10 kHz ticks (SampleTimeFine, or the low bits of SampleTime64).
    pub sample_time_fine: Option<u32>,
    /// Sample time, whole seconds.
    pub sample_time_coarse: Option<u32>,
    /// UTC time.
    pub utc: Option<UtcTime>,
    /// Orientation (from the quaternion, else the matrix, else the Euler angles).
    pub orientation: Option<Orientation>,
    /// Calibrated acceleration, m/s².
    pub acceleration: Option<Vector3<f64>>,
    /// Acceleration without gravity, m/s², in the global frame.
    pub free_acceleration: Option<Vector3<f64>>,
    /// Calibrated rate of turn, rad/s.
    pub rate_of_turn: Option<Vector3<f64>>,
    /// Magnetic field, arbitrary units (normalised at calibration).
    pub magnetic_field: Option<Vector3<f64>>,
    /// Velocity increment, m/s.
    pub delta_v: Option<Vector3<f64>>,
    /// Orientation increment (w, x, y, z).
    pub delta_q: Option<[f64; 4]>,
    /// Temperature, °C.
    pub temperature: Option<f64>,
    /// Barometric pressure, Pa.
    pub pressure: Option<u32>,
    /// Latitude and longitude, degrees.
    pub lat_lon: Option<[f64; 2]>,
    /// Altitude above the ellipsoid, m.
    pub altitude: Option<f64>,
    /// Velocity in the global frame, m/s.
    pub velocity: Option<Vector3<f64>>,
    /// GNSS PVT record.
    pub gnss_pvt: Option<GnssPvt>,
    /// Status word (a status byte widened).
    pub status: Option<u32>,
    /// Raw sensor words of a legacy RAW frame: acc xyz, gyr xyz, mag xyz, temperature.
    pub raw: Option<[u16; 10]>,
    /// Packets with an identifier this crate does not know, skipped by their size.
    pub unknown_packets: u16,
}

fn vec3(r: &[f64]) -> Option<Vector3<f64>> {
    (r.len() == 3).then(|| Vector3::new(r[0], r[1], r[2]))
}

/// Why a sample could not be assembled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SampleError {
    /// The MTData2 payload is malformed.
    MtData2(MtData2Error),
    /// The orientation is not a rotation (not unit, not finite).
    BadOrientation,
    /// The legacy MTData payload does not fit its layout.
    Legacy(crate::LegacyError),
}

impl core::fmt::Display for SampleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SampleError::MtData2(e) => write!(f, "{e}"),
            SampleError::BadOrientation => write!(f, "orientation is not a rotation"),
            SampleError::Legacy(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for SampleError {}

impl From<MtData2Error> for SampleError {
    fn from(e: MtData2Error) -> Self {
        SampleError::MtData2(e)
    }
}

impl ImuSample {
    /// Assembles a sample from an MTData2 payload.
    ///
    /// # Errors
    /// [`SampleError::MtData2`] for a malformed payload, [`SampleError::BadOrientation`]
    /// when an orientation packet is not a rotation.
    pub fn from_mtdata2(payload: &[u8]) -> Result<ImuSample, SampleError> {
        let mut s = ImuSample::default();
        let mut matrix = None;
        let mut euler = None;
        for packet in packets(payload) {
            let p = packet?;
            let Some(q) = p.quantity else {
                s.unknown_packets = s.unknown_packets.saturating_add(1);
                continue;
            };
            let frame = p.id.frame().unwrap_or(CoordinateFrame::Enu);
            match (q, p.value) {
                (Quantity::PacketCounter, Value::Unsigned(v)) => s.packet_counter = Some(v as u16),
                (Quantity::SampleTimeFine, Value::Unsigned(v)) => {
                    s.sample_time_fine = Some(v as u32)
                }
                (Quantity::SampleTime64, Value::Unsigned(v)) => {
                    s.sample_time_fine = s.sample_time_fine.or(Some(v as u32))
                }
                (Quantity::SampleTimeCoarse, Value::Unsigned(v)) => {
                    s.sample_time_coarse = Some(v as u32)
                }
                (Quantity::UtcTime, Value::UtcTime(t)) => s.utc = Some(t),
                (Quantity::StatusWord | Quantity::StatusByte, Value::Unsigned(v)) => {
                    s.status = Some(v as u32)
                }
                (Quantity::BaroPressure, Value::Unsigned(v)) => s.pressure = Some(v as u32),
                (Quantity::GnssPvtData, Value::GnssPvt(pvt)) => s.gnss_pvt = Some(pvt),
                (Quantity::Quaternion, Value::Reals(r)) => {
                    let q = r.array::<4>().ok_or(SampleError::BadOrientation)?;
                    s.orientation = Some(
                        Orientation::from_device_quaternion(q, frame)
                            .ok_or(SampleError::BadOrientation)?,
                    );
                }
                (Quantity::RotationMatrix, Value::Reals(r)) => {
                    let m = r.array::<9>().ok_or(SampleError::BadOrientation)?;
                    matrix = Some(
                        Orientation::from_device_matrix(m, frame)
                            .ok_or(SampleError::BadOrientation)?,
                    );
                }
                (Quantity::EulerAngles, Value::Reals(r)) => {
                    let e = r.array::<3>().ok_or(SampleError::BadOrientation)?;
                    euler = Orientation::from_euler_deg(e, frame);
                }
                (quantity, Value::Reals(r)) => {
                    let v = r.as_slice();
                    match quantity {
                        Quantity::Acceleration => s.acceleration = vec3(v),
                        Quantity::AccelerationHr => {
                            s.acceleration = s.acceleration.or_else(|| vec3(v))
                        }
                        Quantity::FreeAcceleration => s.free_acceleration = vec3(v),
                        Quantity::RateOfTurn => s.rate_of_turn = vec3(v),
                        Quantity::RateOfTurnHr => {
                            s.rate_of_turn = s.rate_of_turn.or_else(|| vec3(v))
                        }
                        Quantity::MagneticField => s.magnetic_field = vec3(v),
                        Quantity::DeltaV => s.delta_v = vec3(v),
                        Quantity::DeltaQ => s.delta_q = r.array::<4>(),
                        Quantity::Temperature => s.temperature = v.first().copied(),
                        Quantity::AltitudeEllipsoid => s.altitude = v.first().copied(),
                        Quantity::LatLon => s.lat_lon = r.array::<2>(),
                        Quantity::VelocityXyz => s.velocity = vec3(v),
                        _ => {}
                    }
                }
                _ => {}
            }
        }
        s.orientation = s.orientation.or(matrix).or(euler);
        Ok(s)
    }

    /// Time of the sample in seconds: SampleTimeFine / 10⁴ when present, else the UTC
    /// seconds of the day.
    pub fn time_s(&self) -> Option<f64> {
        self.sample_time_fine
            .map(|t| f64::from(t) / 10_000.0)
            .or_else(|| self.utc.map(|u| u.seconds_of_day()))
    }
}
