//! Bilinear sampling of square windows from a pyramid level, and the template's
//! derivatives.

use relais_features::ImageView;
use wide::f32x8;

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

/// Samples the `cols × rows` grid (x0 + i, y0 + j) into `out` (row stride `cols`). All
/// samples share one set of bilinear weights, so inside the image each row is a 2-tap
/// filter of two image rows (vectorised); near or beyond the border the edge is
/// replicated.
pub(crate) fn sample_grid(
    img: &ImageView<'_, f32>,
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    out: &mut [f32],
) {
    let (fx0, fy0) = (libm::floorf(x0), libm::floorf(y0));
    let (fx, fy) = (x0 - fx0, y0 - fy0);
    let inside = fx0 >= 0.0
        && fy0 >= 0.0
        && fx0 + (cols as f32) < img.width() as f32
        && fy0 + (rows as f32) < img.height() as f32;
    let (w00, w01) = ((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy));
    let (w10, w11) = ((1.0 - fx) * fy, fx * fy);
    if !inside {
        // Edge replicated: gather through clamped column and row indices (the same
        // values as clamping the sample position).
        let (w, h) = (img.width() as isize, img.height() as isize);
        let (ix, iy) = (fx0 as isize, fy0 as isize);
        let mut idx = [0usize; GRID_COLS + 1];
        for (i, c) in idx.iter_mut().enumerate().take(cols + 1) {
            *c = ix.saturating_add(i as isize).clamp(0, w - 1) as usize;
        }
        for j in 0..rows {
            let ry = |d: isize| iy.saturating_add(j as isize + d).clamp(0, h - 1) as usize;
            let (Some(r0), Some(r1)) = (img.row(ry(0)), img.row(ry(1))) else {
                continue;
            };
            let dst = &mut out[j * cols..(j + 1) * cols];
            for (i, o) in dst.iter_mut().enumerate() {
                let (c0, c1) = (idx[i], idx[i + 1]);
                *o = w00 * r0[c0] + w01 * r0[c1] + w10 * r1[c0] + w11 * r1[c1];
            }
        }
        return;
    }
    let (ix, iy) = (fx0 as usize, fy0 as usize);
    if fx == 0.0 && fy == 0.0 {
        // On the pixel grid: a copy.
        for j in 0..rows {
            if let Some(r) = img.row(iy + j) {
                out[j * cols..(j + 1) * cols].copy_from_slice(&r[ix..ix + cols]);
            }
        }
        return;
    }
    for j in 0..rows {
        let (Some(r0), Some(r1)) = (img.row(iy + j), img.row(iy + j + 1)) else {
            continue;
        };
        let (a0, a1) = (&r0[ix..ix + cols], &r0[ix + 1..ix + cols + 1]);
        let (b0, b1) = (&r1[ix..ix + cols], &r1[ix + 1..ix + cols + 1]);
        let dst = &mut out[j * cols..(j + 1) * cols];
        for ((((o, p), q), r), s) in dst.iter_mut().zip(a0).zip(a1).zip(b0).zip(b1) {
            *o = w00 * p + w01 * q + w10 * r + w11 * s;
        }
    }
}

/// Lanes of the window kernels (`wide::f32x8`: two SSE vectors on baseline x86-64, one
/// AVX vector where the target has it): window rows are padded to a multiple of this.
pub(crate) const LANES: usize = 8;

/// The Gauss–Newton right-hand side of the translation model: Σ gx (T − J) and
/// Σ gy (T − J), J the bilinear samples of the `cols × rows` grid at (x0, y0), T the
/// inner pixels of the patch `t` (the window with a one-pixel ring), in one pass: the
/// residual is never stored. `gx`, `gy` have row stride `cols`, a multiple of [`LANES`]
/// (the gradients are zero in the padding columns). `None` when the grid reaches
/// outside `img` (use [`sample_grid`], which replicates the edge).
#[allow(clippy::too_many_arguments)]
pub(crate) fn bilinear_residual(
    img: &ImageView<'_, f32>,
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    t: &ImageView<'_, f32>,
    gx: &[f32],
    gy: &[f32],
) -> Option<[f32; 2]> {
    let (fx0, fy0) = (libm::floorf(x0), libm::floorf(y0));
    let inside = fx0 >= 0.0
        && fy0 >= 0.0
        && fx0 + (cols as f32) < img.width() as f32
        && fy0 + (rows as f32) < img.height() as f32;
    if !inside || cols % LANES != 0 {
        return None;
    }
    let (fx, fy) = (x0 - fx0, y0 - fy0);
    let (w00, w01) = ((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy));
    let (w10, w11) = ((1.0 - fx) * fy, fx * fy);
    let (ix, iy) = (fx0 as usize, fy0 as usize);
    let (w00, w01, w10, w11) = (
        f32x8::splat(w00),
        f32x8::splat(w01),
        f32x8::splat(w10),
        f32x8::splat(w11),
    );
    let (mut bx, mut by) = (f32x8::ZERO, f32x8::ZERO);
    for j in 0..rows {
        let (r0, r1) = (img.row(iy + j)?, img.row(iy + j + 1)?);
        let (a0, a1) = (r0.get(ix..ix + cols)?, r0.get(ix + 1..ix + cols + 1)?);
        let (b0, b1) = (r1.get(ix..ix + cols)?, r1.get(ix + 1..ix + cols + 1)?);
        let tr = t.row(j + 1)?.get(1..cols + 1)?;
        let (gxr, gyr) = (
            gx.get(j * cols..(j + 1) * cols)?,
            gy.get(j * cols..(j + 1) * cols)?,
        );
        let samples = lanes(a0).zip(lanes(a1)).zip(lanes(b0)).zip(lanes(b1));
        let weights = lanes(tr).zip(lanes(gxr)).zip(lanes(gyr));
        for ((((p, q), r), s), ((tk, gxk), gyk)) in samples.zip(weights) {
            let e = tk - w11.mul_add(s, w10.mul_add(r, w01.mul_add(q, w00 * p)));
            bx = gxk.mul_add(e, bx);
            by = gyk.mul_add(e, by);
        }
    }
    Some([bx.reduce_add(), by.reduce_add()])
}

/// The slice as whole 8-lane vectors (a remainder is left out: callers pass multiples
/// of [`LANES`]).
pub(crate) fn lanes(s: &[f32]) -> impl Iterator<Item = f32x8> + '_ {
    s.chunks_exact(8)
        .map(|c| f32x8::new(c.try_into().unwrap_or([0.0; 8])))
}

/// Scharr derivatives (normalised: a unit ramp gives 1 per pixel) of the inner
/// `cols × rows` pixels of the `(cols + 2) × (rows + 2)` patch `t`, into `gx`, `gy` (row
/// stride `cols`, a multiple of [`LANES`]), zero outside the columns and rows `valid`;
/// returns the structure tensor sums [Σgx², Σgx gy, Σgy²] over the valid pixels.
pub(crate) fn scharr_tensor(
    t: &ImageView<'_, f32>,
    cols: usize,
    rows: usize,
    valid: [core::ops::Range<usize>; 2],
    gx: &mut [f32],
    gy: &mut [f32],
) -> [f32; 3] {
    let (a, b) = (f32x8::splat(3.0 / 32.0), f32x8::splat(10.0 / 32.0));
    let [vc, vr] = valid;
    let mut mask = [0.0f32; GRID_COLS];
    for (i, m) in mask.iter_mut().enumerate().take(cols) {
        *m = if vc.contains(&i) { 1.0 } else { 0.0 };
    }
    let mask = mask.get(..cols).unwrap_or(&[]);
    let (mut sxx, mut sxy, mut syy) = (f32x8::ZERO, f32x8::ZERO, f32x8::ZERO);
    let row = |j: usize| t.row(j).and_then(|r| r.get(..cols + 2));
    for j in 0..rows {
        let (Some(ox), Some(oy)) = (
            gx.get_mut(j * cols..(j + 1) * cols),
            gy.get_mut(j * cols..(j + 1) * cols),
        ) else {
            continue;
        };
        let (true, Some(r0), Some(r1), Some(r2)) =
            (vr.contains(&j), row(j), row(j + 1), row(j + 2))
        else {
            ox.fill(0.0);
            oy.fill(0.0);
            continue;
        };
        let (l0, c0, q0) = (&r0[..cols], &r0[1..cols + 1], &r0[2..cols + 2]);
        let (l1, q1) = (&r1[..cols], &r1[2..cols + 2]);
        let (l2, c2, q2) = (&r2[..cols], &r2[1..cols + 1], &r2[2..cols + 2]);
        let top = lanes(l0).zip(lanes(c0)).zip(lanes(q0));
        let bottom = lanes(l2).zip(lanes(c2)).zip(lanes(q2));
        let middle = lanes(l1).zip(lanes(q1)).zip(lanes(mask));
        let out = ox.chunks_exact_mut(8).zip(oy.chunks_exact_mut(8));
        for (((((l0, c0), q0), ((l2, c2), q2)), ((l1, q1), m)), (ox, oy)) in
            top.zip(bottom).zip(middle).zip(out)
        {
            let dx = m * a.mul_add((q0 - l0) + (q2 - l2), b * (q1 - l1));
            let dy = m * a.mul_add((l2 - l0) + (q2 - q0), b * (c2 - c0));
            ox.copy_from_slice(&dx.to_array());
            oy.copy_from_slice(&dy.to_array());
            sxx = dx.mul_add(dx, sxx);
            sxy = dx.mul_add(dy, sxy);
            syy = dy.mul_add(dy, syy);
        }
    }
    [sxx.reduce_add(), sxy.reduce_add(), syy.reduce_add()]
}

/// Widest grid sampled: a template row of the widest window, padded to whole lanes,
/// with its one-pixel ring.
pub(crate) const GRID_COLS: usize = crate::track::MAX_WINDOW.next_multiple_of(LANES) + 2;
pub(crate) const GRID_ROWS: usize = crate::track::MAX_WINDOW + 2;
/// f32 elements of the intermediate rows of [`sample_grid_cubic`].
pub(crate) const CUBIC_SCRATCH: usize = (GRID_ROWS + 3) * GRID_COLS;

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
/// on smooth texture). Separable: 4 taps across `rows + 3` rows, then 4 taps down.
pub(crate) fn sample_grid_cubic(
    img: &ImageView<'_, f32>,
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    out: &mut [f32],
    tmp: &mut [f32; CUBIC_SCRATCH],
) {
    let (fx0, fy0) = (libm::floorf(x0), libm::floorf(y0));
    let (wx, wy) = (cubic_weights(x0 - fx0), cubic_weights(y0 - fy0));
    let (w, h) = (img.width() as isize, img.height() as isize);
    let (ix, iy) = (fx0 as isize, fy0 as isize);
    let n = cols;
    let inside =
        fx0 >= 1.0 && fy0 >= 1.0 && ix + cols as isize + 2 <= w && iy + rows as isize + 2 <= h;
    let mut idx = [0usize; GRID_COLS + 3];
    for (i, c) in idx.iter_mut().enumerate().take(cols + 3) {
        *c = (ix - 1).saturating_add(i as isize).clamp(0, w - 1) as usize;
    }
    for r in 0..rows + 3 {
        let ry = (iy - 1).saturating_add(r as isize).clamp(0, h - 1) as usize;
        let Some(row) = img.row(ry) else {
            continue;
        };
        let dst = &mut tmp[r * n..(r + 1) * n];
        if inside {
            let base = idx[0];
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
                *o = wx[0] * row[idx[i]]
                    + wx[1] * row[idx[i + 1]]
                    + wx[2] * row[idx[i + 2]]
                    + wx[3] * row[idx[i + 3]];
            }
        }
    }
    for j in 0..rows {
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
