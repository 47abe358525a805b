use core::fmt;
use relais_image::ImageError;

/// Why a pyramid could not be built or a tracking call was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum KltError {
    /// The image (view or buffer) is unusable.
    Image(ImageError),
    /// The level count is zero or above [`crate::MAX_LEVELS`].
    InvalidLevels {
        /// The count asked for.
        levels: usize,
    },
    /// The window side is even, below 3 or above [`crate::MAX_WINDOW`].
    InvalidWindow {
        /// The side asked for.
        window: usize,
    },
    /// The caller's pyramid buffer is too short.
    BufferTooSmall {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        got: usize,
    },
    /// The two pyramids differ in image size or level count.
    PyramidMismatch,
    /// Points, hints and outputs differ in length.
    LengthMismatch,
    /// A point or hint has a NaN or infinite coordinate.
    InvalidPoint {
        /// Its index in the input.
        index: usize,
    },
    /// A setting is NaN, negative or out of its range.
    InvalidParameter,
}

impl From<ImageError> for KltError {
    fn from(e: ImageError) -> Self {
        KltError::Image(e)
    }
}

impl fmt::Display for KltError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KltError::Image(e) => write!(f, "image: {e}"),
            KltError::InvalidLevels { levels } => {
                write!(
                    f,
                    "{levels} pyramid levels (1 to {} allowed)",
                    crate::MAX_LEVELS
                )
            }
            KltError::InvalidWindow { window } => write!(
                f,
                "window side {window} (odd, 3 to {} allowed)",
                crate::MAX_WINDOW
            ),
            KltError::BufferTooSmall { needed, got } => {
                write!(f, "pyramid buffer holds {got} elements, {needed} needed")
            }
            KltError::PyramidMismatch => {
                write!(f, "the pyramids differ in image size or level count")
            }
            KltError::LengthMismatch => write!(f, "points, hints and outputs differ in length"),
            KltError::InvalidPoint { index } => {
                write!(f, "point {index} has a non-finite coordinate")
            }
            KltError::InvalidParameter => write!(f, "invalid tracker setting"),
        }
    }
}

impl core::error::Error for KltError {}
