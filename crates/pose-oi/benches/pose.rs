//! Pose solvers on façade scenes: `cargo bench -p relais-pose-oi`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;
use relais_camera_model::Camera;
use relais_pose_oi::{p3p, solve_oi, solve_robust, Init, OiConfig, RobustConfig};
use relais_ransac::SplitMix64;
use relais_test_support::{facade_scene, normalised, Rng};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let camera = Camera::ueye_ui_2220re();
    let mut rng = Rng::new(5);
    for n in [6usize, 42, 200] {
        let scenes: Vec<_> = (0..32)
            .map(|_| facade_scene(&mut rng, &camera, n, 1.0, 0.0))
            .collect();
        let images: Vec<_> = scenes
            .iter()
            .map(|s| normalised(&camera, &s.pixels))
            .collect();
        let its: usize = scenes
            .iter()
            .zip(&images)
            .map(|(s, im)| {
                solve_oi(&s.points_w, im, Init::Auto, &OiConfig::default())
                    .unwrap()
                    .iterations
            })
            .sum();
        eprintln!(
            "n = {n}: mean iterations {:.1}",
            its as f64 / scenes.len() as f64
        );
        let mut k = 0;
        c.bench_function(&format!("OI n={n} (Auto start, 1 px)"), |b| {
            b.iter(|| {
                k = (k + 1) % scenes.len();
                solve_oi(
                    black_box(&scenes[k].points_w),
                    black_box(&images[k]),
                    Init::Auto,
                    &OiConfig::default(),
                )
            })
        });
        c.bench_function(&format!("OI n={n} (tracking start)"), |b| {
            b.iter(|| {
                k = (k + 1) % scenes.len();
                solve_oi(
                    &scenes[k].points_w,
                    &images[k],
                    Init::Pose(scenes[k].truth),
                    &OiConfig::default(),
                )
            })
        });
    }
    let scenes: Vec<_> = (0..32)
        .map(|_| facade_scene(&mut rng, &camera, 42, 1.0, 0.5))
        .collect();
    let mut scratch = vec![Vector2::zeros(); 42];
    let mut mask = vec![false; 42];
    let mut k = 0;
    c.bench_function("robust n=42 50% outliers (P3P-MSAC + OI)", |b| {
        b.iter(|| {
            k = (k + 1) % scenes.len();
            let s = &scenes[k];
            solve_robust(
                &camera,
                &s.points_w,
                &s.pixels,
                &RobustConfig::default(),
                &mut SplitMix64::new(k as u64),
                &mut scratch,
                &mut mask,
            )
        })
    });
    let s = &scenes[0];
    let rays = [s.points_w[30], s.points_w[35], s.points_w[40]].map(|p| s.truth.transform(&p));
    c.bench_function("p3p", |b| {
        b.iter(|| {
            p3p(
                black_box(&[s.points_w[30], s.points_w[35], s.points_w[40]]),
                black_box(&rays),
            )
        })
    });
}

criterion_group!(pose, benches);
criterion_main!(pose);
