//! GP predict and fit at the thesis's sizes (N = 5 samples, D = 5 inputs, M = 5 outputs):
//! `cargo bench -p relais-gp-predict`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use relais_gp_predict::{FitOptions, GaussianProcess, GpConfig, Kernel, KernelKind};
use std::hint::black_box;

fn window() -> GaussianProcess<5, 5, 5> {
    let kernel = Kernel::new(KernelKind::SquaredExponential, 1.0, [2.0; 5], 0.05);
    let mut gp = GaussianProcess::<5, 5, 5>::new(GpConfig::new(kernel)).unwrap();
    for i in 0..5 {
        let t = i as f64;
        let x = [t, 0.5 * t, (0.3 * t).sin(), 0.1 * t * t, 1.0 - t];
        let y = [0.9 + 0.1 * t, -0.4, 0.2 * (0.5 * t).cos(), 0.01 * t, 0.3];
        gp.push(x, y).unwrap();
    }
    gp
}

fn benches(c: &mut Criterion) {
    let gp = window();
    let q = [2.5, 1.2, 0.7, 0.6, -1.5];
    c.bench_function("GP predict N=5 D=5 M=5 (factorise + predict)", |b| {
        b.iter(|| gp.predict(black_box(&q)).map(|p| p.mean[0]))
    });
    let post = gp.posterior().unwrap();
    c.bench_function("GP predict N=5 D=5 M=5 (factorised posterior)", |b| {
        b.iter(|| post.predict(black_box(&q)).map(|p| p.mean[0]))
    });
    let options = FitOptions::default();
    c.bench_function("GP fit N=5 D=5 M=5, 20 iterations", |b| {
        b.iter(|| {
            let mut g = gp.clone();
            g.fit(black_box(&options))
                .map(|r| r.log_marginal_likelihood)
        })
    });
}

criterion_group!(gp, benches);
criterion_main!(gp);
