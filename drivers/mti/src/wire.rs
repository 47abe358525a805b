//! Big-endian field access and the four real-number formats.

use crate::xdi::Precision;

/// Big-endian reads at fixed offsets of a slice the caller has checked to be long enough.
pub(crate) trait Be {
    fn be_u16(&self, at: usize) -> u16;
    fn be_u32(&self, at: usize) -> u32;
    fn be_i32(&self, at: usize) -> i32 {
        self.be_u32(at) as i32
    }
}

impl Be for [u8] {
    fn be_u16(&self, at: usize) -> u16 {
        u16::from_be_bytes([self[at], self[at + 1]])
    }
    fn be_u32(&self, at: usize) -> u32 {
        u32::from_be_bytes([self[at], self[at + 1], self[at + 2], self[at + 3]])
    }
}

impl<const N: usize> Be for [u8; N] {
    fn be_u16(&self, at: usize) -> u16 {
        self[..].be_u16(at)
    }
    fn be_u32(&self, at: usize) -> u32 {
        self[..].be_u32(at)
    }
}

const TWO_20: f64 = 1_048_576.0;
const TWO_32: f64 = 4_294_967_296.0;

/// Reads one real of `precision` from exactly `precision.size()` bytes.
pub(crate) fn read_real(precision: Precision, b: &[u8]) -> f64 {
    match precision {
        Precision::Float32 => f64::from(f32::from_bits(b.be_u32(0))),
        Precision::Fp1220 => f64::from(b.be_i32(0)) / TWO_20,
        Precision::Fp1632 => {
            // Fraction (u32) first, then the signed 16-bit integer part.
            let fraction = i64::from(b.be_u32(0));
            let integer = i64::from(b.be_u16(4) as i16);
            ((integer << 32) | fraction) as f64 / TWO_32
        }
        Precision::Float64 => {
            f64::from_bits((u64::from(b.be_u32(0)) << 32) | u64::from(b.be_u32(4)))
        }
    }
}

/// The value does not fit the format (or is not finite).
#[derive(Debug)]
pub(crate) struct OutOfRange;

/// Writes one real into exactly `precision.size()` bytes, rounding to nearest.
pub(crate) fn write_real(precision: Precision, v: f64, out: &mut [u8]) -> Result<(), OutOfRange> {
    if !v.is_finite() {
        return Err(OutOfRange);
    }
    match precision {
        Precision::Float32 => {
            let f = v as f32;
            if !f.is_finite() {
                return Err(OutOfRange);
            }
            out.copy_from_slice(&f.to_bits().to_be_bytes());
        }
        Precision::Fp1220 => {
            let i = libm::round(v * TWO_20);
            if !(-2_147_483_648.0..=2_147_483_647.0).contains(&i) {
                return Err(OutOfRange);
            }
            out.copy_from_slice(&(i as i32).to_be_bytes());
        }
        Precision::Fp1632 => {
            let i = libm::round(v * TWO_32);
            if !(-140_737_488_355_328.0..=140_737_488_355_327.0).contains(&i) {
                return Err(OutOfRange);
            }
            let i = i as i64;
            out[..4].copy_from_slice(&((i & 0xFFFF_FFFF) as u32).to_be_bytes());
            out[4..].copy_from_slice(&((i >> 32) as i16).to_be_bytes());
        }
        Precision::Float64 => out.copy_from_slice(&v.to_bits().to_be_bytes()),
    }
    Ok(())
}
