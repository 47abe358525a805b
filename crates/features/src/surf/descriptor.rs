//! The SURF descriptor (Bay et al. §4.2): a 20s square oriented along the keypoint,
//! 4 × 4 sub-regions of 5 × 5 samples, Haar responses of side 2s rotated into the
//! keypoint's frame and Gaussian-weighted (σ = 3.3s); per sub-region Σdx, Σ|dx|, Σdy,
//! Σ|dy|; normalised to unit L1 length (invariance to contrast) and mapped to the signed
//! square roots of its components, so that the Euclidean distance of two descriptors is
//! the Hellinger distance of their magnitudes (unit L2 length as a consequence).

use super::hessian::{haar_at, haar_inside, haar_quad_inside};
use super::Keypoint;
use crate::IntegralImage;
use relais_image::lanes::{lane, put, LANES};
use wide::f32x8;

/// Length of a SURF descriptor.
pub const DESCRIPTOR_LEN: usize = 64;

/// A 64-D SURF descriptor: the signed square roots of the L1-normalised sums, so unit
/// length (all zeros on a uniform patch). Comparing square roots is Arandjelović &
/// Zisserman's RootSIFT (CVPR 2012: Euclidean distance between them is the Hellinger
/// kernel on the originals, which gives the large components less say); on
/// docs/features.md's protocol it raised the matching score on six of seven transform
/// families (blur +0.028, gamma +0.013, persp. +0.010) and lowered it under scale by 0.005
/// (docs/benchmarks.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descriptor(pub [f32; DESCRIPTOR_LEN]);

impl Descriptor {
    /// Squared Euclidean distance.
    pub fn distance2(&self, other: &Descriptor) -> f32 {
        self.0
            .iter()
            .zip(&other.0)
            .map(|(a, b)| (a - b) * (a - b))
            .sum()
    }
}

/// The Gaussian weight of the samples (σ = 3.3 s), separable: g(u) g(v), for
/// u = i − 9.5, i = 0..20 — exp(−u² / (2 · 3.3²)) as libm's `expf` gives it (a test checks
/// every bit; computing it cost 20 `expf` calls per keypoint).
const WEIGHT: [f32; 20] = [
    0.015863884,
    0.036251888,
    0.07557387,
    0.14372505,
    0.24935219,
    0.39465153,
    0.5698155,
    0.7505413,
    0.9018512,
    0.9885872,
    0.9885872,
    0.9018512,
    0.7505413,
    0.5698155,
    0.39465153,
    0.24935219,
    0.14372505,
    0.07557387,
    0.036251888,
    0.015863884,
];

/// How the descriptor's 400 Haar samples are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Sampling {
    /// Bilinear blend of the four wavelets around each sample point: the better matching
    /// score (docs/features.md), about twice the cost of [`Sampling::Nearest`].
    Bilinear,
    /// The wavelet at the nearest pixel corner: about 9 µs a keypoint.
    Nearest,
}

/// Describes `keypoint` at its position, scale and angle (set `angle` to 0 for U-SURF),
/// with [`Sampling::Bilinear`]. Also used to describe Harris corners at a chosen scale
/// (SPEC §3 initialisation). Samples outside the image read as zero.
pub fn describe(ii: &IntegralImage<'_>, keypoint: &Keypoint) -> Descriptor {
    describe_with(ii, keypoint, Sampling::Bilinear)
}

/// [`describe`] with a choice of [`Sampling`].
pub fn describe_with(
    ii: &IntegralImage<'_>,
    keypoint: &Keypoint,
    sampling: Sampling,
) -> Descriptor {
    let s = if keypoint.scale.is_finite() && keypoint.scale > 0.0 {
        keypoint.scale
    } else {
        1.2
    };
    let (sin, cos) = libm::sincosf(if keypoint.angle.is_finite() {
        keypoint.angle
    } else {
        0.0
    });
    let size = (2.0 * libm::roundf(s)).max(2.0) as isize;
    let mut d = [0.0f32; DESCRIPTOR_LEN];
    let g = &WEIGHT;
    // Whole window inside the image: unclipped lookups.
    let reach = s * 9.5 * core::f32::consts::SQRT_2 + 2.0 + size as f32 / 2.0;
    let inside = keypoint.x - reach >= 0.0
        && keypoint.y - reach >= 0.0
        && keypoint.x + reach <= ii.width() as f32 - 1.0
        && keypoint.y + reach <= ii.height() as f32 - 1.0;
    let (table, stride) = (ii.table(), ii.width() + 1);
    for j in 0..20 {
        for i in 0..20 {
            let u = i as f32 - 9.5;
            let v = j as f32 - 9.5;
            let px = keypoint.x + s * (u * cos - v * sin);
            let py = keypoint.y + s * (u * sin + v * cos);
            if !(px.is_finite() && py.is_finite()) {
                continue;
            }
            // Bilinear blend of the wavelets at the four pixel corners around the sample
            // (centre (px + ½, py + ½) in corner coordinates): no half-pixel jitter.
            let (cx, cy) = (px + 0.5, py + 0.5);
            let (x0, y0) = (libm::floorf(cx), libm::floorf(cy));
            let (fx, fy) = (cx - x0, cy - y0);
            let at = |x: f32, y: f32| {
                if inside {
                    haar_inside(table, stride, x as usize, y as usize, size as usize)
                } else {
                    haar_at(ii, x, y, size as usize)
                }
            };
            let (hx, hy) = match sampling {
                Sampling::Nearest => at(libm::roundf(cx), libm::roundf(cy)),
                Sampling::Bilinear => {
                    // The 2 × 2 block's footprint inside: one four-lane evaluation.
                    let h = (size / 2) as f32;
                    let block_inside = inside
                        || (x0 - h >= 0.0
                            && y0 - h >= 0.0
                            && x0 + 1.0 + h <= ii.width() as f32
                            && y0 + 1.0 + h <= ii.height() as f32);
                    let (hx, hy) = if block_inside {
                        haar_quad_inside(table, stride, x0 as usize, y0 as usize, size as usize)
                    } else {
                        let (a, b) = (at(x0, y0), at(x0 + 1.0, y0));
                        let (c, e) = (at(x0, y0 + 1.0), at(x0 + 1.0, y0 + 1.0));
                        ([a.0, b.0, c.0, e.0], [a.1, b.1, c.1, e.1])
                    };
                    let blend = |[p, q, r, t]: [f32; 4]| {
                        (p * (1.0 - fx) + q * fx) * (1.0 - fy) + (r * (1.0 - fx) + t * fx) * fy
                    };
                    (blend(hx), blend(hy))
                }
            };
            let w = g[i] * g[j];
            // Into the keypoint's frame.
            let rx = w * (hx * cos + hy * sin);
            let ry = w * (-hx * sin + hy * cos);
            let cell = 4 * ((j / 5) * 4 + i / 5);
            d[cell] += rx;
            d[cell + 1] += rx.abs();
            d[cell + 2] += ry;
            d[cell + 3] += ry.abs();
        }
    }
    finish(d)
}

/// The sums `d` as a descriptor: sign(v) √(|v| / Σ|v|) for each component (zeros when
/// the sums are all zero or not finite).
fn finish(d: [f32; DESCRIPTOR_LEN]) -> Descriptor {
    let l1: f32 = d.iter().map(|v| v.abs()).sum();
    if !(l1 > 0.0 && l1.is_finite()) {
        return Descriptor([0.0; DESCRIPTOR_LEN]);
    }
    // Eight components at a time. On baseline x86-64 the scalar form (libm::sqrtf per
    // component) measured the same (SURF detect + describe on astronaut 36.0–37.5 ms
    // against 35.7–37.3, four interleaved `surf_time` runs); the vector form also keeps
    // libm's legacy-SSE `sqrtss` out of AVX builds, where it stalls (relais-klt's
    // eigenvalue test).
    let l1 = f32x8::splat(l1);
    let mut out = [0.0f32; DESCRIPTOR_LEN];
    for (o, v) in out.chunks_exact_mut(LANES).zip(d.chunks_exact(LANES)) {
        let v = lane(v, 0);
        let root = (v.abs() / l1).sqrt();
        put(o, 0, v.simd_lt(f32x8::ZERO).bitselect(-root, root));
    }
    Descriptor(out)
}

#[cfg(test)]
mod tests {
    use super::{finish, DESCRIPTOR_LEN};

    #[test]
    fn the_descriptor_is_the_signed_root_of_the_l1_normalised_sums() {
        let mut d = [0.0f32; DESCRIPTOR_LEN];
        d[0] = 9.0;
        d[1] = -4.0;
        d[5] = 3.0;
        let out = finish(d).0;
        // Σ|v| = 16: √(9/16), −√(4/16), √(3/16), zeros elsewhere; unit L2 length.
        assert!((out[0] - 0.75).abs() < 1e-6 && (out[1] + 0.5).abs() < 1e-6);
        assert!((out[5] - 0.75f32.sqrt() / 2.0).abs() < 1e-6);
        assert!(out
            .iter()
            .enumerate()
            .all(|(i, &v)| [0, 1, 5].contains(&i) || v == 0.0));
        assert!((out.iter().map(|v| v * v).sum::<f32>() - 1.0).abs() < 1e-6);
        // The same sums scaled (a contrast change): the same descriptor.
        assert_eq!(
            finish(d.map(|v| 3.5 * v)).0.map(|v| (v * 1e5).round()),
            out.map(|v| (v * 1e5).round())
        );
        // Zero or non-finite sums: zeros.
        assert_eq!(finish([0.0; DESCRIPTOR_LEN]).0, [0.0; DESCRIPTOR_LEN]);
        d[7] = f32::NAN;
        assert_eq!(finish(d).0, [0.0; DESCRIPTOR_LEN]);
        d[7] = f32::INFINITY;
        assert_eq!(finish(d).0, [0.0; DESCRIPTOR_LEN]);
    }

    #[test]
    fn the_weight_table_is_libms() {
        let inv_2sigma2 = 1.0f32 / (2.0 * 3.3 * 3.3);
        for (i, g) in super::WEIGHT.iter().enumerate() {
            let u = i as f32 - 9.5;
            assert_eq!(
                g.to_bits(),
                libm::expf(-u * u * inv_2sigma2).to_bits(),
                "i = {i}"
            );
        }
    }
}
