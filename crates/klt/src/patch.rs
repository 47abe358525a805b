//! Bilinear sampling of square windows from a pyramid level, and the template's
//! derivatives.

use relais_features::ImageView;
use wide::{f32x4, f32x8};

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

/// The slice as whole 8-lane vectors (a remainder is left out: callers pass multiples
/// of [`LANES`]).
pub(crate) fn lanes(s: &[f32]) -> impl Iterator<Item = f32x8> + '_ {
    s.chunks_exact(8)
        .map(|c| f32x8::new(c.try_into().unwrap_or([0.0; 8])))
}

/// The template derivative filters of [`gradient_tensor`] (all normalised: a unit ramp
/// gives 1 per pixel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Derivative {
    /// Scharr: [3 10 3] / 32 across, [−1 0 1] / 2 along (the coarse levels', and every
    /// level's of the photometric and affine models).
    Scharr,
    /// The five-point central difference [1 −8 0 8 −1] / 12, not smoothed across, exact
    /// on polynomials up to degree four: for the translation model's level 0. On
    /// docs/klt.md's geometric cells the sums of the medians and 90th percentiles are
    /// 1.950 / 3.743 px with it and 2.006 / 3.870 px with Scharr on level 0, the cells
    /// behind OpenCV 1 and 4 (`fixtures/klt/worse_cells.py --images` over the six images
    /// without the blobs; with uniform window weights, before `WINDOW_SIGMA`, 2.043 /
    /// 3.926 and 2.098 / 4.054 px, 2 and 7 cells); the gain is broad under rotation +
    /// scale and perspective (medians 0.001–0.009 px lower on every photograph). (Central
    /// differences, measured in between, gave about half the gain.) On a noise-free pure
    /// translation it is a little behind (median error 0.0081 px against Scharr's 0.0064
    /// with uniform weights, `fixtures/klt/interpolation_bias.py`). With the photometric
    /// model central differences raised the replay's vision registration error from 0.061
    /// to 0.065 px, so that model keeps Scharr.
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
struct Strips<'t, 'v> {
    t: &'t ImageView<'v, f32>,
    cols: usize,
    vc: core::ops::Range<usize>,
    vr: core::ops::Range<usize>,
}

/// The mask of strip `x`'s four columns, 1 in the valid columns and 0 elsewhere; `None`
/// when all four are valid (the strip's derivatives need no masking).
fn strip_mask(vc: &core::ops::Range<usize>, x: usize) -> Option<f32x4> {
    let valid: [bool; 4] = core::array::from_fn(|i| vc.contains(&(x + i)));
    let mask = f32x4::new(valid.map(|v| if v { 1.0 } else { 0.0 }));
    (!valid.iter().all(|&v| v)).then_some(mask)
}

/// `v` times the strip's mask (`v` itself for a strip without one: multiplying by 1 would
/// give the same bits at the cost of an instruction).
#[inline(always)]
fn masked(mask: Option<f32x4>, v: f32x4) -> f32x4 {
    match mask {
        Some(m) => m * v,
        None => v,
    }
}

/// [`gradient_tensor`]'s valid rows, strip by strip, with the five-point derivative
/// (the patch has a two-pixel ring).
fn five_point_strips(job: &Strips<'_, '_>, gx: &mut [f32], gy: &mut [f32]) -> [f32; 3] {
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
fn scharr_strips(job: &Strips<'_, '_>, gx: &mut [f32], gy: &mut [f32]) -> [f32; 3] {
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

/// Widest grid sampled: a template row of the widest window, padded to whole lanes,
/// with its one-pixel ring.
pub(crate) const GRID_COLS: usize = crate::track::MAX_WINDOW.next_multiple_of(LANES) + 2;
pub(crate) const GRID_ROWS: usize = crate::track::MAX_WINDOW + 2;
/// Taps per axis of [`Interpolation::Spline`], at −2..=3 around the sample (the most of
/// any kernel here).
pub(crate) const SPLINE_TAPS: usize = 6;
/// f32 elements of the intermediate rows of [`resample`]'s separable kernels.
pub(crate) const CUBIC_SCRATCH: usize = (GRID_ROWS + SPLINE_TAPS - 1) * GRID_COLS;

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

/// The weights of the taps at −2..=3 for a fraction `f` (0 ≤ f < 1) of the cardinal
/// cubic spline, the kernel of interpolation by cubic B-splines through the samples
/// (Unser, "Splines: a perfect fit for signal and image processing", 1999):
/// η(x) = Σₖ √3 (√3 − 2)^|k| β³(x − k), truncated to six taps, then corrected by the
/// least change that makes them reproduce polynomials up to degree [`MOMENTS`] exactly
/// (the truncation alone shifts a ramp by 0.0075 px at f = ¼). Its phase is truer than
/// Catmull–Rom's near the Nyquist frequency: on a noise-free photograph (coffee moved
/// by (4.3, 2.6) px) the converged LK estimate is 0.024 px off (median) with Catmull–Rom
/// or bilinear moved windows, 0.006 px with these (`fixtures/klt/interpolation_bias.py`).
/// (Eight taps, or reproducing only up to parabolas, measured worse on docs/klt.md's
/// sharp-edged procedural textures.)
fn spline_weights(f: f32) -> [f32; SPLINE_TAPS] {
    // Linear interpolation in a table of SPLINE_STEPS + 1 fractions: the weights are
    // smooth in f, so the table's error is below 1e-5.
    let t = f.clamp(0.0, 1.0) * SPLINE_STEPS as f32;
    let j = (t as usize).min(SPLINE_STEPS - 1);
    let a = t - j as f32;
    let (lo, hi) = (&SPLINE_TABLE[j], &SPLINE_TABLE[j + 1]);
    core::array::from_fn(|i| lo[i] + a * (hi[i] - lo[i]))
}

/// Highest degree of the polynomials the spline weights reproduce exactly.
const MOMENTS: usize = 3;
/// Fractions per pixel of [`SPLINE_TABLE`].
const SPLINE_STEPS: usize = 256;
/// [`spline_weight_row`] at f = j / SPLINE_STEPS, j = 0..=SPLINE_STEPS, made by the
/// compiler.
static SPLINE_TABLE: [[f32; SPLINE_TAPS]; SPLINE_STEPS + 1] = spline_table();

const fn spline_table() -> [[f32; SPLINE_TAPS]; SPLINE_STEPS + 1] {
    let mut table = [[0.0f32; SPLINE_TAPS]; SPLINE_STEPS + 1];
    let mut j = 0;
    while j <= SPLINE_STEPS {
        table[j] = spline_weight_row(j as f64 / SPLINE_STEPS as f64);
        j += 1;
    }
    table
}

/// The six corrected cardinal-spline weights of [`spline_weights`] for a fraction
/// 0 ≤ f ≤ 1, in f64 (a `const fn`: the table is computed at compile time).
const fn spline_weight_row(f: f64) -> [f32; SPLINE_TAPS] {
    let mut w = [0.0f64; SPLINE_TAPS];
    let mut u = [0.0f64; SPLINE_TAPS];
    let mut i = 0;
    while i < SPLINE_TAPS {
        let x = i as f64 - 2.0 - f;
        u[i] = x;
        // β³(x − k) vanishes unless |x − k| < 2: for 0 ≤ f ≤ 1, k = i − 4 ..= i − 1.
        let mut k = i as i32 - 4;
        while k < i as i32 {
            w[i] += CARDINAL[k.unsigned_abs() as usize] * bspline3(x - k as f64);
            k += 1;
        }
        i += 1;
    }
    // Moments Σ w uᵐ must be 1 for m = 0 and 0 for m = 1..MOMENTS: w += Aᵀ c with
    // (A Aᵀ) c = e − A w, A's rows u⁰ … u^MOMENTS, so A Aᵀ holds the power sums Σ uᵐ.
    const K: usize = MOMENTS + 1;
    let mut g = [[0.0f64; K]; K];
    let mut rhs = [0.0f64; K];
    rhs[0] = 1.0;
    let mut i = 0;
    while i < SPLINE_TAPS {
        let mut r = 0;
        let mut pr = 1.0;
        while r < K {
            rhs[r] -= w[i] * pr;
            let mut c = 0;
            let mut pc = pr;
            while c < K {
                g[r][c] += pc;
                pc *= u[i];
                c += 1;
            }
            pr *= u[i];
            r += 1;
        }
        i += 1;
    }
    // Gaussian elimination (the power-sum matrix is positive definite: no pivoting).
    let mut col = 0;
    while col < K {
        let mut r = col + 1;
        while r < K {
            let m = g[r][col] / g[col][col];
            let mut c = col;
            while c < K {
                g[r][c] -= m * g[col][c];
                c += 1;
            }
            rhs[r] -= m * rhs[col];
            r += 1;
        }
        col += 1;
    }
    let mut c = [0.0f64; K];
    let mut r = K;
    while r > 0 {
        r -= 1;
        let mut v = rhs[r];
        let mut k = r + 1;
        while k < K {
            v -= g[r][k] * c[k];
            k += 1;
        }
        c[r] = v / g[r][r];
    }
    let mut out = [0.0f32; SPLINE_TAPS];
    let mut i = 0;
    while i < SPLINE_TAPS {
        let mut v = w[i];
        let mut p = 1.0;
        let mut m = 0;
        while m < K {
            v += c[m] * p;
            p *= u[i];
            m += 1;
        }
        out[i] = v as f32;
        i += 1;
    }
    out
}

/// The cubic B-spline β³(x) (support −2..2).
const fn bspline3(x: f64) -> f64 {
    let x = if x < 0.0 { -x } else { x };
    if x < 1.0 {
        2.0 / 3.0 - x * x + 0.5 * x * x * x
    } else if x < 2.0 {
        let t = 2.0 - x;
        t * t * t / 6.0
    } else {
        0.0
    }
}

/// √3 (√3 − 2)^k, k = 0..=5: the cardinal spline's B-spline coefficients.
const CARDINAL: [f64; 6] = [
    1.732_050_807_568_877,
    -0.464_101_615_137_754_7,
    0.124_355_652_982_141_1,
    -0.033_320_996_790_809_67,
    0.008_928_334_181_097_486,
    -0.002_392_339_933_580_262,
];

/// How [`resample`] interpolates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Interpolation {
    /// Bilinear ([`sample_grid`]).
    Bilinear,
    /// Catmull–Rom bicubic: four taps at −1..=2 per axis.
    CatmullRom,
    /// The cardinal cubic spline ([`spline_weights`]): six taps at −2..=3 per axis.
    Spline,
}

/// The `cols × rows` grid (x0 + i, y0 + j) of `img` into `out` (row stride `cols`) by
/// `interpolation`, the edge replicated; `tmp` holds the separable kernels' rows.
#[allow(clippy::too_many_arguments)]
pub(crate) fn resample(
    interpolation: Interpolation,
    img: &ImageView<'_, f32>,
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    out: &mut [f32],
    tmp: &mut [f32; CUBIC_SCRATCH],
) {
    let corner = [x0, y0];
    match interpolation {
        Interpolation::Bilinear => sample_grid(img, x0, y0, cols, rows, out),
        Interpolation::CatmullRom => {
            sample_grid_separable(img, corner, (cols, rows), out, tmp, cubic_weights);
        }
        Interpolation::Spline => {
            sample_grid_separable(img, corner, (cols, rows), out, tmp, spline_weights);
        }
    }
}

/// The `cols × rows` grid at real top-left `corner` interpolated by a separable kernel of
/// `T` taps at −(T/2 − 1)..=T/2 whose weights for a fraction are `weights(f)`, the edge
/// replicated: the taps across `rows + T − 1` rows into `tmp`, then the taps down. Every
/// output is ((w₀ v₀ + w₁ v₁) + w₂ v₂) + …, in that order on every path; eight columns
/// at a time with the taps in registers when `cols` is a multiple of [`LANES`] (the
/// windows' padded rows are).
fn sample_grid_separable<const T: usize>(
    img: &ImageView<'_, f32>,
    corner: [f32; 2],
    (cols, rows): (usize, usize),
    out: &mut [f32],
    tmp: &mut [f32; CUBIC_SCRATCH],
    weights: fn(f32) -> [f32; T],
) {
    let span = T - 1;
    let (fx0, fy0) = (libm::floorf(corner[0]), libm::floorf(corner[1]));
    let (wx, wy) = (weights(corner[0] - fx0), weights(corner[1] - fy0));
    let (vx, vy) = (wx.map(f32x8::splat), wy.map(f32x8::splat));
    let (w, h) = (img.width() as isize, img.height() as isize);
    let before = (T / 2 - 1) as isize;
    let (ix, iy) = (fx0 as isize - before, fy0 as isize - before);
    let n = cols;
    let vector = n % LANES == 0;
    let inside =
        ix >= 0 && iy >= 0 && ix + (cols + span) as isize <= w && iy + (rows + span) as isize <= h;
    let mut idx = [0usize; GRID_COLS + SPLINE_TAPS - 1];
    for (i, c) in idx.iter_mut().enumerate().take(cols + span) {
        *c = ix.saturating_add(i as isize).clamp(0, w - 1) as usize;
    }
    for r in 0..rows + span {
        let ry = iy.saturating_add(r as isize).clamp(0, h - 1) as usize;
        let Some(row) = img.row(ry) else {
            continue;
        };
        let dst = &mut tmp[r * n..(r + 1) * n];
        match row.get(idx[0]..idx[0] + n + span).filter(|_| inside) {
            Some(src) if vector => {
                for (i, d) in dst.chunks_exact_mut(LANES).enumerate() {
                    let at = |t: usize| lane(src, LANES * i + t);
                    let mut v = vx[0] * at(0);
                    for (t, wt) in vx.iter().enumerate().skip(1) {
                        v += *wt * at(t);
                    }
                    d.copy_from_slice(&v.to_array());
                }
            }
            Some(src) => taps_into(dst, &wx, |t| &src[t..t + n]),
            None => {
                for (i, o) in dst.iter_mut().enumerate() {
                    let mut v = wx[0] * row[idx[i]];
                    for (wt, &c) in wx.iter().zip(&idx[i..i + T]).skip(1) {
                        v += wt * row[c];
                    }
                    *o = v;
                }
            }
        }
    }
    for j in 0..rows {
        let dst = &mut out[j * n..(j + 1) * n];
        let src = &tmp[j * n..(j + T) * n];
        if vector {
            for (i, d) in dst.chunks_exact_mut(LANES).enumerate() {
                let at = |t: usize| lane(src, t * n + LANES * i);
                let mut v = vy[0] * at(0);
                for (t, wt) in vy.iter().enumerate().skip(1) {
                    v += *wt * at(t);
                }
                d.copy_from_slice(&v.to_array());
            }
        } else {
            taps_into(dst, &wy, |t| &src[t * n..(t + 1) * n]);
        }
    }
}

/// `dst` = Σₜ w[t] · tap(t), tap by tap over whole slices (each `dst.len()` long).
fn taps_into<'s>(dst: &mut [f32], w: &[f32], tap: impl Fn(usize) -> &'s [f32]) {
    for (o, v) in dst.iter_mut().zip(tap(0)) {
        *o = w[0] * v;
    }
    for (t, wt) in w.iter().enumerate().skip(1) {
        for (o, v) in dst.iter_mut().zip(tap(t)) {
            *o += wt * v;
        }
    }
}

/// `s[i..i + 8]` as a vector (callers stay inside `s`).
#[inline(always)]
fn lane(s: &[f32], i: usize) -> f32x8 {
    f32x8::new(<[f32; LANES]>::try_from(&s[i..i + LANES]).unwrap_or_default())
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

#[cfg(test)]
mod tests {
    use super::{
        gradient_tensor, resample, residual_after_step, spline_weight_row, spline_weights,
        Derivative, Interpolation::Spline, CARDINAL, CUBIC_SCRATCH,
    };
    use relais_features::ImageView;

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

    #[test]
    fn the_cardinal_table_is_sqrt3_times_powers_of_its_pole() {
        let z = 3f64.sqrt() - 2.0;
        for (k, c) in CARDINAL.iter().enumerate() {
            let want = 3f64.sqrt() * z.powi(k as i32);
            assert!((c - want).abs() < 1e-15, "k = {k}: {c} vs {want}");
        }
    }

    #[test]
    fn spline_weights_interpolate_and_reproduce_ramps() {
        // At a whole pixel the cardinal spline is the sample itself (up to the
        // truncation's 1e-3), and the corrected weights sum to one and reproduce ramps
        // and cubics.
        let at_zero = spline_weights(0.0);
        for (i, w) in at_zero.iter().enumerate() {
            let want = if i == 2 { 1.0 } else { 0.0 };
            assert!((w - want).abs() < 2e-3, "tap {i}: {w}");
        }
        for f in [0.0f32, 0.1, 0.25, 0.5, 0.7, 0.95] {
            let w = spline_weights(f);
            let sum: f32 = w.iter().sum();
            let ramp: f32 = w
                .iter()
                .enumerate()
                .map(|(i, w)| w * (i as f32 - 2.0))
                .sum();
            assert!((sum - 1.0).abs() < 1e-6, "f = {f}: sum {sum}");
            assert!((ramp - f).abs() < 1e-5, "f = {f}: ramp {ramp}");
            let cubic: f32 = w
                .iter()
                .enumerate()
                .map(|(i, w)| w * (i as f32 - 2.0).powi(3))
                .sum();
            assert!((cubic - f * f * f).abs() < 1e-4, "f = {f}: cubic {cubic}");
        }
    }

    #[test]
    fn the_tabulated_weights_match_the_direct_computation() {
        for k in 0..=1000 {
            let f = k as f32 / 1000.0;
            let (table, direct) = (spline_weights(f), spline_weight_row(f64::from(f)));
            for (t, d) in table.iter().zip(&direct) {
                assert!((t - d).abs() < 1e-5, "f = {f}: {table:?} vs {direct:?}");
            }
        }
    }

    #[test]
    fn the_spline_grid_samples_a_smooth_image_and_replicates_the_edge() {
        let (w, h) = (40usize, 30usize);
        let f = |x: f32, y: f32| 100.0 + 40.0 * (0.21 * x).sin() * (0.17 * y + 0.5).cos();
        let img: Vec<f32> = (0..w * h)
            .map(|i| f((i % w) as f32, (i / w) as f32))
            .collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let (cols, rows) = (8usize, 5usize);
        let mut out = vec![0.0f32; cols * rows];
        let mut tmp = [0.0f32; CUBIC_SCRATCH];
        // Inside: within a hundredth of a grey level of the smooth function.
        resample(Spline, &view, 10.3, 12.6, cols, rows, &mut out, &mut tmp);
        for j in 0..rows {
            for i in 0..cols {
                let want = f(10.3 + i as f32, 12.6 + j as f32);
                let got = out[j * cols + i];
                assert!((got - want).abs() < 0.01, "({i}, {j}): {got} vs {want}");
            }
        }
        // Far outside on the left: every tap reads the replicated first column.
        resample(Spline, &view, -20.0, 3.0, cols, rows, &mut out, &mut tmp);
        for j in 0..rows {
            let want = img[(3 + j) * w];
            assert!(
                (out[j * cols] - want).abs() < 1e-3,
                "row {j}: {} vs {want}",
                out[j * cols]
            );
        }
    }
}
