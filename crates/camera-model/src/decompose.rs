use crate::{CalibrationError, Intrinsics};
use nalgebra::{Matrix3, Matrix3x4, Rotation3, Vector3};

/// A 3×4 projection matrix P ∝ K [R_CW | t_CW] split into its factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decomposition {
    /// Intrinsics, with skew (K₃₃ = 1).
    pub intrinsics: Intrinsics,
    /// Rotation world → camera, det = +1.
    pub r_cw: Rotation3<f64>,
    /// Translation world → camera: X_c = R_CW X_w + t_CW (units of the world points).
    pub t_cw: Vector3<f64>,
}

/// Splits a projection matrix `p` (any non-zero scale, either sign) into K, R_CW and t_CW
/// by an RQ decomposition of its left 3×3 block, with positive focal lengths, K₃₃ = 1 and
/// a proper rotation. The sign of `p` is chosen so that det(KR) > 0. This is what OpenCV's
/// `decomposeProjectionMatrix` computes (which the oracle tests check).
///
/// # Errors
/// [`CalibrationError::NonFinite`], [`CalibrationError::Degenerate`] if the left block is
/// singular.
pub fn decompose_projection(p: &Matrix3x4<f64>) -> Result<Decomposition, CalibrationError> {
    if !p.iter().all(|v| v.is_finite()) {
        return Err(CalibrationError::NonFinite);
    }
    let mut m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let mut p4: Vector3<f64> = p.column(3).into_owned();
    let scale = m.row(2).norm();
    let det = m.determinant();
    let volume = m.row(0).norm() * m.row(1).norm() * scale;
    if !(volume > 0.0) || !volume.is_finite() || !(det.abs() > 1e-12 * volume) {
        return Err(CalibrationError::Degenerate);
    }
    // P is defined up to scale: normalise ‖m₃‖ = 1 and det(M) > 0.
    let s = if det > 0.0 { 1.0 / scale } else { -1.0 / scale };
    m *= s;
    p4 *= s;
    let (k, r) = rq(&m).ok_or(CalibrationError::Degenerate)?;
    let k = k / k[(2, 2)];
    let t = k.try_inverse().ok_or(CalibrationError::Degenerate)? * p4;
    let intrinsics = Intrinsics::new(k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)], k[(0, 1)])
        .map_err(|_| CalibrationError::Degenerate)?;
    Ok(Decomposition {
        intrinsics,
        r_cw: Rotation3::from_matrix_unchecked(r),
        t_cw: t,
    })
}

/// RQ decomposition M = K R with K upper triangular with positive diagonal and R
/// orthogonal, through the QR decomposition of the row-reversed transpose.
fn rq(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    // J reverses rows: (J M)ᵀ = Q U  ⇒  M = (J Uᵀ J)(J Qᵀ).
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (j * m).transpose().qr();
    let (q, u) = (qr.q(), qr.r());
    let mut k = j * u.transpose() * j;
    let mut r = j * q.transpose();
    for i in 0..3 {
        if k[(i, i)] < 0.0 {
            // K D and D R with D = diag(±1) keep the product.
            for row in 0..3 {
                k[(row, i)] = -k[(row, i)];
            }
            for col in 0..3 {
                r[(i, col)] = -r[(i, col)];
            }
        }
        if k[(i, i)] == 0.0 {
            return None;
        }
    }
    Some((k, r))
}
