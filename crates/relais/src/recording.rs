//! `relais run DIR`: the whole system on a recording (docs/recording.md): real frames with
//! their times, the camera, a model, the first frame's pose, and optionally the MTi and GPS
//! captures, the calibration and a ground truth.

use crate::files::{self, FileError};
use crate::replay::cell;
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use relais_camera_model::Camera;
use relais_features::surf::{describe, Keypoint};
use relais_features::{
    best_corners, harris_response, refine_corner, HarrisConfig, ImageView, IntegralImage,
    RefineConfig,
};
use relais_geodesy::GridToLocal;
use relais_localizer::edge_vision::{EdgeVision, TrackerConfig, VisionMode};
use relais_localizer::locate::Locator;
use relais_localizer::model_build::points_on_faces;
use relais_localizer::model_file::ModelFile;
use relais_localizer::{
    gps_fixes, Calibration, FrameRecord, ImuTrack, Localizer, ModelPoint, Settings, VisionModel,
};
use relais_pose_oi::Pose;
use relais_supply_fsm::SupervisorConfig;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A recording folder, loaded.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The folder.
    pub dir: PathBuf,
    /// The camera.
    pub camera: Camera,
    /// The model.
    pub model: ModelFile,
    /// The model's file (model.json or model.cao).
    pub model_path: PathBuf,
    /// Frames (file, time in seconds), in time order.
    pub frames: Vec<(PathBuf, f64)>,
    /// The first frame's pose (the user's alignment).
    pub init: Pose,
    /// The MTi capture (empty when absent).
    pub imu: Vec<u8>,
    /// The NMEA log (empty when absent).
    pub gps: Vec<u8>,
    /// The calibration (identity and zeros when absent).
    pub calibration: Calibration,
    /// Ground truth (time, pose), when `truth.tum` exists.
    pub truth: Option<Vec<(f64, Pose)>>,
    /// Which optional files were there: imu.mtb, gps.nmea, calibration.json, truth.tum.
    pub present: [bool; 4],
}

/// `calibration.json`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    #[serde(rename = "R_CI")]
    r_ci: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    r_gw_deg: f64,
    lambert_to_w: Option<GridToLocal>,
    #[serde(default = "eye_height")]
    eye_height_m: f64,
    #[serde(default)]
    imu_clock_offset_s: f64,
    #[serde(default)]
    gps_latency_s: f64,
    #[serde(default)]
    utc_start_s: f64,
}

fn eye_height() -> f64 {
    1.6
}

fn file_error(path: &Path, field: &str, what: impl Into<String>) -> String {
    FileError {
        path: path.to_path_buf(),
        field: field.into(),
        what: what.into(),
    }
    .to_string()
}

fn identity_calibration() -> Calibration {
    Calibration {
        eye_height_m: eye_height(),
        ..Calibration::identity()
    }
}

fn read_calibration(path: &Path) -> Result<Calibration, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| file_error(path, "", format!("cannot read: {e}")))?;
    let c: CalibrationFile =
        serde_json::from_str(&text).map_err(|e| file_error(path, "", e.to_string()))?;
    let mut cal = identity_calibration();
    if let Some(r) = c.r_ci {
        let m = Matrix3::from_fn(|i, j| r[i][j]);
        let off = (m.transpose() * m - Matrix3::identity()).norm();
        if !(off <= 1e-4) || m.determinant() <= 0.0 {
            return Err(file_error(path, "R_CI", "not a rotation"));
        }
        cal.r_ci = files::nearest_rotation(&m);
    }
    let finite = [
        c.r_gw_deg,
        c.eye_height_m,
        c.imu_clock_offset_s,
        c.gps_latency_s,
        c.utc_start_s,
    ];
    if !finite.iter().all(|v| v.is_finite()) {
        return Err(file_error(path, "", "every number must be finite"));
    }
    cal.r_gw_deg = c.r_gw_deg;
    if let Some(l) = c.lambert_to_w {
        cal.lambert_to_w = l;
    }
    cal.eye_height_m = c.eye_height_m;
    cal.imu_clock_offset_s = c.imu_clock_offset_s;
    cal.gps_latency_s = c.gps_latency_s;
    cal.utc_start_s = c.utc_start_s;
    Ok(cal)
}

pub(crate) fn read_frames(dir: &Path) -> Result<Vec<(PathBuf, f64)>, String> {
    let path = dir.join("frames.csv");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| file_error(&path, "", format!("cannot read: {e}")))?;
    let mut frames = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.starts_with("file")) {
            continue;
        }
        let at = format!("line {}", i + 1);
        let (file, t) = line
            .split_once(',')
            .ok_or_else(|| file_error(&path, &at, "`file,t` expected"))?;
        let t: f64 = t
            .trim()
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| {
                file_error(
                    &path,
                    &at,
                    format!("`{}` is not a time in seconds", t.trim()),
                )
            })?;
        if frames
            .last()
            .is_some_and(|(_, last): &(PathBuf, f64)| t <= *last)
        {
            return Err(file_error(&path, &at, "times must increase"));
        }
        frames.push((dir.join("frames").join(file.trim()), t));
    }
    if frames.is_empty() {
        return Err(file_error(&path, "", "no frame"));
    }
    Ok(frames)
}

/// Reads `truth.tum`: `t x y z qx qy qz qw` per line, the camera centre and R_WC (TUM's
/// camera-to-world convention).
fn read_truth(path: &Path) -> Result<Vec<(f64, Pose)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| file_error(path, "", format!("cannot read: {e}")))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .filter_map(|s| s.parse().ok())
            .collect();
        if v.len() != 8 || !v.iter().all(|x| x.is_finite()) {
            return Err(file_error(
                path,
                &format!("line {}", i + 1),
                "8 numbers expected: t x y z qx qy qz qw",
            ));
        }
        let q = nalgebra::Quaternion::new(v[7], v[4], v[5], v[6]);
        if !(q.norm() > 0.5) {
            return Err(file_error(
                path,
                &format!("line {}", i + 1),
                "not a unit quaternion",
            ));
        }
        let r_wc = UnitQuaternion::from_quaternion(q).to_rotation_matrix();
        let r_cw = r_wc.inverse();
        let c = Vector3::new(v[1], v[2], v[3]);
        out.push((v[0], Pose::new(r_cw, -(r_cw * c))));
    }
    Ok(out)
}

fn optional(path: &Path) -> Result<Option<Vec<u8>>, String> {
    if !path.exists() {
        return Ok(None);
    }
    std::fs::read(path)
        .map(Some)
        .map_err(|e| file_error(path, "", format!("cannot read: {e}")))
}

/// A recording folder's camera.json, its model (model.json, else model.cao) and the
/// model's path.
///
/// # Errors
/// A message naming the file and field at fault, or that there is no model.
pub(crate) fn read_camera_and_model(dir: &Path) -> Result<(Camera, ModelFile, PathBuf), String> {
    let camera = files::read_camera(&dir.join("camera.json")).map_err(|e| e.to_string())?;
    let model_path = ["model.json", "model.cao"]
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.exists())
        .ok_or_else(|| format!("{}: no model.json or model.cao", dir.display()))?;
    let model = files::read_model(&model_path).map_err(|e| e.to_string())?;
    Ok((camera, model, model_path))
}

/// Loads a recording folder.
///
/// # Errors
/// A message naming the file and field at fault.
pub fn load(dir: &Path) -> Result<Recording, String> {
    if !dir.is_dir() {
        return Err(format!("{}: not a folder", dir.display()));
    }
    let (camera, model, model_path) = read_camera_and_model(dir)?;
    let frames = read_frames(dir)?;
    let init = files::read_init(&dir.join("init.json"), &camera).map_err(|e| e.to_string())?;
    let imu = optional(&dir.join("imu.mtb"))?;
    let gps = optional(&dir.join("gps.nmea"))?;
    let cal_path = dir.join("calibration.json");
    let calibration = if cal_path.exists() {
        read_calibration(&cal_path)?
    } else {
        identity_calibration()
    };
    let truth_path = dir.join("truth.tum");
    let truth = truth_path
        .exists()
        .then(|| read_truth(&truth_path))
        .transpose()?;
    Ok(Recording {
        dir: dir.to_path_buf(),
        camera,
        present: [
            imu.is_some(),
            gps.is_some(),
            cal_path.exists(),
            truth.is_some(),
        ],
        model,
        model_path,
        frames,
        init,
        imu: imu.unwrap_or_default(),
        gps: gps.unwrap_or_default(),
        calibration,
        truth,
    })
}

/// Reference corners of a model without reference descriptors, found on the first frame
/// the thesis's way (§2.6): the strongest Harris corners, refined, back-projected onto the
/// model's faces with the first frame's pose, each with its upright SURF descriptor.
const REFERENCE_CORNERS: usize = 400;

/// What the pipeline follows: the model's own points when they carry reference
/// descriptors or SURF features (then with a [`Locator`] over them, so that frames are
/// localised from the image alone when tracking has nothing to start from); otherwise
/// corners of the first frame on the model's faces.
///
/// # Errors
/// A message naming the model file when the model has none of them.
pub fn vision_model(rec: &Recording, first: &ImageView<'_, u8>) -> Result<VisionModel, String> {
    let own = rec.model.model_points().map_err(|e| e.to_string())?;
    let has_features = rec.model.points.iter().any(|p| !p.features.is_empty());
    let locator = if has_features {
        let model = rec.model.locate_model().map_err(|e| e.to_string())?;
        let config = crate::model::locate_config(rec.model.feature_kind);
        Some(Locator::new(rec.camera, model, config).map_err(|e| e.to_string())?)
    } else {
        None
    };
    if locator.is_some() || own.iter().any(|p| p.descriptor.is_some()) {
        return Ok(VisionModel {
            points: own,
            locator,
            shared_points: true,
        });
    }
    model_points_on_faces(rec, first).map(VisionModel::from)
}

/// Reference corners of the first frame on the model's faces, with their descriptors.
fn model_points_on_faces(
    rec: &Recording,
    first: &ImageView<'_, u8>,
) -> Result<Vec<ModelPoint>, String> {
    if rec.model.faces.is_empty() {
        return Err(
            "the model has no reference descriptors, no SURF features and no faces to find \
                    corners on (build it with `relais model build`, or give a wireframe with faces)"
                .into(),
        );
    }
    let (w, h) = (first.width(), first.height());
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h)];
    let mut response = vec![0.0f32; w * h];
    harris_response(first, &HarrisConfig::default(), &mut scratch, &mut response)
        .map_err(|e| e.to_string())?;
    let view = ImageView::new(&response, w, h, w).map_err(|e| e.to_string())?;
    let corners = best_corners::<REFERENCE_CORNERS>(&view, None, 1e3).map_err(|e| e.to_string())?;
    let refined: Vec<Vector2<f64>> = corners
        .iter()
        .filter_map(|c| {
            refine_corner(first, c.x, c.y, &RefineConfig::default())
                .ok()
                .flatten()
        })
        .map(|(x, y)| Vector2::new(f64::from(x), f64::from(y)))
        .collect();
    let faces: Vec<Vec<Vector3<f64>>> = rec
        .model
        .faces
        .iter()
        .map(|f| f.iter().map(|p| Vector3::from(*p)).collect())
        .collect();
    let on_faces = points_on_faces(&rec.camera, &rec.init, &refined, &faces);
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    let ii = IntegralImage::compute(first, &mut table).map_err(|e| e.to_string())?;
    let settings = Settings::default();
    let points: Vec<ModelPoint> = refined
        .iter()
        .zip(on_faces)
        .filter_map(|(px, hit)| {
            let (p_w, face) = hit?;
            let k = Keypoint {
                x: px.x as f32,
                y: px.y as f32,
                scale: settings.descriptor_scale,
                angle: 0.0,
                response: 0.0,
                dark_blob: false,
            };
            Some(ModelPoint {
                p_w,
                plane: face,
                descriptor: Some(describe(&ii, &k)),
            })
        })
        .collect();
    if points.len() < 10 {
        return Err(format!(
            "only {} corners of the first frame lie on the model's faces at the init.json pose",
            points.len()
        ));
    }
    Ok(points)
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct Run {
    /// Frame times, s.
    pub times: Vec<f64>,
    /// The localizer's record per frame.
    pub records: Vec<FrameRecord>,
    /// The model points the tracker followed.
    pub points: Vec<ModelPoint>,
    /// What the MTi and GPS streams held.
    pub streams: Vec<crate::streams::StreamRow>,
}

/// Runs the localizer over a recording: the frames in order; the first frame's pose is
/// the user's alignment while the system initialises.
///
/// # Errors
/// A message naming the frame at fault.
pub fn run(rec: &Recording, settings: Settings, fsm: SupervisorConfig) -> Result<Run, String> {
    run_with_requests(rec, settings, fsm, &[], VisionMode::Points)
}

/// [`run`] with the user's requests for a new initialisation: at the first frame at or
/// after each time, the supervisor goes to initialisation (transitions (5)/(6)) and the
/// alignment given is offered until it leaves initialisation again. `vision`: what the
/// pose is estimated from while tracking (edges and hybrid need the model's wireframe).
///
/// # Errors
/// A message naming the frame or the model at fault.
pub fn run_with_requests(
    rec: &Recording,
    settings: Settings,
    fsm: SupervisorConfig,
    requests: &[(f64, Pose)],
    vision: VisionMode,
) -> Result<Run, String> {
    let first = files::read_frame_for(&rec.frames[0].0, &rec.camera).map_err(|e| e.to_string())?;
    let model = vision_model(rec, &first.view().map_err(|e| e.to_string())?)?;
    let points = model.points.clone();
    let cal = rec.calibration;
    let imu = ImuTrack::from_bytes(&rec.imu, cal.imu_clock_offset_s);
    let gps = gps_fixes(
        &rec.gps,
        &cal.lambert_to_w,
        cal.utc_start_s,
        cal.gps_latency_s,
    );
    let streams = vec![
        crate::streams::StreamRow::imu(!rec.imu.is_empty(), &imu),
        crate::streams::StreamRow::gps(&rec.gps, &gps),
    ];
    let mut localizer = Localizer::new(rec.camera, cal, model, imu, gps, settings, fsm)
        .map_err(|e| e.to_string())?;
    if vision != VisionMode::Points {
        let edges = EdgeVision::new(
            vision,
            rec.camera,
            &rec.model.wireframe,
            &rec.model.faces,
            TrackerConfig::default(),
        )
        .map_err(|e| format!("{}: {e}", rec.model_path.display()))?;
        localizer = localizer.with_edges(edges);
    }
    let mut records: Vec<FrameRecord> = Vec::with_capacity(rec.frames.len());
    let mut times = Vec::with_capacity(rec.frames.len());
    // init.json is the pose of the start: offered until the supervisor first leaves
    // initialisation, never again (the camera has moved since); a request's alignment
    // likewise.
    let mut alignment = Some(rec.init);
    let mut next = 0;
    for (path, t) in &rec.frames {
        let image = files::read_frame_for(path, &rec.camera).map_err(|e| e.to_string())?;
        while let Some((_, pose)) = requests.get(next).filter(|(tr, _)| *tr <= *t + 1e-9) {
            localizer.user_reinit(*t);
            alignment = Some(*pose);
            next += 1;
        }
        let record = localizer.process(*t, &image.pixels, alignment.as_ref());
        if record.output.state != relais_supply_fsm::State::Initialisation {
            alignment = None;
        }
        records.push(record);
        times.push(*t);
    }
    Ok(Run {
        times,
        records,
        points,
        streams,
    })
}

fn write(dir: &Path, name: &str, text: &str) -> Result<(), String> {
    std::fs::write(dir.join(name), text)
        .map_err(|e| format!("cannot write {}: {e}", dir.join(name).display()))
}

/// The truth pose at `t`, when the truth has one within 1 ms.
fn truth_at(truth: &[(f64, Pose)], t: f64) -> Option<Pose> {
    let i = truth.partition_point(|(s, _)| *s < t - 1e-3);
    truth
        .get(i)
        .filter(|(s, _)| (s - t).abs() <= 1e-3)
        .map(|(_, p)| *p)
}

/// Mean registration error of `pose` against `truth` over the model points seen in the
/// true view, pixels; and the camera-centre error, metres.
fn errors(camera: &Camera, points: &[ModelPoint], truth: &Pose, pose: &Pose) -> (f64, f64) {
    let (mut sum, mut n) = (0.0, 0usize);
    for p in points {
        let Ok(a) = camera.project(&truth.transform(&p.p_w)) else {
            continue;
        };
        if !camera.contains(&a) {
            continue;
        }
        let q = pose.transform(&p.p_w);
        sum += match camera.project(&q) {
            Ok(b) if q.z > 0.0 => (a - b).norm().min(1000.0),
            _ => 1000.0,
        };
        n += 1;
    }
    let reg = if n == 0 { f64::NAN } else { sum / n as f64 };
    (reg, (pose.camera_centre() - truth.camera_centre()).norm())
}

/// A frame with the model's wireframe drawn by `pose`, as PNG.
fn overlay(
    rec: &Recording,
    path: &Path,
    pose: &Pose,
    colour: [u8; 3],
    out: &Path,
) -> Result<(), String> {
    let image = files::read_frame_for(path, &rec.camera).map_err(|e| e.to_string())?;
    let (w, h) = (image.width, image.height);
    let mut rgb: Vec<u8> = image.pixels.iter().flat_map(|g| [*g, *g, *g]).collect();
    for seg in &rec.model.wireframe {
        let (a, b) = (
            pose.transform(&Vector3::from(seg[0])),
            pose.transform(&Vector3::from(seg[1])),
        );
        if a.z <= 0.0 || b.z <= 0.0 {
            continue;
        }
        if let (Ok(pa), Ok(pb)) = (rec.camera.project(&a), rec.camera.project(&b)) {
            crate::replay::draw_line(&mut rgb, w, h, (pa.x, pa.y), (pb.x, pb.y), colour);
        }
    }
    crate::replay::write_rgb_png(out, &rgb, w, h)
}

/// Writes a run's files into `out`: trajectory.csv, estimate.tum, events.csv,
/// timings.csv, report.md and a few frames with the wireframe; truth.tum and the error
/// columns only where the recording has a truth.
///
/// # Errors
/// A message naming the file that could not be written.
pub fn write_outputs(rec: &Recording, run: &Run, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let registration = write_tables(rec, run, out)?;
    let mut md = summary_md(rec, run, &registration);
    md += &write_plots(rec, run, out)?;
    md += &why_no_vision(run);
    md += &transitions_md(run);
    md += &frames_md(rec, run, out)?;
    write(out, "report.md", &md)
}

/// Registration errors against the truth, px: of the vision poses and of every output.
struct Registration {
    vision: Vec<f64>,
    all: Vec<f64>,
}

/// trajectory.csv, estimate.tum, events.csv, timings.csv and (with a truth) truth.tum.
fn write_tables(rec: &Recording, run: &Run, out: &Path) -> Result<Registration, String> {
    use relais_supply_fsm::Source;
    use std::fmt::Write as _;
    let mut traj = String::from(
        "t,x,y,z,qw,qx,qy,qz,source,state,vision_points,registration_px,position_m,vision,sigma_x_m,sigma_y_m,sigma_z_m,sigma_rot_deg\n",
    );
    let (mut est, mut truth_tum) = (String::new(), String::new());
    let mut timings = String::from(crate::replay::TIMINGS_HEADER);
    let mut events = String::from(crate::replay::EVENTS_HEADER);
    let (mut reg_vision, mut reg_all) = (Vec::new(), Vec::new());
    for (t, r) in run.times.iter().zip(&run.records) {
        let o = &r.output;
        let truth = rec.truth.as_deref().and_then(|tr| truth_at(tr, *t));
        if let Some(tp) = truth {
            truth_tum += &crate::replay::tum(*t, &tp);
        }
        match o.pose {
            Some(p) => {
                est += &crate::replay::tum(*t, &p);
                let (reg, pos) = truth.map_or((f64::NAN, f64::NAN), |tp| {
                    errors(&rec.camera, &run.points, &tp, &p)
                });
                if reg.is_finite() {
                    reg_all.push(reg);
                    if o.source == Source::Vision {
                        reg_vision.push(reg);
                    }
                }
                let _ = writeln!(
                    traj,
                    "{t:.3},{},{},{},{},{},{},\"{}\",{}",
                    crate::replay::pose_cells(&p),
                    o.source.name(),
                    o.state.name(),
                    r.vision_points,
                    cell(reg),
                    cell(pos),
                    vision_note(r),
                    crate::replay::sigma_cells(r.uncertainty.as_ref())
                );
            }
            None => {
                let _ = writeln!(
                    traj,
                    "{t:.3},,,,,,,,{},{},{},,,\"{}\",,,,",
                    o.source.name(),
                    o.state.name(),
                    r.vision_points,
                    vision_note(r)
                );
            }
        }
        timings += &crate::replay::timings_row(*t, r);
        events += &crate::replay::event_row(r);
    }
    write(out, "trajectory.csv", &traj)?;
    write(out, "estimate.tum", &est)?;
    write(out, "events.csv", &events)?;
    write(out, "timings.csv", &timings)?;
    if rec.truth.is_some() {
        write(out, "truth.tum", &truth_tum)?;
    }
    Ok(Registration {
        vision: reg_vision,
        all: reg_all,
    })
}

/// The report's head: what the recording holds, the outputs by source and state, the
/// registration error and the time per frame.
fn summary_md(rec: &Recording, run: &Run, registration: &Registration) -> String {
    use relais_supply_fsm::{Source, State};
    use std::fmt::Write as _;
    let (reg_vision, reg_all) = (&registration.vision, &registration.all);
    let n = run.records.len();
    let count =
        |pred: &dyn Fn(&FrameRecord) -> bool| run.records.iter().filter(|r| pred(r)).count();
    let vision = count(&|r| r.output.source == Source::Vision);
    let assist = count(&|r| r.output.source == Source::Assistance);
    let held = count(&|r| r.output.source == Source::Hold);
    let mut md = String::from("# relais run\n\n");
    let names = ["imu.mtb", "gps.nmea", "calibration.json", "truth.tum"];
    let present: Vec<&str> = names
        .iter()
        .zip(rec.present)
        .filter(|(_, p)| *p)
        .map(|(n, _)| *n)
        .collect();
    let absent: Vec<&str> = names
        .iter()
        .zip(rec.present)
        .filter(|(_, p)| !*p)
        .map(|(n, _)| *n)
        .collect();
    let _ = writeln!(
        md,
        "Recording `{}`: {n} frames over {:.1} s, {} model points followed. Present: {}; absent: {}.\n",
        rec.dir.display(),
        run.times.last().unwrap_or(&0.0) - run.times.first().unwrap_or(&0.0),
        run.points.len(),
        if present.is_empty() { "none".to_string() } else { present.join(", ") },
        if absent.is_empty() { "none".to_string() } else { absent.join(", ") }
    );
    let last = run.times.last().copied().unwrap_or(0.0);
    md += &crate::streams::streams_md(&run.streams, last);
    md += "\n";
    let _ = writeln!(md, "| output | frames | share |\n|---|---|---|");
    for (name, k) in [
        ("vision", vision),
        ("assistance", assist),
        ("held (the last pose, not a new one)", held),
        ("none", n - vision - assist - held),
    ] {
        let _ = writeln!(
            md,
            "| {name} | {k} | {:.1} % |",
            100.0 * k as f64 / n.max(1) as f64
        );
    }
    for state in [
        State::Initialisation,
        State::VisionDominant,
        State::AssistDominant,
        State::Reinitialisation,
    ] {
        let k = count(&|r| r.output.state == state);
        if k > 0 {
            let _ = writeln!(md, "\nFrames in state {}: {k}.", state.name());
        }
    }
    if rec.truth.is_some() {
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let _ = writeln!(
            md,
            "\nRegistration error against truth.tum (mean over the model points in view): vision {} px over {} frames, every output {} px over {} frames.",
            cell(mean(reg_vision)), reg_vision.len(), cell(mean(reg_all)), reg_all.len()
        );
    }
    let mean_ms = run.records.iter().map(|r| r.timings.total_ms).sum::<f64>() / n.max(1) as f64;
    let _ = writeln!(
        md,
        "\nPipeline time per frame: {mean_ms:.2} ms on average (timings.csv has every stage).\n"
    );
    md
}

/// The transitions table.
fn transitions_md(run: &Run) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    md += "## Transitions\n\n| t (s) | from | to | transition | reason |\n|---|---|---|---|---|\n";
    for r in &run.records {
        for tr in r.transitions() {
            let _ = writeln!(
                md,
                "| {:.2} | {} | {} | ({}) {} | {} |",
                tr.t,
                tr.from.name(),
                tr.to.name(),
                tr.transition.number(),
                tr.transition.name(),
                tr.rejection.map_or("", |x| x.name())
            );
        }
    }
    md
}

/// A few frames with the wireframe drawn with the output pose, and their section.
fn frames_md(rec: &Recording, run: &Run, out: &Path) -> Result<String, String> {
    use relais_supply_fsm::Source;
    use std::fmt::Write as _;
    let n = run.records.len();
    let mut md = String::new();
    md += "\n## Frames\n\nWireframe drawn with the output pose: red from vision, magenta from the assistance.\n\n";
    let picks: Vec<usize> = if n <= 4 {
        (0..n).collect()
    } else {
        vec![0, n / 3, 2 * n / 3, n - 1]
    };
    for k in picks {
        let Some(p) = run.records[k].output.pose else {
            let _ = writeln!(md, "Frame {k} (t = {:.2} s): no pose.\n", run.times[k]);
            continue;
        };
        let colour = if run.records[k].output.source == Source::Vision {
            [255, 0, 0]
        } else {
            [255, 0, 255]
        };
        let name = format!("frame_{k:04}.png");
        overlay(rec, &rec.frames[k].0, &p, colour, &out.join(&name))?;
        let _ = writeln!(
            md,
            "Frame {k} (t = {:.2} s, {}):\n\n![frame {k}]({name})\n",
            run.times[k],
            run.records[k].output.source.name()
        );
    }
    Ok(md)
}

/// What vision did in a frame, for `trajectory.csv`'s `vision` column: `accepted`,
/// `located (N inliers)`, `rejected: REASON` (with the locator's own reason when it ran
/// and found none), or `not tried (STATE)`.
fn vision_note(r: &FrameRecord) -> String {
    use relais_localizer::Relocation;
    use relais_supply_fsm::Source;
    let located = match r.relocation {
        Some(Relocation::Located { inliers }) => Some(inliers),
        _ => None,
    };
    let locate_why = match r.relocation {
        Some(Relocation::NoPose(why)) => format!("; locate: no pose: {why}"),
        _ => String::new(),
    };
    let note = match (r.output.source, located, r.output.rejection) {
        (Source::Vision, Some(k), _) => format!("located ({k} inliers)"),
        (Source::Vision, None, _) => "accepted".to_string(),
        (_, _, Some(rej)) => format!("rejected: {}{locate_why}", rej.name()),
        _ if r.relocation.is_some() => format!("no pose{locate_why}"),
        _ => format!("not tried ({})", r.output.state.name()),
    };
    note.replace('"', "'")
}

/// The run's plots (vision points per frame; with a truth, the registration and position
/// errors; the camera centres from above), written into `out`; returns the report's
/// section showing them.
fn write_plots(rec: &Recording, run: &Run, out: &Path) -> Result<String, String> {
    use crate::replay::{plot, top_view, Series};
    use relais_supply_fsm::{Source, State};
    let t0 = run.times.first().copied().unwrap_or(0.0);
    let end = run.times.last().map_or(1.0, |t| t - t0 + 1e-3);
    let states: Vec<(f64, State)> = run
        .times
        .iter()
        .zip(&run.records)
        .map(|(t, r)| (t - t0, r.output.state))
        .chain(core::iter::once((end, State::Initialisation)))
        .collect();
    let points: Vec<(f64, f64)> = run
        .times
        .iter()
        .zip(&run.records)
        .map(|(t, r)| (t - t0, r.vision_points as f64))
        .collect();
    let most = points.iter().map(|p| p.1).fold(10.0, f64::max);
    write(
        out,
        "vision_points.svg",
        &plot(
            "Points of the vision pose (tracked, matched or located)",
            "points",
            most,
            &states,
            &[("vision points", "#0050c0", points)],
        ),
    )?;
    let mut md = String::from(
        "## Plots\n\nStates shaded: grey initialisation, blue vision, pink assistance, yellow re-initialisation.\n\n![vision points](vision_points.svg)\n\n",
    );
    let centre = |p: &Pose| (p.camera_centre().x, p.camera_centre().y);
    let by = |src: Source| -> Vec<(f64, f64)> {
        run.records
            .iter()
            .filter(|r| r.output.source == src)
            .filter_map(|r| r.output.pose.as_ref().map(centre))
            .collect()
    };
    let mut series: Vec<Series<'_>> = vec![
        ("vision", "#c00000", by(Source::Vision)),
        ("assistance", "#c000c0", by(Source::Assistance)),
        ("held", "#909090", by(Source::Hold)),
    ];
    if let Some(truth) = rec.truth.as_deref() {
        let errors: Vec<(f64, (f64, f64))> = run
            .times
            .iter()
            .zip(&run.records)
            .map(|(t, r)| {
                let e = match (truth_at(truth, *t), r.output.pose) {
                    (Some(tp), Some(p)) => errors(&rec.camera, &run.points, &tp, &p),
                    _ => (f64::NAN, f64::NAN),
                };
                (t - t0, e)
            })
            .collect();
        let reg: Vec<(f64, f64)> = errors.iter().map(|(t, e)| (*t, e.0)).collect();
        let pos: Vec<(f64, f64)> = errors.iter().map(|(t, e)| (*t, e.1)).collect();
        let top = |v: &[(f64, f64)], floor: f64| {
            v.iter()
                .map(|p| p.1)
                .filter(|x| x.is_finite())
                .fold(floor, f64::max)
        };
        write(
            out,
            "registration.svg",
            &plot(
                "Registration error against truth.tum (mean over the model points in view)",
                "px",
                top(&reg, 5.0).min(100.0),
                &states,
                &[("output", "#c00000", reg)],
            ),
        )?;
        write(
            out,
            "position.svg",
            &plot(
                "Camera position error against truth.tum",
                "m",
                top(&pos, 0.5).min(20.0),
                &states,
                &[("output", "#c00000", pos)],
            ),
        )?;
        md += "![registration](registration.svg)\n\n![position](position.svg)\n\n";
        let truth_xy: Vec<(f64, f64)> = run
            .times
            .iter()
            .filter_map(|t| truth_at(truth, *t).as_ref().map(centre))
            .collect();
        series.insert(0, ("truth", "#000000", truth_xy));
    }
    let footprint: Vec<[[f64; 3]; 2]> = rec.model.wireframe.clone();
    write(out, "top_view.svg", &top_view(&footprint, &series))?;
    md += "![top view](top_view.svg)\n\n";
    Ok(md)
}

/// The report's table of the frames without a vision pose, by reason.
fn why_no_vision(run: &Run) -> String {
    use relais_supply_fsm::Source;
    use std::fmt::Write as _;
    let mut reasons: Vec<(String, usize)> = Vec::new();
    for r in run
        .records
        .iter()
        .filter(|r| r.output.source != Source::Vision)
    {
        // The reason without its numbers, so that alike frames count together.
        let note: String = vision_note(r)
            .split(|c: char| c.is_ascii_digit())
            .next()
            .unwrap_or_default()
            .trim_end_matches(['(', ' ', '.'])
            .to_string();
        match reasons.iter_mut().find(|(n, _)| *n == note) {
            Some((_, k)) => *k += 1,
            None => reasons.push((note, 1)),
        }
    }
    if reasons.is_empty() {
        return "Every frame has a vision pose.\n\n".into();
    }
    let mut md = String::from(
        "## Frames without a vision pose\n\nBy reason (trajectory.csv's `vision` column has each frame's in full):\n\n| reason | frames |\n|---|---|\n",
    );
    for (note, k) in reasons {
        let _ = writeln!(md, "| {note} | {k} |");
    }
    md + "\n"
}

/// Writes a simulated scenario as a recording (`relais sim export`): the first
/// `duration_s` seconds of frames rendered to PNG with `frames.csv`, `camera.json`,
/// `model.json`, `init.json` (the scripted user's alignment of the first frame),
/// `imu.mtb`, `gps.nmea`, `calibration.json` and `truth.tum`.
///
/// # Errors
/// A message naming the file that could not be written.
pub fn export(
    files: &relais_sim::ScenarioFiles,
    dir: &Path,
    duration_s: Option<f64>,
) -> Result<usize, String> {
    use std::fmt::Write as _;
    let s = &files.scenario;
    let n = match duration_s {
        Some(d) => ((d * s.fps).floor() as usize).min(s.frame_count()),
        None => s.frame_count(),
    };
    if n == 0 {
        return Err("the export would hold no frame".into());
    }
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .map_err(|e| format!("cannot create {}: {e}", frames_dir.display()))?;
    let mut world = relais_sim::World::new(s.clone()).map_err(|e| e.to_string())?;
    let [w, h] = s.camera.size;
    let (w, h) = (w as usize, h as usize);
    let mut image = vec![0u8; w * h];
    let mut csv = String::from("file,t\n");
    let mut truth = String::new();
    for k in 0..n {
        world.render(k, &mut image);
        let name = format!("{k:04}.png");
        let view = ImageView::new(&image, w, h, w).map_err(|e| e.to_string())?;
        relais_features::io::write_image(&frames_dir.join(&name), &view)
            .map_err(|e| format!("cannot write {}: {e}", frames_dir.join(&name).display()))?;
        let t = s.frame_time(k);
        let _ = writeln!(csv, "{name},{t}");
        truth += &crate::replay::tum(t, &files.truth[k]);
    }
    let c = &s.camera;
    let camera = serde_json::json!({"K": c.k, "distortion": c.distortion, "size": c.size});
    let init = files::pose_json(&s.init.apply(&files.truth[0]));
    let init = serde_json::json!({"R": init["R"], "t": init["t"]});
    let cal = &s.calibration;
    let estimated = |name: &str| {
        format!(
            "scenario.json: calibration.{name} is \"estimate\"; a recording's calibration.json \
             holds values (the calibration in the loop runs in `relais replay`)"
        )
    };
    let given = |name: &str, v: Option<serde_json::Value>| v.ok_or_else(|| estimated(name));
    let q = cal.r_ci.given().ok_or_else(|| estimated("r_ci"))?;
    let r_ci = relais_sim::quat(*q).to_rotation_matrix();
    let rows: Vec<[f64; 3]> = (0..3)
        .map(|i| [r_ci[(i, 0)], r_ci[(i, 1)], r_ci[(i, 2)]])
        .collect();
    let json = |v: &relais_sim::Estimable<_>| v.given().map(|x: &f64| serde_json::json!(x));
    let calibration = serde_json::json!({
        "R_CI": rows,
        "r_gw_deg": given("r_gw_deg", json(&cal.r_gw_deg))?,
        "lambert_to_w": given("lambert_to_w", cal.lambert_to_w.given().map(|l| serde_json::json!(l)))?,
        "eye_height_m": cal.eye_height_m,
        "imu_clock_offset_s": given("imu_clock_offset_s", json(&cal.imu_clock_offset_s))?,
        "gps_latency_s": given("gps_latency_s", json(&cal.gps_latency_s))?,
        "utc_start_s": cal.utc_start_s,
    });
    let model = serde_json::to_string_pretty(&files.model).map_err(|e| e.to_string())?;
    for (name, text) in [
        ("frames.csv", csv),
        ("camera.json", camera.to_string()),
        ("init.json", init.to_string()),
        ("calibration.json", calibration.to_string()),
        ("model.json", model),
        ("truth.tum", truth),
    ] {
        write(dir, name, &text)?;
    }
    std::fs::write(dir.join("imu.mtb"), &files.imu)
        .map_err(|e| format!("cannot write imu.mtb: {e}"))?;
    std::fs::write(dir.join("gps.nmea"), &files.gps)
        .map_err(|e| format!("cannot write gps.nmea: {e}"))?;
    Ok(n)
}
