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
        let (camera, model, model_path) = crate::recording::read_camera_and_model(dir)?;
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
        let start = files::read_init(&dir.join("init.json"), &camera);
        let start = dir.join("init.json").exists().then_some(start);
        Session::from_parts(dir, camera, model, frame_path, frame_image, start)
            .map_err(|e| format!("{}: {e}", model_path.display()))
    }

    /// A session from what is already loaded: `start` is the read `init.json` (or why it
    /// did not read), `None` when there is none. `dir` is where `/api/save` writes.
    ///
    /// # Errors
    /// The model has nothing to align (no wireframe, no points), its features do not make
    /// a locator, or the frame is not the camera's size.
    pub fn from_parts(
        dir: &Path,
        camera: Camera,
        model: ModelFile,
        frame_path: PathBuf,
        frame: GrayImage,
        start: Option<Result<Pose, files::FileError>>,
    ) -> Result<Session, String> {
        if (frame.width, frame.height) != (camera.width() as usize, camera.height() as usize)
            || frame.pixels.len() != frame.width * frame.height
        {
            return Err(format!(
                "the frame is {} × {}, the camera {} × {}",
                frame.width,
                frame.height,
                camera.width(),
                camera.height()
            ));
        }
        let (vertices, edges) = wireframe_graph(&model);
        if vertices.is_empty() {
            return Err("the model has no wireframe and no points to align".into());
        }
        let locator = model_locator(&model, camera)?;
        let start = start_pose(start, &camera, &model, &vertices);
        let frame_png = encode_png(&frame)?;
        Ok(Session {
            dir: dir.to_path_buf(),
            camera,
            model,
            frame,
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

fn model_locator(model: &ModelFile, camera: Camera) -> Result<Option<Locator>, String> {
    if !model.points.iter().any(|p| !p.features.is_empty()) {
        return Ok(None);
    }
    let located = model.locate_model().map_err(|e| e.to_string())?;
    let config = crate::model::locate_config(model.feature_kind);
    Locator::new(camera, located, config)
        .map(Some)
        .map_err(|e| e.to_string())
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

/// `init.json` when it read, else [`front_pose`] with why.
fn start_pose(
    init: Option<Result<Pose, files::FileError>>,
    camera: &Camera,
    model: &ModelFile,
    vertices: &[Vector3<f64>],
) -> StartPose {
    let why = match init {
        Some(Ok(p)) => return StartPose::InitJson(p),
        Some(Err(e)) => format!("{e}; starting with the model in front of the camera"),
        None => "no init.json: starting with the model in front of the camera".into(),
    };
    StartPose::Front(front_pose(camera, model, vertices), why)
}

/// A pose that shows the model: the camera on the outward normal of the model's largest
/// face, or without faces on the normal of the vertices' best-fitting plane (a façade's
/// points; the side is arbitrary), or on the world's −Y axis when they fit no plane;
/// looking at the vertices' median from the distance at which 80 % of them lie within 40 %
/// of the image width (a few stray triangulated points do not shrink the model to a dot).
/// The world's up is taken as +Z, or +Y when the view is along Z; the user turns it from
/// there.
fn front_pose(camera: &Camera, model: &ModelFile, vertices: &[Vector3<f64>]) -> Pose {
    let centre = Vector3::from_fn(|i, _| median(vertices.iter().map(|v| v[i]).collect()));
    let mut distances: Vec<f64> = vertices.iter().map(|v| (v - centre).norm()).collect();
    distances.sort_by(f64::total_cmp);
    let radius = distances
        .get((distances.len() * 4) / 5)
        .copied()
        .unwrap_or(0.0)
        .max(1e-3);
    let outward = largest_face_normal(model, &centre)
        .or_else(|| plane_normal(vertices, &centre))
        .unwrap_or(-Vector3::y());
    let fx = camera.intrinsics().fx;
    let distance = (radius * fx / (0.4 * f64::from(camera.width()))).max(2.0 * radius);
    let eye = centre + outward * distance;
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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// The normal of the points' best-fitting plane (least principal axis), when their spread
/// across it is under half the spread along the plane's shorter axis; oriented towards −Y.
fn plane_normal(vertices: &[Vector3<f64>], centre: &Vector3<f64>) -> Option<Vector3<f64>> {
    if vertices.len() < 3 {
        return None;
    }
    let scatter = vertices.iter().fold(nalgebra::Matrix3::zeros(), |s, v| {
        let d = v - centre;
        s + d * d.transpose()
    });
    let eigen = scatter.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let (least, middle) = (eigen.eigenvalues[order[0]], eigen.eigenvalues[order[1]]);
    if !(least < 0.25 * middle) {
        return None;
    }
    let n = eigen.eigenvectors.column(order[0]).into_owned();
    Some(if n.y > 0.0 { -n } else { n })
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
