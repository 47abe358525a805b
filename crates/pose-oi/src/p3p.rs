//! Minimal pose from three points (Grunert 1841, in the form reviewed by Haralick et al.,
//! IJCV 13(3), 1994): the distances along the three rays solve a quartic; each real,
//! positive solution gives a pose by absolute orientation of the three points.

use crate::absolute_orientation::rotation_from_covariance;
use crate::polynomial::candidate_roots;
use crate::precompute::select;
use crate::refine::refine_pixels;
use crate::{Pose, PoseError};
use heapless::Vec;
use nalgebra::{Matrix3, Vector2, Vector3};
use relais_camera_model::{Camera, CameraError, Distortion, Intrinsics};

/// The camera whose pixels are normalised image points.
fn unit_camera() -> Result<Camera, CameraError> {
    Camera::new(
        Intrinsics::new(1.0, 1.0, 0.0, 0.0, 0.0)?,
        Distortion::NONE,
        1,
        1,
    )
}

/// Up to four P3P solutions.
pub type P3pSolutions = Vec<Pose, 4>;

/// Multiplies polynomials (ascending coefficients), result truncated to 5 terms.
fn mul(a: &[f64], b: &[f64]) -> [f64; 5] {
    let mut out = [0.0; 5];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            if i + j < 5 {
                out[i + j] += x * y;
            }
        }
    }
    out
}

fn validate3(points_w: &[Vector3<f64>; 3], rays: &[Vector3<f64>; 3]) -> Result<(), PoseError> {
    let finite = points_w
        .iter()
        .chain(rays)
        .all(|p| p.iter().all(|v| v.is_finite()));
    if !finite {
        return Err(PoseError::NonFinite);
    }
    if rays.iter().any(|r| !(r.norm() > 0.0)) {
        return Err(PoseError::NonFinite);
    }
    let [p1, p2, p3] = points_w;
    if p1 == p2 || p1 == p3 || p2 == p3 {
        return Err(PoseError::DuplicatePoints);
    }
    let (u, v) = (p2 - p1, p3 - p1);
    if !(u.cross(&v).norm() > 1e-12 * u.norm() * v.norm()) {
        return Err(PoseError::Collinear);
    }
    Ok(())
}

/// Whether distances satisfy the three law-of-cosines equations to 1e-9 (relative).
fn consistent(s: &Vector3<f64>, cos: &[f64; 3], d2: &[f64; 3]) -> bool {
    [(1usize, 2usize), (0, 2), (0, 1)]
        .iter()
        .enumerate()
        .all(|(k, &(a, b))| {
            let r = s[a] * s[a] + s[b] * s[b] - 2.0 * s[a] * s[b] * cos[k] - d2[k];
            r.abs() <= 1e-9 * (s[a] * s[a] + s[b] * s[b])
        })
}

/// Newton steps allowed when refining the ray distances.
const MAX_NEWTON: usize = 20;

/// Refines the ray distances s by Gauss–Newton on the three law-of-cosines equations.
fn refine(s: &mut Vector3<f64>, cos: &[f64; 3], d2: &[f64; 3]) {
    // Equations: (i, j, cos θ_ij, d_ij²) for the pairs (2,3), (1,3), (1,2).
    let pairs = [(1, 2), (0, 2), (0, 1)];
    // Newton on a square system: quadratic near a simple root, linear near a double one
    // (two close solutions); the quartic's root can be off
    // by 1e-4 for nearly parallel rays (distant points), so allow a few more steps.
    for _ in 0..MAX_NEWTON {
        let mut r = Vector3::zeros();
        let mut j = Matrix3::zeros();
        for (k, &(a, b)) in pairs.iter().enumerate() {
            r[k] = s[a] * s[a] + s[b] * s[b] - 2.0 * s[a] * s[b] * cos[k] - d2[k];
            j[(k, a)] = 2.0 * s[a] - 2.0 * s[b] * cos[k];
            j[(k, b)] = 2.0 * s[b] - 2.0 * s[a] * cos[k];
        }
        match j.try_inverse() {
            Some(inv) => {
                let step = inv * r;
                if !step.iter().all(|v| v.is_finite()) {
                    return;
                }
                *s -= step;
                if step.norm() <= 1e-15 * s.norm() {
                    return;
                }
            }
            None => return,
        }
    }
}

/// All poses (at most four) that map three world points onto three rays (bearing vectors
/// in the camera frame, any non-zero length; for a normalised image point (x, y) the ray
/// is (x, y, 1)). Every solution has the three points in front of the camera.
///
/// ```
/// use nalgebra::{Rotation3, Vector3};
/// use relais_pose_oi::{p3p, Pose};
/// let truth = Pose::new(Rotation3::from_euler_angles(0.2, 0.1, -0.3), Vector3::new(1.0, 0.5, 20.0));
/// let world = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(4.0, 0.0, 1.0), Vector3::new(0.0, 3.0, -1.0)];
/// let rays = world.map(|p| truth.transform(&p));
/// let solutions = p3p(&world, &rays)?;
/// assert!(solutions.iter().any(|s| (s.t_cw - truth.t_cw).norm() < 1e-8));
/// # Ok::<(), relais_pose_oi::PoseError>(())
/// ```
///
/// # Errors
/// [`PoseError::NonFinite`] (also for a zero ray), [`PoseError::DuplicatePoints`],
/// [`PoseError::Collinear`].
pub fn p3p(
    points_w: &[Vector3<f64>; 3],
    rays: &[Vector3<f64>; 3],
) -> Result<P3pSolutions, PoseError> {
    validate3(points_w, rays)?;
    let y = rays.map(|r| r.normalize());
    let [p1, p2, p3] = points_w;
    let a2 = (p2 - p3).norm_squared();
    let b2 = (p1 - p3).norm_squared();
    let c2 = (p1 - p2).norm_squared();
    let cos_alpha = y[1].dot(&y[2]);
    let cos_beta = y[0].dot(&y[2]);
    let cos_gamma = y[0].dot(&y[1]);
    // s2 = u s1, s3 = v s1. Eliminating u (linear in v-polynomials N / D) leaves
    // D² + N² − 2 cos γ N D − (c²/b²)(1 + v² − 2 v cos β) D² = 0, a quartic in v.
    let k_ac = (a2 - c2) / b2;
    let k_c = c2 / b2;
    let m = [1.0, -2.0 * cos_beta, 1.0];
    let n_poly = [k_ac + 1.0, -2.0 * k_ac * cos_beta, k_ac - 1.0];
    let d_poly = [2.0 * cos_gamma, -2.0 * cos_alpha];
    let dd = mul(&d_poly, &d_poly);
    let nn = mul(&n_poly, &n_poly);
    let nd = mul(&n_poly, &d_poly);
    let mdd = mul(&m, &dd);
    let quartic: [f64; 5] =
        core::array::from_fn(|i| dd[i] + nn[i] - 2.0 * cos_gamma * nd[i] - k_c * mdd[i]);

    let cos = [cos_alpha, cos_beta, cos_gamma];
    let d2 = [a2, b2, c2];
    let world_centroid = (p1 + p2 + p3) / 3.0;
    let mut solutions = P3pSolutions::new();
    for v in candidate_roots(&quartic, 1e-7) {
        let d = d_poly[0] + d_poly[1] * v;
        let n = n_poly[0] + n_poly[1] * v + n_poly[2] * v * v;
        let denominator = m[0] + m[1] * v + m[2] * v * v;
        if d.abs() < 1e-14 || !(denominator > 0.0) {
            continue;
        }
        let u = n / d;
        let s1 = libm::sqrt(b2 / denominator);
        let mut s = Vector3::new(s1, u * s1, v * s1);
        if !s.iter().all(|x| *x > 0.0) {
            continue;
        }
        refine(&mut s, &cos, &d2);
        if !s.iter().all(|x| *x > 0.0 && x.is_finite()) || !consistent(&s, &cos, &d2) {
            continue;
        }
        let cam = [y[0] * s[0], y[1] * s[1], y[2] * s[2]];
        let cam_centroid = (cam[0] + cam[1] + cam[2]) / 3.0;
        let cov = (0..3).fold(Matrix3::zeros(), |acc, i| {
            acc + (cam[i] - cam_centroid) * (points_w[i] - world_centroid).transpose()
        });
        let Some(r) = rotation_from_covariance(&cov) else {
            continue;
        };
        let pose = Pose::new(r, cam_centroid - r * world_centroid);
        let duplicate = solutions.iter().any(|q| {
            (q.t_cw - pose.t_cw).norm() <= 1e-9 * (1.0 + pose.t_cw.norm())
                && (q.r_cw.matrix() - pose.r_cw.matrix()).norm() <= 1e-9
        });
        if !duplicate && pose.is_finite() && points_w.iter().all(|p| pose.transform(p).z > 0.0) {
            let _ = solutions.push(pose);
        }
    }
    Ok(solutions)
}

/// P3P on the first three correspondences, disambiguated by the fourth: the solution whose
/// ray to the fourth point is closest in angle. `Ok(None)` when P3P has no solution.
///
/// # Errors
/// As [`p3p`], on the first three; [`PoseError::NonFinite`] for the fourth.
pub fn p3p_disambiguated(
    points_w: &[Vector3<f64>; 4],
    rays: &[Vector3<f64>; 4],
) -> Result<Option<Pose>, PoseError> {
    if !points_w[3]
        .iter()
        .chain(rays[3].iter())
        .all(|v| v.is_finite())
        || !(rays[3].norm() > 0.0)
    {
        return Err(PoseError::NonFinite);
    }
    let solutions = p3p(
        &[points_w[0], points_w[1], points_w[2]],
        &[rays[0], rays[1], rays[2]],
    )?;
    let ray = rays[3].normalize();
    let mut best: Option<(f64, Pose)> = None;
    for pose in solutions {
        let c = pose.transform(&points_w[3]);
        let cos = c.normalize().dot(&ray);
        if best.is_none_or(|(b, _)| cos > b) {
            best = Some((cos, pose));
        }
    }
    let Some((_, pose)) = best else {
        return Ok(None);
    };
    // Near-twin solutions (a near-double root) are polished on all four rays.
    if rays.iter().all(|r| r.z > 0.0) {
        if let Ok(camera) = unit_camera() {
            let image = rays.map(|r| Vector2::new(r.x / r.z, r.y / r.z));
            let (refined, _, _) = refine_pixels(&camera, select(points_w, &image, None), pose, 3);
            return Ok(Some(refined));
        }
    }
    Ok(Some(pose))
}
