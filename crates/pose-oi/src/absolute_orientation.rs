//! The rotation of absolute orientation (Arun et al. 1987, Umeyama 1991): the R that
//! maximises tr(Rᵀ S) for a 3×3 cross-covariance S, with the det = +1 fix.

use nalgebra::{Matrix3, Rotation3};

/// argmax_R tr(Rᵀ S) over proper rotations, `None` for a non-finite or zero S.
pub(crate) fn rotation_from_covariance(s: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    if !s.iter().all(|v| v.is_finite()) || s.iter().all(|v| *v == 0.0) {
        return None;
    }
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
