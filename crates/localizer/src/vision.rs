//! The vision subsystem (SPEC §3, §5.2.3): semi-automatic initialisation (Harris corners
//! in zones around the projected model, SURF descriptors, nearest reference descriptor),
//! KLT tracking with IMU-predicted displacements, RANSAC + OI pose, re-acquisition of
//! lost points, and automatic re-initialisation (SURF in zones predicted by the
//! assistance pose, matched against the last good view, one homography per façade; the
//! pose then checked against the model and its shifts by the model's spacing, `support`).

use nalgebra::{Vector2, Vector3};
use relais_camera_model::Camera;
use relais_features::surf::{describe, Descriptor, Keypoint, SurfConfig};
use relais_features::{
    corners_in_zone, refine_corner, HarrisConfig, ImageView, IntegralImage, RefineConfig, Zone,
};
use relais_klt::{track, KltConfig, Status, Track};
use relais_pose_oi::{pose_covariance, solve_robust, Pose, PoseCovariance, RobustConfig};
use relais_ransac::SplitMix64;
use relais_supply_fsm::VisionResult;

use crate::config::{ModelPoint, Settings};

mod frames;
mod reinit;
mod support;

use frames::Frames;
pub use support::{ModelSupport, SUPPORT_PX};

/// A model point followed in the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracked {
    /// Index of the model point.
    pub model: usize,
    /// Pixel, px.
    pub px: [f32; 2],
}

/// The last view with valid 2D/3D matches: the reference of re-initialisation.
#[derive(Debug, Clone)]
struct ReferenceView {
    image: Vec<u8>,
    points: Vec<Tracked>,
    /// SURF keypoints and descriptors of its zones, computed at the first attempt and
    /// reused by the following ones (the reference does not change while vision is off).
    keypoints: Option<Vec<(usize, Keypoint, Descriptor)>>,
}

/// Pixels of the image border a point must keep away from, px.
const MARGIN: f64 = 12.0;
/// Nearest depth at which a model point is projected, m: a point closer to the camera
/// centre than this is left out (no scene the system is used on comes nearer; a desk
/// object at 30 cm is still in).
const NEAR_M: f64 = 0.05;
/// SURF keypoints kept per zone at re-initialisation.
const ZONE_KEYPOINTS: usize = 24;
/// Largest residual a tracked point adds to the reprojection error, px.
const RESIDUAL_CAP_PX: f64 = 1000.0;

/// The vision subsystem. Allocated once, in [`Vision::new`]: the two frames and their
/// pyramids, the integral images, the Harris and SURF scratch. Allocated per call: the
/// lists of points (tracked points, KLT hints and results, candidate matches, RANSAC's
/// inputs, a few hundred elements a frame) and, at re-initialisation, the zones'
/// keypoints and descriptors; the reference view's image is allocated once and copied
/// into afterwards.
#[derive(Debug)]
pub struct Vision {
    camera: Camera,
    model: Vec<ModelPoint>,
    settings: Settings,
    width: usize,
    height: usize,
    tracked: Vec<Tracked>,
    /// Inlier flags of `tracked` from the last pose.
    inliers: Vec<bool>,
    /// The previous and the current frame with their pyramids.
    frames: Frames,
    ii: Vec<u32>,
    ii_ref: Vec<u32>,
    harris: Vec<f32>,
    surf: Vec<f32>,
    reference: Option<ReferenceView>,
    rng: SplitMix64,
}

fn view(image: &[u8], w: usize, h: usize) -> Option<ImageView<'_, u8>> {
    ImageView::new(image, w, h, w).ok()
}

impl Vision {
    /// The subsystem for `camera` and `model`.
    pub fn new(camera: Camera, model: Vec<ModelPoint>, settings: Settings) -> Vision {
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let surf = SurfConfig::default().buffer_len(w, h);
        Vision {
            camera,
            settings,
            width: w,
            height: h,
            tracked: Vec::with_capacity(model.len()),
            inliers: Vec::with_capacity(model.len()),
            model,
            frames: Frames::new(w, h),
            ii: vec![0; IntegralImage::buffer_len(w, h)],
            ii_ref: vec![0; IntegralImage::buffer_len(w, h)],
            harris: vec![0.0; HarrisConfig::scratch_len(w, h) + 256 * 256],
            surf: vec![0.0; surf],
            reference: None,
            rng: SplitMix64::new(settings.seed),
        }
    }

    /// How far a horizontal position error of `sigma_m` (m) moves the model in the image
    /// from `pose`, px: f σ / d with d the median depth of the model points in front of
    /// the camera. `None` when none is.
    pub fn position_spread_px(&self, pose: &Pose, sigma_m: f64) -> Option<f64> {
        let mut depths: Vec<f64> = self
            .model
            .iter()
            .map(|m| (pose.r_cw * m.p_w + pose.t_cw).z)
            .filter(|z| *z > 0.0)
            .collect();
        if depths.is_empty() || !sigma_m.is_finite() {
            return None;
        }
        let mid = depths.len() / 2;
        let (_, d, _) = depths.select_nth_unstable_by(mid, f64::total_cmp);
        Some(self.camera.intrinsics().fx * sigma_m / *d)
    }

    /// The points currently tracked.
    pub fn tracked(&self) -> &[Tracked] {
        &self.tracked
    }

    /// The tracked points the last pose fit (RANSAC inliers): model point (W, m) and
    /// pixel (px).
    pub fn inlier_matches(&self) -> impl Iterator<Item = (Vector3<f64>, [f32; 2])> + '_ {
        self.tracked
            .iter()
            .zip(&self.inliers)
            .filter(|(_, inlier)| **inlier)
            .map(|(t, _)| (self.model[t.model].p_w, t.px))
    }

    /// Image width and height, px.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Follows `points` from now on (model point, pixel): the inliers of a pose found
    /// another way.
    pub fn seed(&mut self, points: &[(usize, Vector2<f64>)]) {
        self.tracked = points
            .iter()
            .filter(|(i, _)| *i < self.model.len())
            .map(|(i, px)| Tracked {
                model: *i,
                px: [px.x as f32, px.y as f32],
            })
            .collect();
        self.inliers = vec![true; self.tracked.len()];
    }

    /// Forgets the tracked points (vision was rejected).
    pub fn clear(&mut self) {
        self.tracked.clear();
        self.inliers.clear();
    }

    /// Starts a frame: `image` (the camera's size, grey) is the frame the next
    /// [`Vision::init`], [`Vision::track`], [`Vision::accept`] and [`Vision::reinit`]
    /// work on, until [`Vision::end_frame`]. `false` when it is not the camera's size
    /// (those calls then find no pose).
    pub fn begin_frame(&mut self, image: &[u8]) -> bool {
        self.frames.begin(image)
    }

    /// Ends the frame: it becomes the previous frame of the next KLT step, with the
    /// pyramid [`Vision::track`] built for it.
    pub fn end_frame(&mut self) {
        self.frames.advance();
    }

    /// Runs `f` on the current frame's pixels (moved out of `frames` meanwhile, so `f`
    /// may use the rest of `self`).
    fn on_frame<R>(&mut self, f: impl FnOnce(&mut Self, &[u8]) -> R) -> R {
        let frame = self.frames.take_current();
        let r = f(self, &frame);
        self.frames.put_current(frame);
        r
    }

    fn project(&self, pose: &Pose, i: usize) -> Option<Vector2<f64>> {
        let pc = pose.transform(&self.model[i].p_w);
        if !(pc.z > NEAR_M) {
            return None;
        }
        let px = self.camera.project(&pc).ok()?;
        let inside = px.x > MARGIN
            && px.y > MARGIN
            && px.x < self.width as f64 - MARGIN
            && px.y < self.height as f64 - MARGIN;
        inside.then_some(px)
    }

    /// RANSAC (P3P + MSAC) + OI on `matches`; sets `tracked`/`inliers`.
    fn solve(&mut self, matches: Vec<Tracked>) -> VisionResult {
        let none = VisionResult {
            pose: None,
            points: matches.len(),
            reprojection_mse: f64::INFINITY,
        };
        self.tracked = matches;
        self.inliers = vec![false; self.tracked.len()];
        if self.tracked.len() < 4 {
            return none;
        }
        let pts: Vec<Vector3<f64>> = self
            .tracked
            .iter()
            .map(|t| self.model[t.model].p_w)
            .collect();
        let px: Vec<Vector2<f64>> = self
            .tracked
            .iter()
            .map(|t| Vector2::new(f64::from(t.px[0]), f64::from(t.px[1])))
            .collect();
        let mut scratch = vec![Vector2::zeros(); pts.len()];
        let config = RobustConfig::default().with_threshold_px(self.settings.ransac_threshold_px);
        match solve_robust(
            &self.camera,
            &pts,
            &px,
            &config,
            &mut self.rng,
            &mut scratch,
            &mut self.inliers,
        ) {
            Ok(Some(sol)) => VisionResult {
                pose: Some(sol.pose),
                points: sol.inlier_count,
                reprojection_mse: sol.reprojection.rms_px * sol.reprojection.rms_px,
            },
            _ => none,
        }
    }

    /// The covariance of `pose` from the tracked points it fits within the RANSAC
    /// threshold, for independent pixel errors of their residuals' σ (Σ r² / (2n − 6), at
    /// least [`Settings::pose_sigma_floor_px`]). `None` with fewer than 6 such points.
    pub fn pose_covariance(&self, pose: &Pose) -> Option<PoseCovariance> {
        let threshold = self.settings.ransac_threshold_px;
        let mut pts = Vec::with_capacity(self.tracked.len());
        let mut px = Vec::with_capacity(self.tracked.len());
        let mut sum2 = 0.0;
        for t in &self.tracked {
            let p = self.model[t.model].p_w;
            let seen = Vector2::new(f64::from(t.px[0]), f64::from(t.px[1]));
            let Ok(projected) = self.camera.project(&pose.transform(&p)) else {
                continue;
            };
            let r2 = (projected - seen).norm_squared();
            if r2 <= threshold * threshold {
                sum2 += r2;
                pts.push(p);
                px.push(seen);
            }
        }
        if pts.len() < 6 {
            return None;
        }
        let sigma = (sum2 / (2 * pts.len() - 6) as f64)
            .sqrt()
            .max(self.settings.pose_sigma_floor_px);
        pose_covariance(&self.camera, pose, &pts, &px, None, sigma).ok()
    }

    /// Harris corner near (x, y) within `radius`, refined by gradient orthogonality.
    fn corner_near(
        &mut self,
        image: &ImageView<'_, u8>,
        x: f32,
        y: f32,
        radius: f32,
        n: usize,
    ) -> Vec<[f32; 2]> {
        let Ok(zone) = Zone::new(x, y, radius) else {
            return Vec::new();
        };
        let Ok(found) = corners_in_zone::<16>(
            image,
            &zone,
            &HarrisConfig::default(),
            1e3,
            &mut self.harris,
        ) else {
            return Vec::new();
        };
        found
            .iter()
            .take(n)
            .filter_map(|c| {
                refine_corner(image, c.x, c.y, &RefineConfig::default())
                    .ok()
                    .flatten()
                    .map(|(x, y)| [x, y])
            })
            .collect()
    }

    /// Semi-automatic initialisation on the current frame from the user's alignment
    /// `predefined` (SPEC §3).
    pub fn init(&mut self, predefined: &Pose) -> VisionResult {
        self.on_frame(|v, image| v.init_on(image, predefined))
    }

    fn init_on(&mut self, image: &[u8], predefined: &Pose) -> VisionResult {
        let (w, h) = (self.width, self.height);
        let Some(img) = view(image, w, h) else {
            return self.solve(Vec::new());
        };
        let mut ii_buf = core::mem::take(&mut self.ii);
        let mut matches = Vec::new();
        if let Ok(ii) = IntegralImage::compute(&img, &mut ii_buf) {
            for i in 0..self.model.len() {
                let Some(reference) = self.model[i].descriptor else {
                    continue;
                };
                let Some(px) = self.project(predefined, i) else {
                    continue;
                };
                let (zone, n) = (self.settings.init_zone_px, self.settings.init_corners);
                let candidates = self.corner_near(&img, px.x as f32, px.y as f32, zone, n);
                let scale = self.settings.descriptor_scale;
                let best = candidates
                    .iter()
                    .map(|c| {
                        (
                            c,
                            describe(&ii, &keypoint(c, scale))
                                .distance2(&reference)
                                .sqrt(),
                        )
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((c, d)) = best {
                    if d <= self.settings.max_descriptor_distance {
                        matches.push(Tracked { model: i, px: *c });
                    }
                }
            }
        }
        self.ii = ii_buf;
        let mut result = self.solve(matches);
        if let Some(p) = result.pose {
            if relais_pose_oi::pose_trace(predefined, &p) < self.settings.init_min_trace {
                result.pose = None;
            }
        }
        self.keep_inliers();
        result
    }

    fn keep_inliers(&mut self) {
        let mut k = 0;
        self.tracked.retain(|_| {
            let keep = self.inliers.get(k).copied().unwrap_or(false);
            k += 1;
            keep
        });
        self.inliers = vec![true; self.tracked.len()];
    }

    /// KLT from the previous frame into the current one, with displacements predicted
    /// by `predicted` (the last pose turned by the IMU's rotation), then RANSAC + OI.
    pub fn track(&mut self, predicted: Option<&Pose>) -> VisionResult {
        if !self.frames.has_previous() || self.tracked.is_empty() {
            return self.solve(Vec::new());
        }
        // The previous frame's pyramid is kept from its own step when there was one.
        let Some((pa, pb)) = self.frames.pyramids() else {
            return self.solve(Vec::new());
        };
        let points: Vec<[f32; 2]> = self.tracked.iter().map(|t| t.px).collect();
        let hints: Option<Vec<[f32; 2]>> =
            predicted.filter(|_| self.settings.klt_imu_hints).map(|p| {
                self.tracked
                    .iter()
                    .map(|t| {
                        self.camera
                            .project(&p.transform(&self.model[t.model].p_w))
                            .ok()
                            .filter(|q| q.x.is_finite() && q.y.is_finite())
                            .map_or(t.px, |q| [q.x as f32, q.y as f32])
                    })
                    .collect()
            });
        let mut config = KltConfig::default();
        config.photometric = self.settings.klt_photometric;
        config.fb_threshold = Some(self.settings.klt_fb_px);
        let mut out = vec![Track::default(); points.len()];
        if track(&pa, &pb, &points, hints.as_deref(), &config, &mut out).is_err() {
            return self.solve(Vec::new());
        }
        let kept: Vec<Tracked> = self
            .tracked
            .iter()
            .zip(&out)
            .filter(|(_, o)| o.status == Status::Tracked)
            .map(|(t, o)| Tracked {
                model: t.model,
                px: [o.x, o.y],
            })
            .collect();
        let mut result = self.solve(kept);
        // Tracking is validated on every tracked point (eq. 5.1), RANSAC's outliers
        // included; the (re-)initialisations' matches are candidates, judged on their
        // inliers.
        if let Some(pose) = result.pose {
            let (pts, px): (Vec<_>, Vec<_>) = self
                .tracked
                .iter()
                .map(|t| {
                    let m = Vector2::new(f64::from(t.px[0]), f64::from(t.px[1]));
                    (self.model[t.model].p_w, m)
                })
                .unzip();
            result.reprojection_mse = reprojection_mse(&self.camera, &pose, &pts, &px);
        }
        self.keep_inliers();
        result
    }

    /// After a validated pose on the current frame: re-acquire lost model points near
    /// their projection, and keep this view as the reference of re-initialisation unless
    /// `sharp` is false (a frame taken while the camera turned fast is blurred; the last
    /// sharp one is kept).
    pub fn accept(&mut self, pose: &Pose, sharp: bool) {
        self.on_frame(|v, image| v.accept_on(image, pose, sharp));
    }

    fn accept_on(&mut self, image: &[u8], pose: &Pose, sharp: bool) {
        let (w, h) = (self.width, self.height);
        if self.settings.reacquire {
            if let Some(img) = view(image, w, h) {
                for i in 0..self.model.len() {
                    if self.tracked.iter().any(|t| t.model == i) {
                        continue;
                    }
                    let Some(px) = self.project(pose, i) else {
                        continue;
                    };
                    let found = self.corner_near(&img, px.x as f32, px.y as f32, 4.0, 1);
                    if let Some(c) = found.first() {
                        let d = (f64::from(c[0]) - px.x).hypot(f64::from(c[1]) - px.y);
                        if d < 1.5 {
                            self.tracked.push(Tracked { model: i, px: *c });
                        }
                    }
                }
            }
        }
        self.inliers = vec![true; self.tracked.len()];
        if !sharp && self.reference.is_some() {
            return;
        }
        let reference = self.reference.get_or_insert_with(|| ReferenceView {
            image: vec![0; w * h],
            points: Vec::new(),
            keypoints: None,
        });
        if reference.image.len() == image.len() {
            reference.image.copy_from_slice(image);
            reference.points.clone_from(&self.tracked);
            reference.keypoints = None;
        }
    }
}

fn keypoint(c: &[f32; 2], scale: f32) -> Keypoint {
    Keypoint {
        x: c[0],
        y: c[1],
        scale,
        angle: 0.0,
        response: 0.0,
        dark_blob: false,
    }
}

/// The thesis's reprojection error (eq. 5.1): the mean squared distance, px², between
/// every tracked point `px` and its model point `pts` projected with `pose`, RANSAC's
/// outliers included (each capped at 1000 px, squared; a point that does not project
/// counting as the cap); infinite without points. Over RANSAC's inliers alone it could
/// not exceed the inlier threshold², and so could never fire.
pub fn reprojection_mse(
    camera: &Camera,
    pose: &Pose,
    pts: &[Vector3<f64>],
    px: &[Vector2<f64>],
) -> f64 {
    let n = pts.len().min(px.len());
    if n == 0 {
        return f64::INFINITY;
    }
    let cap2 = RESIDUAL_CAP_PX * RESIDUAL_CAP_PX;
    let sum: f64 = pts
        .iter()
        .zip(px)
        .map(|(p, m)| {
            let q = pose.transform(p);
            match camera.project(&q) {
                Ok(u) if q.z > 0.0 => (u - m).norm_squared().min(cap2),
                _ => cap2,
            }
        })
        .sum();
    sum / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use relais_camera_model::{Distortion, Intrinsics};

    #[test]
    fn the_reprojection_error_sees_the_outliers_ransac_leaves_out() {
        let camera = Camera::new(
            Intrinsics::new(800.0, 800.0, 384.0, 288.0, 0.0).unwrap(),
            Distortion::NONE,
            768,
            576,
        )
        .unwrap();
        let pose = Pose::new(Rotation3::identity(), Vector3::new(0.0, 0.0, 20.0));
        let pts: Vec<_> = (0..20)
            .map(|i| Vector3::new(f64::from(i % 5) - 2.0, f64::from(i / 5) - 1.5, 0.0))
            .collect();
        let mut px: Vec<_> = pts
            .iter()
            .map(|p| camera.project(&pose.transform(p)).unwrap())
            .collect();
        assert!(reprojection_mse(&camera, &pose, &pts, &px) < 1e-12);
        // A quarter of the tracks slid 30 px: RANSAC at 2 px would keep the others and an
        // RMS near 0; eq. 5.1 over all of them is 225 px², past the thesis's 100 px².
        for m in px.iter_mut().take(5) {
            m.x += 30.0;
        }
        let mse = reprojection_mse(&camera, &pose, &pts, &px);
        assert!((mse - 225.0).abs() < 1e-6, "{mse}");
        assert_eq!(reprojection_mse(&camera, &pose, &[], &[]), f64::INFINITY);
        let behind = Pose::new(Rotation3::identity(), Vector3::new(0.0, 0.0, -20.0));
        assert!(reprojection_mse(&camera, &behind, &pts, &px) >= 1e6 - 1e-6);
    }
}
