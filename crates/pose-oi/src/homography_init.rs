//! Start pose for (nearly) planar scenes — façades — from the homography between the
//! plane and the image (Zhang 2000; Hartley & Zisserman 2004, §8.1 for the
//! decomposition with K = I on normalised image points).

use crate::absolute_orientation::rotation_from_covariance;
use crate::precompute::Pairs;
use nalgebra::{Matrix3, SMatrix, Vector2, Vector3};

/// Orthonormal basis of the best-fit plane of centred points, columns e1, e2 (in-plane,
/// by decreasing spread) and e3 = e1 × e2 (normal), and the ratio of the smallest to the
/// largest scatter eigenvalue (0 for an exact plane).
pub(crate) fn plane_basis(pairs: impl Pairs, centroid: &Vector3<f64>) -> (Matrix3<f64>, f64) {
    let scatter = pairs.fold(Matrix3::zeros(), |a, (p, _)| {
        let d = p - centroid;
        a + d * d.transpose()
    });
    let eigen = scatter.symmetric_eigen();
    let ev = &eigen.eigenvalues;
    let mut order = [0usize, 1, 2];
    // Three elements: a sorting network.
    if ev[order[0]] < ev[order[1]] {
        order.swap(0, 1);
    }
    if ev[order[1]] < ev[order[2]] {
        order.swap(1, 2);
    }
    if ev[order[0]] < ev[order[1]] {
        order.swap(0, 1);
    }
    let e1 = eigen.eigenvectors.column(order[0]).into_owned();
    let e2 = eigen.eigenvectors.column(order[1]).into_owned();
    let e3 = e1.cross(&e2);
    let largest = eigen.eigenvalues[order[0]];
    let ratio = if largest > 0.0 {
        eigen.eigenvalues[order[2]].max(0.0) / largest
    } else {
        0.0
    };
    (Matrix3::from_columns(&[e1, e2, e3]), ratio)
}

/// Hartley normalisation of 2-D points: (centroid, scale).
fn normalisation(points: impl Iterator<Item = Vector2<f64>> + Clone) -> (Vector2<f64>, f64) {
    let n = points.clone().count() as f64;
    let c = points.clone().fold(Vector2::zeros(), |a, p| a + p) / n;
    let d = points.map(|p| (p - c).norm()).sum::<f64>() / n;
    (
        c,
        if d > 0.0 {
            core::f64::consts::SQRT_2 / d
        } else {
            1.0
        },
    )
}

/// Rotation R_CW of a plane seen through normalised image points, or `None` when the
/// homography is degenerate.
pub(crate) fn planar_rotation(
    pairs: impl Pairs,
    centroid: &Vector3<f64>,
    basis: &Matrix3<f64>,
) -> Option<nalgebra::Rotation3<f64>> {
    let e1 = basis.column(0);
    let e2 = basis.column(1);
    let plane = |p: &Vector3<f64>| {
        let d = p - centroid;
        Vector2::new(d.dot(&e1), d.dot(&e2))
    };
    let (cp, sp) = normalisation(pairs.clone().map(|(p, _)| plane(&p)));
    let (ci, si) = normalisation(pairs.clone().map(|(_, x)| x));
    // The DLT with h₉ = 1 (the plane's centroid, the origin of the normalised plane
    // coordinates, is in view, so h₉ ≠ 0): 8×8 normal equations solved by Cholesky.
    let mut ata = SMatrix::<f64, 8, 8>::zeros();
    let mut atb = SMatrix::<f64, 8, 1>::zeros();
    for (p, x) in pairs {
        let u = (plane(&p) - cp) * sp;
        let m = (x - ci) * si;
        let rows = [
            ([u.x, u.y, 1.0, 0.0, 0.0, 0.0, -m.x * u.x, -m.x * u.y], m.x),
            ([0.0, 0.0, 0.0, u.x, u.y, 1.0, -m.y * u.x, -m.y * u.y], m.y),
        ];
        for (row, rhs) in rows {
            let r = SMatrix::<f64, 8, 1>::from_row_slice(&row);
            ata += r * r.transpose();
            atb += r * rhs;
        }
    }
    let h = ata.cholesky()?.solve(&atb);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    // Undo the normalisations: H = Ti⁻¹ Hn Tp.
    let ti_inv = Matrix3::new(1.0 / si, 0.0, ci.x, 0.0, 1.0 / si, ci.y, 0.0, 0.0, 1.0);
    let tp = Matrix3::new(sp, 0.0, -sp * cp.x, 0.0, sp, -sp * cp.y, 0.0, 0.0, 1.0);
    let hm = ti_inv * hn * tp;
    let (h1, h2, h3) = (hm.column(0), hm.column(1), hm.column(2));
    let scale = 2.0 / (h1.norm() + h2.norm());
    // The plane's centroid (plane coordinates (0, 0)) must be in front: h3 ∝ its position.
    let sign = if h3.z >= 0.0 { 1.0 } else { -1.0 };
    let r1 = h1 * (scale * sign);
    let r2 = h2 * (scale * sign);
    let m = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    // Nearest rotation to [r1 r2 r3] (polar factor), mapped back to world axes.
    let r_plane = rotation_from_covariance(&m)?;
    let r = r_plane.matrix() * basis.transpose();
    Some(nalgebra::Rotation3::from_matrix_unchecked(r))
}
