//! Harris and SURF on synthetic images with known geometry.

use nalgebra::{Matrix3, Vector2};
use relais_features::surf::{self, describe, Keypoint, SurfConfig};
use relais_features::{
    best_corners, corners_in_zone, harris_response, CornerMeasure, HarrisConfig, ImageError,
    ImageView, IntegralImage, Zone,
};
use relais_test_support::{texture, warp};

fn checkerboard(w: usize, h: usize, cell: usize, offset: f64) -> Vec<u8> {
    // Anti-aliased by 4×4 supersampling, squares offset by `offset` pixels.
    let mut img = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let fx = x as f64 + (sx as f64 + 0.5) / 4.0 - 0.5 - offset;
                    let fy = y as f64 + (sy as f64 + 0.5) / 4.0 - 0.5 - offset;
                    let c =
                        ((fx / cell as f64).floor() as i64 + (fy / cell as f64).floor() as i64) & 1;
                    s += c as f64;
                }
            }
            img[y * w + x] = (40.0 + 170.0 * s / 16.0) as u8;
        }
    }
    img
}

#[test]
fn harris_finds_checkerboard_corners_to_subpixel() {
    let (w, h, cell) = (128, 96, 16);
    let img = checkerboard(w, h, cell, 0.3);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let mut scratch = vec![0.0; HarrisConfig::scratch_len(w, h)];
    let mut response = vec![0.0; w * h];
    harris_response(&view, &HarrisConfig::default(), &mut scratch, &mut response).unwrap();
    let r = ImageView::new(&response, w, h, w).unwrap();
    let corners = best_corners::<64>(&r, None, 1.0).unwrap();
    assert!(corners.len() >= 30, "{} corners", corners.len());
    let mut worst = 0.0f32;
    for c in corners.iter().take(30) {
        // Nearest grid intersection (at multiples of the cell, shifted by 0.3 px).
        let gx = ((c.x - 0.3) / cell as f32).round() * cell as f32 + 0.3;
        let gy = ((c.y - 0.3) / cell as f32).round() * cell as f32 + 0.3;
        worst = worst.max((c.x - gx).abs().max((c.y - gy).abs()));
    }
    assert!(worst < 0.35, "worst corner offset {worst} px");
}

/// The response from its definition, in f64: clamped Sobel gradients, products, a 2-D
/// Gaussian window (truncated at ⌈2.5σ⌉, renormalised where it leaves the image).
/// The corner measure by its definition, in f64: Harris det − k tr² when `k` is given,
/// else Shi–Tomasi's smaller eigenvalue.
fn harris_by_definition(img: &[u8], w: usize, h: usize, sigma: f64, k: Option<f64>) -> Vec<f64> {
    let px = |x: isize, y: isize| {
        f64::from(
            img[(y.clamp(0, h as isize - 1) as usize) * w + x.clamp(0, w as isize - 1) as usize],
        )
    };
    let mut prods = vec![[0.0f64; 3]; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let gx = (px(x + 1, y - 1) - px(x - 1, y - 1)) / 8.0
                + (px(x + 1, y) - px(x - 1, y)) / 4.0
                + (px(x + 1, y + 1) - px(x - 1, y + 1)) / 8.0;
            let gy = (px(x - 1, y + 1) - px(x - 1, y - 1)) / 8.0
                + (px(x, y + 1) - px(x, y - 1)) / 4.0
                + (px(x + 1, y + 1) - px(x + 1, y - 1)) / 8.0;
            prods[y as usize * w + x as usize] = [gx * gx, gy * gy, gx * gy];
        }
    }
    let r = (2.5 * sigma).ceil() as isize;
    let mut out = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let (mut m, mut total) = ([0.0f64; 3], 0.0);
            for dy in -r..=r {
                for dx in -r..=r {
                    let (u, v) = (x + dx, y + dy);
                    if u < 0 || v < 0 || u >= w as isize || v >= h as isize {
                        continue;
                    }
                    let g = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma * sigma)).exp();
                    total += g;
                    let p = prods[v as usize * w + u as usize];
                    for c in 0..3 {
                        m[c] += g * p[c];
                    }
                }
            }
            let [a, b, c] = m.map(|v| v / total);
            out[y as usize * w + x as usize] = match k {
                Some(k) => a * b - c * c - k * (a + b) * (a + b),
                None => 0.5 * (a + b) - (0.25 * (a - b) * (a - b) + c * c).sqrt(),
            };
        }
    }
    out
}

#[test]
fn harris_response_matches_its_definition() {
    // Window radii 3, 4, 2 and 5 (the vector kernels take 1 to 4, wider ones the loops).
    let cases = [(97, 61, 1.0f32), (40, 9, 1.5), (7, 30, 0.7), (53, 44, 2.0)];
    for ((w, h, sigma), k) in cases.into_iter().flat_map(|c| [(c, Some(0.04)), (c, None)]) {
        let img = texture(w, h, 8);
        let view = ImageView::new(&img, w, h, w).unwrap();
        let mut config = HarrisConfig::default();
        config.sigma = sigma;
        config.measure = match k {
            Some(k) => CornerMeasure::Harris { k: k as f32 },
            None => CornerMeasure::ShiTomasi,
        };
        let mut scratch = vec![0.0; HarrisConfig::scratch_len(w, h)];
        let mut response = vec![0.0; w * h];
        harris_response(&view, &config, &mut scratch, &mut response).unwrap();
        let expected = harris_by_definition(&img, w, h, f64::from(sigma), k);
        let scale = expected.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (got, want)) in response.iter().zip(&expected).enumerate() {
            assert!(
                (f64::from(*got) - want).abs() <= 1e-4 * scale,
                "{w}x{h} σ {sigma} {k:?}: pixel ({}, {}) {got} vs {want}",
                i % w,
                i / w
            );
        }
    }
}

#[test]
fn zone_corners_match_full_image_corners() {
    let (w, h) = (160, 120);
    let img = texture(w, h, 3);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let config = HarrisConfig::default();
    let mut scratch = vec![0.0; HarrisConfig::scratch_len(w, h) + w * h];
    let mut response = vec![0.0; w * h];
    harris_response(&view, &config, &mut scratch, &mut response).unwrap();
    let zone = Zone::new(80.0, 60.0, 15.0).unwrap();
    let full = best_corners::<5>(
        &ImageView::new(&response, w, h, w).unwrap(),
        Some(&zone),
        10.0,
    )
    .unwrap();
    let local = corners_in_zone::<5>(&view, &zone, &config, 10.0, &mut scratch).unwrap();
    assert!(!full.is_empty());
    assert_eq!(full.len(), local.len());
    for (a, b) in full.iter().zip(&local) {
        assert!(
            (a.x - b.x).abs() < 1e-3 && (a.y - b.y).abs() < 1e-3,
            "{a:?} vs {b:?}"
        );
    }
    // A zone entirely outside is an error, not an empty answer.
    let outside = Zone::new(-100.0, -100.0, 5.0).unwrap();
    assert_eq!(
        corners_in_zone::<5>(&view, &outside, &config, 0.0, &mut scratch).unwrap_err(),
        ImageError::OutsideImage
    );
}

fn gaussian_blob(w: usize, h: usize, cx: f64, cy: f64, sigma: f64) -> Vec<u8> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let d2 = (x - cx).powi(2) + (y - cy).powi(2);
            (40.0 + 200.0 * (-d2 / (2.0 * sigma * sigma)).exp()) as u8
        })
        .collect()
}

#[test]
fn surf_finds_a_blob_at_its_centre_and_scale() {
    for layers in [4, 5] {
        blob_at_its_centre_and_scale(layers);
    }
}

fn blob_at_its_centre_and_scale(layers: usize) {
    let (w, h) = (200, 200);
    let mut ratios = Vec::new();
    for sigma in [3.0, 5.0, 8.0] {
        let img = gaussian_blob(w, h, 100.3, 99.6, sigma);
        let view = ImageView::new(&img, w, h, w).unwrap();
        let mut table = vec![0; IntegralImage::buffer_len(w, h)];
        let ii = IntegralImage::compute(&view, &mut table).unwrap();
        let config = SurfConfig::default()
            .with_threshold(10.0)
            .with_layers(layers);
        let mut buffer = vec![0.0; config.buffer_len(w, h)];
        let kps = surf::detect::<16>(&ii, &config, &mut buffer).unwrap();
        let k = kps.first().expect("the blob is found");
        assert!(
            (k.x - 100.3).abs() < 0.6 && (k.y - 99.6).abs() < 0.6,
            "sigma {sigma}: {k:?}"
        );
        // A bright blob: negative Laplacian.
        assert!(!k.dark_blob);
        // Scale-normalised LoG peaks at σ_filter = σ_blob (Lindeberg): within 25 %.
        // Scale covariance: the detected scale is proportional to the blob's σ. (With
        // Bay's s = 1.2 L / 9 the box-filter determinant peaks at s ≈ 0.73 σ on Gaussian
        // blobs, the same factor at every size.)
        ratios.push(f64::from(k.scale) / sigma);
    }
    eprintln!("layers {layers}: scale / σ {ratios:?}");
    let (lo, hi) = ratios
        .iter()
        .fold((f64::MAX, 0.0f64), |(lo, hi), r| (lo.min(*r), hi.max(*r)));
    assert!(hi / lo < 1.15, "layers {layers}: scale / σ {ratios:?}");
}

fn describe_all(
    img: &[u8],
    w: usize,
    h: usize,
    config: &SurfConfig,
) -> Vec<(Keypoint, surf::Descriptor)> {
    let view = ImageView::new(img, w, h, w).unwrap();
    let mut table = vec![0; IntegralImage::buffer_len(w, h)];
    let ii = IntegralImage::compute(&view, &mut table).unwrap();
    let mut buffer = vec![0.0; config.buffer_len(w, h)];
    let kps = surf::detect::<2000>(&ii, config, &mut buffer).unwrap();
    kps.iter().map(|k| (*k, describe(&ii, k))).collect()
}

/// Fraction of keypoints of A, mapped by H, that have a keypoint of B within 2.5 px whose
/// descriptor is the nearest neighbour of A's (a matching score).
fn matching_score(
    a: &[(Keypoint, surf::Descriptor)],
    b: &[(Keypoint, surf::Descriptor)],
    h: &Matrix3<f64>,
) -> f64 {
    let mut good = 0;
    let mut total = 0;
    for (ka, da) in a {
        let p = h * nalgebra::Vector3::new(f64::from(ka.x), f64::from(ka.y), 1.0);
        let (px, py) = (p.x / p.z, p.y / p.z);
        if px < 30.0 || py < 30.0 || px > 226.0 || py > 226.0 {
            continue;
        }
        total += 1;
        let nearest = b
            .iter()
            .min_by(|x, y| da.distance2(&x.1).total_cmp(&da.distance2(&y.1)))
            .map(|(k, _)| ((f64::from(k.x) - px).powi(2) + (f64::from(k.y) - py).powi(2)).sqrt());
        if nearest.is_some_and(|d| d < 2.5) {
            good += 1;
        }
    }
    good as f64 / total.max(1) as f64
}

#[test]
fn surf_descriptors_survive_rotation_and_u_surf_does_not() {
    let n = 256;
    let img = texture(n, n, 7);
    // An exact 90° rotation about the image centre: a pixel permutation.
    let c = (n - 1) as f64 / 2.0;
    let h = Matrix3::new(0.0, -1.0, 2.0 * c, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let rotated = warp(&img, n, n, &h);
    let config = SurfConfig::default().with_threshold(100.0);
    let a = describe_all(&img, n, n, &config);
    let b = describe_all(&rotated, n, n, &config);
    assert!(a.len() > 40, "{} keypoints", a.len());
    let score = matching_score(&a, &b, &h);
    assert!(score > 0.7, "rotated matching score {score}");
    let upright = config.with_upright(true);
    let ua = describe_all(&img, n, n, &upright);
    let ub = describe_all(&rotated, n, n, &upright);
    let u_score = matching_score(&ua, &ub, &h);
    assert!(u_score < 0.3, "U-SURF should collapse at 90°: {u_score}");
    // And both modes agree with themselves under a small scale change.
    let s = 1.2;
    let hs = Matrix3::new(s, 0.0, (1.0 - s) * c, 0.0, s, (1.0 - s) * c, 0.0, 0.0, 1.0);
    let scaled = warp(&img, n, n, &hs);
    let sc = describe_all(&scaled, n, n, &config);
    let s_score = matching_score(&a, &sc, &hs);
    assert!(s_score > 0.5, "scaled matching score {s_score}");
    let _ = Vector2::<f64>::zeros();
}

#[test]
fn bad_images_are_typed_errors() {
    let data = [0u8; 10];
    assert_eq!(
        ImageView::new(&data, 0, 1, 1).unwrap_err(),
        ImageError::Empty
    );
    assert!(matches!(
        ImageView::new(&data, 4, 2, 3),
        Err(ImageError::StrideTooSmall { .. })
    ));
    assert!(matches!(
        ImageView::new(&data, 4, 3, 4),
        Err(ImageError::BufferTooSmall { .. })
    ));
    let v = ImageView::new(&data, 5, 2, 5).unwrap();
    assert!(v.sub_view(3, 0, 3, 1).is_err());
    assert!(Zone::new(f32::NAN, 0.0, 1.0).is_err());
    // Buffer sizes of impossible images saturate rather than overflow.
    assert_eq!(IntegralImage::buffer_len(usize::MAX, 3), usize::MAX);
    assert_eq!(HarrisConfig::scratch_len(usize::MAX / 2, 9), usize::MAX);
    assert_eq!(
        SurfConfig::default().buffer_len(usize::MAX, usize::MAX),
        usize::MAX
    );
    let mut small = [0u32; 3];
    assert!(IntegralImage::compute(&v, &mut small).is_err());
    // SURF layers per octave outside 4..=6.
    let img = texture(64, 64, 2);
    let view = ImageView::new(&img, 64, 64, 64).unwrap();
    let mut table = vec![0; IntegralImage::buffer_len(64, 64)];
    let ii = IntegralImage::compute(&view, &mut table).unwrap();
    for layers in [0, 3, 7] {
        let config = SurfConfig::default().with_layers(layers);
        let mut buffer = vec![0.0; 6 * 64 * 64];
        assert_eq!(
            surf::detect::<16>(&ii, &config, &mut buffer).unwrap_err(),
            ImageError::InvalidParameter,
            "{layers} layers"
        );
    }
}

#[test]
fn describe_and_orientation_survive_absurd_keypoints() {
    // Keypoint is a public struct: any values may arrive, from a user or a file.
    let (w, h) = (64, 48);
    let img = texture(w, h, 5);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let mut table = vec![0; IntegralImage::buffer_len(w, h)];
    let ii = IntegralImage::compute(&view, &mut table).unwrap();
    for (x, y, scale, angle) in [
        (1e30f32, -1e30f32, 2.0f32, 0.3f32),
        (10.0, 10.0, 1e30, 1.0),
        (f32::NAN, 5.0, f32::INFINITY, f32::NAN),
        (-5.0, 70.0, 1e-30, 7.0),
        (f32::MAX, f32::MIN, f32::MAX, f32::MAX),
    ] {
        let k = Keypoint {
            x,
            y,
            scale,
            angle,
            response: 0.0,
            dark_blob: false,
        };
        let d = describe(&ii, &k);
        assert!(d.0.iter().all(|v| v.is_finite()), "{k:?}");
        let a = surf::orientation(&ii, x, y, scale);
        assert!(a.is_finite(), "{k:?}: {a}");
    }
}

#[test]
fn far_zones_and_samples_are_errors_not_overflows() {
    let (w, h) = (32, 24);
    let img = texture(w, h, 6);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let mut scratch = vec![0.0; HarrisConfig::scratch_len(w, h) + w * h];
    for (x, y) in [(1e30f32, 5.0f32), (-1e30, -1e30), (f32::MAX, f32::MIN)] {
        let zone = Zone::new(x, y, 3.0).unwrap();
        let got = corners_in_zone::<4>(&view, &zone, &HarrisConfig::default(), 0.0, &mut scratch);
        assert_eq!(got.unwrap_err(), ImageError::OutsideImage);
        assert_eq!(view.bilinear(x, y), None);
    }
    assert_eq!(view.bilinear(1.8e19, 3.0), None);
    assert!(view.bilinear(30.5, 22.25).is_some());
    // The last row and column still interpolate (the far neighbour has zero weight).
    assert_eq!(view.bilinear(31.0, 23.0), Some(f32::from(img[23 * w + 31])));
}
