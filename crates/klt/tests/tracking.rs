//! Tracking on images whose motion is known exactly.

use nalgebra::Matrix3;
use proptest::prelude::*;
use relais_features::{
    best_corners, harris_response, CornerMeasure, HarrisConfig, ImageView, Zone,
};
use relais_klt::{
    track, track_with, KltConfig, KltError, KltScratch, Motion, Pyramid, Source, Status, Track,
};
use relais_test_support::{texture, warp};

const W: usize = 160;
const H: usize = 120;

/// Blob centres, amplitudes and widths of a smooth aperiodic intensity field.
fn blobs() -> &'static [(f64, f64, f64, f64)] {
    static BLOBS: std::sync::OnceLock<Vec<(f64, f64, f64, f64)>> = std::sync::OnceLock::new();
    BLOBS.get_or_init(|| {
        let mut rng = relais_test_support::Rng::new(77);
        (0..300)
            .map(|_| {
                (
                    rng.uniform(-60.0, W as f64 + 60.0),
                    rng.uniform(-60.0, H as f64 + 60.0),
                    rng.uniform(-80.0, 80.0),
                    rng.uniform(3.0, 5.0),
                )
            })
            .collect()
    })
}

/// A smooth, aperiodic intensity field with strong gradients: Gaussian blobs, squashed
/// into 18–238 so that no region saturates flat.
fn field(x: f64, y: f64) -> f64 {
    let mut v = 0.0;
    for &(cx, cy, amp, s) in blobs() {
        let d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if d2 < 25.0 * s * s {
            v += amp * (-d2 / (2.0 * s * s)).exp();
        }
    }
    128.0 + 110.0 * (v / 110.0).tanh()
}

/// The field sampled at (x − dx, y − dy): the image moved by (dx, dy) exactly, rounded
/// to u8.
fn smooth(dx: f64, dy: f64) -> Vec<u8> {
    (0..W * H)
        .map(|i| {
            field((i % W) as f64 - dx, (i / W) as f64 - dy)
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect()
}

struct Pair {
    buf_a: Vec<f32>,
    buf_b: Vec<f32>,
}

impl Pair {
    fn new(levels: usize) -> Self {
        let len = Pyramid::buffer_len(W, H, levels).unwrap();
        Pair {
            buf_a: vec![0.0; len],
            buf_b: vec![0.0; len],
        }
    }

    fn run<T: relais_klt::Pixel>(
        &mut self,
        a: &[T],
        b: &[T],
        levels: usize,
        points: &[[f32; 2]],
        hints: Option<&[[f32; 2]]>,
        config: &KltConfig,
    ) -> Vec<Track> {
        let pa = Pyramid::build(
            &ImageView::new(a, W, H, W).unwrap(),
            levels,
            &mut self.buf_a,
        )
        .unwrap();
        let pb = Pyramid::build(
            &ImageView::new(b, W, H, W).unwrap(),
            levels,
            &mut self.buf_b,
        )
        .unwrap();
        let mut out = vec![Track::default(); points.len()];
        track(&pa, &pb, points, hints, config, &mut out).unwrap();
        out
    }
}

/// The 30 strongest Shi–Tomasi corners of the unmoved smooth image at least 25 px from
/// the border: well-textured windows, as a tracker's user selects them.
fn grid() -> Vec<[f32; 2]> {
    let img = smooth(0.0, 0.0);
    let view = ImageView::new(&img, W, H, W).unwrap();
    let mut config = HarrisConfig::default();
    config.measure = CornerMeasure::ShiTomasi;
    let mut scratch = vec![0.0; HarrisConfig::scratch_len(W, H)];
    let mut response = vec![0.0; W * H];
    harris_response(&view, &config, &mut scratch, &mut response).unwrap();
    let zone = Zone::new(80.0, 60.0, 34.0).unwrap();
    let map = ImageView::new(&response, W, H, W).unwrap();
    let corners = best_corners::<30>(&map, Some(&zone), 0.0).unwrap();
    assert_eq!(corners.len(), 30);
    corners.iter().map(|c| [c.x.round(), c.y.round()]).collect()
}

fn worst_error(out: &[Track], points: &[[f32; 2]], dx: f32, dy: f32) -> f32 {
    out.iter()
        .zip(points)
        .map(|(t, p)| {
            assert_eq!(t.status, Status::Tracked, "{t:?} from {p:?}");
            libm_hypot(t.x - p[0] - dx, t.y - p[1] - dy)
        })
        .fold(0.0, f32::max)
}

fn libm_hypot(a: f32, b: f32) -> f32 {
    (a * a + b * b).sqrt()
}

/// The field moved by (dx, dy), unquantised.
fn smooth_f32(dx: f64, dy: f64) -> Vec<f32> {
    (0..W * H)
        .map(|i| field((i % W) as f64 - dx, (i / W) as f64 - dy) as f32)
        .collect()
}

fn median_error(out: &[Track], points: &[[f32; 2]], dx: f32, dy: f32) -> f32 {
    let mut e: Vec<f32> = out
        .iter()
        .zip(points)
        .map(|(t, p)| {
            assert_eq!(t.status, Status::Tracked, "{t:?} from {p:?}");
            libm_hypot(t.x - p[0] - dx, t.y - p[1] - dy)
        })
        .collect();
    e.sort_by(f32::total_cmp);
    e[e.len() / 2]
}

#[test]
fn every_point_is_tracked_as_on_its_own_in_any_order() {
    // More points than the first pass orders at a time (it takes them band by band),
    // scattered over the image and beyond its edge, forward-backward check on: with the
    // retry off, each result is the one a call with that point alone gives, bit for bit.
    let (a, b) = (smooth(0.0, 0.0), smooth(2.7, -1.9));
    let mut rng = relais_test_support::Rng::new(41);
    let points: Vec<[f32; 2]> = (0..1100)
        .map(|_| {
            let x = rng.uniform(-5.0, W as f64 + 5.0);
            [x as f32, rng.uniform(-5.0, H as f64 + 5.0) as f32]
        })
        .collect();
    let mut config = KltConfig::default();
    config.consensus_retry = false;
    config.fb_threshold = Some(0.5);
    let mut pair = Pair::new(3);
    let together = pair.run(&a, &b, 3, &points, None, &config);
    let tracked = together
        .iter()
        .filter(|t| t.status == Status::Tracked)
        .count();
    assert!(tracked > 800, "{tracked} of 1100 tracked");
    for (p, t) in points.iter().zip(&together) {
        let alone = pair.run(&a, &b, 3, &[*p], None, &config)[0];
        assert_eq!(
            (alone.x.to_bits(), alone.y.to_bits(), alone.status),
            (t.x.to_bits(), t.y.to_bits(), t.status),
            "{p:?}"
        );
        assert_eq!(
            alone.error.map(f32::to_bits),
            t.error.map(f32::to_bits),
            "{p:?}"
        );
    }
}

#[test]
fn pure_translation_is_recovered_to_a_hundredth_of_a_pixel() {
    let pts = grid();
    let len = Pyramid::buffer_len(W, H, 3).unwrap();
    let (mut ba, mut bb) = (vec![0.0; len], vec![0.0; len]);
    let a = smooth_f32(0.0, 0.0);
    let mut pair = Pair::new(3);
    let a8 = smooth(0.0, 0.0);
    for (dx, dy) in [
        (0.3, -0.45),
        (0.5, 0.5),
        (2.3, -1.7),
        (-6.8, 4.1),
        (11.2, 9.6),
    ] {
        // Unquantised input: every point, bicubic sampling leaves no interpolation bias.
        let b = smooth_f32(dx, dy);
        let pa = Pyramid::build(&ImageView::new(&a, W, H, W).unwrap(), 3, &mut ba).unwrap();
        let pb = Pyramid::build(&ImageView::new(&b, W, H, W).unwrap(), 3, &mut bb).unwrap();
        let mut out = vec![Track::default(); pts.len()];
        track(&pa, &pb, &pts, None, &KltConfig::default(), &mut out).unwrap();
        let e = worst_error(&out, &pts, dx as f32, dy as f32);
        assert!(e < 0.01, "f32 ({dx}, {dy}): worst {e} px");
        // u8 input: the rounding pattern does not move with the image, so single points
        // are off by up to ~0.015 px; the median stays below a hundredth.
        let out = pair.run(&a8, &smooth(dx, dy), 3, &pts, None, &KltConfig::default());
        let e = median_error(&out, &pts, dx as f32, dy as f32);
        assert!(e < 0.01, "u8 ({dx}, {dy}): median {e} px");
    }
}

#[test]
fn photometric_and_affine_models_are_exact_on_pure_translation_too() {
    let pts = grid();
    let mut pair = Pair::new(3);
    let (a, b) = (smooth_f32(0.0, 0.0), smooth_f32(3.7, -2.2));
    for (motion, photometric) in [
        (Motion::Translation, true),
        (Motion::Affine, false),
        (Motion::Affine, true),
    ] {
        let mut config = KltConfig::default();
        config.motion = motion;
        config.photometric = photometric;
        let out = pair.run(&a, &b, 3, &pts, None, &config);
        let e = worst_error(&out, &pts, 3.7, -2.2);
        assert!(
            e < 0.01,
            "{motion:?} photometric {photometric}: worst {e} px"
        );
    }
}

#[test]
fn gain_and_bias_follow_a_brightness_change_that_plain_lk_does_not() {
    let pts = grid();
    let mut pair = Pair::new(3);
    let a = smooth(0.0, 0.0);
    let b: Vec<u8> = smooth(2.4, 1.3)
        .iter()
        .map(|&v| (0.6 * f32::from(v) + 20.0).round() as u8)
        .collect();
    let mut config = KltConfig::default();
    config.photometric = true;
    let out = pair.run(&a, &b, 3, &pts, None, &config);
    let e = median_error(&out, &pts, 2.4, 1.3);
    assert!(e < 0.02, "gain/bias: median {e} px");
    assert!(
        out.iter().all(|t| t.error.is_some_and(|e| e < 1.0)),
        "residual after gain/bias"
    );
    // Without the model the residual stays large.
    // Without the model most points end far off, lost, or with a large residual.
    let plain = pair.run(&a, &b, 3, &pts, None, &KltConfig::default());
    let good = plain
        .iter()
        .zip(&pts)
        .filter(|(t, p)| {
            t.status == Status::Tracked
                && t.error.is_some_and(|e| e < 5.0)
                && libm_hypot(t.x - p[0] - 2.4, t.y - p[1] - 1.3) < 0.05
        })
        .count();
    assert!(
        good < pts.len() / 2,
        "plain LK: {good} of {} good",
        pts.len()
    );
}

#[test]
fn affine_window_follows_a_rotation_better_than_translation() {
    let (w, h) = (W, H);
    let a = texture(w, h, 4);
    let (c, s) = (8f64.to_radians().cos(), 8f64.to_radians().sin());
    // Rotation by 8° about the image centre, plus a shift.
    let (cx, cy) = (80.0, 60.0);
    let hm = Matrix3::new(
        c,
        -s,
        cx - c * cx + s * cy + 1.5,
        s,
        c,
        cy - s * cx - c * cy - 0.8,
        0.0,
        0.0,
        1.0,
    );
    let b = warp(&a, w, h, &hm);
    let pts = grid();
    let mut pair = Pair::new(3);
    let truth = |p: &[f32; 2]| {
        let q = hm * nalgebra::Vector3::new(f64::from(p[0]), f64::from(p[1]), 1.0);
        [(q.x / q.z) as f32, (q.y / q.z) as f32]
    };
    let median_error = |config: &KltConfig, pair: &mut Pair| {
        let out = pair.run(&a, &b, 3, &pts, None, config);
        let mut e: Vec<f32> = out
            .iter()
            .zip(&pts)
            .map(|(t, p)| {
                let q = truth(p);
                libm_hypot(t.x - q[0], t.y - q[1])
            })
            .collect();
        e.sort_by(f32::total_cmp);
        e[e.len() / 2]
    };
    let mut affine = KltConfig::default();
    affine.motion = Motion::Affine;
    let e_affine = median_error(&affine, &mut pair);
    let e_plain = median_error(&KltConfig::default(), &mut pair);
    assert!(e_affine < 0.1, "affine median {e_affine} px");
    assert!(
        e_affine < e_plain,
        "affine {e_affine} vs translation {e_plain}"
    );
}

#[test]
fn a_hint_carries_a_motion_beyond_the_pyramid() {
    let pts: Vec<[f32; 2]> = vec![[50.0, 50.0], [60.0, 70.0], [45.0, 60.0]];
    let a = smooth(0.0, 0.0);
    let b = smooth(55.0, 3.0);
    let mut pair = Pair::new(2);
    let hints: Vec<[f32; 2]> = pts.iter().map(|p| [p[0] + 53.0, p[1] + 4.0]).collect();
    let out = pair.run(&a, &b, 2, &pts, Some(&hints), &KltConfig::default());
    let e = worst_error(&out, &pts, 55.0, 3.0);
    assert!(e < 0.02, "with a hint: worst {e} px");
    // Without the hint, 55 px is beyond two levels' reach: no point ends at its truth.
    let blind = pair.run(&a, &b, 2, &pts, None, &KltConfig::default());
    for (t, p) in blind.iter().zip(&pts) {
        let e = libm_hypot(t.x - p[0] - 55.0, t.y - p[1] - 3.0);
        assert!(e > 1.0 || t.status != Status::Tracked, "{t:?} from {p:?}");
    }
}

/// Smooth texture everywhere (periods of 30–90 px, so every level sees it), moved by
/// (dx, dy): grey level at pixel (x, y).
fn sines(x: f64, y: f64, (dx, dy): (f64, f64)) -> f64 {
    let (x, y) = (x - dx, y - dy);
    128.0
        + 50.0 * (0.13 * x + 0.07 * y).sin()
        + 40.0 * (0.11 * y - 0.09 * x + 1.0).sin()
        + 30.0 * (0.21 * x + 0.17 * y + 2.0).sin()
}

/// A W × H image of `f`, rounded to 8 bits.
fn image_of(f: impl Fn(f64, f64) -> f64) -> Vec<u8> {
    (0..W * H)
        .map(|i| f((i % W) as f64, (i / W) as f64).round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// Tracks `pts` from the `sines` image to its copy moved by `shift` (through `b`, which
/// may blank part of it) and asserts every point is tracked within `tolerance` px.
fn follows_the_shift(
    shift: (f64, f64),
    b: impl Fn(f64, f64) -> f64,
    pts: &[[f32; 2]],
    tolerance: f32,
) {
    let a = image_of(|x, y| sines(x, y, (0.0, 0.0)));
    let mut pair = Pair::new(3);
    let out = pair.run(&a, &image_of(b), 3, pts, None, &KltConfig::default());
    for (t, p) in out.iter().zip(pts) {
        let e = libm_hypot(t.x - p[0] - shift.0 as f32, t.y - p[1] - shift.1 as f32);
        assert!(
            t.status == Status::Tracked && e < tolerance,
            "{t:?} from {p:?}: {e} px"
        );
    }
}

#[test]
fn points_moving_into_view_from_the_edge_are_followed() {
    // B is A moved right by 12.5 px and down by 4.25 px, with the band uncovered at the
    // left black (as a warped or panning camera image has it). The points are within
    // half a window of the left edge: most of each window hangs over it.
    let shift = (12.5, 4.25);
    let pts: Vec<[f32; 2]> = [2.0f32, 4.0, 6.0, 8.0]
        .iter()
        .flat_map(|&x| [30.0f32, 50.0, 70.0, 90.0].map(|y| [x, y]))
        .collect();
    // A third to a half of each window is inside at the start and the bicubic taps meet
    // the black band's edge: a few tenths of the interior accuracy.
    let b = |x: f64, y: f64| if x < shift.0 { 0.0 } else { sines(x, y, shift) };
    follows_the_shift(shift, b, &pts, 0.25);
}

#[test]
fn points_moving_out_towards_the_edge_are_followed() {
    // The mirror case: B is A moved down by 6.25 px and left by 3.5 px, points within a
    // window of the bottom edge, so the moved windows hang over it by up to 8 rows,
    // which in B repeat the edge row; those rows must not drag the estimate along the
    // edge (0.54–0.61 px off when they did).
    let shift = (-3.5, 6.25);
    let bottom = H as f32 - 1.0;
    let pts: Vec<[f32; 2]> = [bottom - 14.0, bottom - 12.0, bottom - 10.0, bottom - 8.5]
        .iter()
        .flat_map(|&y| [40.0f32, 70.0, 100.0, 130.0].map(|x| [x, y]))
        .collect();
    follows_the_shift(shift, |x, y| sines(x, y, shift), &pts, 0.1);
}

#[test]
fn statuses_say_why_a_point_was_lost() {
    let mut pair = Pair::new(3);
    let mut a = smooth(0.0, 0.0);
    // A flat square: no gradient to track.
    for y in 40..80 {
        for x in 60..100 {
            a[y * W + x] = 90;
        }
    }
    let mut b = a.clone();
    // The next image replaces a region by an unrelated texture (occlusion).
    let noise = texture(W, H, 9);
    for y in 0..40 {
        for x in 0..50 {
            b[y * W + x] = noise[y * W + x];
        }
    }
    let points = [[80.0, 60.0], [-3.0, 10.0], [20.0, 20.0], [140.0, 100.0]];
    let mut config = KltConfig::default();
    config.max_residual = 12.0;
    let out = pair.run(&a, &b, 3, &points, None, &config);
    assert_eq!(out[0].status, Status::LowTexture, "{:?}", out[0]);
    assert_eq!(out[1].status, Status::OutOfImage, "{:?}", out[1]);
    assert!(
        matches!(out[2].status, Status::LargeResidual | Status::OutOfImage),
        "{:?}",
        out[2]
    );
    assert_eq!(out[3].status, Status::Tracked, "{:?}", out[3]);
    // A forward-backward check catches the occluded point even with a lax residual bound.
    config.max_residual = 200.0;
    config.fb_threshold = Some(0.5);
    let out = pair.run(&a, &b, 3, &points, None, &config);
    assert!(
        matches!(out[2].status, Status::FbMismatch | Status::OutOfImage),
        "{:?}",
        out[2]
    );
    assert_eq!(out[3].status, Status::Tracked, "{:?}", out[3]);
    // A point moved out of the next image.
    let a = smooth(0.0, 0.0);
    let b = smooth(9.0, 0.0);
    let out = pair.run(&a, &b, 3, &[[154.0, 60.0]], None, &KltConfig::default());
    assert_eq!(out[0].status, Status::OutOfImage, "{:?}", out[0]);
}

#[test]
fn bad_input_is_a_typed_error() {
    let a = smooth(0.0, 0.0);
    let view = ImageView::new(&a, W, H, W).unwrap();
    let mut small = vec![0.0; 10];
    assert!(matches!(
        Pyramid::build(&view, 3, &mut small),
        Err(KltError::BufferTooSmall { .. })
    ));
    assert_eq!(
        Pyramid::buffer_len(W, H, 0),
        Err(KltError::InvalidLevels { levels: 0 })
    );
    assert!(Pyramid::buffer_len(0, H, 2).is_err());
    let len3 = Pyramid::buffer_len(W, H, 3).unwrap();
    let len2 = Pyramid::buffer_len(W, H, 2).unwrap();
    let (mut b3, mut b2) = (vec![0.0; len3], vec![0.0; len2]);
    let p3 = Pyramid::build(&view, 3, &mut b3).unwrap();
    let p2 = Pyramid::build(&view, 2, &mut b2).unwrap();
    let mut out = [Track::default(); 1];
    let cfg = KltConfig::default();
    assert_eq!(
        track(&p3, &p2, &[[5.0, 5.0]], None, &cfg, &mut out),
        Err(KltError::PyramidMismatch)
    );
    assert_eq!(
        track(&p3, &p3, &[[f32::NAN, 5.0]], None, &cfg, &mut out),
        Err(KltError::InvalidPoint { index: 0 })
    );
    assert_eq!(
        track(
            &p3,
            &p3,
            &[[5.0, 5.0]],
            Some(&[[5.0, f32::INFINITY]]),
            &cfg,
            &mut out
        ),
        Err(KltError::InvalidPoint { index: 0 })
    );
    assert_eq!(
        track(&p3, &p3, &[[5.0, 5.0]; 2], None, &cfg, &mut out),
        Err(KltError::LengthMismatch)
    );
    for window in [0, 4, 33] {
        let mut c = cfg;
        c.window = window;
        assert_eq!(
            track(&p3, &p3, &[[5.0, 5.0]], None, &c, &mut out),
            Err(KltError::InvalidWindow { window })
        );
    }
    let mut c = cfg;
    c.epsilon = f32::NAN;
    assert_eq!(
        track(&p3, &p3, &[[5.0, 5.0]], None, &c, &mut out),
        Err(KltError::InvalidParameter)
    );
}

#[test]
fn pyramid_levels_are_smoothed_halvings() {
    // A constant image stays constant at every level; a ramp keeps its slope per level pixel ×2.
    let ramp: Vec<u8> = (0..W * H).map(|i| (i % W) as u8).collect();
    let mut buf = vec![0.0; Pyramid::buffer_len(W, H, 4).unwrap()];
    let p = Pyramid::build(&ImageView::new(&ramp, W, H, W).unwrap(), 4, &mut buf).unwrap();
    // Level 0 is the image itself.
    assert!(p.level(0).is_none());
    assert!(matches!(p.source(), Source::U8(v) if v.row(3) == Some(&ramp[3 * W..4 * W])));
    for l in 1..4 {
        let level = p.level(l).unwrap();
        assert_eq!(level.width(), W.div_ceil(1 << l));
        let row = level.row(level.height() / 2).unwrap();
        for x in 2..level.width() - 2 {
            let want = (x * (1 << l)) as f32;
            assert!(
                (row[x] - want).abs() < 1e-3,
                "level {l} x {x}: {} vs {want}",
                row[x]
            );
        }
    }
    assert!(p.level(4).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn any_moderate_translation_from_any_start_is_exact(
        dx in -12.0f64..12.0,
        dy in -12.0f64..12.0,
        ox in -0.5f32..0.5,
        oy in -0.5f32..0.5,
    ) {
        // Sub-pixel starts too: the level-0 window sits on the pixel grid, the point not.
        let pts: Vec<[f32; 2]> = grid().iter().map(|p| [p[0] + ox, p[1] + oy]).collect();
        let mut pair = Pair::new(3);
        let out = pair.run(&smooth_f32(0.0, 0.0), &smooth_f32(dx, dy), 3, &pts, None, &KltConfig::default());
        let e = worst_error(&out, &pts, dx as f32, dy as f32);
        prop_assert!(e < 0.01, "({}, {}): worst {} px", dx, dy, e);
    }
}

/// Tracks `points` from `a` into `b` with the caller's scratch.
fn run_with(
    scratch: &mut KltScratch,
    (a, b): (&[u8], &[u8]),
    points: &[[f32; 2]],
    config: &KltConfig,
) -> Vec<Track> {
    let len = Pyramid::buffer_len(W, H, 3).unwrap();
    let (mut buf_a, mut buf_b) = (vec![0.0; len], vec![0.0; len]);
    let pa = Pyramid::build(&ImageView::new(a, W, H, W).unwrap(), 3, &mut buf_a).unwrap();
    let pb = Pyramid::build(&ImageView::new(b, W, H, W).unwrap(), 3, &mut buf_b).unwrap();
    let mut out = vec![Track::default(); points.len()];
    track_with(scratch, &pa, &pb, points, None, config, &mut out).unwrap();
    out
}

#[test]
fn one_scratch_reused_across_window_sizes_and_models_gives_what_track_gives() {
    let pts = grid();
    let (a, b) = (smooth(0.0, 0.0), smooth(4.3, -1.8));
    let mut pair = Pair::new(3);
    let mut scratch = KltScratch::new();
    // The window weights are recomputed when the side changes, and a used scratch
    // carries nothing from the last call into the next.
    for (window, motion, photometric) in [
        (21, Motion::Translation, false),
        (9, Motion::Translation, false),
        (31, Motion::Affine, true),
        (21, Motion::Translation, true),
        (21, Motion::Translation, false),
    ] {
        let mut config = KltConfig::default();
        config.window = window;
        config.motion = motion;
        config.photometric = photometric;
        let want = pair.run(&a, &b, 3, &pts, None, &config);
        let got = run_with(&mut scratch, (&a, &b), &pts, &config);
        assert_eq!(
            got, want,
            "window {window}, {motion:?}, photometric {photometric}"
        );
        assert!(got.iter().filter(|t| t.status == Status::Tracked).count() >= 25);
    }
}

#[test]
fn track_with_a_static_sized_scratch_runs_on_a_16_kib_stack() {
    // Firmware keeps the scratch in a static; here it is on the heap, and the tracking
    // call runs on a thread whose whole stack is 16 KiB (a frame beyond it faults on the
    // guard page).
    let pts = grid();
    let (a, b) = (smooth(0.0, 0.0), smooth(2.5, 1.5));
    // 16 KiB is also glibc's smallest thread stack (PTHREAD_STACK_MIN), so a tighter
    // bound cannot be tested on the host; unoptimised builds fit too.
    let stack = 16 * 1024;
    // Made here: an unoptimised Box::new builds its 45 KiB value on the stack first.
    let mut scratch = Box::new(KltScratch::new());
    let worst = std::thread::Builder::new()
        .stack_size(stack)
        .spawn(move || {
            let mut config = KltConfig::default();
            config.fb_threshold = Some(0.5);
            let out = run_with(&mut scratch, (&a, &b), &pts, &config);
            worst_error(&out, &pts, 2.5, 1.5)
        })
        .unwrap()
        .join()
        .unwrap();
    assert!(worst < 0.05, "worst {worst} px");
}
