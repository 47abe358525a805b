//! Dominant orientation (Bay et al. §4.1): Haar responses of side 4s at the points within
//! 6s of the keypoint (step s), Gaussian-weighted (σ = 2s), summed in a sliding window of
//! π/3; the longest sum gives the orientation.

use super::hessian::{haar, haar_inside};
use crate::IntegralImage;
use core::f32::consts::PI;

/// Angular bins of 6°: the π/3 window is exactly ten bins.
const BINS: usize = 60;
const WINDOW: usize = 10;

/// The dominant orientation (radians, in (−π, π]) of a keypoint at (x, y) and scale s:
/// the weighted responses are accumulated in 6° bins of their angle and the window of ten
/// consecutive bins (π/3) with the longest summed vector wins.
pub fn orientation(ii: &IntegralImage<'_>, x: f32, y: f32, scale: f32) -> f32 {
    let mut bx = [0.0f32; BINS];
    let mut by = [0.0f32; BINS];
    let size = (2.0 * libm::roundf(2.0 * scale)).max(2.0) as isize;
    let reach = 6.0 * scale + 1.0 + size as f32 / 2.0;
    let inside = x - reach >= 0.0
        && y - reach >= 0.0
        && x + reach <= ii.width() as f32 - 1.0
        && y + reach <= ii.height() as f32 - 1.0
        && scale.is_finite();
    let (table, stride) = (ii.table(), ii.width() + 1);
    // Gaussian weights exp(−r² / 8) (σ = 2 in units of s) for r² = 0..36.
    let gauss: [f32; 36] = core::array::from_fn(|r2| libm::expf(-(r2 as f32) / 8.0));
    for j in -5i32..=5 {
        for i in -5i32..=5 {
            let r2 = i * i + j * j;
            if r2 >= 36 {
                continue;
            }
            let px = libm::roundf(x + i as f32 * scale) as isize;
            let py = libm::roundf(y + j as f32 * scale) as isize;
            let (hx, hy) = if inside {
                haar_inside(table, stride, px as usize, py as usize, size as usize)
            } else {
                haar(ii, px, py, size)
            };
            // Gaussian weight, σ = 2s.
            let w = gauss[r2 as usize];
            let (dx, dy) = (w * hx, w * hy);
            if dx == 0.0 && dy == 0.0 {
                continue;
            }
            let a = libm::atan2f(dy, dx) + PI;
            let bin = ((a * BINS as f32 / (2.0 * PI)) as usize).min(BINS - 1);
            bx[bin] += dx;
            by[bin] += dy;
        }
    }
    let (mut sx, mut sy) = (0.0f32, 0.0f32);
    for k in 0..WINDOW {
        sx += bx[k];
        sy += by[k];
    }
    let (mut best, mut best_angle) = (sx * sx + sy * sy, libm::atan2f(sy, sx));
    for start in 1..BINS {
        let out = start - 1;
        let inn = (start + WINDOW - 1) % BINS;
        sx += bx[inn] - bx[out];
        sy += by[inn] - by[out];
        let length = sx * sx + sy * sy;
        if length > best {
            best = length;
            best_angle = libm::atan2f(sy, sx);
        }
    }
    best_angle
}
