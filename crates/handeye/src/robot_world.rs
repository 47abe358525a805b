//! Robot-world / hand-eye calibration A X = Z B (Shah 2013, Kronecker product): both
//! unknown transforms at once. The thesis's model R_CW = R_CI R_IG R_GW is this problem
//! with A = R_CW (world → camera), X = R_GWᵀ, Z = R_CI, B = R_IG — the peer OpenCV
//! offers for the thesis's method (`calibrateRobotWorldHandEye`, SHAH).

use crate::axxb::Rigid;
use crate::so3::project;
use crate::CalibError;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// The two transforms of A X = Z B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotWorld {
    /// X (OpenCV's base2world).
    pub x: Rigid,
    /// Z (OpenCV's gripper2cam).
    pub z: Rigid,
    /// RMS over the stations of the angle between A X and Z B, degrees.
    pub residual_rot_deg: f64,
    /// RMS over the stations of the distance between the translations, metres.
    pub residual_t_m: f64,
}

/// Shah's closed form: vec(R_Z) = (R_B ⊗ R_A) vec(R_X) for every station, so vec(R_X)
/// and vec(R_Z) are the leading singular vectors of Σ R_B ⊗ R_A (column-major vec),
/// scaled and projected onto SO(3); then t_X, t_Z by linear least squares from
/// R_A t_X − t_Z = R_Z t_B − t_A.
///
/// `a` are A_i (e.g. world → camera), `b` are B_i (e.g. base → gripper).
///
/// # Errors
/// [`CalibError::NotEnoughData`] below 3 stations, [`CalibError::LengthMismatch`],
/// [`CalibError::InvalidInput`], [`CalibError::Degenerate`].
pub fn robot_world_shah(a: &[Rigid], b: &[Rigid]) -> Result<RobotWorld, CalibError> {
    validate(a, b)?;
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    for (pa, pb) in a.iter().zip(b) {
        let (ra, rb) = (pa.r.matrix(), pb.r.matrix());
        // (R_B ⊗ R_A)[(3j + i, 3l + m)] = R_B[j, l] R_A[i, m]
        for j in 0..3 {
            for l in 0..3 {
                for i in 0..3 {
                    for m in 0..3 {
                        k[(3 * j + i, 3 * l + m)] += rb[(j, l)] * ra[(i, m)];
                    }
                }
            }
        }
    }
    let svd = k.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CalibError::Degenerate);
    };
    let s = svd.singular_values;
    if !(s[0] - s[1] > 1e-9 * s[0].max(1e-300)) {
        return Err(CalibError::Degenerate);
    }
    let vx = v_t.row(0).transpose();
    let vz = u.column(0);
    let mut mx = Matrix3::from_fn(|i, j| vx[3 * j + i]);
    let mut mz = Matrix3::from_fn(|i, j| vz[3 * j + i]);
    // Singular vectors have an arbitrary common sign: det must be positive.
    if mx.determinant() < 0.0 {
        mx = -mx;
        mz = -mz;
    }
    let rx = project(&mx)?;
    let rz = project(&mz)?;
    // Translations: [R_A, −I] [t_X; t_Z] = R_Z t_B − t_A, normal equations (6 × 6).
    let mut n = SMatrix::<f64, 6, 6>::zeros();
    let mut rhs = SMatrix::<f64, 6, 1>::zeros();
    for (pa, pb) in a.iter().zip(b) {
        let mut c = SMatrix::<f64, 3, 6>::zeros();
        c.fixed_view_mut::<3, 3>(0, 0).copy_from(pa.r.matrix());
        c.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-Matrix3::identity()));
        let d = rz * pb.t - pa.t;
        n += c.transpose() * c;
        rhs += c.transpose() * d;
    }
    let sol = n
        .try_inverse()
        .filter(|_| {
            n.determinant().abs()
                > 1e-12 * crate::so3::cube(crate::so3::square(n.norm())).max(1e-300)
        })
        .ok_or(CalibError::Degenerate)?
        * rhs;
    let x = Rigid {
        r: rx,
        t: Vector3::new(sol[0], sol[1], sol[2]),
    };
    let z = Rigid {
        r: rz,
        t: Vector3::new(sol[3], sol[4], sol[5]),
    };
    finish(a, b, x, z)
}

/// Li, Wang & Wu (2010): rotations and translations of A X = Z B at once, as the linear
/// least-squares solution of (row-major vec)
/// (R_A ⊗ I) vec R_X − (I ⊗ R_Bᵀ) vec R_Z = 0 and (I ⊗ t_Bᵀ) vec R_Z − R_A t_X + t_Z = t_A,
/// the rotations then projected onto SO(3) and the translations kept.
///
/// # Errors
/// As [`robot_world_shah`].
pub fn robot_world_li(a: &[Rigid], b: &[Rigid]) -> Result<RobotWorld, CalibError> {
    validate(a, b)?;
    let mut n = SMatrix::<f64, 24, 24>::zeros();
    let mut rhs = SMatrix::<f64, 24, 1>::zeros();
    for (pa, pb) in a.iter().zip(b) {
        let (ra, rb) = (pa.r.matrix(), pb.r.matrix());
        let mut m = SMatrix::<f64, 12, 24>::zeros();
        let mut d = SMatrix::<f64, 12, 1>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    // (R_A ⊗ I)[(3i + k, 3j + k)] = R_A[i, j]
                    m[(3 * i + k, 3 * j + k)] += ra[(i, j)];
                    // (I ⊗ R_Bᵀ)[(3i + j, 3i + k)] = R_B[k, j]
                    m[(3 * i + j, 9 + 3 * i + k)] -= rb[(k, j)];
                }
                // (I ⊗ t_Bᵀ)[(i, 3i + j)] = t_B[j]
                m[(9 + i, 9 + 3 * i + j)] += pb.t[j];
                m[(9 + i, 18 + j)] -= ra[(i, j)];
            }
            m[(9 + i, 21 + i)] += 1.0;
            d[9 + i] = pa.t[i];
        }
        n += m.transpose() * m;
        rhs += m.transpose() * d;
    }
    let chol = n.cholesky().ok_or(CalibError::Degenerate)?;
    let w = chol.solve(&rhs);
    let mx = Matrix3::from_fn(|i, j| w[3 * i + j]);
    let mz = Matrix3::from_fn(|i, j| w[9 + 3 * i + j]);
    let x = Rigid {
        r: project(&mx)?,
        t: Vector3::new(w[18], w[19], w[20]),
    };
    let z = Rigid {
        r: project(&mz)?,
        t: Vector3::new(w[21], w[22], w[23]),
    };
    finish(a, b, x, z)
}

/// At least 3 stations, the same number of each, rotations that are rotations, finite
/// translations.
fn validate(a: &[Rigid], b: &[Rigid]) -> Result<(), CalibError> {
    if a.len() != b.len() {
        return Err(CalibError::LengthMismatch);
    }
    if a.len() < 3 {
        return Err(CalibError::NotEnoughData {
            got: a.len(),
            needed: 3,
        });
    }
    for p in a.iter().chain(b) {
        crate::so3::checked(p.r.matrix())?;
        if p.t.iter().any(|v| !v.is_finite()) {
            return Err(CalibError::InvalidInput);
        }
    }
    Ok(())
}

fn finish(a: &[Rigid], b: &[Rigid], x: Rigid, z: Rigid) -> Result<RobotWorld, CalibError> {
    let (mut sr, mut st) = (0.0, 0.0);
    for (pa, pb) in a.iter().zip(b) {
        let d = crate::so3::distance_deg(&(pa.r * x.r), &(z.r * pb.r));
        sr += d * d;
        st += ((pa.r * x.t + pa.t) - (z.r * pb.t + z.t)).norm_squared();
    }
    let k = a.len() as f64;
    let out = RobotWorld {
        x,
        z,
        residual_rot_deg: libm::sqrt(sr / k),
        residual_t_m: libm::sqrt(st / k),
    };
    if out.x.t.iter().chain(out.z.t.iter()).all(|v| v.is_finite()) && out.residual_t_m.is_finite() {
        Ok(out)
    } else {
        Err(CalibError::InvalidInput)
    }
}
