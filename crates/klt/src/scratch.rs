//! The buffers the tracker reuses from point to point.

use crate::interpolate::CUBIC_SCRATCH;
use crate::level0::{Level0Patch, MARGIN};
use crate::weights::gaussian_weights;
use crate::window::{MAX_STRIDE, MAX_WINDOW, PATCH, WIN};

/// Pixels of the copies of level 0: the template's patch with its ring (stride + 2 wide)
/// and the bicubic taps around it (+ 3); the final spline step's taps around the moved
/// window (stride + 5) with [`MARGIN`] to spare on every side. The affine model's
/// deformed windows fit while they grow their window by no more than about half
/// (a 21 × 21 one), beyond which its steps stop (see `window_reach`).
pub(crate) const PREV0: usize = (MAX_STRIDE + 5) * (MAX_WINDOW + 5);
pub(crate) const NEXT0: usize = (MAX_STRIDE + 5 + 2 * MARGIN) * (MAX_WINDOW + 5 + 2 * MARGIN);

/// The tracker's working memory, reused from point to point and from call to call: the
/// window buffers (rows padded to whole lanes, stride `n.next_multiple_of(LANES)`,
/// the gradients zero in the padding, so the per-pixel loops run on whole vectors), the
/// translation model's level-0 window weights and the copies of level 0.
///
/// It holds [`KltScratch::BYTES`] bytes (about 45 KiB). `track` puts one on the stack
/// for each call; `track_with` borrows the caller's, which firmware
/// keeps in a `static` (`KltScratch::new` is `const`) so the stack holds only the
/// call's ordering and retry state (a few KiB: docs/benchmarks.md, "klt on a small
/// stack").
///
/// ```
/// use relais_klt::KltScratch;
/// let mut scratch = KltScratch::new();
/// assert!(KltScratch::BYTES > 40_000 && KltScratch::BYTES < 48_000);
/// # let _ = &mut scratch;
/// ```
pub struct KltScratch {
    pub(crate) template: TemplateBuffers,
    /// Level-0 pixels of the next image (the moved windows), copied from it.
    pub(crate) next0: Level0Patch<NEXT0>,
    pub(crate) work: WorkBuffers,
    /// The window side `work.weights` holds the weights of (0: none yet).
    weights_for: usize,
}

/// Where a level's template window is read from when it is not read in place.
pub(crate) struct TemplateBuffers {
    /// A sampled template with its one-pixel ring (stride + 2 wide).
    pub(crate) t: [f32; PATCH],
    /// Level-0 pixels of the previous image, copied from it (a pyramid stores no level 0
    /// with a border).
    pub(crate) prev0: Level0Patch<PREV0>,
}

/// The buffers the Gauss–Newton iterations write.
pub(crate) struct WorkBuffers {
    pub(crate) gx: [f32; WIN],
    pub(crate) gy: [f32; WIN],
    /// Moved window, or T − J.
    pub(crate) j: [f32; WIN],
    pub(crate) cubic: [f32; CUBIC_SCRATCH],
    /// The translation model's level-0 window weights (`weights.rs`), and the gradients
    /// times them.
    pub(crate) weights: [f32; WIN],
    pub(crate) wgx: [f32; WIN],
    pub(crate) wgy: [f32; WIN],
}

impl KltScratch {
    /// Its size in bytes.
    pub const BYTES: usize = core::mem::size_of::<KltScratch>();

    /// Zeroed buffers (the window weights are computed by the first call that tracks).
    pub const fn new() -> Self {
        KltScratch {
            template: TemplateBuffers {
                t: [0.0; PATCH],
                prev0: Level0Patch::new(),
            },
            work: WorkBuffers {
                gx: [0.0; WIN],
                gy: [0.0; WIN],
                j: [0.0; WIN],
                cubic: [0.0; CUBIC_SCRATCH],
                weights: [0.0; WIN],
                wgx: [0.0; WIN],
                wgy: [0.0; WIN],
            },
            next0: Level0Patch::new(),
            weights_for: 0,
        }
    }

    /// Readies the level-0 window weights for windows of side `n`.
    pub(crate) fn prepare(&mut self, n: usize) {
        if self.weights_for != n {
            gaussian_weights(n, &mut self.work.weights);
            self.weights_for = n;
        }
    }
}

impl Default for KltScratch {
    fn default() -> Self {
        KltScratch::new()
    }
}

impl core::fmt::Debug for KltScratch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("KltScratch")
            .field("bytes", &Self::BYTES)
            .field("weights_for", &self.weights_for)
            .finish_non_exhaustive()
    }
}
