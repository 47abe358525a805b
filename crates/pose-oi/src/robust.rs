//! Robust pose (SPEC §3, thesis App. A.4): MSAC over P3P samples from the `ransac` crate,
//! with Orthogonal Iteration as the local optimisation and the final refit on the inliers.

use crate::oi::{refine_masked, solve_selected, validate};
use crate::precompute::select;
use crate::{
    p3p, reprojection_stats, Init, OiConfig, P3pSolutions, Pose, PoseError, ReprojectionStats,
};
use nalgebra::{Vector2, Vector3};
use rand_core::RngCore;
use relais_camera_model::Camera;
use relais_ransac::{ransac, Config, Estimator};

/// Settings of [`solve_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RobustConfig {
    /// Inlier threshold on the reprojection error, pixels (default 2).
    pub threshold_px: f64,
    /// RANSAC confidence (default 0.99).
    pub confidence: f64,
    /// RANSAC iteration cap (default 500).
    pub max_iterations: usize,
    /// Orthogonal Iteration settings for the refits.
    pub oi: OiConfig,
}

impl Default for RobustConfig {
    fn default() -> Self {
        RobustConfig {
            threshold_px: 2.0,
            confidence: 0.99,
            max_iterations: 500,
            oi: OiConfig::default(),
        }
    }
}

impl RobustConfig {
    /// Sets the inlier threshold, pixels.
    #[must_use]
    pub fn with_threshold_px(mut self, threshold_px: f64) -> Self {
        self.threshold_px = threshold_px;
        self
    }

    /// Sets the RANSAC iteration cap.
    #[must_use]
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }
}

/// Result of [`solve_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustSolution {
    /// The pose refined by Orthogonal Iteration on the inliers.
    pub pose: Pose,
    /// Number of inliers (entries set in the mask).
    pub inlier_count: usize,
    /// RANSAC iterations.
    pub ransac_iterations: usize,
    /// Reprojection statistics over the inliers, pixels.
    pub reprojection: ReprojectionStats,
}

/// P3P as a RANSAC minimal solver on normalised image points; residuals in pixels.
struct P3pEstimator<'a> {
    points_w: &'a [Vector3<f64>],
    image: &'a [Vector2<f64>],
    focal_px: f64,
    oi: OiConfig,
}

impl P3pEstimator<'_> {
    fn ray(&self, i: usize) -> Vector3<f64> {
        let x = self.image[i];
        Vector3::new(x.x, x.y, 1.0)
    }
}

impl Estimator for P3pEstimator<'_> {
    type Model = Pose;
    type Models = P3pSolutions;
    const SAMPLE_SIZE: usize = 3;

    fn len(&self) -> usize {
        self.points_w.len()
    }

    fn fit(&self, sample: &[usize]) -> P3pSolutions {
        let world = [
            self.points_w[sample[0]],
            self.points_w[sample[1]],
            self.points_w[sample[2]],
        ];
        let rays = [
            self.ray(sample[0]),
            self.ray(sample[1]),
            self.ray(sample[2]),
        ];
        p3p(&world, &rays).unwrap_or_default()
    }

    fn residual(&self, pose: &Pose, i: usize) -> f64 {
        let c = pose.transform(&self.points_w[i]);
        if !(c.z > 0.0) {
            return f64::INFINITY;
        }
        let x = self.image[i];
        self.focal_px * libm::hypot(c.x / c.z - x.x, c.y / c.z - x.y)
    }

    fn refit(&self, pose: &Pose, inliers: &[bool]) -> Option<Pose> {
        solve_selected(
            select(self.points_w, self.image, Some(inliers)),
            Init::Pose(*pose),
            &self.oi,
        )
        .ok()
        .map(|s| s.pose)
    }
}

/// Camera pose from pixel matches with outliers: pixels are undistorted through `camera`
/// into `scratch` (caller-owned, at least as long as the data), MSAC draws P3P samples
/// with `rng`, every new best model is refined by Orthogonal Iteration on its inliers, and
/// the final pose is OI on the final inliers. The inlier mask is written to `inliers`.
/// No allocation.
///
/// # Errors
/// [`PoseError`]: fewer than 4 correspondences, mismatched or short buffers, NaN, an
/// invalid threshold. `Ok(None)` when no pose gathers at least 4 inliers.
pub fn solve_robust<R: RngCore>(
    camera: &Camera,
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    config: &RobustConfig,
    rng: &mut R,
    scratch: &mut [Vector2<f64>],
    inliers: &mut [bool],
) -> Result<Option<RobustSolution>, PoseError> {
    validate(points_w, pixels, 4)?;
    let n = points_w.len();
    if scratch.len() < n || inliers.len() < n {
        return Err(PoseError::LengthMismatch);
    }
    let image = &mut scratch[..n];
    for (x, px) in image.iter_mut().zip(pixels) {
        // A pixel outside the distortion model's domain can only be an outlier.
        *x = camera
            .undistort(px)
            .unwrap_or(Vector2::new(f64::NAN, f64::NAN));
    }
    let image = &scratch[..n];
    let k = camera.intrinsics();
    let estimator = P3pEstimator {
        points_w,
        image,
        focal_px: 0.5 * (k.fx + k.fy),
        oi: config.oi,
    };
    let ransac_config = Config::new(config.threshold_px)
        .with_confidence(config.confidence)
        .with_max_iterations(config.max_iterations);
    let mask = &mut inliers[..n];
    let estimate =
        ransac(&estimator, &ransac_config, rng, mask).map_err(|_| PoseError::InvalidConfig)?;
    let Some(estimate) = estimate else {
        return Ok(None);
    };
    if estimate.inlier_count < 4 {
        mask.fill(false);
        return Ok(None);
    }
    // Final refit on the inliers, then the inliers of the refined pose.
    let mut pose = estimate.model;
    for _ in 0..2 {
        match solve_selected(
            select(points_w, image, Some(mask)),
            Init::Pose(pose),
            &config.oi,
        ) {
            Ok(s) => pose = s.pose,
            Err(_) => break,
        }
        for (i, m) in mask.iter_mut().enumerate() {
            let r = estimator.residual(&pose, i);
            *m = r.is_finite() && r <= config.threshold_px;
        }
    }
    if config.oi.image_refinement_iterations > 0 {
        pose = refine_masked(
            camera,
            points_w,
            pixels,
            mask,
            pose,
            config.oi.image_refinement_iterations,
        );
        for (i, m) in mask.iter_mut().enumerate() {
            let r = estimator.residual(&pose, i);
            *m = r.is_finite() && r <= config.threshold_px;
        }
    }
    let inlier_count = mask.iter().filter(|m| **m).count();
    if inlier_count < 4 {
        mask.fill(false);
        return Ok(None);
    }
    let reprojection = reprojection_stats(camera, &pose, points_w, pixels, Some(mask))?;
    Ok(Some(RobustSolution {
        pose,
        inlier_count,
        ransac_iterations: estimate.iterations,
        reprojection,
    }))
}
