//! Geodesic least-squares refinement: Gauss–Newton on SO(3) from a closed-form estimate,
//! minimising the sum of squared residual rotation angles — the cost the linear methods
//! only approximate. Numeric Jacobians (forward differences), no allocation.

use crate::axxb::{motion_pairs, HandEye, Rigid};
use crate::imu_camera::{ImuCamera, OrientationPair};
use crate::so3::{distance_deg, exp, log};
use crate::CalibError;
use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3, Vector4};

const STEP: f64 = 1e-7;

/// Refines the rotation of a hand-eye result to the minimum of Σ d(A X, X B)² over the
/// motion pairs, then re-solves the translation; at most `iterations` Gauss–Newton steps.
///
/// # Errors
/// [`CalibError::Degenerate`] when the normal equations are singular.
pub fn refine_hand_eye(
    gripper2base: &[Rigid],
    target2cam: &[Rigid],
    start: &HandEye,
    iterations: usize,
) -> Result<HandEye, CalibError> {
    let mut r = start.cam2gripper.r;
    let residual =
        |r: &Rotation3<f64>, a: &Rigid, b: &Rigid| log(&((a.r * r).inverse() * (r * b.r)));
    for _ in 0..iterations {
        let (mut jtj, mut jtr) = (Matrix3::zeros(), Vector3::zeros());
        for (a, b) in motion_pairs(gripper2base, target2cam) {
            let e = residual(&r, &a, &b);
            let mut j = Matrix3::zeros();
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = STEP;
                j.set_column(k, &((residual(&(exp(&d) * r), &a, &b) - e) / STEP));
            }
            jtj += j.transpose() * j;
            jtr += j.transpose() * e;
        }
        let step = -(jtj.try_inverse().ok_or(CalibError::Degenerate)? * jtr);
        r = exp(&step) * r;
        if step.norm() < 1e-14 {
            break;
        }
    }
    crate::axxb::with_translation(gripper2base, target2cam, r)
}

/// Refines an IMU/camera calibration to the minimum of Σ d(R_CW, R_CI R_IG R_z(θ))² over
/// R_CI and θ; at most `iterations` Gauss–Newton steps.
///
/// # Errors
/// [`CalibError::Degenerate`] when the normal equations are singular.
pub fn refine_imu_camera(
    pairs: &[OrientationPair],
    start: &ImuCamera,
    iterations: usize,
) -> Result<ImuCamera, CalibError> {
    let rz = |t: f64| Rotation3::from_axis_angle(&Vector3::z_axis(), t);
    let residual = |r: &Rotation3<f64>, t: f64, p: &OrientationPair| {
        log(&(p.r_cw.inverse() * (r * p.r_ig * rz(t))))
    };
    let (mut r, mut theta) = (start.r_ci, start.theta_gw_deg.to_radians());
    for _ in 0..iterations {
        let (mut jtj, mut jtr) = (Matrix4::zeros(), Vector4::zeros());
        for p in pairs {
            let e = residual(&r, theta, p);
            let mut j = nalgebra::Matrix3x4::zeros();
            for k in 0..4 {
                let col = if k < 3 {
                    let mut d = Vector3::zeros();
                    d[k] = STEP;
                    residual(&(exp(&d) * r), theta, p)
                } else {
                    residual(&r, theta + STEP, p)
                };
                j.set_column(k, &((col - e) / STEP));
            }
            jtj += j.transpose() * j;
            jtr += j.transpose() * e;
        }
        let step = -(jtj.try_inverse().ok_or(CalibError::Degenerate)? * jtr);
        r = exp(&Vector3::new(step[0], step[1], step[2])) * r;
        theta += step[3];
        if step.norm() < 1e-14 {
            break;
        }
    }
    let theta = libm::atan2(libm::sin(theta), libm::cos(theta));
    let mut sq = 0.0;
    for p in pairs {
        let d = distance_deg(&p.r_cw, &(r * p.r_ig * rz(theta)));
        sq += d * d;
    }
    Ok(ImuCamera {
        r_ci: r,
        r_gw: rz(theta),
        theta_gw_deg: theta.to_degrees(),
        theta_spread_deg: start.theta_spread_deg,
        residual_deg: libm::sqrt(sq / pairs.len().max(1) as f64),
    })
}
