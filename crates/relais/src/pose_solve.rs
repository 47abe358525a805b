//! `relais pose solve` as functions: the JSON problem (camera, 2D/3D matches, optional
//! start pose and RANSAC threshold) parsed and solved. `relais align`'s `/api/solve` runs
//! the same code, so the two answer the same JSON for the same input.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_pose_oi::{solve_pose, solve_robust, Init, OiConfig, Pose, RobustConfig};
use relais_ransac::SplitMix64;
use serde_json::{json, Value};

fn floats(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    v.as_array()
        .ok_or_else(|| format!("{what}: expected an array of numbers"))?
        .iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| format!("{what}: expected numbers"))
        })
        .collect()
}

fn fixed<const N: usize>(v: &Value, what: &str) -> Result<[f64; N], String> {
    let f = floats(v, what)?;
    f.try_into()
        .map_err(|f: Vec<f64>| format!("{what}: expected {N} numbers, got {}", f.len()))
}

fn list<const N: usize>(v: &Value, what: &str) -> Result<Vec<[f64; N]>, String> {
    v.as_array()
        .ok_or_else(|| format!("{what}: expected an array"))?
        .iter()
        .enumerate()
        .map(|(i, p)| fixed::<N>(p, &format!("{what}[{i}]")))
        .collect()
}

fn rotation(v: &Value) -> Result<Rotation3<f64>, String> {
    let rows = list::<3>(v, "init.R")?;
    if rows.len() != 3 {
        return Err("init.R: expected 3 rows".into());
    }
    let m = Matrix3::from_fn(|i, j| rows[i][j]);
    if (m.transpose() * m - Matrix3::identity()).norm() > 1e-6 || m.determinant() < 0.0 {
        return Err("init.R is not a rotation matrix".into());
    }
    Ok(Rotation3::from_matrix_unchecked(m))
}

/// A pose problem: the camera, the matches (W metres, pixels), the start and the RANSAC
/// threshold.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The camera.
    pub camera: Camera,
    /// Model points, W m.
    pub points: Vec<Vector3<f64>>,
    /// Their pixels, same order.
    pub pixels: Vec<Vector2<f64>>,
    /// The start pose.
    pub init: Init,
    /// RANSAC inlier threshold, px (`None`: every match used).
    pub ransac_px: Option<f64>,
}

/// Parses the JSON problem of `relais pose solve --help`.
///
/// # Errors
/// A message naming the field at fault.
pub fn parse(text: &str) -> Result<Problem, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("invalid JSON: {e}"))?;
    crate::files::known_keys(
        &v,
        &["K", "dist", "points3d", "points2d", "init", "ransac_px"],
        "",
    )?;
    if !v["init"].is_null() {
        crate::files::known_keys(&v["init"], &["R", "t"], "init")?;
    }
    let k = fixed::<4>(&v["K"], "K")?;
    let d = match &v["dist"] {
        Value::Null => vec![0.0; 5],
        other => floats(other, "dist")?,
    };
    if !(d.len() == 4 || d.len() == 5) {
        return Err(format!("dist: expected 4 or 5 numbers, got {}", d.len()));
    }
    let intrinsics = Intrinsics::new(k[0], k[1], k[2], k[3], 0.0).map_err(|e| format!("K: {e}"))?;
    let distortion = Distortion::new(d[0], d[1], d[2], d[3], d.get(4).copied().unwrap_or(0.0))
        .map_err(|e| format!("dist: {e}"))?;
    // The image size only bounds `contains`; the principal point gives a natural one.
    let size = |c: f64| (2.0 * c).ceil().clamp(1.0, 1e6) as u32;
    let camera = Camera::new(intrinsics, distortion, size(k[2]), size(k[3]))
        .map_err(|e| format!("K: {e}"))?;
    let points = list::<3>(&v["points3d"], "points3d")?
        .into_iter()
        .map(Vector3::from)
        .collect();
    let pixels = list::<2>(&v["points2d"], "points2d")?
        .into_iter()
        .map(Vector2::from)
        .collect();
    let init = match &v["init"] {
        Value::Null => Init::Auto,
        i => Init::Pose(Pose::new(
            rotation(&i["R"])?,
            Vector3::from(fixed::<3>(&i["t"], "init.t")?),
        )),
    };
    let ransac_px = match &v["ransac_px"] {
        Value::Null => None,
        r => Some(
            r.as_f64()
                .filter(|x| *x > 0.0 && x.is_finite())
                .ok_or("ransac_px: expected a positive number")?,
        ),
    };
    Ok(Problem {
        camera,
        points,
        pixels,
        init,
        ransac_px,
    })
}

/// Each match's reprojection distance at `pose`, px (`null` behind the camera).
fn residuals(problem: &Problem, pose: &Pose) -> Vec<Option<f64>> {
    problem
        .points
        .iter()
        .zip(&problem.pixels)
        .map(|(p, px)| {
            let q = problem.camera.project(&(pose.r_cw * p + pose.t_cw)).ok()?;
            Some((q - px).norm())
        })
        .collect()
}

fn output(
    problem: &Problem,
    pose: &Pose,
    inliers: &[bool],
    rms_px: f64,
    iterations: usize,
) -> Value {
    let r = pose.r_cw.matrix();
    json!({
        "residuals_px": residuals(problem, pose),
        "R": (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect::<Vec<_>>(),
        "t": [pose.t_cw.x, pose.t_cw.y, pose.t_cw.z],
        "inliers": inliers,
        "rms_px": rms_px,
        "iterations": iterations,
    })
}

/// Solves a problem: the JSON answer (`R`, `t`, `inliers`, `rms_px`, `residuals_px`,
/// `iterations`), `None` when RANSAC finds no pose with enough inliers.
///
/// # Errors
/// Why the matches give no pose (too few, degenerate).
pub fn solve(problem: &Problem, seed: u64) -> Result<Option<Value>, String> {
    let n = problem.points.len();
    let mut scratch = vec![Vector2::zeros(); n];
    match problem.ransac_px {
        None => {
            let (sol, stats) = solve_pose(
                &problem.camera,
                &problem.points,
                &problem.pixels,
                problem.init,
                &OiConfig::default(),
                &mut scratch,
            )
            .map_err(|e| e.to_string())?;
            Ok(Some(output(
                problem,
                &sol.pose,
                &vec![true; n],
                stats.rms_px,
                sol.iterations,
            )))
        }
        Some(threshold_px) => {
            let mut mask = vec![false; n];
            let config = RobustConfig::default().with_threshold_px(threshold_px);
            let sol = solve_robust(
                &problem.camera,
                &problem.points,
                &problem.pixels,
                &config,
                &mut SplitMix64::new(seed),
                &mut scratch,
                &mut mask,
            )
            .map_err(|e| e.to_string())?;
            Ok(sol.map(|s| {
                output(
                    problem,
                    &s.pose,
                    &mask,
                    s.reprojection.rms_px,
                    s.ransac_iterations,
                )
            }))
        }
    }
}
