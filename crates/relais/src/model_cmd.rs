//! `relais model build` and `relais locate`.

use clap::{Args, Subcommand, ValueEnum};
use relais::model::{self, LocateOutcome};
use relais_localizer::model_file::FeatureKind;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

/// `relais model` subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum ModelCommand {
    /// Model points with 3D coordinates and reference SURF features, triangulated from two
    /// or more posed views (kept where every view agrees), or from one posed view and the
    /// planar faces of --wireframe (the thesis's way); the wireframe is carried along.
    Build(BuildArgs),
}

/// Descriptor kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Kind {
    /// Upright SURF: for cameras held level (roll within about ±15° of the views').
    Upright,
    /// Oriented SURF: any roll, less distinctive.
    Oriented,
}

/// Arguments of `relais model build`.
#[derive(Debug, Args)]
#[command(after_help = "Example: relais model build --camera camera.json \\
    --view 0005.png --pose 0005.json --view 0006.png --pose 0006.json --out model.json
A pose file is {\"R_CW\": [[..],[..],[..]], \"C\": [x, y, z]} or {\"R\": .., \"t\": ..} (X_c = R X_w + t).
docs/recording.md describes every file.")]
pub(crate) struct BuildArgs {
    /// camera.json: {"K": [fx, fy, cx, cy], "distortion": [k1, k2, p1, p2], "size": [w, h]}.
    #[arg(long)]
    camera: PathBuf,
    /// A view's image (PNG or JPEG, 8-bit); repeat with --pose for each view.
    #[arg(long = "view", required = true)]
    views: Vec<PathBuf>,
    /// The pose of the view given in the same position.
    #[arg(long = "pose", required = true)]
    poses: Vec<PathBuf>,
    /// A wireframe (ViSP .cao or a model.json with segments and faces): carried into the
    /// model, and its faces give the points when a single view is given.
    #[arg(long)]
    wireframe: Option<PathBuf>,
    /// Descriptor kind.
    #[arg(long, value_enum, default_value_t = Kind::Upright)]
    features: Kind,
    /// Output model.json.
    #[arg(long)]
    out: PathBuf,
}

/// Arguments of `relais locate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Prints one JSON object per image: R, t (X_c = R X_w + t), R_CW (= R), C (camera \
centre), inliers (count), rms_px, iterations, matches, first_inliers (of the matches), runner_up (inliers of a different pose among the rest), spread, inlier_points \
([model index, u, v]) and time_ms; or, when the support is not conclusive, \
{\"image\": .., \"no_pose\": \"<why>\"} with the reason on stderr too.
Exit codes: 0 every image located, 1 some image has no pose, 2 bad input."
)]
pub(crate) struct LocateArgs {
    /// Images (PNG or JPEG, 8-bit, the camera's size).
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// camera.json.
    #[arg(long)]
    camera: PathBuf,
    /// model.json with SURF features (`relais model build`).
    #[arg(long)]
    model: PathBuf,
    /// A pose known beforehand: only model points it predicts near a feature are matched,
    /// and the result must lie within 3 σ of it.
    #[arg(long)]
    prior: Option<PathBuf>,
    /// σ of the prior, metres and degrees: M,DEG.
    #[arg(long, value_name = "M,DEG")]
    prior_sigma: Option<String>,
}

pub(crate) fn run_model(command: &ModelCommand) -> ExitCode {
    let ModelCommand::Build(args) = command;
    if args.views.len() != args.poses.len() {
        eprintln!(
            "relais model build: {} --view but {} --pose: give one pose per view",
            args.views.len(),
            args.poses.len()
        );
        return ExitCode::from(2);
    }
    let kind = match args.features {
        Kind::Upright => FeatureKind::SurfUpright,
        Kind::Oriented => FeatureKind::Surf,
    };
    let views: Vec<(PathBuf, PathBuf)> = args
        .views
        .iter()
        .cloned()
        .zip(args.poses.iter().cloned())
        .collect();
    let start = std::time::Instant::now();
    let built = match model::build(&args.camera, &views, args.wireframe.as_deref(), kind) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("relais model build: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::write(&args.out, built.model.to_json()) {
        eprintln!(
            "relais model build: cannot write {}: {e}",
            args.out.display()
        );
        return ExitCode::from(2);
    }
    eprintln!(
        "relais model build: {} points {} from {} view(s) in {:.0} ms; {} segments, {} faces; wrote {}",
        built.model.points.len(),
        built.method,
        built.views,
        start.elapsed().as_secs_f64() * 1e3,
        built.model.wireframe.len(),
        built.model.faces.len(),
        args.out.display()
    );
    ExitCode::SUCCESS
}

pub(crate) fn run_locate(args: &LocateArgs) -> ExitCode {
    let setup = match model::locate_setup(&args.camera, &args.model) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("relais locate: {e}");
            return ExitCode::from(2);
        }
    };
    let prior = match (&args.prior, &args.prior_sigma) {
        (Some(p), sigma) => match model::prior(p, sigma.as_deref()) {
            Ok(p) => Some(p),
            Err(e) => {
                eprintln!("relais locate: {e}");
                return ExitCode::from(2);
            }
        },
        (None, Some(_)) => {
            eprintln!("relais locate: --prior-sigma needs --prior POSE.json");
            return ExitCode::from(2);
        }
        (None, None) => None,
    };
    let mut all = true;
    let mut out = std::io::stdout().lock();
    for image in &args.images {
        let line = match model::locate(&setup, image, prior.as_ref()) {
            Ok(LocateOutcome::Pose(mut v)) => {
                v["image"] = json!(image.display().to_string());
                v
            }
            Ok(LocateOutcome::NoPose(why)) => {
                all = false;
                eprintln!("relais locate: {}: no pose: {why}", image.display());
                json!({"image": image.display().to_string(), "no_pose": why})
            }
            Err(e) => {
                eprintln!("relais locate: {e}");
                return ExitCode::from(2);
            }
        };
        match relais::write_line(&mut out, line) {
            Ok(true) => {}
            Ok(false) => return ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("relais locate: cannot write: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if all {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
