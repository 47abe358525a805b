//! Corner response (Harris & Stephens 1988; Shi & Tomasi 1994) from the gradient
//! structure tensor under a Gaussian window, 3×3 non-maximum suppression, best-N corners
//! over the image or in a zone, and sub-pixel refinement by a quadratic fit.

pub use crate::gradient::Gradient;
use crate::strongest::insert_strongest;
use crate::zone::Rect;
use crate::{ImageError, ImageView, Zone};
use heapless::Vec;
use relais_image::lanes::{lane, put, LANES};
use wide::f32x8;

mod tile;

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
    /// Scratch (f32 elements) the response of a `width × height` image or zone needs: a
    /// ring of blurred gradient-product rows and a few single rows, so it grows with the
    /// width only (the height is accepted for symmetry with the response buffer).
    /// Saturates at `usize::MAX` for impossible sizes (no buffer is that long).
    pub fn scratch_len(width: usize, _height: usize) -> usize {
        width
            .saturating_add(2 * MAX_RADIUS)
            .saturating_mul(3 * (2 * MAX_RADIUS + 5) + 1)
    }

    /// Scratch (f32 elements) with which [`corners_in_zone`] takes its faster path for
    /// zones of `radius` (px) away from the image edges; enough for its other path too.
    /// Zero for a radius that is not a positive number or invalid settings (the zone or
    /// the settings are then refused).
    pub fn zone_scratch_len(&self, radius: f32) -> usize {
        let Ok(r) = self.radius() else {
            return 0;
        };
        if !(radius.is_finite() && radius > 0.0) {
            return 0;
        }
        // A zone of half side ρ spans at most ⌊2ρ⌋ + 2 pixels (⌊c + ρ⌋ − ⌊c − ρ⌋ + 1),
        // plus a margin pixel each side.
        let n = (libm::floorf(2.0 * radius.min(1e9)) as usize).saturating_add(4);
        let streaming = Self::scratch_len(n, n).saturating_add(n.saturating_mul(n));
        tile::tile_len(n, n, r).max(streaming)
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
///
/// One streaming pass: each row of gradient products is blurred horizontally into a ring
/// of 2r + 1 rows, and each output row is blurred vertically from the ring and turned into
/// the measure at once, so the working set stays in cache.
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
    let pw = gx1 - gx0;
    let ring_rows = 2 * r + 1;
    let needed = 3 * pw * (ring_rows + 4) + pw + 2;
    if scratch.len() < needed {
        return Err(ImageError::BufferTooSmall {
            needed,
            got: scratch.len(),
        });
    }
    let (ring, rest) = scratch.split_at_mut(3 * pw * ring_rows);
    let (raw, rest) = rest.split_at_mut(3 * pw);
    let (acc, rest) = rest.split_at_mut(3 * pw);
    let (rows, line) = rest.split_at_mut(6 * pw);
    let mut sobel = SobelRows::new(rows, &mut line[..pw + 2], gx0, gx1, config.gradient);
    let kernel = gaussian_kernel(config.sigma, r);
    let kernel = &kernel[..ring_rows];
    let slot = |y: usize| (y - gy0) % ring_rows;
    let n = rect.x1 - rect.x0;
    let ox = rect.x0 - gx0;
    let mut next = gy0; // next product row to produce
    for y in rect.y0..rect.y1 {
        let (lo, hi) = (y.saturating_sub(r).max(gy0), (y + r + 1).min(gy1));
        while next < hi {
            let (pxx, rest) = raw.split_at_mut(pw);
            let (pyy, pxy) = rest.split_at_mut(pw);
            sobel.products(image, next, pxx, pyy, pxy);
            let s = slot(next) * 3 * pw;
            let dst = &mut ring[s..s + 3 * pw];
            if ox >= r && ox + n + r <= pw {
                // No output column within r of the image edge: the three planes as one
                // run from the first plane's outputs to the last's (the columns between
                // them are computed and never read), a third of the loops.
                blur_taps(raw, dst, kernel, r, ox, 2 * pw + ox + n);
            } else {
                for (p, plane) in raw.chunks_exact(pw).enumerate() {
                    let dst = &mut dst[p * pw..(p + 1) * pw];
                    blur_row(plane, dst, kernel, r, ox, ox + n);
                }
            }
            next += 1;
        }
        // Vertical window over the rows lo..hi, renormalised where truncated: the three
        // planes as one run (their outputs and the unread columns between them).
        let run = ox..2 * pw + ox + n;
        // Ring slots of the window rows lo..hi, by wrapping increments: a division per
        // row access cost about a seventh of the time on 31 × 31 zones.
        let mut slots = [0usize; 2 * MAX_RADIUS + 1];
        let mut sl = slot(lo);
        for v in slots.iter_mut().take(hi - lo) {
            *v = sl;
            sl += 1;
            if sl == ring_rows {
                sl = 0;
            }
        }
        let rows = |yy: usize| {
            let s = slots[yy - lo] * 3 * pw;
            &ring[s + run.start..s + run.end]
        };
        let o = (y - rect.y0) * out_stride;
        if hi - lo == ring_rows && n >= LANES {
            let job = VerticalJob {
                y,
                kernel,
                pw,
                n,
                measure: config.measure,
            };
            let dst = &mut out[o..o + n];
            let done = match r {
                1 => vertical_measure::<1>(&rows, &job, dst),
                2 => vertical_measure::<2>(&rows, &job, dst),
                3 => vertical_measure::<3>(&rows, &job, dst),
                4 => vertical_measure::<4>(&rows, &job, dst),
                _ => false,
            };
            if done {
                continue;
            }
        }
        let mut total = 1.0;
        {
            let acc = &mut acc[run.clone()];
            if hi - lo == ring_rows {
                // Full window: the centre row, then the rows in symmetric pairs.
                for (a, v) in acc.iter_mut().zip(rows(y)) {
                    *a = kernel[r] * v;
                }
                for t in 1..=r {
                    let kk = kernel[r + t];
                    for ((a, u), d) in acc.iter_mut().zip(rows(y - t)).zip(rows(y + t)) {
                        *a += kk * (u + d);
                    }
                }
            } else {
                acc.fill(0.0);
                total = 0.0;
                for yy in lo..hi {
                    let k = kernel[yy + r - y];
                    total += k;
                    for (a, v) in acc.iter_mut().zip(rows(yy)) {
                        *a += k * v;
                    }
                }
            }
        }
        let (sxx, syy, sxy) = (
            &acc[ox..ox + n],
            &acc[pw + ox..pw + ox + n],
            &acc[2 * pw + ox..2 * pw + ox + n],
        );
        // The measure is scale-covariant: renormalise it once instead of the three sums.
        let inv = 1.0 / total;
        let row = &mut out[o..o + n];
        match config.measure {
            CornerMeasure::Harris { k } => {
                let s = inv * inv;
                for (((o, a), b), c) in row.iter_mut().zip(sxx).zip(syy).zip(sxy) {
                    let tr = a + b;
                    *o = s * (a * b - c * c - k * tr * tr);
                }
            }
            CornerMeasure::ShiTomasi => {
                for x in 0..n {
                    let half_tr = 0.5 * (sxx[x] + syy[x]);
                    let d = 0.5 * (sxx[x] - syy[x]);
                    row[x] = inv * (half_tr - libm::sqrtf(d * d + sxy[x] * sxy[x]));
                }
            }
        }
    }
    Ok(())
}

/// What [`vertical_measure`] computes: output row `y`, the Gaussian `kernel` (2r + 1
/// taps), the planes' width `pw`, the `n` outputs per plane and the corner measure.
#[derive(Clone, Copy)]
struct VerticalJob<'k> {
    y: usize,
    kernel: &'k [f32],
    pw: usize,
    n: usize,
    measure: CornerMeasure,
}

/// The vertical window of radius `R` (all 2R + 1 rows present) over the three blurred
/// product planes at row `y`, and the measure, into `out` (the `n` outputs): eight
/// columns at a time, each plane's taps in registers, nothing stored in between. The
/// same operations in the same order as the scalar path, so the same values. `rows(yy)`
/// is the planes' run of ring row `yy`: plane p's outputs at p·pw..p·pw + n. Returns
/// false (nothing written) for a run shorter than that or fewer than eight outputs.
fn vertical_measure<'r, const R: usize>(
    rows: &impl Fn(usize) -> &'r [f32],
    job: &VerticalJob<'_>,
    out: &mut [f32],
) -> bool {
    let VerticalJob {
        y,
        kernel,
        pw,
        n,
        measure,
    } = *job;
    let Some(last) = n.checked_sub(LANES) else {
        return false;
    };
    let mut k = [0.0f32; 5];
    k[..=R].copy_from_slice(&kernel[R..=2 * R]);
    let kv = k.map(f32x8::splat);
    // Per window row (y − R..=y + R) and plane, the plane's n outputs.
    let mut planes: [[&[f32]; 3]; 9] = [[&[]; 3]; 9];
    for (i, dst) in planes.iter_mut().enumerate().take(2 * R + 1) {
        let run = rows(y + i - R);
        for (p, d) in dst.iter_mut().enumerate() {
            match run.get(p * pw..p * pw + n) {
                Some(s) => *d = s,
                None => return false,
            }
        }
    }
    let mut x = 0;
    loop {
        let sum = |p: usize| {
            let mut v = kv[0] * lane(planes[R][p], x);
            for t in 1..=R {
                v += kv[t] * (lane(planes[R - t][p], x) + lane(planes[R + t][p], x));
            }
            v
        };
        let (a, b, c) = (sum(0), sum(1), sum(2));
        let v = match measure {
            CornerMeasure::Harris { k } => {
                let tr = a + b;
                a * b - c * c - f32x8::splat(k) * tr * tr
            }
            CornerMeasure::ShiTomasi => {
                let half = f32x8::splat(0.5);
                let (half_tr, d) = (half * (a + b), half * (a - b));
                half_tr - (d * d + c * c).sqrt()
            }
        };
        put(out, x, v);
        if x == last {
            return true;
        }
        x = (x + LANES).min(last);
    }
}

/// The normalised Gaussian of standard deviation `sigma` on −r..=r.
fn gaussian_kernel(sigma: f32, r: usize) -> [f32; 2 * MAX_RADIUS + 1] {
    let mut kernel = [0.0f32; 2 * MAX_RADIUS + 1];
    let s2 = 2.0 * sigma * sigma;
    for (i, k) in kernel.iter_mut().enumerate().take(2 * r + 1) {
        let d = i as f32 - r as f32;
        *k = libm::expf(-d * d / s2);
    }
    let total: f32 = kernel.iter().sum();
    for k in kernel.iter_mut() {
        *k /= total;
    }
    kernel
}

/// The separable halves of the 3×3 derivative filter for the columns gx0..gx1 of up to
/// three image rows (border pixels replicate the edge): per row, the central difference
/// d = I(x+1) − I(x−1) and the smoothing s = a I(x−1) + b I(x) + a I(x+1), so that
/// Ix = a d(y−1) + b d(y) + a d(y+1) and Iy = s(y+1) − s(y−1). Each image row is
/// converted once, not three times.
struct SobelRows<'a> {
    rows: &'a mut [f32],
    /// One image row's pixels as f32 (pw + 2 wide).
    line: &'a mut [f32],
    held: [usize; 3],
    gx0: usize,
    gx1: usize,
    a: f32,
    b: f32,
}

impl<'a> SobelRows<'a> {
    fn new(
        rows: &'a mut [f32],
        line: &'a mut [f32],
        gx0: usize,
        gx1: usize,
        gradient: Gradient,
    ) -> Self {
        let (a, b) = gradient.weights();
        SobelRows {
            rows,
            line,
            held: [usize::MAX; 3],
            gx0,
            gx1,
            a,
            b,
        }
    }

    /// The (d, s) slices of image row `y`, computed if not held.
    fn row(&mut self, image: &ImageView<'_, u8>, y: usize) -> usize {
        let slot = y % 3;
        if self.held[slot] != y {
            self.held[slot] = y;
            let pw = self.gx1 - self.gx0;
            let (d, s) = self.rows[slot * 2 * pw..(slot + 1) * 2 * pw].split_at_mut(pw);
            let w = image.width();
            let (a, b) = (self.a, self.b);
            if let Some(px) = image.row(y) {
                let f = |v: u8| f32::from(v);
                // Interior columns as whole-slice operations (vectorised).
                let lo = self.gx0.max(1);
                let hi = self.gx1.min(w.saturating_sub(1));
                if hi > lo {
                    let n = hi - lo;
                    // Each pixel converted once, then the taps read the f32 line.
                    let line = &mut self.line[..n + 2];
                    for (v, p) in line.iter_mut().zip(&px[lo - 1..hi + 1]) {
                        *v = f(*p);
                    }
                    let (l, c, q) = (&line[..n], &line[1..n + 1], &line[2..n + 2]);
                    let off = lo - self.gx0;
                    let (dd, ss) = (&mut d[off..off + n], &mut s[off..off + n]);
                    for i in 0..n {
                        dd[i] = q[i] - l[i];
                        ss[i] = a * (l[i] + q[i]) + b * c[i];
                    }
                }
                for x in (self.gx0..lo).chain(hi.max(lo)..self.gx1) {
                    let l = f(px[x.saturating_sub(1)]);
                    let q = f(px[(x + 1).min(w - 1)]);
                    d[x - self.gx0] = q - l;
                    s[x - self.gx0] = a * (l + q) + b * f(px[x]);
                }
            }
        }
        slot
    }

    /// Gradient products Ix², Iy², IxIy of image row `y` for the columns gx0..gx1.
    fn products(
        &mut self,
        image: &ImageView<'_, u8>,
        y: usize,
        oxx: &mut [f32],
        oyy: &mut [f32],
        oxy: &mut [f32],
    ) {
        let last = image.height().saturating_sub(1);
        let up = self.row(image, y.saturating_sub(1));
        let mid = self.row(image, y);
        let down = self.row(image, (y + 1).min(last));
        let pw = self.gx1 - self.gx0;
        let (a, b) = (self.a, self.b);
        let part = |slot: usize, k: usize| &self.rows[(2 * slot + k) * pw..(2 * slot + k + 1) * pw];
        let (d0, d1, d2) = (part(up, 0), part(mid, 0), part(down, 0));
        let (s0, s2) = (part(up, 1), part(down, 1));
        if pw < LANES {
            for i in 0..pw {
                let gx = a * (d0[i] + d2[i]) + b * d1[i];
                let gy = s2[i] - s0[i];
                oxx[i] = gx * gx;
                oyy[i] = gy * gy;
                oxy[i] = gx * gy;
            }
            return;
        }
        let (av, bv) = (f32x8::splat(a), f32x8::splat(b));
        for i in chunk_starts(pw) {
            let gx = av * (lane(d0, i) + lane(d2, i)) + bv * lane(d1, i);
            let gy = lane(s2, i) - lane(s0, i);
            put(oxx, i, gx * gx);
            put(oyy, i, gy * gy);
            put(oxy, i, gx * gy);
        }
    }
}

/// Horizontal convolution of one row with the symmetric normalised kernel, for the
/// columns `from..to` only; within r of the row's ends the truncated kernel is
/// renormalised.
fn blur_row(row: &[f32], out: &mut [f32], kernel: &[f32], r: usize, from: usize, to: usize) {
    let w = row.len();
    let lo = from.max(r);
    let hi = to.min(w.saturating_sub(r));
    if hi > lo {
        blur_taps(row, out, kernel, r, lo, hi);
    }
    for x in (from..lo.min(to)).chain(hi.max(lo).max(from)..to) {
        let a = x.saturating_sub(r);
        let b = (x + r + 1).min(w);
        let (mut s, mut n) = (0.0, 0.0);
        for (j, v) in row[a..b].iter().enumerate() {
            let k = kernel[a + j + r - x];
            s += k * v;
            n += k;
        }
        out[x] = s / n;
    }
}

/// The symmetric kernel's taps over `row[lo..hi]` into `out[lo..hi]`, all taps inside
/// (lo ≥ r, hi + r ≤ row.len()). Per output, the same operations in the same order as
/// the sum c·v(x) + Σₜ kₜ (v(x − t) + v(x + t)), t = 1..r.
fn blur_taps(row: &[f32], out: &mut [f32], kernel: &[f32], r: usize, lo: usize, hi: usize) {
    match r {
        1 => blur_taps_fixed::<1>(row, out, kernel, lo, hi),
        2 => blur_taps_fixed::<2>(row, out, kernel, lo, hi),
        3 => blur_taps_fixed::<3>(row, out, kernel, lo, hi),
        4 => blur_taps_fixed::<4>(row, out, kernel, lo, hi),
        _ => {
            // Wide windows: tap pair by tap pair over the whole run.
            let n = hi - lo;
            let dst = &mut out[lo..hi];
            let kc = kernel[r];
            for (d, v) in dst.iter_mut().zip(&row[lo..hi]) {
                *d = kc * v;
            }
            for t in 1..=r {
                let kk = kernel[r + t];
                let (left, right) = (&row[lo - t..lo - t + n], &row[lo + t..lo + t + n]);
                for ((d, l), q) in dst.iter_mut().zip(left).zip(right) {
                    *d += kk * (l + q);
                }
            }
        }
    }
}

/// [`blur_taps`] for radius `R`: eight outputs at a time with every tap in registers; a
/// run not a multiple of eight ends with a chunk overlapping the one before, shorter
/// runs go one by one.
fn blur_taps_fixed<const R: usize>(
    row: &[f32],
    out: &mut [f32],
    kernel: &[f32],
    lo: usize,
    hi: usize,
) {
    let mut k = [0.0f32; 5];
    k[..=R].copy_from_slice(&kernel[R..=2 * R]);
    if hi < lo + LANES {
        for x in lo..hi {
            let mut v = k[0] * row[x];
            for t in 1..=R {
                v += k[t] * (row[x - t] + row[x + t]);
            }
            out[x] = v;
        }
        return;
    }
    let kv = k.map(f32x8::splat);
    let last = hi - LANES;
    let mut x = lo;
    loop {
        // One bounds check per chunk: the taps are constant offsets into `win`.
        let Some(win) = row.get(x - R..x + R + LANES) else {
            return;
        };
        let mut v = kv[0] * lane(win, R);
        for t in 1..=R {
            v += kv[t] * (lane(win, R - t) + lane(win, R + t));
        }
        put(out, x, v);
        if x == last {
            return;
        }
        x = (x + LANES).min(last);
    }
}

/// Starts of the 8-lane chunks covering 0..n, n ≥ 8: the multiples of 8 below n − 8,
/// then n − 8, which overlaps the chunk before when n is not a multiple of 8 (the
/// element-wise kernels recompute those elements to the same values).
fn chunk_starts(n: usize) -> impl Iterator<Item = usize> {
    let last = n.saturating_sub(LANES);
    (0..last).step_by(LANES).chain(core::iter::once(last))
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
    let mut best: Vec<Corner, N> = Vec::new();
    let (first, last) = (rect.x0.max(1), rect.x1.min(w.saturating_sub(1)));
    for y in rect.y0.max(1)..rect.y1.min(h.saturating_sub(1)) {
        let (Some(up), Some(row), Some(down)) =
            (response.row(y - 1), response.row(y), response.row(y + 1))
        else {
            continue;
        };
        let mut x0 = first;
        while x0 < last {
            // A run of columns at a time: the candidates (above the bar — the threshold,
            // or the N-th best once N are kept — and strict 3×3 maxima) as a bit mask,
            // eight columns per vector comparison, then the few candidates by their bits.
            let x1 = (x0 + MASK_RUN).min(last);
            let bar = match best.last() {
                Some(c) if best.is_full() => c.response.max(min_response),
                _ => min_response,
            };
            let m = x1 - x0;
            let (u, c, d) = (
                &up[x0 - 1..x1 + 1],
                &row[x0 - 1..x1 + 1],
                &down[x0 - 1..x1 + 1],
            );
            let mut bits = 0u64;
            if m >= LANES {
                // Eight columns at a time (the last chunk overlaps the one before).
                let bar = f32x8::splat(bar);
                for i in chunk_starts(m) {
                    let v = lane(c, i + 1);
                    let gt = v.simd_gt(bar)
                        & v.simd_gt(lane(c, i))
                        & v.simd_gt(lane(c, i + 2))
                        & v.simd_gt(lane(u, i))
                        & v.simd_gt(lane(u, i + 1))
                        & v.simd_gt(lane(u, i + 2))
                        & v.simd_gt(lane(d, i))
                        & v.simd_gt(lane(d, i + 1))
                        & v.simd_gt(lane(d, i + 2));
                    bits |= u64::from(gt.to_bitmask()) << i;
                }
            } else {
                for i in 0..m {
                    let v = c[i + 1];
                    let max = (v > bar)
                        & (v > c[i])
                        & (v > c[i + 2])
                        & (v > u[i])
                        & (v > u[i + 1])
                        & (v > u[i + 2])
                        & (v > d[i])
                        & (v > d[i + 1])
                        & (v > d[i + 2]);
                    bits |= u64::from(max) << i;
                }
            }
            let base = x0;
            let candidates = core::iter::successors((bits != 0).then_some(bits), |b| {
                let rest = b & (b - 1);
                (rest != 0).then_some(rest)
            })
            .map(move |b| base + b.trailing_zeros() as usize);
            x0 = x1;
            for x in candidates {
                let v = row[x];
                // The bar may have risen since the mask: only a stronger response enters.
                if best.is_full() && best.last().is_some_and(|c| !(c.response < v)) {
                    continue;
                }
                let at =
                    |dx: isize, dy: isize| response.get_clamped(x as isize + dx, y as isize + dy);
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
    }
    Ok(best)
}

/// Columns per candidate mask of [`best_corners`].
const MASK_RUN: usize = 64;

/// The `N` strongest corners in `zone`, computing the response only there (the
/// semi-automatic initialisation of SPEC §3 looks around each projected model point).
/// `scratch` needs [`HarrisConfig::scratch_len`] of the zone's size plus
/// (2r+2)² for the response; with [`HarrisConfig::zone_scratch_len`] of its radius, a
/// zone away from the image edges takes a faster path to the same corners.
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
    let r = config.radius()?;
    // One pixel of margin so the zone's border pixels have their 3×3 neighbourhood.
    let rect = zone.rect(w, h, 1)?;
    let (rw, rh) = (rect.x1 - rect.x0, rect.y1 - rect.y0);
    let view = match tile::response_tile(image, rect, config, r, scratch) {
        Some((offset, stride)) => {
            ImageView::new(scratch.get(offset..).unwrap_or(&[]), rw, rh, stride)?
        }
        None => {
            let needed = rw * rh;
            if scratch.len() < needed {
                return Err(ImageError::BufferTooSmall {
                    needed,
                    got: scratch.len(),
                });
            }
            let (out, work) = scratch.split_at_mut(needed);
            response_rect(image, rect, config, work, out, rw)?;
            ImageView::new(&*out, rw, rh, rw)?
        }
    };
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
