use core::fmt;

/// Why a camera could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CameraError {
    /// A parameter is NaN or infinite.
    NonFinite,
    /// A focal length is zero or negative (pixels).
    NonPositiveFocal,
    /// The image has zero width or height.
    EmptyImage,
}

/// Why a camera-frame point has no pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ProjectError {
    /// The point has NaN or infinite coordinates.
    NonFinite,
    /// The point is on or behind the image plane (Z ≤ 0 in the camera frame).
    BehindCamera,
    /// The point is so far off-axis that the distortion polynomial folds back on itself
    /// (beyond [`crate::Distortion::max_radius`]): its pixel would be meaningless.
    OutsideDistortionDomain,
}

/// Why a pixel has no ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum UnprojectError {
    /// The pixel has NaN or infinite coordinates.
    NonFinite,
    /// The iterative undistortion did not reach 1e-10 px within its iteration cap.
    NotConverged,
    /// The pixel lies where the distortion model cannot be inverted.
    OutsideDistortionDomain,
}

/// Why a camera could not be calibrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Fewer correspondences than [`crate::MIN_CALIBRATION_POINTS`].
    TooFewPoints {
        /// Number of correspondences given.
        got: usize,
    },
    /// The 3D and 2D slices have different lengths.
    LengthMismatch {
        /// Number of 3D points.
        points: usize,
        /// Number of pixels.
        pixels: usize,
    },
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// The 3D points are (nearly) coplanar or collinear: a linear calibration needs a
    /// non-planar target.
    Coplanar,
    /// The linear system has no unique solution (degenerate configuration).
    Degenerate,
    /// The projection matrix puts the points behind the camera (mirrored data).
    BehindCamera,
}

macro_rules! display {
    ($ty:ty { $($variant:pat => $text:expr),* $(,)? }) => {
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                match self { $($variant => write!(f, "{}", $text)),* }
            }
        }
        impl core::error::Error for $ty {}
    };
}

display!(CameraError {
    CameraError::NonFinite => "camera parameter is NaN or infinite",
    CameraError::NonPositiveFocal => "focal length must be positive",
    CameraError::EmptyImage => "image size must be non-zero",
});

display!(ProjectError {
    ProjectError::NonFinite => "point is NaN or infinite",
    ProjectError::BehindCamera => "point is behind the camera",
    ProjectError::OutsideDistortionDomain => "point is outside the distortion model's domain",
});

display!(UnprojectError {
    UnprojectError::NonFinite => "pixel is NaN or infinite",
    UnprojectError::NotConverged => "undistortion did not converge to 1e-10 px",
    UnprojectError::OutsideDistortionDomain => "pixel is outside the distortion model's domain",
});

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationError::TooFewPoints { got } => write!(
                f,
                "{got} correspondences given, at least {} needed",
                crate::MIN_CALIBRATION_POINTS
            ),
            CalibrationError::LengthMismatch { points, pixels } => {
                write!(f, "{points} 3D points but {pixels} pixels")
            }
            CalibrationError::NonFinite => write!(f, "coordinate is NaN or infinite"),
            CalibrationError::Coplanar => write!(f, "3D points are coplanar or collinear"),
            CalibrationError::Degenerate => write!(f, "degenerate configuration"),
            CalibrationError::BehindCamera => write!(f, "points project from behind the camera"),
        }
    }
}

impl core::error::Error for CalibrationError {}
