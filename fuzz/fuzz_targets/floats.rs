//! Bytes → f64 values for the numeric targets: 8 bytes each, so the fuzzer reaches NaN,
//! infinities, subnormals and huge values as easily as ordinary numbers.

pub fn floats<const N: usize>(data: &[u8]) -> [f64; N] {
    core::array::from_fn(|i| {
        let mut b = [0u8; 8];
        if let Some(chunk) = data.get(8 * i..8 * i + 8) {
            b.copy_from_slice(chunk);
        }
        f64::from_le_bytes(b)
    })
}

/// Every element is a finite number (results must be, too).
pub fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}
