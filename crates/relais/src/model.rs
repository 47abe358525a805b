//! `relais model build` and `relais locate` as functions: models from posed views, poses of
//! single images against them.

use crate::files::{self, pose_json, FileError};
use relais_camera_model::Camera;
use relais_features::io::GrayImage;
use relais_localizer::locate::{LocateConfig, LocateError, Located, Locator, Prior};
use relais_localizer::model_build::{build_from_faces, build_from_views, BuildConfig, PosedView};
use relais_localizer::model_file::{FeatureKind, ModelFile};
use relais_pose_oi::Pose;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A built model and what went into it.
#[derive(Debug, Clone)]
pub struct Built {
    /// The model.
    pub model: ModelFile,
    /// Views used.
    pub views: usize,
    /// How the points were found: `"triangulated"` or `"faces"`.
    pub method: &'static str,
}

/// The detector settings of a feature kind.
pub fn build_config(kind: FeatureKind) -> BuildConfig {
    let mut config = BuildConfig::default();
    config.features.surf = config
        .features
        .surf
        .with_upright(kind == FeatureKind::SurfUpright);
    config
}

/// The localisation settings for a model's feature kind.
pub fn locate_config(kind: FeatureKind) -> LocateConfig {
    let mut config = LocateConfig::default();
    config.features.surf = config
        .features
        .surf
        .with_upright(kind == FeatureKind::SurfUpright);
    config
}

fn posed_views(
    camera: &Camera,
    views: &[(PathBuf, PathBuf)],
) -> Result<Vec<(GrayImage, Pose)>, FileError> {
    views
        .iter()
        .map(|(image, pose)| {
            Ok((
                files::read_frame_for(image, camera)?,
                files::read_pose(pose)?,
            ))
        })
        .collect()
}

/// Builds a model (`relais model build`): triangulated from two or more posed views, or
/// from one posed view and the planar faces of `wireframe`; the wireframe's segments and
/// faces are carried into the model.
///
/// # Errors
/// A message naming the file and field at fault.
pub fn build(
    camera_path: &Path,
    views: &[(PathBuf, PathBuf)],
    wireframe: Option<&Path>,
    kind: FeatureKind,
) -> Result<Built, String> {
    let camera = files::read_camera(camera_path).map_err(|e| e.to_string())?;
    let loaded = posed_views(&camera, views).map_err(|e| e.to_string())?;
    let frame = wireframe
        .map(files::read_model)
        .transpose()
        .map_err(|e| e.to_string())?;
    let posed: Vec<PosedView<'_>> = loaded
        .iter()
        .map(|(image, pose)| {
            Ok(PosedView {
                image: image.view().map_err(|e| e.to_string())?,
                pose: *pose,
            })
        })
        .collect::<Result<_, String>>()?;
    let config = build_config(kind);
    let (points, method) = match posed.len() {
        0 => return Err("give at least one --view IMG --pose POSE".into()),
        1 => {
            let faces: Vec<Vec<nalgebra::Vector3<f64>>> = frame
                .as_ref()
                .map(|m| {
                    m.faces
                        .iter()
                        .map(|f| f.iter().map(|p| nalgebra::Vector3::from(*p)).collect())
                        .collect()
                })
                .unwrap_or_default();
            if faces.is_empty() {
                return Err("one view needs --wireframe with planar faces (a .cao model, or a model.json with \"faces\"); or give two views or more".into());
            }
            let points =
                build_from_faces(&camera, &posed[0], &faces, &config).map_err(|e| e.to_string())?;
            (points, "faces")
        }
        _ => (
            build_from_views(&camera, &posed, &config).map_err(|e| e.to_string())?,
            "triangulated",
        ),
    };
    if points.is_empty() {
        return Err("no model point: the views share no feature that passes the checks (are the poses right, and do the views overlap?)".into());
    }
    let mut model = ModelFile::from_built(&points, kind);
    if let Some(f) = frame {
        model.wireframe = f.wireframe;
        model.faces = f.faces;
    }
    Ok(Built {
        model,
        views: posed.len(),
        method,
    })
}

/// A prior for `locate`: its pose file and σ as `"M,DEG"`.
///
/// # Errors
/// A message naming the file or option.
pub fn prior(pose: &Path, sigma: Option<&str>) -> Result<Prior, String> {
    let pose = files::read_pose(pose).map_err(|e| e.to_string())?;
    let text = sigma.ok_or("--prior needs --prior-sigma M,DEG (metres, degrees)")?;
    let v: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--prior-sigma: `{text}` is not M,DEG"))?;
    match v[..] {
        [m, d] if m >= 0.0 && d >= 0.0 && m.is_finite() && d.is_finite() => Ok(Prior {
            pose,
            sigma_m: m,
            sigma_deg: d,
        }),
        _ => Err(format!(
            "--prior-sigma: `{text}` must be two non-negative numbers M,DEG"
        )),
    }
}

/// What `locate` found: the pose JSON, or why there is none.
#[derive(Debug)]
pub enum LocateOutcome {
    /// The pose, as JSON.
    Pose(Value),
    /// No conclusive pose, with the reason.
    NoPose(String),
}

/// The JSON of a located image: the pose (`R`, `t`, `R_CW`, `C`), its support and inliers.
pub fn located_json(l: &Located) -> Value {
    let mut m = pose_json(&l.pose);
    m.insert("inliers".into(), json!(l.inliers.len()));
    m.insert("rms_px".into(), json!(l.rms_px));
    m.insert("iterations".into(), json!(l.iterations));
    m.insert("matches".into(), json!(l.matches));
    m.insert("first_inliers".into(), json!(l.first_inliers));
    m.insert("runner_up".into(), json!(l.runner_up));
    m.insert("spread".into(), json!(l.spread));
    m.insert(
        "inlier_points".into(),
        json!(l
            .inliers
            .iter()
            .map(|(i, p)| json!([i, p.x, p.y]))
            .collect::<Vec<_>>()),
    );
    Value::Object(m)
}

/// A model ready to locate images against, with its camera.
#[derive(Debug)]
pub struct LocateSetup {
    /// The camera.
    pub camera: Camera,
    /// The locator.
    pub locator: Locator,
}

/// Reads the camera and model of `relais locate`.
///
/// # Errors
/// A message naming the file and field at fault.
pub fn locate_setup(camera_path: &Path, model_path: &Path) -> Result<LocateSetup, String> {
    let camera = files::read_camera(camera_path).map_err(|e| e.to_string())?;
    let model = files::read_model(model_path).map_err(|e| e.to_string())?;
    let locate_model = model
        .locate_model()
        .map_err(|e| format!("{}: {e}", model_path.display()))?;
    let locator = Locator::new(camera, locate_model, locate_config(model.feature_kind))
        .map_err(|e| format!("{}: {e}", model_path.display()))?;
    Ok(LocateSetup { camera, locator })
}

/// Locates one image (`relais locate`); the JSON carries `time_ms`, the localisation's
/// time without the file's decoding.
///
/// # Errors
/// A message naming the file at fault (bad input, not "no pose").
pub fn locate(
    setup: &LocateSetup,
    image: &Path,
    prior: Option<&Prior>,
) -> Result<LocateOutcome, String> {
    let frame = files::read_frame_for(image, &setup.camera).map_err(|e| e.to_string())?;
    let view = frame.view().map_err(|e| e.to_string())?;
    let start = std::time::Instant::now();
    let result = setup.locator.locate(&view, prior);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    match result {
        Ok(l) => {
            let mut v = located_json(&l);
            v["time_ms"] = json!(ms);
            Ok(LocateOutcome::Pose(v))
        }
        Err(LocateError::NoPose(why)) => Ok(LocateOutcome::NoPose(why.to_string())),
        Err(e) => Err(format!("{}: {e}", image.display())),
    }
}
