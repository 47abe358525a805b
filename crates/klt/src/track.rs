//! Pyramidal Lucas–Kanade (Bouguet's coarse-to-fine formulation): per point and level,
//! Gauss–Newton on the sum of squared differences between the template window in the
//! previous image and the moved window in the next one.

use crate::level0::{Level0Patch, MARGIN};
use crate::patch::{
    bilinear_clamped, bilinear_residual, cubic_clamped, gradient_tensor, lanes, resample,
    residual_after_step, sample_grid, Derivative, Interpolation, CUBIC_SCRATCH, GRID_COLS,
    GRID_ROWS, LANES,
};
use crate::solve::solve_spd;
use crate::{KltError, Pyramid};
use relais_features::ImageView;
use wide::f32x8;

/// Largest window side.
pub const MAX_WINDOW: usize = 31;
/// Row stride of the window buffers for the widest window.
const MAX_STRIDE: usize = MAX_WINDOW.next_multiple_of(LANES);
const PATCH: usize = GRID_ROWS * GRID_COLS;
/// Pixels of the copies of level 0: the template's patch with its ring (stride + 2 wide)
/// and the bicubic taps around it (+ 3); the final spline step's taps around the moved
/// window (stride + 5) with [`MARGIN`] to spare on every side. The affine model's
/// deformed windows fit while they grow their window by no more than about half
/// (a 21 × 21 one), beyond which its steps stop (see [`window_reach`]).
const PREV0: usize = (MAX_STRIDE + 5) * (MAX_WINDOW + 5);
const NEXT0: usize = (MAX_STRIDE + 5 + 2 * MARGIN) * (MAX_WINDOW + 5 + 2 * MARGIN);
const WIN: usize = MAX_WINDOW * MAX_STRIDE;
const PAD_F: f32 = crate::pyramid::PAD as f32;
/// Update size, pixels of the level, below which the top level (and, with the affine or
/// photometric model, every level above 0) stops: its estimate is doubled and refined on
/// the level below, so more digits there are wasted work. (0.2 on every level above 0 of
/// the translation model was 5–9 % faster with docs/klt.md's cells unchanged, but on
/// sparse texture the first search then lost or mistracked several times more points:
/// see `first_search_on_sparse_texture` in tests/retry.rs. On the levels between the top
/// one and level 0 alone it does not: [`INTERMEDIATE_EPSILON`].)
const COARSE_EPSILON: f32 = 0.05;
/// Update size, pixels of the level, below which the translation model's levels between
/// the top level and level 0 stop (the top level, which finds the motion, keeps
/// [`COARSE_EPSILON`]). Against 0.05: docs/klt.md's geometric sums 2.3255 / 4.4116 →
/// 2.3264 / 4.4130 px, the same cell behind; the first search on sparse texture 106 / 44
/// → 104 / 44 points lost / tracked off; tracking 100 and 500 points 4 % faster
/// (`klt_time --split`). 0.1 gained 1.5 %; 0.3 and 0.5 no more than 0.2, with sums
/// 2.3275 / 4.4127 and 2.3274 / 4.4179 px and 47 and 51 points tracked off.
const INTERMEDIATE_EPSILON: f32 = 0.2;
/// Update size, pixels, below which the translation model's bilinear iterations on level
/// 0 stop: the cardinal-spline step after them measures the position (see `track_point`),
/// and the bilinear windows' own bias is about 0.02 px, so iterating them further buys
/// nothing. Against stopping at [`KltConfig::epsilon`]'s 0.01: docs/klt.md's geometric
/// cells' sums of the medians and 90th percentiles 2.3241 / 4.4152 → 2.3244 / 4.4142 px
/// (`fixtures/klt/worse_cells.py`, the same cell behind), pyramids + 500 points 2.94 →
/// 2.78 ms (`klt_time` minima). 0.2 and 0.3 were no faster and a little less accurate
/// (2.3308 / 4.4240 and 2.3336 / 4.4235 px); stopping after one bilinear iteration was
/// less accurate (2.3402 / 4.4504 px) and tracked fewer points (a second cell behind, in
/// the share tracked).
const SEED_EPSILON: f32 = 0.1;

/// Widest window, pixels, of the translation model's levels between the top level and
/// level 0: the widest odd side whose rows fill two 8-lane vectors (21 needs three).
/// Those levels refine an estimate the level above already brought within their reach;
/// the top level, which finds the motion, and level 0, which measures it, keep
/// [`KltConfig::window`]. Measured against 21 throughout (with uniform window weights,
/// before [`WINDOW_SIGMA`]): docs/klt.md's geometric cells
/// 2.043 / 3.932 → 2.043 / 3.926 px (sums of the medians and 90th percentiles), every
/// point still tracked; the first search on sparse texture (`first_search_on_sparse_texture`
/// in tests/retry.rs) 106 → 110 points lost, 51 → 44 of them tracked off; on 45–70 px
/// translations of four images, the points within 1 px the same but for coffee at 60 px
/// (100 → 99.8 %) and texture-1 at 70 px (33.1 → 30.6 %); pyramids + tracking 8 % faster
/// at 100 points, 13 % at 500.
const INTERMEDIATE_WINDOW: usize = 15;
/// Standard deviation of the Gaussian weights of the translation model's level-0 window,
/// in half windows (13 px for 21 × 21); a window the image edge cuts keeps uniform
/// weights (see `track_point`). The pixels far from the point move least like it under
/// rotation, scale or perspective, so they have less say in where it went: over
/// docs/klt.md's 42 geometric cells the sums of the medians and 90th percentiles fell from
/// 2.435 / 4.630 px (uniform weights, as OpenCV's) to 2.324 / 4.415 px and the cells
/// behind OpenCV from 3 to 1 (`fixtures/klt/worse_cells.py`; rotation + scale medians
/// 4–8 % lower, perspective 3–10 %, translations within ±0.001 px). Narrower weights did
/// better under deformation and worse under translation: 1.0 gave 2.259 / 4.279 px but 3
/// cells behind, 0.7 gave 7; wider ones gave back the gain (1.6: 2.361 / 4.480, 2.0:
/// 2.385 / 4.524). Weighting the coarse levels too changed nothing (2.323 / 4.411). The
/// photometric and affine models keep uniform weights: weighing the photometric model's
/// normal equations lowered the default replay's vision registration error from 0.0612
/// to 0.0589 px (mean), but on the same scenario walked 1.7× faster three corrupted poses
/// were accepted (`a_faster_walk_recovers_from_every_event_without_false_acceptance`).
const WINDOW_SIGMA: f32 = 1.3;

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
/// Residuals the median residual is taken over at most (evenly spread over the tracked
/// points), so it needs no allocation.
const CONSENSUS_SAMPLES: usize = 255;
/// A tracked point whose residual exceeds this many times the median residual of the
/// first pass is doubtful: searched again, and not a neighbour a search starts from.
const DOUBT_FACTOR: f32 = 3.0;
/// Points scanned at most for a doubtful point's neighbours.
const NEIGHBOUR_SCAN: usize = 2048;
/// Top pyramid level of the first second search.
const RETRY_TOP: usize = 1;
/// Height of the horizontal bands of level 0 the first pass orders the points by, pixels:
/// the windows of one band share the rows the cache holds.
const BAND: usize = 32;
/// Points the first pass orders at a time (a stack array of their indices).
const ORDER_CHUNK: usize = 512;
const _: () = assert!(
    ORDER_CHUNK <= 1 << 9,
    "the sort key holds a chunk index in 9 bits"
);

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
    fn validate(&self) -> Result<(), KltError> {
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

/// Tracks `points` (pixels of the image of `prev`) into the image of `next`, writing one
/// [`Track`] per point into `out`. `hints`, when given, are the predicted positions in the
/// next image (from the IMU rotation or an assistance pose), so motions far beyond the
/// pyramid's reach are followed; without them the search starts at the point itself.
///
/// ```
/// use relais_features::ImageView;
/// use relais_klt::{track, KltConfig, Pyramid, Status, Track};
/// let (w, h) = (96, 80);
/// let blob = |dx: f32| -> Vec<u8> {
///     (0..w * h)
///         .map(|i| {
///             let (x, y) = ((i % w) as f32 - 48.0 - dx, (i / w) as f32 - 40.0);
///             (40.0 + 180.0 * (-(x * x + y * y) / 60.0).exp()) as u8
///         })
///         .collect()
/// };
/// let (a, b) = (blob(0.0), blob(2.5));
/// let mut buf_a = vec![0.0; Pyramid::buffer_len(w, h, 3)?];
/// let mut buf_b = buf_a.clone();
/// let pa = Pyramid::build(&ImageView::new(&a, w, h, w)?, 3, &mut buf_a)?;
/// let pb = Pyramid::build(&ImageView::new(&b, w, h, w)?, 3, &mut buf_b)?;
/// let mut out = [Track::default(); 1];
/// track(&pa, &pb, &[[48.0, 40.0]], None, &KltConfig::default(), &mut out)?;
/// assert_eq!(out[0].status, Status::Tracked);
/// assert!((out[0].x - 50.5).abs() < 0.1 && (out[0].y - 40.0).abs() < 0.1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`KltError::PyramidMismatch`], [`KltError::LengthMismatch`],
/// [`KltError::InvalidPoint`] (a non-finite coordinate), [`KltError::InvalidWindow`],
/// [`KltError::InvalidParameter`]. A point outside the image is not an error: its
/// status is [`Status::OutOfImage`].
pub fn track(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    points: &[[f32; 2]],
    hints: Option<&[[f32; 2]]>,
    config: &KltConfig,
    out: &mut [Track],
) -> Result<(), KltError> {
    config.validate()?;
    if prev.size() != next.size() || prev.levels() != next.levels() {
        return Err(KltError::PyramidMismatch);
    }
    if out.len() != points.len() || hints.is_some_and(|h| h.len() != points.len()) {
        return Err(KltError::LengthMismatch);
    }
    let finite = |p: &[f32; 2]| p[0].is_finite() && p[1].is_finite();
    for (index, p) in points.iter().enumerate() {
        if !finite(p) || hints.is_some_and(|h| !finite(&h[index])) {
            return Err(KltError::InvalidPoint { index });
        }
    }
    let mut scratch = Scratch::new(config.window);
    let top = prev.levels() - 1;
    let guess = |i: usize| hints.map_or(points[i], |h| h[i]);
    // In chunks of ORDER_CHUNK points, each taken band by band and left to right: on
    // 768 × 576 images, 500 points in input order took 3.26–3.28 ms against 3.14–3.15
    // (klt_time minima, pyramids included; 100 points: no difference). Each point's
    // first search is independent of the others, so the order changes no result.
    let (width, height) = prev.size();
    // Sorted as one u64 each: band, column, then the point's index in its chunk (9
    // bits), so the sort compares integers instead of computing two keys per comparison
    // (at 500 points the keyed sort took 1.3 % of the tracking's time).
    let key = |k: usize| {
        let p = points[k];
        let clamp = |v: f32, n: usize| (v.max(0.0) as usize).min(n) as u64;
        let band = (clamp(p[1], height) / BAND as u64).min((1 << 23) - 1);
        let column = clamp(p[0], width).min((1 << 31) - 1);
        band << 40 | column << 9 | (k % ORDER_CHUNK) as u64
    };
    let mut order = [0u64; ORDER_CHUNK];
    for start in (0..points.len()).step_by(ORDER_CHUNK) {
        let len = ORDER_CHUNK.min(points.len() - start);
        let order = &mut order[..len];
        for (k, o) in order.iter_mut().enumerate() {
            *o = key(start + k);
        }
        order.sort_unstable();
        for &o in order.iter() {
            let i = start + (o % ORDER_CHUNK as u64) as usize;
            out[i] = track_checked(prev, next, points[i], guess(i), top, config, &mut scratch);
        }
    }
    if !config.consensus_retry {
        return Ok(());
    }
    let Some(residual) = median_residual(out) else {
        return Ok(());
    };
    let (w, h) = prev.size();
    for i in 0..points.len() {
        let (p, first) = (points[i], out[i]);
        let doubtful = match first.status {
            Status::OutOfImage | Status::LargeResidual => within(p[0], p[1], w, h, 0.0),
            Status::Tracked => first.error.is_some_and(|e| e > DOUBT_FACTOR * residual),
            Status::LowTexture | Status::FbMismatch => false,
        };
        if !doubtful {
            continue;
        }
        let Some(shift) = neighbour_shift(points, out, guess, i, DOUBT_FACTOR * residual) else {
            continue;
        };
        let g = guess(i);
        let again = [g[0] + shift[0], g[1] + shift[1]];
        // A point lost out of the image that its neighbours' motion carries out of it too
        // has left the view: a search cannot find it inside.
        if first.status == Status::OutOfImage && !within(again[0], again[1], w, h, 0.0) {
            continue;
        }
        // From the two finest levels first (the neighbours' motion is close to the
        // point's, and a coarse level near the image edge can leave the image on the
        // way), then through the whole pyramid. Points found earlier in this loop count
        // as neighbours of the later ones.
        let shallow = RETRY_TOP.min(top);
        for from in core::iter::once(shallow).chain((top > shallow).then_some(top)) {
            let second = track_checked(prev, next, p, again, from, config, &mut scratch);
            // A found point must look like the first pass's, not doubtful itself (so a
            // doubtful tracked point is replaced only by a smaller residual).
            let plausible = second.error.is_some_and(|e| e <= DOUBT_FACTOR * residual);
            if second.status == Status::Tracked && plausible {
                out[i] = second;
                break;
            }
        }
    }
    Ok(())
}

/// One point from pyramid level `top` down, then the forward–backward check when it is on.
fn track_checked(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    p: [f32; 2],
    guess: [f32; 2],
    top: usize,
    config: &KltConfig,
    scratch: &mut Scratch,
) -> Track {
    let mut o = track_point(prev, next, p, guess, top, config, scratch);
    if let (Status::Tracked, Some(limit)) = (o.status, config.fb_threshold) {
        // Back from the result, with the hinted motion reversed.
        let back_guess = [o.x - (guess[0] - p[0]), o.y - (guess[1] - p[1])];
        let back = track_point(next, prev, [o.x, o.y], back_guess, top, config, scratch);
        let gap = libm::hypotf(back.x - p[0], back.y - p[1]);
        if back.status != Status::Tracked || !(gap <= limit) {
            o.status = Status::FbMismatch;
        }
    }
    o
}

/// The median final residual of the tracked points (of up to [`CONSENSUS_SAMPLES`] of
/// them, evenly spread), grey levels; `None` with fewer than [`CONSENSUS_MIN`].
fn median_residual(out: &[Track]) -> Option<f32> {
    let tracked = out.iter().filter(|o| o.status == Status::Tracked).count();
    if tracked < CONSENSUS_MIN {
        return None;
    }
    let mut v = [0.0f32; CONSENSUS_SAMPLES];
    let mut n = 0;
    let picked = out
        .iter()
        .filter(|o| o.status == Status::Tracked)
        .step_by(tracked.div_ceil(CONSENSUS_SAMPLES));
    for (slot, o) in v.iter_mut().zip(picked) {
        *slot = o.error.unwrap_or(f32::INFINITY);
        n += 1;
    }
    let v = &mut v[..n];
    v.sort_unstable_by(f32::total_cmp);
    Some(v[n / 2]).filter(|r| r.is_finite())
}

/// The median displacement, per axis, beyond their guesses, of the [`CONSENSUS_MIN`]
/// tracked points nearest to point `i` (by start position; among an even spread of
/// [`NEIGHBOUR_SCAN`] points when there are more) whose residual is at most `trusted`,
/// pixels; `None` when there are fewer or the median is shorter than a pixel
/// (a second search would start where the first did).
fn neighbour_shift(
    points: &[[f32; 2]],
    out: &[Track],
    guess: impl Fn(usize) -> [f32; 2],
    i: usize,
    trusted: f32,
) -> Option<[f32; 2]> {
    const K: usize = CONSENSUS_MIN;
    // The K nearest so far, by squared distance: (d², dx, dy), nearest first.
    let mut near = [(f32::INFINITY, 0.0f32, 0.0f32); K];
    let p = points[i];
    // Every point below NEIGHBOUR_SCAN points, an even spread of that many above, so the
    // retry stays linear in the number of points.
    let stride = points.len().div_ceil(NEIGHBOUR_SCAN).max(1);
    for (j, (q, o)) in points.iter().zip(out).enumerate().step_by(stride) {
        let ok = j != i && o.status == Status::Tracked && o.error.is_some_and(|e| e <= trusted);
        let d2 = (q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]);
        if !ok || !(d2 < near[K - 1].0) {
            continue;
        }
        let g = guess(j);
        let mut at = K - 1;
        while at > 0 && near[at - 1].0 > d2 {
            near[at] = near[at - 1];
            at -= 1;
        }
        near[at] = (d2, o.x - g[0], o.y - g[1]);
    }
    // Fewer than K neighbours leave the last slot empty.
    if near[K - 1].0 == f32::INFINITY {
        return None;
    }
    let median = |pick: fn(&(f32, f32, f32)) -> f32| {
        let mut v = near.map(|n| pick(&n));
        v.sort_unstable_by(f32::total_cmp);
        v[K / 2]
    };
    let shift = [median(|n| n.1), median(|n| n.2)];
    let finite = shift[0].is_finite() && shift[1].is_finite();
    (finite && libm::hypotf(shift[0], shift[1]) >= 1.0).then_some(shift)
}

/// Whether (x, y) lies in the `w × h` image grown by `margin` pixels.
fn within(x: f32, y: f32, w: usize, h: usize, margin: f32) -> bool {
    x >= -margin && y >= -margin && x <= w as f32 - 1.0 + margin && y <= h as f32 - 1.0 + margin
}

/// The tracker's state carried from level to level: displacement (pixels of the current
/// level), affine deformation, gain and bias.
#[derive(Debug, Clone, Copy)]
struct State {
    d: [f32; 2],
    a: [f32; 4],
    gain: f32,
    bias: f32,
}

/// Window buffers, reused from point to point. Windows are stored with their rows
/// padded to whole [`LANES`] (stride `n.next_multiple_of(LANES)`), the gradients zero in
/// the padding, so the per-pixel loops run on whole vectors.
struct Scratch {
    /// A sampled template with its one-pixel ring (stride + 2 wide), when it is not read
    /// in place (from the level, or level 0's copy).
    t: [f32; PATCH],
    gx: [f32; WIN],
    gy: [f32; WIN],
    /// Moved window, or T − J.
    j: [f32; WIN],
    cubic: [f32; CUBIC_SCRATCH],
    /// The translation model's level-0 window weights ([`WINDOW_SIGMA`]), and the
    /// gradients times them.
    weights: [f32; WIN],
    wgx: [f32; WIN],
    wgy: [f32; WIN],
    /// Level-0 pixels of the previous image (the template) and of the next one (the moved
    /// windows), copied from the images, which have no stored level 0 with a border.
    prev0: Level0Patch<PREV0>,
    next0: Level0Patch<NEXT0>,
}

impl Scratch {
    /// Buffers for windows of side `n` (its level-0 weights computed).
    fn new(n: usize) -> Self {
        let mut sc = Scratch {
            t: [0.0; PATCH],
            gx: [0.0; WIN],
            gy: [0.0; WIN],
            j: [0.0; WIN],
            cubic: [0.0; CUBIC_SCRATCH],
            weights: [0.0; WIN],
            wgx: [0.0; WIN],
            wgy: [0.0; WIN],
            prev0: Level0Patch::new(),
            next0: Level0Patch::new(),
        };
        let n = n.clamp(1, MAX_WINDOW);
        let ws = n.next_multiple_of(LANES);
        let half = (n / 2) as f32;
        let sigma = WINDOW_SIGMA * half.max(1.0);
        // Separable: g(u) g(v), g(u) = exp(−u² / 2σ²).
        let mut g = [0.0f32; MAX_WINDOW];
        for (i, v) in g.iter_mut().enumerate().take(n) {
            let u = i as f32 - half;
            *v = libm::expf(-0.5 * u * u / (sigma * sigma));
        }
        for (row, gy) in sc.weights.chunks_exact_mut(ws).zip(&g[..n]) {
            for (w, gx) in row.iter_mut().zip(&g[..n]) {
                *w = gy * gx;
            }
        }
        sc
    }
}

/// Whether level 0 weighs its `n`-pixel window, whose columns and rows inside the image
/// are `valid`: with the translation model, when the image holds all of it.
fn weighs(generic: bool, valid: &[core::ops::Range<usize>; 2], n: usize) -> bool {
    !generic && *valid == [0..n, 0..n]
}

/// `wgx`, `wgy` = `weights` times `gx`, `gy` over the first `m` elements (whole lanes,
/// and no further than the shortest slice); returns the weighted structure tensor
/// [Σ w gx², Σ w gx gy, Σ w gy²].
fn weigh(
    weights: &[f32],
    [gx, gy]: [&[f32]; 2],
    [wgx, wgy]: [&mut [f32]; 2],
    m: usize,
) -> [f32; 3] {
    let (mut xx, mut xy, mut yy) = (f32x8::ZERO, f32x8::ZERO, f32x8::ZERO);
    let outputs = wgx.chunks_exact_mut(LANES).zip(wgy.chunks_exact_mut(LANES));
    let inputs = lanes(weights).zip(lanes(gx)).zip(lanes(gy));
    for ((ox, oy), ((w, x), y)) in outputs.zip(inputs).take(m / LANES) {
        let (wx, wy) = (w * x, w * y);
        ox.copy_from_slice(&wx.to_array());
        oy.copy_from_slice(&wy.to_array());
        xx = wx.mul_add(x, xx);
        xy = wx.mul_add(y, xy);
        yy = wy.mul_add(y, yy);
    }
    [xx.reduce_add(), xy.reduce_add(), yy.reduce_add()]
}

/// Template row `j` of an `n`-row window (`cols` wide) held in `tv`, its patch with the
/// one-pixel ring.
fn template_row<'t>(tv: &ImageView<'t, f32>, j: usize, cols: usize) -> &'t [f32] {
    tv.row(j + 1)
        .and_then(|r| r.get(1..cols + 1))
        .unwrap_or(&[])
}

/// The template's gradients by `filter` into `gx`, `gy` (stride `ws`) and its structure
/// tensor sums [Σgx², Σgxgy, Σgy²]. Only the window's columns and rows `inside` the
/// image have a say: the gradients are zero in the lane padding and where the window
/// hangs over the image edge (the repeated border there is no texture the next image can
/// match; on a point that moves into view it pulled the window out of the image).
fn gradients(
    tv: &ImageView<'_, f32>,
    n: usize,
    inside: [core::ops::Range<usize>; 2],
    gx: &mut [f32],
    gy: &mut [f32],
    filter: Derivative,
) -> [f32; 3] {
    gradient_tensor(filter, tv, n.next_multiple_of(LANES), n, inside, gx, gy)
}

/// Window columns (or rows) 0..n whose pixel lies in [edge, len − 1 − edge] of a level
/// `len` pixels wide, the window's first pixel at level coordinate `first`.
fn span(first: f32, len: usize, edge: f32, n: usize) -> core::ops::Range<usize> {
    let lo = libm::ceilf(edge - first).clamp(0.0, n as f32) as usize;
    let last = len as f32 - 1.0 - edge;
    let hi = (libm::floorf(last - first) + 1.0).clamp(lo as f32, n as f32);
    lo..hi as usize
}

/// The intersection of two ranges (empty at `a.start` when they do not meet).
fn meet(a: &core::ops::Range<usize>, b: &core::ops::Range<usize>) -> core::ops::Range<usize> {
    let lo = a.start.max(b.start);
    lo..a.end.min(b.end).max(lo)
}

/// The template's columns and rows `valid` that are also inside the image in the moved
/// window, whose first pixel is at level coordinates `corner` (`edge` pixels of the
/// level's border left out as in [`span`]).
fn in_both(
    valid: &[core::ops::Range<usize>; 2],
    corner: [f32; 2],
    (lw, lh): (usize, usize),
    edge: f32,
    n: usize,
) -> [core::ops::Range<usize>; 2] {
    let moved = [span(corner[0], lw, edge, n), span(corner[1], lh, edge, n)];
    [meet(&valid[0], &moved[0]), meet(&valid[1], &moved[1])]
}

/// The translation step δ solving [[Σgx², Σgxgy], [Σgxgy, Σgy²]] δ = [bx, by]; `None`
/// when the tensor is singular or the step is not finite.
fn solve2([sxx, sxy, syy]: [f32; 3], [bx, by]: [f32; 2]) -> Option<[f32; 2]> {
    let det = sxx * syy - sxy * sxy;
    if !(det > f32::EPSILON) {
        return None;
    }
    let d = [(syy * bx - sxy * by) / det, (sxx * by - sxy * bx) / det];
    (d[0].is_finite() && d[1].is_finite()).then_some(d)
}

/// [Σ wx e, Σ wy e] and [Σ wx gx, Σ wx gy, Σ wy gy] over the window's columns and rows
/// `within` (row stride `ws`): the weighted Gauss–Newton sums, `wx`, `wy` the gradients
/// `gx`, `gy` times the pixels' weights (the gradients themselves for uniform weights).
fn window_sums(
    [wx, wy]: [&[f32]; 2],
    [gx, gy]: [&[f32]; 2],
    e: &[f32],
    ws: usize,
    within: &[core::ops::Range<usize>; 2],
) -> ([f32; 2], [f32; 3]) {
    let (mut b, mut t) = ([0.0f32; 2], [0.0f32; 3]);
    for jy in within[1].clone() {
        let row = jy * ws + within[0].start..jy * ws + within[0].end;
        let weighted = wx[row.clone()].iter().zip(&wy[row.clone()]);
        let plain = gx[row.clone()].iter().zip(&gy[row.clone()]);
        for (((a, c), (x, y)), e) in weighted.zip(plain).zip(&e[row]) {
            b[0] += a * e;
            b[1] += c * e;
            t[0] += a * x;
            t[1] += a * y;
            t[2] += c * y;
        }
    }
    (b, t)
}

/// `j` (the moved window, stride `cols`) becomes T − J.
fn subtract_from_template(tv: &ImageView<'_, f32>, rows: usize, cols: usize, j: &mut [f32]) {
    for r in 0..rows {
        let dst = &mut j[r * cols..(r + 1) * cols];
        for (e, t) in dst.iter_mut().zip(template_row(tv, r, cols)) {
            *e = t - *e;
        }
    }
}

fn track_point(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    p: [f32; 2],
    guess: [f32; 2],
    top: usize,
    config: &KltConfig,
    sc: &mut Scratch,
) -> Track {
    let (w, h) = prev.size();
    let lost = |status, at: [f32; 2]| Track {
        x: at[0],
        y: at[1],
        status,
        error: None,
    };
    if !within(p[0], p[1], w, h, 0.0) {
        return lost(Status::OutOfImage, p);
    }
    let top = top.min(prev.levels() - 1);
    // The copies of level 0 are the last point's, or of other images.
    sc.prev0.clear();
    sc.next0.clear();
    let scale_top = (1u32 << top) as f32;
    let mut s = State {
        d: [(guess[0] - p[0]) / scale_top, (guess[1] - p[1]) / scale_top],
        a: [0.0; 4],
        gain: 1.0,
        bias: 0.0,
    };
    let n = config.window;
    let ws = n.next_multiple_of(LANES);
    let m = n * ws;
    let half = (n / 2) as f32;
    // The translation model puts the level-0 window on the pixel grid (centred on the
    // pixel nearest the point: a translation is the same for every pixel of the patch,
    // so the template is read in place, not interpolated), differentiates it by the
    // five-point derivative (`Derivative`), iterates with bilinear moved windows and ends
    // with a cardinal-spline step (below). The coarser levels differentiate by Scharr;
    // those between the top level and level 0 use windows of at most
    // INTERMEDIATE_WINDOW and read them in place too, centred on their own pixel nearest
    // the point, while the top level, which finds the motion, centres its window on the
    // point itself. (On-grid windows on every level lost or mistracked more points of
    // sparse texture in the first search, 165 / 76 of 3640 against 110 / 46 off-grid,
    // beyond the bounds of `first_search_on_sparse_texture` in tests/retry.rs; on the
    // intermediate levels only, 106 / 44, with docs/klt.md's geometric sums 2.3244 /
    // 4.4142 → 2.3255 / 4.4116 px and 100 and 500 points' tracking 6 % faster, `klt_time
    // --split`. Central differences on the coarse levels, measured with on-grid windows
    // on all of them, lost more points as well.) The affine and photometric
    // models centre every window on the point, differentiate by Scharr and sample level
    // 0 bicubically (Catmull–Rom) throughout: the spline there raised the replay's vision
    // registration error from 0.061 to 0.068 px (mean).
    let generic = config.photometric || config.motion == Motion::Affine;
    let mut tensor = [0.0f32; 3];
    let mut c = [0.0f32; 2];
    // The current level's window columns and rows inside the image.
    let mut valid = [0..0, 0..0];
    // The current level's template patch, in the pyramid or in `sc.t`.
    let mut template: Option<ImageView<'_, f32>> = None;
    for level in (0..=top).rev() {
        // This level's window (level 0's is the configured one, which the code after the
        // loop uses): narrower between the top level and level 0 with the translation
        // model.
        let n = if !generic && level > 0 && level < top {
            n.min(INTERMEDIATE_WINDOW)
        } else {
            n
        };
        let ws = n.next_multiple_of(LANES);
        let m = n * ws;
        let half = (n / 2) as f32;
        let patch = (ws + 2, n + 2);
        let (lw, lh) = next.level_size(level);
        let scale = (1u32 << level) as f32;
        c = [p[0] / scale + PAD_F, p[1] / scale + PAD_F];
        // Top-left of the template patch (with its ring).
        let origin = |c: f32| c - half - 1.0;
        // The translation model reads its template in place, centred on the level's
        // pixel nearest the point, on every level but the top one (see above).
        let on_grid = !generic && (level == 0 || level < top);
        if on_grid {
            c = [libm::roundf(c[0]), libm::roundf(c[1])];
        }
        // Padded levels: level pixel (x, y) is at (x + PAD, y + PAD) − `oi` in `li`, the
        // previous image's level; on level 0, a copy of the template's pixels with the
        // ring its derivative reads and the bicubic taps (`oi` its top-left).
        let (li, oi) = if level > 0 {
            match prev.padded(level) {
                Some(view) => (view, [0.0; 2]),
                None => return lost(Status::OutOfImage, p),
            }
        } else {
            // On the grid: the five-point derivative's ring around the patch; off it, the
            // bicubic taps (−1..=2).
            let corner = [origin(c[0]), origin(c[1])].map(|v| libm::floorf(v) as isize - 1);
            let size = if on_grid {
                [patch.0 + 2, patch.1 + 2]
            } else {
                [patch.0 + 3, patch.1 + 3]
            };
            match sc.prev0.cover(&prev.source(), corner, size, 0) {
                Some(copy) => copy,
                None => return lost(Status::OutOfImage, p),
            }
        };
        let in_place = if !on_grid {
            None
        } else {
            let (x0, y0) = (origin(c[0]) - oi[0], origin(c[1]) - oi[1]);
            (x0 >= 0.0 && y0 >= 0.0)
                .then(|| li.sub_view(x0 as usize, y0 as usize, patch.0, patch.1).ok())
                .flatten()
        };
        let tv = match in_place {
            Some(view) => view,
            None => {
                let (x0, y0) = (origin(c[0]) - oi[0], origin(c[1]) - oi[1]);
                let t = &mut sc.t[..patch.0 * patch.1];
                let how = window_interpolation(generic && level == 0);
                resample(how, &li, x0, y0, patch.0, patch.1, t, &mut sc.cubic);
                match ImageView::new(&sc.t[..patch.0 * patch.1], patch.0, patch.1, patch.0) {
                    Ok(view) => view,
                    Err(_) => return lost(Status::OutOfImage, p),
                }
            }
        };
        // Window columns and rows inside the level: x within [0, lw − 1], and on level 0
        // within [1, lw − 2] (the edge pixel's derivative reads the repeated border,
        // which biases the final estimate; on the coarse levels that pixel's say helps
        // the reach more than its bias hurts, measured on 30 px motions).
        let edge = if level == 0 { 1.0 } else { 0.0 };
        valid = [
            span(c[0] - PAD_F - half, lw, edge, n),
            span(c[1] - PAD_F - half, lh, edge, n),
        ];
        // The translation model's level 0 reads its five-point derivative in place from
        // the copy, with a ring of two (the template keeps a ring of one).
        let more = Derivative::FivePoint.ring() - 1;
        let (x0, y0) = (
            origin(c[0]) - more as f32 - oi[0],
            origin(c[1]) - more as f32 - oi[1],
        );
        let (ww, wh) = (patch.0 + 2 * more, patch.1 + 2 * more);
        let wide = (!generic && level == 0 && x0 >= 0.0 && y0 >= 0.0)
            .then(|| li.sub_view(x0 as usize, y0 as usize, ww, wh).ok())
            .flatten();
        let (filter, gv) = match wide {
            Some(wide) => (Derivative::FivePoint, wide),
            None => (Derivative::Scharr, tv),
        };
        tensor = gradients(&gv, n, valid.clone(), &mut sc.gx, &mut sc.gy, filter);
        template = Some(tv);
        let [sxx, sxy, syy] = tensor;
        let area = (valid[0].len() * valid[1].len()).max(1) as f32;
        // Smallest eigenvalue of the mean tensor at least the threshold t:
        // tr/2 − √disc ≥ t·area, tested squared (m ≥ 0 and m² ≥ disc). libm's square root
        // is a legacy-SSE `sqrtss` in inline assembly, which stalls code built for AVX
        // (`-C target-cpu=x86-64-v3`: pyramids + 500 points 3.08 → 2.73 ms without it,
        // `klt_time` minima; baseline x86-64 builds the same).
        let margin = 0.5 * (sxx + syy) - config.min_eigenvalue * area;
        let disc = 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy;
        let textured = margin >= 0.0 && margin * margin >= disc;
        let det = sxx * syy - sxy * sxy;
        if !textured || !(det > f32::EPSILON) {
            if level == 0 {
                return lost(Status::LowTexture, [p[0] + s.d[0], p[1] + s.d[1]]);
            }
            // Too flat at this resolution: carry the estimate down unchanged.
            s.d = [2.0 * s.d[0], 2.0 * s.d[1]];
            continue;
        }
        // The translation model's level 0 weighs its window (WINDOW_SIGMA) when the
        // image holds all of it: the Gauss–Newton sums use the weighted gradients and
        // tensor from here on (the eigenvalue test above and the final residual use the
        // plain ones). A window the image edge cuts keeps uniform weights: its point is
        // near the edge, and weighting towards it put the most weight where the moved
        // window meets what came into view
        // (`points_moving_into_view_from_the_edge_are_followed`: worst 0.229 px uniform,
        // 0.270 weighted).
        let weighted = level == 0 && weighs(generic, &valid, n);
        if weighted {
            tensor = weigh(&sc.weights, [&sc.gx, &sc.gy], [&mut sc.wgx, &mut sc.wgy], m);
        }
        let mut prev_step = [0.0f32; 2];
        // A coarse level only seeds the next one: the top level stops at COARSE_EPSILON,
        // the translation model's levels between it and level 0 at
        // INTERMEDIATE_EPSILON; that model's level 0 seeds its spline step: SEED_EPSILON.
        let eps = if level == 0 {
            if generic {
                config.epsilon
            } else {
                config.epsilon.max(SEED_EPSILON)
            }
        } else if !generic && level < top {
            config.epsilon.max(INTERMEDIATE_EPSILON)
        } else {
            config.epsilon.max(COARSE_EPSILON)
        };
        // The next image's level; on level 0, copies of the moved windows (below).
        let padded_next = next.padded(level);
        for it in 0..config.max_iterations {
            let q = [c[0] + s.d[0], c[1] + s.d[1]];
            let (qx, qy) = (q[0] - PAD_F, q[1] - PAD_F);
            // A window centre more than half a window outside the image is lost, on
            // every level. (Handing a coarse level's starting estimate down instead, as
            // OpenCV does, kept a few more points of docs/klt.md's 30 px motions but
            // raised the replay's vision position error from 0.029 to 0.043 m in the
            // mean, 0.047 to 0.113 m at the 95th percentile: the points it keeps are
            // tracked a little off and pass the forward-backward check.)
            if !within(qx, qy, lw, lh, half) {
                return lost(Status::OutOfImage, [qx * scale, qy * scale]);
            }
            // Padded level pixel (x, y) is at (x + PAD, y + PAD) − `oj` in `lj`: on level
            // 0, a copy of the pixels the moved window reads, with MARGIN to spare for
            // the next iterations.
            let reach = if generic {
                window_reach(q, &s, n)
            } else {
                Some((corner_pixel([q[0] - half, q[1] - half], 0), [ws + 1, n + 1]))
            };
            let next_view = match (padded_next, reach) {
                (Some(view), _) => Some((view, [0.0; 2])),
                (None, Some((corner, size))) => {
                    sc.next0.cover(&next.source(), corner, size, MARGIN)
                }
                (None, None) => None,
            };
            let Some((lj, oj)) = next_view else {
                if generic {
                    break;
                }
                return lost(Status::OutOfImage, [qx * scale, qy * scale]);
            };
            let step = if generic {
                let at = [q[0] - oj[0], q[1] - oj[1]];
                sample_window(level, &lj, at, &s, n, &mut sc.j, &mut sc.cubic);
                match generic_step(&mut s, config, n, &tv, &sc.gx, &sc.gy, &sc.j) {
                    Some(step) => step,
                    None => break,
                }
            } else {
                let (x0, y0) = (q[0] - half - oj[0], q[1] - half - oj[1]);
                // On level 0 only pixels inside the image in both windows have a say:
                // where the moved window hangs over the edge, its repeated border pulls
                // the estimate along the edge. (On the coarse levels the same cut cost
                // reach at 30 px: camera 98.9 → 96.6 % tracked.)
                let both = if level == 0 {
                    let corner = [q[0] - half - PAD_F, q[1] - half - PAD_F];
                    in_both(&valid, corner, (lw, lh), 0.0, n)
                } else {
                    valid.clone()
                };
                let (wx, wy) = if weighted {
                    (&sc.wgx[..], &sc.wgy[..])
                } else {
                    (&sc.gx[..], &sc.gy[..])
                };
                let (b, t) = if both == valid {
                    let fused = bilinear_residual(&lj, x0, y0, ws, n, &tv, wx, wy);
                    let b = fused.unwrap_or_else(|| {
                        sample_grid(&lj, x0, y0, ws, n, &mut sc.j);
                        subtract_from_template(&tv, n, ws, &mut sc.j);
                        dot2(&wx[..m], &wy[..m], &sc.j[..m])
                    });
                    (b, tensor)
                } else {
                    sample_grid(&lj, x0, y0, ws, n, &mut sc.j);
                    subtract_from_template(&tv, n, ws, &mut sc.j);
                    window_sums([wx, wy], [&sc.gx, &sc.gy], &sc.j, ws, &both)
                };
                let Some([dx, dy]) = solve2(t, b) else {
                    break;
                };
                s.d[0] += dx;
                s.d[1] += dy;
                [dx, dy]
            };
            if step[0] * step[0] + step[1] * step[1] < eps * eps {
                break;
            }
            // Oscillation between two positions: settle in the middle.
            if it > 0
                && libm::fabsf(step[0] + prev_step[0]) < eps
                && libm::fabsf(step[1] + prev_step[1]) < eps
            {
                s.d[0] -= 0.5 * step[0];
                s.d[1] -= 0.5 * step[1];
                break;
            }
            prev_step = step;
        }
        if level > 0 {
            s.d = [2.0 * s.d[0], 2.0 * s.d[1]];
        }
    }
    let mut at = [p[0] + s.d[0], p[1] + s.d[1]];
    if !(within(at[0], at[1], w, h, 0.0)) {
        return lost(Status::OutOfImage, at);
    }
    let Some(tv) = template else {
        return lost(Status::OutOfImage, p);
    };
    // The level-0 window's centre in the next image (padded pixels), and a copy of the
    // pixels its final window reads (`oj` its top-left): the bicubic taps of the
    // deformed window, or the spline's around the translated one.
    let q = [c[0] + s.d[0], c[1] + s.d[1]];
    let reach = if generic {
        window_reach(q, &s, n)
    } else {
        Some((corner_pixel([q[0] - half, q[1] - half], 2), [ws + 5, n + 5]))
    };
    let copy = reach.and_then(|(corner, size)| sc.next0.cover(&next.source(), corner, size, 0));
    let Some((lj, oj)) = copy else {
        // Only a deformation too large for the copy (the translation's always fits).
        return lost(Status::LargeResidual, at);
    };
    let q = [q[0] - oj[0], q[1] - oj[1]];
    // The residual is a mean over the window's pixels inside the image (never empty here:
    // level 0 passed the eigenvalue test).
    let valid_area = (valid[0].len() * valid[1].len()).max(1) as f32;
    let error = if generic {
        // Final comparison with the level-0 template.
        sample_window(0, &lj, q, &s, n, &mut sc.j, &mut sc.cubic);
        let mut sum = 0.0f32;
        for jy in valid[1].clone() {
            let row = jy * ws + valid[0].start..jy * ws + valid[0].end;
            let t = template_row(&tv, jy, n)
                .get(valid[0].clone())
                .unwrap_or(&[]);
            for (jk, tk) in sc.j[row].iter().zip(t) {
                sum += libm::fabsf(jk - (s.gain * tk + s.bias));
            }
        }
        sum / valid_area
    } else {
        // A Gauss–Newton step with the moved window interpolated by the cardinal cubic
        // spline removes the bias of the bilinear iterations (and Catmull–Rom's, which
        // the step used before: docs/klt.md's translation medians fell by about a third
        // on the photographs). One step: a second one when the first moved by more than
        // 0.01 or 0.03 px left the geometric cells' sums of medians and 90th percentiles
        // at 2.049 / 3.931 and 2.042 / 3.934 px, against 2.042 / 3.929 with one (measured
        // with coarse-level settings since reverted; see INTERMEDIATE_WINDOW for now).
        resample(
            Interpolation::Spline,
            &lj,
            q[0] - half,
            q[1] - half,
            ws,
            n,
            &mut sc.j,
            &mut sc.cubic,
        );
        subtract_from_template(&tv, n, ws, &mut sc.j);
        // As in the iterations, pixels outside the image in either window are left out
        // (the spline's taps reach further: the moved window's edge pixel too).
        let corner = [q[0] + oj[0] - half - PAD_F, q[1] + oj[1] - half - PAD_F];
        let both = in_both(&valid, corner, (w, h), 1.0, n);
        // Level 0's valid columns and rows (the loop ends there, or returned lost).
        let (wx, wy) = if weighs(generic, &valid, n) {
            (&sc.wgx[..], &sc.wgy[..])
        } else {
            (&sc.gx[..], &sc.gy[..])
        };
        let (b, t) = if both == valid {
            (dot2(&wx[..m], &wy[..m], &sc.j[..m]), tensor)
        } else {
            window_sums([wx, wy], [&sc.gx, &sc.gy], &sc.j, ws, &both)
        };
        let [dx, dy] = solve2(t, b)
            .filter(|[x, y]| x * x + y * y < 1.0)
            .unwrap_or([0.0; 2]);
        (at[0], at[1]) = (at[0] + dx, at[1] + dy);
        // j holds T − J before the step; after it, T − J ≈ (T − J) − ∇T·δ.
        residual_after_step(&sc.j, &sc.gx, &sc.gy, ws, &valid, [dx, dy]) / valid_area
    };
    if !(within(at[0], at[1], w, h, 0.0)) {
        return lost(Status::OutOfImage, at);
    }
    let status = if error <= config.max_residual {
        Status::Tracked
    } else {
        Status::LargeResidual
    };
    Track {
        x: at[0],
        y: at[1],
        status,
        error: Some(error),
    }
}

/// The padded pixel `reach` columns and rows before the one holding the real position
/// `corner` (a window's top-left): where a kernel reaching `reach` pixels back starts.
fn corner_pixel(corner: [f32; 2], reach: isize) -> [isize; 2] {
    corner.map(|v| libm::floorf(v) as isize - reach)
}

/// The level-0 pixels [`sample_window`] reads at centre `q` (padded pixels) under the
/// state's deformation, bicubic taps included: the top-left pixel and the size of their
/// bounding rectangle, `None` for a deformation that spreads the window over more than
/// four times its side (far beyond what a copy holds: [`Level0Patch::cover`] refuses
/// what does not fit).
fn window_reach(q: [f32; 2], s: &State, n: usize) -> Option<([isize; 2], [usize; 2])> {
    let half = (n / 2) as f32;
    // The last column sampled is the padded row's (the translated window's resampling
    // fills whole rows).
    let last = (n.next_multiple_of(LANES) - 1) as f32 - half;
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for (u, v) in [(-half, -half), (last, -half), (-half, last), (last, last)] {
        let x = q[0] + (1.0 + s.a[0]) * u + s.a[1] * v;
        let y = q[1] + s.a[2] * u + (1.0 + s.a[3]) * v;
        for (k, t) in [x, y].into_iter().enumerate() {
            lo[k] = lo[k].min(t);
            hi[k] = hi[k].max(t);
        }
    }
    let limit = 4.0 * n as f32;
    let fits = (0..2).all(|k| lo[k].is_finite() && hi[k].is_finite() && hi[k] - lo[k] < limit);
    if !fits {
        return None;
    }
    let first = corner_pixel(lo, 1);
    let size: [usize; 2] =
        core::array::from_fn(|k| (libm::floorf(hi[k]) as isize + 3 - first[k]) as usize);
    Some((first, size))
}

/// Catmull–Rom for the affine and photometric models' level 0, bilinear elsewhere.
fn window_interpolation(bicubic: bool) -> Interpolation {
    if bicubic {
        Interpolation::CatmullRom
    } else {
        Interpolation::Bilinear
    }
}

/// The next window at centre `q` (pixels of level `level`) under the state's deformation,
/// row stride `n.next_multiple_of(LANES)`.
fn sample_window(
    level: usize,
    img: &ImageView<'_, f32>,
    q: [f32; 2],
    s: &State,
    n: usize,
    out: &mut [f32],
    scratch: &mut [f32; CUBIC_SCRATCH],
) {
    let half = (n / 2) as f32;
    let ws = n.next_multiple_of(LANES);
    if s.a == [0.0; 4] {
        resample(
            window_interpolation(level == 0),
            img,
            q[0] - half,
            q[1] - half,
            ws,
            n,
            out,
            scratch,
        );
        return;
    }
    for jy in 0..n {
        let v = jy as f32 - half;
        for ix in 0..n {
            let u = ix as f32 - half;
            let x = q[0] + (1.0 + s.a[0]) * u + s.a[1] * v;
            let y = q[1] + s.a[2] * u + (1.0 + s.a[3]) * v;
            out[jy * ws + ix] = if level == 0 {
                cubic_clamped(img, x, y)
            } else {
                bilinear_clamped(img, x, y)
            };
        }
    }
}

/// One Gauss–Newton step of the affine and/or photometric model, applied to the state;
/// returns the displacement update, or `None` when the normal equations are singular.
#[allow(clippy::too_many_arguments)]
fn generic_step(
    s: &mut State,
    config: &KltConfig,
    n: usize,
    template: &ImageView<'_, f32>,
    gx: &[f32],
    gy: &[f32],
    j: &[f32],
) -> Option<[f32; 2]> {
    // Parameters: dx, dy, [a11, a12, a21, a22], [gain, bias].
    let affine = config.motion == Motion::Affine;
    let m = 2 + if affine { 4 } else { 0 } + if config.photometric { 2 } else { 0 };
    let mut hm = [[0.0f64; 8]; 8];
    let mut g = [0.0f64; 8];
    let half = (n / 2) as f32;
    let ws = n.next_multiple_of(LANES);
    for k in (0..n * ws).filter(|k| k % ws < n) {
        let tk = template_row(template, k / ws, n)
            .get(k % ws)
            .copied()
            .unwrap_or(0.0);
        let r = f64::from(j[k] - (s.gain * tk + s.bias));
        let (ax, ay) = (s.gain * gx[k], s.gain * gy[k]);
        let mut jac = [0.0f64; 8];
        jac[0] = f64::from(ax);
        jac[1] = f64::from(ay);
        let mut i = 2;
        if affine {
            let (u, v) = ((k % ws) as f32 - half, (k / ws) as f32 - half);
            jac[2] = f64::from(ax * u);
            jac[3] = f64::from(ax * v);
            jac[4] = f64::from(ay * u);
            jac[5] = f64::from(ay * v);
            i = 6;
        }
        if config.photometric {
            jac[i] = -f64::from(tk);
            jac[i + 1] = -1.0;
        }
        for a in 0..m {
            g[a] += jac[a] * r;
            for b in 0..=a {
                hm[a][b] += jac[a] * jac[b];
            }
        }
    }
    let delta = solve_spd(&mut hm, &mut g, m)?;
    let mut s2 = *s;
    s2.d[0] -= delta[0] as f32;
    s2.d[1] -= delta[1] as f32;
    let mut i = 2;
    if affine {
        for (a, d) in s2.a.iter_mut().zip(&delta[2..6]) {
            *a -= *d as f32;
        }
        i = 6;
    }
    if config.photometric {
        s2.gain -= delta[i] as f32;
        s2.bias -= delta[i + 1] as f32;
    }
    let finite = s2.d.iter().chain(&s2.a).all(|v| v.is_finite())
        && s2.gain.is_finite()
        && s2.bias.is_finite()
        && s2.gain > 0.0;
    if !finite {
        return None;
    }
    let step = [s2.d[0] - s.d[0], s2.d[1] - s.d[1]];
    *s = s2;
    Some(step)
}

/// [Σ gx·e, Σ gy·e] over slices of equal length, a multiple of [`LANES`].
fn dot2(gx: &[f32], gy: &[f32], e: &[f32]) -> [f32; 2] {
    let (mut bx, mut by) = (f32x8::ZERO, f32x8::ZERO);
    for ((x, y), e) in lanes(gx).zip(lanes(gy)).zip(lanes(e)) {
        bx = x.mul_add(e, bx);
        by = y.mul_add(e, by);
    }
    [bx.reduce_add(), by.reduce_add()]
}

#[cfg(test)]
mod tests {
    use super::{weigh, Scratch, LANES, MAX_WINDOW, WINDOW_SIGMA};

    #[test]
    fn window_weights_are_a_centred_gaussian_of_window_sigma_half_windows() {
        for n in [3usize, 15, 21, MAX_WINDOW] {
            let sc = Scratch::new(n);
            let (ws, half) = (n.next_multiple_of(LANES), (n / 2) as f32);
            let sigma = WINDOW_SIGMA * half;
            for jy in 0..n {
                for ix in 0..ws {
                    let w = sc.weights[jy * ws + ix];
                    if ix >= n {
                        assert_eq!(w, 0.0, "padding column {ix} of {n}");
                        continue;
                    }
                    let (u, v) = (ix as f32 - half, jy as f32 - half);
                    let want = (-(u * u + v * v) / (2.0 * sigma * sigma)).exp();
                    assert!((w - want).abs() < 1e-6, "{n}: ({ix}, {jy}) {w} vs {want}");
                }
            }
            assert_eq!(sc.weights[(n / 2) * ws + n / 2], 1.0);
        }
    }

    #[test]
    fn weighing_scales_the_gradients_and_sums_the_weighted_tensor() {
        let m = 3 * 2 * LANES;
        let w: Vec<f32> = (0..m).map(|i| 0.1 + (i % 7) as f32 * 0.1).collect();
        let gx: Vec<f32> = (0..m).map(|i| (i as f32 * 0.37).sin() * 20.0).collect();
        let gy: Vec<f32> = (0..m).map(|i| (i as f32 * 0.61).cos() * 15.0).collect();
        let (mut wgx, mut wgy) = (vec![0.0; m], vec![0.0; m]);
        let t = weigh(&w, [&gx, &gy], [&mut wgx, &mut wgy], m);
        let mut want = [0.0f64; 3];
        for i in 0..m {
            assert_eq!(wgx[i], w[i] * gx[i]);
            assert_eq!(wgy[i], w[i] * gy[i]);
            let (x, y, k) = (f64::from(gx[i]), f64::from(gy[i]), f64::from(w[i]));
            want[0] += k * x * x;
            want[1] += k * x * y;
            want[2] += k * y * y;
        }
        for (got, want) in t.iter().zip(want) {
            assert!(
                (f64::from(*got) - want).abs() < 1e-4 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }
}
