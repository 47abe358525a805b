//! Rotation helpers that stay exact at 180°: logarithm through the unit quaternion
//! (nalgebra's `scaled_axis` returns zero at π), projection of a matrix onto SO(3).

use crate::CalibError;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The rotation vector θ n (radians) of `r`, θ ∈ [0, π], exact near π.
pub fn log(r: &Rotation3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(r);
    // q and −q are the same rotation: take w ≥ 0 so θ = 2 atan2(|v|, w) ≤ π.
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s < 1e-300 {
        return Vector3::zeros();
    }
    let theta = 2.0 * libm::atan2(s, w);
    v * (theta / s)
}

/// The rotation of rotation vector `w` (radians).
pub fn exp(w: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_scaled_axis(*w)
}

/// Angle of `r`, degrees.
pub fn angle_deg(r: &Rotation3<f64>) -> f64 {
    log(r).norm().to_degrees()
}

/// The geodesic distance between two rotations, degrees.
pub fn distance_deg(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    angle_deg(&(a.inverse() * b))
}

/// The rotation nearest to `m` in the Frobenius norm (det = +1 always: a reflection is
/// never returned). `Err(Degenerate)` when `m` has rank below 2.
pub fn project(m: &Matrix3<f64>) -> Result<Rotation3<f64>, CalibError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(CalibError::InvalidInput);
    }
    // nalgebra's `svd` orders the singular values decreasingly.
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CalibError::Degenerate);
    };
    let s = svd.singular_values;
    if !(s[1] > 1e-12 * s[0].max(1e-300)) {
        return Err(CalibError::Degenerate);
    }
    // U diag(1, 1, det(U Vᵀ)) Vᵀ: the smallest singular direction takes the sign.
    let d = (u * v_t).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
    Ok(Rotation3::from_matrix_unchecked(u * fix * v_t))
}

/// A rotation checked to be one (orthonormal to 1e-6, det +1) and finite.
pub fn checked(m: &Matrix3<f64>) -> Result<Rotation3<f64>, CalibError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(CalibError::InvalidInput);
    }
    let err = (m.transpose() * m - Matrix3::identity()).abs().max();
    if err > 1e-6 || m.determinant() < 0.0 {
        return Err(CalibError::InvalidInput);
    }
    Ok(Rotation3::from_matrix_unchecked(*m))
}

pub(crate) fn square(x: f64) -> f64 {
    x * x
}

pub(crate) fn cube(x: f64) -> f64 {
    x * x * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_is_exact_at_and_near_180_degrees() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for theta in [
            0.0,
            1e-9,
            0.5,
            3.0,
            core::f64::consts::PI - 1e-9,
            core::f64::consts::PI,
        ] {
            let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), theta);
            let w = log(&r);
            assert!((w.norm() - theta).abs() < 1e-9, "θ {theta}: {}", w.norm());
            assert!((exp(&w).matrix() - r.matrix()).norm() < 1e-9);
        }
    }

    #[test]
    fn projection_never_returns_a_reflection() {
        let r = Rotation3::from_euler_angles(0.2, -0.7, 1.9);
        let reflected = r.matrix() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let p = project(&reflected).unwrap();
        assert!((p.matrix().determinant() - 1.0).abs() < 1e-12);
        let p = project(&(r.matrix() * 2.5)).unwrap();
        assert!((p.matrix() - r.matrix()).norm() < 1e-12);
        assert_eq!(
            project(&Matrix3::zeros()).map(|_| ()),
            Err(CalibError::Degenerate)
        );
    }
}
