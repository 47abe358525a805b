//! The homography benchmark's matches (500, 30 % outliers, σ = 0.5 px on B) written to a
//! JSON file for `fixtures/features/homography_opencv.py`, and relais's time and accuracy
//! on them: `homography_time OUT.json REPEATS`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Vector2, Vector3};
use relais_features::estimate_homography;
use relais_ransac::SplitMix64;
use relais_test_support::Rng;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(args.len() == 3, "usage: homography_time OUT.json REPEATS");
    let repeats: usize = args[2].parse().expect("repeats");
    // The same construction as benches/features.rs.
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        rng.uniform(20.0, 748.0);
        rng.uniform(20.0, 556.0);
    }
    let hm = Matrix3::new(0.95, -0.2, 30.0, 0.18, 1.02, -12.0, 1e-4, -5e-5, 1.0);
    let a: Vec<Vector2<f64>> = (0..500)
        .map(|_| Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0)))
        .collect();
    let b: Vec<Vector2<f64>> = a
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i % 10 < 3 {
                Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0))
            } else {
                let q = hm * Vector3::new(p.x, p.y, 1.0);
                Vector2::new(q.x / q.z + rng.gaussian(0.5), q.y / q.z + rng.gaussian(0.5))
            }
        })
        .collect();
    let mut mask = vec![false; a.len()];
    let mut times = Vec::with_capacity(repeats);
    let mut est = None;
    for _ in 0..repeats {
        let start = Instant::now();
        est = estimate_homography(&a, &b, 3.0, 1000, &mut SplitMix64::new(1), &mut mask).unwrap();
        times.push(start.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(f64::total_cmp);
    let est = est.expect("a homography");
    // Accuracy against the true H on the true inliers, one-way in B.
    let mut err: Vec<f64> = a
        .iter()
        .enumerate()
        .filter(|(i, _)| i % 10 >= 3)
        .map(|(_, p)| {
            let t = hm * Vector3::new(p.x, p.y, 1.0);
            (est.h.apply(p).unwrap() - Vector2::new(t.x / t.z, t.y / t.z)).norm()
        })
        .collect();
    err.sort_by(f64::total_cmp);
    let pts = |v: &[Vector2<f64>]| v.iter().map(|p| vec![p.x, p.y]).collect::<Vec<_>>();
    let truth: Vec<Vec<f64>> = (0..3)
        .map(|r| (0..3).map(|c| hm[(r, c)]).collect())
        .collect();
    let json = serde_json::json!({"a": pts(&a), "b": pts(&b), "H": truth});
    std::fs::write(&args[1], json.to_string()).expect("write");
    println!(
        "{{\"median_us\": {:.1}, \"inliers\": {}, \"median_error_vs_truth_px\": {:.4}, \"median_symmetric_transfer_px\": {:.4}}}",
        times[times.len() / 2],
        est.inlier_count,
        err[err.len() / 2],
        est.median_error_px
    );
}
