//! The template's derivatives (Scharr's and the five-point filter, separable, on whole
//! vector lanes) and its gradient structure tensor.

use crate::window::LANES;
use relais_image::ImageView;
use wide::f32x4;

/// The template derivative filters of [`gradient_tensor`] (all normalised: a unit ramp
/// gives 1 per pixel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Derivative {
    /// Scharr: [3 10 3] / 32 across, [−1 0 1] / 2 along (the coarse levels', and every
    /// level's of the photometric and affine models).
    Scharr,
    /// The five-point central difference [1 −8 0 8 −1] / 12, not smoothed across, exact
    /// on polynomials up to degree four: for the translation model's level 0, where it
    /// is more accurate than Scharr under rotation, scale and perspective
    /// (docs/benchmarks.md, "klt windows and steps"). The photometric model keeps Scharr.
    FivePoint,
}

impl Derivative {
    /// Pixels of the ring the filter reads around the window.
    pub(crate) fn ring(self) -> usize {
        match self {
            Derivative::Scharr => 1,
            Derivative::FivePoint => 2,
        }
    }
}

/// Derivatives of the inner `cols × rows` pixels of the patch `t`, which has a ring of
/// `filter.ring()` pixels (`(cols + 2 ring) × (rows + 2 ring)`), by `filter`, into `gx`,
/// `gy` (row stride `cols`, a multiple of [`LANES`]), zero outside the columns and rows
/// `valid`; returns the structure tensor sums [Σgx², Σgx gy, Σgy²] over the valid pixels.
///
/// Separably, four columns at a time down the patch: each patch row is read once for
/// its horizontal derivative and its smoothing across, kept in registers for the output
/// rows below it. Scharr: d = I(x+1) − I(x−1), s = 3 I(x−1) + 10 I(x) + 3 I(x+1) (over
/// 32), gx = 3 d(y−1) + 10 d(y) + 3 d(y+1) (over 32), gy = s(y+1) − s(y−1); five-point:
/// gx the row's own five-tap derivative, gy the same down the column.
pub(crate) fn gradient_tensor(
    filter: Derivative,
    t: &ImageView<'_, f32>,
    cols: usize,
    rows: usize,
    valid: [core::ops::Range<usize>; 2],
    gx: &mut [f32],
    gy: &mut [f32],
) -> [f32; 3] {
    let [vc, vr] = valid;
    let vr = vr.start.min(rows)..vr.end.min(rows);
    for j in (0..vr.start).chain(vr.end..rows) {
        for g in [&mut *gx, &mut *gy] {
            if let Some(r) = g.get_mut(j * cols..(j + 1) * cols) {
                r.fill(0.0);
            }
        }
    }
    let job = Strips { t, cols, vc, vr };
    match filter {
        Derivative::Scharr => scharr_strips(&job, gx, gy),
        Derivative::FivePoint => five_point_strips(&job, gx, gy),
    }
}

/// What [`scharr_strips`] and [`five_point_strips`] differentiate: the patch, the output
/// row length and the valid columns and rows.
pub(crate) struct Strips<'t, 'v> {
    t: &'t ImageView<'v, f32>,
    cols: usize,
    vc: core::ops::Range<usize>,
    vr: core::ops::Range<usize>,
}

/// The mask of strip `x`'s four columns, 1 in the valid columns and 0 elsewhere; `None`
/// when all four are valid (the strip's derivatives need no masking).
pub(crate) fn strip_mask(vc: &core::ops::Range<usize>, x: usize) -> Option<f32x4> {
    let valid: [bool; 4] = core::array::from_fn(|i| vc.contains(&(x + i)));
    let mask = f32x4::new(valid.map(|v| if v { 1.0 } else { 0.0 }));
    (!valid.iter().all(|&v| v)).then_some(mask)
}

/// `v` times the strip's mask (`v` itself for a strip without one: multiplying by 1 would
/// give the same bits at the cost of an instruction).
#[inline(always)]
pub(crate) fn masked(mask: Option<f32x4>, v: f32x4) -> f32x4 {
    match mask {
        Some(m) => m * v,
        None => v,
    }
}

/// [`gradient_tensor`]'s valid rows, strip by strip, with the five-point derivative
/// (the patch has a two-pixel ring).
pub(crate) fn five_point_strips(job: &Strips<'_, '_>, gx: &mut [f32], gy: &mut [f32]) -> [f32; 3] {
    let Strips { t, cols, vc, vr } = job;
    let (near, far) = (f32x4::splat(8.0 / 12.0), f32x4::splat(-1.0 / 12.0));
    // Patch row r's horizontal derivative and centre pixels over the strip's four
    // columns x..x + 4 (zero for a row the patch does not have: it has them all).
    let row = |r: usize, x: usize| {
        let Some(px) = t.row(r).and_then(|p| p.get(x..x + 8)) else {
            return (f32x4::ZERO, f32x4::ZERO);
        };
        let at = |i: usize| f32x4::new(px[i..i + 4].try_into().unwrap_or([0.0; 4]));
        let d = far.mul_add(at(4) - at(0), near * (at(3) - at(1)));
        (d, at(2))
    };
    let mut acc = (f32x4::ZERO, f32x4::ZERO, f32x4::ZERO);
    for x in (0..*cols).step_by(4) {
        let m = strip_mask(vc, x);
        // Rows y − 2 ..= y + 1 of output row y (patch rows j ..= j + 3 for window row j):
        // their centre pixels, and the derivatives of y and y + 1.
        let r = [0, 1, 2, 3].map(|k| row(vr.start + k, x));
        let (mut c, mut d) = (r.map(|v| v.1), [r[2].0, r[3].0]);
        for j in vr.clone() {
            let (d4, c4) = row(j + 4, x);
            let dx = masked(m, d[0]);
            let dy = masked(m, far.mul_add(c4 - c[0], near * (c[3] - c[1])));
            let at = j * cols + x..j * cols + x + 4;
            if let (Some(ox), Some(oy)) = (gx.get_mut(at.clone()), gy.get_mut(at)) {
                ox.copy_from_slice(&dx.to_array());
                oy.copy_from_slice(&dy.to_array());
            }
            acc.0 = dx.mul_add(dx, acc.0);
            acc.1 = dx.mul_add(dy, acc.1);
            acc.2 = dy.mul_add(dy, acc.2);
            c = [c[1], c[2], c[3], c4];
            d = [d[1], d4];
        }
    }
    [acc.0.reduce_add(), acc.1.reduce_add(), acc.2.reduce_add()]
}

/// [`gradient_tensor`]'s valid rows, strip by strip, with the Scharr filter.
pub(crate) fn scharr_strips(job: &Strips<'_, '_>, gx: &mut [f32], gy: &mut [f32]) -> [f32; 3] {
    let Strips { t, cols, vc, vr } = job;
    let (a, b) = (f32x4::splat(3.0 / 32.0), f32x4::splat(10.0 / 32.0));
    // Patch row r's (d, s) over the strip's four columns x..x + 4 (zero for a row the
    // patch does not have: it has them all, being (cols + 2) × (rows + 2)).
    let ds = |r: usize, x: usize| {
        let Some(px) = t.row(r).and_then(|p| p.get(x..x + 6)) else {
            return (f32x4::ZERO, f32x4::ZERO);
        };
        let at = |i: usize| f32x4::new(px[i..i + 4].try_into().unwrap_or([0.0; 4]));
        let (l, c, q) = (at(0), at(1), at(2));
        (q - l, a.mul_add(l + q, b * c))
    };
    let (mut sxx, mut sxy, mut syy) = (f32x4::ZERO, f32x4::ZERO, f32x4::ZERO);
    for x in (0..*cols).step_by(4) {
        let m = strip_mask(vc, x);
        let (mut above, mut here) = (ds(vr.start, x), ds(vr.start + 1, x));
        for j in vr.clone() {
            let below = ds(j + 2, x);
            let dx = masked(m, a.mul_add(above.0 + below.0, b * here.0));
            let dy = masked(m, below.1 - above.1);
            let at = j * cols + x..j * cols + x + 4;
            if let (Some(ox), Some(oy)) = (gx.get_mut(at.clone()), gy.get_mut(at)) {
                ox.copy_from_slice(&dx.to_array());
                oy.copy_from_slice(&dy.to_array());
            }
            sxx = dx.mul_add(dx, sxx);
            sxy = dx.mul_add(dy, sxy);
            syy = dy.mul_add(dy, syy);
            (above, here) = (here, below);
        }
    }
    [sxx.reduce_add(), sxy.reduce_add(), syy.reduce_add()]
}

/// The template's gradients by `filter` into `gx`, `gy` (stride `ws`) and its structure
/// tensor sums [Σgx², Σgxgy, Σgy²]. Only the window's columns and rows `inside` the
/// image have a say: the gradients are zero in the lane padding and where the window
/// hangs over the image edge (the repeated border there is no texture the next image can
/// match; on a point that moves into view it pulled the window out of the image).
pub(crate) fn gradients(
    tv: &ImageView<'_, f32>,
    n: usize,
    inside: [core::ops::Range<usize>; 2],
    gx: &mut [f32],
    gy: &mut [f32],
    filter: Derivative,
) -> [f32; 3] {
    gradient_tensor(filter, tv, n.next_multiple_of(LANES), n, inside, gx, gy)
}

#[cfg(test)]
mod tests {
    use super::{gradient_tensor, Derivative};
    use relais_image::ImageView;

    #[test]
    fn the_separable_filters_match_their_kernels_and_zero_what_is_not_valid() {
        // A 21-row window padded to 24 columns, in a patch with its ring and a wider
        // stride; pseudo-random grey levels.
        let (cols, rows, stride) = (24, 21, 30);
        let patch: Vec<f32> = (0..stride * (rows + 4))
            .map(|i| ((i * 7919 + 13) % 251) as f32)
            .collect();
        let at = |x: usize, y: usize| patch[y * stride + x];
        // Along-axis taps (offset, weight) of the derivative, at the across offsets
        // (offset, weight) of its smoothing, for the pixel at (x, y) of the patch.
        type Taps = &'static [(isize, f32)];
        let filters: [(Derivative, Taps, Taps); 2] = [
            (
                Derivative::Scharr,
                &[(-1, -0.5), (1, 0.5)],
                &[(-1, 3.0 / 16.0), (0, 10.0 / 16.0), (1, 3.0 / 16.0)],
            ),
            (
                Derivative::FivePoint,
                &[
                    (-2, 1.0 / 12.0),
                    (-1, -8.0 / 12.0),
                    (1, 8.0 / 12.0),
                    (2, -1.0 / 12.0),
                ],
                &[(0, 1.0)],
            ),
        ];
        for (filter, along, across) in filters {
            let ring = filter.ring();
            let t = ImageView::new(&patch, cols + 2 * ring, rows + 2 * ring, stride).unwrap();
            for valid in [[0..21, 0..21], [3..17, 2..20], [0..21, 5..6], [4..4, 0..21]] {
                let mut gx = vec![f32::NAN; cols * rows];
                let mut gy = vec![f32::NAN; cols * rows];
                let sums = gradient_tensor(filter, &t, cols, rows, valid.clone(), &mut gx, &mut gy);
                let mut want = [0.0f64; 3];
                for y in 0..rows {
                    for x in 0..cols {
                        let (mut dx, mut dy) = (0.0, 0.0);
                        if valid[0].contains(&x) && valid[1].contains(&y) {
                            let (cx, cy) = ((x + ring) as isize, (y + ring) as isize);
                            let px = |u: isize, v: isize| at(u as usize, v as usize);
                            for &(a, wa) in along {
                                for &(c, wc) in across {
                                    dx += wa * wc * px(cx + a, cy + c);
                                    dy += wa * wc * px(cx + c, cy + a);
                                }
                            }
                        }
                        let i = y * cols + x;
                        assert!(
                            (gx[i] - dx).abs() < 1e-3,
                            "{filter:?} {valid:?} gx ({x}, {y})"
                        );
                        assert!(
                            (gy[i] - dy).abs() < 1e-3,
                            "{filter:?} {valid:?} gy ({x}, {y})"
                        );
                        let (dx, dy) = (f64::from(dx), f64::from(dy));
                        want[0] += dx * dx;
                        want[1] += dx * dy;
                        want[2] += dy * dy;
                    }
                }
                for (got, want) in sums.iter().zip(want) {
                    assert!((f64::from(*got) - want).abs() <= 1e-5 * want.abs().max(1.0));
                }
            }
        }
    }

    #[test]
    fn the_derivatives_are_exact_on_quadratics_and_the_five_point_one_on_quartics() {
        let (cols, rows, stride) = (8, 3, 12);
        for (filter, exact) in [(Derivative::Scharr, 2), (Derivative::FivePoint, 4)] {
            let ring = filter.ring();
            // f(x, y) = ((x − 5) / 4)^e + y, e the degree the filter is exact on.
            let f = |x: f64, y: f64| ((x - 5.0) / 4.0).powi(exact) + y;
            let patch: Vec<f32> = (0..stride * (rows + 2 * ring))
                .map(|i| f((i % stride) as f64, (i / stride) as f64) as f32)
                .collect();
            let t = ImageView::new(&patch, cols + 2 * ring, rows + 2 * ring, stride).unwrap();
            let (mut gx, mut gy) = (vec![0.0; cols * rows], vec![0.0; cols * rows]);
            gradient_tensor(filter, &t, cols, rows, [0..cols, 0..rows], &mut gx, &mut gy);
            for y in 0..rows {
                for x in 0..cols {
                    let u = (x + ring) as f64;
                    let want = f64::from(exact) * ((u - 5.0) / 4.0).powi(exact - 1) / 4.0;
                    let i = y * cols + x;
                    assert!(
                        (f64::from(gx[i]) - want).abs() < 1e-4,
                        "{filter:?} ({x}, {y})"
                    );
                    assert!(
                        (gy[i] - 1.0).abs() < 1e-4,
                        "{filter:?} ({x}, {y}) gy {}",
                        gy[i]
                    );
                }
            }
        }
    }
}
