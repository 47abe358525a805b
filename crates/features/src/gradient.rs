//! 3×3 derivative filters (Sobel; Scharr for better rotational symmetry), normalised so
//! the response to a unit ramp is 1 per pixel.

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
    pub(crate) fn weights(self) -> (f32, f32) {
        match self {
            Gradient::Sobel => (1.0 / 8.0, 2.0 / 8.0),
            Gradient::Scharr => (3.0 / 32.0, 10.0 / 32.0),
        }
    }
}
