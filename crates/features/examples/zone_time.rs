//! Times the Harris best-5 corners in 100 zones of 31 × 31 px on the benchmark texture
//! (the `cargo bench` case), printing the median and the fastest of REPEATS runs, so
//! variants can be compared by their minima on a noisy machine:
//! `cargo run --release -p relais-features --example zone_time -- [REPEATS]`.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use relais_features::{corners_in_zone, HarrisConfig, ImageView, Zone};
use relais_test_support::{texture, Rng};
use std::time::Instant;

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .map_or(400, |s| s.parse().expect("REPEATS is a count"));
    let (w, h) = (768, 576);
    let img = texture(w, h, 11);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let harris = HarrisConfig::default();
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h) + w * h];
    // The same zones as benches/features.rs.
    let mut rng = Rng::new(3);
    let zones: Vec<Zone> = (0..100)
        .map(|_| {
            let (x, y) = (rng.uniform(20.0, 748.0), rng.uniform(20.0, 556.0));
            Zone::new(x as f32, y as f32, 15.0).unwrap()
        })
        .collect();
    let mut found = 0;
    let mut times: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            found = zones
                .iter()
                .map(|z| {
                    corners_in_zone::<5>(&view, z, &harris, 1.0, &mut scratch)
                        .map_or(0, |c| c.len())
                })
                .sum::<usize>();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"zones\": 100, \"corners\": {found}, \"median_ms\": {:.4}, \"min_ms\": {:.4}}}",
        times[times.len() / 2],
        times[0]
    );
}
