//! AX = XB hand-eye calibration from pose pairs: Park & Martin (1994) and Tsai & Lenz
//! (1989), with OpenCV's `calibrateHandEye` conventions so results compare directly.
//!
//! Inputs per station i: the gripper (hand, IMU, robot flange) pose in the base frame,
//! T_bg_i, and the target (calibration object, world) pose in the camera frame, T_ct_i.
//! Every pair i < j gives a gripper motion A = T_bg_j⁻¹ T_bg_i and a camera motion
//! B = T_ct_j T_ct_i⁻¹ with A X = X B, X = T_gc the camera pose in the gripper frame.

use crate::so3::{cube, distance_deg, exp, log, square};
use crate::CalibError;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform: x' = R x + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation.
    pub r: Rotation3<f64>,
    /// Translation, metres.
    pub t: Vector3<f64>,
}

impl Rigid {
    fn inverse(&self) -> Rigid {
        let ri = self.r.inverse();
        Rigid {
            r: ri,
            t: -(ri * self.t),
        }
    }

    fn then(&self, other: &Rigid) -> Rigid {
        // self ∘ other: x ↦ self(other(x)).
        Rigid {
            r: self.r * other.r,
            t: self.r * other.t + self.t,
        }
    }

    /// As an nalgebra isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.t),
            UnitQuaternion::from_rotation_matrix(&self.r),
        )
    }
}

/// The pair filter OpenCV 5's `CALIB_HAND_EYE_TSAI` applies, degrees.
pub const TSAI_OPENCV_RANGE_DEG: (f64, f64) = (17.25, 116.4);

/// The solver.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum HandEyeMethod {
    /// Park & Martin: rotation from the log-map least squares (Kabsch on the motion axes),
    /// translation by linear least squares.
    Park,
    /// Tsai & Lenz: rotation from the modified Rodrigues vectors, translation by linear
    /// least squares. Only motion pairs whose gripper rotation lies in `pair_range_deg`
    /// are used: small motions have noise for axes, and the linear system degrades for
    /// large ones. (0, 180) keeps every pair; [`TSAI_OPENCV_RANGE_DEG`] is OpenCV 5's
    /// choice.
    Tsai {
        /// Smallest and largest relative rotation of a pair used, degrees.
        pair_range_deg: (f64, f64),
    },
    /// Horaud & Dornaika (1995): the unit quaternion minimising Σ ‖q_A q_X − q_X q_B‖²
    /// (smallest eigenvector of a 4 × 4 matrix), translation by linear least squares.
    Horaud,
    /// Andreff, Horaud & Espiau (2001): vec(R_X) as the null vector of the stacked
    /// I − R_B ⊗ R_A, projected onto SO(3); translation by linear least squares.
    Andreff,
    /// Daniilidis (1999): rotation and translation at once from dual quaternions (the
    /// two-dimensional null space of the stacked motion constraints).
    Daniilidis,
    /// Vector alignment as for gravity (Horn's closed form, equivalent to Davenport's
    /// q-method): the rotation that best maps the unit motion axes of the camera onto
    /// those of the gripper, every pair weighted alike; translation by least squares.
    AxisAlignment,
}

/// A hand-eye result with its residuals over the motion pairs used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEye {
    /// X: the camera pose in the gripper frame (OpenCV's cam2gripper).
    pub cam2gripper: Rigid,
    /// RMS over the pairs of the angle between A X and X B, degrees.
    pub residual_rot_deg: f64,
    /// RMS over the pairs of the distance between the translations of A X and X B, metres.
    pub residual_t_m: f64,
    /// Motion pairs used.
    pub pairs: usize,
}

fn validate(poses: &[Rigid]) -> Result<(), CalibError> {
    for p in poses {
        if p.t
            .iter()
            .chain(p.r.matrix().iter())
            .any(|v| !v.is_finite())
        {
            return Err(CalibError::InvalidInput);
        }
        crate::so3::checked(p.r.matrix())?;
    }
    Ok(())
}

/// The motion pairs (A, B) of stations i < j.
pub(crate) fn motion_pairs<'a>(
    gripper2base: &'a [Rigid],
    target2cam: &'a [Rigid],
) -> impl Iterator<Item = (Rigid, Rigid)> + 'a {
    pairs(gripper2base, target2cam)
}

/// The motion pairs (A, B) of stations i < j.
fn pairs<'a>(
    gripper2base: &'a [Rigid],
    target2cam: &'a [Rigid],
) -> impl Iterator<Item = (Rigid, Rigid)> + 'a {
    let n = gripper2base.len();
    (0..n).flat_map(move |i| {
        (i + 1..n).map(move |j| {
            let a = gripper2base[j].inverse().then(&gripper2base[i]);
            let b = target2cam[j].then(&target2cam[i].inverse());
            (a, b)
        })
    })
}

/// Smallest rotation of a relative motion that carries an axis, degrees.
const MIN_MOTION_DEG: f64 = 1.0;
/// Smallest angle between two motions' axes for X to be determined, degrees.
const MIN_AXIS_SPREAD_DEG: f64 = 2.0;

/// [`CalibError::Degenerate`] unless two relative gripper motions turn by at least
/// [`MIN_MOTION_DEG`] about axes at least [`MIN_AXIS_SPREAD_DEG`] apart: with every axis
/// parallel (or no rotation at all) the rotation of X about that axis and its translation
/// along it are not observable, whatever the method: every one of them would return an
/// arbitrary answer with a small residual.
fn motions_constrain(gripper2base: &[Rigid], target2cam: &[Rigid]) -> Result<(), CalibError> {
    let min_angle = MIN_MOTION_DEG.to_radians();
    let min_sin = libm::sin(MIN_AXIS_SPREAD_DEG.to_radians());
    let mut first: Option<Vector3<f64>> = None;
    for (a, _) in pairs(gripper2base, target2cam) {
        let w = a.r.scaled_axis();
        let angle = w.norm();
        if !(angle >= min_angle) {
            continue;
        }
        let axis = w / angle;
        match first {
            None => first = Some(axis),
            Some(f) if f.cross(&axis).norm() >= min_sin => return Ok(()),
            Some(_) => {}
        }
    }
    Err(CalibError::Degenerate)
}

/// Solves A X = X B (see the module docs for the frames).
///
/// # Errors
/// [`CalibError::NotEnoughData`] below 3 stations, [`CalibError::LengthMismatch`],
/// [`CalibError::InvalidInput`], [`CalibError::Degenerate`] when the motion axes do not
/// span two directions (the rotation is then not unique) or the translation system is
/// singular.
pub fn hand_eye(
    gripper2base: &[Rigid],
    target2cam: &[Rigid],
    method: HandEyeMethod,
) -> Result<HandEye, CalibError> {
    if gripper2base.len() != target2cam.len() {
        return Err(CalibError::LengthMismatch);
    }
    if gripper2base.len() < 3 {
        return Err(CalibError::NotEnoughData {
            got: gripper2base.len(),
            needed: 3,
        });
    }
    validate(gripper2base)?;
    validate(target2cam)?;
    motions_constrain(gripper2base, target2cam)?;
    let keep = |a: &Rigid| match method {
        HandEyeMethod::Park
        | HandEyeMethod::Horaud
        | HandEyeMethod::Andreff
        | HandEyeMethod::Daniilidis
        | HandEyeMethod::AxisAlignment => true,
        HandEyeMethod::Tsai { pair_range_deg } => {
            let angle = crate::so3::angle_deg(&a.r);
            angle >= pair_range_deg.0 && angle <= pair_range_deg.1
        }
    };
    let r = match method {
        HandEyeMethod::Park => park_rotation(gripper2base, target2cam)?,
        HandEyeMethod::Tsai { .. } => tsai_rotation(gripper2base, target2cam, &keep)?,
        HandEyeMethod::Horaud => horaud_rotation(gripper2base, target2cam)?,
        HandEyeMethod::Andreff => andreff_rotation(gripper2base, target2cam)?,
        HandEyeMethod::AxisAlignment => axis_rotation(gripper2base, target2cam)?,
        HandEyeMethod::Daniilidis => {
            let x = daniilidis(gripper2base, target2cam)?;
            return finite(with_residuals(gripper2base, target2cam, x, &keep));
        }
    };
    solve_translation(gripper2base, target2cam, r, &keep)
}

/// X with the rotation `r` and the translation solved for it by linear least squares
/// over every pair, with residuals.
pub(crate) fn with_translation(
    gripper2base: &[Rigid],
    target2cam: &[Rigid],
    r: Rotation3<f64>,
) -> Result<HandEye, CalibError> {
    solve_translation(gripper2base, target2cam, r, &|_| true)
}

/// X with the rotation `r` and the translation of (R_A − I) t_X = R_X t_B − t_A by
/// linear least squares (normal equations) over the motion pairs whose gripper motion
/// `keep` accepts, with the residuals over those pairs; [`CalibError::Degenerate`] when
/// the normal matrix is singular (the motions' rotation axes all parallel).
fn solve_translation(
    gripper2base: &[Rigid],
    target2cam: &[Rigid],
    r: Rotation3<f64>,
    keep: &dyn Fn(&Rigid) -> bool,
) -> Result<HandEye, CalibError> {
    let mut n = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for (a, b) in pairs(gripper2base, target2cam).filter(|(a, _)| keep(a)) {
        let c = a.r.matrix() - Matrix3::identity();
        n += c.transpose() * c;
        rhs += c.transpose() * (r * b.t - a.t);
    }
    let t = n
        .try_inverse()
        .filter(|_| n.determinant().abs() > 1e-12 * cube(n.norm()).max(1e-300))
        .ok_or(CalibError::Degenerate)?
        * rhs;
    finite(with_residuals(
        gripper2base,
        target2cam,
        Rigid { r, t },
        &|a: &Rigid| keep(a),
    ))
}

/// The result, or [`CalibError::InvalidInput`] when inputs so large that it overflows
/// left any part of it non-finite.
fn finite(h: HandEye) -> Result<HandEye, CalibError> {
    let x = &h.cam2gripper;
    let ok = x.t.iter().chain(x.r.matrix().iter()).all(|v| v.is_finite())
        && h.residual_rot_deg.is_finite()
        && h.residual_t_m.is_finite();
    if ok {
        Ok(h)
    } else {
        Err(CalibError::InvalidInput)
    }
}

/// X with its residuals over the pairs `keep` selects.
fn with_residuals(
    gripper2base: &[Rigid],
    target2cam: &[Rigid],
    x: Rigid,
    keep: &impl Fn(&Rigid) -> bool,
) -> HandEye {
    let (mut sr, mut st, mut count) = (0.0, 0.0, 0usize);
    for (a, b) in pairs(gripper2base, target2cam).filter(|(a, _)| keep(a)) {
        let (ax, xb) = (a.then(&x), x.then(&b));
        sr += square(distance_deg(&ax.r, &xb.r));
        st += (ax.t - xb.t).norm_squared();
        count += 1;
    }
    let k = count.max(1) as f64;
    HandEye {
        cam2gripper: x,
        residual_rot_deg: libm::sqrt(sr / k),
        residual_t_m: libm::sqrt(st / k),
        pairs: count,
    }
}

/// Pairs whose rotation is this close to π (radians) have an axis of undefined sign.
const NEAR_PI: f64 = 1e-4;

/// The rotation vectors of a motion pair, with the sign of a half-turn's axis (which log
/// cannot know) chosen to agree with `reference` (α ≈ R_X β) when one is given.
fn aligned_logs(
    a: &Rigid,
    b: &Rigid,
    reference: Option<&Rotation3<f64>>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (mut alpha, beta) = (log(&a.r), log(&b.r));
    if let Some(r) = reference {
        if alpha.norm() > core::f64::consts::PI - NEAR_PI && alpha.dot(&(r * beta)) < 0.0 {
            alpha = -alpha;
        }
    }
    (alpha, beta)
}

fn is_half_turn(a: &Rigid) -> bool {
    log(&a.r).norm() > core::f64::consts::PI - NEAR_PI
}

/// Solves for R_X twice when half-turns are present: first without them (their axis
/// signs are unknown), then with all pairs, their signs aligned to the first estimate.
fn two_pass(
    g: &[Rigid],
    c: &[Rigid],
    keep: &impl Fn(&Rigid) -> bool,
    solve: impl Fn(
        &mut dyn Iterator<Item = (Vector3<f64>, Vector3<f64>)>,
    ) -> Result<Rotation3<f64>, CalibError>,
) -> Result<Rotation3<f64>, CalibError> {
    let any_half = pairs(g, c)
        .filter(|(a, _)| keep(a))
        .any(|(a, _)| is_half_turn(&a));
    let first = solve(
        &mut pairs(g, c)
            .filter(|(a, _)| keep(a) && !(any_half && is_half_turn(a)))
            .map(|(a, b)| aligned_logs(&a, &b, None)),
    );
    if !any_half {
        return first;
    }
    let reference = first.ok();
    solve(
        &mut pairs(g, c)
            .filter(|(a, _)| keep(a))
            .map(|(a, b)| aligned_logs(&a, &b, reference.as_ref())),
    )
}

/// Park & Martin: α = log R_A = R_X log R_B = R_X β; R_X maximises Σ αᵀ R β (Kabsch).
fn park_rotation(g: &[Rigid], c: &[Rigid]) -> Result<Rotation3<f64>, CalibError> {
    two_pass(g, c, &|_| true, |logs| {
        let mut m = Matrix3::zeros();
        for (alpha, beta) in logs {
            m += beta * alpha.transpose();
        }
        // M = Σ β αᵀ = U S Vᵀ gives R_X = V Uᵀ (det fixed): the projection of Mᵀ.
        crate::so3::project(&m.transpose())
    })
}

/// Unit-axis alignment: R_X maximises Σ n_Aᵀ R n_B over the unit axes (pairs that barely
/// rotate have no axis and are skipped).
fn axis_rotation(g: &[Rigid], c: &[Rigid]) -> Result<Rotation3<f64>, CalibError> {
    two_pass(g, c, &|_| true, |logs| {
        let mut m = Matrix3::zeros();
        for (alpha, beta) in logs {
            let (la, lb) = (alpha.norm(), beta.norm());
            if la > 1e-9 && lb > 1e-9 {
                m += (beta / lb) * (alpha / la).transpose();
            }
        }
        crate::so3::project(&m.transpose())
    })
}

/// Tsai & Lenz: P = 2 sin(θ/2) n for both motions; skew(P_A + P_B) P′ = P_B − P_A;
/// P_X = 2 P′ / √(1 + |P′|²).
fn tsai_rotation(
    g: &[Rigid],
    c: &[Rigid],
    keep: &impl Fn(&Rigid) -> bool,
) -> Result<Rotation3<f64>, CalibError> {
    let modified = |w: Vector3<f64>| {
        let theta = w.norm();
        if theta < 1e-300 {
            Vector3::zeros()
        } else {
            w * (2.0 * libm::sin(0.5 * theta) / theta)
        }
    };
    two_pass(g, c, keep, |logs| {
        let mut n = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        let mut count = 0;
        for (alpha, beta) in logs {
            let (pa, pb) = (modified(alpha), modified(beta));
            let s = (pa + pb).cross_matrix();
            n += s.transpose() * s;
            rhs += s.transpose() * (pb - pa);
            count += 1;
        }
        if count < 2 {
            return Err(CalibError::NotEnoughData {
                got: count,
                needed: 2,
            });
        }
        if !(n.determinant().abs() > 1e-12 * cube(n.norm()).max(1e-300)) {
            return Err(CalibError::Degenerate);
        }
        let p = n.try_inverse().ok_or(CalibError::Degenerate)? * rhs;
        let px = p * (2.0 / libm::sqrt(1.0 + p.norm_squared()));
        if px.norm() < 1e-300 {
            return Ok(Rotation3::identity());
        }
        // |P_X| = 2 sin(θ/2).
        let theta = 2.0 * libm::asin((0.5 * px.norm()).min(1.0));
        Ok(exp(&(px.normalize() * theta)))
    })
}

/// The unit quaternion (w, x, y, z) of rotation vector `w`, w ≥ 0 (θ ≤ π).
fn quaternion(w: &Vector3<f64>) -> nalgebra::Vector4<f64> {
    let theta = w.norm();
    if theta < 1e-300 {
        return nalgebra::Vector4::new(1.0, 0.0, 0.0, 0.0);
    }
    let v = w * (libm::sin(0.5 * theta) / theta);
    nalgebra::Vector4::new(libm::cos(0.5 * theta), v.x, v.y, v.z)
}

/// Horaud & Dornaika: q_A ⊗ q_X = q_X ⊗ q_B is (L(q_A) − R(q_B)) q_X = 0.
fn horaud_rotation(g: &[Rigid], c: &[Rigid]) -> Result<Rotation3<f64>, CalibError> {
    two_pass(g, c, &|_| true, |logs| {
        let mut m = nalgebra::Matrix4::<f64>::zeros();
        for (alpha, beta) in logs {
            let (p, q) = (quaternion(&alpha), quaternion(&beta));
            #[rustfmt::skip]
            let l = nalgebra::Matrix4::new(
                p[0], -p[1], -p[2], -p[3],
                p[1], p[0], -p[3], p[2],
                p[2], p[3], p[0], -p[1],
                p[3], -p[2], p[1], p[0],
            );
            #[rustfmt::skip]
            let r = nalgebra::Matrix4::new(
                q[0], -q[1], -q[2], -q[3],
                q[1], q[0], q[3], -q[2],
                q[2], -q[3], q[0], q[1],
                q[3], q[2], -q[1], q[0],
            );
            let d = l - r;
            m += d.transpose() * d;
        }
        let eig = m.symmetric_eigen();
        let mut order = [0usize, 1, 2, 3];
        order.sort_unstable_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let (lo, next) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
        if !(next - lo > 1e-12 * eig.eigenvalues[order[3]].abs().max(1e-300)) {
            return Err(CalibError::Degenerate);
        }
        let v = eig.eigenvectors.column(order[0]);
        let q = nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]);
        Ok(UnitQuaternion::from_quaternion(q).to_rotation_matrix())
    })
}

/// Andreff: R_A R_X R_Bᵀ = R_X, so (I − R_B ⊗ R_A) vec(R_X) = 0 (column-major vec).
fn andreff_rotation(g: &[Rigid], c: &[Rigid]) -> Result<Rotation3<f64>, CalibError> {
    let mut n = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in pairs(g, c) {
        let (ra, rb) = (a.r.matrix(), b.r.matrix());
        let mut k = nalgebra::SMatrix::<f64, 9, 9>::identity();
        for j in 0..3 {
            for l in 0..3 {
                for i in 0..3 {
                    for kk in 0..3 {
                        k[(3 * j + i, 3 * l + kk)] -= rb[(j, l)] * ra[(i, kk)];
                    }
                }
            }
        }
        n += k.transpose() * k;
    }
    let eig = n.symmetric_eigen();
    let mut order: [usize; 9] = core::array::from_fn(|i| i);
    order.sort_unstable_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (lo, next) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    if !(next - lo > 1e-12 * eig.eigenvalues[order[8]].abs().max(1e-300)) {
        return Err(CalibError::Degenerate);
    }
    let v = eig.eigenvectors.column(order[0]);
    let mut m = Matrix3::from_fn(|i, j| v[3 * j + i]);
    // The null vector has an arbitrary scale and sign: det R_X = +1.
    if m.determinant() < 0.0 {
        m = -m;
    }
    crate::so3::project(&m)
}

/// Quaternion product (w, x, y, z).
fn qmul(p: &nalgebra::Vector4<f64>, q: &nalgebra::Vector4<f64>) -> nalgebra::Vector4<f64> {
    let (pv, qv) = (
        Vector3::new(p[1], p[2], p[3]),
        Vector3::new(q[1], q[2], q[3]),
    );
    let w = p[0] * q[0] - pv.dot(&qv);
    let v = qv * p[0] + pv * q[0] + pv.cross(&qv);
    nalgebra::Vector4::new(w, v.x, v.y, v.z)
}

/// Daniilidis: with ǎ = a + ε a′ (a′ = ½ t_A a) and likewise b̌, ǎ q̌ = q̌ b̌ gives per pair
/// six linear equations in (q, q′); the solution is the combination of the two smallest
/// right singular vectors with |q| = 1 and q·q′ = 0.
fn daniilidis(g: &[Rigid], c: &[Rigid]) -> Result<Rigid, CalibError> {
    // Half-turns have an axis of unknown sign: align them to Park's rotation.
    let reference = park_rotation(g, c).ok();
    let mut m = nalgebra::SMatrix::<f64, 8, 8>::zeros();
    for (a, b) in pairs(g, c) {
        let (alpha, beta) = aligned_logs(&a, &b, reference.as_ref());
        let (qa, qb) = (quaternion(&alpha), quaternion(&beta));
        let pure = |t: &Vector3<f64>| nalgebra::Vector4::new(0.0, t.x, t.y, t.z);
        let (da, db) = (qmul(&pure(&a.t), &qa) * 0.5, qmul(&pure(&b.t), &qb) * 0.5);
        let v = |q: &nalgebra::Vector4<f64>| Vector3::new(q[1], q[2], q[3]);
        let mut s = nalgebra::SMatrix::<f64, 6, 8>::zeros();
        let (d0, x0) = (v(&qa) - v(&qb), (v(&qa) + v(&qb)).cross_matrix());
        let (d1, x1) = (v(&da) - v(&db), (v(&da) + v(&db)).cross_matrix());
        s.fixed_view_mut::<3, 1>(0, 0).copy_from(&d0);
        s.fixed_view_mut::<3, 3>(0, 1).copy_from(&x0);
        s.fixed_view_mut::<3, 1>(3, 0).copy_from(&d1);
        s.fixed_view_mut::<3, 3>(3, 1).copy_from(&x1);
        s.fixed_view_mut::<3, 1>(3, 4).copy_from(&d0);
        s.fixed_view_mut::<3, 3>(3, 5).copy_from(&x0);
        m += s.transpose() * s;
    }
    let eig = m.symmetric_eigen();
    let mut order: [usize; 8] = core::array::from_fn(|i| i);
    order.sort_unstable_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let top = eig.eigenvalues[order[7]].abs().max(1e-300);
    if !(eig.eigenvalues[order[2]] - eig.eigenvalues[order[1]] > 1e-12 * top) {
        return Err(CalibError::Degenerate);
    }
    let split = |k: usize| {
        let col = eig.eigenvectors.column(order[k]);
        (
            nalgebra::Vector4::new(col[0], col[1], col[2], col[3]),
            nalgebra::Vector4::new(col[4], col[5], col[6], col[7]),
        )
    };
    let ((u1, v1), (u2, v2)) = (split(0), split(1));
    // q·q′ = 0 is the homogeneous quadratic A λ1² + B λ1 λ2 + C λ2² = 0; solve it for
    // the ratio whose leading coefficient is the larger (a root may be at infinity).
    let (ca, cb, cc) = (u1.dot(&v1), u1.dot(&v2) + u2.dot(&v1), u2.dot(&v2));
    let roots = |lead: f64, mid: f64, last: f64| -> [f64; 2] {
        let disc = libm::sqrt((mid * mid - 4.0 * lead * last).max(0.0));
        [(-mid + disc) / (2.0 * lead), (-mid - disc) / (2.0 * lead)]
    };
    let candidates: [(f64, f64); 2] = if ca.abs() >= cc.abs() && ca.abs() > 1e-300 {
        let r = roots(ca, cb, cc);
        [(r[0], 1.0), (r[1], 1.0)]
    } else if cc.abs() > 1e-300 {
        let r = roots(cc, cb, ca);
        [(1.0, r[0]), (1.0, r[1])]
    } else {
        [(1.0, 0.0), (0.0, 1.0)]
    };
    // Of the two, the one whose q has the larger norm per unit λ; then |q| = 1.
    let norm2 = |(l1, l2): (f64, f64)| (u1 * l1 + u2 * l2).norm_squared() / (l1 * l1 + l2 * l2);
    let (l1, l2) = if norm2(candidates[0]) >= norm2(candidates[1]) {
        candidates[0]
    } else {
        candidates[1]
    };
    let scale = 1.0 / (u1 * l1 + u2 * l2).norm().max(1e-300);
    let (l1, l2) = (l1 * scale, l2 * scale);
    let q = u1 * l1 + u2 * l2;
    let qd = v1 * l1 + v2 * l2;
    let conj = nalgebra::Vector4::new(q[0], -q[1], -q[2], -q[3]);
    let t4 = qmul(&qd, &conj) * 2.0;
    let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
        .to_rotation_matrix();
    let t = Vector3::new(t4[1], t4[2], t4[3]);
    if !(t.iter().all(|v| v.is_finite()) && r.matrix().iter().all(|v| v.is_finite())) {
        return Err(CalibError::InvalidInput);
    }
    Ok(Rigid { r, t })
}
