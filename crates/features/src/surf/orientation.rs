//! Dominant orientation (Bay et al. §4.1): Haar responses of side 4s at the points within
//! 6s of the keypoint (step s), Gaussian-weighted (σ = 2s), summed in a sliding window of
//! π/3; the longest sum gives the orientation.

use super::hessian::{corner_of, haar_at, haar_inside};
use crate::IntegralImage;
use core::f32::consts::PI;

/// Samples: the points (i, j) with i² + j² < 36.
const SAMPLES: usize = 109;

/// The dominant orientation (radians, in (−π, π]) of a keypoint at (x, y) and scale s: the
/// Gaussian-weighted responses are sorted by angle and a window of π/3 starting at every
/// response's angle is summed (Bay's sliding window); the longest sum wins.
pub fn orientation(ii: &IntegralImage<'_>, x: f32, y: f32, scale: f32) -> f32 {
    let size = (2.0 * libm::roundf(2.0 * scale)).max(2.0) as isize;
    let reach = 6.0 * scale + 2.0 + size as f32 / 2.0;
    let inside = x - reach >= 0.0
        && y - reach >= 0.0
        && x + reach <= ii.width() as f32 - 1.0
        && y + reach <= ii.height() as f32 - 1.0
        && scale.is_finite();
    let (table, stride) = (ii.table(), ii.width() + 1);
    // Gaussian weights exp(−r² / 8) (σ = 2 in units of s) for r² = 0..36.
    let gauss: [f32; 36] = core::array::from_fn(|r2| libm::expf(-(r2 as f32) / 8.0));
    let mut samples = [(0.0f32, 0.0f32, 0.0f32); SAMPLES];
    let mut n = 0;
    for j in -5i32..=5 {
        for i in -5i32..=5 {
            let r2 = i * i + j * j;
            if r2 >= 36 || n >= SAMPLES {
                continue;
            }
            let px = corner_of(x + i as f32 * scale);
            let py = corner_of(y + j as f32 * scale);
            let (hx, hy) = if inside {
                haar_inside(table, stride, px as usize, py as usize, size as usize)
            } else {
                haar_at(ii, px, py, size as usize)
            };
            let w = gauss[r2 as usize];
            let (dx, dy) = (w * hx, w * hy);
            if dx == 0.0 && dy == 0.0 {
                continue;
            }
            samples[n] = (fast_atan2(dy, dx), dx, dy);
            n += 1;
        }
    }
    if n == 0 {
        return 0.0;
    }
    // Sorted by angle through integer keys (the angle's bits in total order, then the
    // sample's index): a sort of plain u64s, several times faster than comparing the
    // tuples' floats.
    let mut keys = [0u64; SAMPLES];
    for (k, (i, s)) in keys.iter_mut().zip(samples[..n].iter().enumerate()) {
        *k = (u64::from(order_key(s.0)) << 32) | i as u64;
    }
    let keys = &mut keys[..n];
    keys.sort_unstable();
    let unsorted = samples;
    let mut samples = [(0.0f32, 0.0f32, 0.0f32); SAMPLES];
    for (s, k) in samples.iter_mut().zip(keys.iter()) {
        *s = unsorted[(*k & 0xffff_ffff) as usize];
    }
    let samples = &samples[..n];
    // Two pointers over the circle: the window [θ_start, θ_start + π/3).
    let (mut sx, mut sy) = (0.0f32, 0.0f32);
    let (mut best, mut best_sum) = (-1.0f32, (0.0f32, 0.0f32));
    // Samples start..start + count (indices modulo n) are in the window; `end` is the
    // index after the last, wrapped by comparison (a division per step cost most of
    // this loop).
    let mut end = 0;
    let mut count = 0;
    for start in 0..n {
        if start > 0 {
            let (_, dx, dy) = samples[start - 1];
            sx -= dx;
            sy -= dy;
            count -= 1;
        }
        loop {
            if count >= n {
                break;
            }
            let (a, dx, dy) = samples[end];
            let mut d = a - samples[start].0;
            if d < 0.0 {
                d += 2.0 * PI;
            }
            if d >= PI / 3.0 {
                break;
            }
            sx += dx;
            sy += dy;
            end += 1;
            if end == n {
                end = 0;
            }
            count += 1;
        }
        let length = sx * sx + sy * sy;
        if length > best {
            best = length;
            best_sum = (sx, sy);
        }
    }
    libm::atan2f(best_sum.1, best_sum.0)
}

/// `v`'s bits as a u32 whose unsigned order is `f32::total_cmp`'s.
fn order_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// atan2 to about 2e-4 rad (a polynomial after reduction to [0, 1]): the window
/// search needs angles, not libm's last bit.
fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    let (a, swapped) = if ax >= ay {
        (ay / ax, false)
    } else {
        (ax / ay, true)
    };
    let s = a * a;
    let mut r = ((-0.046_496_475 * s + 0.159_314_22) * s - 0.327_622_76) * s * a + a;
    if swapped {
        r = core::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_atan2_is_within_3e4_rad() {
        let mut worst = 0.0f32;
        for k in 0..3600 {
            let a = (k as f32 / 3600.0) * 2.0 * core::f32::consts::PI - core::f32::consts::PI;
            for r in [1e-3f32, 1.0, 250.0] {
                let (y, x) = (r * libm::sinf(a), r * libm::cosf(a));
                let d = super::fast_atan2(y, x) - libm::atan2f(y, x);
                let d = libm::remainderf(d, 2.0 * core::f32::consts::PI).abs();
                worst = worst.max(d);
            }
        }
        assert!(worst < 3e-4, "{worst}");
    }
}
