//! The supplementation state machine: events in (vision results, IMU samples, GPS fixes,
//! user requests), the pose to display out, with its source, the state and the
//! transition taken.

use nalgebra::Rotation3;
use relais_camera_model::Pose;
use relais_handeye::ImuCamera;

use crate::assistance::{ErrorPrediction, ErrorPredictor};
use crate::config::SupervisorConfig;
use crate::error::FsmError;
use crate::learning::Learning;
use crate::output::{GpsFix, Output, Source, TransitionRecord};
use crate::state::{State, Transition};
use crate::validation::{validate, MotionPrediction, Reference, Rejection, VisionResult};

/// How far from orthonormal an IMU orientation may be (largest element of RᵀR − I) and
/// still be taken as a rotation.
const ROTATION_TOLERANCE: f64 = 1e-6;
/// A fix stamped this far after the frame still counts as received by it, s (rounding
/// of the two clocks' time stamps).
const FIX_TIME_SLACK_S: f64 = 1e-9;

/// The supervisor (no allocation).
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: SupervisorConfig,
    state: State,
    since: f64,
    learning: Learning,
    /// Whether R_CI and R_GW are known: until then the IMU is neither a check nor a
    /// source of assistance.
    imu_calibrated: bool,
    imu: Option<(f64, Rotation3<f64>)>,
    /// The inertial prediction of the next frame's pose ([`Supervisor::set_motion_prediction`]).
    motion: Option<MotionPrediction>,
    gps: Option<GpsFix>,
    last_vision: Option<(f64, Pose)>,
    last_output: Option<Pose>,
    last_rejection: Option<Rejection>,
}

impl Supervisor {
    /// A supervisor in Initialisation, with the IMU ↔ camera calibration.
    ///
    /// # Errors
    /// [`FsmError::InvalidConfig`] naming the first setting out of its range.
    pub fn new(config: SupervisorConfig, calibration: &ImuCamera) -> Result<Self, FsmError> {
        config.check()?;
        let learning = Learning::new(calibration, config.errors)
            .ok_or(FsmError::InvalidConfig { field: "errors" })?;
        Ok(Supervisor {
            config,
            state: State::Initialisation,
            since: f64::NEG_INFINITY,
            learning,
            imu_calibrated: true,
            imu: None,
            motion: None,
            gps: None,
            last_vision: None,
            last_output: None,
            last_rejection: None,
        })
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The current R_GW (refined online).
    pub fn r_gw(&self) -> Rotation3<f64> {
        self.learning.r_gw()
    }

    /// A new IMU ↔ camera calibration (found while running), or `None`: not known yet,
    /// so the IMU checks no vision pose and gives no assistance pose until one is set.
    pub fn set_imu_camera(&mut self, calibration: Option<&ImuCamera>) {
        match calibration {
            Some(c) => {
                self.learning.recalibrate(c);
                self.imu_calibrated = true;
            }
            None => self.imu_calibrated = false,
        }
    }

    /// Whether the IMU ↔ camera calibration is known ([`Supervisor::set_imu_camera`]).
    pub fn imu_calibrated(&self) -> bool {
        self.imu_calibrated
    }

    /// The predicted assistance error at `t` and its spread (the GP at the current GPS
    /// fix and IMU orientation), if both sensors are recent and the model has learned.
    pub fn assistance_error(&self, t: f64) -> Option<ErrorPrediction> {
        let r_ig = self.imu_at(t)?;
        let gps = self.gps_at(t)?;
        self.learning.error_at(&gps, &r_ig)
    }

    /// The learned assistance error model (kernels in use, fits made).
    pub fn error_model(&self) -> &ErrorPredictor {
        self.learning.error_model()
    }

    /// The corrected assistance pose at `t` (GPS + IMU + GP), if both sensors are recent.
    pub fn assistance_pose(&self, t: f64) -> Option<Pose> {
        self.assistance(t).map(|(_, corrected)| corrected)
    }

    /// R_CW predicted from an IMU orientation: R_CI R_IG R_GW (with the online R_GW).
    pub fn predict_r_cw(&self, r_ig: &Rotation3<f64>) -> Rotation3<f64> {
        self.learning.predict_r_cw(r_ig)
    }

    /// The last valid vision pose and its time.
    pub fn last_vision(&self) -> Option<(f64, Pose)> {
        self.last_vision
    }

    /// The inertial prediction the next frame's vision pose is checked against (a
    /// criterion besides the thesis's; `None`: not checked). Set it before each
    /// [`Supervisor::frame`]: it holds until replaced.
    pub fn set_motion_prediction(&mut self, motion: Option<MotionPrediction>) {
        self.motion = motion;
    }

    /// An IMU orientation R_IG at time `t` (interpolated to the frame time by the caller).
    /// Non-finite or non-rotation input is ignored.
    pub fn imu(&mut self, t: f64, r_ig: Rotation3<f64>) {
        let m = r_ig.matrix();
        if t.is_finite()
            && m.iter().all(|v| v.is_finite())
            && (m.transpose() * m - nalgebra::Matrix3::identity())
                .abs()
                .max()
                < ROTATION_TOLERANCE
        {
            self.imu = Some((t, r_ig));
        }
    }

    /// A GPS fix in W. Non-finite input is ignored.
    pub fn gps(&mut self, fix: GpsFix) {
        let cov_ok = fix
            .covariance
            .is_none_or(|c| c.iter().all(|v| v.is_finite()) && c[(0, 0)] > 0.0 && c[(1, 1)] > 0.0);
        if fix.t.is_finite() && fix.xy.iter().all(|v| v.is_finite()) && cov_ok {
            self.gps = Some(fix);
        }
    }

    fn imu_at(&self, t: f64) -> Option<Rotation3<f64>> {
        self.imu
            .filter(|_| self.imu_calibrated)
            .filter(|(ti, _)| (t - ti).abs() <= self.config.imu_max_age_s)
            .map(|(_, r)| r)
    }

    fn gps_at(&self, t: f64) -> Option<GpsFix> {
        self.gps
            .filter(|g| t - g.t <= self.config.gps_max_age_s && g.t <= t + FIX_TIME_SLACK_S)
    }

    /// The uncorrected and corrected assistance poses at `t`.
    fn assistance(&self, t: f64) -> Option<(Pose, Pose)> {
        let r_ig = self.imu_at(t)?;
        let gps = self.gps_at(t)?;
        Some(
            self.learning
                .assistance(&gps, &r_ig, self.config.eye_height_m),
        )
    }

    fn reference(&self, t: f64, with_gps: bool) -> Reference {
        Reference {
            gps: if with_gps {
                self.gps_at(t).map(|g| {
                    let predicted = self.assistance_error(t);
                    self.learning
                        .gps_reference(&self.config.validation, &g, predicted)
                })
            } else {
                None
            },
            imu_r_cw: self.imu_at(t).map(|r| self.learning.predict_r_cw(&r)),
            motion: self.motion,
        }
    }

    /// Learning while vision is valid: R_GW, the error model, the vision-vs-GPS spread
    /// (the last two not from a fix found to be an outlier).
    fn learn(&mut self, t: f64, pose: &Pose, gps_usable: bool) {
        self.last_vision = Some((t, *pose));
        let Some(r_ig) = self.imu_at(t) else {
            return;
        };
        let gps = self.gps_at(t).filter(|_| gps_usable);
        let c = &self.config;
        self.learning
            .learn(pose, &r_ig, gps, c.online_rgw, c.eye_height_m);
    }

    fn go(
        &mut self,
        t: f64,
        to: State,
        transition: Transition,
        rejection: Option<Rejection>,
    ) -> TransitionRecord {
        let rec = TransitionRecord {
            t,
            from: self.state,
            to,
            transition,
            rejection,
        };
        debug_assert!(transition.allowed(self.state, to));
        self.state = to;
        self.since = t;
        rec
    }

    /// The user forces a new semi-automatic initialisation ((5), (6)).
    pub fn user_reinit(&mut self, t: f64) -> TransitionRecord {
        self.go(t, State::Initialisation, Transition::UserRequest, None)
    }

    /// One camera frame at `t`. `vision` is what the vision subsystem computed for the
    /// current state: the initialisation's pose in Initialisation, the tracked pose in
    /// VisionDominant, the re-initialisation's pose in Reinitialisation (`None` when no
    /// attempt was made); it is ignored in AssistDominant.
    pub fn frame(&mut self, t: f64, vision: Option<VisionResult>) -> Output {
        let bound = self.config.reinit_max_reprojection_mse;
        self.frame_with_bound(t, vision, bound)
    }

    /// [`Supervisor::frame`] for a vision result whose detections bring their own
    /// reprojection bound for (re-)initialisation, px², in place of
    /// [`SupervisorConfig::reinit_max_reprojection_mse`] (which is set for sub-pixel
    /// corners): a pose located from scale-invariant blobs, whose centres move with the
    /// viewpoint by a share of their scale, under its locator's own RMS bound. The
    /// tracking bound [`crate::ValidationConfig::max_reprojection_mse`] still caps it.
    pub fn frame_with_bound(
        &mut self,
        t: f64,
        vision: Option<VisionResult>,
        reinit_max_reprojection_mse: f64,
    ) -> Output {
        let assistance = self.assistance(t);
        let al = assistance.map(|(_, corrected)| corrected);
        let mut out = Output {
            t,
            state: self.state,
            pose: None,
            source: Source::None,
            assistance: al,
            transition: None,
            rejection: None,
            gps_outlier: false,
        };
        if !t.is_finite() {
            return self.finish(out);
        }
        match self.state {
            State::VisionDominant => {
                let v = vision.unwrap_or(VisionResult {
                    pose: None,
                    points: 0,
                    reprojection_mse: f64::INFINITY,
                });
                match self.check_tracked(t, &v) {
                    Ok((pose, outlier)) => {
                        self.learn(t, &pose, !outlier);
                        out.pose = Some(pose);
                        out.source = Source::Vision;
                        out.gps_outlier = outlier;
                    }
                    Err(r) => {
                        out.rejection = Some(r);
                        out.transition = Some(self.go(
                            t,
                            State::AssistDominant,
                            Transition::VisionRejected,
                            Some(r),
                        ));
                    }
                }
            }
            State::AssistDominant => {
                if t - self.since >= self.config.reinit_delay_s {
                    out.transition =
                        Some(self.go(t, State::Reinitialisation, Transition::DelayElapsed, None));
                }
            }
            State::Reinitialisation | State::Initialisation => {
                let reference = self.reference(t, true);
                let mut strict = self.config.validation;
                strict.max_reprojection_mse =
                    strict.max_reprojection_mse.min(reinit_max_reprojection_mse);
                let checked = vision.map(|v| validate(&strict, &v, &reference));
                match checked {
                    Some(Ok(pose)) => {
                        let transition = if self.state == State::Initialisation {
                            Transition::InitValidated
                        } else {
                            Transition::ReinitSucceeded
                        };
                        self.learn(t, &pose, true);
                        out.pose = Some(pose);
                        out.source = Source::Vision;
                        out.transition = Some(self.go(t, State::VisionDominant, transition, None));
                    }
                    Some(Err(r)) => {
                        out.rejection = Some(r);
                        self.last_rejection = Some(r);
                    }
                    None => {}
                }
                if self.state == State::Reinitialisation
                    && out.transition.is_none()
                    && t - self.since >= self.config.reinit_timeout_s
                {
                    let r = self.last_rejection;
                    out.transition =
                        Some(self.go(t, State::Initialisation, Transition::ReinitFailed, r));
                }
            }
        }
        self.finish(out)
    }

    /// Validation of a tracked pose, with the GPS-outlier rule.
    fn check_tracked(&self, t: f64, v: &VisionResult) -> Result<(Pose, bool), Rejection> {
        let full = self.reference(t, true);
        match validate(&self.config.validation, v, &full) {
            Ok(p) => Ok((p, false)),
            Err(Rejection::OutsideGpsEllipse { .. }) if self.continuous(t, v) => {
                validate(&self.config.validation, v, &self.reference(t, false)).map(|p| (p, true))
            }
            Err(r) => Err(r),
        }
    }

    /// Whether the tracked pose continues the last valid one at walking speed.
    fn continuous(&self, t: f64, v: &VisionResult) -> bool {
        match (self.last_vision, v.pose) {
            (Some((t0, p0)), Some(p)) => {
                let dt = (t - t0).max(0.0);
                (p.camera_centre() - p0.camera_centre()).norm()
                    <= self.config.max_speed_m_s * dt + self.config.continuity_slack_m
            }
            _ => false,
        }
    }

    fn finish(&mut self, mut out: Output) -> Output {
        out.state = self.state;
        if out.pose.is_none() {
            if let Some(al) = out.assistance.filter(|_| self.last_output.is_some()) {
                out.pose = Some(al);
                out.source = Source::Assistance;
            } else if let Some(p) = self.last_output {
                out.pose = Some(p);
                out.source = Source::Hold;
            }
        }
        if out.pose.is_some() {
            self.last_output = out.pose;
        }
        out
    }
}
