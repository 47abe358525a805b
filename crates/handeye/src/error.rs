use core::fmt;

/// Why a calibration could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CalibError {
    /// Fewer inputs than the method needs.
    NotEnoughData {
        /// Inputs given.
        got: usize,
        /// Inputs needed.
        needed: usize,
    },
    /// The two input lists differ in length.
    LengthMismatch,
    /// An input is NaN, infinite, a matrix that is not a rotation, or so large that the
    /// result overflows.
    InvalidInput,
    /// The motions do not constrain the solution: all rotation axes (or vertical
    /// directions) parallel or coplanar as the method requires, no rotation at all, or
    /// collinear / too short point tracks.
    Degenerate,
}

impl fmt::Display for CalibError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibError::NotEnoughData { got, needed } => {
                write!(f, "{got} inputs, at least {needed} needed")
            }
            CalibError::LengthMismatch => write!(f, "the input lists differ in length"),
            CalibError::InvalidInput => write!(f, "an input is not finite or not a rotation"),
            CalibError::Degenerate => write!(
                f,
                "degenerate data: the motions (axes, vertical directions or point tracks) do not constrain the solution"
            ),
        }
    }
}

impl core::error::Error for CalibError {}
