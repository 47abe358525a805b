//! What the supervisor learns while vision is valid, and the assistance pose it builds
//! from it: R_GW refined online (thesis §4.5.2), the assistance error model (§5.2.2) and
//! the spread of vision against the GPS, which sizes the GPS check's ellipse.

use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use relais_camera_model::Pose;
use relais_gp_predict::correct_pose;
use relais_handeye::{ImuCamera, OnlineRgw, OrientationPair};

use crate::assistance::{ErrorPrediction, ErrorPredictor, ErrorSettings, GP_INPUTS};
use crate::output::GpsFix;
use crate::validation::{GpsSigmaSource, ValidationConfig};

/// Weight of a new fix in the exponentially weighted vision-vs-GPS spread: about the
/// last 1 / 0.05 = 20 fixes count.
const SPREAD_WEIGHT: f64 = 0.05;
/// Fixes the learned spread needs before it sizes the GPS ellipse.
const SPREAD_MIN_FIXES: u32 = 3;

/// The learned parts of the assistance.
#[derive(Debug, Clone)]
pub(crate) struct Learning {
    rgw: OnlineRgw,
    errors: ErrorPredictor,
    /// Time of the last GPS fix learned from (each fix teaches once).
    last_trained_fix: f64,
    /// Exponentially weighted mean of the squared vision − GPS offsets, m², per axis.
    learned_var: Vector2<f64>,
    learned_n: u32,
}

/// Roll, pitch, yaw of a rotation (nalgebra's convention), rad.
fn euler(r: &Rotation3<f64>) -> [f64; 3] {
    let (a, b, c) = r.euler_angles();
    [a, b, c]
}

/// The error model's input at a fix and an IMU orientation.
fn gp_input(gps: &GpsFix, r_ig: &Rotation3<f64>) -> [f64; GP_INPUTS] {
    let e = euler(r_ig);
    [gps.xy.x, gps.xy.y, e[0], e[1], e[2]]
}

impl Learning {
    /// Nothing learned yet; `None` when the error settings are invalid.
    pub(crate) fn new(calibration: &ImuCamera, errors: ErrorSettings) -> Option<Self> {
        Some(Learning {
            rgw: OnlineRgw::new(calibration),
            errors: ErrorPredictor::new(errors)?,
            last_trained_fix: f64::NEG_INFINITY,
            learned_var: Vector2::zeros(),
            learned_n: 0,
        })
    }

    /// Starts R_GW again from a new IMU ↔ camera calibration.
    pub(crate) fn recalibrate(&mut self, calibration: &ImuCamera) {
        self.rgw = OnlineRgw::new(calibration);
    }

    pub(crate) fn r_gw(&self) -> Rotation3<f64> {
        self.rgw.r_gw()
    }

    /// R_CW predicted from an IMU orientation: R_CI R_IG R_GW.
    pub(crate) fn predict_r_cw(&self, r_ig: &Rotation3<f64>) -> Rotation3<f64> {
        self.rgw.predict(r_ig)
    }

    pub(crate) fn error_model(&self) -> &ErrorPredictor {
        &self.errors
    }

    /// The predicted assistance error at a fix and an IMU orientation, if the model has
    /// learned.
    pub(crate) fn error_at(&self, gps: &GpsFix, r_ig: &Rotation3<f64>) -> Option<ErrorPrediction> {
        self.errors.predict(&gp_input(gps, r_ig))
    }

    /// The uncorrected and corrected assistance poses from a fix and an IMU orientation,
    /// the camera `eye_height_m` above the ground of W.
    pub(crate) fn assistance(
        &self,
        gps: &GpsFix,
        r_ig: &Rotation3<f64>,
        eye_height_m: f64,
    ) -> (Pose, Pose) {
        let r_raw = self.rgw.predict(r_ig);
        let p = Vector3::new(gps.xy.x, gps.xy.y, eye_height_m);
        let raw = Pose::new(r_raw, -(r_raw * p));
        let Some(e) = self.error_at(gps, r_ig) else {
            return (raw, raw);
        };
        let c = correct_pose(p, r_raw, e.position, e.rotation, [0.0; 3], [0.0; 3]);
        (raw, Pose::new(c.r_cw, c.t_cw))
    }

    /// The GPS check's centre and confidence ellipse: the learned part is the error
    /// model's prediction `predicted` (the fix corrected by its mean, its predictive
    /// variance) when there is one and the settings allow it, else the spread of vision
    /// against the GPS.
    pub(crate) fn gps_reference(
        &self,
        v: &ValidationConfig,
        gps: &GpsFix,
        predicted: Option<ErrorPrediction>,
    ) -> (Vector2<f64>, Matrix2<f64>) {
        let predicted = predicted.filter(|_| v.gps_sigma_source != GpsSigmaSource::Receiver);
        match predicted {
            Some(e) => {
                let var = Vector2::new(e.position_std[0], e.position_std[1]).map(|s| s * s);
                let centre = gps.xy + Vector2::new(e.position[0], e.position[1]);
                (centre, self.ellipse(v, gps, Some(var)))
            }
            None => (gps.xy, self.ellipse(v, gps, None)),
        }
    }

    /// The ellipse's covariance, m², by [`ValidationConfig::gps_sigma_source`], never
    /// tighter than [`ValidationConfig::gps_min_sigma_m`].
    fn ellipse(
        &self,
        v: &ValidationConfig,
        gps: &GpsFix,
        predicted_var: Option<Vector2<f64>>,
    ) -> Matrix2<f64> {
        let min = v.gps_min_sigma_m * v.gps_min_sigma_m;
        let learned =
            predicted_var.or((self.learned_n >= SPREAD_MIN_FIXES).then_some(self.learned_var));
        let receiver = gps.covariance;
        let cov = match (v.gps_sigma_source, learned, receiver) {
            (GpsSigmaSource::Learned, Some(l), _) | (GpsSigmaSource::Receiver, Some(l), None) => {
                Matrix2::from_diagonal(&l)
            }
            (GpsSigmaSource::Receiver | GpsSigmaSource::Both, None, Some(r)) => r,
            (GpsSigmaSource::Receiver, _, Some(r)) => r,
            (GpsSigmaSource::Both, Some(l), Some(r)) => {
                Matrix2::from_diagonal(&Vector2::new(l.x.max(r[(0, 0)]), l.y.max(r[(1, 1)])))
            }
            (GpsSigmaSource::Both, Some(l), None) => Matrix2::from_diagonal(&l),
            _ => Matrix2::identity() * v.gps_default_sigma_m * v.gps_default_sigma_m,
        };
        cov + Matrix2::identity() * min
    }

    /// Learns from a valid vision pose with the IMU orientation of its frame: R_GW
    /// (when `online_rgw`) and, from a fix not learned from before (`gps`, `None` when
    /// there is none or it was found to be an outlier), the error model's sample and the
    /// vision-vs-GPS spread.
    pub(crate) fn learn(
        &mut self,
        pose: &Pose,
        r_ig: &Rotation3<f64>,
        gps: Option<GpsFix>,
        online_rgw: bool,
        eye_height_m: f64,
    ) {
        if online_rgw {
            let _ = self.rgw.update(&OrientationPair {
                r_cw: pose.r_cw,
                r_ig: *r_ig,
            });
        }
        let Some(gps) = gps else {
            return;
        };
        if gps.t <= self.last_trained_fix {
            return;
        }
        let c = pose.camera_centre();
        let d = c.xy() - gps.xy;
        let a = if self.learned_n == 0 {
            1.0
        } else {
            SPREAD_WEIGHT
        };
        self.learned_var = self.learned_var * (1.0 - a) + d.component_mul(&d) * a;
        self.learned_n = self.learned_n.saturating_add(1);
        let r_raw = self.rgw.predict(r_ig);
        let delta = pose.r_cw * r_raw.inverse();
        let e = euler(&delta);
        let position = [d.x, d.y, c.z - eye_height_m];
        self.errors.push(gp_input(&gps, r_ig), position, e);
        self.last_trained_fix = gps.t;
    }
}
