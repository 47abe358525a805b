//! Dominant orientation (Bay et al. §4.1): Haar responses of side 4s at the points within
//! 6s of the keypoint (step s), Gaussian-weighted (σ = 2s), summed in a sliding window of
//! π/3; the longest sum gives the orientation.

use super::hessian::{corner_of, haar_at, haar_inside};
use crate::IntegralImage;
use core::f32::consts::PI;
use relais_image::lanes::{lane, put};
use wide::f32x8;

/// Samples: the points (i, j) with i² + j² < 36.
const SAMPLES: usize = 109;
/// [`SAMPLES`] rounded up to whole 8-lane vectors.
const SAMPLES_PADDED: usize = SAMPLES.next_multiple_of(8);

/// The Gaussian weights exp(−r² / 8) (σ = 2 in units of s) for r² = 0..36, as libm's
/// `expf` gives them (a test checks every bit): computing them cost 36 `expf` calls per
/// keypoint.
const GAUSS: [f32; 36] = [
    1.0,
    0.8824969,
    0.7788008,
    0.6872893,
    0.60653067,
    0.53526145,
    0.47236654,
    0.416862,
    0.36787945,
    0.32465246,
    0.2865048,
    0.2528396,
    0.22313017,
    0.19691168,
    0.17377394,
    0.15335497,
    0.13533528,
    0.11943297,
    0.10539922,
    0.09301449,
    0.082085,
    0.07243976,
    0.06392786,
    0.05641614,
    0.049787067,
    0.043936934,
    0.038774207,
    0.034218118,
    0.030197384,
    0.026649097,
    0.023517746,
    0.020754337,
    0.01831564,
    0.016163494,
    0.014264233,
    0.012588142,
];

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
    // The weighted responses, and their angles below.
    let (mut dxs, mut dys) = ([0.0f32; SAMPLES_PADDED], [0.0f32; SAMPLES_PADDED]);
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
            let w = GAUSS[r2 as usize];
            let (dx, dy) = (w * hx, w * hy);
            if dx == 0.0 && dy == 0.0 {
                continue;
            }
            (dxs[n], dys[n]) = (dx, dy);
            n += 1;
        }
    }
    if n == 0 {
        return 0.0;
    }
    // The angles eight at a time (the padding's (0, 0) gives 0 and is never read).
    let mut angles = [0.0f32; SAMPLES_PADDED];
    for ((a, x), y) in angles
        .chunks_exact_mut(8)
        .zip(dxs.chunks_exact(8))
        .zip(dys.chunks_exact(8))
    {
        put(a, 0, fast_atan2_x8(lane(y, 0), lane(x, 0)));
    }
    let samples: [(f32, f32, f32); SAMPLES] = core::array::from_fn(|k| (angles[k], dxs[k], dys[k]));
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

/// atan2 of eight pairs to about 2e-4 rad (a polynomial after reduction to [0, 1]; the
/// window search needs angles, not libm's last bit), branch-free. (0, 0) gives 0. A test
/// checks it bit for bit against its scalar form.
fn fast_atan2_x8(y: f32x8, x: f32x8) -> f32x8 {
    let (ax, ay) = (x.abs(), y.abs());
    let swapped = ay.simd_gt(ax);
    let (num, den) = (swapped.select(ax, ay), swapped.select(ay, ax));
    let zero = f32x8::ZERO;
    let both_zero = ax.simd_eq(zero) & ay.simd_eq(zero);
    let a = num / both_zero.select(f32x8::ONE, den);
    let s = a * a;
    let poly = ((f32x8::splat(-0.046_496_475) * s + f32x8::splat(0.159_314_22)) * s
        - f32x8::splat(0.327_622_76))
        * s
        * a
        + a;
    let r = swapped.select(f32x8::splat(core::f32::consts::FRAC_PI_2) - poly, poly);
    let r = x.simd_lt(zero).select(f32x8::splat(PI) - r, r);
    let r = y.simd_lt(zero).select(-r, r);
    both_zero.select(zero, r)
}

/// The scalar form of [`fast_atan2_x8`], its reference in the tests.
#[cfg(test)]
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

    #[test]
    fn the_vector_atan2_gives_the_scalar_values() {
        use wide::f32x8;
        let mut pairs = std::vec::Vec::new();
        for k in 0..720 {
            let a = k as f32 * 0.00873;
            for r in [1e-3f32, 1.0, 250.0] {
                pairs.push((r * libm::sinf(a), r * libm::cosf(a)));
            }
        }
        pairs.extend([
            (0.0, 0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (2.0, 0.0),
        ]);
        for c in pairs.chunks(8) {
            let mut ys = [0.0f32; 8];
            let mut xs = [0.0f32; 8];
            for (i, (y, x)) in c.iter().enumerate() {
                (ys[i], xs[i]) = (*y, *x);
            }
            let v = super::fast_atan2_x8(f32x8::new(ys), f32x8::new(xs)).to_array();
            for i in 0..c.len() {
                let want = super::fast_atan2(ys[i], xs[i]);
                assert_eq!(v[i].to_bits(), want.to_bits(), "({}, {})", ys[i], xs[i]);
            }
        }
    }

    #[test]
    fn the_gaussian_table_is_libms() {
        for (r2, g) in super::GAUSS.iter().enumerate() {
            assert_eq!(
                g.to_bits(),
                libm::expf(-(r2 as f32) / 8.0).to_bits(),
                "r² = {r2}"
            );
        }
    }
}
