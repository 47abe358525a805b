//! SURF (Bay, Ess, Tuytelaars & Van Gool, "Speeded-Up Robust Features", CVIU 110(3), 2008),
//! written from the paper: the Fast-Hessian detector on an integral image, the dominant
//! orientation from Haar wavelet responses, and the 64-D descriptor (and upright U-SURF).

mod descriptor;
mod detect;
mod hessian;
mod orientation;

pub use descriptor::{describe, describe_with, Descriptor, Sampling, DESCRIPTOR_LEN};
pub use detect::{detect, detect_in_zones};
pub use orientation::orientation;

use crate::ImageError;

/// A SURF interest point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    /// x, pixels (sub-pixel).
    pub x: f32,
    /// y, pixels (sub-pixel).
    pub y: f32,
    /// Scale s = 1.2 · L / 9 for a filter of size L (the σ of the approximated Gaussian).
    pub scale: f32,
    /// Dominant orientation, radians (0 for upright features).
    pub angle: f32,
    /// Determinant-of-Hessian response.
    pub response: f32,
    /// Sign of the Laplacian (trace of the Hessian): bright blob on dark (false) or dark on
    /// bright (true); matching may skip pairs of different sign.
    pub dark_blob: bool,
}

/// Detector settings (SPEC §3 init and §5 re-initialisation use the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SurfConfig {
    /// Threshold on the Hessian determinant, for 8-bit intensities (default 400, the
    /// customary OpenCV setting).
    pub threshold: f32,
    /// Number of octaves (default 4).
    pub octaves: usize,
    /// Sampling step of the first octave, pixels (default 1; it doubles per octave).
    pub initial_step: usize,
    /// Skip the orientation (U-SURF, Bay et al. §4.2: faster, not rotation invariant).
    pub upright: bool,
    /// Filter sizes per octave, 4 to [`MAX_LAYERS`] (default 4: two detection scales per
    /// octave, as in Bay et al.). 5 detects three scales per octave, as many as OpenCV's
    /// `nOctaveLayers = 3`, but on Bay et al.'s sizes, whose octaves overlap: the sizes 27,
    /// 51, 99, … are detected in two octaves, at two sampling steps. On Mikolajczyk &
    /// Schmid's protocol (docs/features.md) it scores within about 0.01 of 4 layers
    /// (ahead on five transform families, behind on viewpoint), for about a third more
    /// time; a position-only count that credits a blob found twice put it further ahead
    /// (docs/benchmarks.md).
    pub layers: usize,
}

impl Default for SurfConfig {
    fn default() -> Self {
        SurfConfig {
            threshold: 400.0,
            octaves: 4,
            initial_step: 1,
            upright: false,
            layers: 4,
        }
    }
}

/// Most filter sizes per octave ([`SurfConfig::layers`]). With the default four: 9, 15,
/// 21, 27; 15, 27, 39, 51; …
pub const MAX_LAYERS: usize = 6;
/// Most octaves supported.
pub const MAX_OCTAVES: usize = 6;

impl SurfConfig {
    /// Sets the threshold.
    #[must_use]
    pub fn with_threshold(mut self, threshold: f32) -> Self {
        self.threshold = threshold;
        self
    }

    /// Sets upright (U-SURF) mode.
    #[must_use]
    pub fn with_upright(mut self, upright: bool) -> Self {
        self.upright = upright;
        self
    }

    /// Sets the number of octaves.
    #[must_use]
    pub fn with_octaves(mut self, octaves: usize) -> Self {
        self.octaves = octaves;
        self
    }

    /// Sets the number of filter sizes per octave.
    #[must_use]
    pub fn with_layers(mut self, layers: usize) -> Self {
        self.layers = layers;
        self
    }

    /// Response buffer (f32 elements) the detector needs for a `width × height` image:
    /// the layers of the first octave (later octaves reuse it).
    pub fn buffer_len(&self, width: usize, height: usize) -> usize {
        // Saturates at `usize::MAX` for impossible sizes (no buffer is that long).
        let step = self.initial_step.max(1);
        width
            .div_ceil(step)
            .saturating_mul(height.div_ceil(step))
            .saturating_mul(self.layers.clamp(1, MAX_LAYERS))
    }

    pub(crate) fn validate(&self) -> Result<(), ImageError> {
        let ok = self.threshold.is_finite()
            && self.threshold >= 0.0
            && (1..=MAX_OCTAVES).contains(&self.octaves)
            && (4..=MAX_LAYERS).contains(&self.layers)
            && (1..=8).contains(&self.initial_step);
        ok.then_some(()).ok_or(ImageError::InvalidParameter)
    }
}

/// Filter size L of interval `i` in octave `o` (both from 0): 3 (2^(o+1) (i+1) + 1).
pub(crate) fn filter_size(octave: usize, interval: usize) -> usize {
    3 * ((1 << (octave + 1)) * (interval + 1) + 1)
}
