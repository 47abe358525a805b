//! A camera pose (world → camera) and the angle between two rotations.

use nalgebra::{Matrix4, Rotation3, Vector3};

/// A camera pose: X_c = R_CW X_w + t_CW (world → camera, world units, usually metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation world → camera, det = +1.
    pub r_cw: Rotation3<f64>,
    /// Translation world → camera.
    pub t_cw: Vector3<f64>,
}

impl Pose {
    /// A pose from its rotation and translation.
    pub fn new(r_cw: Rotation3<f64>, t_cw: Vector3<f64>) -> Self {
        Pose { r_cw, t_cw }
    }

    /// Camera-frame coordinates of a world point.
    pub fn transform(&self, p_w: &Vector3<f64>) -> Vector3<f64> {
        self.r_cw * p_w + self.t_cw
    }

    /// Camera centre in the world frame, p_cam = −R_CWᵀ t_CW (SPEC §2).
    pub fn camera_centre(&self) -> Vector3<f64> {
        -(self.r_cw.inverse() * self.t_cw)
    }

    /// The 4×4 homogeneous matrix [[R_CW, t_CW], [0, 1]].
    pub fn matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(self.r_cw.matrix());
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.t_cw);
        m
    }

    /// The inverse pose (camera → world).
    pub fn inverse(&self) -> Pose {
        let r = self.r_cw.inverse();
        Pose {
            r_cw: r,
            t_cw: -(r * self.t_cw),
        }
    }

    /// Whether every entry of R and t is finite.
    pub fn is_finite(&self) -> bool {
        self.r_cw
            .matrix()
            .iter()
            .chain(self.t_cw.iter())
            .all(|v| v.is_finite())
    }
}

/// Angle of the rotation between `a` and `b` (radians, in [0, π]): the angle of aᵀb,
/// computed as atan2 of its sine and cosine so it stays accurate near 0 and near π
/// (arccos((tr − 1)/2) loses half the digits there).
pub fn rotation_angle(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let m = a.matrix().transpose() * b.matrix();
    let cos = 0.5 * (m.trace() - 1.0);
    let axis = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    );
    libm::atan2(0.5 * axis.norm(), cos)
}
