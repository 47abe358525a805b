//! The consensus retry (`KltConfig::consensus_retry`): points whose first search went
//! astray are found again from their neighbours' motion, and nothing else changes.

use relais_features::ImageView;
use relais_klt::{track, KltConfig, Pyramid, Status, Track};
use relais_test_support::Rng;

const W: usize = 320;
const H: usize = 240;
const LEVELS: usize = 4;

/// An aperiodic field of random Gaussian blobs of 2–9 px (texture at every level, no
/// period a large motion could alias onto), moved by `shift`: grey level at (x, y).
fn blobs(seed: u64, shift: (f64, f64)) -> Vec<u8> {
    let mut rng = Rng::new(seed);
    let spots: Vec<(f64, f64, f64, f64)> = (0..900)
        .map(|_| {
            (
                rng.uniform(-40.0, W as f64 + 40.0),
                rng.uniform(-40.0, H as f64 + 40.0),
                rng.uniform(-70.0, 70.0),
                rng.uniform(2.0, 9.0),
            )
        })
        .collect();
    let mut img = vec![128.0f64; W * H];
    for (cx, cy, amp, s) in spots {
        let r = (3.0 * s) as isize + 1;
        let (ix, iy) = ((cx + shift.0) as isize, (cy + shift.1) as isize);
        for y in (iy - r).max(0)..(iy + r).min(H as isize) {
            for x in (ix - r).max(0)..(ix + r).min(W as isize) {
                let dx = x as f64 - cx - shift.0;
                let dy = y as f64 - cy - shift.1;
                img[y as usize * W + x as usize] +=
                    amp * (-(dx * dx + dy * dy) / (2.0 * s * s)).exp();
            }
        }
    }
    img.iter()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect()
}

fn run(a: &[u8], b: &[u8], points: &[[f32; 2]], config: &KltConfig) -> Vec<Track> {
    let len = Pyramid::buffer_len(W, H, LEVELS).unwrap();
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let pa = Pyramid::build(&ImageView::new(a, W, H, W).unwrap(), LEVELS, &mut buf_a).unwrap();
    let pb = Pyramid::build(&ImageView::new(b, W, H, W).unwrap(), LEVELS, &mut buf_b).unwrap();
    let mut out = vec![Track::default(); points.len()];
    track(&pa, &pb, points, None, config, &mut out).unwrap();
    out
}

/// A 16.5 px grid over the whole image, edges included, and which of its points stay
/// 12 px inside the image once moved by `shift`.
fn grid(shift: (f64, f64)) -> (Vec<[f32; 2]>, Vec<bool>) {
    let pts: Vec<[f32; 2]> = (0..20)
        .flat_map(|i| (0..15).map(move |j| [3.0 + 16.5 * i as f32, 3.0 + 16.5 * j as f32]))
        .collect();
    let inside = |v: f32, len: usize| v >= 12.0 && v <= len as f32 - 13.0;
    let keep = pts
        .iter()
        .map(|p| inside(p[0] + shift.0 as f32, W) && inside(p[1] + shift.1 as f32, H))
        .collect();
    (pts, keep)
}

/// Whether each point is tracked within 0.1 px of its true position.
fn found(out: &[Track], pts: &[[f32; 2]], shift: (f64, f64)) -> Vec<bool> {
    out.iter()
        .zip(pts)
        .map(|(t, p)| {
            let (ex, ey) = (t.x - p[0] - shift.0 as f32, t.y - p[1] - shift.1 as f32);
            t.status == Status::Tracked && (ex * ex + ey * ey).sqrt() < 0.1
        })
        .collect()
}

#[test]
fn points_whose_first_search_went_astray_are_found_from_the_consensus() {
    // Motions of 25–30 px over four levels: windows half over the edge lose their way
    // on the coarse levels (out of the image, or onto the wrong blob).
    let (mut missed_without, mut total) = (0, 0);
    for seed in [1u64, 2, 3] {
        for shift in [(25.5, -15.8), (18.25, 19.5)] {
            let (a, b) = (blobs(seed, (0.0, 0.0)), blobs(seed, shift));
            let (pts, keep) = grid(shift);
            let mut off = KltConfig::default();
            off.consensus_retry = false;
            let without = found(&run(&a, &b, &pts, &off), &pts, shift);
            let with = found(&run(&a, &b, &pts, &KltConfig::default()), &pts, shift);
            for i in 0..pts.len() {
                // The retry never loses a point the first search found ...
                assert!(
                    with[i] || !without[i],
                    "seed {seed} {shift:?}: {:?}",
                    pts[i]
                );
                if keep[i] {
                    // ... and finds every point that stays inside.
                    assert!(with[i], "seed {seed} {shift:?}: {:?} not found", pts[i]);
                    total += 1;
                    missed_without += usize::from(!without[i]);
                }
            }
        }
    }
    // Without it some are missed (else this test would not exercise the retry).
    assert!(
        missed_without > 0 && total > 1000,
        "{missed_without} of {total}"
    );
}

#[test]
fn too_few_tracked_points_leave_the_first_pass_as_it_is() {
    // Three points the first search misses (20 px below the top edge once moved, the
    // coarse levels leave the image) and three it finds: six points, below
    // CONSENSUS_MIN, so no consensus and the same results with and without the retry.
    let shift = (25.5, -15.8);
    let (a, b) = (blobs(1, (0.0, 0.0)), blobs(1, shift));
    let (pts, _) = grid(shift);
    let few: Vec<[f32; 2]> = [152, 167, 182, 100, 101, 102].map(|i| pts[i]).to_vec();
    assert!(few.len() < relais_klt::CONSENSUS_MIN);
    let mut off = KltConfig::default();
    off.consensus_retry = false;
    let first = run(&a, &b, &few, &off);
    assert_eq!(
        found(&first, &few, shift),
        [false, false, false, true, true, true]
    );
    assert_eq!(run(&a, &b, &few, &KltConfig::default()), first);
}

#[test]
fn first_search_on_sparse_texture() {
    // The first search alone (no retry) on sparse blobs moved by 12–30 px: few points
    // lost, and few of them tracked to a wrong place. This tracker loses 110 of the 3640
    // points that stay inside, 46 of them tracked more than 0.1 px off (44 with uniform
    // window weights); the bounds leave a margin. The coarse-level speed-ups measured and
    // not kept (docs/benchmarks.md: on-grid coarse windows, central differences, stopping
    // at 0.2 px) gave 162 / 81 up to 622 / 432.
    let (mut lost, mut mistracked, mut total) = (0, 0, 0);
    let mut first_only = KltConfig::default();
    first_only.consensus_retry = false;
    for seed in 1..=4u64 {
        for shift in [(25.5, -15.8), (-28.0, 12.5), (18.0, 24.0), (-12.3, -9.7)] {
            let (a, b) = (blobs(seed, (0.0, 0.0)), blobs(seed, shift));
            let (pts, keep) = grid(shift);
            let out = run(&a, &b, &pts, &first_only);
            let ok = found(&out, &pts, shift);
            for i in (0..pts.len()).filter(|&i| keep[i]) {
                total += 1;
                if !ok[i] {
                    lost += 1;
                    mistracked += usize::from(out[i].status == Status::Tracked);
                }
            }
        }
    }
    assert_eq!(total, 3640);
    // `cargo test -p relais-klt --test retry first_search -- --nocapture` shows the counts.
    eprintln!("first search: {lost} of {total} lost, {mistracked} of them tracked off");
    assert!(
        lost <= 130 && mistracked <= 65,
        "{lost} lost, {mistracked} of them tracked off, of {total}"
    );
}
