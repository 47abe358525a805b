//! The rotation of absolute orientation (Arun et al. 1987, Umeyama 1991): the R that
//! maximises tr(Rᵀ S) for a 3×3 cross-covariance S, with the det = +1 fix.

use nalgebra::{Matrix3, Rotation3};

/// Iterations of the polar Newton iteration before falling back to the SVD.
const MAX_POLAR_ITERATIONS: usize = 12;

/// argmax_R tr(Rᵀ S) over proper rotations, `None` for a non-finite or zero S.
///
/// When det S > 0 the answer is the orthogonal polar factor of S, computed by Higham's
/// scaled Newton iteration X ← ½(γX + γ⁻¹X⁻ᵀ) (Higham 1986), quadratically convergent
/// and several times cheaper than a 3×3 SVD; otherwise (or if it has not converged) the
/// SVD with the det = +1 fix.
pub(crate) fn rotation_from_covariance(s: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    if !s.iter().all(|v| v.is_finite()) || s.iter().all(|v| *v == 0.0) {
        return None;
    }
    let scale = s.norm();
    let mut x = s / scale;
    if x.determinant() > 1e-6 {
        for _ in 0..MAX_POLAR_ITERATIONS {
            let Some(inv) = x.try_inverse() else { break };
            let gamma = libm::sqrt(inv.norm() / x.norm());
            let next = (x * gamma + inv.transpose() / gamma) * 0.5;
            let change = (next - x).norm();
            x = next;
            // Quadratic convergence: after a change of 1e-8, one more step reaches ε.
            if change < 1e-8 {
                let Some(inv) = x.try_inverse() else { break };
                x = (x + inv.transpose()) * 0.5;
                return Some(Rotation3::from_matrix_unchecked(x));
            }
        }
    }
    svd_rotation(s)
}

fn svd_rotation(s: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    let svd = s.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        // The smallest singular value's direction flips (nalgebra sorts them descending).
        let (imin, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))?;
        d[(imin, imin)] = -1.0;
    }
    let r = u * d * v_t;
    r.iter()
        .all(|v| v.is_finite())
        .then(|| Rotation3::from_matrix_unchecked(r))
}
