//! The supervisor's settings and their checks.

use crate::assistance::ErrorSettings;
use crate::error::FsmError;
use crate::validation::ValidationConfig;

/// Settings of the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SupervisorConfig {
    /// The validation criteria.
    pub validation: ValidationConfig,
    /// Time spent in AssistDominant before re-initialisation is attempted, s.
    pub reinit_delay_s: f64,
    /// Time re-initialisation may keep failing before (7) returns to Initialisation, s.
    pub reinit_timeout_s: f64,
    /// Stricter reprojection bound for initialisation and re-initialisation poses, px²
    /// (their points are fresh detections, so a sloppy fit means wrong matches or a
    /// blurred frame; the tracking bound stays the thesis's).
    pub reinit_max_reprojection_mse: f64,
    /// An IMU sample older than this is not used, s.
    pub imu_max_age_s: f64,
    /// A GPS fix older than this is not used, s.
    pub gps_max_age_s: f64,
    /// Height of the camera above the ground of W, m (GPS is used in 2D).
    pub eye_height_m: f64,
    /// The assistance error model (thesis §5.2.2: GP correction of the assistance pose).
    pub errors: ErrorSettings,
    /// Recompute R_GW at every valid vision frame (thesis §4.5.2).
    pub online_rgw: bool,
    /// Largest walking speed, m/s: a tracked vision pose that moved less than this since
    /// the last valid one is kept when only the GPS disagrees (the GPS is then the
    /// outlier: multipath jumps).
    pub max_speed_m_s: f64,
    /// Distance a tracked pose may move beyond walking speed and still count as
    /// continuing the last valid one, m (pose noise, and the time stamps' jitter).
    pub continuity_slack_m: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            validation: ValidationConfig::default(),
            reinit_delay_s: 0.5,
            reinit_timeout_s: 20.0,
            reinit_max_reprojection_mse: 4.0,
            imu_max_age_s: 0.1,
            gps_max_age_s: 2.5,
            eye_height_m: 1.6,
            errors: ErrorSettings::default(),
            online_rgw: true,
            max_speed_m_s: 3.0,
            continuity_slack_m: 0.3,
        }
    }
}

impl SupervisorConfig {
    /// The first setting out of its range, by name.
    pub(crate) fn check(&self) -> Result<(), FsmError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let v = &self.validation;
        let checks = [
            ("reinit_delay_s", positive(self.reinit_delay_s)),
            ("reinit_timeout_s", positive(self.reinit_timeout_s)),
            (
                "reinit_max_reprojection_mse",
                positive(self.reinit_max_reprojection_mse),
            ),
            ("imu_max_age_s", positive(self.imu_max_age_s)),
            ("gps_max_age_s", positive(self.gps_max_age_s)),
            ("eye_height_m", self.eye_height_m.is_finite()),
            ("max_speed_m_s", positive(self.max_speed_m_s)),
            (
                "continuity_slack_m",
                self.continuity_slack_m.is_finite() && self.continuity_slack_m >= 0.0,
            ),
            ("validation.gps_k_sigma", positive(v.gps_k_sigma)),
            ("validation.gps_min_sigma_m", positive(v.gps_min_sigma_m)),
            (
                "validation.gps_default_sigma_m",
                positive(v.gps_default_sigma_m),
            ),
            (
                "validation.max_imu_angle_deg",
                positive(v.max_imu_angle_deg),
            ),
            (
                "validation.max_reprojection_mse",
                v.max_reprojection_mse >= 0.0,
            ),
        ];
        match checks.iter().find(|(_, ok)| !ok) {
            Some(&(field, _)) => Err(FsmError::InvalidConfig { field }),
            None => Ok(()),
        }
    }
}
