//! Pyramidal Lucas–Kanade (Bouguet's coarse-to-fine formulation): per point and level,
//! Gauss–Newton on the sum of squared differences between the template window in the
//! previous image and the moved window in the next one.

use crate::config::{KltConfig, Track};
use crate::job::Job;
use crate::retry::retry_doubtful;
use crate::scratch::KltScratch;
use crate::{KltError, Pyramid};

/// Height of the horizontal bands of level 0 the first pass orders the points by, pixels:
/// the windows of one band share the rows the cache holds.
pub(crate) const BAND: usize = 32;

/// Points the first pass orders at a time (a stack array of their indices).
pub(crate) const ORDER_CHUNK: usize = 512;

const _: () = assert!(
    ORDER_CHUNK <= 1 << 9,
    "the sort key holds a chunk index in 9 bits"
);

/// Tracks `points` (pixels of the image of `prev`) into the image of `next`, writing one
/// [`Track`] per point into `out`. `hints`, when given, are the predicted positions in the
/// next image (from the IMU rotation or an assistance pose), so motions far beyond the
/// pyramid's reach are followed; without them the search starts at the point itself.
///
/// ```
/// use relais_image::ImageView;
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
/// status is [`crate::Status::OutOfImage`].
pub fn track(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    points: &[[f32; 2]],
    hints: Option<&[[f32; 2]]>,
    config: &KltConfig,
    out: &mut [Track],
) -> Result<(), KltError> {
    let mut scratch = KltScratch::new();
    track_with(&mut scratch, prev, next, points, hints, config, out)
}

/// [`track`] with the caller's working memory: no scratch on the stack (see
/// [`KltScratch`]), the same results.
///
/// # Errors
/// As [`track`].
pub fn track_with(
    scratch: &mut KltScratch,
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    points: &[[f32; 2]],
    hints: Option<&[[f32; 2]]>,
    config: &KltConfig,
    out: &mut [Track],
) -> Result<(), KltError> {
    check_inputs(prev, next, points, hints, config, out)?;
    scratch.prepare(config.window);
    let job = Job {
        prev,
        next,
        points,
        hints,
        config,
        top: prev.levels() - 1,
    };
    first_pass(&job, scratch, out);
    if config.consensus_retry {
        retry_doubtful(&job, scratch, out);
    }
    Ok(())
}

/// The arguments' checks of [`track`].
fn check_inputs(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    points: &[[f32; 2]],
    hints: Option<&[[f32; 2]]>,
    config: &KltConfig,
    out: &[Track],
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
    Ok(())
}

/// Every point's first search, in chunks of [`ORDER_CHUNK`] points each taken band by
/// band ([`BAND`]) and left to right, so neighbouring windows share the cache's rows
/// (docs/benchmarks.md, "klt point order"). Each search is independent of the others,
/// so the order changes no result.
fn first_pass(job: &Job<'_, '_>, scratch: &mut KltScratch, out: &mut [Track]) {
    let (width, height) = job.prev.size();
    let points = job.points;
    // One u64 per point: band, column, then the point's index in its chunk (9 bits), so
    // the sort compares integers.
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
            out[i] = job.track_one(i, job.guess(i), job.top, scratch);
        }
    }
}
