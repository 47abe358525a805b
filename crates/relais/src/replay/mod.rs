//! `relais replay [DIR] [--out OUT]`: the whole supplementation system on a scenario —
//! frames rendered from the scene, sensors from their byte streams, the localizer and the
//! Kalman-filter baseline — then trajectories, events, timings and a report.

mod metrics;
mod report;

use relais_localizer::edge_vision::{EdgeVision, TrackerConfig, VisionMode};
use std::path::Path;

use nalgebra::{Rotation3, Vector3};
use relais_features::surf::Descriptor;
use relais_features::ImageView;
use relais_localizer::locate::{LocateConfig, LocateModel, Locator, ModelFeature};
use relais_localizer::surf_features::view_features;
use relais_localizer::{
    gps_fixes, Calibration, Found, FrameRecord, ImuTrack, Localizer, ModelPoint,
    SelfCalibrationConfig, Settings, Unknowns, VisionModel,
};
use relais_pose_oi::Pose;
use relais_sim::{Estimable, EventKind, ScenarioBytes, ScenarioFiles, World};
use relais_supply_fsm::{State, SupervisorConfig};

pub use metrics::{FrameMetrics, Summary};
pub use report::write_outputs;
pub(crate) use report::{
    draw_line, event_row, f as cell, plot, pose_cells, sigma_cells, timings_row, top_view, tum,
    write_rgb_png, Series, EVENTS_HEADER, TIMINGS_HEADER,
};

/// The default scenario, embedded (fixtures/scenario/default).
pub fn default_scenario() -> Result<ScenarioFiles, String> {
    macro_rules! file {
        ($name:literal) => {
            include_bytes!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../fixtures/scenario/default/",
                $name
            ))
        };
    }
    ScenarioFiles::parse(&ScenarioBytes {
        scenario: file!("scenario.json"),
        model: file!("model.json"),
        truth: file!("truth.csv"),
        gps_truth: file!("gps_truth.csv"),
        imu: file!("imu.mtb"),
        gps: file!("gps.nmea"),
    })
    .map_err(|e| e.to_string())
}

/// Loads a scenario directory.
///
/// # Errors
/// A message naming the file at fault.
pub fn load(dir: &Path) -> Result<ScenarioFiles, String> {
    ScenarioFiles::load(dir).map_err(|e| e.to_string())
}

/// Replay options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    /// Replay only the first this many seconds.
    pub duration_s: Option<f64>,
    /// Pipeline settings.
    pub settings: Settings,
    /// Supervisor settings.
    pub fsm: SupervisorConfig,
    /// Print a progress bar on stderr.
    pub progress: bool,
    /// Localise from the image alone when tracking has nothing to start from (a locator
    /// over the reference frames' SURF features: its features cast onto the façades).
    pub locator: bool,
    /// What the pose is estimated from while tracking (edges and hybrid follow the
    /// model's wireframe).
    pub vision: VisionMode,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            duration_s: None,
            settings: Settings::default(),
            fsm: SupervisorConfig::default(),
            progress: false,
            locator: true,
            vision: VisionMode::Points,
        }
    }
}

/// Everything a replay produced.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The scenario.
    pub files: ScenarioFiles,
    /// Per frame: the localizer's record.
    pub records: Vec<FrameRecord>,
    /// Per frame: the errors against the truth.
    pub metrics: Vec<FrameMetrics>,
    /// Aggregates (the quality bars).
    pub summary: Summary,
    /// Milliseconds spent rendering the frames (not part of the pipeline).
    pub render_ms: f64,
    /// What the localizer calibrated itself, against the truth (when it had to).
    pub self_calibration: Option<SelfCalibrationRow>,
    /// What the MTi and GPS streams held.
    pub streams: Vec<crate::streams::StreamRow>,
}

/// The calibration in the loop against the scenario's truth: for each estimated
/// quantity, when it was found and its error (`None`: not found by the end).
#[derive(Debug, Clone, PartialEq)]
pub struct SelfCalibrationRow {
    /// R_CI: time found, angle to the truth (degrees), RMS residual over the pairs.
    pub r_ci: Option<(f64, f64, f64)>,
    /// R_GW: time found, angle to the truth (degrees).
    pub r_gw: Option<(f64, f64)>,
    /// Lambert → W: time found, angle error (degrees), position error at the W origin
    /// and 30 m from it (m), RMS residual (m), fixes used.
    pub lambert_to_w: Option<(f64, f64, f64, f64, f64, usize)>,
    /// Which were estimated: R_CI, R_GW, Lambert → W.
    pub estimated: [bool; 3],
}

impl SelfCalibrationRow {
    fn new(files: &ScenarioFiles, found: &Found) -> Self {
        let s = &files.scenario;
        let c = &s.calibration;
        let ext = &s.extrinsics;
        let estimated = [
            c.r_ci.given().is_none(),
            c.r_gw_deg.given().is_none(),
            c.lambert_to_w.given().is_none(),
        ];
        let angle = |a: &Rotation3<f64>, b: &Rotation3<f64>| (a * b.inverse()).angle().to_degrees();
        let imu = found.imu_camera;
        let truth_l2w = relais_sim::lambert_to_world(ext).ok();
        let lambert = found
            .lambert_to_w
            .zip(truth_l2w)
            .map(|((t, est, rms, n), truth)| {
                // Compare the two maps at the Lambert coordinates of W points.
                let at = |p: [f64; 2]| {
                    let inv = inverse_apply(&truth, p);
                    let e = est.apply(inv[0], inv[1]);
                    ((e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2)).sqrt()
                };
                let da = (est.angle_deg - truth.angle_deg + 540.0).rem_euclid(360.0) - 180.0;
                (t, da, at([0.0, 0.0]), at([15.0, -30.0]), rms, n)
            });
        SelfCalibrationRow {
            r_ci: imu
                .filter(|_| estimated[0])
                .map(|(t, f)| (t, angle(&f.r_ci, &ext.r_ci()), f.residual_deg)),
            r_gw: imu
                .filter(|_| estimated[0] || estimated[1])
                .map(|(t, f)| (t, angle(&f.r_gw, &ext.r_gw()))),
            lambert_to_w: lambert.filter(|_| estimated[2]),
            estimated,
        }
    }
}

/// The Lambert-93 point that `g` maps to `p`.
fn inverse_apply(g: &relais_localizer::GridToLocal, p: [f64; 2]) -> [f64; 2] {
    let a = g.angle_deg.to_radians();
    let (x, y) = (p[0] - g.t[0], p[1] - g.t[1]);
    let (s, c) = a.sin_cos();
    [c * x + s * y + g.origin[0], -s * x + c * y + g.origin[1]]
}

/// The localizer's calibration for a scenario and what it must estimate itself: a value
/// the scenario says `"estimate"` takes a placeholder (identity rotations and
/// registration) that the localizer replaces.
fn calibration(files: &ScenarioFiles) -> (Calibration, Unknowns) {
    let c = &files.scenario.calibration;
    let unknowns = Unknowns {
        r_ci: c.r_ci.given().is_none(),
        r_gw: c.r_gw_deg.given().is_none(),
        lambert_to_w: c.lambert_to_w.given().is_none(),
    };
    let identity = Calibration::identity();
    let imu_clock_offset_s = match c.imu_clock_offset_s {
        Estimable::Given(o) => o,
        // From the MTi's UtcTime; a stream without it starts the IMU clock at 0.
        Estimable::Estimate => {
            ImuTrack::clock_offset_from_utc(&files.imu, c.utc_start_s).unwrap_or(0.0)
        }
    };
    let cal = Calibration {
        r_ci: c
            .r_ci
            .given()
            .map_or(identity.r_ci, |q| relais_sim::quat(*q).to_rotation_matrix()),
        r_gw_deg: c.r_gw_deg.given().copied().unwrap_or(0.0),
        lambert_to_w: c
            .lambert_to_w
            .given()
            .copied()
            .unwrap_or(identity.lambert_to_w),
        eye_height_m: c.eye_height_m,
        imu_clock_offset_s,
        // The fixes carry their own time tags; without a latency they are used when they
        // arrive, which in the replay is the world's latency after the tag.
        gps_latency_s: c
            .gps_latency_s
            .given()
            .copied()
            .unwrap_or(files.scenario.gps.latency_s),
        utc_start_s: c.utc_start_s,
    };
    (cal, unknowns)
}

fn model(files: &ScenarioFiles) -> Vec<ModelPoint> {
    files
        .model
        .points
        .iter()
        .map(|p| ModelPoint {
            p_w: Vector3::from(p.point.p_w),
            plane: p.point.facade,
            descriptor: <[f32; 64]>::try_from(p.descriptor.as_slice())
                .ok()
                .map(Descriptor),
        })
        .collect()
}

/// A locator for the scenario, as a user's model from photographs would give: the SURF
/// features of the scenario's reference frames (rendered without noise from their true
/// poses) cast onto the façade each was seen on, at least 0.3 m inside its outline and
/// at less than 75° of incidence. Its points are its own, not the tracker's
/// ([`VisionModel::shared_points`] false): a located pose is the start from which the
/// tracker's points are found again. `None` when the views give fewer than 20 features.
fn scenario_locator(files: &ScenarioFiles, world: &mut World) -> Result<Option<Locator>, String> {
    let s = &files.scenario;
    let camera = *world.camera();
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let config = LocateConfig::default();
    let clean = relais_sim::Effects {
        noise_sigma: 0.0,
        ..relais_sim::Effects::default()
    };
    let mut image = vec![0u8; w * h];
    let mut model = LocateModel::default();
    let mut views: Vec<usize> = s.reference_frames.clone();
    views.retain(|k| *k < files.truth.len());
    if views.is_empty() {
        views.push(0);
    }
    for k in views {
        let pose = files.truth[k];
        world.render_pose(&pose, &clean, &mut image);
        let view = ImageView::new(&image, w, h, w).map_err(|e| e.to_string())?;
        let features = view_features(&view, &config.features).map_err(|e| e.to_string())?;
        for f in features {
            let px = nalgebra::Vector2::new(f64::from(f.px[0]), f64::from(f.px[1]));
            let Some((p, _)) = world.facade_point(&pose, &px) else {
                continue;
            };
            model.features.push(ModelFeature {
                point: model.points.len(),
                descriptor: f.descriptor,
                dark_blob: f.dark_blob,
            });
            model.points.push(p);
        }
    }
    if model.points.len() < 20 {
        return Ok(None);
    }
    Locator::new(camera, model, config)
        .map(Some)
        .map_err(|e| e.to_string())
}

/// Runs the localizer over the scenario.
///
/// # Errors
/// A message when the scenario or the settings are unusable.
pub fn run(files: ScenarioFiles, options: &ReplayOptions) -> Result<Replay, String> {
    let s = &files.scenario;
    let camera = s.camera.camera().map_err(|e| e.to_string())?;
    let (cal, unknowns) = calibration(&files);
    let imu = ImuTrack::from_bytes(&files.imu, cal.imu_clock_offset_s);
    let gps = gps_fixes(
        &files.gps,
        &cal.lambert_to_w,
        cal.utc_start_s,
        cal.gps_latency_s,
    );
    let streams = vec![
        crate::streams::StreamRow::imu(!files.imu.is_empty(), &imu),
        crate::streams::StreamRow::gps(&files.gps, &gps),
    ];
    let mut world = World::new(s.clone()).map_err(|e| e.to_string())?;
    let locator = if options.locator {
        scenario_locator(&files, &mut world)?
    } else {
        None
    };
    let vision_model = VisionModel {
        points: model(&files),
        locator,
        shared_points: false,
    };
    let mut localizer = Localizer::new(
        camera,
        cal,
        vision_model,
        imu,
        gps,
        options.settings,
        options.fsm,
    )
    .map_err(|e| e.to_string())?
    .with_self_calibration(unknowns, SelfCalibrationConfig::default());
    if options.vision != VisionMode::Points {
        // The simulator's model has no faces: every segment in front of the camera is
        // searched.
        let edges = EdgeVision::new(
            options.vision,
            camera,
            &files.model.wireframe,
            &[],
            TrackerConfig::default(),
        )
        .map_err(|e| format!("model.json: {e}"))?;
        localizer = localizer.with_edges(edges);
    }
    let n = match options.duration_s {
        Some(d) => ((d * s.fps).floor() as usize).min(s.frame_count()),
        None => s.frame_count(),
    };
    if n == 0 {
        return Err(format!(
            "no frame to replay: {} s at {} fps holds none",
            options.duration_s.unwrap_or(s.duration_s),
            s.fps
        ));
    }
    let [w, h] = s.camera.size;
    let mut image = vec![0u8; w as usize * h as usize];
    let mut records = Vec::with_capacity(n);
    let mut render_ms = 0.0;
    let points: Vec<Vector3<f64>> = files
        .model
        .points
        .iter()
        .map(|p| Vector3::from(p.point.p_w))
        .collect();
    let mut metrics = Vec::with_capacity(n);
    // The scripted user aligns the wireframe at the start and at each `user_reinit`
    // event, with the scenario's alignment error, and holds that alignment until the
    // system leaves initialisation; never otherwise.
    let mut alignment = Some(s.init.apply(&files.truth[0]));
    let requests: Vec<f64> = s
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::UserReinit))
        .map(|e| e.start)
        .collect();
    let mut next_request = 0;
    for k in 0..n {
        let t = s.frame_time(k);
        let start = std::time::Instant::now();
        world.render(k, &mut image);
        render_ms += start.elapsed().as_secs_f64() * 1e3;
        let truth: Pose = files.truth[k];
        let mut requested = false;
        while requests.get(next_request).is_some_and(|r| *r <= t + 1e-9) {
            requested = true;
            next_request += 1;
        }
        if requested {
            localizer.user_reinit(t);
            alignment = Some(s.init.apply(&truth));
        }
        let rec = localizer.process(t, &image, alignment.as_ref());
        if rec.output.state != State::Initialisation {
            alignment = None;
        }
        metrics.push(FrameMetrics::new(&camera, &points, &truth, &rec));
        records.push(rec);
        if options.progress && (k % 10 == 9 || k + 1 == n) {
            let done = (k + 1) * 40 / n;
            eprint!(
                "\r[{}{}] {}/{} frames",
                "#".repeat(done),
                " ".repeat(40 - done),
                k + 1,
                n
            );
        }
    }
    if options.progress {
        eprintln!();
    }
    let summary = Summary::new(&files, &records, &metrics);
    let self_calibration = localizer
        .self_calibration()
        .map(|found| SelfCalibrationRow::new(&files, &found));
    Ok(Replay {
        files,
        records,
        metrics,
        summary,
        render_ms,
        self_calibration,
        streams,
    })
}
