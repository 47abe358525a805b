//! The per-frame pipeline: align the sensors to the frame, run the vision step the state
//! asks for, let the supervisor decide, keep the buffers for the next frame, and run the
//! Kalman-filter baseline beside it.

use std::time::Instant;

use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use relais_camera_model::Camera;
use relais_handeye::ImuCamera;
use relais_pose_oi::Pose;
use relais_supply_fsm::{
    GpsFix, MotionPrediction, Output, Source, State, Supervisor, SupervisorConfig,
    TransitionRecord, VisionResult,
};

use relais_features::ImageView;

use crate::coast::Coast;
use crate::config::{Calibration, Fallback, ModelPoint, Settings};
use crate::edge_vision::{EdgeVision, VisionMode};
use crate::ekf::{Ekf, EkfConfig};
use crate::locate::{LocateError, Locator, NoPose};
use crate::self_calibration::{Found, SelfCalibration, SelfCalibrationConfig, Unknowns};
use crate::sensors::{ImuTrack, WorldFix};
use crate::vision::Vision;

/// What the vision subsystem follows: the model points, and optionally a [`Locator`] over
/// the same points (index for index) that finds the pose from the image alone.
///
/// With a locator the pipeline localises a frame from scratch when the thesis's steps
/// have nothing to work from: in initialisation without the user's alignment, in
/// re-initialisation without an assistance pose or when the assistance-guided attempt
/// found none, and on the very frame the tracker loses the model (before the supervisor
/// leaves vision). Without one, the pipeline is the thesis's.
#[derive(Debug, Clone)]
pub struct VisionModel {
    /// The model points (W, metres).
    pub points: Vec<ModelPoint>,
    /// Localisation from the image alone.
    pub locator: Option<Locator>,
    /// Whether the locator's points are `points`, index for index (its inliers are then
    /// tracked as they are); otherwise the located pose is only the start from which the
    /// tracker's points are found again ([`Vision::acquire`]), and validated as they are.
    pub shared_points: bool,
}

impl From<Vec<ModelPoint>> for VisionModel {
    fn from(points: Vec<ModelPoint>) -> Self {
        VisionModel {
            points,
            locator: None,
            shared_points: true,
        }
    }
}

/// What the locator did in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Relocation {
    /// A pose from this many inliers.
    Located {
        /// Inliers.
        inliers: usize,
    },
    /// No pose, and why.
    NoPose(NoPose),
}

/// Why a localizer could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LocalizerError {
    /// The supervisor's settings are invalid.
    Config(String),
    /// No model point has a reference descriptor and there is no locator.
    EmptyModel,
    /// The locator's model does not hold the same points as the tracker's.
    LocatorMismatch {
        /// Points of the tracker's model.
        points: usize,
        /// Points of the locator's model.
        locator: usize,
    },
}

impl core::fmt::Display for LocalizerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LocalizerError::Config(e) => write!(f, "configuration: {e}"),
            LocalizerError::EmptyModel => write!(
                f,
                "the model has no point with a reference descriptor and no SURF features to locate with"
            ),
            LocalizerError::LocatorMismatch { points, locator } => write!(
                f,
                "the locator's model has {locator} points, the tracker's {points}: they must be the same points"
            ),
        }
    }
}

impl std::error::Error for LocalizerError {}

/// Time spent per stage of a frame, milliseconds (0 for stages not run).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timings {
    /// Sensor alignment and the Kalman filter.
    pub sensors_ms: f64,
    /// Semi-automatic initialisation.
    pub init_ms: f64,
    /// KLT + RANSAC + OI (the vision state's per-frame cost).
    pub track_ms: f64,
    /// Re-acquisition of lost points and the reference view.
    pub accept_ms: f64,
    /// Automatic re-initialisation attempt.
    pub reinit_ms: f64,
    /// Localisation from the image alone ([`VisionModel::locator`]).
    pub locate_ms: f64,
    /// The supervisor.
    pub fsm_ms: f64,
    /// Whole frame.
    pub total_ms: f64,
}

/// What happened in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// The supervisor's output (pose, source, state, transition, rejection).
    pub output: Output,
    /// The vision pose computed this frame, accepted or not.
    pub vision_pose: Option<Pose>,
    /// Points supporting it.
    pub vision_points: usize,
    /// The baseline filter's pose.
    pub ekf_pose: Option<Pose>,
    /// Whether a re-initialisation was attempted.
    pub reinit_attempted: bool,
    /// What the locator did, when it ran.
    pub relocation: Option<Relocation>,
    /// The user's request for a new initialisation made before this frame
    /// ([`Localizer::user_reinit`]).
    pub user_request: Option<TransitionRecord>,
    /// How sure the output pose is (`None` without a pose, for a held one, and for the
    /// thesis's assistance before its error model has learned).
    pub uncertainty: Option<Uncertainty>,
    /// Stage timings.
    pub timings: Timings,
}

/// How sure an output pose is: first-order, for errors that are independent between the
/// pose's measurements (see [`relais_pose_oi::pose_covariance`] and [`crate::coast`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// Covariance of the camera centre, W, m².
    pub centre_w: nalgebra::Matrix3<f64>,
    /// σ of the orientation about its least certain axis, degrees; `None` when the
    /// orientation is the last vision one held without a measured rotation since.
    pub rotation_sigma_deg: Option<f64>,
}

impl Uncertainty {
    /// The normalised estimation error squared of a camera centre `error` (W, m):
    /// eᵀ Σ⁻¹ e, χ² with 3 degrees of freedom when the covariance is right; `None` for a
    /// singular covariance.
    pub fn nees(&self, error: &Vector3<f64>) -> Option<f64> {
        let inv = self.centre_w.try_inverse()?;
        let v = (error.transpose() * inv * error)[(0, 0)];
        v.is_finite().then_some(v)
    }
}

impl FrameRecord {
    /// The transitions of the frame in order: the user's request, then the supervisor's.
    pub fn transitions(&self) -> impl Iterator<Item = TransitionRecord> {
        self.user_request.into_iter().chain(self.output.transition)
    }
}

/// The localizer.
#[derive(Debug)]
pub struct Localizer {
    vision: Vision,
    locator: Option<Locator>,
    shared_points: bool,
    fsm: Supervisor,
    calibration: Calibration,
    imu: ImuTrack,
    gps: Vec<WorldFix>,
    next_gps: usize,
    ekf: Ekf,
    last_r_ig: Option<Rotation3<f64>>,
    last_pose: Option<Pose>,
    settings: Settings,
    /// The supervisor's smallest point count and largest reprojection MSE, px².
    min_points: usize,
    max_reprojection_mse: f64,
    /// Calibration in the loop, when something was not given.
    self_cal: Option<SelfCalibration>,
    user_request: Option<TransitionRecord>,
    /// The output through gaps ([`Fallback::Coast`]); `None` for the thesis's.
    coast: Option<Coast>,
    /// The accepted vision poses of the last [`MOTION_SPAN_S`]: time, R_CW, σ of the
    /// rotation (degrees).
    recent_vision: std::collections::VecDeque<(f64, Rotation3<f64>, f64)>,
    /// The gyro's bias learned while vision is valid (sensor frame, rad/s), and the
    /// vision pose it is next learned from (time, R_CW).
    gyro_bias: Vector3<f64>,
    bias_anchor: Option<(f64, Rotation3<f64>)>,
    /// The time up to which the IMU's inertial samples were given to the coast.
    inertial_fed: f64,
    /// The covariance of the last vision pose (the coast's anchor).
    anchor_covariance: Option<relais_pose_oi::PoseCovariance>,
    /// Mean square of the gyro bias's observed error after correction, (rad/s)².
    gyro_residual2: f64,
    /// The edge tracker when vision follows the model's edges (alone or with the points).
    edges: Option<EdgeVision>,
    /// The covariance of this frame's edge pose, when it is one.
    edge_covariance: Option<relais_pose_oi::PoseCovariance>,
}

/// Smallest and largest span over which the gyro bias is compared with vision, s.
const BIAS_SPAN_S: (f64, f64) = (1.0, 3.0);
/// Weight of a new comparison in the learned gyro bias.
const BIAS_RATE: f64 = 0.2;
/// The span over which a tracked pose's rotation is compared with the gyro's, s.
const MOTION_SPAN_S: f64 = 1.0;
/// Smallest disagreement with the gyro's rotation over [`MOTION_SPAN_S`] that rejects a
/// tracked pose, degrees (besides 4σ of the two vision rotations): the allowance for the
/// gyro's own error over the span (its bias known to a few tenths of a degree a second:
/// the bias is learned against vision, so a drifting vision cannot set this). A
/// tracker sliding by more than this a second is caught within the second; a gyro bias
/// step below it a second is not mistaken for one.
const MOTION_MIN_DEG: f64 = 0.5;
/// Time-tag uncertainty between a frame and the IMU samples, s: at a rate ω the gyro's
/// rotation may be off by ω times it.
const TIME_TAG_S: f64 = 0.005;
/// Gate of the tracked camera centre against the inertial prediction, σ.
const MOTION_GATE_SIGMA: f64 = 6.0;
/// Smallest σ of that difference, m (the vision pose's own covariance misses its shared
/// errors).
const MOTION_MIN_SIGMA_M: f64 = 0.05;

/// σ of the camera's height without a vision covariance, m.
const DEFAULT_HEIGHT_SIGMA_M: f64 = 0.1;
/// The gyro bias's error assumed before it is compared with vision, rad/s (0.5°/s).
const INITIAL_GYRO_RESIDUAL: f64 = 0.0087;

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

impl Localizer {
    /// A localizer for `camera` and `model`, with the sensor streams already decoded.
    ///
    /// # Errors
    /// [`LocalizerError`].
    pub fn new(
        camera: Camera,
        calibration: Calibration,
        model: impl Into<VisionModel>,
        imu: ImuTrack,
        gps: Vec<WorldFix>,
        settings: Settings,
        mut fsm: SupervisorConfig,
    ) -> Result<Localizer, LocalizerError> {
        let VisionModel {
            points: model,
            locator,
            shared_points,
        } = model.into();
        if let Some(l) = locator.as_ref().filter(|_| shared_points) {
            if l.model().points.len() != model.len() {
                return Err(LocalizerError::LocatorMismatch {
                    points: model.len(),
                    locator: l.model().points.len(),
                });
            }
        } else if model.iter().all(|m| m.descriptor.is_none()) {
            return Err(LocalizerError::EmptyModel);
        }
        fsm.eye_height_m = calibration.eye_height_m;
        let (min_points, max_reprojection_mse) = (
            fsm.validation.min_points,
            fsm.validation.max_reprojection_mse,
        );
        let imu_camera = ImuCamera::given(calibration.r_ci, calibration.r_gw_deg);
        let fsm =
            Supervisor::new(fsm, &imu_camera).map_err(|e| LocalizerError::Config(e.to_string()))?;
        Ok(Localizer {
            vision: Vision::new(camera, model, settings),
            locator,
            shared_points,
            fsm,
            calibration,
            imu,
            gps,
            next_gps: 0,
            ekf: Ekf::new(EkfConfig::default()),
            last_r_ig: None,
            last_pose: None,
            settings,
            min_points,
            max_reprojection_mse,
            self_cal: None,
            user_request: None,
            coast: match settings.fallback {
                Fallback::Coast(c) => Some(Coast::new(c)),
                Fallback::Thesis => None,
            },
            gyro_bias: Vector3::zeros(),
            bias_anchor: None,
            recent_vision: std::collections::VecDeque::with_capacity(64),
            inertial_fed: f64::NEG_INFINITY,
            anchor_covariance: None,
            gyro_residual2: INITIAL_GYRO_RESIDUAL.powi(2),
            edges: None,
            edge_covariance: None,
        })
    }

    /// The localizer following the model's edges while tracking ([`crate::edge_vision`]):
    /// alone or with the points, as `edges`' mode says (a [`VisionMode::Points`] edge
    /// vision is dropped).
    #[must_use]
    pub fn with_edges(mut self, edges: EdgeVision) -> Self {
        self.edges = (edges.mode() != VisionMode::Points).then_some(edges);
        self
    }

    /// What vision estimates the pose from while tracking.
    pub fn vision_mode(&self) -> VisionMode {
        self.edges
            .as_ref()
            .map_or(VisionMode::Points, EdgeVision::mode)
    }

    /// The localizer estimating `unknowns` itself from its first seconds of vision
    /// ([`crate::self_calibration`]): the corresponding values of the calibration it was
    /// built with are ignored. With an unknown registration the GPS fixes it was given
    /// must be in Lambert-93 (the identity registration); they are used once it is found.
    #[must_use]
    pub fn with_self_calibration(
        mut self,
        unknowns: Unknowns,
        config: SelfCalibrationConfig,
    ) -> Self {
        if !unknowns.any() {
            return self;
        }
        if unknowns.r_ci || unknowns.r_gw {
            self.fsm.set_imu_camera(None);
        }
        self.self_cal = Some(SelfCalibration::new(
            unknowns,
            config,
            self.calibration.r_ci,
        ));
        self
    }

    /// What the calibration in the loop found so far (`None` when nothing was estimated).
    pub fn self_calibration(&self) -> Option<Found> {
        self.self_cal.as_ref().map(|c| c.found)
    }

    /// Feeds the fixes available at `t` to the supervisor and the baseline, through the
    /// estimated registration when it is estimated (and not before it is found).
    fn feed_gps(&mut self, t: f64) {
        while let Some(f) = self.gps.get(self.next_gps).filter(|f| f.available <= t) {
            self.next_gps += 1;
            let (xy, covariance, velocity) = match &mut self.self_cal {
                Some(c) if c.estimates_registration() => {
                    c.fix(f.t, f.xy);
                    let Some(reg) = c.registration() else {
                        continue;
                    };
                    let cov = f.covariance.map(|m| {
                        let w =
                            reg.rotate_covariance([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]]);
                        Matrix2::new(w[0][0], w[0][1], w[1][0], w[1][1])
                    });
                    let v = f.velocity.map(|v| Vector2::from(reg.rotate([v.x, v.y])));
                    (Vector2::from(reg.apply(f.xy.x, f.xy.y)), cov, v)
                }
                _ => (f.xy, f.covariance, f.velocity),
            };
            self.fsm.gps(GpsFix {
                t: f.t,
                xy,
                covariance,
            });
            self.ekf.update_gps(f.t, xy, covariance);
            let tracking = self.fsm.state() == State::VisionDominant;
            if let Some(c) = &mut self.coast {
                c.gps(t, f.t, xy, covariance, tracking);
                if let Some(v) = velocity {
                    c.gps_velocity(t, v);
                }
            }
        }
    }

    /// The IMU's inertial samples up to `t` into the coast, once R_CI is known.
    fn feed_inertial(&mut self, t: f64) {
        let from = self.inertial_fed;
        self.inertial_fed = t;
        let Some(c) = &mut self.coast else {
            return;
        };
        let calibrated = self.fsm.imu_calibrated();
        c.set_imu_camera(calibrated.then_some(self.calibration.r_ci));
        if calibrated {
            for s in self.imu.inertial_between(from, t) {
                c.imu(s.t, &(s.omega - self.gyro_bias), &s.force);
            }
        }
    }

    /// Calibration in the loop after a valid vision pose.
    fn calibrate(&mut self, t: f64, pose: &Pose, r_ig: Option<Rotation3<f64>>) {
        let Some(c) = &mut self.self_cal else {
            return;
        };
        if let Some(found) = c.vision(t, pose, r_ig) {
            self.calibration.r_ci = found.r_ci;
            self.calibration.r_gw_deg = found.theta_gw_deg;
            self.fsm.set_imu_camera(Some(&found));
        }
    }

    /// The supervisor's state.
    pub fn state(&self) -> State {
        self.fsm.state()
    }

    /// The current R_GW estimate.
    pub fn r_gw(&self) -> Rotation3<f64> {
        self.fsm.r_gw()
    }

    /// The user asks for a new semi-automatic initialisation at `t` (thesis transitions
    /// (5)/(6)): the supervisor goes to initialisation and the tracked points are
    /// dropped; the next frames should come with the user's alignment.
    pub fn user_reinit(&mut self, t: f64) -> TransitionRecord {
        self.vision.clear();
        self.last_pose = None;
        let rec = self.fsm.user_reinit(t);
        self.user_request = Some(rec);
        rec
    }

    /// Whether the IMU turns faster than the re-initialisation allows (over the 50 ms
    /// before `t`).
    fn turning_fast(&self, t: f64) -> bool {
        let dt = 0.05;
        match (self.imu.at(t, 0.05), self.imu.at(t - dt, 0.05)) {
            (Some(a), Some(b)) => {
                // Through the quaternion: robust for tiny angles (acos of the trace is not).
                let turn = nalgebra::UnitQuaternion::from_rotation_matrix(&(a * b.inverse()));
                turn.angle().to_degrees() / dt > self.settings.reinit_max_rate_deg_s
            }
            _ => false,
        }
    }

    /// Processes the frame `image` at `t`. `alignment` is the user's alignment of the
    /// wireframe (the predefined pose of the semi-automatic init) when the user gave one.
    pub fn process(&mut self, t: f64, image: &[u8], alignment: Option<&Pose>) -> FrameRecord {
        let start = Instant::now();
        let mut timings = Timings::default();
        // Sensors at the frame time.
        let r_ig = self.imu.at(t, 0.05);
        if let Some(r) = r_ig {
            self.fsm.imu(t, r);
        }
        self.feed_inertial(t);
        self.feed_gps(t);
        timings.sensors_ms = ms(start);

        // The frame the vision calls of this step work on, until `end_frame`.
        self.vision.begin_frame(image);
        let step = self.vision_step(t, r_ig, image, alignment, &mut timings);
        let (vision, relocation) = (step.result, step.relocation);
        let mut output = self.supervise(t, vision, relocation, &mut timings);
        let mut uncertainty = self.fallback_pose(t, r_ig, &mut output);
        if let Some(u) = self.after_output(t, r_ig, &output, &mut timings) {
            uncertainty = Some(u);
        }
        self.edge_covariance = None;
        self.vision.end_frame();

        let s = Instant::now();
        let ekf_pose = self.baseline(t, r_ig, vision);
        timings.sensors_ms += ms(s);

        self.last_r_ig = r_ig;
        if output.pose.is_some() {
            self.last_pose = output.pose;
        }
        timings.total_ms = ms(start);
        FrameRecord {
            output,
            vision_pose: vision.and_then(|v| v.pose),
            vision_points: vision.map_or(0, |v| v.points),
            ekf_pose,
            reinit_attempted: step.reinit_attempted,
            relocation,
            user_request: self.user_request.take(),
            uncertainty,
            timings,
        }
    }

    /// The vision step the supervisor's state asks for: initialisation (from the user's
    /// alignment, else the automatic re-initialisation), tracking, or
    /// re-initialisation; each falls back to the locator when it has one.
    fn vision_step(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
        image: &[u8],
        alignment: Option<&Pose>,
        timings: &mut Timings,
    ) -> VisionStep {
        let state = self.fsm.state();
        let mut reinit_attempted = false;
        let mut relocation = None;
        let result = match state {
            State::Initialisation => {
                // The user's alignment when there is one; otherwise (the system came back
                // here after failing to re-initialise, and nobody aligned since) the
                // automatic re-initialisation from the assistance pose keeps trying.
                let initial = match alignment {
                    Some(p) => {
                        let s = Instant::now();
                        let r = self.vision.init(p);
                        timings.init_ms = ms(s);
                        Some(r)
                    }
                    None if self.turning_fast(t) => None,
                    None => {
                        let r = self.guided_reinit(t, r_ig, timings);
                        reinit_attempted |= r.is_some();
                        r
                    }
                };
                match initial {
                    Some(r) if r.pose.is_some() => Some(r),
                    _ => self.relocate(image, timings, &mut relocation).or(initial),
                }
            }
            State::VisionDominant => {
                let s = Instant::now();
                let predicted = self.predicted(r_ig);
                let mut r = self.vision.track(predicted.as_ref());
                r = self.edge_pose(image, predicted.as_ref(), r);
                timings.track_ms = ms(s);
                // A locator over the tracker's own points can add points; one over other points
                // only finds the same ones again, so it is tried when the track is unusable.
                let weak = self.locator.is_some()
                    && self.shared_points
                    && r.points < self.settings.relocate_below_points;
                if self.usable(&r) && !weak {
                    Some(r)
                } else {
                    // The tracker lost the model, or follows too few of its points: found
                    // again in this very frame when a locator can, before the supervisor
                    // leaves vision.
                    match self.relocate(image, timings, &mut relocation) {
                        Some(found) if found.pose.is_some() => Some(found),
                        _ => Some(r),
                    }
                }
            }
            State::Reinitialisation if self.turning_fast(t) => None,
            State::Reinitialisation => {
                let guided = self.guided_reinit(t, r_ig, timings);
                reinit_attempted |= guided.is_some();
                match guided {
                    Some(r) if r.pose.is_some() => Some(r),
                    _ => self.relocate(image, timings, &mut relocation).or(guided),
                }
            }
            State::AssistDominant => None,
        };
        VisionStep {
            result,
            reinit_attempted,
            relocation,
        }
    }

    /// The supervisor's frame, with the inertial prediction it checks the vision pose
    /// against; a located pose brings its locator's reprojection bound.
    fn supervise(
        &mut self,
        t: f64,
        vision: Option<VisionResult>,
        relocation: Option<Relocation>,
        timings: &mut Timings,
    ) -> Output {
        let s = Instant::now();
        let motion = self.motion_prediction(t, vision.as_ref());
        self.fsm.set_motion_prediction(motion);
        let output = match (&self.locator, relocation) {
            (Some(l), Some(Relocation::Located { .. })) if self.shared_points => {
                let rms = l.config().max_rms_px;
                self.fsm.frame_with_bound(t, vision, rms * rms)
            }
            _ => self.fsm.frame(t, vision),
        };
        timings.fsm_ms = ms(s);
        output
    }

    /// The pose shown while vision is not: the coast when it is surer than the
    /// supervisor's assistance pose, or in place of a held pose while the IMU measures
    /// the motion; the output's uncertainty.
    fn fallback_pose(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
        output: &mut Output,
    ) -> Option<Uncertainty> {
        let mut uncertainty = None;
        if output.source == Source::Assistance {
            match self.coast_pose(t, r_ig) {
                Some((p, cov, turned)) => {
                    output.pose = Some(p);
                    uncertainty = Some(self.coast_uncertainty(t, &cov, turned));
                }
                None => uncertainty = self.assistance_uncertainty(t),
            }
        }
        if output.source == Source::Hold {
            // No assistance pose (no GPS fix, or no IMU): the coast still carries the
            // last vision pose while the IMU measures the motion, as long as it is sure
            // enough.
            if let Some((p, cov, true)) = self.coast_pose(t, r_ig) {
                let inertial = self.coast.as_ref().is_some_and(|c| c.inertial(t));
                let sigma = cov[(0, 0)].max(cov[(1, 1)]).sqrt();
                if inertial && sigma <= self.settings.coast_max_sigma_m {
                    output.pose = Some(p);
                    output.source = Source::Assistance;
                    uncertainty = Some(self.coast_uncertainty(t, &cov, true));
                }
            }
        }
        uncertainty
    }

    /// After the supervisor's decision: a vision pose anchors the coast, calibrates and
    /// becomes the tracker's reference (its uncertainty returned); otherwise, out of
    /// tracking, the trackers forget their points.
    fn after_output(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
        output: &Output,
        timings: &mut Timings,
    ) -> Option<Uncertainty> {
        let mut uncertainty = None;
        if output.source != Source::Vision {
            self.bias_anchor = None;
            self.recent_vision.clear();
        }
        if output.source == Source::Vision {
            if let Some(p) = output.pose {
                self.anchor_covariance = self
                    .edge_covariance
                    .take()
                    .or_else(|| self.vision.pose_covariance(&p));
                uncertainty = self.anchor_covariance.map(|c| Uncertainty {
                    centre_w: c.centre_w,
                    rotation_sigma_deg: Some(c.rotation_sigma_deg()),
                });
                self.remember_vision(t, &p);
                self.calibrate(t, &p, r_ig);
                self.learn_gyro_bias(t, &p);
                if let Some(c) = &mut self.coast {
                    let xy = self
                        .anchor_covariance
                        .map(|v| v.centre_w.fixed_view::<2, 2>(0, 0).into_owned());
                    c.vision_measured(t, &p, r_ig, xy);
                }
                let s = Instant::now();
                let sharp = !self.turning_fast(t);
                self.vision.accept(&p, sharp);
                timings.accept_ms = ms(s);
            }
        } else if output.state != State::VisionDominant {
            self.vision.clear();
            if let Some(e) = &mut self.edges {
                e.reset();
            }
        }
        uncertainty
    }

    /// The Kalman baseline's pose: vision positions that pass its checks and gate, GPS,
    /// constant velocity.
    fn baseline(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
        vision: Option<VisionResult>,
    ) -> Option<Pose> {
        self.ekf.predict(t);
        let mut ekf_rotation = r_ig
            .filter(|_| self.fsm.imu_calibrated())
            .map(|r| self.fsm.predict_r_cw(&r));
        // The filter's own measurement check: a pose from at least 10 points fitting to
        // 2 px RMS (it does not see the supervisor's decision).
        let measurable = vision.filter(|v| v.points >= 10 && v.reprojection_mse <= 4.0);
        if let Some(p) = measurable.and_then(|v| v.pose) {
            if self.ekf.update_vision(t, p.camera_centre().xy()) {
                ekf_rotation = Some(p.r_cw);
            }
        }
        match (ekf_rotation, self.ekf.initialised()) {
            (Some(r), true) => {
                let xy = self.ekf.position();
                let c = Vector3::new(xy.x, xy.y, self.calibration.eye_height_m);
                Some(Pose::new(r, -(r * c)))
            }
            _ => None,
        }
    }

    /// The coast pose at `t` and its position σ (m), when the fallback is the coast and
    /// vision has been valid once.
    fn coast_pose(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
    ) -> Option<(Pose, Matrix2<f64>, bool)> {
        let (t0, _, r_ig0) = self.coast.as_ref()?.anchor()?;
        let turn = self.fsm.imu_calibrated().then_some(()).and_then(|()| {
            let d_i = self
                .imu
                .gyro_rotation(t0, t, &self.gyro_bias, 0.05)
                .or_else(|| Some(r_ig? * r_ig0?.inverse()))?;
            let r_ci = self.calibration.r_ci;
            Some(r_ci * d_i * r_ci.inverse())
        });
        let turned = turn.is_some();
        let (pose, cov) = self.coast.as_mut()?.pose(t, turn)?;
        Some((pose, cov, turned))
    }

    /// The inertial prediction a vision pose at `t` is checked against: while tracking,
    /// R_CW from the accepted vision pose about [`MOTION_SPAN_S`] ago turned by the gyro;
    /// in every state, the camera centre from the coast when the accelerometer measured
    /// the motion since the last vision pose (its σ grows with the gap).
    /// `None` before the IMU is calibrated or without a pose.
    fn motion_prediction(&self, t: f64, vision: Option<&VisionResult>) -> Option<MotionPrediction> {
        if !self.fsm.imu_calibrated() {
            return None;
        }
        let pose = vision?.pose?;
        let now = self.vision.pose_covariance(&pose);
        // While tracking only: through a gap the last vision pose may be one a drift had
        // already turned (accepted before it was caught), and would then refuse the right
        // pose when the drift ends.
        let r_cw = self.recent_vision.front().and_then(|&(ta, r_a, sigma_a)| {
            let d_i = self.imu.gyro_rotation(ta, t, &self.gyro_bias, 0.05)?;
            let r_ci = self.calibration.r_ci;
            let predicted = r_ci * d_i * r_ci.inverse() * r_a;
            let sigma_now = now.map_or(0.0, |c| c.rotation_sigma_deg());
            let rate = self
                .imu
                .mean_rate(t - 0.05, t)
                .map_or(0.0, |w| w.norm() * TIME_TAG_S);
            let sigma = sigma_a.hypot(sigma_now);
            Some((predicted, MOTION_MIN_DEG + 4.0 * sigma + rate.to_degrees()))
        });
        // Only a measured motion: the walk's model alone is a prior, not a check (views a
        // second and metres apart are a recording, not a wrong pose).
        let centre = self.coast.as_ref().filter(|c| c.inertial(t)).and_then(|c| {
            let (xy, p) = c.predicted(t)?;
            let v = now.map_or(Matrix2::zeros(), |c| {
                c.centre_w.fixed_view::<2, 2>(0, 0).into_owned()
            });
            let cov = p + v + Matrix2::identity() * MOTION_MIN_SIGMA_M.powi(2);
            Some((xy, cov, MOTION_GATE_SIGMA))
        });
        Some(MotionPrediction { r_cw, centre })
    }

    /// Keeps an accepted vision pose for [`Localizer::motion_prediction`].
    fn remember_vision(&mut self, t: f64, pose: &Pose) {
        let sigma = self
            .anchor_covariance
            .map_or(0.0, |c| c.rotation_sigma_deg());
        self.recent_vision.push_back((t, pose.r_cw, sigma));
        while self.recent_vision.len() > 1
            && self
                .recent_vision
                .get(1)
                .is_some_and(|(ts, _, _)| t - ts >= MOTION_SPAN_S)
        {
            self.recent_vision.pop_front();
        }
    }

    /// The coast pose's uncertainty at `t`: x, y from the filter (`xy`) and z from the last
    /// vision pose's covariance, both as calibrated by the coast's shadows
    /// ([`Coast::reported_covariance`]); the orientation from the last vision pose's, the orientation growing by the
    /// gyro bias's residual since (`turned`: the rotation was measured).
    fn coast_uncertainty(&self, t: f64, xy: &Matrix2<f64>, turned: bool) -> Uncertainty {
        let anchor = self.anchor_covariance;
        let height = anchor.map_or(DEFAULT_HEIGHT_SIGMA_M.powi(2), |c| c.centre_w[(2, 2)]);
        let centre_w = self.coast.as_ref().map_or_else(
            || {
                let mut c = nalgebra::Matrix3::zeros();
                c.fixed_view_mut::<2, 2>(0, 0).copy_from(xy);
                c[(2, 2)] = height;
                c
            },
            |c| c.reported_covariance(t, xy, height),
        );
        let dt = self
            .coast
            .as_ref()
            .and_then(Coast::anchor)
            .map_or(0.0, |(t0, _, _)| (t - t0).max(0.0));
        let r0 = anchor.map_or(0.0, |c| c.rotation_sigma_deg().to_radians().powi(2));
        let rotation_sigma_deg =
            turned.then(|| (r0 + self.gyro_residual2 * dt * dt).sqrt().to_degrees());
        Uncertainty {
            centre_w,
            rotation_sigma_deg,
        }
    }

    /// The gyro's bias from the rotation vision measured since the last comparison (at
    /// least [`BIAS_SPAN_S`] ago, vision valid throughout): for a bias b̂ in use,
    /// b − b̂ ≈ log(ΔR_vision ΔR_gyro(b̂)ᵀ) / Δt.
    fn learn_gyro_bias(&mut self, t: f64, pose: &Pose) {
        if !self.fsm.imu_calibrated() {
            return;
        }
        let Some((ta, r_a)) = self.bias_anchor else {
            self.bias_anchor = Some((t, pose.r_cw));
            return;
        };
        let dt = t - ta;
        if dt < BIAS_SPAN_S.0 {
            return;
        }
        self.bias_anchor = Some((t, pose.r_cw));
        if dt > BIAS_SPAN_S.1 {
            return;
        }
        let r_ci = self.calibration.r_ci;
        let vision = r_ci.inverse() * pose.r_cw * r_a.inverse() * r_ci;
        if let Some(gyro) = self.imu.gyro_rotation(ta, t, &self.gyro_bias, 0.05) {
            let err = (vision * gyro.inverse()).scaled_axis() / dt;
            if err.iter().all(|v| v.is_finite()) {
                self.gyro_bias += err * BIAS_RATE;
                // What is left of the error after the correction, per axis.
                let left = err.norm_squared() * (1.0 - BIAS_RATE).powi(2) / 3.0;
                self.gyro_residual2 = 0.8 * self.gyro_residual2 + 0.2 * left;
            }
        }
    }

    /// The automatic re-initialisation from the coast pose, then (when that finds
    /// nothing) from the thesis's assistance pose (GPS + IMU + GP): either may be the
    /// one off by more than the search zones (a coast that took a jumped fix, a GPS in a
    /// multipath jump). `None` without an assistance pose (no recent GPS or IMU).
    fn guided_reinit(
        &mut self,
        t: f64,
        r_ig: Option<Rotation3<f64>>,
        timings: &mut Timings,
    ) -> Option<VisionResult> {
        let thesis = self.fsm.assistance_pose(t)?;
        let coast = self.coast_pose(t, r_ig).map(|(p, _, _)| p);
        let s = Instant::now();
        let mut r = self.vision.reinit(coast.as_ref().unwrap_or(&thesis));
        if r.pose.is_none() && coast.is_some() && self.assistance_within_zones(t, &thesis) {
            r = self.vision.reinit(&thesis);
        }
        timings.reinit_ms = ms(s);
        Some(r)
    }

    /// Whether a re-initialisation from the thesis's assistance pose is worth trying: the
    /// error model's predicted horizontal spread (1σ), seen from that pose, is within the
    /// re-initialisation's search zones. Beyond them the zones hold the model's
    /// look-alikes more likely than its points; the locator (image alone) is tried
    /// instead. True without a prediction.
    fn assistance_within_zones(&self, t: f64, thesis: &Pose) -> bool {
        let Some(e) = self.fsm.assistance_error(t) else {
            return true;
        };
        let sigma = e.position_std[0].hypot(e.position_std[1]);
        self.vision
            .position_spread_px(thesis, sigma)
            .is_none_or(|px| px <= f64::from(self.settings.reinit_zone_px))
    }

    /// The thesis's assistance pose's uncertainty at `t`: the error model's predictive
    /// spread (position per axis; orientation, its largest Euler-angle σ).
    fn assistance_uncertainty(&self, t: f64) -> Option<Uncertainty> {
        let e = self.fsm.assistance_error(t)?;
        let centre_w =
            nalgebra::Matrix3::from_diagonal(&Vector3::from(e.position_std.map(|s| s * s)));
        let rotation = e.rotation_std.iter().fold(0.0f64, |a, s| a.max(*s));
        Some(Uncertainty {
            centre_w,
            rotation_sigma_deg: Some(rotation.to_degrees()),
        })
    }

    /// The last pose turned by the IMU's rotation since the last frame.
    fn predicted(&self, r_ig: Option<Rotation3<f64>>) -> Option<Pose> {
        let r_ig = r_ig.filter(|_| self.fsm.imu_calibrated());
        match (self.last_pose, self.last_r_ig, r_ig) {
            (Some(p), Some(r0), Some(r1)) => {
                let r_ci = self.calibration.r_ci;
                let turn = r_ci * r1 * r0.inverse() * r_ci.inverse();
                let r = turn * p.r_cw;
                Some(Pose::new(r, -(r * p.camera_centre())))
            }
            _ => self.last_pose,
        }
    }

    /// Whether a tracked result passes the supervisor's point count and reprojection
    /// bounds (its sensor checks aside): below them, a locator is tried.
    /// The edge vision's pose of `image` in place of the points' `points`, from
    /// `predicted`, else the last pose (hybrid: refined with the points' inliers), unless
    /// it disagrees with the points' own pose ([`crate::edge_vision`]). No edge vision: `points`. The edges failing: no pose in the edges mode,
    /// the points' in the hybrid.
    fn edge_pose(
        &mut self,
        image: &[u8],
        predicted: Option<&Pose>,
        points: VisionResult,
    ) -> VisionResult {
        let Some(e) = self.edges.as_mut() else {
            return points;
        };
        let hybrid = e.mode() == VisionMode::Hybrid;
        let Some(prior) = predicted.copied().or(self.last_pose) else {
            return points;
        };
        let matches = self.vision.inlier_matches();
        let found = e.track(image, &prior, points.pose.as_ref(), matches);
        let refused = match (&found, points.pose) {
            (Ok(f), Some(own)) => {
                e.refuses(&f.pose, &own, self.vision.inlier_matches().map(|(p, _)| p))
            }
            _ => false,
        };
        match found.ok().filter(|_| !refused).ok_or(()) {
            Ok(found) => {
                self.edge_covariance = found.covariance();
                VisionResult {
                    pose: Some(found.pose),
                    points: found.inliers,
                    reprojection_mse: found.rms_px * found.rms_px,
                }
            }
            Err(_) if hybrid => points,
            Err(_) => VisionResult {
                pose: None,
                points: 0,
                reprojection_mse: f64::INFINITY,
            },
        }
    }

    fn usable(&self, r: &VisionResult) -> bool {
        r.pose.is_some()
            && r.points >= self.min_points
            && r.reprojection_mse <= self.max_reprojection_mse
    }

    /// The pose of `image` from the image alone, when there is a locator: its inliers
    /// become the tracked points.
    fn relocate(
        &mut self,
        image: &[u8],
        timings: &mut Timings,
        relocation: &mut Option<Relocation>,
    ) -> Option<VisionResult> {
        let locator = self.locator.as_ref()?;
        let (w, h) = self.vision.size();
        let view = ImageView::new(image, w, h, w).ok()?;
        let s = Instant::now();
        let found = locator.locate(&view, None);
        timings.locate_ms += ms(s);
        match found {
            Ok(l) if !self.shared_points => {
                let found = self.vision.acquire(image, &l.pose);
                *relocation = Some(match found.pose {
                    Some(_) => Relocation::Located {
                        inliers: l.inliers.len(),
                    },
                    None => Relocation::NoPose(NoPose::NotConfirmed {
                        confirmed: found.points,
                    }),
                });
                Some(found)
            }
            Ok(l) => {
                *relocation = Some(Relocation::Located {
                    inliers: l.inliers.len(),
                });
                self.vision.seed(&l.inliers);
                Some(VisionResult {
                    pose: Some(l.pose),
                    points: l.inliers.len(),
                    reprojection_mse: l.rms_px * l.rms_px,
                })
            }
            Err(LocateError::NoPose(why)) => {
                *relocation = Some(Relocation::NoPose(why));
                Some(VisionResult {
                    pose: None,
                    points: 0,
                    reprojection_mse: f64::INFINITY,
                })
            }
            Err(_) => None,
        }
    }
}

/// What the frame's vision step did.
struct VisionStep {
    result: Option<VisionResult>,
    reinit_attempted: bool,
    relocation: Option<Relocation>,
}
