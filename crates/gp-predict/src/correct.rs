//! The corrections of SPEC §5 (thesis eq. 5.9–5.10): the GPS position and the IMU
//! orientation corrected by the predicted errors, with the predicted spread carried along.

use nalgebra::{Rotation3, Vector3};

/// A corrected assistance pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectedPose {
    /// R′ = ΔR(μ_euler) R_IMU: maps world to camera.
    pub r_cw: Rotation3<f64>,
    /// p′ = p_gps + μ_p: the camera centre in the world frame, metres.
    pub position: Vector3<f64>,
    /// t = −R′ p′, metres (so X_c = R′ X_w + t).
    pub t_cw: Vector3<f64>,
    /// Predicted standard deviation of each position coordinate, metres.
    pub position_std: Vector3<f64>,
    /// Predicted standard deviation of each Euler-angle correction, radians.
    pub angle_std: Vector3<f64>,
}

/// ΔR from the Euler-angle errors (α_x, α_y, α_z), radians: ΔR = R_z(α_z) R_y(α_y) R_x(α_x)
/// (nalgebra's roll–pitch–yaw order).
pub fn euler_correction(mu_euler: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_euler_angles(mu_euler[0], mu_euler[1], mu_euler[2])
}

/// The assistance pose corrected by the predicted errors: p′ = p_gps + μ_p (eq. 5.9),
/// R′ = ΔR(μ_euler) R_IMU (eq. 5.10), pose (R′, −R′ p′).
pub fn correct_pose(
    p_gps: Vector3<f64>,
    r_imu: Rotation3<f64>,
    mu_position: [f64; 3],
    mu_euler: [f64; 3],
    std_position: [f64; 3],
    std_euler: [f64; 3],
) -> CorrectedPose {
    let position = p_gps + Vector3::from(mu_position);
    let r_cw = euler_correction(mu_euler) * r_imu;
    CorrectedPose {
        r_cw,
        position,
        t_cw: -(r_cw * position),
        position_std: Vector3::from(std_position),
        angle_std: Vector3::from(std_euler),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_errors_leave_the_pose_and_the_pose_maps_the_centre_to_the_origin() {
        let r = Rotation3::from_euler_angles(0.1, -0.4, 1.2);
        let p = Vector3::new(3.0, -2.0, 1.5);
        let c = correct_pose(p, r, [0.0; 3], [0.0; 3], [0.5; 3], [0.01; 3]);
        assert!((c.r_cw.matrix() - r.matrix()).norm() < 1e-15);
        assert!((c.r_cw * c.position + c.t_cw).norm() < 1e-12);
        let c = correct_pose(
            p,
            r,
            [0.2, -0.1, 0.0],
            [0.0, 0.0, 0.05],
            [0.5; 3],
            [0.01; 3],
        );
        assert!((c.position - Vector3::new(3.2, -2.1, 1.5)).norm() < 1e-12);
        let delta = c.r_cw * r.inverse();
        assert!((delta.angle() - 0.05).abs() < 1e-12);
    }
}
