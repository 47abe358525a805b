//! Legacy MTData (MID 0x32) of the 2004–2009 MTi / MTi-G / MTx, whose layout is fixed
//! by OutputMode (u16) and OutputSettings (u32).

use nalgebra::{UnitQuaternion, Vector3};

use crate::mtdata2::UtcTime;
use crate::sample::{ImuSample, Orientation};
use crate::wire::{read_real, write_real, Be};
use crate::xdi::{CoordinateFrame, Precision};

/// OutputMode bits.
pub mod mode {
    /// Temperature.
    pub const TEMPERATURE: u16 = 0x0001;
    /// Calibrated acceleration, rate of turn, magnetic field.
    pub const CALIBRATED: u16 = 0x0002;
    /// Orientation.
    pub const ORIENTATION: u16 = 0x0004;
    /// Analogue inputs.
    pub const AUXILIARY: u16 = 0x0008;
    /// Position (MTi-G).
    pub const POSITION: u16 = 0x0010;
    /// Velocity (MTi-G).
    pub const VELOCITY: u16 = 0x0020;
    /// Status byte (MTi-G).
    pub const STATUS: u16 = 0x0800;
    /// Raw GPS record (MTi-G).
    pub const RAW_GPS: u16 = 0x1000;
    /// Raw sensor words (exclusive of calibrated and orientation).
    pub const RAW: u16 = 0x4000;
}

/// OutputSettings bits and fields.
pub mod settings {
    /// Timestamp field mask (bits 1..0).
    pub const TIMESTAMP_MASK: u32 = 0x3;
    /// Sample counter timestamp.
    pub const TIMESTAMP_COUNTER: u32 = 0x1;
    /// UTC timestamp (MTi-G).
    pub const TIMESTAMP_UTC: u32 = 0x2;
    /// Orientation field mask (bits 3..2).
    pub const ORIENTATION_MASK: u32 = 0xC;
    /// Quaternion orientation.
    pub const ORIENTATION_QUATERNION: u32 = 0x0;
    /// Euler orientation.
    pub const ORIENTATION_EULER: u32 = 0x4;
    /// Matrix orientation.
    pub const ORIENTATION_MATRIX: u32 = 0x8;
    /// Disable acceleration in the calibrated block.
    pub const NO_ACC: u32 = 0x10;
    /// Disable rate of turn in the calibrated block.
    pub const NO_GYR: u32 = 0x20;
    /// Disable magnetic field in the calibrated block.
    pub const NO_MAG: u32 = 0x40;
    /// Format mask (bits 9..8): 0 float, 1 fixed 12.20.
    pub const FORMAT_MASK: u32 = 0x300;
    /// Fixed 12.20 format.
    pub const FORMAT_FP1220: u32 = 0x100;
    /// Disable analogue input 1.
    pub const NO_AIN1: u32 = 0x400;
    /// Disable analogue input 2.
    pub const NO_AIN2: u32 = 0x800;
    /// Orientation in NED (later firmware).
    pub const NED: u32 = 0x8000_0000;
}

/// Why a legacy configuration or payload was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LegacyError {
    /// RAW combined with calibrated or orientation output, the reserved orientation
    /// value, or a format other than float and 12.20.
    BadConfiguration,
    /// The payload length is not the one the configuration implies.
    BadLength {
        /// Bytes expected.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// The orientation is not a rotation.
    BadOrientation,
}

impl core::fmt::Display for LegacyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LegacyError::BadConfiguration => write!(f, "invalid OutputMode/OutputSettings"),
            LegacyError::BadLength { expected, got } => {
                write!(f, "legacy MTData of {got} bytes, {expected} expected")
            }
            LegacyError::BadOrientation => write!(f, "orientation is not a rotation"),
        }
    }
}

impl core::error::Error for LegacyError {}

/// The output configuration of a legacy device, which fixes its MTData layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LegacyConfig {
    /// OutputMode.
    pub mode: u16,
    /// OutputSettings.
    pub settings: u32,
}

impl Default for LegacyConfig {
    /// The factory default: orientation quaternion and sample counter (18 bytes).
    fn default() -> Self {
        LegacyConfig {
            mode: mode::ORIENTATION,
            settings: settings::TIMESTAMP_COUNTER,
        }
    }
}

impl LegacyConfig {
    fn precision(&self) -> Result<Precision, LegacyError> {
        match self.settings & settings::FORMAT_MASK {
            0 => Ok(Precision::Float32),
            settings::FORMAT_FP1220 => Ok(Precision::Fp1220),
            _ => Err(LegacyError::BadConfiguration),
        }
    }

    fn orientation_reals(&self) -> Result<usize, LegacyError> {
        match self.settings & settings::ORIENTATION_MASK {
            settings::ORIENTATION_QUATERNION => Ok(4),
            settings::ORIENTATION_EULER => Ok(3),
            settings::ORIENTATION_MATRIX => Ok(9),
            _ => Err(LegacyError::BadConfiguration),
        }
    }

    fn calibrated_vectors(&self) -> usize {
        [settings::NO_ACC, settings::NO_GYR, settings::NO_MAG]
            .iter()
            .filter(|bit| self.settings & **bit == 0)
            .count()
    }

    fn aux_inputs(&self) -> usize {
        [settings::NO_AIN1, settings::NO_AIN2]
            .iter()
            .filter(|bit| self.settings & **bit == 0)
            .count()
    }

    /// Bytes of one MTData payload under this configuration.
    ///
    /// ```
    /// use relais_mti::LegacyConfig;
    /// assert_eq!(LegacyConfig::default().data_len(), Ok(18));
    /// ```
    ///
    /// # Errors
    /// [`LegacyError::BadConfiguration`].
    pub fn data_len(&self) -> Result<usize, LegacyError> {
        let m = self.mode;
        if m & mode::RAW != 0 && m & (mode::CALIBRATED | mode::ORIENTATION) != 0 {
            return Err(LegacyError::BadConfiguration);
        }
        let real = self.precision()?.size();
        let mut n = 0;
        if m & mode::RAW != 0 {
            n += 20;
        }
        if m & mode::RAW_GPS != 0 {
            n += 44;
        }
        if m & mode::TEMPERATURE != 0 {
            n += real;
        }
        if m & mode::CALIBRATED != 0 {
            n += 3 * real * self.calibrated_vectors();
        }
        if m & mode::ORIENTATION != 0 {
            n += real * self.orientation_reals()?;
        }
        if m & mode::AUXILIARY != 0 {
            n += 2 * self.aux_inputs();
        }
        if m & mode::POSITION != 0 {
            n += 3 * real;
        }
        if m & mode::VELOCITY != 0 {
            n += 3 * real;
        }
        if m & mode::STATUS != 0 {
            n += 1;
        }
        n += match self.settings & settings::TIMESTAMP_MASK {
            0 => 0,
            settings::TIMESTAMP_COUNTER => 2,
            settings::TIMESTAMP_UTC => 12,
            _ => return Err(LegacyError::BadConfiguration),
        };
        Ok(n)
    }

    fn frame(&self) -> CoordinateFrame {
        if self.settings & settings::NED != 0 {
            CoordinateFrame::Ned
        } else {
            CoordinateFrame::Enu
        }
    }

    /// Decodes one MTData payload into a sample (analogue inputs and the raw GPS record
    /// are not carried into [`ImuSample`]).
    ///
    /// # Errors
    /// [`LegacyError::BadConfiguration`], [`LegacyError::BadLength`],
    /// [`LegacyError::BadOrientation`].
    pub fn decode(&self, data: &[u8]) -> Result<ImuSample, LegacyError> {
        let expected = self.data_len()?;
        if data.len() != expected {
            return Err(LegacyError::BadLength {
                expected,
                got: data.len(),
            });
        }
        let mut c = Reader {
            data,
            at: 0,
            precision: self.precision()?,
        };
        let mut s = ImuSample::default();
        let (m, set) = (self.mode, self.settings);
        if m & mode::RAW != 0 {
            let mut words = [0u16; 10];
            for w in &mut words {
                *w = c.u16();
            }
            s.raw = Some(words);
        }
        if m & mode::RAW_GPS != 0 {
            c.at += 44;
        }
        if m & mode::TEMPERATURE != 0 {
            s.temperature = Some(c.reals::<1>()[0]);
        }
        if m & mode::CALIBRATED != 0 {
            if set & settings::NO_ACC == 0 {
                s.acceleration = Some(c.reals::<3>().into());
            }
            if set & settings::NO_GYR == 0 {
                s.rate_of_turn = Some(c.reals::<3>().into());
            }
            if set & settings::NO_MAG == 0 {
                s.magnetic_field = Some(c.reals::<3>().into());
            }
        }
        if m & mode::ORIENTATION != 0 {
            let frame = self.frame();
            let o = match self.orientation_reals()? {
                4 => Orientation::from_device_quaternion(c.reals::<4>(), frame),
                3 => Orientation::from_euler_deg(c.reals::<3>(), frame),
                _ => Orientation::from_device_matrix(c.reals::<9>(), frame),
            };
            s.orientation = Some(o.ok_or(LegacyError::BadOrientation)?);
        }
        if m & mode::AUXILIARY != 0 {
            c.at += 2 * self.aux_inputs();
        }
        if m & mode::POSITION != 0 {
            let [lat, lon, alt] = c.reals::<3>();
            s.lat_lon = Some([lat, lon]);
            s.altitude = Some(alt);
        }
        if m & mode::VELOCITY != 0 {
            s.velocity = Some(c.reals::<3>().into());
        }
        if m & mode::STATUS != 0 {
            s.status = Some(u32::from(data[c.at]));
            c.at += 1;
        }
        match set & settings::TIMESTAMP_MASK {
            settings::TIMESTAMP_COUNTER => s.packet_counter = Some(c.u16()),
            settings::TIMESTAMP_UTC => {
                let mut b = [0u8; 12];
                b.copy_from_slice(&data[c.at..c.at + 12]);
                s.utc = Some(UtcTime::from_bytes(&b));
            }
            _ => {}
        }
        Ok(s)
    }

    /// Encodes a sample as this configuration lays it out (for simulators and tests):
    /// the device quaternion / Euler angles / matrix are derived from
    /// `sample.orientation`, and fields the sample lacks are written as zeros (identity
    /// orientation). RAW and RAWGPS layouts are not encoded.
    ///
    /// # Errors
    /// [`LegacyError::BadConfiguration`] (also for a value 12.20 cannot hold),
    /// [`LegacyError::BadLength`] when `out` is too short.
    pub fn encode(&self, sample: &ImuSample, out: &mut [u8]) -> Result<usize, LegacyError> {
        let n = self.data_len()?;
        let got = out.len();
        let out = out
            .get_mut(..n)
            .ok_or(LegacyError::BadLength { expected: n, got })?;
        out.fill(0);
        let (m, set) = (self.mode, self.settings);
        if m & (mode::RAW | mode::RAW_GPS) != 0 {
            return Err(LegacyError::BadConfiguration);
        }
        let mut w = Writer {
            out,
            at: 0,
            precision: self.precision()?,
        };
        let zero = Vector3::zeros();
        if m & mode::TEMPERATURE != 0 {
            w.reals(&[sample.temperature.unwrap_or(0.0)])?;
        }
        if m & mode::CALIBRATED != 0 {
            for (bit, v) in [
                (settings::NO_ACC, sample.acceleration),
                (settings::NO_GYR, sample.rate_of_turn),
                (settings::NO_MAG, sample.magnetic_field),
            ] {
                if set & bit == 0 {
                    w.reals(v.unwrap_or(zero).as_slice())?;
                }
            }
        }
        if m & mode::ORIENTATION != 0 {
            let r_gs = sample
                .orientation
                .map(|o| o.r_ig.inverse())
                .unwrap_or_else(UnitQuaternion::identity);
            match self.orientation_reals()? {
                4 => w.reals(&[r_gs.w, r_gs.i, r_gs.j, r_gs.k])?,
                3 => {
                    let (r, p, y) = r_gs.euler_angles();
                    w.reals(&[r.to_degrees(), p.to_degrees(), y.to_degrees()])?
                }
                // nalgebra stores column-major, the order of a..i.
                _ => w.reals(r_gs.to_rotation_matrix().matrix().as_slice())?,
            }
        }
        if m & mode::AUXILIARY != 0 {
            w.at += 2 * self.aux_inputs();
        }
        if m & mode::POSITION != 0 {
            let ll = sample.lat_lon.unwrap_or([0.0; 2]);
            w.reals(&[ll[0], ll[1], sample.altitude.unwrap_or(0.0)])?;
        }
        if m & mode::VELOCITY != 0 {
            w.reals(sample.velocity.unwrap_or(zero).as_slice())?;
        }
        if m & mode::STATUS != 0 {
            w.bytes(&[sample.status.unwrap_or(0) as u8]);
        }
        match set & settings::TIMESTAMP_MASK {
            settings::TIMESTAMP_COUNTER => {
                w.bytes(&sample.packet_counter.unwrap_or(0).to_be_bytes())
            }
            settings::TIMESTAMP_UTC => w.bytes(&sample.utc.unwrap_or_default().to_bytes()),
            _ => {}
        }
        Ok(n)
    }
}

/// Reads blocks from a payload whose length was checked against the configuration.
struct Reader<'a> {
    data: &'a [u8],
    at: usize,
    precision: Precision,
}

impl Reader<'_> {
    fn reals<const N: usize>(&mut self) -> [f64; N] {
        let size = self.precision.size();
        let mut out = [0.0; N];
        for v in &mut out {
            *v = read_real(self.precision, &self.data[self.at..self.at + size]);
            self.at += size;
        }
        out
    }

    fn u16(&mut self) -> u16 {
        let v = self.data.be_u16(self.at);
        self.at += 2;
        v
    }
}

/// Writes blocks into a buffer of the configuration's length.
struct Writer<'a> {
    out: &'a mut [u8],
    at: usize,
    precision: Precision,
}

impl Writer<'_> {
    fn reals(&mut self, values: &[f64]) -> Result<(), LegacyError> {
        let size = self.precision.size();
        for v in values {
            write_real(self.precision, *v, &mut self.out[self.at..self.at + size])
                .map_err(|_| LegacyError::BadConfiguration)?;
            self.at += size;
        }
        Ok(())
    }

    fn bytes(&mut self, b: &[u8]) {
        self.out[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }
}
