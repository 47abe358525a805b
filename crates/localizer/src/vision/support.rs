//! Whether a pose is borne out by the model in an image: every model point is a corner
//! (a window cross) with a reference descriptor, so under a right pose nearly every model
//! point in view has a Harris corner at its projection that looks like it. A pose shifted
//! onto a look-alike bay or floor of a façade misses the points the bays' irregular
//! spacing moves and those beyond the façade's ends; one shifted by half a window finds
//! corners (the frames' T-junctions) that do not look like the crosses.
//! [`Vision::best_lattice_shift`] looks for the pose shifted by the model's own spacing
//! that more points bear out.

use nalgebra::Vector2;
use relais_features::surf::describe;
use relais_features::{ImageView, IntegralImage};
use relais_pose_oi::Pose;
use relais_supply_fsm::VisionResult;

use super::{keypoint, view, Tracked, Vision};

/// Distance from a model point's projection within which a Harris corner confirms it
/// ([`Vision::model_support`]), px.
pub const SUPPORT_PX: f32 = 2.0;
/// Distance from a shifted projection within which a corner supports a shift
/// ([`Vision::best_lattice_shift`]): the spacing varies across the image with the
/// perspective, px.
const SHIFT_PX: f32 = 6.0;
/// Offsets between neighbouring projections closer than this are the same shift, px.
const SHIFT_MERGE_PX: f64 = 12.0;
/// Neighbours per projected point whose offsets are candidate shifts.
const SHIFT_NEIGHBOURS: usize = 4;
/// Points a candidate shift must come from (a shift of the lattice, not one pair).
const SHIFT_MIN_PAIRS: usize = 3;
/// Confirmed points more than the unshifted pose's that a shifted pose must have.
const SHIFT_MARGIN: usize = 2;
/// Matches a shift needs to be solved for a pose.
const SHIFT_MIN_MATCHES: usize = 6;

/// How many of the model points in view under a pose have a corner at their projection
/// that looks like them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ModelSupport {
    /// Model points with a Harris corner within [`SUPPORT_PX`] of their projection whose
    /// SURF descriptor is within
    /// [`Settings::max_descriptor_distance`](crate::Settings::max_descriptor_distance) of
    /// the point's own (a corner alone for a point without a descriptor).
    pub confirmed: usize,
    /// Model points projected inside the image (in front of the camera, 12 px from the
    /// edges).
    pub in_view: usize,
}

impl ModelSupport {
    /// confirmed / in view (0 with none in view).
    pub fn share(&self) -> f64 {
        if self.in_view == 0 {
            0.0
        } else {
            self.confirmed as f64 / self.in_view as f64
        }
    }
}

impl Vision {
    /// The model points in view under `pose` (R_CW, metres) in `image` (row-major grey
    /// levels, the camera's size) and how many have a Harris corner within
    /// [`SUPPORT_PX`] of their projection that looks like them (their SURF descriptors
    /// within `max_descriptor_distance`: a pose shifted by half a window puts the crosses
    /// on the frame's T-junctions, corners too). The re-initialisation drops poses with a
    /// share below [`Settings::reinit_min_support`](crate::Settings::reinit_min_support).
    pub fn model_support(&mut self, image: &[u8], pose: &Pose) -> ModelSupport {
        let Some(img) = view(image, self.width, self.height) else {
            return ModelSupport::default();
        };
        let mut buf = core::mem::take(&mut self.ii);
        let support = match IntegralImage::compute(&img, &mut buf) {
            Ok(ii) => self.support_in(&img, &ii, pose),
            Err(_) => ModelSupport::default(),
        };
        self.ii = buf;
        support
    }

    /// The tracker's points found again around their projections under `pose` (a pose
    /// from elsewhere: a locator over other points): the model points confirmed by a
    /// Harris corner that looks like them, solved (RANSAC + OI) and kept as the tracked
    /// points. No pose (and the tracked points unchanged) when fewer than
    /// [`Settings::reinit_min_support`](crate::Settings) of the points in view are
    /// confirmed or they do not solve.
    pub fn acquire(&mut self, image: &[u8], pose: &Pose) -> VisionResult {
        let none = VisionResult {
            pose: None,
            points: 0,
            reprojection_mse: f64::INFINITY,
        };
        let Some(img) = view(image, self.width, self.height) else {
            return none;
        };
        let mut buf = core::mem::take(&mut self.ii);
        let found = IntegralImage::compute(&img, &mut buf)
            .ok()
            .map(|ii| self.confirm(&img, &ii, pose));
        self.ii = buf;
        let Some((support, confirmed)) = found else {
            return none;
        };
        if support.share() < self.settings.reinit_min_support {
            return VisionResult {
                points: support.confirmed,
                ..none
            };
        }
        // The points being tracked stay as they were unless the acquired ones solve.
        let kept = (self.tracked.clone(), self.inliers.clone());
        match self.solved(confirmed) {
            Some((_, result, _)) => result,
            None => {
                (self.tracked, self.inliers) = kept;
                none
            }
        }
    }

    /// [`Vision::model_support`] on a view and its integral image.
    pub(super) fn support_in(
        &mut self,
        image: &ImageView<'_, u8>,
        ii: &IntegralImage<'_>,
        pose: &Pose,
    ) -> ModelSupport {
        self.confirm(image, ii, pose).0
    }

    /// [`Vision::model_support`] and the confirming corners as matches.
    pub(super) fn confirm(
        &mut self,
        image: &ImageView<'_, u8>,
        ii: &IntegralImage<'_>,
        pose: &Pose,
    ) -> (ModelSupport, Vec<Tracked>) {
        let points = self.in_view(pose);
        let found: Vec<Tracked> = points
            .iter()
            .filter_map(|&(i, u)| self.corner_at(image, ii, i, u, SUPPORT_PX))
            .collect();
        let support = ModelSupport {
            confirmed: found.len(),
            in_view: points.len(),
        };
        (support, found)
    }

    /// The pose among the shifts of `pose` by the model's own spacing (one bay across,
    /// one floor up or down) that more model points bear out, with its support, when one
    /// beats `pose` by two confirmed points; `None` otherwise (or for an image of the
    /// wrong size). The candidate shifts are the offsets from each projected point to its
    /// nearest projected neighbours that at least three points share; a corner within
    /// 6 px of a shifted projection that looks like the point is a match, and the matches
    /// of each shift are solved (RANSAC + OI) for its pose. The points being tracked are
    /// left as they were.
    pub fn best_lattice_shift(
        &mut self,
        image: &[u8],
        pose: &Pose,
    ) -> Option<(Pose, ModelSupport)> {
        let img = view(image, self.width, self.height)?;
        let mut buf = core::mem::take(&mut self.ii);
        // The tracked points are the solver's working set: kept as they were.
        let tracked = (
            core::mem::take(&mut self.tracked),
            core::mem::take(&mut self.inliers),
        );
        let found = IntegralImage::compute(&img, &mut buf).ok().and_then(|ii| {
            let base = self.support_in(&img, &ii, pose);
            self.shift_in(&img, &ii, pose, base)
        });
        (self.tracked, self.inliers) = tracked;
        self.ii = buf;
        found.and_then(|(r, _, s)| r.pose.map(|p| (p, s)))
    }

    /// [`Vision::best_lattice_shift`] from `pose`, whose support is `base`: the shifted
    /// pose's result, its inlier matches and its support.
    pub(super) fn shift_in(
        &mut self,
        image: &ImageView<'_, u8>,
        ii: &IntegralImage<'_>,
        pose: &Pose,
        base: ModelSupport,
    ) -> Option<(VisionResult, Vec<Tracked>, ModelSupport)> {
        let points = self.in_view(pose);
        let mut best: Option<(VisionResult, Vec<Tracked>, ModelSupport)> = None;
        for d in candidate_shifts(&points) {
            let matches: Vec<Tracked> = points
                .iter()
                .filter_map(|&(i, u)| self.corner_at(image, ii, i, u + d, SHIFT_PX))
                .collect();
            if matches.len() < SHIFT_MIN_MATCHES {
                continue;
            }
            let Some(p) = self.solve(matches).pose else {
                continue;
            };
            // Solved again from every model point the shifted pose confirms (the shift's
            // matches are only within 6 px).
            let (_, confirmed) = self.confirm(image, ii, &p);
            let Some((p, result, inliers)) = self.solved(confirmed) else {
                continue;
            };
            let support = self.support_in(image, ii, &p);
            let better = match &best {
                None => support.confirmed >= base.confirmed + SHIFT_MARGIN,
                Some(b) => support.confirmed > b.2.confirmed,
            };
            if better {
                best = Some((result, inliers, support));
            }
        }
        best
    }

    /// The pose of `matches` (RANSAC + OI), the result and the inliers, when they give one.
    pub(super) fn solved(
        &mut self,
        matches: Vec<Tracked>,
    ) -> Option<(Pose, VisionResult, Vec<Tracked>)> {
        let result = self.solve(matches);
        self.keep_inliers();
        result.pose.map(|p| (p, result, self.tracked.clone()))
    }

    /// The model points projected inside the image under `pose`.
    fn in_view(&self, pose: &Pose) -> Vec<(usize, Vector2<f64>)> {
        (0..self.model.len())
            .filter_map(|i| self.project(pose, i).map(|u| (i, u)))
            .collect()
    }

    /// The strongest Harris corner near `u` (refined), as model point `i`'s match, if it
    /// is within `within` px of `u` and its SURF descriptor (upright, at the model's
    /// scale) within `max_descriptor_distance` of the point's, when the point has one.
    fn corner_at(
        &mut self,
        image: &ImageView<'_, u8>,
        ii: &IntegralImage<'_>,
        i: usize,
        u: Vector2<f64>,
        within: f32,
    ) -> Option<Tracked> {
        let c = *self
            .corner_near(image, u.x as f32, u.y as f32, within + 2.0, 1)
            .first()?;
        let d = (f64::from(c[0]) - u.x).hypot(f64::from(c[1]) - u.y);
        if !(d < f64::from(within)) {
            return None;
        }
        let looks_like = self.model[i].descriptor.is_none_or(|r| {
            let k = keypoint(&c, self.settings.descriptor_scale);
            describe(ii, &k).distance2(&r).sqrt() <= self.settings.max_descriptor_distance
        });
        looks_like.then_some(Tracked { model: i, px: c })
    }
}

/// The offsets from each projected point to its [`SHIFT_NEIGHBOURS`] nearest (and any as
/// near as the last of them), merged within [`SHIFT_MERGE_PX`] (a running mean), kept
/// when [`SHIFT_MIN_PAIRS`] share them; the most shared first.
fn candidate_shifts(points: &[(usize, Vector2<f64>)]) -> Vec<Vector2<f64>> {
    let mut clusters: Vec<(Vector2<f64>, usize)> = Vec::new();
    for (k, &(_, u)) in points.iter().enumerate() {
        let mut near: Vec<Vector2<f64>> = points
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(_, &(_, v))| v - u)
            .collect();
        near.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        // The nearest ones, with those as near as the last of them (within 5 %): which of
        // two equally near neighbours counts does not then depend on rounding.
        let reach = near
            .get(SHIFT_NEIGHBOURS.min(near.len()).saturating_sub(1))
            .map_or(0.0, |d| 1.05 * d.norm());
        for d in near.into_iter().take_while(|d| d.norm() <= reach) {
            match clusters
                .iter_mut()
                .find(|(c, _)| (c - d).norm() < SHIFT_MERGE_PX)
            {
                Some((c, n)) => {
                    *n += 1;
                    *c += (d - *c) / *n as f64;
                }
                None => clusters.push((d, 1)),
            }
        }
    }
    clusters.retain(|&(_, n)| n >= SHIFT_MIN_PAIRS);
    clusters.sort_by_key(|c| core::cmp::Reverse(c.1));
    clusters.into_iter().map(|(c, _)| c).collect()
}

#[cfg(test)]
mod tests {
    use super::candidate_shifts;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    proptest! {
        /// The shifts are offsets between the points, so the same wherever the points
        /// are moved together, and on a lattice they are lattice vectors.
        #[test]
        fn shifts_do_not_depend_on_where_the_lattice_is(
            cols in 2usize..6,
            rows in 2usize..4,
            across in 60.0f64..120.0,
            down in 60.0f64..120.0,
            at in (-500.0f64..500.0, -500.0f64..500.0),
        ) {
            let lattice = |o: Vector2<f64>| -> Vec<(usize, Vector2<f64>)> {
                (0..cols * rows)
                    .map(|k| {
                        let (c, r) = ((k % cols) as f64, (k / cols) as f64);
                        (k, o + Vector2::new(across * c, down * r))
                    })
                    .collect()
            };
            let here = candidate_shifts(&lattice(Vector2::zeros()));
            let there = candidate_shifts(&lattice(Vector2::new(at.0, at.1)));
            prop_assert_eq!(here.len(), there.len());
            for (a, b) in here.iter().zip(&there) {
                prop_assert!((a - b).norm() < 1e-6, "{:?} vs {:?}", a, b);
            }
            // Each is a lattice vector.
            for s in &here {
                let (i, j) = (s.x / across, s.y / down);
                let whole = (i - i.round()).abs() < 1e-6 && (j - j.round()).abs() < 1e-6;
                prop_assert!(whole && s.norm() > 1.0, "{:?}", s);
            }
        }
    }

    #[test]
    fn a_lattice_gives_its_spacings_as_shifts_and_scattered_points_none() {
        // A 4 × 3 lattice, 90 px across and 85 down.
        let lattice: Vec<(usize, Vector2<f64>)> = (0..12)
            .map(|k| {
                let (c, r) = ((k % 4) as f64, (k / 4) as f64);
                (k, Vector2::new(100.0 + 90.0 * c, 80.0 + 85.0 * r))
            })
            .collect();
        let shifts = candidate_shifts(&lattice);
        for want in [[90.0, 0.0], [-90.0, 0.0], [0.0, 85.0], [0.0, -85.0]] {
            let want = Vector2::new(want[0], want[1]);
            assert!(
                shifts.iter().any(|s| (s - want).norm() < 1e-9),
                "{want:?} in {shifts:?}"
            );
        }
        // Three points far apart in no pattern: no offset is shared.
        let scattered = [
            (0, Vector2::new(10.0, 10.0)),
            (1, Vector2::new(300.0, 47.0)),
            (2, Vector2::new(120.0, 400.0)),
        ];
        assert!(candidate_shifts(&scattered).is_empty());
    }
}
