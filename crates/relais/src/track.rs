//! `relais track A B --points FILE`: pyramidal Lucas–Kanade from image A to image B.

use clap::Args;
use relais_features::io::read_image;
use relais_klt::{track, KltConfig, Motion, Pyramid, Track};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `relais track`.
#[derive(Debug, Args)]
pub(crate) struct TrackArgs {
    /// The first image (PGM or PNG), where the points are.
    a: PathBuf,
    /// The second image, same size.
    b: PathBuf,
    /// JSON array of [x, y] pixel positions in A ("-" for standard input).
    #[arg(long)]
    points: String,
    /// Window side, pixels (odd, 3 to 31).
    #[arg(long, default_value_t = 21)]
    window: usize,
    /// Pyramid levels, level 0 included (1 to 8; 4 is OpenCV's maxLevel 3).
    #[arg(long, default_value_t = relais_klt::DEFAULT_LEVELS)]
    levels: usize,
    /// Gauss–Newton iterations per level at most.
    #[arg(long, default_value_t = 30)]
    iterations: u32,
    /// Stop a level when the update is below this, pixels.
    #[arg(long, default_value_t = 0.01)]
    epsilon: f32,
    /// Estimate a gain and bias per window (brightness and gamma changes).
    #[arg(long)]
    photometric: bool,
    /// Affine window model (rotation, scale, shear of the patch).
    #[arg(long)]
    affine: bool,
    /// Forward–backward check: reject points that do not return within this many pixels.
    #[arg(long, value_name = "PX")]
    fb: Option<f32>,
    /// No second search for lost points from the tracked points' median motion.
    #[arg(long)]
    no_retry: bool,
    /// Largest mean absolute residual over the final window, grey levels.
    #[arg(long, default_value_t = 40.0)]
    max_residual: f32,
    /// JSON array of predicted [x, y] positions in B, one per point (initial displacement).
    #[arg(long, value_name = "FILE")]
    hints: Option<String>,
}

/// Reads a JSON array of [x, y] pairs from a file or "-".
fn read_points(source: &str) -> Result<Vec<[f32; 2]>, String> {
    let text = if source == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| format!("standard input: {e}"))?
    } else {
        std::fs::read_to_string(source).map_err(|e| format!("{source}: {e}"))?
    };
    let value: Value = serde_json::from_str(&text).map_err(|e| format!("{source}: {e}"))?;
    let items = value
        .as_array()
        .ok_or_else(|| format!("{source}: expected a JSON array of [x, y] pairs"))?;
    items
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let pair = p.as_array().filter(|a| a.len() == 2);
            let coord = |k: usize| pair.and_then(|a| a[k].as_f64());
            match (coord(0), coord(1)) {
                (Some(x), Some(y)) => Ok([x as f32, y as f32]),
                _ => Err(format!(
                    "{source}: item {i} is not an [x, y] pair of numbers"
                )),
            }
        })
        .collect()
}

fn status_json(t: &Track) -> Value {
    let num = |v: f32| {
        if v.is_finite() {
            json!(f64::from(v))
        } else {
            Value::Null
        }
    };
    json!({"x": num(t.x), "y": num(t.y), "status": t.status.as_str(), "error": t.error.map_or(Value::Null, num)})
}

fn run_inner(args: &TrackArgs) -> Result<Value, String> {
    let points = read_points(&args.points)?;
    let hints = args.hints.as_deref().map(read_points).transpose()?;
    let a = read_image(&args.a).map_err(|e| format!("{}: {e}", args.a.display()))?;
    let b = read_image(&args.b).map_err(|e| format!("{}: {e}", args.b.display()))?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "the images differ in size: {}×{} and {}×{}",
            a.width, a.height, b.width, b.height
        ));
    }
    let mut config = KltConfig::default();
    config.window = args.window;
    config.max_iterations = args.iterations;
    config.epsilon = args.epsilon;
    config.photometric = args.photometric;
    config.max_residual = args.max_residual;
    config.fb_threshold = args.fb;
    config.consensus_retry = !args.no_retry;
    if args.affine {
        config.motion = Motion::Affine;
    }
    let len = Pyramid::buffer_len(a.width, a.height, args.levels).map_err(|e| e.to_string())?;
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let view_a = a.view().map_err(|e| e.to_string())?;
    let view_b = b.view().map_err(|e| e.to_string())?;
    let pa = Pyramid::build(&view_a, args.levels, &mut buf_a).map_err(|e| e.to_string())?;
    let pb = Pyramid::build(&view_b, args.levels, &mut buf_b).map_err(|e| e.to_string())?;
    let mut out = vec![Track::default(); points.len()];
    track(&pa, &pb, &points, hints.as_deref(), &config, &mut out).map_err(|e| e.to_string())?;
    Ok(Value::Array(out.iter().map(status_json).collect()))
}

/// Runs `relais track`: prints one JSON array, one object per input point, in order.
pub(crate) fn run(args: &TrackArgs) -> ExitCode {
    match run_inner(args) {
        Ok(v) => relais::print_result("relais track", v),
        Err(e) => {
            eprintln!("relais track: {e}");
            ExitCode::FAILURE
        }
    }
}
