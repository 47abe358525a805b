//! Dominant orientation (Bay et al. §4.1): Haar responses of side 4s at the points within
//! 6s of the keypoint (step s), Gaussian-weighted (σ = 2s), summed in a sliding window of
//! π/3; the longest sum gives the orientation.

use super::hessian::haar;
use crate::IntegralImage;
use core::f32::consts::PI;

/// Points (i, j) with i² + j² < 36: 109 of them.
const SAMPLES: usize = 109;
/// Window start angles are tried every 0.1 rad.
const SEARCH_STEP: f32 = 0.1;

/// The dominant orientation (radians, in (−π, π]) of a keypoint at (x, y) and scale s.
pub fn orientation(ii: &IntegralImage<'_>, x: f32, y: f32, scale: f32) -> f32 {
    let mut dx = [0.0f32; SAMPLES];
    let mut dy = [0.0f32; SAMPLES];
    let mut angle = [0.0f32; SAMPLES];
    let size = (2.0 * libm::roundf(2.0 * scale)).max(2.0) as isize;
    let mut n = 0;
    for j in -5i32..=5 {
        for i in -5i32..=5 {
            if i * i + j * j >= 36 || n >= SAMPLES {
                continue;
            }
            let px = libm::roundf(x + i as f32 * scale) as isize;
            let py = libm::roundf(y + j as f32 * scale) as isize;
            let w = libm::expf(-((i * i + j * j) as f32) / 8.0);
            let (hx, hy) = haar(ii, px, py, size);
            dx[n] = w * hx;
            dy[n] = w * hy;
            angle[n] = libm::atan2f(dy[n], dx[n]);
            n += 1;
        }
    }
    let (mut best, mut best_angle) = (0.0f32, 0.0f32);
    let mut start = -PI;
    while start < PI {
        let (mut sx, mut sy) = (0.0, 0.0);
        for k in 0..n {
            // Angle difference into [0, 2π).
            let mut d = angle[k] - start;
            if d < 0.0 {
                d += 2.0 * PI;
            }
            if d < PI / 3.0 {
                sx += dx[k];
                sy += dy[k];
            }
        }
        let length = sx * sx + sy * sy;
        if length > best {
            best = length;
            best_angle = libm::atan2f(sy, sx);
        }
        start += SEARCH_STEP;
    }
    best_angle
}
