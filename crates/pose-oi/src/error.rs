use core::fmt;

/// Bad input to a pose solver. ("No pose" is `Ok(None)` where a solver can find none.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PoseError {
    /// Fewer correspondences than the solver needs.
    TooFewPoints {
        /// Correspondences needed.
        needed: usize,
        /// Correspondences given.
        got: usize,
    },
    /// More correspondences than the solver's fixed capacity.
    TooManyPoints {
        /// The capacity.
        max: usize,
        /// Correspondences given.
        got: usize,
    },
    /// The 3D and 2D slices (or the mask) have different lengths.
    LengthMismatch,
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// The 3D points are all on one line (or coincide): the pose is not determined.
    Collinear,
    /// Two correspondences share the same 3D point.
    DuplicatePoints,
    /// The pose puts points on or behind the image plane (a given start pose, or the only
    /// solution found).
    BehindCamera,
    /// An invalid configuration value (tolerance, iteration cap, threshold).
    InvalidConfig,
}

impl fmt::Display for PoseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PoseError::TooFewPoints { needed, got } => {
                write!(f, "{got} correspondences given, {needed} needed")
            }
            PoseError::TooManyPoints { max, got } => {
                write!(f, "{got} correspondences given, at most {max} supported")
            }
            PoseError::LengthMismatch => write!(f, "input slices have different lengths"),
            PoseError::NonFinite => write!(f, "coordinate is NaN or infinite"),
            PoseError::Collinear => write!(f, "3D points are collinear"),
            PoseError::DuplicatePoints => write!(f, "a 3D point appears twice"),
            PoseError::BehindCamera => write!(f, "points lie behind the camera"),
            PoseError::InvalidConfig => write!(f, "invalid configuration"),
        }
    }
}

impl core::error::Error for PoseError {}
