//! Gauss–Newton refinement of the image-space error of thesis eq. 2.4,
//! Σ ‖m_i − proj(R M_i + t)‖², in pixels through the camera model (distortion included):
//! the maximum-likelihood pose under isotropic pixel noise, started from Orthogonal
//! Iteration's object-space optimum.

use crate::precompute::Pairs;
use crate::{Pose, ReprojectionStats};
use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};
use relais_camera_model::Camera;

/// A step smaller than this (radians, and world units relative to ‖t‖) ends the refinement.
const STEP_TOLERANCE: f64 = 1e-12;

/// Normal equations and error statistics of one pose, in one pass over the data.
struct Linearised {
    h: Matrix6<f64>,
    g: Vector6<f64>,
    cost: f64,
    stats: ReprojectionStats,
}

fn linearise(camera: &Camera, pairs: impl Pairs, pose: &Pose) -> Option<Linearised> {
    // Row k of the 2×6 Jacobian is [(R p × a_k)ᵀ, a_kᵀ] with a_k the k-th row of
    // ∂pixel/∂X_c; the normal equations are accumulated by hand (upper triangle).
    let mut upper = [0.0f64; 21];
    let mut gv = [0.0f64; 6];
    let (mut count, mut sum, mut cost, mut max) = (0usize, 0.0, 0.0, 0.0f64);
    for (p, px) in pairs {
        let rp = pose.r_cw * p;
        let (projected, jac) = camera.project_with_jacobian(&(rp + pose.t_cw)).ok()?;
        let residual = projected - px;
        let e2 = residual.norm_squared();
        let e = libm::sqrt(e2);
        count += 1;
        sum += e;
        cost += e2;
        max = max.max(e);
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
    if count == 0 {
        return None;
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
    Some(Linearised {
        h,
        g: Vector6::from_column_slice(&gv),
        cost,
        stats: ReprojectionStats {
            count,
            mean_px: sum / count as f64,
            rms_px: libm::sqrt(cost / count as f64),
            max_px: max,
        },
    })
}

/// Refines `pose` by at most `max_iterations` Gauss–Newton steps on (ω, δt), with
/// X_c = exp([ω]×) R X_w + t + δt, over (world point, pixel) pairs; a step that raises
/// the error is undone. Returns the refined pose, the steps kept and the pose's
/// reprojection statistics (`None` if a point does not project).
pub(crate) fn refine_pixels(
    camera: &Camera,
    pairs: impl Pairs,
    pose: Pose,
    max_iterations: usize,
) -> (Pose, usize, Option<ReprojectionStats>) {
    let mut accepted: Option<(Pose, f64, ReprojectionStats)> = None;
    let mut current = pose;
    let mut kept = 0;
    for iteration in 0..=max_iterations {
        let Some(lin) = linearise(camera, pairs.clone(), &current) else {
            break;
        };
        if let Some((previous, previous_cost, stats)) = accepted {
            if lin.cost > previous_cost {
                return (previous, kept, Some(stats));
            }
            kept += 1;
        }
        accepted = Some((current, lin.cost, lin.stats));
        if iteration == max_iterations {
            break;
        }
        let Some(chol) = lin.h.cholesky() else { break };
        let step = -chol.solve(&lin.g);
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        current = Pose::new(
            Rotation3::new(Vector3::new(step[0], step[1], step[2])) * current.r_cw,
            current.t_cw + Vector3::new(step[3], step[4], step[5]),
        );
        if step.norm() < STEP_TOLERANCE * (1.0 + current.t_cw.norm()) {
            // Negligible: keep the pose it started from (already evaluated).
            break;
        }
    }
    match accepted {
        Some((p, _, stats)) => (p, kept, Some(stats)),
        None => (pose, 0, None),
    }
}
