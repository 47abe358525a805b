use core::fmt;

/// Why a Gaussian-process operation was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpError {
    /// A kernel setting is NaN, infinite, or not positive where it must be.
    InvalidKernel,
    /// A sample or query has a NaN or infinite coordinate.
    NonFinite,
    /// The window holds no sample.
    Empty,
    /// The kernel matrix stays singular even with the largest jitter tried.
    Singular,
    /// Hyper-parameter fitting applies to stationary kernels only.
    NotFittable,
    /// The result overflows f64: outputs too large for the kernel matrix's conditioning.
    Overflow,
}

impl fmt::Display for GpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match self {
            GpError::InvalidKernel => {
                "kernel variance, length scales and noise must be finite, variance and length scales positive, noise and jitter non-negative"
            }
            GpError::NonFinite => "a sample or query is NaN or infinite",
            GpError::Empty => "the training window is empty",
            GpError::Singular => "the kernel matrix is singular even with added jitter",
            GpError::NotFittable => "only stationary kernels have hyper-parameters to fit",
            GpError::Overflow => "the result overflows (outputs too large for the kernel matrix)",
        };
        f.write_str(text)
    }
}

impl core::error::Error for GpError {}
