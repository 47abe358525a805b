//! Times pyramids + tracking on two images, as `fixtures/klt/eval_klt.py` times OpenCV:
//! `klt_time A.png B.png POINTS.json REPEATS [--sequence | --split]` prints the median and
//! the minimum in ms. Each run builds both pyramids and tracks; with `--sequence` A's
//! pyramid is built once, before the runs, and each run builds B's and tracks: the cost
//! of a frame in a sequence, whose previous pyramid is kept (as the localizer keeps it).
//! `--split` prints the minima of the parts instead: one pyramid of A with 1 to 4 levels
//! (each level's cost is the difference to the one before; level 0 is the image itself),
//! the same pyramid built in a `PyramidBuffer` (which copies the image as f32, as the
//! localizer's do), the two pyramids, tracking right after they are built, and tracking
//! again on the same pyramids (in cache).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use relais_features::io::{read_image, GrayImage};
use relais_klt::{track, KltConfig, Pyramid, PyramidBuffer, Track, DEFAULT_LEVELS};
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(5).map(String::as_str);
    assert!(
        args.len() == 5 || (args.len() == 6 && matches!(mode, Some("--sequence" | "--split"))),
        "usage: klt_time A B POINTS.json REPEATS [--sequence | --split]"
    );
    let a = read_image(Path::new(&args[1])).expect("image A");
    let b = read_image(Path::new(&args[2])).expect("image B");
    let text = std::fs::read_to_string(&args[3]).expect("points file");
    let json: serde_json::Value = serde_json::from_str(&text).expect("points JSON");
    let points: Vec<[f32; 2]> = json
        .as_array()
        .expect("array")
        .iter()
        .map(|p| [p[0].as_f64().unwrap() as f32, p[1].as_f64().unwrap() as f32])
        .collect();
    let repeats: usize = args[4].parse().expect("repeats");
    let (w, h) = (a.width, a.height);
    let len = Pyramid::buffer_len(w, h, DEFAULT_LEVELS).unwrap();
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let mut out = vec![Track::default(); points.len()];
    let config = KltConfig::default();
    if mode == Some("--split") {
        split(&a, &b, &points, repeats, &config);
        return;
    }
    let mut times = Vec::with_capacity(repeats);
    if mode == Some("--sequence") {
        let pa = Pyramid::build(&a.view().unwrap(), DEFAULT_LEVELS, &mut buf_a).unwrap();
        for _ in 0..repeats {
            let start = Instant::now();
            let pb = Pyramid::build(&b.view().unwrap(), DEFAULT_LEVELS, &mut buf_b).unwrap();
            track(&pa, &pb, &points, None, &config, &mut out).unwrap();
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    } else {
        for _ in 0..repeats {
            let start = Instant::now();
            let pa = Pyramid::build(&a.view().unwrap(), DEFAULT_LEVELS, &mut buf_a).unwrap();
            let pb = Pyramid::build(&b.view().unwrap(), DEFAULT_LEVELS, &mut buf_b).unwrap();
            track(&pa, &pb, &points, None, &config, &mut out).unwrap();
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"points\": {}, \"median_ms\": {:.4}, \"min_ms\": {:.4}}}",
        points.len(),
        times[times.len() / 2],
        times[0]
    );
}

/// `--split`: the minima, in ms, of the pyramids by levels and of the tracking.
fn split(a: &GrayImage, b: &GrayImage, points: &[[f32; 2]], repeats: usize, config: &KltConfig) {
    let best = |f: &mut dyn FnMut()| {
        (0..repeats)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64() * 1e3
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (w, h) = (a.width, a.height);
    let mut by_levels = Vec::new();
    for levels in 1..=DEFAULT_LEVELS {
        let mut buf = vec![0.0; Pyramid::buffer_len(w, h, levels).unwrap()];
        by_levels.push(best(&mut || {
            Pyramid::build(&a.view().unwrap(), levels, &mut buf).unwrap();
        }));
    }
    let kept_len = PyramidBuffer::<Vec<f32>>::buffer_len(w, h, DEFAULT_LEVELS).unwrap();
    let mut kept = PyramidBuffer::new(vec![0.0; kept_len]);
    let buffered = best(&mut || {
        kept.build(&a.view().unwrap(), DEFAULT_LEVELS).unwrap();
    });
    let len = Pyramid::buffer_len(w, h, DEFAULT_LEVELS).unwrap();
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let mut out = vec![Track::default(); points.len()];
    let (mut pyramids, mut fresh, mut again) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let start = Instant::now();
        let pa = Pyramid::build(&a.view().unwrap(), DEFAULT_LEVELS, &mut buf_a).unwrap();
        let pb = Pyramid::build(&b.view().unwrap(), DEFAULT_LEVELS, &mut buf_b).unwrap();
        let built = start.elapsed().as_secs_f64() * 1e3;
        track(&pa, &pb, points, None, config, &mut out).unwrap();
        let tracked = start.elapsed().as_secs_f64() * 1e3;
        track(&pa, &pb, points, None, config, &mut out).unwrap();
        let twice = start.elapsed().as_secs_f64() * 1e3;
        pyramids = pyramids.min(built);
        fresh = fresh.min(tracked - built);
        again = again.min(twice - tracked);
    }
    let levels: Vec<String> = by_levels.iter().map(|t| format!("{t:.4}")).collect();
    println!(
        "{{\"points\": {}, \"pyramid_by_levels_ms\": [{}], \"pyramid_buffer_ms\": {buffered:.4}, \"two_pyramids_ms\": {pyramids:.4}, \"track_ms\": {fresh:.4}, \"track_again_ms\": {again:.4}}}",
        points.len(),
        levels.join(", ")
    );
}
