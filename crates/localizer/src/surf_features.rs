//! SURF keypoints with their descriptors over a whole image: what model building and
//! single-image localisation describe a view by.

use relais_features::surf::{
    describe_with, detect, Descriptor, Sampling, SurfConfig, DESCRIPTOR_LEN,
};
use relais_features::{ImageError, ImageView, IntegralImage};
use wide::f32x8;

/// Most keypoints one view is described by (the strongest are kept).
pub const MAX_VIEW_FEATURES: usize = 4096;

/// A SURF keypoint of a view with its descriptor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    /// Pixel, px (sub-pixel).
    pub px: [f32; 2],
    /// SURF scale (σ of the approximated Gaussian), px.
    pub scale: f32,
    /// Dominant orientation, radians (0 when upright).
    pub angle: f32,
    /// Sign of the Laplacian: dark blob on bright (`true`) or the reverse; features of
    /// different signs never match.
    pub dark_blob: bool,
    /// The 64-D descriptor.
    pub descriptor: Descriptor,
}

/// Settings of [`view_features`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureConfig {
    /// The detector (default: Hessian threshold 300, upright, 4 octaves of 4 sizes).
    /// Upright descriptors assume the camera's roll stays within about ±15° of the model
    /// views' (hand-held and tripod views of buildings); they are more distinctive and
    /// faster than oriented ones, and beyond that roll the result is "no pose", not a
    /// wrong one. Set `surf.upright = false` for rolled cameras.
    pub surf: SurfConfig,
    /// Strongest keypoints kept (default 1500, at most [`MAX_VIEW_FEATURES`]).
    pub max_features: usize,
    /// Fewer keypoints than this at the threshold: detect again at a quarter of it, once
    /// (default 300). The Hessian threshold is absolute, so a dark or low-contrast image
    /// (dusk, a gain drop, haze) would otherwise keep too few features to match.
    pub min_features: usize,
    /// How the descriptor samples the Haar wavelets (default nearest: half the cost of
    /// bilinear, and on the Strecha scenes the same views located within 1° / 0.25 m,
    /// docs/benchmarks.md). Models and images must be described alike.
    pub sampling: Sampling,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig {
            surf: SurfConfig::default()
                .with_threshold(300.0)
                .with_upright(true),
            max_features: 1500,
            min_features: 300,
            sampling: Sampling::Nearest,
        }
    }
}

/// The strongest SURF keypoints of `image` with their descriptors.
///
/// # Errors
/// [`ImageError`] for an image too small for the detector or an invalid configuration.
pub fn view_features(
    image: &ImageView<'_, u8>,
    config: &FeatureConfig,
) -> Result<Vec<Feature>, ImageError> {
    let (w, h) = (image.width(), image.height());
    let mut table = vec![0u32; IntegralImage::buffer_len(w, h)];
    let ii = IntegralImage::compute(image, &mut table)?;
    let mut buffer = vec![0.0f32; config.surf.buffer_len(w, h)];
    let mut keypoints = detect::<MAX_VIEW_FEATURES>(&ii, &config.surf, &mut buffer)?;
    if keypoints.len() < config.min_features {
        let lower = config.surf.with_threshold(config.surf.threshold / 4.0);
        keypoints = detect::<MAX_VIEW_FEATURES>(&ii, &lower, &mut buffer)?;
    }
    Ok(keypoints
        .iter()
        .take(config.max_features.min(MAX_VIEW_FEATURES))
        .map(|k| Feature {
            px: [k.x, k.y],
            scale: k.scale,
            angle: k.angle,
            dark_blob: k.dark_blob,
            descriptor: describe_with(&ii, k, config.sampling),
        })
        .collect())
}

/// The nearest and the second-nearest of the candidates offered, by squared distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearestTwo {
    /// The nearest candidate, if any was offered.
    pub best: Option<usize>,
    /// Its squared distance.
    pub best_d2: f32,
    /// The second-nearest's squared distance (infinite with fewer than two).
    pub second_d2: f32,
}

impl Default for NearestTwo {
    fn default() -> Self {
        NearestTwo {
            best: None,
            best_d2: f32::INFINITY,
            second_d2: f32::INFINITY,
        }
    }
}

impl NearestTwo {
    /// Offers candidate `j` at squared distance `d2`.
    #[inline]
    pub fn offer(&mut self, j: usize, d2: f32) {
        if d2 < self.best_d2 {
            self.second_d2 = self.best_d2;
            self.best_d2 = d2;
            self.best = Some(j);
        } else if d2 < self.second_d2 {
            self.second_d2 = d2;
        }
    }

    /// The nearest when it passes Lowe's ratio test (`ratio` on distances).
    pub fn passing(&self, ratio: f32) -> Option<(usize, f32)> {
        let j = self.best?;
        (self.best_d2 < ratio * ratio * self.second_d2).then_some((j, self.best_d2))
    }
}

/// The descriptor's components `8 k .. 8 k + 8` as a vector.
#[inline(always)]
fn lanes(d: &Descriptor, k: usize) -> f32x8 {
    let mut a = [0.0f32; 8];
    a.copy_from_slice(&d.0[8 * k..8 * k + 8]);
    f32x8::new(a)
}

/// Squared Euclidean distance between descriptors, summed in eight lanes (the order of
/// the additions differs from [`Descriptor::distance2`] in the last bits).
#[inline]
pub fn distance2(a: &Descriptor, b: &Descriptor) -> f32 {
    let mut acc = f32x8::ZERO;
    for k in 0..DESCRIPTOR_LEN / 8 {
        let d = lanes(a, k) - lanes(b, k);
        acc += d * d;
    }
    acc.reduce_add()
}

/// [`distance2`] when it is below `bound`, `None` otherwise; the sum over the first half
/// of the components is checked first, and the rest skipped when it already reaches the
/// bound (the usual outcome when searching a model for a nearest neighbour).
#[inline]
pub fn distance2_below(a: &Descriptor, b: &Descriptor, bound: f32) -> Option<f32> {
    let half = DESCRIPTOR_LEN / 16;
    let mut acc = f32x8::ZERO;
    for k in 0..half {
        let d = lanes(a, k) - lanes(b, k);
        acc += d * d;
    }
    if !(acc.reduce_add() < bound) {
        return None;
    }
    for k in half..DESCRIPTOR_LEN / 8 {
        let d = lanes(a, k) - lanes(b, k);
        acc += d * d;
    }
    let d = acc.reduce_add();
    (d < bound).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lane_distance_is_the_distance() {
        let mut a = Descriptor([0.0; DESCRIPTOR_LEN]);
        let mut b = Descriptor([0.0; DESCRIPTOR_LEN]);
        for i in 0..DESCRIPTOR_LEN {
            a.0[i] = (i as f32 * 0.37).sin() * 0.2;
            b.0[i] = (i as f32 * 0.11).cos() * 0.2;
        }
        let exact = a.distance2(&b);
        assert!((distance2(&a, &b) - exact).abs() <= 1e-6 * exact);
        assert_eq!(distance2(&a, &a), 0.0);
        let d = distance2(&a, &b);
        assert_eq!(distance2_below(&a, &b, f32::INFINITY), Some(d));
        assert_eq!(distance2_below(&a, &b, d * 1.001), Some(d));
        assert_eq!(distance2_below(&a, &b, d), None);
        assert_eq!(distance2_below(&a, &b, 0.0), None);
    }

    #[test]
    fn a_uniform_image_has_no_features_and_a_tiny_one_is_refused() {
        let pixels = vec![128u8; 200 * 150];
        let image = ImageView::new(&pixels, 200, 150, 200).unwrap();
        assert!(view_features(&image, &FeatureConfig::default())
            .unwrap()
            .is_empty());
        let tiny = ImageView::new(&pixels[..4], 2, 2, 2).unwrap();
        // Either refused or empty, never a panic.
        if let Ok(f) = view_features(&tiny, &FeatureConfig::default()) {
            assert!(f.is_empty());
        }
    }
}
