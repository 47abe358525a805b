//! Times SURF detect (+ describe) and the Harris response on one image, best of 10, one
//! thread: `cargo run --release -p relais-features --features std --example surf_time --
//! IMAGE [LAYERS [THRESHOLD]]` (LAYERS: SURF filter sizes per octave, default 4; THRESHOLD
//! default 400).
//! Used by `fixtures/features/eval_features.py` to time relais beside OpenCV in one run.
#![allow(missing_docs)]

use relais_features::io::read_image;
use relais_features::surf::{self, describe, describe_with, Sampling, SurfConfig};
use relais_features::{harris_response, HarrisConfig, IntegralImage};
use std::time::Instant;

fn best_ms(mut f: impl FnMut()) -> f64 {
    (0..10)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: surf_time IMAGE [LAYERS [THRESHOLD]]");
    let layers = std::env::args()
        .nth(2)
        .map_or(4, |s| s.parse().expect("LAYERS is a count"));
    let image = read_image(std::path::Path::new(&path)).expect("readable PGM or PNG");
    let view = image.view().expect("valid image");
    let (w, h) = (image.width, image.height);
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    let threshold = std::env::args()
        .nth(3)
        .map_or(400.0, |s| s.parse().expect("THRESHOLD is a number"));
    let config = SurfConfig::default()
        .with_layers(layers)
        .with_threshold(threshold);
    let mut buffer = vec![0.0f32; config.buffer_len(w, h)];
    let mut count = 0;
    let detect = best_ms(|| {
        let ii = IntegralImage::compute(&view, &mut table).expect("integral");
        count = surf::detect::<8192>(&ii, &config, &mut buffer)
            .expect("detect")
            .len();
    });
    let full = best_ms(|| {
        let ii = IntegralImage::compute(&view, &mut table).expect("integral");
        let kps = surf::detect::<8192>(&ii, &config, &mut buffer).expect("detect");
        let s: f32 = kps.iter().map(|k| describe(&ii, k).0[0]).sum();
        std::hint::black_box(s);
    });
    let nearest = best_ms(|| {
        let ii = IntegralImage::compute(&view, &mut table).expect("integral");
        let kps = surf::detect::<8192>(&ii, &config, &mut buffer).expect("detect");
        let s: f32 = kps
            .iter()
            .map(|k| describe_with(&ii, k, Sampling::Nearest).0[0])
            .sum();
        std::hint::black_box(s);
    });
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h)];
    let mut response = vec![0.0f32; w * h];
    let harris = best_ms(|| {
        harris_response(&view, &HarrisConfig::default(), &mut scratch, &mut response)
            .expect("harris")
    });
    println!("relais_time_ms {full:.1} {detect:.1} {count} {harris:.2} {nearest:.1}");
}
