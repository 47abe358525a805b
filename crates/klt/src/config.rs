//! The tracker's settings and its per-point outcome.

use crate::window::MAX_WINDOW;
use crate::KltError;

/// The window's geometric model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Motion {
    /// The window translates (the classic tracker; fastest).
    Translation,
    /// The window deforms affinely, x′ = p + d + (I + A)(x − p): follows rotation,
    /// scale and shear of the patch (Shi & Tomasi 1994). A window grown to about one and a
    /// half times its side on level 0 (21 × 21; less for wider ones) is no longer
    /// followed: its iterations stop and the point is [`Status::LargeResidual`].
    Affine,
}

/// Tracker settings. Pixels are level-0 pixels, grey levels those of the input images.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct KltConfig {
    /// Window side, odd, 3 to [`MAX_WINDOW`] (default 21). With the translation model the
    /// levels between the top one and level 0 use at most 15, enough to refine an
    /// estimate the level above has brought within reach.
    pub window: usize,
    /// Gauss–Newton iterations per level at most (default 30).
    pub max_iterations: u32,
    /// Stop level 0 when the update is below this, pixels (default 0.01); the levels above
    /// stop at the larger of this and 0.05 px of their own (0.2 px for the translation
    /// model's levels between the top one and level 0), since they only seed the level
    /// below. The translation model's level 0 iterates on bilinear windows to the larger
    /// of this and 0.1 px, then one Gauss–Newton step on cardinal-spline windows, more
    /// accurate than further bilinear ones, gives the position.
    pub epsilon: f32,
    /// Smallest eigenvalue of the window's mean gradient structure tensor (the mean over
    /// the window's pixels inside the image), (grey level / pixel)², below which the
    /// point is untrackable (default 0.1, which is OpenCV's `minEigThreshold` 1e-4 in
    /// its fixed-point scale). The gradients are the five-point derivative's on level 0
    /// of the translation model, Scharr's with the affine or photometric model.
    pub min_eigenvalue: f32,
    /// Mean absolute residual over the final window (its pixels inside the image), grey
    /// levels, above which the point is reported lost (default 40).
    pub max_residual: f32,
    /// Window model (default translation).
    pub motion: Motion,
    /// Estimate a gain and a bias per window, J ≈ α I + β, so the tracker survives
    /// brightness and gamma changes (default off).
    pub photometric: bool,
    /// Track back from the result to the start and reject the point when it returns
    /// farther than this, pixels (default off).
    pub fb_threshold: Option<f32>,
    /// Give doubtful points a second search started from their neighbours' motion: the
    /// median displacement (beyond their hints) of the [`CONSENSUS_MIN`] nearest points
    /// tracked with an ordinary residual (default on). Doubtful are the points lost out
    /// of the image or to a large residual, and the tracked ones whose residual is more
    /// than three times the median residual of all tracked points. A point whose coarse
    /// levels went astray — a window half over the image edge, grass — is found again
    /// when its neighbours moved alike, as they do under camera motion. The search runs
    /// from level 1 down, then from the top level; its result replaces the first only
    /// when it passes the same tests as any other, has a residual within three times the
    /// median and, for a tracked point, a smaller one than before. A forward–backward
    /// mismatch is not searched again: the check's verdict stands (searching those again
    /// let occluded model points back into the replay's poses), nor is a point lost out
    /// of the image that its neighbours' motion carries out of it too (it left the
    /// view). Needs [`CONSENSUS_MIN`]
    /// tracked points, and a neighbours' median of at least 1 pixel (else the search
    /// would start where the first did). Costs at most two more searches per doubtful
    /// point, and a scan of the points for its neighbours.
    pub consensus_retry: bool,
}

/// Fewest points tracked in the first pass for [`KltConfig::consensus_retry`], and the
/// neighbours whose motion a second search starts from.
pub const CONSENSUS_MIN: usize = 8;

impl Default for KltConfig {
    fn default() -> Self {
        KltConfig {
            window: 21,
            max_iterations: 30,
            epsilon: 0.01,
            min_eigenvalue: 0.1,
            max_residual: 40.0,
            motion: Motion::Translation,
            photometric: false,
            fb_threshold: None,
            consensus_retry: true,
        }
    }
}

impl KltConfig {
    pub(crate) fn validate(&self) -> Result<(), KltError> {
        if self.window < 3 || self.window > MAX_WINDOW || self.window % 2 == 0 {
            return Err(KltError::InvalidWindow {
                window: self.window,
            });
        }
        let fb_ok = self.fb_threshold.is_none_or(|t| t.is_finite() && t > 0.0);
        let ok = self.epsilon.is_finite()
            && self.epsilon > 0.0
            && self.min_eigenvalue.is_finite()
            && self.min_eigenvalue >= 0.0
            && !self.max_residual.is_nan()
            && self.max_residual > 0.0
            && self.max_iterations > 0
            && fb_ok;
        if ok {
            Ok(())
        } else {
            Err(KltError::InvalidParameter)
        }
    }
}

/// Outcome of one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Status {
    /// Found in the next image.
    Tracked,
    /// The point, its estimate or its window left the image.
    OutOfImage,
    /// The window's gradients are too weak or one-dimensional (smallest eigenvalue
    /// below [`KltConfig::min_eigenvalue`]).
    LowTexture,
    /// The final window differs too much (above [`KltConfig::max_residual`]).
    LargeResidual,
    /// Tracking back did not return to the start (above [`KltConfig::fb_threshold`]).
    FbMismatch,
}

impl Status {
    /// The snake-case name (`tracked`, `out_of_image`, `low_texture`, `large_residual`,
    /// `fb_mismatch`).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Tracked => "tracked",
            Status::OutOfImage => "out_of_image",
            Status::LowTexture => "low_texture",
            Status::LargeResidual => "large_residual",
            Status::FbMismatch => "fb_mismatch",
        }
    }
}

/// One tracked point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Position in the next image, pixels (the last estimate when not tracked).
    pub x: f32,
    /// Position in the next image, pixels.
    pub y: f32,
    /// Outcome.
    pub status: Status,
    /// Mean absolute residual over the final window's pixels inside the image, grey
    /// levels (after the gain/bias correction when it is on); `None` when no final window
    /// was compared.
    pub error: Option<f32>,
}

impl Default for Track {
    fn default() -> Self {
        Track {
            x: 0.0,
            y: 0.0,
            status: Status::OutOfImage,
            error: None,
        }
    }
}
