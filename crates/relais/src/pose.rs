//! `relais pose solve`: camera pose from a JSON file of 2D/3D matches.

use clap::{Args, Subcommand};
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_pose_oi::{solve_pose, solve_robust, Init, OiConfig, Pose, RobustConfig};
use relais_ransac::SplitMix64;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::ExitCode;

/// `relais pose` subcommands.
#[derive(Debug, Subcommand)]
#[command(
    after_help = "Poses map world to camera, X_c = R X_w + t (metres, pixels); R is written as \
nested 3×3 arrays of rows. `relais pose solve --help` gives the JSON input and output."
)]
pub(crate) enum PoseCommand {
    /// Solve one pose from a JSON file (`-` for standard input).
    Solve(SolveArgs),
}

/// Arguments of `relais pose solve`.
#[derive(Debug, Args)]
#[command(after_help = r#"Input (JSON):
  {"K": [fx, fy, cx, cy],                 pixels
   "dist": [k1, k2, p1, p2 (, k3)],       optional, OpenCV's convention
   "points3d": [[x, y, z], ...],          world frame, metres
   "points2d": [[u, v], ...],             pixels, same order
   "init": {"R": [[..],[..],[..]], "t": [..]},   optional start pose (tracking)
   "ransac_px": 2.0}                      optional: robust P3P + MSAC, inlier threshold
Output (JSON), with R, t mapping world to camera, X_c = R X_w + t; rotations are nested
3×3 arrays of rows:
  {"R": [[r00, r01, r02], [r10, ..], [r20, ..]], "t": [tx, ty, tz],
   "inliers": [true, ...], "rms_px": .., "iterations": ..}
Without "ransac_px" every match is used (all inliers); "iterations" counts the Orthogonal
Iteration and Gauss–Newton steps, or RANSAC samples with "ransac_px".
Exit codes: 0 solved, 1 no pose, 2 bad input."#)]
pub(crate) struct SolveArgs {
    /// Input JSON file (`-` for standard input).
    file: PathBuf,
    /// Seed of the robust solver's random samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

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

struct Problem {
    camera: Camera,
    points: Vec<Vector3<f64>>,
    pixels: Vec<Vector2<f64>>,
    init: Init,
    ransac_px: Option<f64>,
}

fn parse(text: &str) -> Result<Problem, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("invalid JSON: {e}"))?;
    relais::files::known_keys(
        &v,
        &["K", "dist", "points3d", "points2d", "init", "ransac_px"],
        "",
    )?;
    if !v["init"].is_null() {
        relais::files::known_keys(&v["init"], &["R", "t"], "init")?;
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

fn output(pose: &Pose, inliers: &[bool], rms_px: f64, iterations: usize) -> Value {
    let r = pose.r_cw.matrix();
    json!({
        "R": (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect::<Vec<_>>(),
        "t": [pose.t_cw.x, pose.t_cw.y, pose.t_cw.z],
        "inliers": inliers,
        "rms_px": rms_px,
        "iterations": iterations,
    })
}

fn solve(problem: &Problem, seed: u64) -> Result<Option<Value>, String> {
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
            Ok(sol.map(|s| output(&s.pose, &mask, s.reprojection.rms_px, s.ransac_iterations)))
        }
    }
}

/// Runs `relais pose`.
pub(crate) fn run(command: &PoseCommand) -> ExitCode {
    let PoseCommand::Solve(args) = command;
    let text = if args.file.as_os_str() == "-" {
        std::io::read_to_string(std::io::stdin())
    } else {
        std::fs::read_to_string(&args.file)
    };
    let text = match text {
        Ok(t) => t,
        Err(e) => {
            eprintln!(
                "relais pose solve: cannot read {}: {e}",
                args.file.display()
            );
            return ExitCode::from(2);
        }
    };
    let problem = match parse(&text) {
        Ok(p) => p,
        Err(message) => {
            eprintln!("relais pose solve: {message}");
            return ExitCode::from(2);
        }
    };
    match solve(&problem, args.seed) {
        Ok(Some(v)) => relais::print_result("relais pose solve", v),
        Ok(None) => {
            eprintln!("relais pose solve: no pose has enough inliers");
            ExitCode::FAILURE
        }
        Err(message) => {
            eprintln!("relais pose solve: {message}");
            ExitCode::from(2)
        }
    }
}
