//! Box-filter approximations of the second derivatives of a Gaussian (Bay et al. §3.1)
//! for a filter of size L = 3l (l the lobe), centred on a pixel.

use crate::IntegralImage;
use wide::{f32x4, i32x4};

/// Scale of Dxx / Dyy (one lobe's area, l (2l − 1)) and of Dxy (one quadrant's, l²):
/// each lobe's sum becomes its mean, which keeps the response independent of the filter
/// size (Bay et al. §3.1) on the scale of OpenCV's implementation, so the customary
/// threshold of 400 means the same thing.
fn normalisers(size: usize) -> (f32, f32) {
    let l = (size / 3) as f32;
    (1.0 / (l * (2.0 * l - 1.0)), 1.0 / (l * l))
}

/// (Dxx, Dyy, Dxy), lobe sums normalised to means, at integer (x, y).
pub(crate) fn responses(
    ii: &IntegralImage<'_>,
    x: isize,
    y: isize,
    size: usize,
) -> (f32, f32, f32) {
    let l = (size / 3) as isize;
    let half = (size as isize - 1) / 2;
    let b = |x0: isize, y0: isize, x1: isize, y1: isize| ii.box_sum(x + x0, y + y0, x + x1, y + y1);
    // Dyy: a (2l−1)-wide, 3l-tall box minus three times its middle third.
    let dyy = b(-(l - 1), -half, l, half + 1) - 3 * b(-(l - 1), -(l - 1) / 2, l, (l - 1) / 2 + 1);
    let dxx = b(-half, -(l - 1), half + 1, l) - 3 * b(-(l - 1) / 2, -(l - 1), (l - 1) / 2 + 1, l);
    // Dxy: four l × l quadrants around a one-pixel cross.
    let dxy = b(1, 1, l + 1, l + 1) + b(-l, -l, 0, 0) - b(1, -l, l + 1, 0) - b(-l, 1, 0, l + 1);
    let (f, g) = normalisers(size);
    (dxx as f32 * f, dyy as f32 * f, dxy as f32 * g)
}

/// det of the approximated Hessian with Bay's relative weight 0.9 on Dxy.
pub(crate) fn determinant(dxx: f32, dyy: f32, dxy: f32) -> f32 {
    dxx * dyy - 0.81 * dxy * dxy
}

/// Haar wavelet responses (dx, dy) of side `size` (even, ≥ 2) around the pixel corner
/// (x − ½, y − ½): right minus left half, bottom minus top half. To centre a wavelet on a
/// continuous position p, pass round(p + ½) (see [`corner_of`]).
pub(crate) fn haar(ii: &IntegralImage<'_>, x: isize, y: isize, size: isize) -> (f32, f32) {
    let h = size / 2;
    // Saturating: a keypoint is a public value and may sit anywhere; box_sum clips.
    let b = |x0: isize, y0: isize, x1: isize, y1: isize| {
        ii.box_sum(
            x.saturating_add(x0),
            y.saturating_add(y0),
            x.saturating_add(x1),
            y.saturating_add(y1),
        )
    };
    let dx = b(0, -h, h, h) - b(-h, -h, 0, h);
    let dy = b(-h, 0, h, h) - b(-h, -h, h, 0);
    (dx as f32, dy as f32)
}

/// The eight boxes of (Dxx, Dyy, Dxy) for one filter size as table-index offsets of their
/// corners, evaluated without clipping where the whole filter lies inside the image. Box
/// sums use wrapping u32 arithmetic, exact because each box sum is far below 2³².
pub(crate) struct Kernel {
    /// Corner offsets (x1y1, x0y1, x1y0, x0y0) of: Dxx outer, Dxx middle, Dyy outer,
    /// Dyy middle, Dxy ++, Dxy −−, Dxy +−, Dxy −+.
    boxes: [[isize; 4]; 8],
    lobe: f32,
    quadrant: f32,
}

impl Kernel {
    pub(crate) fn new(size: usize, table_stride: usize) -> Self {
        let l = (size / 3) as isize;
        let half = (size as isize - 1) / 2;
        let s = table_stride as isize;
        let corners = |x0: isize, y0: isize, x1: isize, y1: isize| {
            [y1 * s + x1, y1 * s + x0, y0 * s + x1, y0 * s + x0]
        };
        Kernel {
            boxes: [
                corners(-half, -(l - 1), half + 1, l),
                corners(-(l - 1) / 2, -(l - 1), (l - 1) / 2 + 1, l),
                corners(-(l - 1), -half, l, half + 1),
                corners(-(l - 1), -(l - 1) / 2, l, (l - 1) / 2 + 1),
                corners(1, 1, l + 1, l + 1),
                corners(-l, -l, 0, 0),
                corners(1, -l, l + 1, 0),
                corners(-l, 1, 0, l + 1),
            ],
            lobe: normalisers(size).0,
            quadrant: normalisers(size).1,
        }
    }

    /// Determinants of `out.len()` samples whose table indices are `first`, `first + step`,
    /// … (filters inside), a box at a time over the whole run so that step-1 runs vectorise.
    pub(crate) fn row(&self, table: &[u32], first: usize, step: usize, out: &mut [f32]) {
        const CHUNK: usize = 128;
        let mut done = 0;
        while done < out.len() {
            let n = CHUNK.min(out.len() - done);
            let start = first + done * step;
            let mut d = [[0i32; CHUNK]; 3];
            for (k, c) in self.boxes.iter().enumerate() {
                let (which, weight) = match k {
                    0 => (0, 1),
                    1 => (0, -3),
                    2 => (1, 1),
                    3 => (1, -3),
                    4 | 5 => (2, 1),
                    _ => (2, -1),
                };
                let at = |o: isize| start.wrapping_add_signed(o);
                let acc = &mut d[which][..n];
                if step == 1 {
                    let (t0, t1, t2, t3) = (
                        &table[at(c[0])..at(c[0]) + n],
                        &table[at(c[1])..at(c[1]) + n],
                        &table[at(c[2])..at(c[2]) + n],
                        &table[at(c[3])..at(c[3]) + n],
                    );
                    for i in 0..n {
                        let b = t0[i]
                            .wrapping_sub(t1[i])
                            .wrapping_sub(t2[i])
                            .wrapping_add(t3[i]) as i32;
                        acc[i] += weight * b;
                    }
                } else {
                    // Strided: each corner's samples as one stepped slice iterator, so
                    // the run is checked once per corner, not per sample.
                    let span = (n - 1) * step + 1;
                    let corner = |k: usize| table[at(c[k])..at(c[k]) + span].iter().step_by(step);
                    let taps = corner(0).zip(corner(1)).zip(corner(2)).zip(corner(3));
                    for (a, (((t0, t1), t2), t3)) in acc.iter_mut().zip(taps) {
                        let b = t0.wrapping_sub(*t1).wrapping_sub(*t2).wrapping_add(*t3) as i32;
                        *a += weight * b;
                    }
                }
            }
            for (i, v) in out[done..done + n].iter_mut().enumerate() {
                *v = determinant(
                    d[0][i] as f32 * self.lobe,
                    d[1][i] as f32 * self.lobe,
                    d[2][i] as f32 * self.quadrant,
                );
            }
            done += n;
        }
    }

    /// det of the Hessian at the sample whose table index is `base` (filter inside).
    #[cfg(test)]
    pub(crate) fn determinant(&self, table: &[u32], base: usize) -> f32 {
        let b = |k: usize| -> i64 {
            let c = &self.boxes[k];
            // In bounds: the caller only asks where the whole filter fits in the image.
            let at = |o: isize| table[base.wrapping_add_signed(o)];
            i64::from(
                at(c[0])
                    .wrapping_sub(at(c[1]))
                    .wrapping_sub(at(c[2]))
                    .wrapping_add(at(c[3])),
            )
        };
        let dxx = b(0) - 3 * b(1);
        let dyy = b(2) - 3 * b(3);
        let dxy = b(4) + b(5) - b(6) - b(7);
        determinant(
            dxx as f32 * self.lobe,
            dyy as f32 * self.lobe,
            dxy as f32 * self.quadrant,
        )
    }
}

/// [`haar`] by direct table lookups, for a wavelet known to lie inside the image
/// (x − size/2 ≥ 0, x + size/2 ≤ width, same for y): the two wavelets share their
/// corners, eight lookups for both.
pub(crate) fn haar_inside(
    table: &[u32],
    stride: usize,
    x: usize,
    y: usize,
    size: usize,
) -> (f32, f32) {
    let h = size / 2;
    let (x0, x1, x2) = (x - h, x, x + h);
    let (y0, y1, y2) = (y - h, y, y + h);
    let t = |x: usize, y: usize| table[y * stride + x];
    let (t00, t10, t20) = (t(x0, y0), t(x1, y0), t(x2, y0));
    let (t01, t21) = (t(x0, y1), t(x2, y1));
    let (t02, t12, t22) = (t(x0, y2), t(x1, y2), t(x2, y2));
    // Right minus left half, bottom minus top half, in wrapping arithmetic: exact, since
    // the true values are far below 2³¹ in magnitude.
    let dx = t22
        .wrapping_sub(t12.wrapping_mul(2))
        .wrapping_sub(t20)
        .wrapping_add(t10.wrapping_mul(2))
        .wrapping_add(t02)
        .wrapping_sub(t00) as i32;
    let dy = t22
        .wrapping_sub(t02)
        .wrapping_sub(t21.wrapping_mul(2))
        .wrapping_add(t01.wrapping_mul(2))
        .wrapping_add(t20)
        .wrapping_sub(t00) as i32;
    (dx as f32, dy as f32)
}

/// [`haar_inside`] at the four corners (x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1) at
/// once (the bilinear descriptor's samples), the same values: each lookup reads two
/// adjacent table entries in two adjacent rows into the four lanes. The caller keeps
/// the block's footprint inside the image (x ≥ size/2, x + 1 + size/2 ≤ width, and the
/// same for y).
pub(crate) fn haar_quad_inside(
    table: &[u32],
    stride: usize,
    x: usize,
    y: usize,
    size: usize,
) -> ([f32; 4], [f32; 4]) {
    let h = size / 2;
    let (x0, x1, x2) = (x - h, x, x + h);
    let (y0, y1, y2) = (y - h, y, y + h);
    let t = |x: usize, y: usize| {
        let i = y * stride + x;
        let (a, b) = (&table[i..i + 2], &table[i + stride..i + stride + 2]);
        // Two's complement reinterpretation: the sums below wrap like haar_inside's.
        i32x4::new([a[0], a[1], b[0], b[1]].map(|v| v as i32))
    };
    let (t00, t10, t20) = (t(x0, y0), t(x1, y0), t(x2, y0));
    let (t01, t21) = (t(x0, y1), t(x2, y1));
    let (t02, t12, t22) = (t(x0, y2), t(x1, y2), t(x2, y2));
    let dx = t22 - (t12 + t12) - t20 + (t10 + t10) + t02 - t00;
    let dy = t22 - t02 - (t21 + t21) + (t01 + t01) + t20 - t00;
    (
        f32x4::from_i32x4(dx).to_array(),
        f32x4::from_i32x4(dy).to_array(),
    )
}

/// [`haar`] at the integer corner (x, y), through [`haar_inside`] when the wavelet's
/// footprint lies in the image (the same values, without the clipping): a keypoint near
/// the border has most of its samples inside.
pub(crate) fn haar_at(ii: &IntegralImage<'_>, x: f32, y: f32, size: usize) -> (f32, f32) {
    let h = (size / 2) as f32;
    if x - h >= 0.0 && y - h >= 0.0 && x + h <= ii.width() as f32 && y + h <= ii.height() as f32 {
        haar_inside(ii.table(), ii.width() + 1, x as usize, y as usize, size)
    } else {
        haar(ii, x as isize, y as isize, size as isize)
    }
}

/// The integer argument of [`haar`] that centres the wavelet on the continuous position
/// `p` (pixel centres at integers): round(p + ½), so that rotated and mirrored images
/// sample the same wavelets.
pub(crate) fn corner_of(p: f32) -> f32 {
    libm::floorf(p + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ImageView;

    #[test]
    fn row_kernel_matches_clipped_responses() {
        let (w, h) = (64usize, 48usize);
        let img: Vec<u8> = (0..w * h)
            .map(|i| ((i * 37 + i / w * 11) % 251) as u8)
            .collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
        let ii = IntegralImage::compute(&view, &mut table).unwrap();
        for (size, step) in [(9usize, 1usize), (15, 1), (27, 2), (21, 3)] {
            let kernel = Kernel::new(size, w + 1);
            let half = (size - 1) / 2;
            let y = 20;
            let xs: Vec<usize> = (half..w - half).step_by(step).collect();
            let mut out = vec![0.0f32; xs.len()];
            kernel.row(ii.table(), y * (w + 1) + xs[0], step, &mut out);
            for (x, v) in xs.iter().zip(&out) {
                let (dxx, dyy, dxy) = responses(&ii, *x as isize, y as isize, size);
                let expected = determinant(dxx, dyy, dxy);
                assert!(
                    (v - expected).abs() <= 1e-3 * expected.abs().max(1.0),
                    "{size} {x}: {v} vs {expected}"
                );
                assert_eq!(*v, kernel.determinant(ii.table(), y * (w + 1) + x));
            }
        }
    }
}
