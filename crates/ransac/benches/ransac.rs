//! Robust fits: `cargo bench -p relais-ransac`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use rand_core::RngCore;
use relais_ransac::{ransac, Config, LineEstimator, PlaneEstimator, SplitMix64};
use std::hint::black_box;

fn uniform(rng: &mut SplitMix64) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

fn benches(c: &mut Criterion) {
    let mut rng = SplitMix64::new(1);
    let line: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            let x = uniform(&mut rng) * 40.0 - 20.0;
            if i % 2 == 0 {
                [x, 0.5 * x + 1.0 + (uniform(&mut rng) - 0.5) * 0.05]
            } else {
                [x, uniform(&mut rng) * 100.0 - 50.0]
            }
        })
        .collect();
    let plane: Vec<[f64; 3]> = (0..300)
        .map(|i| {
            let (x, y) = (uniform(&mut rng) * 30.0, uniform(&mut rng) * 30.0);
            if i % 10 < 6 {
                [x, y, 0.01 * (uniform(&mut rng) - 0.5)]
            } else {
                [x, y, uniform(&mut rng) * 20.0]
            }
        })
        .collect();
    let mut mask = vec![false; 300];
    c.bench_function("line 200 points 50% outliers (MSAC+LO)", |b| {
        b.iter(|| {
            ransac(
                &LineEstimator::new(black_box(&line)),
                &Config::new(0.1),
                &mut SplitMix64::new(3),
                &mut mask,
            )
        })
    });
    c.bench_function("plane 300 points 40% outliers (MSAC+LO)", |b| {
        b.iter(|| {
            ransac(
                &PlaneEstimator::new(black_box(&plane)),
                &Config::new(0.02),
                &mut SplitMix64::new(3),
                &mut mask,
            )
        })
    });
}

criterion_group!(ransac_benches, benches);
criterion_main!(ransac_benches);
