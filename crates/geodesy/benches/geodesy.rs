//! Conversions per point: `cargo bench -p relais-geodesy`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use relais_geodesy::{Ellipsoid, Geodetic, LambertProjection, LocalFrame, Projected};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let l93 = LambertProjection::lambert93();
    let l2e = LambertProjection::lambert2_etendu();
    let p = Geodetic::from_degrees(48.6244, 2.4444, 80.0).unwrap();
    let (xy93, h93) = l93.from_wgs84(&p).unwrap();
    let (xy2e, h2e) = l2e.from_wgs84(&p).unwrap();
    let frame = LocalFrame::new(
        Ellipsoid::WGS84,
        Geodetic::from_degrees(48.62, 2.44, 70.0).unwrap(),
    )
    .unwrap();

    c.bench_function("lambert93 forward", |b| {
        b.iter(|| l93.from_wgs84(black_box(&p)))
    });
    c.bench_function("lambert93 inverse", |b| {
        b.iter(|| l93.to_wgs84(black_box(&xy93), black_box(h93)))
    });
    c.bench_function("lambert2e forward", |b| {
        b.iter(|| l2e.from_wgs84(black_box(&p)))
    });
    c.bench_function("lambert2e inverse", |b| {
        b.iter(|| l2e.to_wgs84(black_box(&Projected { ..xy2e }), black_box(h2e)))
    });
    c.bench_function("enu forward", |b| b.iter(|| frame.to_enu(black_box(&p))));
}

criterion_group!(geodesy, benches);
criterion_main!(geodesy);
