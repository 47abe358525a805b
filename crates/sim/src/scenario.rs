//! A scenario: its description (`scenario.json`), ground truth (`truth.csv`,
//! `gps_truth.csv`), sensor bytes (`imu.mtb`, `gps.nmea`), the model (`model.json`:
//! 3D points with reference SURF descriptors, wireframe) and a few reference frames
//! (`frames/*.png`). Frames are rendered on demand from the scene.

use std::path::Path;

use nalgebra::{Rotation3, UnitQuaternion, Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_features::surf::{describe, Keypoint};
use relais_features::{
    best_corners, harris_response, refine_corner, HarrisConfig, ImageView, IntegralImage,
    RefineConfig,
};
use relais_geodesy::{Geodetic, GridToLocal, LambertProjection};
use relais_pose_oi::Pose;
use serde::{Deserialize, Serialize};

use crate::events::{effects_at, Event, EventKind};
use crate::render::{Effects, Renderer};
use crate::scene::{Building, ModelPoint, Scene, TextureSpec};
use crate::sensors::{
    gps_stream, imu_stream, quat, Extrinsics, GpsConfig, GpsTrace, ImuConfig, SimulatedFix,
    SimulatedImu,
};
use crate::trajectory::{Trajectory, TrajectoryConfig};

/// What went wrong generating or loading a scenario.
#[derive(Debug)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read or written.
    Io(std::path::PathBuf, std::io::Error),
    /// A file is not what it should be.
    Format(String),
    /// Geodesy refused a coordinate.
    Geodesy(relais_geodesy::Error),
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            SimError::Format(e) => write!(f, "{e}"),
            SimError::Geodesy(e) => write!(f, "geodesy: {e}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<relais_geodesy::Error> for SimError {
    fn from(e: relais_geodesy::Error) -> Self {
        SimError::Geodesy(e)
    }
}

/// The camera: pinhole + distortion, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// fx, fy, cx, cy, pixels.
    pub k: [f64; 4],
    /// k1, k2, p1, p2.
    pub distortion: [f64; 4],
    /// Width, height, pixels.
    pub size: [u32; 2],
}

impl CameraSpec {
    /// The thesis's uEye UI-2220RE.
    pub fn ueye() -> Self {
        let c = Camera::ueye_ui_2220re();
        let i = c.intrinsics();
        let d = c.distortion().coefficients();
        CameraSpec {
            k: [i.fx, i.fy, i.cx, i.cy],
            distortion: [d[0], d[1], d[2], d[3]],
            size: [c.width(), c.height()],
        }
    }

    /// The camera model.
    ///
    /// # Errors
    /// [`SimError::Format`] for invalid values.
    pub fn camera(&self) -> Result<Camera, SimError> {
        let bad = |e| SimError::Format(format!("camera: {e}"));
        let k = Intrinsics::new(self.k[0], self.k[1], self.k[2], self.k[3], 0.0).map_err(bad)?;
        let [k1, k2, p1, p2] = self.distortion;
        let d = Distortion::new(k1, k2, p1, p2, 0.0).map_err(bad)?;
        Camera::new(k, d, self.size[0], self.size[1]).map_err(bad)
    }
}

/// A calibration value given to the localizer, or `"estimate"` (also `null`): the
/// localizer finds it itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimable<T> {
    /// The value.
    Given(T),
    /// The localizer estimates it.
    Estimate,
}

impl<T> Estimable<T> {
    /// The value, if given.
    pub fn given(&self) -> Option<&T> {
        match self {
            Estimable::Given(v) => Some(v),
            Estimable::Estimate => None,
        }
    }
}

impl<T: Serialize> Serialize for Estimable<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Estimable::Given(v) => v.serialize(s),
            Estimable::Estimate => s.serialize_str("estimate"),
        }
    }
}

impl<'de, T: serde::de::DeserializeOwned> Deserialize<'de> for Estimable<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = serde_json::Value::deserialize(d)?;
        match &v {
            serde_json::Value::Null => Ok(Estimable::Estimate),
            serde_json::Value::String(s) if s == "estimate" => Ok(Estimable::Estimate),
            _ => serde_json::from_value(v)
                .map(Estimable::Given)
                .map_err(|e| serde::de::Error::custom(format!("{e} (or \"estimate\")"))),
        }
    }
}

/// What the localizer is given (estimates from a calibration session, with errors), or
/// `"estimate"` for what it must find out itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// R_CI estimate (w, x, y, z).
    pub r_ci: Estimable<[f64; 4]>,
    /// R_GW estimate: rotation about z, degrees (refined online).
    pub r_gw_deg: Estimable<f64>,
    /// GPS antenna in the camera frame, m.
    pub gps_lever_arm_c: [f64; 3],
    /// Lambert-93 → W registration.
    pub lambert_to_w: Estimable<GridToLocal>,
    /// Eye height above the ground, m (GPS is used in 2D).
    pub eye_height_m: f64,
    /// Offset of the IMU clock: t = SampleTimeFine / 10⁴ − offset, s.
    pub imu_clock_offset_s: Estimable<f64>,
    /// GPS latency, s.
    pub gps_latency_s: Estimable<f64>,
    /// UTC seconds of the day at t = 0.
    pub utc_start_s: f64,
}

/// The scripted user alignment of the semi-automatic initialisation: the predefined pose
/// is the true pose turned by `rotation_deg` about `axis` and moved by `translation_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitScript {
    /// Rotation error, degrees.
    pub rotation_deg: f64,
    /// Its axis (camera frame).
    pub axis: [f64; 3],
    /// Position error, W metres.
    pub translation_m: [f64; 3],
}

impl InitScript {
    /// The predefined pose for a true pose.
    pub fn apply(&self, truth: &Pose) -> Pose {
        let axis = nalgebra::Unit::new_normalize(Vector3::from(self.axis));
        let r = Rotation3::from_axis_angle(&axis, self.rotation_deg.to_radians()) * truth.r_cw;
        let c = truth.camera_centre() + Vector3::from(self.translation_m);
        Pose::new(r, -(r * c))
    }
}

/// The scenario description (`scenario.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Seed of every random stream and of the textures.
    pub seed: u64,
    /// Duration, s.
    pub duration_s: f64,
    /// Camera frame rate, Hz.
    pub fps: f64,
    /// The camera.
    pub camera: CameraSpec,
    /// True extrinsics.
    pub extrinsics: Extrinsics,
    /// What the localizer is given.
    pub calibration: Calibration,
    /// The walk.
    pub trajectory: TrajectoryConfig,
    /// Scripted events.
    pub events: Vec<Event>,
    /// IMU model.
    pub imu: ImuConfig,
    /// GPS model.
    pub gps: GpsConfig,
    /// User alignment for the initialisation.
    pub init: InitScript,
    /// Sensor noise of the frames, grey levels.
    pub image_noise: f64,
    /// Frames stored as PNG for tests.
    pub reference_frames: Vec<usize>,
    /// The building (`null`: the default three façades of [`Scene::building`]).
    #[serde(default)]
    pub building: Option<Building>,
}

/// A model point with its reference descriptor (`model.json`).
// No deny_unknown_fields: serde cannot have it with `flatten` (model.json is checked by
// the localizer's `ModelFile`, which refuses unknown keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferencePoint {
    /// The point.
    #[serde(flatten)]
    pub point: ModelPoint,
    /// Pixel in the reference frame (`None` when not visible there).
    pub reference_px: Option<[f64; 2]>,
    /// SURF descriptor at the reference pixel (scale [`Model::DESCRIPTOR_SCALE`], upright);
    /// empty when not visible.
    pub descriptor: Vec<f32>,
}

/// The 3D model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Frame the descriptors were taken in.
    pub reference_frame: usize,
    /// The points.
    pub points: Vec<ReferencePoint>,
    /// Wireframe segments, W.
    pub wireframe: Vec<[[f64; 3]; 2]>,
}

impl Model {
    /// SURF scale of the reference descriptors (and of the init's corner descriptors).
    pub const DESCRIPTOR_SCALE: f32 = 1.6;
}

impl Scenario {
    /// The default scenario for `seed` and `duration_s`.
    pub fn default_with(seed: u64, duration_s: f64) -> Result<Scenario, SimError> {
        let extrinsics = Extrinsics::default_tablet();
        let gps = GpsConfig::default();
        let imu = ImuConfig::default();
        // Calibration errors: 0.7° on R_CI, 3° on R_GW, a 0.3° / 0.25 m survey error on
        // the Lambert registration.
        let err = Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, -0.5)),
            0.7_f64.to_radians(),
        );
        let r_ci = UnitQuaternion::from_rotation_matrix(&(err * extrinsics.r_ci()));
        let theta = {
            let m = extrinsics.r_gw();
            m[(1, 0)].atan2(m[(0, 0)]).to_degrees()
        };
        let mut l2w = lambert_to_world(&extrinsics)?;
        l2w.angle_deg += 0.3;
        l2w.t[0] += 0.2;
        l2w.t[1] -= 0.15;
        let [h, m, s] = gps.utc_start;
        let calibration = Calibration {
            r_ci: Estimable::Given([r_ci.w, r_ci.i, r_ci.j, r_ci.k]),
            r_gw_deg: Estimable::Given(theta + 3.0),
            gps_lever_arm_c: extrinsics.gps_lever_arm_c,
            lambert_to_w: Estimable::Given(l2w),
            eye_height_m: 1.6,
            imu_clock_offset_s: Estimable::Given(f64::from(imu.first_tick) / 1e4),
            gps_latency_s: Estimable::Given(gps.latency_s),
            utc_start_s: f64::from(h * 3600 + m * 60 + s),
        };
        Ok(Scenario {
            seed,
            duration_s,
            fps: 10.0,
            camera: CameraSpec::ueye(),
            extrinsics,
            calibration,
            trajectory: TrajectoryConfig::default_walk(seed),
            events: Event::default_script()
                .into_iter()
                .filter(|e| e.end <= duration_s)
                .collect(),
            imu,
            gps,
            init: InitScript {
                rotation_deg: 1.2,
                axis: [0.3, 1.0, 0.1],
                translation_m: [0.4, -0.3, 0.0],
            },
            image_noise: 2.0,
            reference_frames: vec![0, 50],
            building: None,
        })
    }

    /// Number of camera frames.
    pub fn frame_count(&self) -> usize {
        (self.duration_s * self.fps).floor() as usize
    }

    /// Time of frame `k`, s.
    pub fn frame_time(&self, k: usize) -> f64 {
        k as f64 / self.fps
    }

    /// Checks values a hand-edited file could get wrong, and bounds every size it sets
    /// (the image: the renderer and the pipeline hold a few dozen bytes a pixel).
    ///
    /// # Errors
    /// [`SimError::Format`].
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: &str| Err(SimError::Format(m.to_string()));
        if !(self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return bad("duration_s must be in (0, 3600]");
        }
        if !(self.fps > 0.0 && self.fps <= 120.0) {
            return bad("fps must be in (0, 120]");
        }
        if !(self.imu.rate_hz >= 1.0 && self.imu.rate_hz <= 1000.0) {
            return bad("imu.rate_hz must be in [1, 1000]");
        }
        let [w, h] = self.camera.size;
        if !(w <= MAX_SIDE_PX && h <= MAX_SIDE_PX) {
            return Err(SimError::Format(format!(
                "camera.size {w} x {h}: each side must be at most {MAX_SIDE_PX} pixels"
            )));
        }
        self.camera.camera()?;
        self.extrinsics.local_frame()?;
        for (k, e) in self.events.iter().enumerate() {
            let instant = matches!(e.kind, EventKind::UserReinit);
            if !(e.start.is_finite() && e.end.is_finite())
                || !(e.start < e.end || instant && e.start <= e.end)
            {
                return Err(SimError::Format(format!(
                    "events[{k}]: start must be before end"
                )));
            }
        }
        self.imu.validate().map_err(SimError::Format)?;
        if !(self.gps.gst_factor > 0.0 && self.gps.gst_factor <= 100.0) {
            return bad("gps.gst_factor must be in (0, 100]");
        }
        if !(self.gps.velocity_sigma_m_s >= 0.0 && self.gps.velocity_sigma_m_s <= 100.0) {
            return bad("gps.velocity_sigma_m_s must be in [0, 100]");
        }
        if let Estimable::Given(l) = self.calibration.lambert_to_w {
            if !(l.angle_deg.is_finite() && l.origin.iter().chain(&l.t).all(|v| v.is_finite())) {
                return bad("calibration.lambert_to_w: finite values");
            }
        }
        Ok(())
    }

    /// Makes the relative paths of the scenario (façade photographs, the GPS trace)
    /// relative to `dir` instead of the working directory.
    pub fn resolve_paths(&mut self, dir: &Path) {
        let fix = |p: &mut String| {
            if Path::new(p.as_str()).is_relative() {
                *p = dir.join(p.as_str()).to_string_lossy().into_owned();
            }
        };
        if let Some(b) = &mut self.building {
            for f in &mut b.facades {
                if let TextureSpec::Photo { photo } = &mut f.texture {
                    fix(photo);
                }
            }
        }
        if let Some(t) = &mut self.gps.trace {
            fix(t);
        }
    }

    /// The scene of the scenario.
    ///
    /// # Errors
    /// [`SimError::Format`] naming the façade at fault.
    pub fn scene(&self) -> Result<Scene, SimError> {
        match &self.building {
            None => Ok(Scene::building(self.seed)),
            Some(b) => Scene::from_building(b, self.seed).map_err(SimError::Format),
        }
    }
}

/// Largest GPS trace file, bytes.
const MAX_TRACE_BYTES: u64 = 512 << 20;

/// Largest image side a scenario may ask for, pixels (4096 × 4096 is 16.8 Mpixel).
pub const MAX_SIDE_PX: u32 = 4096;

/// The exact Lambert-93 → W map of the extrinsics (fitted on two points 100 m apart).
///
/// # Errors
/// [`SimError::Geodesy`] for an invalid origin.
pub fn lambert_to_world(ext: &Extrinsics) -> Result<GridToLocal, SimError> {
    let proj = LambertProjection::lambert93();
    let lam = |p: Vector3<f64>| -> Result<Vector2<f64>, SimError> {
        let g: Geodetic = ext.to_geodetic(&p)?;
        let (l, _) = proj.from_wgs84(&g)?;
        Ok(Vector2::new(l.x, l.y))
    };
    let a = lam(Vector3::zeros())?;
    let b = lam(Vector3::new(100.0, 0.0, 0.0))?;
    let d = b - a;
    let angle = -d.y.atan2(d.x);
    Ok(GridToLocal {
        origin: [a.x, a.y],
        angle_deg: angle.to_degrees(),
        t: [0.0, 0.0],
    })
}

/// A scenario with its scene, renderer and trajectory, ready to render frames.
#[derive(Debug, Clone)]
pub struct World {
    /// The description.
    pub scenario: Scenario,
    /// The building.
    pub scene: Scene,
    /// The walk.
    pub trajectory: Trajectory,
    renderer: Renderer,
}

impl World {
    /// Builds the world of `scenario` (textures from its seed).
    ///
    /// # Errors
    /// [`SimError::Format`] for an invalid scenario.
    pub fn new(scenario: Scenario) -> Result<World, SimError> {
        scenario.validate()?;
        let camera = scenario.camera.camera()?;
        Ok(World {
            scene: scenario.scene()?,
            trajectory: Trajectory::new(scenario.trajectory.clone(), &scenario.events),
            renderer: Renderer::new(camera),
            scenario,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// True pose of frame `k`.
    pub fn pose(&self, k: usize) -> Pose {
        self.trajectory.pose(self.scenario.frame_time(k))
    }

    /// The effects on frame `k` (events, noise, motion blur during abrupt motion).
    pub fn effects(&self, k: usize) -> Effects {
        let s = &self.scenario;
        let t = s.frame_time(k);
        let [w, h] = s.camera.size;
        let mut fx = effects_at(&s.events, t, f64::from(w), f64::from(h));
        fx.noise_sigma = s.image_noise;
        fx.noise_seed = s.seed.wrapping_mul(1_000_003).wrapping_add(k as u64);
        let swinging = s
            .events
            .iter()
            .any(|e| e.active(t) && matches!(e.kind, EventKind::AbruptMotion { .. }));
        if swinging {
            // Exposure of half a frame period, 5 sub-poses.
            let exposure = 0.5 / s.fps;
            fx.blur_poses = (0..5)
                .map(|i| {
                    self.trajectory
                        .pose(t + exposure * (f64::from(i) / 4.0 - 0.5))
                })
                .collect();
        }
        fx
    }

    /// The MTi byte stream of the scenario and the values written.
    pub fn imu_stream(&self) -> (Vec<u8>, Vec<SimulatedImu>) {
        let s = &self.scenario;
        imu_stream(
            &self.trajectory,
            &self.scene,
            &s.extrinsics,
            &s.imu,
            &s.gps,
            &s.events,
            s.duration_s,
            s.seed,
        )
    }

    /// The NMEA text of the scenario and the fixes' ground truth.
    ///
    /// # Errors
    /// [`SimError::Geodesy`] for an invalid origin.
    pub fn gps_stream(&self) -> Result<(String, Vec<SimulatedFix>), SimError> {
        let s = &self.scenario;
        let trace = match &s.gps.trace {
            None => None,
            Some(path) => {
                let meta = std::fs::metadata(path).map_err(|e| SimError::Io(path.into(), e))?;
                if !meta.is_file() || meta.len() > MAX_TRACE_BYTES {
                    return Err(SimError::Format(format!(
                        "{path}: not a regular file of at most {} MiB",
                        MAX_TRACE_BYTES >> 20
                    )));
                }
                let text =
                    std::fs::read_to_string(path).map_err(|e| SimError::Io(path.into(), e))?;
                Some(GpsTrace::parse(&text).map_err(|e| SimError::Format(format!("{path}: {e}")))?)
            }
        };
        Ok(gps_stream(
            &self.trajectory,
            &self.scene,
            &s.extrinsics,
            &s.gps,
            trace.as_ref(),
            &s.events,
            s.duration_s,
            s.seed,
        )?)
    }

    /// Renders frame `k` into `out` (width × height grey).
    pub fn render(&mut self, k: usize, out: &mut [u8]) {
        let t = self.scenario.frame_time(k);
        let pose = crate::events::seen_pose(&self.scenario.events, t, &self.pose(k));
        let fx = self.effects(k);
        self.renderer.render(&self.scene, &pose, &fx, out);
    }

    /// Renders the scene from `pose` with `effects`.
    pub fn render_pose(&mut self, pose: &Pose, effects: &Effects, out: &mut [u8]) {
        self.renderer.render(&self.scene, pose, effects, out);
    }

    /// The model with reference descriptors taken in frame `reference` (noise-free): the
    /// window crosses, and on façades without windows (a photograph, a bare wall) the
    /// strongest Harris corners of the reference frame, refined and cast back onto the
    /// façade they were seen on, as a user's model would be made.
    pub fn model(&mut self, reference: usize) -> Model {
        let pose = self.pose(reference);
        let [w, h] = self.scenario.camera.size;
        let (w, h) = (w as usize, h as usize);
        let mut img = vec![0u8; w * h];
        let fx = Effects {
            noise_sigma: 0.0,
            ..Effects::default()
        };
        self.render_pose(&pose, &fx, &mut img);
        let mut ii_buf = vec![0u32; IntegralImage::buffer_len(w, h)];
        let view = ImageView::new(&img, w, h, w);
        let ii = view
            .ok()
            .and_then(|v| IntegralImage::compute(&v, &mut ii_buf).ok());
        let camera = *self.camera();
        let mut all: Vec<ModelPoint> = self.scene.points.clone();
        if self.scene.facades.iter().any(|f| f.detect_points) {
            all.extend(self.detected_points(&pose, &img));
        }
        let points = all
            .into_iter()
            .map(|p| {
                let pc = pose.transform(&Vector3::from(p.p_w));
                let px = camera.project(&pc).ok().filter(|px| {
                    let m = 30.0;
                    px.x > m && px.y > m && px.x < w as f64 - m && px.y < h as f64 - m
                });
                let descriptor = match (&ii, px) {
                    (Some(ii), Some(px)) => describe(
                        ii,
                        &Keypoint {
                            x: px.x as f32,
                            y: px.y as f32,
                            scale: Model::DESCRIPTOR_SCALE,
                            angle: 0.0,
                            response: 0.0,
                            dark_blob: false,
                        },
                    )
                    .0
                    .to_vec(),
                    _ => Vec::new(),
                };
                ReferencePoint {
                    point: p,
                    reference_px: px.map(|p| [p.x, p.y]),
                    descriptor,
                }
            })
            .collect();
        Model {
            reference_frame: reference,
            points,
            wireframe: self.scene.wireframe.clone(),
        }
    }

    /// The W point (and façade index) that pixel `px` of a view from `pose` sees, when it
    /// lies at least [`DETECTED_MARGIN_M`] inside a façade's outline and is seen at less
    /// than 75° of incidence (a grazing ray fixes the point badly); `None` otherwise.
    pub fn facade_point(
        &self,
        pose: &Pose,
        px: &nalgebra::Vector2<f64>,
    ) -> Option<(Vector3<f64>, usize)> {
        let n = self.camera().undistort(px).ok()?;
        let (c, r_wc) = (pose.camera_centre(), pose.r_cw.inverse());
        let d = r_wc * Vector3::new(n.x, n.y, 1.0);
        let (t, k) = self.scene.hit(&c, &d)?;
        let f = &self.scene.facades[k];
        let p = c + d * t;
        let uv = f.uv(&p);
        let m = DETECTED_MARGIN_M;
        let inside = uv.x > m && uv.x < f.width - m && uv.y > m && uv.y < f.height - m;
        (inside && -f.normal.dot(&d.normalize()) > 0.26).then_some((p, k))
    }

    /// Refined Harris corners of `image` (rendered from `pose`) that lie on a façade whose
    /// points are detected, at least [`DETECTED_MARGIN_M`] inside its outline (an outline
    /// corner's background changes with the viewpoint) and [`DETECTED_SPACING_PX`] apart,
    /// at most [`DETECTED_PER_FACADE`] per façade, strongest first.
    fn detected_points(&self, pose: &Pose, image: &[u8]) -> Vec<ModelPoint> {
        let camera = self.camera();
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let Ok(view) = ImageView::new(image, w, h, w) else {
            return Vec::new();
        };
        let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h)];
        let mut response = vec![0.0f32; w * h];
        if harris_response(&view, &HarrisConfig::default(), &mut scratch, &mut response).is_err() {
            return Vec::new();
        }
        let Ok(rview) = ImageView::new(&response, w, h, w) else {
            return Vec::new();
        };
        let Ok(corners) = best_corners::<800>(&rview, None, 1e3) else {
            return Vec::new();
        };
        let mut kept: Vec<(nalgebra::Vector2<f64>, ModelPoint)> = Vec::new();
        let mut per_facade = vec![0usize; self.scene.facades.len()];
        for corner in corners.iter() {
            let Ok(Some((x, y))) =
                refine_corner(&view, corner.x, corner.y, &RefineConfig::default())
            else {
                continue;
            };
            let px = nalgebra::Vector2::new(f64::from(x), f64::from(y));
            if kept
                .iter()
                .any(|(q, _)| (q - px).norm() < DETECTED_SPACING_PX)
            {
                continue;
            }
            let Some((p, k)) = self.facade_point(pose, &px) else {
                continue;
            };
            if !(self.scene.facades[k].detect_points && per_facade[k] < DETECTED_PER_FACADE) {
                continue;
            }
            per_facade[k] += 1;
            kept.push((
                px,
                ModelPoint {
                    p_w: p.into(),
                    facade: k,
                },
            ));
        }
        kept.into_iter().map(|(_, p)| p).collect()
    }
}

/// Smallest distance of a detected model point from its façade's outline, m.
pub const DETECTED_MARGIN_M: f64 = 0.3;
/// Smallest distance between two detected model points in the reference frame, px.
pub const DETECTED_SPACING_PX: f64 = 20.0;
/// Most detected model points per façade.
pub const DETECTED_PER_FACADE: usize = 60;

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), SimError> {
    let p = dir.join(name);
    std::fs::write(&p, bytes).map_err(|e| SimError::Io(p, e))
}

fn read(dir: &Path, name: &str) -> Result<Vec<u8>, SimError> {
    let p = dir.join(name);
    std::fs::read(&p).map_err(|e| SimError::Io(p, e))
}

fn json<T: Serialize>(v: &T) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s.into_bytes()
}

/// `truth.csv`: frame, t (s), camera centre in W (m), R_CW as a quaternion (w, x, y, z).
pub fn truth_csv(world: &World) -> String {
    let mut s = String::from("frame,t,x,y,z,qw,qx,qy,qz\n");
    for k in 0..world.scenario.frame_count() {
        let cells = pose_csv_cells(&world.pose(k), [6, 9]);
        s += &format!("{k},{:.3},{cells}\n", world.scenario.frame_time(k));
    }
    s
}

/// A pose as seven CSV cells: the camera centre in W, x, y, z (m, `decimals[0]` digits
/// after the point), then R_CW as the unit quaternion w, x, y, z (`decimals[1]` digits).
pub fn pose_csv_cells(p: &Pose, decimals: [usize; 2]) -> String {
    let c = p.camera_centre();
    let q = UnitQuaternion::from_rotation_matrix(&p.r_cw);
    let [dc, dq] = decimals;
    format!(
        "{:.dc$},{:.dc$},{:.dc$},{:.dq$},{:.dq$},{:.dq$},{:.dq$}",
        c.x, c.y, c.z, q.w, q.i, q.j, q.k
    )
}

/// Writes the scenario directory. The same scenario gives byte-identical files.
///
/// # Errors
/// [`SimError`] for an invalid scenario or a write failure.
pub fn generate(scenario: &Scenario, dir: &Path) -> Result<World, SimError> {
    let mut world = World::new(scenario.clone())?;
    std::fs::create_dir_all(dir.join("frames")).map_err(|e| SimError::Io(dir.to_path_buf(), e))?;
    let s = &world.scenario;
    write(dir, "scenario.json", &json(&self_contained(s, dir)?))?;
    write(dir, "truth.csv", truth_csv(&world).as_bytes())?;
    let (imu, _) = world.imu_stream();
    write(dir, "imu.mtb", &imu)?;
    let (nmea, fixes) = world.gps_stream()?;
    write(dir, "gps.nmea", nmea.as_bytes())?;
    let mut g = String::from("t,x,y,z,reported_x,reported_y,reported_z,sigma_m\n");
    for f in &fixes {
        g += &format!(
            "{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
            f.t,
            f.truth_w[0],
            f.truth_w[1],
            f.truth_w[2],
            f.reported_w[0],
            f.reported_w[1],
            f.reported_w[2],
            f.sigma_m
        );
    }
    write(dir, "gps_truth.csv", g.as_bytes())?;
    let refs = s.reference_frames.clone();
    let model = world.model(0);
    write(dir, "model.json", &json(&model))?;
    let [w, h] = world.scenario.camera.size;
    let (w, h) = (w as usize, h as usize);
    let mut img = vec![0u8; w * h];
    for k in refs {
        world.render(k, &mut img);
        let view = ImageView::new(&img, w, h, w).map_err(|e| SimError::Format(e.to_string()))?;
        let png =
            relais_features::io::encode_png(&view).map_err(|e| SimError::Format(e.to_string()))?;
        write(dir, &format!("frames/{k:04}.png"), &png)?;
    }
    Ok(world)
}

/// `scenario` with its photographs and GPS trace copied into `dir` (`textures/`,
/// `gps_trace.csv`) and named relative to it, so the directory stands alone.
fn self_contained(scenario: &Scenario, dir: &Path) -> Result<Scenario, SimError> {
    let mut s = scenario.clone();
    let copy = |from: &str, to: &str| -> Result<(), SimError> {
        let bytes = std::fs::read(from).map_err(|e| SimError::Io(from.into(), e))?;
        if let Some(parent) = Path::new(to).parent() {
            std::fs::create_dir_all(dir.join(parent))
                .map_err(|e| SimError::Io(dir.join(parent), e))?;
        }
        write(dir, to, &bytes)
    };
    if let Some(b) = &mut s.building {
        for (k, f) in b.facades.iter_mut().enumerate() {
            if let TextureSpec::Photo { photo } = &mut f.texture {
                let ext = Path::new(photo.as_str())
                    .extension()
                    .and_then(|e| e.to_str())
                    .unwrap_or("img")
                    .to_ascii_lowercase();
                let name = format!("textures/facade_{k}.{ext}");
                copy(photo, &name)?;
                *photo = name;
            }
        }
    }
    if let Some(t) = &mut s.gps.trace {
        copy(t, "gps_trace.csv")?;
        *t = "gps_trace.csv".into();
    }
    Ok(s)
}

/// A scenario directory read back.
#[derive(Debug, Clone)]
pub struct ScenarioFiles {
    /// The description.
    pub scenario: Scenario,
    /// The model.
    pub model: Model,
    /// MTi bytes.
    pub imu: Vec<u8>,
    /// NMEA text.
    pub gps: Vec<u8>,
    /// True poses per frame.
    pub truth: Vec<Pose>,
    /// GPS ground truth per epoch.
    pub gps_truth: Vec<SimulatedFix>,
}

fn parse_f64s(line: &str) -> Result<Vec<f64>, SimError> {
    line.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| SimError::Format(format!("not a number: {v:?}")))
        })
        .collect()
}

/// The bytes of a scenario directory's files.
#[derive(Debug, Clone, Copy)]
pub struct ScenarioBytes<'a> {
    /// `scenario.json`.
    pub scenario: &'a [u8],
    /// `model.json`.
    pub model: &'a [u8],
    /// `truth.csv`.
    pub truth: &'a [u8],
    /// `gps_truth.csv`.
    pub gps_truth: &'a [u8],
    /// `imu.mtb`.
    pub imu: &'a [u8],
    /// `gps.nmea`.
    pub gps: &'a [u8],
}

impl ScenarioFiles {
    /// Reads a scenario directory.
    ///
    /// # Errors
    /// [`SimError`] for a missing or malformed file.
    pub fn load(dir: &Path) -> Result<ScenarioFiles, SimError> {
        let (scenario, model, truth) = (
            read(dir, "scenario.json")?,
            read(dir, "model.json")?,
            read(dir, "truth.csv")?,
        );
        let (gps_truth, imu, gps) = (
            read(dir, "gps_truth.csv")?,
            read(dir, "imu.mtb")?,
            read(dir, "gps.nmea")?,
        );
        let mut files = ScenarioFiles::parse(&ScenarioBytes {
            scenario: &scenario,
            model: &model,
            truth: &truth,
            gps_truth: &gps_truth,
            imu: &imu,
            gps: &gps,
        })?;
        files.scenario.resolve_paths(dir);
        Ok(files)
    }

    /// Parses the files of a scenario given as bytes (an embedded scenario).
    ///
    /// # Errors
    /// [`SimError::Format`] for a malformed file.
    pub fn parse(bytes: &ScenarioBytes<'_>) -> Result<ScenarioFiles, SimError> {
        let fmt = |name: &str, e: serde_json::Error| SimError::Format(format!("{name}: {e}"));
        let scenario: Scenario =
            serde_json::from_slice(bytes.scenario).map_err(|e| fmt("scenario.json", e))?;
        scenario.validate()?;
        let model: Model = serde_json::from_slice(bytes.model).map_err(|e| fmt("model.json", e))?;
        let truth_text = core::str::from_utf8(bytes.truth)
            .map_err(|_| SimError::Format("truth.csv is not UTF-8".into()))?;
        let mut truth = Vec::new();
        for line in truth_text.lines().skip(1) {
            let v = parse_f64s(line)?;
            if v.len() != 9 {
                return Err(SimError::Format(format!("truth.csv: {line:?}")));
            }
            let r = quat([v[5], v[6], v[7], v[8]]).to_rotation_matrix();
            let c = Vector3::new(v[2], v[3], v[4]);
            truth.push(Pose::new(r, -(r * c)));
        }
        let gt_text = core::str::from_utf8(bytes.gps_truth)
            .map_err(|_| SimError::Format("gps_truth.csv is not UTF-8".into()))?;
        let mut gps_truth = Vec::new();
        for line in gt_text.lines().skip(1) {
            let v = parse_f64s(line)?;
            if v.len() != 8 {
                return Err(SimError::Format(format!("gps_truth.csv: {line:?}")));
            }
            gps_truth.push(SimulatedFix {
                t: v[0],
                truth_w: [v[1], v[2], v[3]],
                reported_w: [v[4], v[5], v[6]],
                sigma_m: v[7],
            });
        }
        if truth.len() != scenario.frame_count() {
            return Err(SimError::Format(format!(
                "truth.csv has {} poses for {} frames",
                truth.len(),
                scenario.frame_count()
            )));
        }
        Ok(ScenarioFiles {
            scenario,
            model,
            imu: bytes.imu.to_vec(),
            gps: bytes.gps.to_vec(),
            truth,
            gps_truth,
        })
    }
}
