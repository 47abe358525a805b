//! IMU ↔ camera rotation (SPEC §4, thesis eq. 4.19–4.25): R_CW = R_CI R_IG R_GW with R_GW a
//! rotation about the vertical Z (both G and W have Z up).
//!
//! The third column gives r3_CW = R_CI r3_IG (eq. 4.24): the vertical seen in the camera
//! is the IMU's vertical turned by R_CI. The thesis solves that by linear least squares
//! and projects onto SO(3); [`imu_camera_gravity`] solves the same equations optimally
//! (Wahba's problem by SVD, Davenport's q-method in matrix form).

use crate::so3::{distance_deg, project, square};
use crate::CalibError;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// One observation: the camera orientation from vision and the MTi orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationPair {
    /// R_CW: maps world to camera (vision).
    pub r_cw: Rotation3<f64>,
    /// R_IG: maps the IMU's global frame G to the IMU frame I (the MTi's output).
    pub r_ig: Rotation3<f64>,
}

/// The IMU/camera calibration and how well it explains the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuCamera {
    /// R_CI: maps the IMU frame to the camera frame.
    pub r_ci: Rotation3<f64>,
    /// R_GW: maps world to the IMU's global frame, a rotation about Z.
    pub r_gw: Rotation3<f64>,
    /// Its angle about Z, degrees (−180, 180].
    pub theta_gw_deg: f64,
    /// Circular standard deviation of the per-pair angles, degrees.
    pub theta_spread_deg: f64,
    /// RMS over the pairs of the angle between R_CW and R_CI R_IG R_GW, degrees.
    pub residual_deg: f64,
}

impl ImuCamera {
    /// A calibration given rather than estimated: R_CI and R_GW's angle about Z
    /// (degrees, kept as given), with no spread and no residual.
    pub fn given(r_ci: Rotation3<f64>, theta_gw_deg: f64) -> ImuCamera {
        ImuCamera {
            r_ci,
            r_gw: rot_z(theta_gw_deg.to_radians()),
            theta_gw_deg,
            theta_spread_deg: 0.0,
            residual_deg: 0.0,
        }
    }

    /// The IMU and world frames taken as the camera's: R_CI and R_GW the identity.
    pub fn identity() -> ImuCamera {
        ImuCamera::given(Rotation3::identity(), 0.0)
    }
}

fn check(pairs: &[OrientationPair]) -> Result<(), CalibError> {
    if pairs.len() < 3 {
        return Err(CalibError::NotEnoughData {
            got: pairs.len(),
            needed: 3,
        });
    }
    for p in pairs {
        crate::so3::checked(p.r_cw.matrix())?;
        crate::so3::checked(p.r_ig.matrix())?;
    }
    Ok(())
}

/// The thesis's method: X = (Σ r3_CW r3_IGᵀ)(Σ r3_IG r3_IGᵀ)⁻¹ by linear least squares,
/// projected onto SO(3), then R_GW averaged on the circle.
///
/// # Errors
/// [`CalibError::NotEnoughData`] below 3 pairs, [`CalibError::InvalidInput`],
/// [`CalibError::Degenerate`] when the IMU's vertical directions are coplanar (the device
/// was not tilted in enough different ways: the linear system needs three independent
/// directions).
pub fn imu_camera_thesis(pairs: &[OrientationPair]) -> Result<ImuCamera, CalibError> {
    check(pairs)?;
    let (mut cross, mut gram) = (Matrix3::zeros(), Matrix3::zeros());
    for p in pairs {
        let (c, i) = (third(&p.r_cw), third(&p.r_ig));
        cross += c * i.transpose();
        gram += i * i.transpose();
    }
    let eig = gram.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if !(lo > 1e-9 * hi.max(1e-300)) {
        return Err(CalibError::Degenerate);
    }
    let inv = gram.try_inverse().ok_or(CalibError::Degenerate)?;
    let r_ci = project(&(cross * inv))?;
    finish(pairs, r_ci)
}

/// Gravity-vector alignment: R_CI = argmin Σ ‖r3_CW − R r3_IG‖² over rotations (Wahba's
/// problem, solved by SVD); needs only two non-parallel vertical directions.
///
/// # Errors
/// As [`imu_camera_thesis`], [`CalibError::Degenerate`] when every vertical is parallel.
pub fn imu_camera_gravity(pairs: &[OrientationPair]) -> Result<ImuCamera, CalibError> {
    check(pairs)?;
    let mut b = Matrix3::zeros();
    for p in pairs {
        b += third(&p.r_cw) * third(&p.r_ig).transpose();
    }
    let r_ci = project(&b)?;
    finish(pairs, r_ci)
}

/// The per-pair R_GW angle θ_i from R_GW_i = R_IGᵀ R_CIᵀ R_CW (a rotation about Z up to
/// noise), radians.
pub fn theta_gw(pair: &OrientationPair, r_ci: &Rotation3<f64>) -> f64 {
    let m = (pair.r_ig.inverse() * r_ci.inverse() * pair.r_cw).into_inner();
    // The angle of the best rotation about Z: atan2(m10 − m01, m00 + m11).
    libm::atan2(m[(1, 0)] - m[(0, 1)], m[(0, 0)] + m[(1, 1)])
}

fn third(r: &Rotation3<f64>) -> Vector3<f64> {
    r.matrix().column(2).into_owned()
}

fn rot_z(theta: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), theta)
}

fn finish(pairs: &[OrientationPair], r_ci: Rotation3<f64>) -> Result<ImuCamera, CalibError> {
    let (mut s, mut c) = (0.0, 0.0);
    for p in pairs {
        let t = theta_gw(p, &r_ci);
        s += libm::sin(t);
        c += libm::cos(t);
    }
    let n = pairs.len() as f64;
    let theta = libm::atan2(s, c);
    let resultant = (libm::sqrt(s * s + c * c) / n).clamp(1e-300, 1.0);
    let spread = libm::sqrt(-2.0 * libm::log(resultant));
    let r_gw = rot_z(theta);
    let mut sq = 0.0;
    for p in pairs {
        sq += square(distance_deg(&p.r_cw, &(r_ci * p.r_ig * r_gw)));
    }
    if !(sq.is_finite() && theta.is_finite() && spread.is_finite()) {
        return Err(CalibError::InvalidInput);
    }
    Ok(ImuCamera {
        r_ci,
        r_gw,
        theta_gw_deg: theta.to_degrees(),
        theta_spread_deg: spread.to_degrees(),
        residual_deg: libm::sqrt(sq / n),
    })
}

/// The thesis's online correction (§4.5.2): R_GW re-estimated at every valid vision
/// frame and used for the next frame (7.79° → 0.97° mean error there). The running
/// circular mean and spread of the per-frame angles are kept for reporting and for
/// validation thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineRgw {
    r_ci: Rotation3<f64>,
    theta: f64,
    sin_sum: f64,
    cos_sum: f64,
    count: u64,
}

impl OnlineRgw {
    /// Starts from a calibration.
    pub fn new(calibration: &ImuCamera) -> Self {
        OnlineRgw {
            r_ci: calibration.r_ci,
            theta: calibration.theta_gw_deg.to_radians(),
            sin_sum: 0.0,
            cos_sum: 0.0,
            count: 0,
        }
    }

    /// The current R_GW.
    pub fn r_gw(&self) -> Rotation3<f64> {
        rot_z(self.theta)
    }

    /// The camera orientation predicted from an IMU sample: R_CI R_IG R_GW.
    pub fn predict(&self, r_ig: &Rotation3<f64>) -> Rotation3<f64> {
        self.r_ci * r_ig * self.r_gw()
    }

    /// A valid vision frame: R_GW becomes this frame's estimate.
    ///
    /// # Errors
    /// [`CalibError::InvalidInput`] for a matrix that is not a rotation (the state is kept).
    pub fn update(&mut self, pair: &OrientationPair) -> Result<f64, CalibError> {
        crate::so3::checked(pair.r_cw.matrix())?;
        crate::so3::checked(pair.r_ig.matrix())?;
        let t = theta_gw(pair, &self.r_ci);
        self.theta = t;
        self.sin_sum += libm::sin(t);
        self.cos_sum += libm::cos(t);
        self.count += 1;
        Ok(t.to_degrees())
    }

    /// Circular standard deviation of the angles seen so far, degrees (0 before two).
    pub fn spread_deg(&self) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let r = (libm::sqrt(self.sin_sum * self.sin_sum + self.cos_sum * self.cos_sum)
            / self.count as f64)
            .clamp(1e-300, 1.0);
        libm::sqrt(-2.0 * libm::log(r)).to_degrees()
    }
}
