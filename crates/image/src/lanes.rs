//! Loads and stores of 8-lane `f32` vectors (`wide::f32x8`: two SSE registers on baseline
//! x86-64, one AVX register where the target has it) for the vector kernels.

use wide::f32x8;

/// Lanes of the vector kernels.
pub(crate) const LANES: usize = 8;

/// `s[i..i + 8]` as a vector (callers stay inside `s`: a slice past its end panics).
#[inline(always)]
pub(crate) fn lane(s: &[f32], i: usize) -> f32x8 {
    f32x8::new(<[f32; LANES]>::try_from(&s[i..i + LANES]).unwrap_or_default())
}

/// Stores `v` into `s[i..i + 8]` (callers stay inside `s`).
#[inline(always)]
pub(crate) fn put(s: &mut [f32], i: usize, v: f32x8) {
    s[i..i + LANES].copy_from_slice(&v.to_array());
}
