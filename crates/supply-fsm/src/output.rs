//! What goes into the supervisor besides vision (GPS fixes) and what comes out of each
//! frame.

use nalgebra::{Matrix2, Vector2};
use relais_camera_model::Pose;

use crate::state::{State, Transition};
use crate::validation::Rejection;

/// A GPS fix mapped into W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Time of the fix (already corrected for latency by the caller), s.
    pub t: f64,
    /// Position, W x, y, m.
    pub xy: Vector2<f64>,
    /// The receiver's horizontal covariance in W, m² (GST or HDOP), if any.
    pub covariance: Option<Matrix2<f64>>,
}

/// Where the output pose comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Source {
    /// A validated vision pose.
    Vision,
    /// The corrected assistance pose (GPS + IMU).
    Assistance,
    /// The last output pose, held (no assistance available).
    Hold,
    /// Nothing yet (before the first pose).
    None,
}

impl Source {
    /// Name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            Source::Vision => "vision",
            Source::Assistance => "assistance",
            Source::Hold => "hold",
            Source::None => "none",
        }
    }
}

/// A transition taken, with its reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionRecord {
    /// Time, s.
    pub t: f64,
    /// From.
    pub from: State,
    /// To.
    pub to: State,
    /// Which.
    pub transition: Transition,
    /// The rejection behind a (2), or the last one behind a (7).
    pub rejection: Option<Rejection>,
}

/// The result of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Time, s.
    pub t: f64,
    /// State after the frame.
    pub state: State,
    /// The pose to display (R_CW, t_CW).
    pub pose: Option<Pose>,
    /// Its source.
    pub source: Source,
    /// The assistance pose of this frame (for logs and plots), if available.
    pub assistance: Option<Pose>,
    /// The transition taken during the frame.
    pub transition: Option<TransitionRecord>,
    /// Why the frame's vision result was rejected, if it was.
    pub rejection: Option<Rejection>,
    /// The vision pose was kept although the GPS disagreed (GPS outlier).
    pub gps_outlier: bool,
}
