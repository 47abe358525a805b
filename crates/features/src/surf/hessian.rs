//! Box-filter approximations of the second derivatives of a Gaussian (Bay et al. §3.1)
//! for a filter of size L = 3l (l the lobe), centred on a pixel.

use crate::IntegralImage;

/// (Dxx, Dyy, Dxy) normalised by the filter area L², at integer (x, y).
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
    let inv_area = 1.0 / (size * size) as f32;
    (
        dxx as f32 * inv_area,
        dyy as f32 * inv_area,
        dxy as f32 * inv_area,
    )
}

/// det of the approximated Hessian with Bay's relative weight 0.9 on Dxy.
pub(crate) fn determinant(dxx: f32, dyy: f32, dxy: f32) -> f32 {
    dxx * dyy - 0.81 * dxy * dxy
}

/// Haar wavelet responses (dx, dy) of side `size` (even, ≥ 2) centred at (x, y): right
/// minus left half, bottom minus top half.
pub(crate) fn haar(ii: &IntegralImage<'_>, x: isize, y: isize, size: isize) -> (f32, f32) {
    let h = size / 2;
    let b = |x0: isize, y0: isize, x1: isize, y1: isize| ii.box_sum(x + x0, y + y0, x + x1, y + y1);
    let dx = b(0, -h, h, h) - b(-h, -h, 0, h);
    let dy = b(-h, 0, h, h) - b(-h, -h, h, 0);
    (dx as f32, dy as f32)
}
