//! Sub-pixel refinement on anti-aliased saddles and L-corners at random positions and
//! angles from a start up to 2 px off: saddles to the rendering's own precision.

use proptest::prelude::*;
use relais_features::{refine_corner, ImageError, ImageView, RefineConfig};

/// A 40 × 40 image of a corner at (cx, cy) rotated by `angle`, 8 × 8 supersampled (an
/// axis-aligned edge is placed to 1/16 px):
/// a saddle (checkerboard) or an L-corner (one dark quadrant).
fn corner_image(cx: f64, cy: f64, angle: f64, saddle: bool) -> Vec<u8> {
    let (s, c) = angle.sin_cos();
    let mut img = vec![0u8; 40 * 40];
    for y in 0..40 {
        for x in 0..40 {
            let mut acc = 0.0f64;
            for sy in 0..8 {
                for sx in 0..8 {
                    let px = x as f64 + (sx as f64 + 0.5) / 8.0 - 0.5 - cx;
                    let py = y as f64 + (sy as f64 + 0.5) / 8.0 - 0.5 - cy;
                    let (u, v) = (c * px + s * py, -s * px + c * py);
                    let dark = if saddle {
                        (u < 0.0) == (v < 0.0)
                    } else {
                        u < 0.0 && v < 0.0
                    };
                    acc += if dark { 40.0 } else { 210.0 };
                }
            }
            img[y * 40 + x] = (acc / 64.0).round() as u8;
        }
    }
    img
}

proptest! {
    #[test]
    fn saddles_and_corners_are_recovered(
        cx in 17.0f64..23.0, cy in 17.0f64..23.0, angle in 0.0f64..1.5,
        ox in -2.0f32..2.0, oy in -2.0f32..2.0, saddle in any::<bool>(),
    ) {
        let img = corner_image(cx, cy, angle, saddle);
        let view = ImageView::new(&img, 40, 40, 40).unwrap();
        let start = (cx as f32 + ox, cy as f32 + oy);
        let (x, y) = refine_corner(&view, start.0, start.1, &RefineConfig::default()).unwrap().unwrap();
        // L-corners keep a bias of up to ~0.4 px from the apex pixels (as cornerSubPix).
        let tol = if saddle { 0.1 } else { 0.5 };
        prop_assert!((f64::from(x) - cx).abs() < tol && (f64::from(y) - cy).abs() < tol,
            "({x}, {y}) vs ({cx}, {cy})");
    }
}

#[test]
fn flat_patches_edges_and_bad_input_are_refused() {
    let flat = vec![128u8; 40 * 40];
    let view = ImageView::new(&flat, 40, 40, 40).unwrap();
    assert_eq!(
        refine_corner(&view, 20.0, 20.0, &RefineConfig::default()),
        Ok(None)
    );
    let edge: Vec<u8> = (0..1600)
        .map(|i| if i % 40 < 20 { 30 } else { 220 })
        .collect();
    let view = ImageView::new(&edge, 40, 40, 40).unwrap();
    assert_eq!(
        refine_corner(&view, 20.0, 20.0, &RefineConfig::default()),
        Ok(None)
    );
    assert_eq!(
        refine_corner(&view, f32::NAN, 20.0, &RefineConfig::default()),
        Err(ImageError::InvalidParameter)
    );
    assert_eq!(
        refine_corner(&view, 2.0, 20.0, &RefineConfig::default()),
        Err(ImageError::OutsideImage)
    );
}
