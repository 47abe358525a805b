//! The Gauss–Newton sums of the translation model: residuals T − J between the template
//! and the moved window, their products with the (weighted) gradients, and the mean
//! absolute residual after a step.

use crate::window::{GRID_COLS, LANES};
use relais_image::lanes::lanes;
use relais_image::ImageView;
use wide::f32x8;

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

/// Σ |e − (gx δx + gy δy)| over the columns and rows `valid` of the `cols`-wide rows of
/// `e`, `gx`, `gy` (`cols` a multiple of [`LANES`]): the window's residual after a last
/// step δ, linearised (the translation model's final error), eight columns at a time
/// with eight partial sums (one running sum waited on itself pixel after pixel).
pub(crate) fn residual_after_step(
    e: &[f32],
    gx: &[f32],
    gy: &[f32],
    cols: usize,
    valid: &[core::ops::Range<usize>; 2],
    step: [f32; 2],
) -> f32 {
    // Per 8-lane vector of a row: `None` when all its columns are valid, else the mask
    // of those that are (1 in, 0 out).
    let mut masks = [None; GRID_COLS.div_ceil(LANES)];
    for (i, m) in masks.iter_mut().enumerate().take(cols / LANES) {
        let lane: [bool; LANES] = core::array::from_fn(|k| valid[0].contains(&(LANES * i + k)));
        if !lane.iter().all(|&v| v) {
            *m = Some(f32x8::new(lane.map(|v| if v { 1.0 } else { 0.0 })));
        }
    }
    let (dx, dy) = (f32x8::splat(step[0]), f32x8::splat(step[1]));
    let half = f32x8::splat(0.5);
    let mut sum = f32x8::ZERO;
    for jy in valid[1].clone() {
        let row = jy * cols..(jy + 1) * cols;
        let (Some(e), Some(x), Some(y)) = (e.get(row.clone()), gx.get(row.clone()), gy.get(row))
        else {
            continue;
        };
        for (((e, x), y), m) in lanes(e).zip(lanes(x)).zip(lanes(y)).zip(&masks) {
            let r = (e - x.mul_add(dx, y * dy)).abs();
            // Columns outside `valid` left out by selection, not by a product (their
            // values need not be finite).
            sum += match m {
                Some(m) => m.simd_gt(half).bitselect(r, f32x8::ZERO),
                None => r,
            };
        }
    }
    sum.reduce_add()
}

/// Template row `j` of an `n`-row window (`cols` wide) held in `tv`, its patch with the
/// one-pixel ring.
pub(crate) fn template_row<'t>(tv: &ImageView<'t, f32>, j: usize, cols: usize) -> &'t [f32] {
    tv.row(j + 1)
        .and_then(|r| r.get(1..cols + 1))
        .unwrap_or(&[])
}

/// [Σ wx e, Σ wy e] and [Σ wx gx, Σ wx gy, Σ wy gy] over the window's columns and rows
/// `within` (row stride `ws`): the weighted Gauss–Newton sums, `wx`, `wy` the gradients
/// `gx`, `gy` times the pixels' weights (the gradients themselves for uniform weights).
pub(crate) fn window_sums(
    [wx, wy]: [&[f32]; 2],
    [gx, gy]: [&[f32]; 2],
    e: &[f32],
    ws: usize,
    within: &[core::ops::Range<usize>; 2],
) -> ([f32; 2], [f32; 3]) {
    let (mut b, mut t) = ([0.0f32; 2], [0.0f32; 3]);
    for jy in within[1].clone() {
        let row = jy * ws + within[0].start..jy * ws + within[0].end;
        let weighted = wx[row.clone()].iter().zip(&wy[row.clone()]);
        let plain = gx[row.clone()].iter().zip(&gy[row.clone()]);
        for (((a, c), (x, y)), e) in weighted.zip(plain).zip(&e[row]) {
            b[0] += a * e;
            b[1] += c * e;
            t[0] += a * x;
            t[1] += a * y;
            t[2] += c * y;
        }
    }
    (b, t)
}

/// `j` (the moved window, stride `cols`) becomes T − J.
pub(crate) fn subtract_from_template(
    tv: &ImageView<'_, f32>,
    rows: usize,
    cols: usize,
    j: &mut [f32],
) {
    for r in 0..rows {
        let dst = &mut j[r * cols..(r + 1) * cols];
        for (e, t) in dst.iter_mut().zip(template_row(tv, r, cols)) {
            *e = t - *e;
        }
    }
}

/// [Σ gx·e, Σ gy·e] over slices of equal length, a multiple of [`LANES`].
pub(crate) fn dot2(gx: &[f32], gy: &[f32], e: &[f32]) -> [f32; 2] {
    let (mut bx, mut by) = (f32x8::ZERO, f32x8::ZERO);
    for ((x, y), e) in lanes(gx).zip(lanes(gy)).zip(lanes(e)) {
        bx = x.mul_add(e, bx);
        by = y.mul_add(e, by);
    }
    [bx.reduce_add(), by.reduce_add()]
}

#[cfg(test)]
mod tests {
    use super::residual_after_step;

    #[test]
    fn the_residual_after_a_step_sums_the_valid_pixels_only() {
        let (cols, rows) = (24, 21);
        let val = |i: usize, k: usize| ((i * k + 7) % 97) as f32 / 9.0 - 5.0;
        let (gx, gy): (Vec<f32>, Vec<f32>) =
            (0..cols * rows).map(|i| (val(i, 13), val(i, 29))).unzip();
        let mut e: Vec<f32> = (0..cols * rows).map(|i| val(i, 41)).collect();
        let valid = [3..19, 2..20];
        // Outside `valid` the values need not be finite.
        for (i, v) in e.iter_mut().enumerate() {
            if !valid[0].contains(&(i % cols)) {
                *v = f32::NAN;
            }
        }
        let step = [0.3f32, -0.7];
        let mut want = 0.0f64;
        for y in valid[1].clone() {
            for x in valid[0].clone() {
                let i = y * cols + x;
                let r = e[i] - (gx[i] * step[0] + gy[i] * step[1]);
                want += f64::from(r.abs());
            }
        }
        let got = residual_after_step(&e, &gx, &gy, cols, &valid, step);
        assert!((f64::from(got) - want).abs() < 1e-3, "{got} vs {want}");
    }
}
