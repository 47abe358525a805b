//! 3×3 derivative filters (Sobel; Scharr for better rotational symmetry), normalised so
//! the response to a unit ramp is 1 per pixel.

use crate::ImageView;

/// Which 3×3 derivative filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Gradient {
    /// Sobel: smoothing [1 2 1] / 8.
    Sobel,
    /// Scharr: smoothing [3 10 3] / 32.
    Scharr,
}

impl Gradient {
    fn weights(self) -> (f32, f32) {
        match self {
            Gradient::Sobel => (1.0 / 8.0, 2.0 / 8.0),
            Gradient::Scharr => (3.0 / 32.0, 10.0 / 32.0),
        }
    }

    /// (∂I/∂x, ∂I/∂y) at an interior or border pixel (border replicated).
    pub(crate) fn at(self, image: &ImageView<'_, u8>, x: usize, y: usize) -> (f32, f32) {
        let (a, b) = self.weights();
        let (x, y) = (x as isize, y as isize);
        let p = |dx: isize, dy: isize| f32::from(image.get_clamped(x + dx, y + dy));
        let gx = a * (p(1, -1) - p(-1, -1)) + b * (p(1, 0) - p(-1, 0)) + a * (p(1, 1) - p(-1, 1));
        let gy = a * (p(-1, 1) - p(-1, -1)) + b * (p(0, 1) - p(0, -1)) + a * (p(1, 1) - p(1, -1));
        (gx, gy)
    }
}
