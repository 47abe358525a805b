//! Pose comparisons of the validation step (SPEC §3, §5): rotation angle, the pose
//! difference trace test of thesis eq. 2.5, and reprojection statistics.

use crate::{Pose, PoseError};
use nalgebra::{Vector2, Vector3};
pub use relais_camera_model::rotation_angle;
use relais_camera_model::Camera;

/// trace(P_a P_b⁻¹) of the 4×4 pose matrices (thesis eq. 2.5). For rigid motions it equals
/// 1 + tr(R_a R_bᵀ) = 2 + 2 cos θ: it measures the rotation difference θ only.
pub fn pose_trace(a: &Pose, b: &Pose) -> f64 {
    1.0 + (a.r_cw.matrix() * b.r_cw.matrix().transpose()).trace()
}

/// The thesis's acceptance test of an initial pose: trace(P_pre P⁻¹) ≥ `min_trace`
/// (3.95 in the thesis, i.e. a rotation difference of at most 12.8°).
pub fn poses_agree(predicted: &Pose, pose: &Pose, min_trace: f64) -> bool {
    pose_trace(predicted, pose) >= min_trace
}

/// Reprojection error statistics, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReprojectionStats {
    /// Number of correspondences measured.
    pub count: usize,
    /// Mean error, pixels.
    pub mean_px: f64,
    /// Root-mean-square error, pixels.
    pub rms_px: f64,
    /// Largest error, pixels.
    pub max_px: f64,
}

/// Reprojection errors ‖pixel − project(R_CW X_w + t_CW)‖ through `camera` (distortion
/// included), over the correspondences whose `mask` entry is true (all without a mask).
///
/// # Errors
/// [`PoseError::LengthMismatch`], [`PoseError::NonFinite`], [`PoseError::BehindCamera`]
/// when a measured point does not project, [`PoseError::TooFewPoints`] when none is
/// measured.
pub fn reprojection_stats(
    camera: &Camera,
    pose: &Pose,
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    mask: Option<&[bool]>,
) -> Result<ReprojectionStats, PoseError> {
    if points_w.len() != pixels.len() || mask.is_some_and(|m| m.len() != points_w.len()) {
        return Err(PoseError::LengthMismatch);
    }
    if !pose.is_finite() {
        return Err(PoseError::NonFinite);
    }
    let (mut count, mut sum, mut sum2, mut max) = (0usize, 0.0, 0.0, 0.0f64);
    for (i, (p, px)) in points_w.iter().zip(pixels).enumerate() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        if !px.iter().all(|v| v.is_finite()) {
            return Err(PoseError::NonFinite);
        }
        let projected = camera.project(&pose.transform(p)).map_err(|e| match e {
            relais_camera_model::ProjectError::NonFinite => PoseError::NonFinite,
            _ => PoseError::BehindCamera,
        })?;
        let e = (projected - px).norm();
        count += 1;
        sum += e;
        sum2 += e * e;
        max = max.max(e);
    }
    if count == 0 {
        return Err(PoseError::TooFewPoints { needed: 1, got: 0 });
    }
    Ok(ReprojectionStats {
        count,
        mean_px: sum / count as f64,
        rms_px: libm::sqrt(sum2 / count as f64),
        max_px: max,
    })
}
