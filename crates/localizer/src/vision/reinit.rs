//! Automatic re-initialisation (SPEC §5.2.3): SURF in zones around the model points
//! projected with the assistance pose, matched against the reference view's zones, one
//! homography per façade plane carrying the reference view's points into the frame, a
//! pose from them, then that pose confirmed against the model (and its shifts by the
//! model's spacing, `support.rs`).
//!
//! Assumptions: the reference view (the last one with valid matches) sees the same
//! façades as the frame, from a direction within a few tens of degrees; each façade is
//! a plane of the model (`ModelPoint::plane`); the assistance pose projects each point
//! within [`Settings::reinit_zone_px`] of its image (else the narrower second try).

use nalgebra::Vector2;
use relais_features::surf::{describe, detect_in_zones, Descriptor, Keypoint, SurfConfig};
use relais_features::{
    estimate_homography, match_descriptors, refine_corner, ImageView, IntegralImage, Match,
    MatchConfig, RefineConfig, Zone,
};
use relais_pose_oi::Pose;
use relais_supply_fsm::VisionResult;

use super::{view, ReferenceView, Tracked, Vision, MARGIN, ZONE_KEYPOINTS};
#[cfg(doc)]
use crate::config::Settings;

/// A SURF keypoint of a model point's zone, with its descriptor.
type ZoneKeypoint = (usize, Keypoint, Descriptor);

/// SURF keypoints and descriptors of the `zones` (model point, zone) of `img`, its
/// integral image computed into `buf`.
fn describe_zones(
    img: &ImageView<'_, u8>,
    buf: &mut [u32],
    zones: &[(usize, Zone)],
    surf: &SurfConfig,
    surf_buf: &mut [f32],
) -> Vec<ZoneKeypoint> {
    let mut out: Vec<ZoneKeypoint> = Vec::new();
    if let Ok(ii) = IntegralImage::compute(img, buf) {
        for (model, zone) in zones {
            if let Ok(kps) = detect_in_zones::<ZONE_KEYPOINTS>(&ii, surf, &[*zone], surf_buf) {
                out.extend(kps.iter().map(|k| (*model, *k, describe(&ii, k))));
            }
        }
    }
    out
}

impl Vision {
    /// Automatic re-initialisation (SPEC §5.2.3) on the current frame with the
    /// assistance pose `al`.
    pub fn reinit(&mut self, al: &Pose) -> VisionResult {
        self.on_frame(|v, image| v.reinit_on(image, al))
    }

    fn reinit_on(&mut self, image: &[u8], al: &Pose) -> VisionResult {
        let (w, h) = (self.width, self.height);
        let Some(mut reference) = self.reference.take() else {
            return self.solve(Vec::new());
        };
        let mut result = self.reinit_with(
            &mut reference,
            image,
            al,
            w,
            h,
            self.settings.reinit_zone_px,
        );
        if result.pose.is_none() {
            match self.settings.reinit_narrow_zone_px {
                Some(narrow) if narrow < self.settings.reinit_zone_px => {
                    result = self.reinit_with(&mut reference, image, al, w, h, narrow);
                }
                _ => {}
            }
        }
        self.reference = Some(reference);
        result
    }

    /// One try with zones of radius `zone_px` around the assistance projections.
    fn reinit_with(
        &mut self,
        reference: &mut ReferenceView,
        image: &[u8],
        al: &Pose,
        w: usize,
        h: usize,
        zone_px: f32,
    ) -> VisionResult {
        let (Some(cur), Some(refv)) = (view(image, w, h), view(&reference.image, w, h)) else {
            return self.solve(Vec::new());
        };
        let cached = reference.keypoints.take();
        let points = &reference.points;
        let (ref_kp, cur_kp) = self.describe_reinit_zones(points, cached, &refv, &cur, al, zone_px);
        let config = MatchConfig::default()
            .with_ratio(self.settings.reinit_match_ratio)
            .with_mutual(true);
        let qd: Vec<Descriptor> = ref_kp.iter().map(|k| k.2).collect();
        let td: Vec<Descriptor> = cur_kp.iter().map(|k| k.2).collect();
        let matched = match_descriptors::<2048>(&qd, &td, &config, |q, t| {
            ref_kp[q].0 == cur_kp[t].0 && ref_kp[q].1.dark_blob == cur_kp[t].1.dark_blob
        });
        let Ok(matches) = matched else {
            return self.solve(Vec::new());
        };
        let candidates = self.homography_candidates(reference, &cur, &matches, (&ref_kp, &cur_kp));
        reference.keypoints = Some(ref_kp);
        let result = self.solve(candidates);
        self.keep_inliers();
        self.confirm_reinit(&cur, result)
    }

    /// SURF keypoints and descriptors per model point in the reference view's zones
    /// around its `points` (`cached` when an earlier try computed them: the reference
    /// does not change while vision is off) and in the frame's zones around the
    /// assistance projections.
    fn describe_reinit_zones(
        &mut self,
        points: &[Tracked],
        cached: Option<Vec<ZoneKeypoint>>,
        refv: &ImageView<'_, u8>,
        cur: &ImageView<'_, u8>,
        al: &Pose,
        zone_px: f32,
    ) -> (Vec<ZoneKeypoint>, Vec<ZoneKeypoint>) {
        let surf = SurfConfig::default().with_upright(true).with_octaves(2);
        let reference_px = self.settings.reinit_reference_zone_px;
        let zones_ref: Vec<(usize, Zone)> = points
            .iter()
            .filter_map(|t| {
                Zone::new(t.px[0], t.px[1], reference_px)
                    .ok()
                    .map(|z| (t.model, z))
            })
            .collect();
        let zones_cur: Vec<(usize, Zone)> = points
            .iter()
            .filter_map(|t| {
                let px = self.project(al, t.model)?;
                Zone::new(px.x as f32, px.y as f32, zone_px)
                    .ok()
                    .map(|z| (t.model, z))
            })
            .collect();
        let ref_kp = match cached {
            Some(k) => k,
            None => describe_zones(refv, &mut self.ii_ref, &zones_ref, &surf, &mut self.surf),
        };
        let cur_kp = describe_zones(cur, &mut self.ii, &zones_cur, &surf, &mut self.surf);
        (ref_kp, cur_kp)
    }

    /// One homography per plane of the model (façade) from the matches of its zones, and
    /// the reference view's points of that plane carried into the frame by it, each
    /// snapped to the frame's corner within [`Settings::reinit_snap_px`].
    fn homography_candidates(
        &mut self,
        reference: &ReferenceView,
        cur: &ImageView<'_, u8>,
        matches: &[Match],
        (ref_kp, cur_kp): (&[ZoneKeypoint], &[ZoneKeypoint]),
    ) -> Vec<Tracked> {
        let s = self.settings;
        let planes = self
            .model
            .iter()
            .map(|m| m.plane)
            .max()
            .map_or(0, |p| p + 1);
        let mut candidates = Vec::new();
        for plane in 0..planes {
            let (a, b): (Vec<Vector2<f64>>, Vec<Vector2<f64>>) = matches
                .iter()
                .filter(|m| self.model[ref_kp[m.query].0].plane == plane)
                .map(|m| {
                    let (r, c) = (&ref_kp[m.query].1, &cur_kp[m.train].1);
                    (
                        Vector2::new(f64::from(r.x), f64::from(r.y)),
                        Vector2::new(f64::from(c.x), f64::from(c.y)),
                    )
                })
                .unzip();
            if a.len() < s.reinit_min_plane_matches {
                continue;
            }
            let mut mask = vec![false; a.len()];
            let (threshold, iterations) = (s.reinit_homography_px, s.reinit_homography_iterations);
            let estimate =
                estimate_homography(&a, &b, threshold, iterations, &mut self.rng, &mut mask);
            let Ok(Some(est)) = estimate else {
                continue;
            };
            if est.inlier_count < s.reinit_min_plane_matches {
                continue;
            }
            let on_plane = reference
                .points
                .iter()
                .filter(|t| self.model[t.model].plane == plane);
            for t in on_plane {
                let p = Vector2::new(f64::from(t.px[0]), f64::from(t.px[1]));
                if let Some(px) = est.h.apply(&p).and_then(|q| self.snap(cur, q)) {
                    candidates.push(Tracked { model: t.model, px });
                }
            }
        }
        candidates
    }

    /// The frame's corner nearest a transferred point `q` (px), if `q` keeps
    /// [`MARGIN`] from the border and the corner lies within
    /// [`Settings::reinit_snap_px`] of it.
    fn snap(&self, cur: &ImageView<'_, u8>, q: Vector2<f64>) -> Option<[f32; 2]> {
        let (w, h) = (self.width as f64, self.height as f64);
        if q.x < MARGIN || q.y < MARGIN || q.x > w - MARGIN || q.y > h - MARGIN {
            return None;
        }
        let (x, y) = refine_corner(cur, q.x as f32, q.y as f32, &RefineConfig::default())
            .ok()
            .flatten()?;
        ((f64::from(x) - q.x).hypot(f64::from(y) - q.y) < self.settings.reinit_snap_px)
            .then_some([x, y])
    }

    /// The re-initialised pose confirmed against the model: the homography may map the
    /// reference view onto a look-alike bay or floor of the façade (the zones around an
    /// assistance projection a bay off hold more of its corners than of the points' own),
    /// so the shift by the model's spacing that more model points bear out is re-solved;
    /// a pose the model's points do not bear out ([`Settings::reinit_min_support`]) is
    /// dropped.
    fn confirm_reinit(&mut self, cur: &ImageView<'_, u8>, result: VisionResult) -> VisionResult {
        let Some(pose) = result.pose else {
            return result;
        };
        let mut ii_buf = core::mem::take(&mut self.ii);
        let Ok(ii) = IntegralImage::compute(cur, &mut ii_buf) else {
            self.ii = ii_buf;
            return VisionResult {
                pose: None,
                ..result
            };
        };
        let (support, confirmed) = self.confirm(cur, &ii, &pose);
        let kept = (result, self.tracked.clone(), support);
        let chosen = match self.shift_in(cur, &ii, &pose, support) {
            Some(shifted) => Some(shifted),
            // Every model point the pose confirms, not only the reference view's (which may
            // be few: a reference taken in a partial occlusion held 9, below the
            // validation's 10, while the right pose confirmed 20 of 20): solved again from
            // them.
            None if support.share() >= self.settings.reinit_min_support
                && confirmed.len() > kept.1.len() =>
            {
                self.solved(confirmed).map(|(_, r, t)| (r, t, support))
            }
            None => None,
        };
        self.ii = ii_buf;
        let (result, tracked, support) = chosen.unwrap_or(kept);
        self.inliers = vec![true; tracked.len()];
        self.tracked = tracked;
        if support.share() < self.settings.reinit_min_support {
            self.tracked.clear();
            self.inliers.clear();
            return VisionResult {
                pose: None,
                ..result
            };
        }
        result
    }
}
