//! The validation criteria of a vision pose (SPEC §5.2.1): every one must hold.

use nalgebra::{Matrix2, Rotation3, Vector2};
use relais_camera_model::Pose;

/// Where the σ of the GPS confidence ellipse comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpsSigmaSource {
    /// The spread of the vision-vs-GPS error learned while vision was valid (thesis).
    Learned,
    /// The receiver's covariance (GST, else HDOP) when present, else learned.
    Receiver,
    /// The larger of both per axis.
    Both,
}

/// Thresholds of the criteria; each can be turned off.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ValidationConfig {
    /// Minimum tracked / matched points (thesis 10–20; 4 is the theoretical minimum).
    pub min_points: usize,
    /// Maximum mean squared reprojection error, px² (thesis 100 px², 10 px RMS).
    pub max_reprojection_mse: f64,
    /// Check the GPS confidence ellipse.
    pub check_gps: bool,
    /// Semi-axes of the ellipse in σ (3).
    pub gps_k_sigma: f64,
    /// σ source of the ellipse.
    pub gps_sigma_source: GpsSigmaSource,
    /// Smallest σ used, m (a receiver can be optimistic).
    pub gps_min_sigma_m: f64,
    /// σ used before anything was learned, m.
    pub gps_default_sigma_m: f64,
    /// Check the IMU orientation agreement.
    pub check_imu: bool,
    /// Largest angle between the vision and IMU orientations, degrees (18: trace ≥ 2.9).
    pub max_imu_angle_deg: f64,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        ValidationConfig {
            min_points: 10,
            max_reprojection_mse: 100.0,
            check_gps: true,
            gps_k_sigma: 3.0,
            gps_sigma_source: GpsSigmaSource::Both,
            gps_min_sigma_m: 0.5,
            gps_default_sigma_m: 3.0,
            check_imu: true,
            max_imu_angle_deg: 18.0,
        }
    }
}

/// Why a vision pose was rejected.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Rejection {
    /// The vision subsystem returned no pose.
    NoPose,
    /// The pose is not finite.
    NotFinite,
    /// Too few points.
    TooFewPoints {
        /// Points used.
        got: usize,
        /// Minimum.
        min: usize,
    },
    /// Reprojection error too large.
    Reprojection {
        /// Mean squared error, px².
        mse: f64,
        /// Threshold, px².
        max: f64,
    },
    /// The vision position is outside the GPS confidence ellipse.
    OutsideGpsEllipse {
        /// Mahalanobis distance, σ.
        distance_sigma: f64,
        /// Threshold, σ.
        max_sigma: f64,
    },
    /// The vision orientation disagrees with the IMU.
    ImuDisagreement {
        /// Angle, degrees.
        angle_deg: f64,
        /// Threshold, degrees.
        max_deg: f64,
    },
    /// The vision rotation since a recent vision pose disagrees with the gyro's
    /// ([`MotionPrediction::r_cw`]).
    GyroDisagreement {
        /// Angle, degrees.
        angle_deg: f64,
        /// Threshold, degrees.
        max_deg: f64,
    },
    /// The vision camera centre is outside the gate of the inertial prediction
    /// ([`MotionPrediction::centre`]).
    InertialDisagreement {
        /// Mahalanobis distance, σ.
        distance_sigma: f64,
        /// Threshold, σ.
        max_sigma: f64,
    },
}

impl Rejection {
    /// Name for reports.
    pub const fn name(&self) -> &'static str {
        match self {
            Rejection::NoPose => "no_pose",
            Rejection::NotFinite => "not_finite",
            Rejection::TooFewPoints { .. } => "too_few_points",
            Rejection::Reprojection { .. } => "reprojection",
            Rejection::OutsideGpsEllipse { .. } => "outside_gps_ellipse",
            Rejection::ImuDisagreement { .. } => "imu_disagreement",
            Rejection::GyroDisagreement { .. } => "gyro_disagreement",
            Rejection::InertialDisagreement { .. } => "inertial_disagreement",
        }
    }
}

/// What the vision subsystem produced for a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisionResult {
    /// The pose, if one was computed.
    pub pose: Option<Pose>,
    /// Points supporting it (inliers).
    pub points: usize,
    /// Mean squared reprojection error, px²: for a tracked pose, over every tracked point
    /// (the thesis's eq. 5.1, RANSAC's outliers included); for an (re-)initialisation,
    /// over the inliers of its candidate matches.
    pub reprojection_mse: f64,
}

/// The assistance's view of the frame, for the GPS and IMU criteria.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// GPS position (x, y in W) and the covariance of the ellipse, m², when a fix is recent.
    pub gps: Option<(Vector2<f64>, Matrix2<f64>)>,
    /// R_CW predicted from the IMU, when a sample is recent.
    pub imu_r_cw: Option<Rotation3<f64>>,
    /// The short-horizon inertial prediction, when there is one.
    pub motion: Option<MotionPrediction>,
}

/// A short-horizon prediction of the pose from the inertial sensors since a recent vision
/// pose. It catches what the checks against the absolute GPS and IMU cannot: a vision
/// pose that drifts (a tracker sliding along a façade turns the pose against the gyro)
/// or jumps (a lock on the neighbouring bay moves the camera centre metres in a frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionPrediction {
    /// R_CW predicted by the gyro, and the largest angle, degrees, the vision R_CW may
    /// differ by.
    pub r_cw: Option<(Rotation3<f64>, f64)>,
    /// The camera centre's x, y predicted (W, m), the covariance of its difference with
    /// the vision pose's (m²), and the gate, σ.
    pub centre: Option<(Vector2<f64>, Matrix2<f64>, f64)>,
}

fn finite(p: &Pose) -> bool {
    p.r_cw.matrix().iter().all(|v| v.is_finite()) && p.t_cw.iter().all(|v| v.is_finite())
}

/// Checks a vision result against every enabled criterion; the first failure is returned.
pub fn validate(
    config: &ValidationConfig,
    vision: &VisionResult,
    reference: &Reference,
) -> Result<Pose, Rejection> {
    let Some(pose) = vision.pose else {
        return Err(Rejection::NoPose);
    };
    if !finite(&pose) || !vision.reprojection_mse.is_finite() {
        return Err(Rejection::NotFinite);
    }
    if vision.points < config.min_points {
        return Err(Rejection::TooFewPoints {
            got: vision.points,
            min: config.min_points,
        });
    }
    if !(vision.reprojection_mse <= config.max_reprojection_mse) {
        return Err(Rejection::Reprojection {
            mse: vision.reprojection_mse,
            max: config.max_reprojection_mse,
        });
    }
    if config.check_gps {
        if let Some((gps, cov)) = reference.gps {
            let d = pose.camera_centre().xy() - gps;
            let m = cov
                .try_inverse()
                .map_or(f64::INFINITY, |inv| (d.transpose() * inv * d)[(0, 0)]);
            let distance_sigma = libm::sqrt(m.max(0.0));
            if !(distance_sigma <= config.gps_k_sigma) {
                return Err(Rejection::OutsideGpsEllipse {
                    distance_sigma,
                    max_sigma: config.gps_k_sigma,
                });
            }
        }
    }
    if config.check_imu {
        if let Some(r_imu) = reference.imu_r_cw {
            // ΔR = R_CWᵀ f(R_IG); valid when trace(ΔR) ≥ 1 + 2 cos(max) (eq. 5.2–5.3).
            let delta = pose.r_cw.inverse() * r_imu;
            let cos = ((delta.matrix().trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
            let angle_deg = libm::acos(cos).to_degrees();
            if !(angle_deg <= config.max_imu_angle_deg) {
                return Err(Rejection::ImuDisagreement {
                    angle_deg,
                    max_deg: config.max_imu_angle_deg,
                });
            }
        }
    }
    if let Some(m) = &reference.motion {
        check_motion(m, &pose)?;
    }
    Ok(pose)
}

/// The vision pose against a [`MotionPrediction`].
fn check_motion(m: &MotionPrediction, pose: &Pose) -> Result<(), Rejection> {
    if let Some((r, max_deg)) = m.r_cw {
        let angle_deg = relais_camera_model::rotation_angle(&pose.r_cw, &r).to_degrees();
        if !(angle_deg <= max_deg) {
            return Err(Rejection::GyroDisagreement { angle_deg, max_deg });
        }
    }
    if let Some((xy, cov, max_sigma)) = m.centre {
        let d = pose.camera_centre().xy() - xy;
        let m2 = cov
            .try_inverse()
            .map_or(f64::INFINITY, |inv| (d.transpose() * inv * d)[(0, 0)]);
        let distance_sigma = libm::sqrt(m2.max(0.0));
        if !(distance_sigma <= max_sigma) {
            return Err(Rejection::InertialDisagreement {
                distance_sigma,
                max_sigma,
            });
        }
    }
    Ok(())
}
