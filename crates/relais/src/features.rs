//! `relais features detect | match`: keypoints and homographies on PGM / PNG images.

use clap::{Args, Subcommand, ValueEnum};
use relais_features::io::{read_image, GrayImage};
use relais_features::surf::{self, describe, Descriptor, Keypoint, SurfConfig};
use relais_features::{
    best_corners, corners_in_zone, harris_response, HarrisConfig, ImageView, IntegralImage, Zone,
};
use relais_localizer::image_homography::{match_images, HomographyConfig, HomographyMatchError};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

/// Most keypoints any command reports.
const MAX_KEYPOINTS: usize = 8192;

/// `relais features` subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum FeaturesCommand {
    /// Detect keypoints: one JSON object per line (x, y, scale, angle, response[, descriptor]).
    Detect(DetectArgs),
    /// SURF + mutual ratio test + MSAC homography from image A to image B, refined by
    /// Lucas–Kanade on the warped image, as one JSON object {"H": [[..],[..],[..]] (rows;
    /// maps pixels of A to B), "inliers": N, "refined": N, "runner_up": N, "matches":
    /// [[i, j], ...]} (indices in the strongest-first SURF keypoints of A and B); or "no
    /// homography: <why>" and exit 1 when the support is not conclusive (unrelated images,
    /// a repeated pattern, too few or clustered inliers).
    Match(MatchArgs),
}

/// The detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Method {
    /// Harris corners (scale 0; with --describe, SURF descriptors at scale 2).
    Harris,
    /// SURF blobs.
    Surf,
}

/// Arguments of `relais features detect`.
#[derive(Debug, Args)]
pub(crate) struct DetectArgs {
    /// PGM or PNG image.
    image: PathBuf,
    /// Detector.
    #[arg(long, value_enum, default_value_t = Method::Surf)]
    method: Method,
    /// Keep at most N keypoints, strongest first.
    #[arg(long, default_value_t = 1000)]
    max: usize,
    /// Only in the square zone of half side r around (x, y), pixels.
    #[arg(long, value_name = "X,Y,R", allow_hyphen_values = true)]
    zone: Option<String>,
    /// Also print 64-D SURF descriptors.
    #[arg(long)]
    describe: bool,
    /// SURF Hessian threshold (8-bit intensities).
    #[arg(long, default_value_t = 400.0)]
    threshold: f32,
    /// Upright SURF (U-SURF): no orientation, angle 0.
    #[arg(long)]
    upright: bool,
    /// SURF filter sizes per octave, 4 to 6 (5: three detection scales per octave).
    #[arg(long, default_value_t = 4)]
    layers: usize,
}

/// Arguments of `relais features match`.
#[derive(Debug, Args)]
pub(crate) struct MatchArgs {
    /// First image (PGM or PNG).
    a: PathBuf,
    /// Second image.
    b: PathBuf,
    /// Lowe's ratio.
    #[arg(long, default_value_t = 0.8)]
    ratio: f32,
    /// RANSAC inlier threshold on the symmetric transfer error, pixels.
    #[arg(long, default_value_t = 3.0)]
    ransac_px: f64,
    /// SURF Hessian threshold.
    #[arg(long, default_value_t = 300.0)]
    threshold: f32,
    /// SURF filter sizes per octave, 4 to 6.
    #[arg(long, default_value_t = 4)]
    layers: usize,
    /// Keep the MSAC estimate (no Lucas–Kanade refinement on the warped image).
    #[arg(long)]
    no_refine: bool,
}

fn load(path: &std::path::Path) -> Result<GrayImage, String> {
    read_image(path).map_err(|e| format!("{}: {e}", path.display()))
}

fn parse_zone(text: &str) -> Result<Zone, String> {
    let v: Vec<f32> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f32>()
                .map_err(|_| format!("--zone: `{s}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != 3 {
        return Err("--zone takes X,Y,R".into());
    }
    Zone::new(v[0], v[1], v[2]).map_err(|e| format!("--zone: {e}"))
}

fn surf_keypoints(
    view: &ImageView<'_, u8>,
    config: &SurfConfig,
    zone: Option<&Zone>,
) -> Result<(Vec<Keypoint>, Vec<Descriptor>), String> {
    let (w, h) = (view.width(), view.height());
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    let ii = IntegralImage::compute(view, &mut table).map_err(|e| e.to_string())?;
    let mut buffer = vec![0.0f32; config.buffer_len(w, h)];
    let kps = match zone {
        Some(z) => surf::detect_in_zones::<MAX_KEYPOINTS>(
            &ii,
            config,
            core::slice::from_ref(z),
            &mut buffer,
        ),
        None => surf::detect::<MAX_KEYPOINTS>(&ii, config, &mut buffer),
    }
    .map_err(|e| e.to_string())?;
    let descriptors = kps.iter().map(|k| describe(&ii, k)).collect();
    Ok((kps.into_iter().collect(), descriptors))
}

fn detect(args: &DetectArgs) -> Result<(), String> {
    let image = load(&args.image)?;
    let view = image.view().map_err(|e| e.to_string())?;
    let zone = args.zone.as_deref().map(parse_zone).transpose()?;
    let (keypoints, descriptors) = match args.method {
        Method::Surf => {
            let config = SurfConfig::default()
                .with_threshold(args.threshold)
                .with_upright(args.upright)
                .with_layers(args.layers);
            surf_keypoints(&view, &config, zone.as_ref())?
        }
        Method::Harris => {
            let (w, h) = (view.width(), view.height());
            let config = HarrisConfig::default();
            let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h) + w * h];
            let corners = match &zone {
                Some(z) => corners_in_zone::<MAX_KEYPOINTS>(&view, z, &config, 0.0, &mut scratch),
                None => {
                    let mut response = vec![0.0f32; w * h];
                    harris_response(&view, &config, &mut scratch, &mut response)
                        .and_then(|()| ImageView::new(&response, w, h, w))
                        .and_then(|r| best_corners::<MAX_KEYPOINTS>(&r, None, 0.0))
                }
            }
            .map_err(|e| e.to_string())?;
            let keypoints: Vec<Keypoint> = corners
                .iter()
                .map(|c| Keypoint {
                    x: c.x,
                    y: c.y,
                    scale: 0.0,
                    angle: 0.0,
                    response: c.response,
                    dark_blob: false,
                })
                .collect();
            let descriptors = if args.describe {
                let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
                let ii = IntegralImage::compute(&view, &mut table).map_err(|e| e.to_string())?;
                keypoints
                    .iter()
                    .map(|k| describe(&ii, &Keypoint { scale: 2.0, ..*k }))
                    .collect()
            } else {
                Vec::new()
            };
            (keypoints, descriptors)
        }
    };
    let lines: Vec<serde_json::Value> = keypoints
        .iter()
        .take(args.max)
        .enumerate()
        .map(|(i, k)| {
            let mut v = json!({
                "x": k.x, "y": k.y, "scale": k.scale, "angle": k.angle, "response": k.response
            });
            if args.describe {
                if let Some(d) = descriptors.get(i) {
                    v["descriptor"] = json!(d.0.to_vec());
                }
            }
            v
        })
        .collect();
    relais::print_lines(&lines).map_err(relais::cannot_write)
}

fn matches(args: &MatchArgs) -> Result<Result<serde_json::Value, String>, String> {
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    let mut config = HomographyConfig {
        ratio: args.ratio,
        ransac_px: args.ransac_px,
        refine: !args.no_refine,
        ..HomographyConfig::default()
    };
    config.features.surf = config
        .features
        .surf
        .with_threshold(args.threshold)
        .with_layers(args.layers);
    let (va, vb) = (
        a.view().map_err(|e| format!("{}: {e}", args.a.display()))?,
        b.view().map_err(|e| format!("{}: {e}", args.b.display()))?,
    );
    let found = match match_images(&va, &vb, &config) {
        Ok(m) => m,
        Err(HomographyMatchError::NoHomography(why)) => return Ok(Err(why.to_string())),
        Err(e) => return Err(e.to_string()),
    };
    let h = found.h;
    Ok(Ok(json!({
        "H": (0..3).map(|i| [h[(i, 0)], h[(i, 1)], h[(i, 2)]]).collect::<Vec<_>>(),
        "inliers": found.inliers.len(),
        "refined": found.refined,
        "corner_sigma_px": if found.corner_sigma_px.is_finite() { json!(found.corner_sigma_px) } else { json!(null) },
        "runner_up": found.runner_up,
        "matches": found.inliers.iter().map(|(i, j)| [*i, *j]).collect::<Vec<_>>(),
    })))
}

/// Runs `relais features`.
pub(crate) fn run(command: &FeaturesCommand) -> ExitCode {
    match command {
        FeaturesCommand::Detect(args) => match detect(args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("relais features detect: {message}");
                ExitCode::from(2)
            }
        },
        FeaturesCommand::Match(args) => match matches(args) {
            Ok(Ok(v)) => relais::print_result("relais features match", v),
            Ok(Err(why)) => {
                eprintln!("relais features match: no homography: {why}");
                ExitCode::FAILURE
            }
            Err(message) => {
                eprintln!("relais features match: {message}");
                ExitCode::from(2)
            }
        },
    }
}
