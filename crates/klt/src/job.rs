//! One tracking call's checked inputs, and one point's search with its forward–backward
//! check.

use crate::config::{KltConfig, Status, Track};
use crate::point::PointSearch;
use crate::scratch::KltScratch;
use crate::Pyramid;

/// One call's inputs, checked.
pub(crate) struct Job<'j, 'p> {
    pub(crate) prev: &'j Pyramid<'p>,
    pub(crate) next: &'j Pyramid<'p>,
    pub(crate) points: &'j [[f32; 2]],
    pub(crate) hints: Option<&'j [[f32; 2]]>,
    pub(crate) config: &'j KltConfig,
    /// The top pyramid level.
    pub(crate) top: usize,
}

impl Job<'_, '_> {
    /// Where point `i`'s search starts in the next image: its hint, or the point itself.
    pub(crate) fn guess(&self, i: usize) -> [f32; 2] {
        self.hints.map_or(self.points[i], |h| h[i])
    }

    /// Point `i` from level `from` down, its search started at `at`, then the
    /// forward–backward check when it is on.
    pub(crate) fn track_one(
        &self,
        i: usize,
        at: [f32; 2],
        from: usize,
        sc: &mut KltScratch,
    ) -> Track {
        track_checked(
            self.prev,
            self.next,
            self.points[i],
            at,
            from,
            self.config,
            sc,
        )
    }
}

/// One point from pyramid level `top` down, then the forward–backward check when it is on.
pub(crate) fn track_checked(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    p: [f32; 2],
    guess: [f32; 2],
    top: usize,
    config: &KltConfig,
    scratch: &mut KltScratch,
) -> Track {
    let mut o = PointSearch::new(prev, next, config, p, top).run(guess, scratch);
    if let (Status::Tracked, Some(limit)) = (o.status, config.fb_threshold) {
        // Back from the result, with the hinted motion reversed.
        let back_guess = [o.x - (guess[0] - p[0]), o.y - (guess[1] - p[1])];
        let back = PointSearch::new(next, prev, config, [o.x, o.y], top).run(back_guess, scratch);
        let gap = libm::hypotf(back.x - p[0], back.y - p[1]);
        if back.status != Status::Tracked || !(gap <= limit) {
            o.status = Status::FbMismatch;
        }
    }
    o
}
