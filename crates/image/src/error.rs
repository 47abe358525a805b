use core::fmt;

/// Bad image input or buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ImageError {
    /// Zero width or height.
    Empty,
    /// The stride is smaller than the width.
    StrideTooSmall {
        /// The stride given.
        stride: usize,
        /// The image width.
        width: usize,
    },
    /// The pixel buffer (or a caller-provided work buffer) is too short.
    BufferTooSmall {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        got: usize,
    },
    /// Two images (or an image and a buffer) have different sizes.
    SizeMismatch,
    /// A window or zone lies (partly) outside the image, or has no extent.
    OutsideImage,
    /// A parameter is NaN, infinite or out of its range.
    InvalidParameter,
    /// A dimension overflows `usize` arithmetic (or the integral image's u32 sums).
    TooLarge,
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImageError::Empty => write!(f, "image has zero width or height"),
            ImageError::StrideTooSmall { stride, width } => {
                write!(f, "stride {stride} is smaller than the width {width}")
            }
            ImageError::BufferTooSmall { needed, got } => {
                write!(f, "buffer holds {got} elements, {needed} needed")
            }
            ImageError::SizeMismatch => write!(f, "image sizes differ"),
            ImageError::OutsideImage => write!(f, "window lies outside the image"),
            ImageError::InvalidParameter => write!(f, "invalid parameter"),
            ImageError::TooLarge => write!(f, "image too large"),
        }
    }
}

impl core::error::Error for ImageError {}
