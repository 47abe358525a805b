//! The first-order covariance of a pose from its correspondences.
//!
//! With pixel errors independent and isotropic of σ (px), the Gauss–Newton covariance of
//! the pose is σ² (Jᵀ J)⁻¹, J the Jacobian of the projections with respect to the pose.
//! The pose is perturbed as R_CW = exp(\[δ\]ₓ) R̂_CW (δ in the camera frame, rad) and the
//! camera centre as c = ĉ + dc (W, metres), so that X_C = R_CW (X_W − c) and
//! ∂X_C/∂δ = −\[X_C\]ₓ, ∂X_C/∂c = −R_CW.
//!
//! It holds for small errors around the pose and for pixel errors that are independent:
//! errors shared by the points (a model point set off, a tracker sliding along an edge)
//! are not in it.

use nalgebra::{Matrix2x3, Matrix3, SMatrix, Vector2, Vector3};
use relais_camera_model::Camera;

use crate::{Pose, PoseError};

/// Covariance of a pose: its camera centre's (W, m²) and its rotation's (camera frame,
/// rad², the perturbation δ of R_CW = exp(\[δ\]ₓ) R̂_CW), and their cross term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseCovariance {
    /// Covariance of the camera centre in W, m².
    pub centre_w: Matrix3<f64>,
    /// Covariance of the rotation perturbation δ (camera frame), rad².
    pub rotation_c: Matrix3<f64>,
    /// Cross-covariance E[δ dcᵀ], rad·m.
    pub rotation_centre: Matrix3<f64>,
}

impl PoseCovariance {
    /// σ of the rotation about its least certain axis, degrees.
    pub fn rotation_sigma_deg(&self) -> f64 {
        libm::sqrt(largest_eigenvalue(&self.rotation_c)).to_degrees()
    }

    /// σ of the camera centre along its least certain axis, metres.
    pub fn centre_sigma_m(&self) -> f64 {
        libm::sqrt(largest_eigenvalue(&self.centre_w))
    }
}

fn largest_eigenvalue(m: &Matrix3<f64>) -> f64 {
    let s = m.symmetric_eigenvalues();
    s.max().max(0.0)
}

/// The covariance of `pose` from the correspondences (`points_w`, `pixels`) whose `mask`
/// entry is true (all without a mask), for pixel errors of σ `sigma_px` (independent,
/// isotropic), through `camera` (distortion included).
///
/// # Errors
/// [`PoseError::LengthMismatch`]; [`PoseError::NonFinite`] for a non-finite pose, pixel
/// or σ ≤ 0; [`PoseError::BehindCamera`] when a used point does not project;
/// [`PoseError::TooFewPoints`] with fewer than 3 used points; [`PoseError::Collinear`]
/// when the points do not determine the pose (singular information).
pub fn pose_covariance(
    camera: &Camera,
    pose: &Pose,
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    mask: Option<&[bool]>,
    sigma_px: f64,
) -> Result<PoseCovariance, PoseError> {
    if points_w.len() != pixels.len() || mask.is_some_and(|m| m.len() != points_w.len()) {
        return Err(PoseError::LengthMismatch);
    }
    if !(pose.is_finite() && sigma_px > 0.0 && sigma_px.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let mut info = SMatrix::<f64, 6, 6>::zeros();
    let mut used = 0usize;
    for (i, (p, px)) in points_w.iter().zip(pixels).enumerate() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        if !p.iter().chain(px.iter()).all(|v| v.is_finite()) {
            return Err(PoseError::NonFinite);
        }
        let x_c = pose.transform(p);
        let (_, j_proj) = camera.project_with_jacobian(&x_c).map_err(|e| match e {
            relais_camera_model::ProjectError::NonFinite => PoseError::NonFinite,
            _ => PoseError::BehindCamera,
        })?;
        let j_rot: Matrix2x3<f64> = j_proj * (-x_c.cross_matrix());
        let j_centre: Matrix2x3<f64> = j_proj * (-pose.r_cw.matrix());
        let mut j = SMatrix::<f64, 2, 6>::zeros();
        j.fixed_view_mut::<2, 3>(0, 0).copy_from(&j_rot);
        j.fixed_view_mut::<2, 3>(0, 3).copy_from(&j_centre);
        info += j.transpose() * j;
        used += 1;
    }
    if used < 3 {
        return Err(PoseError::TooFewPoints {
            needed: 3,
            got: used,
        });
    }
    // Scaled so that the rotation (rad) and centre (m) blocks are comparable before the
    // inversion; a relative pivot below 1e-12 is a singular pose.
    let scale = info
        .diagonal()
        .map(|d| if d > 0.0 { 1.0 / libm::sqrt(d) } else { 1.0 });
    let d = SMatrix::<f64, 6, 6>::from_diagonal(&scale);
    let normalised = d * info * d;
    let chol = normalised.cholesky().ok_or(PoseError::Collinear)?;
    let l_diag = chol.l_dirty().diagonal();
    if l_diag.iter().any(|v| !(*v > 1e-6)) {
        return Err(PoseError::Collinear);
    }
    let cov = d * chol.inverse() * d * (sigma_px * sigma_px);
    if !cov.iter().all(|v| v.is_finite()) {
        return Err(PoseError::Collinear);
    }
    Ok(PoseCovariance {
        rotation_c: cov.fixed_view::<3, 3>(0, 0).into_owned(),
        centre_w: cov.fixed_view::<3, 3>(3, 3).into_owned(),
        rotation_centre: cov.fixed_view::<3, 3>(0, 3).into_owned(),
    })
}
