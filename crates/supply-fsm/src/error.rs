//! Why a supervisor could not be made.

/// Why a supervisor could not be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FsmError {
    /// A setting is not finite or out of its range.
    InvalidConfig {
        /// The setting, as its field is named in [`crate::SupervisorConfig`]
        /// (`validation.…` for [`crate::ValidationConfig`]'s, `errors` for the
        /// assistance error model's).
        field: &'static str,
    },
}

impl core::fmt::Display for FsmError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FsmError::InvalidConfig { field } => {
                write!(
                    f,
                    "invalid supervisor configuration: {field} is out of range"
                )
            }
        }
    }
}

impl core::error::Error for FsmError {}
