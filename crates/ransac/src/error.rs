use core::fmt;

/// Bad input to [`crate::ransac`]. ("No consensus" is not an error: `Ok(None)`.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// Fewer data than the minimal sample.
    TooFewData {
        /// The estimator's sample size.
        needed: usize,
        /// The number of data.
        got: usize,
    },
    /// The inlier mask is shorter than the data.
    MaskTooShort {
        /// The number of data.
        needed: usize,
        /// The mask's length.
        got: usize,
    },
    /// The estimator's sample size is 0 or above [`crate::MAX_SAMPLE_SIZE`].
    UnsupportedSampleSize {
        /// The estimator's sample size.
        sample_size: usize,
    },
    /// A configuration value is out of range (threshold not positive and finite,
    /// confidence outside (0, 1), zero iteration cap, or min above max iterations).
    InvalidConfig,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::TooFewData { needed, got } => {
                write!(f, "{got} data given, a minimal sample needs {needed}")
            }
            Error::MaskTooShort { needed, got } => {
                write!(f, "inlier mask holds {got} entries, {needed} data")
            }
            Error::UnsupportedSampleSize { sample_size } => write!(
                f,
                "sample size {sample_size} outside 1..={}",
                crate::MAX_SAMPLE_SIZE
            ),
            Error::InvalidConfig => write!(f, "invalid RANSAC configuration"),
        }
    }
}

impl core::error::Error for Error {}
