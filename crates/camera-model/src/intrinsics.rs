use crate::CameraError;
use nalgebra::{Matrix3, Vector2};

/// Pinhole intrinsics, pixels: `u = fx·x + skew·y + cx`, `v = fy·y + cy` for a normalised
/// (distorted) image point `(x, y)`; the pixel origin is the top-left corner, u to the
/// right, v down (OpenCV's convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Skew, pixels (0 for square-axis sensors).
    pub skew: f64,
}

impl Intrinsics {
    /// Validated intrinsics.
    ///
    /// # Errors
    /// [`CameraError::NonFinite`], [`CameraError::NonPositiveFocal`].
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, skew: f64) -> Result<Self, CameraError> {
        let k = Intrinsics {
            fx,
            fy,
            cx,
            cy,
            skew,
        };
        k.validate()?;
        Ok(k)
    }

    pub(crate) fn validate(&self) -> Result<(), CameraError> {
        if ![self.fx, self.fy, self.cx, self.cy, self.skew]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(CameraError::NonFinite);
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(CameraError::NonPositiveFocal);
        }
        Ok(())
    }

    /// The calibration matrix K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]].
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0,
        )
    }

    /// Pixel of a normalised image point.
    pub fn to_pixel(&self, normalised: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            self.fx * normalised.x + self.skew * normalised.y + self.cx,
            self.fy * normalised.y + self.cy,
        )
    }

    /// Normalised image point of a pixel (inverse of [`Intrinsics::to_pixel`]).
    pub fn to_normalised(&self, pixel: &Vector2<f64>) -> Vector2<f64> {
        let y = (pixel.y - self.cy) / self.fy;
        Vector2::new((pixel.x - self.cx - self.skew * y) / self.fx, y)
    }
}
