//! Pyramids and tracking at the thesis's 768 × 576, on a procedural texture moved by a
//! sub-pixel translation: `cargo bench -p relais-klt`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Matrix3;
use relais_features::{best_corners, harris_response, HarrisConfig, ImageView};
use relais_klt::{track, KltConfig, Pyramid, Track, DEFAULT_LEVELS};
use relais_test_support::{texture, warp};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let (w, h) = (768, 576);
    let a = texture(w, h, 5);
    let b = warp(
        &a,
        w,
        h,
        &Matrix3::new(1.0, 0.0, 3.4, 0.0, 1.0, -2.7, 0.0, 0.0, 1.0),
    );
    let va = ImageView::new(&a, w, h, w).unwrap();
    let vb = ImageView::new(&b, w, h, w).unwrap();
    let mut scratch = vec![0.0; HarrisConfig::scratch_len(w, h)];
    let mut response = vec![0.0; w * h];
    harris_response(&va, &HarrisConfig::default(), &mut scratch, &mut response).unwrap();
    let corners =
        best_corners::<500>(&ImageView::new(&response, w, h, w).unwrap(), None, 1.0).unwrap();
    let points: Vec<[f32; 2]> = corners.iter().map(|c| [c.x, c.y]).collect();
    let len = Pyramid::buffer_len(w, h, DEFAULT_LEVELS).unwrap();
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let config = KltConfig::default();
    c.bench_function("pyramid 768x576, 4 levels", |bch| {
        bch.iter(|| Pyramid::build(black_box(&va), DEFAULT_LEVELS, &mut buf_a).map(|p| p.levels()))
    });
    for n in [100usize, 500] {
        let pts = &points[..n.min(points.len())];
        let mut out = vec![Track::default(); pts.len()];
        c.bench_function(&format!("two pyramids + track {n} points 768x576"), |bch| {
            bch.iter(|| {
                let pa = Pyramid::build(&va, DEFAULT_LEVELS, &mut buf_a).unwrap();
                let pb = Pyramid::build(&vb, DEFAULT_LEVELS, &mut buf_b).unwrap();
                track(&pa, &pb, pts, None, &config, &mut out)
            })
        });
    }
}

criterion_group!(klt, benches);
criterion_main!(klt);
