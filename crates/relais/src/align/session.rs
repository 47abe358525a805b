//! What `relais align` works on: a recording folder's camera, model and one frame, and the
//! pose the page starts from.

use crate::files;
use nalgebra::{Rotation3, Vector3};
use relais_camera_model::Camera;
use relais_features::io::GrayImage;
use relais_localizer::locate::Locator;
use relais_localizer::model_file::ModelFile;
use relais_pose_oi::Pose;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Vertices closer than this are one (segments and faces share corners), metres.
const SAME_VERTEX_M: f64 = 1e-9;

/// Where the page's first pose comes from.
#[derive(Debug, Clone)]
pub enum StartPose {
    /// The folder's `init.json`.
    InitJson(Pose),
    /// No usable `init.json`: a pose with the model in front of the camera, and why.
    Front(Pose, String),
}

impl StartPose {
    /// The pose.
    pub fn pose(&self) -> &Pose {
        match self {
            StartPose::InitJson(p) | StartPose::Front(p, _) => p,
        }
    }
}

/// A recording folder opened for alignment.
#[derive(Debug)]
pub struct Session {
    /// The folder; `init.json` is written here.
    pub dir: PathBuf,
    /// The camera (`camera.json`).
    pub camera: Camera,
    /// The model (`model.json` or `model.cao`).
    pub model: ModelFile,
    /// The frame aligned on.
    pub frame: GrayImage,
    /// Its file.
    pub frame_path: PathBuf,
    /// The page's first pose.
    pub start: StartPose,
    /// The model's clickable vertices, W m: the wireframe's corners, or the model's
    /// points when it has no wireframe.
    pub vertices: Vec<Vector3<f64>>,
    /// The wireframe's edges, as indices into `vertices`.
    pub edges: Vec<[usize; 2]>,
    /// The localiser over the model's features, when it has some (refinement by matching).
    pub(super) locator: Option<Locator>,
    frame_png: Vec<u8>,
}

impl Session {
    /// Opens `dir` (camera.json, model.json or model.cao, frames.csv, optional init.json).
    /// `frame`: the frame to align on (a path, or a name under `DIR/frames`); without it
    /// the first of frames.csv, or without frames.csv the first image of `DIR/frames` by
    /// name.
    ///
    /// # Errors
    /// A message naming the file and field at fault.
    pub fn open(dir: &Path, frame: Option<&Path>) -> Result<Session, String> {
        if !dir.is_dir() {
            return Err(format!("{}: not a folder", dir.display()));
        }
        let camera = files::read_camera(&dir.join("camera.json")).map_err(|e| e.to_string())?;
        let model_path = ["model.json", "model.cao"]
            .iter()
            .map(|n| dir.join(n))
            .find(|p| p.exists())
            .ok_or_else(|| format!("{}: no model.json or model.cao", dir.display()))?;
        let model = files::read_model(&model_path).map_err(|e| e.to_string())?;
        let frame_path = match frame {
            Some(f) if f.exists() => f.to_path_buf(),
            Some(f) if dir.join("frames").join(f).exists() => dir.join("frames").join(f),
            Some(f) => return Err(format!("{}: no such frame", f.display())),
            None if dir.join("frames.csv").exists() => {
                crate::recording::read_frames(dir)?.remove(0).0
            }
            None => first_image(&dir.join("frames")).ok_or_else(|| {
                format!(
                    "{}: no frames.csv and no image in frames/; give --frame FILE",
                    dir.display()
                )
            })?,
        };
        let frame_image = files::read_frame_for(&frame_path, &camera).map_err(|e| e.to_string())?;
        let (vertices, edges) = wireframe_graph(&model);
        if vertices.is_empty() {
            return Err(format!(
                "{}: the model has no wireframe and no points to align",
                model_path.display()
            ));
        }
        let locator = model_locator(&model, &model_path, camera)?;
        let start = start_pose(dir, &camera, &model, &vertices);
        let frame_png = encode_png(&frame_image)?;
        Ok(Session {
            dir: dir.to_path_buf(),
            camera,
            model,
            frame: frame_image,
            frame_path,
            start,
            vertices,
            edges,
            locator,
            frame_png,
        })
    }

    /// The frame as a grey PNG.
    pub fn frame_png(&self) -> &[u8] {
        &self.frame_png
    }

    /// How "refine" refines: `"features"` (matching the model's reference descriptors),
    /// `"edges"` (the wireframe's moving edges), or `None` when the model has neither.
    pub fn refine_kind(&self) -> Option<&'static str> {
        if self.locator.is_some() {
            Some("features")
        } else if !self.model.wireframe.is_empty() || !self.model.faces.is_empty() {
            Some("edges")
        } else {
            None
        }
    }

    /// `GET /api/model`: camera, vertices, edges, the starting pose and where it came from.
    pub fn model_json(&self) -> Value {
        let k = self.camera.intrinsics();
        let (source, note) = match &self.start {
            StartPose::InitJson(_) => ("init.json", String::new()),
            StartPose::Front(_, why) => ("front", why.clone()),
        };
        json!({
            "camera": {
                "K": [k.fx, k.fy, k.cx, k.cy],
                "skew": k.skew,
                "dist": self.camera.distortion().coefficients(),
                "width": self.camera.width(),
                "height": self.camera.height(),
            },
            "frame": self.frame_path.display().to_string(),
            "vertices": self.vertices.iter().map(|v| [v.x, v.y, v.z]).collect::<Vec<_>>(),
            "edges": self.edges,
            "vertex_kind": if self.edges.is_empty() { "points" } else { "wireframe" },
            "pose": pose_json(self.start.pose()),
            "pose_source": source,
            "pose_note": note,
            "refine": self.refine_kind(),
            "init_json": self.dir.join("init.json").display().to_string(),
        })
    }
}

/// The first PNG, JPEG or PGM file of `dir` by name.
fn first_image(dir: &Path) -> Option<PathBuf> {
    let mut images: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                ["png", "jpg", "jpeg", "pgm"].contains(&e.to_ascii_lowercase().as_str())
            })
        })
        .collect();
    images.sort();
    images.into_iter().next()
}

/// `{"R": rows, "t": [..]}`, the pose as `relais pose solve` and `init.json` write it.
pub fn pose_json(pose: &Pose) -> Value {
    let r = pose.r_cw.matrix();
    json!({
        "R": (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect::<Vec<_>>(),
        "t": [pose.t_cw.x, pose.t_cw.y, pose.t_cw.z],
    })
}

fn model_locator(
    model: &ModelFile,
    path: &Path,
    camera: Camera,
) -> Result<Option<Locator>, String> {
    if !model.points.iter().any(|p| !p.features.is_empty()) {
        return Ok(None);
    }
    let located = model
        .locate_model()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let config = crate::model::locate_config(model.feature_kind);
    Locator::new(camera, located, config)
        .map(Some)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The wireframe's corners (segments' ends and faces' corners, shared ones merged) and its
/// edges; the model's points and no edge when there is no wireframe.
fn wireframe_graph(model: &ModelFile) -> (Vec<Vector3<f64>>, Vec<[usize; 2]>) {
    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    let mut edges: Vec<[usize; 2]> = Vec::new();
    let index = |p: &[f64; 3], vertices: &mut Vec<Vector3<f64>>| {
        let p = Vector3::from(*p);
        match vertices
            .iter()
            .position(|v| (v - p).norm() <= SAME_VERTEX_M)
        {
            Some(i) => i,
            None => {
                vertices.push(p);
                vertices.len() - 1
            }
        }
    };
    let add = |a: usize, b: usize, edges: &mut Vec<[usize; 2]>| {
        let e = [a.min(b), a.max(b)];
        if a != b && !edges.contains(&e) {
            edges.push(e);
        }
    };
    for [a, b] in &model.wireframe {
        let (i, j) = (index(a, &mut vertices), index(b, &mut vertices));
        add(i, j, &mut edges);
    }
    for face in &model.faces {
        let ids: Vec<usize> = face.iter().map(|p| index(p, &mut vertices)).collect();
        for (k, &i) in ids.iter().enumerate() {
            add(i, ids[(k + 1) % ids.len()], &mut edges);
        }
    }
    if vertices.is_empty() {
        vertices = model.points.iter().map(|p| Vector3::from(p.p_w)).collect();
    }
    (vertices, edges)
}

/// `init.json` when it reads, else [`front_pose`] with why.
fn start_pose(
    dir: &Path,
    camera: &Camera,
    model: &ModelFile,
    vertices: &[Vector3<f64>],
) -> StartPose {
    let path = dir.join("init.json");
    if path.exists() {
        match files::read_init(&path, camera) {
            Ok(p) => return StartPose::InitJson(p),
            Err(e) => {
                return StartPose::Front(
                    front_pose(camera, model, vertices),
                    format!("{e}; starting with the model in front of the camera"),
                )
            }
        }
    }
    StartPose::Front(
        front_pose(camera, model, vertices),
        "no init.json: starting with the model in front of the camera".into(),
    )
}

/// A pose that shows the whole model: the camera on the outward normal of the model's
/// largest face (or on the world's −Y axis without faces), looking at the vertices'
/// centroid from the distance at which their radius fills 40 % of the image width. The
/// world's up is taken as +Z, or +Y when the view is along Z.
fn front_pose(camera: &Camera, model: &ModelFile, vertices: &[Vector3<f64>]) -> Pose {
    let n = vertices.len().max(1) as f64;
    let centre = vertices.iter().fold(Vector3::zeros(), |s, v| s + v) / n;
    let radius = vertices
        .iter()
        .map(|v| (v - centre).norm())
        .fold(0.0, f64::max)
        .max(1e-3);
    let outward = largest_face_normal(model, &centre).unwrap_or(-Vector3::y());
    let fx = camera.intrinsics().fx;
    let distance = radius * fx / (0.4 * f64::from(camera.width()));
    let eye = centre + outward * distance.max(2.0 * radius);
    let forward = (centre - eye).normalize();
    let up = if forward.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::y()
    };
    let right = forward.cross(&up).normalize();
    let down = forward.cross(&right);
    // Rows of R_CW are the camera's axes in W: x right, y down, z forward.
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        right.transpose(),
        down.transpose(),
        forward.transpose(),
    ]));
    Pose::new(r, -(r * eye))
}

/// The unit normal of the model's largest face, pointing away from `centre`.
fn largest_face_normal(model: &ModelFile, centre: &Vector3<f64>) -> Option<Vector3<f64>> {
    let (area, normal, face_centre) = model
        .faces
        .iter()
        .filter(|f| f.len() >= 3)
        .map(|f| {
            let p: Vec<Vector3<f64>> = f.iter().map(|q| Vector3::from(*q)).collect();
            let c = p.iter().fold(Vector3::zeros(), |s, v| s + v) / p.len() as f64;
            // Newell's sum: twice the area along the normal.
            let mut s = Vector3::zeros();
            for (k, a) in p.iter().enumerate() {
                s += a.cross(&p[(k + 1) % p.len()]);
            }
            (s.norm(), s, c)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))?;
    if !(area > 0.0) {
        return None;
    }
    let n = normal / area;
    Some(if n.dot(&(face_centre - centre)) < 0.0 {
        -n
    } else {
        n
    })
}

fn encode_png(image: &GrayImage) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, image.width as u32, image.height as u32);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| format!("cannot encode the frame: {e}"))?;
    writer
        .write_image_data(&image.pixels)
        .map_err(|e| format!("cannot encode the frame: {e}"))?;
    writer
        .finish()
        .map_err(|e| format!("cannot encode the frame: {e}"))?;
    Ok(out)
}
