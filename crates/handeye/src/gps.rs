//! GPS ↔ camera registration (SPEC §4, thesis eq. 4.26–4.34): p_cam = s R p_gps + t from
//! matched positions, by the thesis's normalised-difference-vector + Cayley method and by
//! the least-squares optimum (Umeyama 1991; Kabsch without scale), in 2-D or 3-D.

use crate::CalibError;
use nalgebra::{Matrix2, Matrix3, Rotation3, Vector2, Vector3};

/// A registration and its residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Registration<R, V> {
    /// Rotation (2 × 2 or 3 × 3 matrix), maps GPS-frame directions to the camera frame.
    pub r: R,
    /// Translation, metres.
    pub t: V,
    /// Scale (1 unless estimated).
    pub scale: f64,
    /// RMS residual per axis, metres.
    pub rms: V,
}

fn finite3(p: &[Vector3<f64>]) -> bool {
    p.iter().all(|v| v.iter().all(|x| x.is_finite()))
}

fn check3(gps: &[Vector3<f64>], cam: &[Vector3<f64>], needed: usize) -> Result<(), CalibError> {
    if gps.len() != cam.len() {
        return Err(CalibError::LengthMismatch);
    }
    if gps.len() < needed {
        return Err(CalibError::NotEnoughData {
            got: gps.len(),
            needed,
        });
    }
    if !finite3(gps) || !finite3(cam) {
        return Err(CalibError::InvalidInput);
    }
    Ok(())
}

/// The registration, or [`CalibError::InvalidInput`] when inputs so large that it
/// overflows made any part of it non-finite.
fn finite(
    reg: Registration<Matrix3<f64>, Vector3<f64>>,
) -> Result<Registration<Matrix3<f64>, Vector3<f64>>, CalibError> {
    let ok = reg
        .r
        .iter()
        .chain(reg.t.iter())
        .chain(reg.rms.iter())
        .all(|v| v.is_finite())
        && reg.scale.is_finite();
    if ok {
        Ok(reg)
    } else {
        Err(CalibError::InvalidInput)
    }
}

fn mean3(p: &[Vector3<f64>]) -> Vector3<f64> {
    p.iter().sum::<Vector3<f64>>() / p.len() as f64
}

fn rms3(
    gps: &[Vector3<f64>],
    cam: &[Vector3<f64>],
    s: f64,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
) -> Vector3<f64> {
    let mut sq = Vector3::zeros();
    for (g, c) in gps.iter().zip(cam) {
        let e = c - (s * r * g + t);
        sq += e.component_mul(&e);
    }
    (sq / gps.len() as f64).map(libm::sqrt)
}

/// Smallest sine of the angle between two point differences of the thesis's method (1°).
const MIN_SPREAD_SIN: f64 = 0.017_452_406;

/// The thesis's method (eq. 4.28–4.34): normalised differences N_i = (p_j − p_i)/‖·‖ for
/// i < n/2, j = i + n/2, in both frames; [N_gps + N_cam]× Ω = N_gps − N_cam by least
/// squares; R = (I + \[Ω\]×)(I − \[Ω\]×)⁻¹ (Cayley, θ = 2 atan ‖Ω‖: rotations near 180° are
/// out of its reach); t = mean(p_cam) − R mean(p_gps); no scale.
///
/// # Errors
/// [`CalibError::NotEnoughData`] below 4 points, [`CalibError::LengthMismatch`],
/// [`CalibError::InvalidInput`], [`CalibError::Degenerate`] for coincident points or
/// differences all within 1° of parallel (collinear points).
pub fn register_thesis(
    gps: &[Vector3<f64>],
    cam: &[Vector3<f64>],
) -> Result<Registration<Matrix3<f64>, Vector3<f64>>, CalibError> {
    check3(gps, cam, 4)?;
    let half = gps.len() / 2;
    let (mut n, mut rhs) = (Matrix3::zeros(), Vector3::zeros());
    let mut used = 0;
    // The differences must span two directions: collinear points leave the rotation
    // about their line free (the least-norm solution would pick one silently).
    let (mut first, mut spread) = (None::<Vector3<f64>>, 0.0f64);
    for i in 0..half {
        let j = i + half;
        let (dg, dc) = (gps[j] - gps[i], cam[j] - cam[i]);
        let (lg, lc) = (dg.norm(), dc.norm());
        if !(lg > 1e-9 && lc > 1e-9) {
            continue;
        }
        let (ng, nc) = (dg / lg, dc / lc);
        match first {
            None => first = Some(ng),
            Some(f) => spread = spread.max(f.cross(&ng).norm()),
        }
        let s = (ng + nc).cross_matrix();
        n += s.transpose() * s;
        rhs += s.transpose() * (ng - nc);
        used += 1;
    }
    if used < 2 || !(spread >= MIN_SPREAD_SIN) {
        return Err(CalibError::Degenerate);
    }
    let scale = n.norm().max(1e-300);
    if !(n.determinant().abs() > 1e-12 * scale * scale * scale) {
        // Planar data: Ω is along the normal only. Solve in the least-norm sense by
        // regularising the unconstrained directions.
        let reg = n + Matrix3::identity() * (1e-9 * scale);
        if !(reg.determinant().abs() > 0.0) {
            return Err(CalibError::Degenerate);
        }
        return finish_cayley(
            gps,
            cam,
            reg.try_inverse().ok_or(CalibError::Degenerate)? * rhs,
        );
    }
    finish_cayley(
        gps,
        cam,
        n.try_inverse().ok_or(CalibError::Degenerate)? * rhs,
    )
}

fn finish_cayley(
    gps: &[Vector3<f64>],
    cam: &[Vector3<f64>],
    omega: Vector3<f64>,
) -> Result<Registration<Matrix3<f64>, Vector3<f64>>, CalibError> {
    let s = omega.cross_matrix();
    let inv = (Matrix3::identity() - s)
        .try_inverse()
        .ok_or(CalibError::Degenerate)?;
    // Orthonormal in exact arithmetic; re-projected so rounding (large ‖Ω‖, near 180°)
    // cannot leave a matrix that is not a rotation.
    let r = *crate::so3::project(&((Matrix3::identity() + s) * inv))?.matrix();
    let t = mean3(cam) - r * mean3(gps);
    let rms = rms3(gps, cam, 1.0, &r, &t);
    finite(Registration {
        r,
        t,
        scale: 1.0,
        rms,
    })
}

/// Least-squares rigid (or similarity, with `with_scale`) registration in 3-D (Umeyama
/// 1991): the optimum of Σ ‖p_cam − (s R p_gps + t)‖², det R = +1 always.
///
/// # Errors
/// [`CalibError::NotEnoughData`] below 3 points, [`CalibError::LengthMismatch`],
/// [`CalibError::InvalidInput`], [`CalibError::Degenerate`] for collinear or coincident
/// points.
pub fn register_umeyama(
    gps: &[Vector3<f64>],
    cam: &[Vector3<f64>],
    with_scale: bool,
) -> Result<Registration<Matrix3<f64>, Vector3<f64>>, CalibError> {
    check3(gps, cam, 3)?;
    let (mg, mc) = (mean3(gps), mean3(cam));
    let mut cov = Matrix3::zeros();
    let mut var = 0.0;
    for (g, c) in gps.iter().zip(cam) {
        cov += (c - mc) * (g - mg).transpose();
        var += (g - mg).norm_squared();
    }
    let n = gps.len() as f64;
    cov /= n;
    var /= n;
    let svd = cov.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CalibError::Degenerate);
    };
    let d = svd.singular_values;
    if !(d[1] > 1e-12 * d[0].max(1e-300)) || !(var > 0.0) {
        return Err(CalibError::Degenerate);
    }
    let sign = (u * v_t).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign));
    let r = *crate::so3::project(&(u * fix * v_t))?.matrix();
    let scale = if with_scale {
        (d[0] + d[1] + sign * d[2]) / var
    } else {
        1.0
    };
    let t = mc - scale * r * mg;
    let rms = rms3(gps, cam, scale, &r, &t);
    finite(Registration { r, t, scale, rms })
}

/// [`register_umeyama`] in the plane (the thesis uses GPS in 2-D): closed form,
/// θ = atan2(Σ cross, Σ dot) of the centred points.
///
/// # Errors
/// As [`register_umeyama`] (2 points suffice in the plane).
pub fn register_umeyama_2d(
    gps: &[Vector2<f64>],
    cam: &[Vector2<f64>],
    with_scale: bool,
) -> Result<Registration<Matrix2<f64>, Vector2<f64>>, CalibError> {
    if gps.len() != cam.len() {
        return Err(CalibError::LengthMismatch);
    }
    if gps.len() < 2 {
        return Err(CalibError::NotEnoughData {
            got: gps.len(),
            needed: 2,
        });
    }
    if gps
        .iter()
        .chain(cam)
        .any(|v| v.iter().any(|x| !x.is_finite()))
    {
        return Err(CalibError::InvalidInput);
    }
    let n = gps.len() as f64;
    let mg = gps.iter().sum::<Vector2<f64>>() / n;
    let mc = cam.iter().sum::<Vector2<f64>>() / n;
    let (mut dot, mut cross, mut var) = (0.0, 0.0, 0.0);
    for (g, c) in gps.iter().zip(cam) {
        let (a, b) = (g - mg, c - mc);
        dot += a.dot(&b);
        cross += a.x * b.y - a.y * b.x;
        var += a.norm_squared();
    }
    if !(var > 1e-18) || !(dot.abs() + cross.abs() > 0.0) {
        return Err(CalibError::Degenerate);
    }
    let theta = libm::atan2(cross, dot);
    let r = *nalgebra::Rotation2::new(theta).matrix();
    let scale = if with_scale {
        libm::sqrt(dot * dot + cross * cross) / var
    } else {
        1.0
    };
    let t = mc - scale * r * mg;
    let mut sq = Vector2::zeros();
    for (g, c) in gps.iter().zip(cam) {
        let e = c - (scale * r * g + t);
        sq += e.component_mul(&e);
    }
    let reg = Registration {
        r,
        t,
        scale,
        rms: (sq / n).map(libm::sqrt),
    };
    if reg.t.iter().chain(reg.rms.iter()).all(|v| v.is_finite()) && scale.is_finite() {
        Ok(reg)
    } else {
        Err(CalibError::InvalidInput)
    }
}

/// A 3-D registration's rotation as a rotation type (its matrix is orthonormal with
/// det +1 by construction).
pub fn rotation_of(reg: &Registration<Matrix3<f64>, Vector3<f64>>) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(reg.r)
}
