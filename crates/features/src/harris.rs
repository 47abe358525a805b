//! Corner response (Harris & Stephens 1988; Shi & Tomasi 1994) from the gradient
//! structure tensor under a Gaussian window, 3×3 non-maximum suppression, best-N corners
//! over the image or in a zone, and sub-pixel refinement by a quadratic fit.

pub use crate::gradient::Gradient;
use crate::strongest::insert_strongest;
use crate::zone::Rect;
use crate::{ImageError, ImageView, Zone};
use heapless::Vec;

/// Which corner measure of the structure tensor M = [[Σ Ix², Σ IxIy], [Σ IxIy, Σ Iy²]].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CornerMeasure {
    /// det M − k (tr M)² (Harris & Stephens; k = 0.04 is usual).
    Harris {
        /// The sensitivity k.
        k: f32,
    },
    /// The smaller eigenvalue of M (Shi & Tomasi, "good features to track").
    ShiTomasi,
}

/// Corner detector settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HarrisConfig {
    /// The measure (default Harris, k = 0.04).
    pub measure: CornerMeasure,
    /// The derivative filter (default Sobel).
    pub gradient: Gradient,
    /// Standard deviation of the Gaussian window, pixels (default 1.0; the window is
    /// truncated at 2.5 σ).
    pub sigma: f32,
}

impl Default for HarrisConfig {
    fn default() -> Self {
        HarrisConfig {
            measure: CornerMeasure::Harris { k: 0.04 },
            gradient: Gradient::Sobel,
            sigma: 1.0,
        }
    }
}

/// Largest Gaussian window radius supported (σ up to 6.4 px).
const MAX_RADIUS: usize = 16;

impl HarrisConfig {
    /// Scratch (f32 elements) needed for a `width × height` image or zone.
    /// Saturates at `usize::MAX` for impossible sizes (no buffer is that long).
    pub fn scratch_len(width: usize, height: usize) -> usize {
        let m = 2 * (MAX_RADIUS + 1);
        width
            .saturating_add(m)
            .saturating_mul(height.saturating_add(m))
            .saturating_mul(4)
    }

    fn radius(&self) -> Result<usize, ImageError> {
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(ImageError::InvalidParameter);
        }
        if let CornerMeasure::Harris { k } = self.measure {
            if !k.is_finite() {
                return Err(ImageError::InvalidParameter);
            }
        }
        let r = libm::ceilf(2.5 * self.sigma) as usize;
        if r > MAX_RADIUS {
            return Err(ImageError::InvalidParameter);
        }
        Ok(r.max(1))
    }
}

/// A detected corner, pixels (sub-pixel), and its response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// x, pixels.
    pub x: f32,
    /// y, pixels.
    pub y: f32,
    /// Corner response (the measure's value at the integer maximum).
    pub response: f32,
}

/// Writes the corner response of every pixel of `rect` into `out` (row stride `out_stride`,
/// origin at the rect's top-left), using `scratch`.
fn response_rect(
    image: &ImageView<'_, u8>,
    rect: Rect,
    config: &HarrisConfig,
    scratch: &mut [f32],
    out: &mut [f32],
    out_stride: usize,
) -> Result<(), ImageError> {
    let r = config.radius()?;
    let (w, h) = (image.width(), image.height());
    // Products are needed on the rect grown by the window radius.
    let gx0 = rect.x0.saturating_sub(r);
    let gy0 = rect.y0.saturating_sub(r);
    let gx1 = (rect.x1 + r).min(w);
    let gy1 = (rect.y1 + r).min(h);
    let (pw, ph) = (gx1 - gx0, gy1 - gy0);
    let plane = pw * ph;
    if scratch.len() < 4 * plane {
        return Err(ImageError::BufferTooSmall {
            needed: 4 * plane,
            got: scratch.len(),
        });
    }
    let (xx, rest) = scratch.split_at_mut(plane);
    let (yy, rest) = rest.split_at_mut(plane);
    let (xy, rest) = rest.split_at_mut(plane);
    let tmp = &mut rest[..plane];
    let (a, b) = match config.gradient {
        Gradient::Sobel => (1.0 / 8.0, 2.0 / 8.0),
        Gradient::Scharr => (3.0 / 32.0, 10.0 / 32.0),
    };
    for y in gy0..gy1 {
        let base = (y - gy0) * pw;
        let (oxx, oyy, oxy) = (
            &mut xx[base..base + pw],
            &mut yy[base..base + pw],
            &mut xy[base..base + pw],
        );
        let interior_y = y > 0 && y + 1 < h;
        let rows = if interior_y {
            image.row(y - 1).zip(image.row(y)).zip(image.row(y + 1))
        } else {
            None
        };
        // Interior pixels from the three rows as whole-slice operations (vectorised);
        // the border columns and rows replicate the edge.
        let lo = gx0.max(1);
        let hi = gx1.min(w.saturating_sub(1));
        let mut done = (0, 0);
        if let (Some(((r0, r1), r2)), true) = (rows, hi > lo) {
            let n = hi - lo;
            let (l0, c0, q0) = (
                &r0[lo - 1..lo - 1 + n],
                &r0[lo..lo + n],
                &r0[lo + 1..lo + 1 + n],
            );
            let (l1, q1) = (&r1[lo - 1..lo - 1 + n], &r1[lo + 1..lo + 1 + n]);
            let (l2, c2, q2) = (
                &r2[lo - 1..lo - 1 + n],
                &r2[lo..lo + n],
                &r2[lo + 1..lo + 1 + n],
            );
            let off = lo - gx0;
            let (dxx, dyy, dxy) = (
                &mut oxx[off..off + n],
                &mut oyy[off..off + n],
                &mut oxy[off..off + n],
            );
            for i in 0..n {
                let f = |v: u8| f32::from(v);
                let gx = a * (f(q0[i]) - f(l0[i]))
                    + b * (f(q1[i]) - f(l1[i]))
                    + a * (f(q2[i]) - f(l2[i]));
                let gy = a * (f(l2[i]) - f(l0[i]))
                    + b * (f(c2[i]) - f(c0[i]))
                    + a * (f(q2[i]) - f(q0[i]));
                dxx[i] = gx * gx;
                dyy[i] = gy * gy;
                dxy[i] = gx * gy;
            }
            done = (lo, hi);
        }
        for x in gx0..gx1 {
            if x >= done.0 && x < done.1 {
                continue;
            }
            let (ix, iy) = config.gradient.at(image, x, y);
            let i = x - gx0;
            oxx[i] = ix * ix;
            oyy[i] = iy * iy;
            oxy[i] = ix * iy;
        }
    }
    // Separable Gaussian window (border: renormalised truncated kernel).
    let mut kernel = [0.0f32; 2 * MAX_RADIUS + 1];
    let s2 = 2.0 * config.sigma * config.sigma;
    for (i, k) in kernel.iter_mut().enumerate().take(2 * r + 1) {
        let d = i as f32 - r as f32;
        *k = libm::expf(-d * d / s2);
    }
    let total: f32 = kernel.iter().sum();
    for k in kernel.iter_mut() {
        *k /= total;
    }
    let kernel = &kernel[..2 * r + 1];
    for planes in [&mut *xx, &mut *yy, &mut *xy] {
        blur(planes, tmp, pw, ph, kernel, r);
    }
    let n = rect.x1 - rect.x0;
    for y in rect.y0..rect.y1 {
        // Row slices of equal length: the loop below vectorises.
        let i = (y - gy0) * pw + (rect.x0 - gx0);
        let (rxx, ryy, rxy) = (&xx[i..i + n], &yy[i..i + n], &xy[i..i + n]);
        let o = (y - rect.y0) * out_stride;
        let row = &mut out[o..o + n];
        match config.measure {
            CornerMeasure::Harris { k } => {
                for x in 0..n {
                    let tr = rxx[x] + ryy[x];
                    row[x] = rxx[x] * ryy[x] - rxy[x] * rxy[x] - k * tr * tr;
                }
            }
            CornerMeasure::ShiTomasi => {
                for x in 0..n {
                    let half_tr = 0.5 * (rxx[x] + ryy[x]);
                    let d = 0.5 * (rxx[x] - ryy[x]);
                    row[x] = half_tr - libm::sqrtf(d * d + rxy[x] * rxy[x]);
                }
            }
        }
    }
    Ok(())
}

/// Horizontal then vertical convolution of a `w × h` plane with a normalised kernel,
/// `tmp` as the intermediate; near the borders the truncated kernel is renormalised.
fn blur(plane: &mut [f32], tmp: &mut [f32], w: usize, h: usize, kernel: &[f32], r: usize) {
    let edge = |row: &[f32], x: usize| {
        let lo = x.saturating_sub(r);
        let hi = (x + r + 1).min(w);
        let (mut s, mut n) = (0.0, 0.0);
        for (j, v) in row[lo..hi].iter().enumerate() {
            let k = kernel[lo + j + r - x];
            s += k * v;
            n += k;
        }
        s / n
    };
    for y in 0..h {
        let row = &plane[y * w..(y + 1) * w];
        let out = &mut tmp[y * w..(y + 1) * w];
        if w > 2 * r {
            // Tap by tap over the whole interior: element-wise, so it vectorises.
            let n = w - 2 * r;
            let dst = &mut out[r..r + n];
            dst.fill(0.0);
            for (k, &kk) in kernel.iter().enumerate() {
                for (d, v) in dst.iter_mut().zip(&row[k..k + n]) {
                    *d += kk * v;
                }
            }
        }
        for x in (0..r.min(w)).chain(w.saturating_sub(r).max(r.min(w))..w) {
            out[x] = edge(row, x);
        }
    }
    for y in 0..h {
        let lo = y.saturating_sub(r);
        let hi = (y + r + 1).min(h);
        let out = &mut plane[y * w..(y + 1) * w];
        out.fill(0.0);
        let mut n = 0.0;
        for yy in lo..hi {
            let k = kernel[yy + r - y];
            n += k;
            for (o, v) in out.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                *o += k * v;
            }
        }
        if (n - 1.0f32).abs() > 1e-6 {
            for o in out.iter_mut() {
                *o /= n;
            }
        }
    }
}

/// Corner response of every pixel into `response` (w × h, row stride w).
///
/// # Errors
/// [`ImageError`] for short buffers or invalid settings.
pub fn harris_response(
    image: &ImageView<'_, u8>,
    config: &HarrisConfig,
    scratch: &mut [f32],
    response: &mut [f32],
) -> Result<(), ImageError> {
    let (w, h) = (image.width(), image.height());
    if response.len() < w * h {
        return Err(ImageError::BufferTooSmall {
            needed: w * h,
            got: response.len(),
        });
    }
    response_rect(image, Rect::full(w, h), config, scratch, response, w)
}

/// The `N` strongest local maxima (3×3, strict) of a response map above `min_response`,
/// optionally only in `zone`, refined to sub-pixel by a separable quadratic fit.
///
/// # Errors
/// [`ImageError::OutsideImage`] for a zone outside the map, [`ImageError::InvalidParameter`].
pub fn best_corners<const N: usize>(
    response: &ImageView<'_, f32>,
    zone: Option<&Zone>,
    min_response: f32,
) -> Result<Vec<Corner, N>, ImageError> {
    if min_response.is_nan() {
        return Err(ImageError::InvalidParameter);
    }
    let (w, h) = (response.width(), response.height());
    let rect = match zone {
        Some(z) => z.rect(w, h, 0)?,
        None => Rect::full(w, h),
    };
    let mut best = Vec::new();
    for y in rect.y0.max(1)..rect.y1.min(h.saturating_sub(1)) {
        let (Some(up), Some(row), Some(down)) =
            (response.row(y - 1), response.row(y), response.row(y + 1))
        else {
            continue;
        };
        for x in rect.x0.max(1)..rect.x1.min(w.saturating_sub(1)) {
            let v = row[x];
            if !(v > min_response) {
                continue;
            }
            // Strict 3×3 maximum, on the three rows directly.
            let is_max = v > row[x - 1]
                && v > row[x + 1]
                && up[x - 1..=x + 1].iter().all(|n| v > *n)
                && down[x - 1..=x + 1].iter().all(|n| v > *n);
            if !is_max {
                continue;
            }
            let at = |dx: isize, dy: isize| response.get_clamped(x as isize + dx, y as isize + dy);
            let offset = |m: f32, c: f32, p: f32| {
                let d = m - 2.0 * c + p;
                if d < 0.0 {
                    (0.5 * (m - p) / d).clamp(-0.5, 0.5)
                } else {
                    0.0
                }
            };
            let ox = offset(at(-1, 0), v, at(1, 0));
            let oy = offset(at(0, -1), v, at(0, 1));
            let corner = Corner {
                x: x as f32 + ox,
                y: y as f32 + oy,
                response: v,
            };
            if zone.is_none_or(|z| z.contains(corner.x, corner.y)) {
                insert_strongest(&mut best, corner, |c| c.response);
            }
        }
    }
    Ok(best)
}

/// The `N` strongest corners in `zone`, computing the response only there (the
/// semi-automatic initialisation of SPEC §3 looks around each projected model point).
/// `scratch` needs [`HarrisConfig::scratch_len`] of the zone's size plus
/// (2r+2)² for the response.
///
/// # Errors
/// [`ImageError`] for a zone outside the image, short scratch or invalid settings.
pub fn corners_in_zone<const N: usize>(
    image: &ImageView<'_, u8>,
    zone: &Zone,
    config: &HarrisConfig,
    min_response: f32,
    scratch: &mut [f32],
) -> Result<Vec<Corner, N>, ImageError> {
    let (w, h) = (image.width(), image.height());
    // One pixel of margin so the zone's border pixels have their 3×3 neighbourhood.
    let rect = zone.rect(w, h, 1)?;
    let (rw, rh) = (rect.x1 - rect.x0, rect.y1 - rect.y0);
    let needed = rw * rh;
    if scratch.len() < needed {
        return Err(ImageError::BufferTooSmall {
            needed,
            got: scratch.len(),
        });
    }
    let (out, work) = scratch.split_at_mut(needed);
    response_rect(image, rect, config, work, out, rw)?;
    let view = ImageView::new(&*out, rw, rh, rw)?;
    let local = Zone {
        x: zone.x - rect.x0 as f32,
        y: zone.y - rect.y0 as f32,
        radius: zone.radius,
    };
    let mut corners = best_corners::<N>(&view, Some(&local), min_response)?;
    for c in corners.iter_mut() {
        c.x += rect.x0 as f32;
        c.y += rect.y0 as f32;
    }
    Ok(corners)
}
