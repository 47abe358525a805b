//! Triangulation of a world point from posed views (Hartley & Zisserman 2004, §12.2): the
//! linear (DLT) estimate on normalised image coordinates, refined by Gauss–Newton on the
//! reprojection error in pixels, with the checks a model point must pass to be kept.

use nalgebra::{Matrix3, Matrix4, SMatrix, Vector2, Vector3};
use relais_camera_model::Camera;
use relais_pose_oi::Pose;

/// One view of a point: the camera's pose (X_c = R_CW X_w + t_CW) and the point's
/// undistorted normalised image coordinates (x/z, y/z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// The view's pose, world → camera.
    pub pose: Pose,
    /// Normalised image coordinates.
    pub normalised: Vector2<f64>,
}

impl Ray {
    /// The ray of `pixel` in a view of `camera` at `pose`, `None` where the pixel cannot be
    /// undistorted.
    pub fn from_pixel(camera: &Camera, pose: &Pose, pixel: &Vector2<f64>) -> Option<Ray> {
        let normalised = camera.undistort(pixel).ok()?;
        Some(Ray {
            pose: *pose,
            normalised,
        })
    }

    /// The ray's direction in the world frame (unit length).
    pub fn direction_w(&self) -> Vector3<f64> {
        let d = Vector3::new(self.normalised.x, self.normalised.y, 1.0);
        (self.pose.r_cw.inverse() * d).normalize()
    }
}

/// Gauss–Newton steps after the linear estimate.
const REFINE_ITERATIONS: usize = 5;

/// The world point seen along `rays` (at least 2), least squares in normalised image
/// coordinates; `None` for fewer than two rays, (near-)parallel rays or a non-finite
/// result. Cheirality is not checked here: see [`TriangulationCheck`].
pub fn triangulate(rays: &[Ray]) -> Option<Vector3<f64>> {
    if rays.len() < 2 {
        return None;
    }
    let mut ata = Matrix4::<f64>::zeros();
    for ray in rays {
        let p = projection(&ray.pose);
        let (x, y) = (ray.normalised.x, ray.normalised.y);
        for row in [p.row(2) * x - p.row(0), p.row(2) * y - p.row(1)] {
            let r = row.normalize();
            ata += r.transpose() * r;
        }
    }
    let eig = ata.symmetric_eigen();
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let v = eig.eigenvectors.column(imin);
    if !(v[3].abs() > 1e-12 * v.norm()) {
        return None;
    }
    let mut x = Vector3::new(v[0] / v[3], v[1] / v[3], v[2] / v[3]);
    for _ in 0..REFINE_ITERATIONS {
        x = gauss_newton_step(rays, &x)?;
    }
    x.iter().all(|c| c.is_finite()).then_some(x)
}

fn projection(pose: &Pose) -> SMatrix<f64, 3, 4> {
    let mut p = SMatrix::<f64, 3, 4>::zeros();
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(pose.r_cw.matrix());
    p.fixed_view_mut::<3, 1>(0, 3).copy_from(&pose.t_cw);
    p
}

fn gauss_newton_step(rays: &[Ray], x: &Vector3<f64>) -> Option<Vector3<f64>> {
    let mut jtj = Matrix3::<f64>::zeros();
    let mut jtr = Vector3::<f64>::zeros();
    for ray in rays {
        let c = ray.pose.transform(x);
        if !(c.z.abs() > 1e-12) {
            return Some(*x);
        }
        let r = Vector2::new(c.x / c.z, c.y / c.z) - ray.normalised;
        let iz = 1.0 / c.z;
        let dproj = SMatrix::<f64, 2, 3>::new(iz, 0.0, -c.x * iz * iz, 0.0, iz, -c.y * iz * iz);
        let j = dproj * ray.pose.r_cw.matrix();
        jtj += j.transpose() * j;
        jtr += j.transpose() * r;
    }
    let step = jtj.try_inverse()? * jtr;
    let next = x - step;
    next.iter().all(|c| c.is_finite()).then_some(next)
}

/// What a triangulated point must satisfy to become a model point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangulationCheck {
    /// Largest reprojection error in any view, pixels.
    pub max_reprojection_px: f64,
    /// Smallest angle between two of the rays at the point, degrees: below it the depth
    /// is poorly determined (a 1° angle turns 1 px of error into ~6 % of the depth at
    /// f = 700 px).
    pub min_ray_angle_deg: f64,
}

impl Default for TriangulationCheck {
    fn default() -> Self {
        TriangulationCheck {
            max_reprojection_px: 2.0,
            min_ray_angle_deg: 2.0,
        }
    }
}

impl TriangulationCheck {
    /// Whether `x_w` is in front of every view, reprojects within the bound in each
    /// (pixels, through `camera`'s focal lengths; the rays are undistorted already) and is
    /// seen under a wide enough angle by some pair of views.
    pub fn accepts(&self, camera: &Camera, rays: &[Ray], x_w: &Vector3<f64>) -> bool {
        let k = camera.intrinsics();
        for ray in rays {
            let c = ray.pose.transform(x_w);
            if !(c.z > 0.0) {
                return false;
            }
            let e = Vector2::new(c.x / c.z, c.y / c.z) - ray.normalised;
            if !((e.x * k.fx).hypot(e.y * k.fy) <= self.max_reprojection_px) {
                return false;
            }
        }
        self.max_ray_angle_deg(rays, x_w) >= self.min_ray_angle_deg
    }

    fn max_ray_angle_deg(&self, rays: &[Ray], x_w: &Vector3<f64>) -> f64 {
        let dirs: Vec<Vector3<f64>> = rays
            .iter()
            .map(|r| (x_w - r.pose.camera_centre()).normalize())
            .collect();
        let mut best: f64 = 0.0;
        for (i, a) in dirs.iter().enumerate() {
            for b in &dirs[i + 1..] {
                best = best.max(a.dot(b).clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use proptest::prelude::*;

    fn pose_looking_at_origin(centre: Vector3<f64>) -> Pose {
        let z = (-centre).normalize();
        let x = Vector3::z().cross(&z).normalize();
        let y = z.cross(&x);
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
            x.transpose(),
            y.transpose(),
            z.transpose(),
        ]));
        Pose::new(r, -(r * centre))
    }

    fn ray(pose: &Pose, x_w: &Vector3<f64>, noise: Vector2<f64>) -> Ray {
        let c = pose.transform(x_w);
        Ray {
            pose: *pose,
            normalised: Vector2::new(c.x / c.z, c.y / c.z) + noise,
        }
    }

    proptest! {
        #[test]
        fn noise_free_rays_give_the_point_back(
            px in -2.0..2.0f64, py in -2.0..2.0f64, pz in -1.0..1.0f64,
            cx in -3.0..3.0f64, views in 2usize..5,
        ) {
            let x_w = Vector3::new(px, py, pz);
            let rays: Vec<Ray> = (0..views)
                .map(|i| {
                    let centre = Vector3::new(cx + 2.0 * i as f64, -12.0, 1.5);
                    ray(&pose_looking_at_origin(centre), &x_w, Vector2::zeros())
                })
                .collect();
            let found = triangulate(&rays).unwrap();
            prop_assert!((found - x_w).norm() < 1e-7, "{found} vs {x_w}");
        }
    }

    #[test]
    fn one_ray_or_parallel_rays_give_nothing() {
        let x_w = Vector3::new(0.5, 0.2, 0.1);
        let pose = pose_looking_at_origin(Vector3::new(0.0, -10.0, 1.0));
        let r = ray(&pose, &x_w, Vector2::zeros());
        assert!(triangulate(&[r]).is_none());
        // The same ray twice: the depth is undetermined.
        let found = triangulate(&[r, r]);
        let check = TriangulationCheck::default();
        let camera = Camera::ueye_ui_2220re();
        assert!(found.is_none_or(|x| !check.accepts(&camera, &[r, r], &x)));
    }

    #[test]
    fn the_check_refuses_a_point_behind_a_view_far_off_or_seen_at_a_narrow_angle() {
        let camera = Camera::ueye_ui_2220re();
        let check = TriangulationCheck::default();
        let x_w = Vector3::new(0.3, 0.1, 0.2);
        let a = pose_looking_at_origin(Vector3::new(-2.0, -10.0, 1.0));
        let b = pose_looking_at_origin(Vector3::new(2.0, -10.0, 1.0));
        let rays = [
            ray(&a, &x_w, Vector2::zeros()),
            ray(&b, &x_w, Vector2::zeros()),
        ];
        assert!(check.accepts(&camera, &rays, &x_w));
        // 3 px off in one view, across the epipolar line (along it, the depth absorbs it).
        let off = [rays[0], ray(&b, &x_w, Vector2::new(0.0, 3.0 / 992.0))];
        let x_off = triangulate(&off).unwrap();
        assert!(!TriangulationCheck {
            max_reprojection_px: 1.0,
            ..check
        }
        .accepts(&camera, &off, &x_off));
        // Behind the cameras.
        assert!(!check.accepts(&camera, &rays, &Vector3::new(0.0, -30.0, 1.0)));
        // A 0.2 m baseline at 10 m: about 1.1°.
        let near = pose_looking_at_origin(Vector3::new(-1.8, -10.0, 1.0));
        let narrow = [rays[0], ray(&near, &x_w, Vector2::zeros())];
        assert!(!check.accepts(&camera, &narrow, &triangulate(&narrow).unwrap()));
    }
}
