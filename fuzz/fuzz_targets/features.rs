//! Arbitrary small images into the detectors and descriptors, arbitrary points into the
//! homography: no panic, no NaN in an `Ok`.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use nalgebra::Vector2;
use relais_features::surf::{self, describe, SurfConfig};
use relais_features::{
    corners_in_zone, estimate_homography, harris_response, homography_dlt, HarrisConfig, ImageView,
    IntegralImage, Zone,
};
use relais_ransac::SplitMix64;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, pixels) = data.split_at(4);
    let w = usize::from(head[0] % 64) + 1;
    let h = usize::from(head[1] % 64) + 1;
    let stride = w + usize::from(head[2] % 4);
    let Ok(view) = ImageView::new(pixels, w, h, stride) else {
        return;
    };
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    if let Ok(ii) = IntegralImage::compute(&view, &mut table) {
        let config = SurfConfig::default().with_threshold(f32::from(head[3]));
        let mut buffer = vec![0.0f32; config.buffer_len(w, h)];
        if let Ok(kps) = surf::detect::<64>(&ii, &config, &mut buffer) {
            for k in &kps {
                assert!(all_finite(&[
                    f64::from(k.x),
                    f64::from(k.y),
                    f64::from(k.scale),
                    f64::from(k.angle)
                ]));
                let d = describe(&ii, k);
                assert!(d.0.iter().all(|v| v.is_finite()));
            }
        }
    }
    let harris = HarrisConfig::default();
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h) + w * h];
    let mut response = vec![0.0f32; w * h];
    let _ = harris_response(&view, &harris, &mut scratch, &mut response);
    if let Ok(zone) = Zone::new(
        f32::from(head[0]),
        f32::from(head[1]),
        f32::from(head[2]) + 0.5,
    ) {
        if let Ok(corners) = corners_in_zone::<8>(&view, &zone, &harris, 0.0, &mut scratch) {
            assert!(corners.iter().all(|c| c.x.is_finite() && c.y.is_finite()));
        }
    }
    // The same bytes as match coordinates.
    let n = (pixels.len() / 32).min(32);
    let a: Vec<Vector2<f64>> = (0..n)
        .map(|i| {
            let f = floats::<4>(&pixels[32 * i..]);
            Vector2::new(f[0], f[1])
        })
        .collect();
    let b: Vec<Vector2<f64>> = (0..n)
        .map(|i| {
            let f = floats::<4>(&pixels[32 * i..]);
            Vector2::new(f[2], f[3])
        })
        .collect();
    if let Ok(hm) = homography_dlt(&a, &b) {
        assert!(all_finite(hm.0.as_slice()));
    }
    let mut mask = vec![false; n];
    if let Ok(Some(e)) = estimate_homography(&a, &b, 2.0, 50, &mut SplitMix64::new(1), &mut mask) {
        assert!(all_finite(e.h.0.as_slice()));
    }
});
