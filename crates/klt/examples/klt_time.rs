//! Times pyramids + tracking on two images, as `fixtures/klt/eval_klt.py` times OpenCV:
//! `klt_time A.png B.png POINTS.json REPEATS [--sequence]` prints the median and the
//! minimum in ms. Each run builds both pyramids and tracks; with `--sequence` A's
//! pyramid is built once, before the runs, and each run builds B's and tracks: the cost
//! of a frame in a sequence, whose previous pyramid is kept (as the localizer keeps it).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use relais_features::io::read_image;
use relais_klt::{track, KltConfig, Pyramid, Track, DEFAULT_LEVELS};
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sequence = args.len() == 6 && args[5] == "--sequence";
    assert!(
        args.len() == 5 || sequence,
        "usage: klt_time A B POINTS.json REPEATS [--sequence]"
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
    let mut times = Vec::with_capacity(repeats);
    if sequence {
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
