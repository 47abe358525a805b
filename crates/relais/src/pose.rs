//! `relais pose solve`: camera pose from a JSON file of 2D/3D matches.

use clap::{Args, Subcommand};
use relais::pose_solve::{parse, solve};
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
   "inliers": [true, ...], "rms_px": .., "residuals_px": [.., ...], "iterations": ..}
"residuals_px" is each match's reprojection distance at the pose (null behind the camera).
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
