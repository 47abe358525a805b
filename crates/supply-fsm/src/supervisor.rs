//! The supervisor: events in (vision results, IMU samples, GPS fixes, user requests), the
//! pose to display out, with its source, the state and the transition taken.

use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use relais_camera_model::Pose;
use relais_gp_predict::correct_pose;
use relais_handeye::{ImuCamera, OnlineRgw, OrientationPair};

use crate::state::{State, Transition};
use crate::validation::{
    validate, GpsSigmaSource, Reference, Rejection, ValidationConfig, VisionResult,
};

use crate::assistance::{ErrorPrediction, ErrorPredictor, ErrorSettings, GP_INPUTS};

/// Settings of the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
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
        }
    }
}

/// A GPS fix mapped into W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Time of the fix (already corrected for latency by the caller), s.
    pub t: f64,
    /// Position, W x, y, m.
    pub xy: Vector2<f64>,
    /// The receiver's horizontal covariance in W, m² (GST or HDOP), if any.
    pub covariance: Option<Matrix2<f64>>,
}

/// Where the output pose comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A validated vision pose.
    Vision,
    /// The corrected assistance pose (GPS + IMU).
    Assistance,
    /// The last output pose, held (no assistance available).
    Hold,
    /// Nothing yet (before the first pose).
    None,
}

impl Source {
    /// Name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            Source::Vision => "vision",
            Source::Assistance => "assistance",
            Source::Hold => "hold",
            Source::None => "none",
        }
    }
}

/// A transition taken, with its reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionRecord {
    /// Time, s.
    pub t: f64,
    /// From.
    pub from: State,
    /// To.
    pub to: State,
    /// Which.
    pub transition: Transition,
    /// The rejection behind a (2), or the last one behind a (7).
    pub rejection: Option<Rejection>,
}

/// The result of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Time, s.
    pub t: f64,
    /// State after the frame.
    pub state: State,
    /// The pose to display (R_CW, t_CW).
    pub pose: Option<Pose>,
    /// Its source.
    pub source: Source,
    /// The assistance pose of this frame (for logs and plots), if available.
    pub assistance: Option<Pose>,
    /// The transition taken during the frame.
    pub transition: Option<TransitionRecord>,
    /// Why the frame's vision result was rejected, if it was.
    pub rejection: Option<Rejection>,
    /// The vision pose was kept although the GPS disagreed (GPS outlier).
    pub gps_outlier: bool,
}

/// The supervisor (no allocation).
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: SupervisorConfig,
    state: State,
    since: f64,
    rgw: OnlineRgw,
    /// Whether R_CI and R_GW are known: until then the IMU is neither a check nor a
    /// source of assistance.
    imu_calibrated: bool,
    imu: Option<(f64, Rotation3<f64>)>,
    /// The inertial prediction of the next frame's pose ([`Supervisor::set_motion_prediction`]).
    motion: Option<crate::validation::MotionPrediction>,
    gps: Option<GpsFix>,
    errors: ErrorPredictor,
    last_trained_fix: f64,
    learned_var: Vector2<f64>,
    learned_n: u32,
    last_vision: Option<(f64, Pose)>,
    last_output: Option<Pose>,
    last_rejection: Option<Rejection>,
}

/// Why a supervisor could not be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FsmError {
    /// A setting is not finite or out of range.
    InvalidConfig,
}

impl core::fmt::Display for FsmError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "invalid supervisor configuration")
    }
}

impl core::error::Error for FsmError {}

fn euler(r: &Rotation3<f64>) -> [f64; 3] {
    let (a, b, c) = r.euler_angles();
    [a, b, c]
}

impl Supervisor {
    /// A supervisor in Initialisation, with the IMU ↔ camera calibration.
    ///
    /// # Errors
    /// [`FsmError::InvalidConfig`].
    pub fn new(config: SupervisorConfig, calibration: &ImuCamera) -> Result<Self, FsmError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let v = &config.validation;
        if !(positive(config.reinit_delay_s)
            && positive(config.reinit_timeout_s)
            && positive(config.reinit_max_reprojection_mse)
            && positive(config.imu_max_age_s)
            && positive(config.gps_max_age_s)
            && config.eye_height_m.is_finite()
            && positive(config.max_speed_m_s)
            && positive(v.gps_k_sigma)
            && positive(v.gps_min_sigma_m)
            && positive(v.gps_default_sigma_m)
            && positive(v.max_imu_angle_deg)
            && v.max_reprojection_mse >= 0.0)
        {
            return Err(FsmError::InvalidConfig);
        }
        let errors = ErrorPredictor::new(config.errors).ok_or(FsmError::InvalidConfig)?;
        Ok(Supervisor {
            config,
            state: State::Initialisation,
            since: f64::NEG_INFINITY,
            rgw: OnlineRgw::new(calibration),
            imu_calibrated: true,
            imu: None,
            motion: None,
            gps: None,
            errors,
            last_trained_fix: f64::NEG_INFINITY,
            learned_var: Vector2::zeros(),
            learned_n: 0,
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
        self.rgw.r_gw()
    }

    /// A new IMU ↔ camera calibration (found while running), or `None`: not known yet,
    /// so the IMU checks no vision pose and gives no assistance pose until one is set.
    pub fn set_imu_camera(&mut self, calibration: Option<&ImuCamera>) {
        match calibration {
            Some(c) => {
                self.rgw = OnlineRgw::new(c);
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
        self.errors.predict(&Self::gp_input(&gps, &r_ig))
    }

    /// The learned assistance error model (kernels in use, fits made).
    pub fn error_model(&self) -> &ErrorPredictor {
        &self.errors
    }

    /// The corrected assistance pose at `t` (GPS + IMU + GP), if both sensors are recent.
    pub fn assistance_pose(&self, t: f64) -> Option<Pose> {
        self.assistance(t).map(|(_, corrected)| corrected)
    }

    /// R_CW predicted from an IMU orientation: R_CI R_IG R_GW (with the online R_GW).
    pub fn predict_r_cw(&self, r_ig: &Rotation3<f64>) -> Rotation3<f64> {
        self.rgw.predict(r_ig)
    }

    /// The last valid vision pose and its time.
    pub fn last_vision(&self) -> Option<(f64, Pose)> {
        self.last_vision
    }

    /// The inertial prediction the next frame's vision pose is checked against (a
    /// criterion besides the thesis's; `None`: not checked). Set it before each
    /// [`Supervisor::frame`]: it holds until replaced.
    pub fn set_motion_prediction(&mut self, motion: Option<crate::validation::MotionPrediction>) {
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
                < 1e-6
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
            .filter(|g| t - g.t <= self.config.gps_max_age_s && g.t <= t + 1e-9)
    }

    fn gp_input(gps: &GpsFix, r_ig: &Rotation3<f64>) -> [f64; GP_INPUTS] {
        let e = euler(r_ig);
        [gps.xy.x, gps.xy.y, e[0], e[1], e[2]]
    }

    /// The uncorrected and corrected assistance poses at `t`.
    fn assistance(&self, t: f64) -> Option<(Pose, Pose)> {
        let r_ig = self.imu_at(t)?;
        let gps = self.gps_at(t)?;
        let r_raw = self.rgw.predict(&r_ig);
        let p = Vector3::new(gps.xy.x, gps.xy.y, self.config.eye_height_m);
        let raw = Pose::new(r_raw, -(r_raw * p));
        let Some(e) = self.errors.predict(&Self::gp_input(&gps, &r_ig)) else {
            return Some((raw, raw));
        };
        let c = correct_pose(p, r_raw, e.position, e.rotation, [0.0; 3], [0.0; 3]);
        Some((raw, Pose::new(c.r_cw, c.t_cw)))
    }

    /// The GPS check's centre and confidence ellipse: the learned part is the error
    /// model's prediction (the fix corrected by its mean, its predictive variance) when
    /// there is one, else the spread of vision against the GPS.
    fn gps_reference(&self, t: f64, gps: &GpsFix) -> (Vector2<f64>, Matrix2<f64>) {
        let v = &self.config.validation;
        let predicted = self
            .assistance_error(t)
            .filter(|_| v.gps_sigma_source != GpsSigmaSource::Receiver);
        match predicted {
            Some(e) => {
                let var = Vector2::new(e.position_std[0], e.position_std[1]).map(|s| s * s);
                let centre = gps.xy + Vector2::new(e.position[0], e.position[1]);
                (centre, self.ellipse(gps, Some(var)))
            }
            None => (gps.xy, self.ellipse(gps, None)),
        }
    }

    fn ellipse(&self, gps: &GpsFix, predicted_var: Option<Vector2<f64>>) -> Matrix2<f64> {
        let v = &self.config.validation;
        let min = v.gps_min_sigma_m * v.gps_min_sigma_m;
        let learned = predicted_var.or((self.learned_n >= 3).then_some(self.learned_var));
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

    fn reference(&self, t: f64, with_gps: bool) -> Reference {
        Reference {
            gps: if with_gps {
                self.gps_at(t).map(|g| self.gps_reference(t, &g))
            } else {
                None
            },
            imu_r_cw: self.imu_at(t).map(|r| self.rgw.predict(&r)),
            motion: self.motion,
        }
    }

    /// Learning while vision is valid: R_GW, the GP window, the vision-vs-GPS spread
    /// (the last two not from a fix found to be an outlier).
    fn learn(&mut self, t: f64, pose: &Pose, gps_usable: bool) {
        self.last_vision = Some((t, *pose));
        let Some(r_ig) = self.imu_at(t) else {
            return;
        };
        if self.config.online_rgw {
            let _ = self.rgw.update(&OrientationPair {
                r_cw: pose.r_cw,
                r_ig,
            });
        }
        let Some(gps) = self.gps_at(t).filter(|_| gps_usable) else {
            return;
        };
        let c = pose.camera_centre();
        let d = c.xy() - gps.xy;
        // Exponentially weighted spread (≈ the last 20 fixes).
        if gps.t > self.last_trained_fix {
            let a = if self.learned_n == 0 { 1.0 } else { 0.05 };
            self.learned_var = self.learned_var * (1.0 - a) + d.component_mul(&d) * a;
            self.learned_n = self.learned_n.saturating_add(1);
            let r_raw = self.rgw.predict(&r_ig);
            let delta = pose.r_cw * r_raw.inverse();
            let e = euler(&delta);
            let position = [d.x, d.y, c.z - self.config.eye_height_m];
            self.errors.push(Self::gp_input(&gps, &r_ig), position, e);
            self.last_trained_fix = gps.t;
        }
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
    /// tracking bound [`ValidationConfig::max_reprojection_mse`] still caps it.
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
                    <= self.config.max_speed_m_s * dt + 0.3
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
