//! The files a user writes (docs/recording.md): `camera.json`, poses, frames, models. Every
//! error names the file and, inside it, the field.

use nalgebra::{Matrix3, Rotation3, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_features::io::{read_image_8bit, GrayImage, IoError};
use relais_localizer::model_file::ModelFile;
use relais_pose_oi::Pose;
use serde_json::{Map, Value};
use std::fmt;
use std::path::{Path, PathBuf};

pub mod cao;

/// A file that could not be used: which, where in it, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileError {
    /// The file.
    pub path: PathBuf,
    /// The field (a JSON key path), or empty.
    pub field: String,
    /// What is wrong.
    pub what: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.what)
    }
}

impl std::error::Error for FileError {}

/// A field error before the file is known: (field, what).
pub type FieldError = (String, String);

fn in_file(path: &Path) -> impl Fn(FieldError) -> FileError + '_ {
    move |(field, what)| FileError {
        path: path.to_path_buf(),
        field,
        what,
    }
}

fn read_text(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|e| FileError {
        path: path.to_path_buf(),
        field: String::new(),
        what: format!("cannot read: {e}"),
    })
}

/// Makes sure `dir` exists and can take files, before any work is done for it.
///
/// # Errors
/// A message naming the folder and what failed.
pub fn writable_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let probe = dir.join(".relais-write-check");
    std::fs::write(&probe, b"").map_err(|e| format!("cannot write into {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Refuses keys of the JSON object `v` outside `allowed`: a misspelt key is an error, not a
/// silently different result. `what` names the object in the message (`""` for the top).
///
/// # Errors
/// A message naming the key and the ones expected; also when `v` is not an object.
pub fn known_keys(v: &serde_json::Value, allowed: &[&str], what: &str) -> Result<(), String> {
    let at = if what.is_empty() {
        String::new()
    } else {
        format!("{what}: ")
    };
    let map = v
        .as_object()
        .ok_or_else(|| format!("{at}a JSON object expected"))?;
    match map.keys().find(|k| !allowed.contains(&k.as_str())) {
        Some(k) => Err(format!(
            "{at}unknown key \"{k}\" (expected one of: {})",
            allowed.join(", ")
        )),
        None => Ok(()),
    }
}

fn field_error(field: &str, what: impl Into<String>) -> FieldError {
    (field.to_string(), what.into())
}

/// A JSON object, with its keys checked against `allowed`.
fn object<'a>(v: &'a Value, allowed: &[&str]) -> Result<&'a Map<String, Value>, FieldError> {
    let map = v
        .as_object()
        .ok_or_else(|| field_error("", "a JSON object expected"))?;
    if let Some(k) = map.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(field_error(
            k,
            format!("unknown key (expected one of: {})", allowed.join(", ")),
        ));
    }
    Ok(map)
}

fn numbers<const N: usize>(v: Option<&Value>, field: &str) -> Result<[f64; N], FieldError> {
    let v = v.ok_or_else(|| field_error(field, "missing"))?;
    let items = v
        .as_array()
        .ok_or_else(|| field_error(field, format!("an array of {N} numbers expected")))?;
    if items.len() != N {
        return Err(field_error(
            field,
            format!("{N} numbers expected, {} given", items.len()),
        ));
    }
    let mut out = [0.0; N];
    for (i, x) in items.iter().enumerate() {
        out[i] = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_error(&format!("{field}[{i}]"), "a finite number expected"))?;
    }
    Ok(out)
}

/// Parses `camera.json`: `{"K": [fx, fy, cx, cy], "distortion": [k1, k2, p1, p2(, k3)],
/// "size": [w, h]}` (pixels; `distortion` optional, OpenCV's convention).
///
/// # Errors
/// The field at fault.
pub fn parse_camera(text: &str) -> Result<Camera, FieldError> {
    let v: Value = serde_json::from_str(text).map_err(|e| field_error("", e.to_string()))?;
    let map = object(&v, &["K", "distortion", "size"])?;
    let k = numbers::<4>(map.get("K"), "K")?;
    let size = numbers::<2>(map.get("size"), "size")?;
    let d: Vec<f64> = match map.get("distortion") {
        None => vec![0.0; 4],
        Some(Value::Array(a)) if a.len() == 5 => {
            numbers::<5>(Some(&v["distortion"]), "distortion")?.to_vec()
        }
        Some(_) => numbers::<4>(Some(&v["distortion"]), "distortion")?.to_vec(),
    };
    let intrinsics = Intrinsics::new(k[0], k[1], k[2], k[3], 0.0)
        .map_err(|e| field_error("K", e.to_string()))?;
    let distortion = Distortion::new(d[0], d[1], d[2], d[3], d.get(4).copied().unwrap_or(0.0))
        .map_err(|e| field_error("distortion", e.to_string()))?;
    let dim = |x: f64, i: usize| {
        (x >= 1.0 && x <= f64::from(1u32 << 15) && x.fract() == 0.0)
            .then_some(x as u32)
            .ok_or_else(|| {
                field_error(
                    &format!("size[{i}]"),
                    "a whole number of pixels, 1 to 32768",
                )
            })
    };
    let (w, h) = (dim(size[0], 0)?, dim(size[1], 1)?);
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(field_error(
            "size",
            format!("{w} x {h} pixels: at most {MAX_PIXELS} in all (8192 x 4096)"),
        ));
    }
    Camera::new(intrinsics, distortion, w, h).map_err(|e| field_error("", e.to_string()))
}

/// Most pixels a camera may have: the pipeline holds a few dozen bytes a pixel (pyramids,
/// integral images, corner responses), 1–2 GiB at this size.
pub const MAX_PIXELS: u64 = 1 << 25;

/// Reads a `camera.json` file.
///
/// # Errors
/// [`FileError`] naming the field.
pub fn read_camera(path: &Path) -> Result<Camera, FileError> {
    parse_camera(&read_text(path)?).map_err(in_file(path))
}

/// Largest ‖RᵀR − I‖ (Frobenius) accepted for a rotation written with rounded digits.
const ROTATION_TOLERANCE: f64 = 1e-4;

fn rotation(v: Option<&Value>, field: &str) -> Result<Rotation3<f64>, FieldError> {
    let rows = v
        .and_then(Value::as_array)
        .filter(|r| r.len() == 3)
        .ok_or_else(|| field_error(field, "3 rows of 3 numbers expected"))?;
    let mut m = Matrix3::zeros();
    for (i, row) in rows.iter().enumerate() {
        let r = numbers::<3>(Some(row), &format!("{field}[{i}]"))?;
        for j in 0..3 {
            m[(i, j)] = r[j];
        }
    }
    let off = (m.transpose() * m - Matrix3::identity()).norm();
    if !(off <= ROTATION_TOLERANCE) || m.determinant() <= 0.0 {
        return Err(field_error(
            field,
            format!(
                "not a rotation (‖RᵀR − I‖ = {off:.2e}, det = {:.4})",
                m.determinant()
            ),
        ));
    }
    Ok(nearest_rotation(&m))
}

/// `m` itself when it is a rotation to the last bits (a file written by relais), else the
/// nearest rotation to it (digits rounded by hand).
pub(crate) fn nearest_rotation(m: &Matrix3<f64>) -> Rotation3<f64> {
    if (m.transpose() * m - Matrix3::identity()).norm() <= 1e-14 {
        Rotation3::from_matrix_unchecked(*m)
    } else {
        Rotation3::from_matrix_eps(m, 1e-12, 100, Rotation3::identity())
    }
}

/// Parses a pose object: `{"R_CW": [[..], [..], [..]], "C": [x, y, z]}` (camera centre in
/// W) or `{"R": .., "t": ..}` with X_c = R X_w + t. Rotations as rows; rounded digits
/// are accepted and the nearest rotation taken.
///
/// # Errors
/// The field at fault.
pub fn parse_pose_value(v: &Value) -> Result<Pose, FieldError> {
    let map = object(v, &["R_CW", "C", "R", "t"])?;
    if map.contains_key("R_CW") || map.contains_key("C") {
        if map.contains_key("R") || map.contains_key("t") {
            return Err(field_error("", "give either R_CW and C, or R and t"));
        }
        let r = rotation(map.get("R_CW"), "R_CW")?;
        let c = Vector3::from(numbers::<3>(map.get("C"), "C")?);
        Ok(Pose::new(r, -(r * c)))
    } else {
        let r = rotation(map.get("R"), "R")?;
        let t = Vector3::from(numbers::<3>(map.get("t"), "t")?);
        Ok(Pose::new(r, t))
    }
}

/// Parses a pose file's text ([`parse_pose_value`]).
///
/// # Errors
/// The field at fault.
pub fn parse_pose(text: &str) -> Result<Pose, FieldError> {
    let v: Value = serde_json::from_str(text).map_err(|e| field_error("", e.to_string()))?;
    parse_pose_value(&v)
}

/// Reads a pose file.
///
/// # Errors
/// [`FileError`] naming the field.
pub fn read_pose(path: &Path) -> Result<Pose, FileError> {
    parse_pose(&read_text(path)?).map_err(in_file(path))
}

/// Largest RMS of clicked correspondences that still make an initial pose, pixels.
const MAX_CLICK_RMS_PX: f64 = 5.0;

/// Parses `init.json`: a pose ([`parse_pose_value`]), or the correspondences a user
/// clicked on the first frame, `{"points2d": [[u, v], ...], "points3d": [[x, y, z], ...]}`
/// (pixels, W metres; four at least, six or more advisable), from which the pose is solved
/// (Orthogonal Iteration then pixel Gauss–Newton, every click used) and refused when the
/// clicks disagree by more than 5 px RMS.
///
/// # Errors
/// The field at fault.
pub fn parse_init(text: &str, camera: &Camera) -> Result<Pose, FieldError> {
    use nalgebra::Vector2;
    use relais_pose_oi::{solve_pose, Init, OiConfig};
    let v: Value = serde_json::from_str(text).map_err(|e| field_error("", e.to_string()))?;
    let is_clicks = v.get("points2d").is_some() || v.get("points3d").is_some();
    if !is_clicks {
        return parse_pose_value(&v);
    }
    let map = object(&v, &["points2d", "points3d"])?;
    let list = |key: &str, n: usize| -> Result<Vec<Vec<f64>>, FieldError> {
        let items = map
            .get(key)
            .and_then(Value::as_array)
            .ok_or_else(|| field_error(key, "an array of points expected"))?;
        items
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let field = format!("{key}[{i}]");
                let a = p
                    .as_array()
                    .filter(|a| a.len() == n)
                    .ok_or_else(|| field_error(&field, format!("{n} numbers expected")))?;
                a.iter()
                    .map(|x| {
                        x.as_f64()
                            .filter(|x| x.is_finite())
                            .ok_or_else(|| field_error(&field, "a finite number expected"))
                    })
                    .collect()
            })
            .collect()
    };
    let (px, pw) = (list("points2d", 2)?, list("points3d", 3)?);
    if px.len() != pw.len() {
        return Err(field_error(
            "points2d",
            format!("{} points against {} in points3d", px.len(), pw.len()),
        ));
    }
    if px.len() < 4 {
        return Err(field_error(
            "points2d",
            format!("{} correspondences, 4 at least", px.len()),
        ));
    }
    let pixels: Vec<Vector2<f64>> = px.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let points: Vec<Vector3<f64>> = pw.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect();
    let mut scratch = vec![Vector2::zeros(); points.len()];
    let (solution, stats) = solve_pose(
        camera,
        &points,
        &pixels,
        Init::Auto,
        &OiConfig::default(),
        &mut scratch,
    )
    .map_err(|e| field_error("points2d", format!("no pose from the clicks: {e}")))?;
    if !(stats.rms_px <= MAX_CLICK_RMS_PX) {
        return Err(field_error(
            "points2d",
            format!("the clicks disagree: {:.1} px RMS for the best pose (a point clicked on the wrong vertex?)", stats.rms_px),
        ));
    }
    Ok(solution.pose)
}

/// Reads `init.json` ([`parse_init`]).
///
/// # Errors
/// [`FileError`] naming the field.
pub fn read_init(path: &Path, camera: &Camera) -> Result<Pose, FileError> {
    parse_init(&read_text(path)?, camera).map_err(in_file(path))
}

/// The JSON of a pose: `R`, `t` (X_c = R X_w + t), `R_CW` (the same R) and the camera
/// centre `C`, rotations as rows.
pub fn pose_json(pose: &Pose) -> Map<String, Value> {
    let rows: Vec<Value> = (0..3)
        .map(|i| Value::from((0..3).map(|j| pose.r_cw[(i, j)]).collect::<Vec<f64>>()))
        .collect();
    let mut m = Map::new();
    m.insert("R".into(), Value::from(rows.clone()));
    m.insert("t".into(), Value::from(pose.t_cw.as_slice().to_vec()));
    m.insert("R_CW".into(), Value::from(rows));
    m.insert(
        "C".into(),
        Value::from(pose.camera_centre().as_slice().to_vec()),
    );
    m
}

/// Reads an 8-bit PNG, JPEG or PGM frame, colour converted to grey; 16-bit refused.
///
/// # Errors
/// [`FileError`] naming the file.
pub fn read_frame(path: &Path) -> Result<GrayImage, FileError> {
    read_image_8bit(path).map_err(|e| FileError {
        path: path.to_path_buf(),
        field: String::new(),
        what: match e {
            IoError::BadHeader => "not a PNG, JPEG or PGM image".into(),
            other => other.to_string(),
        },
    })
}

/// Reads a frame and checks it is the camera's size.
///
/// # Errors
/// [`FileError`] naming the file.
pub fn read_frame_for(path: &Path, camera: &Camera) -> Result<GrayImage, FileError> {
    let image = read_frame(path)?;
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    if (image.width, image.height) != (w, h) {
        return Err(FileError {
            path: path.to_path_buf(),
            field: String::new(),
            what: format!(
                "the image is {} × {}, the camera (camera.json size) {w} × {h}",
                image.width, image.height
            ),
        });
    }
    Ok(image)
}

/// Reads a model: relais's `model.json` or, by the extension `.cao`, a ViSP wireframe
/// (faces and lines, no points to locate against).
///
/// # Errors
/// [`FileError`] naming the field or line.
pub fn read_model(path: &Path) -> Result<ModelFile, FileError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("cao"))
    {
        let w = cao::read(path)?;
        return Ok(ModelFile {
            points: Vec::new(),
            wireframe: w.segments,
            faces: w.faces,
            ..ModelFile::default()
        });
    }
    let text = read_text(path)?;
    ModelFile::parse(&text).map_err(|e| FileError {
        path: path.to_path_buf(),
        field: e.field,
        what: e.what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_reads_and_its_faults_are_named() {
        let c = parse_camera(
            r#"{"K": [700, 701, 380, 250], "distortion": [0, 0, 0, 0], "size": [768, 512]}"#,
        )
        .unwrap();
        assert_eq!((c.width(), c.height()), (768, 512));
        assert_eq!(c.intrinsics().fy, 701.0);
        let field = |t: &str| parse_camera(t).unwrap_err().0;
        assert_eq!(field(r#"{"K": [700, 701, 380], "size": [768, 512]}"#), "K");
        assert_eq!(field(r#"{"K": [700, 701, 380, 250]}"#), "size");
        assert_eq!(
            field(r#"{"K": [700, 701, 380, 250], "size": [768.5, 512]}"#),
            "size[0]"
        );
        assert_eq!(
            field(r#"{"K": [700, 701, 380, 250], "size": [100000, 100000]}"#),
            "size[0]"
        );
        assert_eq!(
            field(r#"{"K": [-700, 701, 380, 250], "size": [768, 512]}"#),
            "K"
        );
        assert_eq!(
            field(r#"{"K": [700, 701, 380, 250], "size": [768, 512], "dist": []}"#),
            "dist"
        );
        assert_eq!(
            field(r#"{"K": [700, "a", 380, 250], "size": [768, 512]}"#),
            "K[1]"
        );
    }

    #[test]
    fn both_pose_forms_read_the_same() {
        let a =
            parse_pose(r#"{"R_CW": [[0, -1, 0], [1, 0, 0], [0, 0, 1]], "C": [1, 2, 3]}"#).unwrap();
        let t = a.t_cw;
        let b = parse_pose(&format!(
            r#"{{"R": [[0, -1, 0], [1, 0, 0], [0, 0, 1]], "t": [{}, {}, {}]}}"#,
            t.x, t.y, t.z
        ))
        .unwrap();
        assert!((a.t_cw - b.t_cw).norm() < 1e-12);
        assert!((a.camera_centre() - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        // Six rounded digits are a rotation.
        let c = 0.5f64.cos();
        let s = 0.5f64.sin();
        let text = format!(
            r#"{{"R": [[{c:.6}, {:.6}, 0], [{s:.6}, {c:.6}, 0], [0, 0, 1]], "t": [0, 0, 0]}}"#,
            -s
        );
        assert!(parse_pose(&text).is_ok());
    }

    #[test]
    fn clicked_correspondences_give_the_pose_and_disagreeing_clicks_are_refused() {
        let camera = parse_camera(r#"{"K": [700, 700, 384, 256], "size": [768, 512]}"#).unwrap();
        let truth =
            parse_pose(r#"{"R_CW": [[1, 0, 0], [0, 0, -1], [0, 1, 0]], "C": [0.5, -8, 1.6]}"#)
                .unwrap();
        let world = [
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
            [4.0, 0.0, 3.0],
            [0.0, 0.0, 3.0],
            [2.0, 0.5, 1.0],
            [1.0, -0.3, 2.2],
        ];
        let pixels: Vec<[f64; 2]> = world
            .iter()
            .map(|p| {
                let q = camera
                    .project(&truth.transform(&Vector3::from(*p)))
                    .unwrap();
                [q.x, q.y]
            })
            .collect();
        let text = serde_json::json!({"points2d": pixels, "points3d": world}).to_string();
        let pose = parse_init(&text, &camera).unwrap();
        assert!((pose.camera_centre() - truth.camera_centre()).norm() < 1e-6);
        // A click on the wrong vertex.
        let mut wrong = pixels.clone();
        wrong[2] = wrong[0];
        let text = serde_json::json!({"points2d": wrong, "points3d": world}).to_string();
        assert!(parse_init(&text, &camera)
            .unwrap_err()
            .1
            .contains("disagree"));
        let short =
            serde_json::json!({"points2d": &pixels[..3], "points3d": &world[..3]}).to_string();
        assert_eq!(parse_init(&short, &camera).unwrap_err().0, "points2d");
        let uneven = serde_json::json!({"points2d": &pixels[..5], "points3d": world}).to_string();
        assert_eq!(parse_init(&uneven, &camera).unwrap_err().0, "points2d");
        let extra = serde_json::json!({"points2d": pixels, "points3d": world, "R": 1}).to_string();
        assert_eq!(parse_init(&extra, &camera).unwrap_err().0, "R");
        // A pose is an init too.
        assert!(parse_init(
            r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 1]}"#,
            &camera
        )
        .is_ok());
    }

    #[test]
    fn bad_poses_name_their_field() {
        let field = |t: &str| parse_pose(t).unwrap_err().0;
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]], "t": [0, 0, 0]}"#),
            "R"
        );
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "t": [0, 0, 0]}"#),
            "R"
        );
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0]], "t": [0, 0, 0]}"#),
            "R"
        );
        assert_eq!(field(r#"{"R_CW": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}"#), "C");
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 0], "C": [0, 0, 0]}"#),
            ""
        );
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "T": [0, 0, 0]}"#),
            "T"
        );
        assert_eq!(
            field(r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, null, 0]}"#),
            "t[1]"
        );
    }
}
