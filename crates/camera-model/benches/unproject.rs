//! Undistortion of 1200 pixels, the thesis's point budget scale:
#![allow(missing_docs, clippy::unwrap_used)]
//! `cargo bench -p relais-camera-model`. `scripts/bench-opencv.sh` times OpenCV's
//! `undistortPoints` on the same pixels in the same run and reports the ratio.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use std::hint::black_box;

/// A 40 × 30 grid over the 768 × 576 image (the same grid as the OpenCV script).
fn grid() -> Vec<Vector2<f64>> {
    (0..30)
        .flat_map(|j| {
            (0..40).map(move |i| Vector2::new(i as f64 * 767.0 / 39.0, j as f64 * 575.0 / 29.0))
        })
        .collect()
}

fn wide() -> Camera {
    Camera::new(
        Intrinsics::new(620.0, 615.0, 390.0, 282.0, 0.0).unwrap(),
        Distortion::new(-0.28, 0.09, 0.0012, -0.0008, -0.012).unwrap(),
        768,
        576,
    )
    .unwrap()
}

fn benches(c: &mut Criterion) {
    let pixels = grid();
    for (name, cam) in [("ueye", Camera::ueye_ui_2220re()), ("wide", wide())] {
        let mut out = vec![Vector2::zeros(); pixels.len()];
        c.bench_function(
            &format!("undistort 1200 px converged 1e-10 ({name})"),
            |b| {
                b.iter(|| {
                    for (o, p) in out.iter_mut().zip(&pixels) {
                        *o = cam.undistort(black_box(p)).unwrap();
                    }
                })
            },
        );
        let points: Vec<Vector3<f64>> = out
            .iter()
            .map(|n| Vector3::new(n.x, n.y, 1.0) * 20.0)
            .collect();
        let mut px = vec![Vector2::zeros(); points.len()];
        c.bench_function(&format!("project 1200 points ({name})"), |b| {
            b.iter(|| {
                for (o, p) in px.iter_mut().zip(&points) {
                    *o = cam.project(black_box(p)).unwrap();
                }
            })
        });
    }
}

criterion_group!(unproject, benches);
criterion_main!(unproject);
