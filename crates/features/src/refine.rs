//! Sub-pixel corner refinement by gradient orthogonality (Förstner 1987; the method of
//! OpenCV's `cornerSubPix`): the corner q is the point every image gradient in the window
//! points at or away from, gᵢᵀ (pᵢ − q) = 0, solved by weighted least squares and iterated.
//! Unbiased for X-junctions (checkerboard saddles: within 0.1 px on anti-aliased images, where
//! a quadratic fit of the Harris response is off by up to half a pixel); L-corners keep a
//! bias of up to ~0.4 px from the pixels at the apex.

use crate::ImageError;
use crate::ImageView;

/// Refinement settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineConfig {
    /// Half size of the window, pixels (default 5: an 11 × 11 window).
    pub radius: usize,
    /// Iteration cap (default 10).
    pub max_iterations: usize,
    /// Stop when the update is below this, pixels (default 0.01).
    pub epsilon: f32,
}

impl Default for RefineConfig {
    fn default() -> Self {
        RefineConfig {
            radius: 5,
            max_iterations: 10,
            epsilon: 0.01,
        }
    }
}

/// Refines the corner near (`x`, `y`) in `image`. Returns `None` when the window has no
/// two independent gradient directions (a flat patch or a straight edge), or when the
/// estimate leaves the window.
///
/// ```
/// use relais_features::{refine_corner, ImageView, RefineConfig};
/// // A checkerboard saddle at (10.5, 10.5): the pixel edges fall between 10 and 11.
/// let img: Vec<u8> = (0..22 * 22)
///     .map(|i| if ((i % 22) < 11) == ((i / 22) < 11) { 200 } else { 40 })
///     .collect();
/// let view = ImageView::new(&img, 22, 22, 22)?;
/// let (x, y) = refine_corner(&view, 9.0, 12.0, &RefineConfig::default())?.unwrap();
/// assert!((x - 10.5).abs() < 0.02 && (y - 10.5).abs() < 0.02);
/// # Ok::<(), relais_features::ImageError>(())
/// ```
///
/// # Errors
/// [`ImageError::InvalidParameter`] for a non-finite start, a zero radius or epsilon ≤ 0;
/// [`ImageError::OutsideImage`] when the window does not fit in the image.
pub fn refine_corner(
    image: &ImageView<'_, u8>,
    x: f32,
    y: f32,
    config: &RefineConfig,
) -> Result<Option<(f32, f32)>, ImageError> {
    if !x.is_finite() || !y.is_finite() || config.radius == 0 || !(config.epsilon > 0.0) {
        return Err(ImageError::InvalidParameter);
    }
    let r = config.radius as i64;
    let (w, h) = (image.width() as i64, image.height() as i64);
    let (start_x, start_y) = (x, y);
    let (mut qx, mut qy) = (x, y);
    let half = 0.5 * config.radius as f32;
    let sigma2 = (half * half).max(0.25);
    for _ in 0..config.max_iterations {
        let (cx, cy) = (libm::roundf(qx) as i64, libm::roundf(qy) as i64);
        if cx - r - 1 < 0 || cy - r - 1 < 0 || cx + r + 1 >= w || cy + r + 1 >= h {
            return Err(ImageError::OutsideImage);
        }
        let px = |x: i64, y: i64| f32::from(image.get_clamped(x as isize, y as isize));
        let (mut a, mut b, mut c, mut bx, mut by) = (0f32, 0f32, 0f32, 0f32, 0f32);
        for j in -r..=r {
            for i in -r..=r {
                let (x, y) = (cx + i, cy + j);
                let gx = 0.5 * (px(x + 1, y) - px(x - 1, y));
                let gy = 0.5 * (px(x, y + 1) - px(x, y - 1));
                let (dx, dy) = (x as f32 - qx, y as f32 - qy);
                let wgt = libm::expf(-(dx * dx + dy * dy) / (2.0 * sigma2));
                let (gxx, gxy, gyy) = (gx * gx * wgt, gx * gy * wgt, gy * gy * wgt);
                a += gxx;
                b += gxy;
                c += gyy;
                bx += gxx * x as f32 + gxy * y as f32;
                by += gxy * x as f32 + gyy * y as f32;
            }
        }
        let det = a * c - b * b;
        if !(det > 1e-6 * (a + c) * (a + c)) || !(a + c > 0.0) {
            return Ok(None);
        }
        let nx = (c * bx - b * by) / det;
        let ny = (a * by - b * bx) / det;
        let step = libm::hypotf(nx - qx, ny - qy);
        (qx, qy) = (nx, ny);
        if libm::hypotf(qx - start_x, qy - start_y) > config.radius as f32 {
            return Ok(None);
        }
        if step < config.epsilon {
            break;
        }
    }
    Ok(Some((qx, qy)))
}
