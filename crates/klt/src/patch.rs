//! Bilinear sampling of square windows from a pyramid level, and the template's
//! derivatives.

use relais_features::ImageView;

/// Value at a real position with the edge replicated outside the image.
pub(crate) fn bilinear_clamped(img: &ImageView<'_, f32>, x: f32, y: f32) -> f32 {
    let (w, h) = (img.width() as f32, img.height() as f32);
    let x = x.clamp(0.0, w - 1.0);
    let y = y.clamp(0.0, h - 1.0);
    let (ix, iy) = (libm::floorf(x), libm::floorf(y));
    let (fx, fy) = (x - ix, y - iy);
    let (ix, iy) = (ix as isize, iy as isize);
    let p = |dx: isize, dy: isize| img.get_clamped(ix + dx, iy + dy);
    let top = p(0, 0) + fx * (p(1, 0) - p(0, 0));
    let bottom = p(0, 1) + fx * (p(1, 1) - p(0, 1));
    top + fy * (bottom - top)
}

/// Samples the `n × n` grid (x0 + i, y0 + j) into `out` (row stride n). All samples share
/// one set of bilinear weights, so inside the image each row is a 2-tap filter of two
/// image rows (vectorised); near or beyond the border the edge is replicated.
pub(crate) fn sample_grid(img: &ImageView<'_, f32>, x0: f32, y0: f32, n: usize, out: &mut [f32]) {
    let (fx0, fy0) = (libm::floorf(x0), libm::floorf(y0));
    let (fx, fy) = (x0 - fx0, y0 - fy0);
    let inside = fx0 >= 0.0
        && fy0 >= 0.0
        && fx0 + (n as f32) < img.width() as f32
        && fy0 + (n as f32) < img.height() as f32;
    let (w00, w01) = ((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy));
    let (w10, w11) = ((1.0 - fx) * fy, fx * fy);
    if !inside {
        // Edge replicated: gather through clamped column and row indices (the same
        // values as clamping the sample position).
        let (w, h) = (img.width() as isize, img.height() as isize);
        let (ix, iy) = (fx0 as isize, fy0 as isize);
        let mut cols = [0usize; crate::track::MAX_WINDOW + 3];
        for (i, c) in cols.iter_mut().enumerate().take(n + 1) {
            *c = ix.saturating_add(i as isize).clamp(0, w - 1) as usize;
        }
        for j in 0..n {
            let ry = |d: isize| iy.saturating_add(j as isize + d).clamp(0, h - 1) as usize;
            let (Some(r0), Some(r1)) = (img.row(ry(0)), img.row(ry(1))) else {
                continue;
            };
            let dst = &mut out[j * n..(j + 1) * n];
            for (i, o) in dst.iter_mut().enumerate() {
                let (c0, c1) = (cols[i], cols[i + 1]);
                *o = w00 * r0[c0] + w01 * r0[c1] + w10 * r1[c0] + w11 * r1[c1];
            }
        }
        return;
    }
    let (ix, iy) = (fx0 as usize, fy0 as usize);
    for j in 0..n {
        let (Some(r0), Some(r1)) = (img.row(iy + j), img.row(iy + j + 1)) else {
            continue;
        };
        let (a0, a1) = (&r0[ix..ix + n], &r0[ix + 1..ix + n + 1]);
        let (b0, b1) = (&r1[ix..ix + n], &r1[ix + 1..ix + n + 1]);
        let dst = &mut out[j * n..(j + 1) * n];
        for ((((o, p), q), r), s) in dst.iter_mut().zip(a0).zip(a1).zip(b0).zip(b1) {
            *o = w00 * p + w01 * q + w10 * r + w11 * s;
        }
    }
}

/// Scharr derivatives (normalised: a unit ramp gives 1 per pixel) of the inner
/// `n × n` pixels of the `(n + 2) × (n + 2)` patch `t`, into `gx`, `gy` (stride n).
pub(crate) fn scharr(t: &[f32], n: usize, gx: &mut [f32], gy: &mut [f32]) {
    let s = n + 2;
    const A: f32 = 3.0 / 32.0;
    const B: f32 = 10.0 / 32.0;
    for j in 0..n {
        let (r0, r1, r2) = (
            &t[j * s..(j + 1) * s],
            &t[(j + 1) * s..(j + 2) * s],
            &t[(j + 2) * s..(j + 3) * s],
        );
        let (ox, oy) = (&mut gx[j * n..(j + 1) * n], &mut gy[j * n..(j + 1) * n]);
        // Horizontal difference and vertical difference rows, then the 3-tap smoothing
        // across them; slices of equal length so the loops vectorise.
        let (l0, q0, c0) = (&r0[..n], &r0[2..n + 2], &r0[1..n + 1]);
        let (l1, q1) = (&r1[..n], &r1[2..n + 2]);
        let (l2, q2, c2) = (&r2[..n], &r2[2..n + 2], &r2[1..n + 1]);
        for (((((o, a0), b0), a1), b1), (a2, b2)) in ox
            .iter_mut()
            .zip(q0)
            .zip(l0)
            .zip(q1)
            .zip(l1)
            .zip(q2.iter().zip(l2))
        {
            *o = A * (a0 - b0 + a2 - b2) + B * (a1 - b1);
        }
        for (((((o, a0), b0), a2), b2), (m2, m0)) in oy
            .iter_mut()
            .zip(l2)
            .zip(l0)
            .zip(q2)
            .zip(q0)
            .zip(c2.iter().zip(c0))
        {
            *o = A * (a0 - b0 + a2 - b2) + B * (m2 - m0);
        }
    }
}

const ROWS: usize = crate::track::MAX_WINDOW + 5;
const COLS: usize = crate::track::MAX_WINDOW + 2;
/// f32 elements of the intermediate rows of [`sample_grid_cubic`].
pub(crate) const CUBIC_SCRATCH: usize = ROWS * COLS;

/// Catmull–Rom (Keys, a = −½) weights of the taps at −1, 0, 1, 2 for a fraction `f`.
fn cubic_weights(f: f32) -> [f32; 4] {
    let (f2, f3) = (f * f, f * f * f);
    [
        -0.5 * f3 + f2 - 0.5 * f,
        1.5 * f3 - 2.5 * f2 + 1.0,
        -1.5 * f3 + 2.0 * f2 + 0.5 * f,
        0.5 * f3 - 0.5 * f2,
    ]
}

/// Bicubic (Catmull–Rom) value at a real position, edge replicated.
pub(crate) fn cubic_clamped(img: &ImageView<'_, f32>, x: f32, y: f32) -> f32 {
    let (w, h) = (img.width() as f32, img.height() as f32);
    let x = x.clamp(0.0, w - 1.0);
    let y = y.clamp(0.0, h - 1.0);
    let (fx0, fy0) = (libm::floorf(x), libm::floorf(y));
    let (wx, wy) = (cubic_weights(x - fx0), cubic_weights(y - fy0));
    let (ix, iy) = (fx0 as isize, fy0 as isize);
    let mut v = 0.0;
    for (dy, ky) in (-1isize..=2).zip(wy) {
        let mut r = 0.0;
        for (dx, kx) in (-1isize..=2).zip(wx) {
            r += kx * img.get_clamped(ix + dx, iy + dy);
        }
        v += ky * r;
    }
    v
}

/// [`sample_grid`] with Catmull–Rom bicubic interpolation: free of the bilinear
/// interpolation bias (which shifts LK estimates by up to a few hundredths of a pixel
/// on smooth texture). Separable: 4 taps across n + 3 rows, then 4 taps down.
pub(crate) fn sample_grid_cubic(
    img: &ImageView<'_, f32>,
    x0: f32,
    y0: f32,
    n: usize,
    out: &mut [f32],
    tmp: &mut [f32; CUBIC_SCRATCH],
) {
    let (fx0, fy0) = (libm::floorf(x0), libm::floorf(y0));
    let (wx, wy) = (cubic_weights(x0 - fx0), cubic_weights(y0 - fy0));
    let (w, h) = (img.width() as isize, img.height() as isize);
    let (ix, iy) = (fx0 as isize, fy0 as isize);
    let inside = fx0 >= 1.0 && fy0 >= 1.0 && ix + n as isize + 2 <= w && iy + n as isize + 2 <= h;
    let mut cols = [0usize; COLS + 3];
    for (i, c) in cols.iter_mut().enumerate().take(n + 3) {
        *c = (ix - 1).saturating_add(i as isize).clamp(0, w - 1) as usize;
    }
    for r in 0..n + 3 {
        let ry = (iy - 1).saturating_add(r as isize).clamp(0, h - 1) as usize;
        let Some(row) = img.row(ry) else {
            continue;
        };
        let dst = &mut tmp[r * n..(r + 1) * n];
        if inside {
            let base = cols[0];
            let (a, b, c, d) = (
                &row[base..base + n],
                &row[base + 1..base + n + 1],
                &row[base + 2..base + n + 2],
                &row[base + 3..base + n + 3],
            );
            for ((((o, a), b), c), d) in dst.iter_mut().zip(a).zip(b).zip(c).zip(d) {
                *o = wx[0] * a + wx[1] * b + wx[2] * c + wx[3] * d;
            }
        } else {
            for (i, o) in dst.iter_mut().enumerate() {
                *o = wx[0] * row[cols[i]]
                    + wx[1] * row[cols[i + 1]]
                    + wx[2] * row[cols[i + 2]]
                    + wx[3] * row[cols[i + 3]];
            }
        }
    }
    for j in 0..n {
        let dst = &mut out[j * n..(j + 1) * n];
        let (a, b, c, d) = (
            &tmp[j * n..(j + 1) * n],
            &tmp[(j + 1) * n..(j + 2) * n],
            &tmp[(j + 2) * n..(j + 3) * n],
            &tmp[(j + 3) * n..(j + 4) * n],
        );
        for ((((o, a), b), c), d) in dst.iter_mut().zip(a).zip(b).zip(c).zip(d) {
            *o = wy[0] * a + wy[1] * b + wy[2] * c + wy[3] * d;
        }
    }
}
