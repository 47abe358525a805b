//! Gauss–Newton refinement of the image-space error of thesis eq. 2.4,
//! Σ ‖m_i − proj(R M_i + t)‖², in pixels through the camera model (distortion included):
//! the maximum-likelihood pose under isotropic pixel noise, started from Orthogonal
//! Iteration's object-space optimum.

use crate::precompute::Pairs;
use crate::Pose;
use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};
use relais_camera_model::Camera;

/// A step smaller than this (radians and world units) ends the refinement.
const STEP_TOLERANCE: f64 = 1e-12;

/// Sum of squared reprojection errors (pixels²), `None` if a point does not project.
fn cost(camera: &Camera, pairs: impl Pairs, pose: &Pose) -> Option<f64> {
    let mut sum = 0.0;
    for (p, px) in pairs {
        sum += (camera.project(&pose.transform(&p)).ok()? - px).norm_squared();
    }
    Some(sum)
}

/// Refines `pose` by at most `max_iterations` Gauss–Newton steps on (ω, δt), with
/// X_c = exp([ω]×) R X_w + t + δt, over (world point, pixel) pairs; a step is kept only if
/// it lowers the error. Returns the refined pose and the steps kept.
pub(crate) fn refine_pixels(
    camera: &Camera,
    pairs: impl Pairs,
    pose: Pose,
    max_iterations: usize,
) -> (Pose, usize) {
    let Some(mut current) = cost(camera, pairs.clone(), &pose) else {
        return (pose, 0);
    };
    let mut pose = pose;
    let mut kept = 0;
    for _ in 0..max_iterations {
        // Normal equations, accumulated by hand: row k of the 2×6 Jacobian is
        // [(R p × a_k)ᵀ, a_kᵀ] with a_k the k-th row of ∂pixel/∂X_c.
        let mut upper = [0.0f64; 21];
        let mut gv = [0.0f64; 6];
        for (p, px) in pairs.clone() {
            let rp = pose.r_cw * p;
            let Ok((projected, jac)) = camera.project_with_jacobian(&(rp + pose.t_cw)) else {
                return (pose, kept);
            };
            let residual = projected - px;
            for k in 0..2 {
                let ak = Vector3::new(jac[(k, 0)], jac[(k, 1)], jac[(k, 2)]);
                let w = rp.cross(&ak);
                let j = [w.x, w.y, w.z, ak.x, ak.y, ak.z];
                let mut idx = 0;
                for r in 0..6 {
                    gv[r] += j[r] * residual[k];
                    for col in r..6 {
                        upper[idx] += j[r] * j[col];
                        idx += 1;
                    }
                }
            }
        }
        let mut h = Matrix6::zeros();
        let mut idx = 0;
        for r in 0..6 {
            for col in r..6 {
                h[(r, col)] = upper[idx];
                h[(col, r)] = upper[idx];
                idx += 1;
            }
        }
        let Some(chol) = h.cholesky() else { break };
        let step = -chol.solve(&Vector6::from_column_slice(&gv));
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        let omega = Vector3::new(step[0], step[1], step[2]);
        let candidate = Pose::new(
            Rotation3::new(omega) * pose.r_cw,
            pose.t_cw + Vector3::new(step[3], step[4], step[5]),
        );
        match cost(camera, pairs.clone(), &candidate) {
            Some(c) if c <= current => {
                pose = candidate;
                current = c;
                kept += 1;
                if step.norm() < STEP_TOLERANCE * (1.0 + pose.t_cw.norm()) {
                    break;
                }
            }
            _ => break,
        }
    }
    (pose, kept)
}
