//! Tracks a folder of frames by their edges and prints one CSV row per frame (the format
//! of fixtures/edges/visp_track.cpp: frame, ms, R_CW row by row, t_CW), for
//! fixtures/edges/compare.py.
//!
//! Usage: cargo run --release -p relais-edges --example track_sequence -- DIR [ROUNDS]
//! DIR: frames/NNNN.png, model.cao, camera.json ({"K": [fx, fy, cx, cy]}), init.json.
//! ROUNDS: of sites + pose per frame (default 1). EDGES_CONTRAST_RATIO=r and
//! EDGES_POLARITY=1 turn on the moving edges' contrast test and polarity filter;
//! EDGES_SAMPLE_STEP and EDGES_RANGE (px) override the site spacing and search range.

use nalgebra::{Matrix3, Rotation3, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_edges::{CaoModel, EdgeTracker, ImageView, TrackerConfig, Wireframe};
use relais_pose_oi::Pose;
use std::path::Path;

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().flat_map(numbers).collect(),
        x => x.as_f64().into_iter().collect(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(args.get(1).ok_or("usage: track_sequence DIR [ROUNDS]")?);
    let rounds: usize = args.get(2).map_or(Ok(1), |r| r.parse())?;
    let read = |f: &str| -> Result<serde_json::Value, Box<dyn std::error::Error>> {
        Ok(serde_json::from_str(&std::fs::read_to_string(
            dir.join(f),
        )?)?)
    };
    let (camera, init) = (read("camera.json")?, read("init.json")?);
    let k = numbers(&camera["K"]);
    let size = numbers(&camera["size"]);
    let (w, h) = (
        size.first().copied().unwrap_or(640.0),
        size.get(1).copied().unwrap_or(480.0),
    );
    let cam = Camera::new(
        Intrinsics::new(k[0], k[1], k[2], k[3], 0.0)?,
        Distortion::NONE,
        w as u32,
        h as u32,
    )?;
    let (r, c) = (numbers(&init["R_CW"]), numbers(&init["C"]));
    let r_cw = Rotation3::from_matrix(&Matrix3::from_row_slice(&r));
    let mut pose = Pose::new(r_cw, -(r_cw * Vector3::new(c[0], c[1], c[2])));
    let model: CaoModel = CaoModel::parse(&std::fs::read_to_string(dir.join("model.cao"))?)?;
    let wire: Wireframe = Wireframe::from_cao(&model)?;
    let mut frames: Vec<_> = std::fs::read_dir(dir.join("frames"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    frames.sort();
    let mut config = TrackerConfig::default();
    if let Ok(v) = std::env::var("EDGES_CONTRAST_RATIO") {
        config.edges.contrast_ratio = v.parse()?;
    }
    if let Ok(v) = std::env::var("EDGES_SAMPLE_STEP") {
        config.edges.sample_step_px = v.parse()?;
    }
    if let Ok(v) = std::env::var("EDGES_NEAREST") {
        config.edges.nearest_share = v.parse()?;
    }
    if let Ok(v) = std::env::var("EDGES_RANGE") {
        config.edges.range_px = v.parse()?;
    }
    if let Ok(v) = std::env::var("EDGES_POLARITY") {
        config.edges.polarity = v == "1";
    }
    let mut tracker: EdgeTracker = EdgeTracker::new(config);
    println!("frame,ms,r00,r01,r02,r10,r11,r12,r20,r21,r22,tx,ty,tz");
    for (i, f) in frames.iter().enumerate() {
        let g = relais_features::io::read_image(f)?;
        let img = ImageView::new(&g.pixels, g.width, g.height, g.width)?;
        let clock = std::time::Instant::now();
        match tracker.track(
            &img,
            &cam,
            &wire,
            &pose,
            Some(if i == 0 { 8 } else { rounds }),
        ) {
            Ok(p) => pose = p.pose,
            Err(e) => eprintln!("frame {i}: {e} (pose kept)"),
        }
        let ms = if i == 0 {
            0.0
        } else {
            1e3 * clock.elapsed().as_secs_f64()
        };
        let m = pose.r_cw.matrix();
        let t = pose.t_cw;
        println!(
            "{i},{ms:.4},{},{},{},{},{},{},{},{},{},{},{},{}",
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
            t.x,
            t.y,
            t.z
        );
    }
    Ok(())
}
