//! The consensus retry: doubtful points searched again from their neighbours' motion
//! ([`crate::KltConfig::consensus_retry`]).

use crate::config::{Status, Track, CONSENSUS_MIN};
use crate::job::Job;
use crate::scratch::KltScratch;
use crate::window::within;

/// Residuals the median residual is taken over at most (evenly spread over the tracked
/// points), so it needs no allocation.
pub(crate) const CONSENSUS_SAMPLES: usize = 255;

/// A tracked point whose residual exceeds this many times the median residual of the
/// first pass is doubtful: searched again, and not a neighbour a search starts from.
pub(crate) const DOUBT_FACTOR: f32 = 3.0;

/// Points scanned at most for a doubtful point's neighbours.
pub(crate) const NEIGHBOUR_SCAN: usize = 2048;

/// Top pyramid level of the first second search.
pub(crate) const RETRY_TOP: usize = 1;

/// The median final residual of the tracked points (of up to [`CONSENSUS_SAMPLES`] of
/// them, evenly spread), grey levels; `None` with fewer than [`CONSENSUS_MIN`].
pub(crate) fn median_residual(out: &[Track]) -> Option<f32> {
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
pub(crate) fn neighbour_shift(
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

/// The second search of the first pass's doubtful points (see
/// [`crate::KltConfig::consensus_retry`]), each result replacing the first only when it
/// is tracked with a residual within [`DOUBT_FACTOR`] times the first pass's median.
pub(crate) fn retry_doubtful(job: &Job<'_, '_>, scratch: &mut KltScratch, out: &mut [Track]) {
    let Some(residual) = median_residual(out) else {
        return;
    };
    let trusted = DOUBT_FACTOR * residual;
    let (w, h) = job.prev.size();
    for i in 0..job.points.len() {
        let (p, first) = (job.points[i], out[i]);
        let doubtful = match first.status {
            Status::OutOfImage | Status::LargeResidual => within(p[0], p[1], w, h, 0.0),
            Status::Tracked => first.error.is_some_and(|e| e > trusted),
            Status::LowTexture | Status::FbMismatch => false,
        };
        if !doubtful {
            continue;
        }
        let Some(shift) = neighbour_shift(job.points, out, |j| job.guess(j), i, trusted) else {
            continue;
        };
        let g = job.guess(i);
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
        let shallow = RETRY_TOP.min(job.top);
        for from in core::iter::once(shallow).chain((job.top > shallow).then_some(job.top)) {
            let second = job.track_one(i, again, from, scratch);
            // A found point must look like the first pass's, not doubtful itself (so a
            // doubtful tracked point is replaced only by a smaller residual).
            let plausible = second.error.is_some_and(|e| e <= trusted);
            if second.status == Status::Tracked && plausible {
                out[i] = second;
                break;
            }
        }
    }
}
