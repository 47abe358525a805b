//! Loads and stores of 8-lane `f32` vectors (`wide::f32x8`: two SSE registers on baseline
//! x86-64, one AVX register where the target has it) for the vector kernels.

use wide::f32x8;

/// Lanes of the vector kernels.
pub const LANES: usize = 8;

/// `s[i..i + 8]` as a vector; zeros when `s` holds fewer than `i + 8` elements (the
/// kernels index inside their rows, so that is a caller's bug, not a panic).
#[inline(always)]
pub fn lane(s: &[f32], i: usize) -> f32x8 {
    let window = i.checked_add(LANES).and_then(|end| s.get(i..end));
    f32x8::new(window.and_then(|w| w.try_into().ok()).unwrap_or_default())
}

/// Stores `v` into `s[i..i + 8]`; nothing when `s` holds fewer than `i + 8` elements.
#[inline(always)]
pub fn put(s: &mut [f32], i: usize, v: f32x8) {
    if let Some(window) = i.checked_add(LANES).and_then(|end| s.get_mut(i..end)) {
        window.copy_from_slice(&v.to_array());
    }
}

/// The slice as whole 8-lane vectors; a remainder shorter than [`LANES`] is left out
/// (callers pass rows padded to whole lanes).
#[inline]
pub fn lanes(s: &[f32]) -> impl Iterator<Item = f32x8> + '_ {
    s.chunks_exact(LANES)
        .map(|c| f32x8::new(c.try_into().unwrap_or([0.0; LANES])))
}

#[cfg(test)]
mod tests {
    use super::{lane, lanes, put, LANES};

    #[test]
    fn loads_stores_and_iterates_whole_lanes() {
        let s: [f32; 19] = core::array::from_fn(|i| i as f32);
        assert_eq!(
            lane(&s, 3).to_array(),
            core::array::from_fn(|i| (i + 3) as f32)
        );
        let mut d = [0.0f32; 10];
        put(&mut d, 2, lane(&s, 5));
        assert_eq!(&d[2..], &s[5..13]);
        let v: Vec<[f32; LANES]> = lanes(&s).map(|v| v.to_array()).collect();
        assert_eq!(v.len(), 2, "the remainder of 3 is left out");
        assert_eq!(v[1], core::array::from_fn(|i| (i + 8) as f32));
        // Past the end: zeros read, nothing written, no panic.
        assert_eq!(lane(&s, 12).to_array(), [0.0; LANES]);
        assert_eq!(lane(&s, usize::MAX).to_array(), [0.0; LANES]);
        let before = d;
        put(&mut d, 3, lane(&s, 0));
        assert_eq!(d, before);
    }
}
