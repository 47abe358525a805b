//! Detector, descriptor and homography speed at the thesis's 768 × 576:
//! `cargo bench -p relais-features`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix3, Vector2};
use relais_features::surf::{self, describe, describe_with, Sampling, SurfConfig};
use relais_features::{
    corners_in_zone, estimate_homography, harris_response, HarrisConfig, ImageView, IntegralImage,
    Zone,
};
use relais_ransac::SplitMix64;
use relais_test_support::{texture, Rng};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let (w, h) = (768, 576);
    let img = texture(w, h, 11);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    c.bench_function("integral image 768x576", |b| {
        b.iter(|| IntegralImage::compute(black_box(&view), &mut table).map(|_| ()))
    });
    // The default threshold (400, OpenCV's scale); on this texture it gives about as many
    // keypoints as on scikit-image's astronaut (see docs/features.md for that image).
    let config = SurfConfig::default();
    let mut buffer = vec![0.0f32; config.buffer_len(w, h)];
    {
        let ii = IntegralImage::compute(&view, &mut table).unwrap();
        let kps = surf::detect::<4000>(&ii, &config, &mut buffer).unwrap();
        eprintln!("SURF keypoints at threshold 400: {}", kps.len());
    }
    c.bench_function("SURF detect 768x576", |b| {
        b.iter(|| {
            let ii = IntegralImage::compute(&view, &mut table).unwrap();
            surf::detect::<4000>(&ii, &config, &mut buffer).map(|k| k.len())
        })
    });
    c.bench_function("SURF detect + describe 768x576", |b| {
        b.iter(|| {
            let ii = IntegralImage::compute(&view, &mut table).unwrap();
            let kps = surf::detect::<4000>(&ii, &config, &mut buffer).unwrap();
            kps.iter().map(|k| describe(&ii, k).0[0]).sum::<f32>()
        })
    });
    c.bench_function("SURF detect + describe 768x576 (nearest sampling)", |b| {
        b.iter(|| {
            let ii = IntegralImage::compute(&view, &mut table).unwrap();
            let kps = surf::detect::<4000>(&ii, &config, &mut buffer).unwrap();
            kps.iter()
                .map(|k| describe_with(&ii, k, Sampling::Nearest).0[0])
                .sum::<f32>()
        })
    });
    let harris = HarrisConfig::default();
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h) + w * h];
    let mut response = vec![0.0f32; w * h];
    c.bench_function("Harris response 768x576", |b| {
        b.iter(|| harris_response(black_box(&view), &harris, &mut scratch, &mut response))
    });
    let mut rng = Rng::new(3);
    let zones: Vec<Zone> = (0..100)
        .map(|_| {
            Zone::new(
                rng.uniform(20.0, 748.0) as f32,
                rng.uniform(20.0, 556.0) as f32,
                15.0,
            )
            .unwrap()
        })
        .collect();
    c.bench_function("Harris best-5 in 100 zones of 31x31", |b| {
        b.iter(|| {
            zones
                .iter()
                .map(|z| {
                    corners_in_zone::<5>(&view, z, &harris, 1.0, &mut scratch)
                        .map_or(0, |c| c.len())
                })
                .sum::<usize>()
        })
    });
    let hm = Matrix3::new(0.95, -0.2, 30.0, 0.18, 1.02, -12.0, 1e-4, -5e-5, 1.0);
    let a: Vec<Vector2<f64>> = (0..500)
        .map(|_| Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0)))
        .collect();
    let bpts: Vec<Vector2<f64>> = a
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i % 10 < 3 {
                Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0))
            } else {
                let q = hm * nalgebra::Vector3::new(p.x, p.y, 1.0);
                Vector2::new(q.x / q.z + rng.gaussian(0.5), q.y / q.z + rng.gaussian(0.5))
            }
        })
        .collect();
    let mut mask = vec![false; 500];
    let est = estimate_homography(&a, &bpts, 3.0, 1000, &mut SplitMix64::new(1), &mut mask)
        .unwrap()
        .unwrap();
    eprintln!(
        "homography: {} inliers, median transfer error {:.3} px, {} iterations",
        est.inlier_count, est.median_error_px, est.iterations
    );
    c.bench_function("homography RANSAC 500 matches 30% outliers", |b| {
        b.iter(|| estimate_homography(&a, &bpts, 3.0, 1000, &mut SplitMix64::new(1), &mut mask))
    });
}

criterion_group!(features, benches);
criterion_main!(features);
