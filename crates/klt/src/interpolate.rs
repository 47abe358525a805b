//! Interpolation of window grids and single values from a pyramid level: bilinear,
//! Catmull–Rom bicubic and the cardinal cubic spline (its prefilter folded into tabulated
//! weights), the edge replicated outside the image.

use crate::window::{GRID_COLS, GRID_ROWS, LANES};
use relais_image::lanes::lane;
use relais_image::ImageView;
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

/// Taps per axis of [`Interpolation::Spline`], at −2..=3 around the sample (the most of
/// any kernel here).
pub(crate) const SPLINE_TAPS: usize = 6;

/// f32 elements of the intermediate rows of [`resample`]'s separable kernels.
pub(crate) const CUBIC_SCRATCH: usize = (GRID_ROWS + SPLINE_TAPS - 1) * GRID_COLS;

/// Catmull–Rom (Keys, a = −½) weights of the taps at −1, 0, 1, 2 for a fraction `f`.
pub(crate) fn cubic_weights(f: f32) -> [f32; 4] {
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
pub(crate) fn spline_weights(f: f32) -> [f32; SPLINE_TAPS] {
    // Linear interpolation in a table of SPLINE_STEPS + 1 fractions: the weights are
    // smooth in f, so the table's error is below 1e-5.
    let t = f.clamp(0.0, 1.0) * SPLINE_STEPS as f32;
    let j = (t as usize).min(SPLINE_STEPS - 1);
    let a = t - j as f32;
    let (lo, hi) = (&SPLINE_TABLE[j], &SPLINE_TABLE[j + 1]);
    core::array::from_fn(|i| lo[i] + a * (hi[i] - lo[i]))
}

/// Highest degree of the polynomials the spline weights reproduce exactly.
pub(crate) const MOMENTS: usize = 3;

/// Fractions per pixel of [`SPLINE_TABLE`].
pub(crate) const SPLINE_STEPS: usize = 256;

/// [`spline_weight_row`] at f = j / SPLINE_STEPS, j = 0..=SPLINE_STEPS, made by the
/// compiler.
pub(crate) static SPLINE_TABLE: [[f32; SPLINE_TAPS]; SPLINE_STEPS + 1] = spline_table();

pub(crate) const fn spline_table() -> [[f32; SPLINE_TAPS]; SPLINE_STEPS + 1] {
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
pub(crate) const fn spline_weight_row(f: f64) -> [f32; SPLINE_TAPS] {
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
pub(crate) const fn bspline3(x: f64) -> f64 {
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
pub(crate) const CARDINAL: [f64; 6] = [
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
pub(crate) fn sample_grid_separable<const T: usize>(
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
pub(crate) fn taps_into<'s>(dst: &mut [f32], w: &[f32], tap: impl Fn(usize) -> &'s [f32]) {
    for (o, v) in dst.iter_mut().zip(tap(0)) {
        *o = w[0] * v;
    }
    for (t, wt) in w.iter().enumerate().skip(1) {
        for (o, v) in dst.iter_mut().zip(tap(t)) {
            *o += wt * v;
        }
    }
}

/// Catmull–Rom for the affine and photometric models' level 0, bilinear elsewhere.
pub(crate) fn window_interpolation(bicubic: bool) -> Interpolation {
    if bicubic {
        Interpolation::CatmullRom
    } else {
        Interpolation::Bilinear
    }
}

#[cfg(test)]
mod tests {
    use super::{
        resample, spline_weight_row, spline_weights, Interpolation::Spline, CARDINAL, CUBIC_SCRATCH,
    };
    use relais_image::ImageView;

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
