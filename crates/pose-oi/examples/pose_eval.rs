//! The pose accuracy and speed protocol of `docs/benchmarks.md`: façade scenes through
#![allow(missing_docs, clippy::unwrap_used)]
//! the thesis camera (SPEC §1), 6 / 42 / 200 points 20–50 m away, Gaussian pixel noise,
//! uniform outliers, ≥ 300 scenes per row. Writes the scenes to `target/pose-eval/` for
//! `fixtures/pose-oi/eval_opencv.py` (OpenCV on the same scenes) and prints our rows.
//!
//! `cargo run --release -p relais-pose-oi --example pose_eval [scenes-per-row]`

use nalgebra::Vector2;
use relais_camera_model::Camera;
use relais_pose_oi::{solve_pose, solve_robust, Init, OiConfig, RobustConfig};
use relais_ransac::SplitMix64;
use relais_test_support::{facade_scene, pose_errors, Rng, Scene};
use serde_json::json;
use std::time::Instant;

/// A rotation error above this (degrees) counts as a failure.
const FAILURE_DEG: f64 = 5.0;

struct Row {
    n: usize,
    noise: f64,
    outliers: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Errors and times of one method on one row.
#[derive(Default)]
struct Tally {
    rot: Vec<f64>,
    pos: Vec<f64>,
    times: Vec<f64>,
    failures: usize,
}

impl Tally {
    fn push(&mut self, errors: Option<(f64, f64)>, micros: f64) {
        let (r, p) = errors.unwrap_or((180.0, 1e3));
        self.failures += usize::from(r > FAILURE_DEG);
        self.rot.push(r);
        self.pos.push(p);
        self.times.push(micros);
    }

    fn print(mut self, name: &str, row: &Row) {
        let total = self.rot.len();
        println!(
            "{:>4} {:>4.1} {:>4.0}% {:<22} {:>9.4}° {:>9.4} m {:>6.2}% {:>9.2} µs",
            row.n,
            row.noise,
            row.outliers * 100.0,
            name,
            median(&mut self.rot),
            median(&mut self.pos),
            100.0 * self.failures as f64 / total as f64,
            median(&mut self.times),
        );
    }
}

fn scene_json(s: &Scene) -> serde_json::Value {
    json!({
        "R": s.truth.r_cw.matrix().row_iter().map(|r| vec![r[0], r[1], r[2]]).collect::<Vec<_>>(),
        "t": [s.truth.t_cw.x, s.truth.t_cw.y, s.truth.t_cw.z],
        "points3d": s.points_w.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
        "points2d": s.pixels.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
    })
}

fn main() {
    let per_row: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let camera = Camera::ueye_ui_2220re();
    let mut rows = Vec::new();
    for n in [6, 42, 200] {
        for noise in [0.5, 1.0, 2.0] {
            rows.push(Row {
                n,
                noise,
                outliers: 0.0,
            });
        }
    }
    for n in [42, 200] {
        for outliers in [0.3, 0.5] {
            rows.push(Row {
                n,
                noise: 1.0,
                outliers,
            });
        }
    }
    let mut all = Vec::new();
    println!("   n  px  out  method                 med rot     med pos   fail   med time");
    for (index, row) in rows.iter().enumerate() {
        let mut rng = Rng::new(1000 + index as u64);
        let scenes: Vec<Scene> = (0..per_row)
            .map(|_| facade_scene(&mut rng, &camera, row.n, row.noise, row.outliers))
            .collect();
        if row.outliers == 0.0 {
            let mut tally = Tally::default();
            let mut scratch = vec![Vector2::zeros(); row.n];
            for s in &scenes {
                let start = Instant::now();
                // Pixels in, pose out, as OpenCV's solvePnP: undistortion, OI, refinement.
                let sol = solve_pose(
                    &camera,
                    &s.points_w,
                    &s.pixels,
                    Init::Auto,
                    &OiConfig::default(),
                    &mut scratch,
                );
                let micros = start.elapsed().as_secs_f64() * 1e6;
                tally.push(
                    sol.ok().map(|(sol, _)| pose_errors(&sol.pose, &s.truth)),
                    micros,
                );
            }
            tally.print("relais OI", row);
        }
        if row.n >= 42 {
            let mut tally = Tally::default();
            let mut scratch = vec![Vector2::zeros(); row.n];
            let mut mask = vec![false; row.n];
            let config = RobustConfig::default().with_threshold_px(3.0 * row.noise.max(1.0));
            for (k, s) in scenes.iter().enumerate() {
                let mut rng = SplitMix64::new(k as u64);
                let start = Instant::now();
                let sol = solve_robust(
                    &camera,
                    &s.points_w,
                    &s.pixels,
                    &config,
                    &mut rng,
                    &mut scratch,
                    &mut mask,
                );
                let micros = start.elapsed().as_secs_f64() * 1e6;
                tally.push(
                    sol.ok()
                        .flatten()
                        .map(|sol| pose_errors(&sol.pose, &s.truth)),
                    micros,
                );
            }
            tally.print("relais P3P-MSAC + OI", row);
        }
        all.push(json!({
            "n": row.n, "noise_px": row.noise, "outliers": row.outliers,
            "scenes": scenes.iter().map(scene_json).collect::<Vec<_>>(),
        }));
    }
    let k = camera.intrinsics();
    let d = camera.distortion().coefficients();
    let out = json!({
        "K": [k.fx, k.fy, k.cx, k.cy],
        "dist": d,
        "failure_deg": FAILURE_DEG,
        "rows": all,
    });
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/pose-eval");
    std::fs::create_dir_all(dir).expect("create target/pose-eval");
    std::fs::write(format!("{dir}/scenes.json"), out.to_string()).expect("write scenes");
    eprintln!("scenes written to {dir}/scenes.json");
}
