//! The homography between two photographs of a plane (`relais features match`): SURF
//! features matched both ways with Lowe's ratio, MSAC over 4-point homographies, a
//! homography given only when its support is conclusive, then refined to sub-pixel by
//! Lucas–Kanade on the image warped by the estimate.
//!
//! Conclusive support, each test a failure a wrong homography shows and a right one does
//! not (unrelated photographs give 5–10 "inliers" by chance; docs/homography.md):
//! - [`HomographyConfig::min_inliers`] inliers;
//! - spread: the inliers cover a part of both images ([`HomographyConfig::min_spread`]);
//! - no runner-up: the matches it does not explain hold no second homography with a
//!   comparable share ([`HomographyConfig::max_runner_up`]), as a repeated pattern would;
//! - a plausible map: orientation kept, area scaled by 1/16 to 16, every corner of A
//!   mapped to a finite point in front (no horizon inside the image);
//! - alignment: B warped into A's frame (or A into B's) by the estimate must align with
//!   the other image at most inliers to sub-pixel (Lucas–Kanade with gain and bias,
//!   forward–backward checked), and the corrected correspondences must agree on one
//!   homography to a pixel; that homography is the one given.
//!
//! Assumptions: the scene is planar (or far), the two images overlap by a fair share, and
//! neither is mirrored.

use nalgebra::{Matrix3, Vector2, Vector3};
use relais_features::{estimate_homography, Homography, ImageView};
use relais_klt::{track, KltConfig, PyramidBuffer, Status, Track};
use relais_ransac::SplitMix64;
use std::fmt;

use crate::surf_features::{distance2, view_features, Feature, FeatureConfig, NearestTwo};

/// Settings of [`match_images`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomographyConfig {
    /// Features of both images (default: oriented SURF, Hessian threshold 300, the 2000
    /// strongest).
    pub features: FeatureConfig,
    /// Lowe's ratio (default 0.8), applied both ways (mutual nearest neighbours).
    pub ratio: f32,
    /// MSAC threshold on the symmetric transfer error, pixels (default 3).
    pub ransac_px: f64,
    /// MSAC samples at most (default 2000).
    pub max_iterations: usize,
    /// Inliers needed (default 15).
    pub min_inliers: usize,
    /// Largest ratio of a runner-up homography's inliers to the best's (default 0.4).
    pub max_runner_up: f64,
    /// Smallest spread of the inliers in each image: the square root of their bounding
    /// box's share of the image (default 0.1).
    pub min_spread: f64,
    /// Refine by Lucas–Kanade on the warped image, and give no homography that the
    /// alignment does not confirm (default on). Off: the MSAC estimate, unchecked.
    pub refine: bool,
    /// Largest standard deviation of a corner of A mapped by the refined homography,
    /// pixels (default 1: three σ within 3 px); beyond it the corners are extrapolated
    /// from too small a part of the image, or the alignment is too loose, to be trusted.
    pub max_corner_sigma_px: f64,
    /// Seed of the MSAC samples.
    pub seed: u64,
}

impl Default for HomographyConfig {
    fn default() -> Self {
        HomographyConfig {
            features: FeatureConfig {
                surf: FeatureConfig::default().surf.with_upright(false),
                max_features: 2000,
                // Bilinear: the MSAC estimate the alignment starts from is the better for it.
                sampling: relais_features::surf::Sampling::Bilinear,
                ..FeatureConfig::default()
            },
            ratio: 0.8,
            ransac_px: 3.0,
            max_iterations: 2000,
            min_inliers: 15,
            max_runner_up: 0.4,
            min_spread: 0.1,
            refine: true,
            max_corner_sigma_px: 1.0,
            seed: 0,
        }
    }
}

/// A homography found between two images.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarMatch {
    /// H mapping pixels of A to B, H₃₃ = 1.
    pub h: Matrix3<f64>,
    /// Inlier matches as (feature of A, feature of B), indices into `features_a`/`_b`.
    pub inliers: Vec<(usize, usize)>,
    /// Descriptor matches.
    pub matches: usize,
    /// Inliers of the best other homography among the rest.
    pub runner_up: usize,
    /// Correspondences the refinement confirmed to sub-pixel (0 without refinement).
    pub refined: usize,
    /// Standard deviation of the corners of A mapped by `h`, pixels (infinite without
    /// refinement).
    pub corner_sigma_px: f64,
    /// The features of A, strongest first.
    pub features_a: Vec<Feature>,
    /// The features of B.
    pub features_b: Vec<Feature>,
}

/// Why no homography was given.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum NoHomography {
    /// Too few matches.
    TooFewMatches {
        /// Found.
        matches: usize,
        /// Needed.
        needed: usize,
    },
    /// The best homography has too few inliers.
    TooFewInliers {
        /// Its inliers.
        inliers: usize,
        /// Needed.
        needed: usize,
    },
    /// The inliers lie in too small a part of an image.
    Clustered {
        /// The smaller spread of the two images.
        spread: f64,
    },
    /// A second homography has comparable support.
    Ambiguous {
        /// The best's inliers.
        inliers: usize,
        /// The runner-up's.
        runner_up: usize,
    },
    /// The images warped by the homography do not align at the inliers (the refinement
    /// confirmed too few of them to sub-pixel).
    NotAligned {
        /// The descriptor inliers.
        inliers: usize,
    },
    /// The refined homography is uncertain at the corners of A.
    Uncertain {
        /// The largest corner σ, pixels.
        corner_sigma_px: f64,
    },
    /// The map is not one between two views of a plane (mirrored, degenerate, horizon in
    /// the image, an area scaled by more than 16).
    Implausible,
}

impl fmt::Display for NoHomography {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoHomography::TooFewMatches { matches, needed } => {
                write!(f, "{matches} descriptor matches, {needed} needed")
            }
            NoHomography::TooFewInliers { inliers, needed } => write!(
                f,
                "the best homography has {inliers} inliers, {needed} needed (unrelated images?)"
            ),
            NoHomography::Clustered { spread } => write!(
                f,
                "the inliers cover too little of the images (spread {spread:.3})"
            ),
            NoHomography::Ambiguous { inliers, runner_up } => write!(
                f,
                "ambiguous: another homography has {runner_up} inliers against the best's {inliers}"
            ),
            NoHomography::NotAligned { inliers } => write!(
                f,
                "the images warped by the best homography ({inliers} descriptor inliers) do not align"
            ),
            NoHomography::Uncertain { corner_sigma_px } => write!(
                f,
                "the homography is uncertain at the image corners (σ {corner_sigma_px:.2} px)"
            ),
            NoHomography::Implausible => write!(
                f,
                "the best homography is not a map between two views of a plane"
            ),
        }
    }
}

/// Why [`match_images`] failed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum HomographyMatchError {
    /// An invalid setting.
    InvalidConfig,
    /// An image the detector refuses (too small).
    Image,
    /// No conclusive homography.
    NoHomography(NoHomography),
}

impl fmt::Display for HomographyMatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HomographyMatchError::InvalidConfig => write!(f, "invalid matching settings"),
            HomographyMatchError::Image => write!(f, "an image is too small for the detector"),
            HomographyMatchError::NoHomography(why) => write!(f, "no homography: {why}"),
        }
    }
}

impl std::error::Error for HomographyMatchError {}

fn pixel(f: &Feature) -> Vector2<f64> {
    Vector2::new(f64::from(f.px[0]), f64::from(f.px[1]))
}

/// The homography mapping image A to image B, if the support is conclusive.
///
/// # Errors
/// [`HomographyMatchError::NoHomography`] with the reason; the other variants for bad
/// input.
pub fn match_images(
    a: &ImageView<'_, u8>,
    b: &ImageView<'_, u8>,
    config: &HomographyConfig,
) -> Result<PlanarMatch, HomographyMatchError> {
    let c = config;
    let valid = c.ratio > 0.0
        && c.ratio <= 1.0
        && c.ransac_px > 0.0
        && c.max_iterations > 0
        && c.min_inliers >= 8
        && (0.0..=1.0).contains(&c.max_runner_up)
        && (0.0..=1.0).contains(&c.min_spread)
        && c.max_corner_sigma_px > 0.0;
    if !valid {
        return Err(HomographyMatchError::InvalidConfig);
    }
    let none = HomographyMatchError::NoHomography;
    let fa = view_features(a, &c.features).map_err(|_| HomographyMatchError::Image)?;
    let fb = view_features(b, &c.features).map_err(|_| HomographyMatchError::Image)?;
    let pairs = mutual_matches(&fa, &fb, c.ratio);
    if pairs.len() < c.min_inliers {
        return Err(none(NoHomography::TooFewMatches {
            matches: pairs.len(),
            needed: c.min_inliers,
        }));
    }
    let mut rng = SplitMix64::new(c.seed);
    let (h, mask) =
        ransac(&fa, &fb, &pairs, c, &mut rng).ok_or(none(NoHomography::TooFewInliers {
            inliers: 0,
            needed: c.min_inliers,
        }))?;
    let inliers: Vec<(usize, usize)> = pairs
        .iter()
        .zip(&mask)
        .filter(|(_, m)| **m)
        .map(|(p, _)| *p)
        .collect();
    if inliers.len() < c.min_inliers {
        return Err(none(NoHomography::TooFewInliers {
            inliers: inliers.len(),
            needed: c.min_inliers,
        }));
    }
    let spread = spread(
        inliers.iter().map(|p| pixel(&fa[p.0])),
        a.width(),
        a.height(),
    )
    .min(spread(
        inliers.iter().map(|p| pixel(&fb[p.1])),
        b.width(),
        b.height(),
    ));
    if spread < c.min_spread {
        return Err(none(NoHomography::Clustered { spread }));
    }
    if !plausible(&h, a.width(), a.height()) {
        return Err(none(NoHomography::Implausible));
    }
    // The competitors are the matches the best homography does not explain even loosely:
    // near misses of its own (imprecise keypoints in a blurred image) are not a second
    // plane or a repeated pattern.
    let loose = 2.0 * c.ransac_px;
    let rest: Vec<(usize, usize)> = pairs
        .iter()
        .filter(|(i, j)| {
            apply(&h, &pixel(&fa[*i])).is_none_or(|q| (q - pixel(&fb[*j])).norm() > loose)
        })
        .copied()
        .collect();
    let runner_up = runner_up(&fa, &fb, &rest, inliers.len(), c, &mut rng);
    if runner_up as f64 > c.max_runner_up * inliers.len() as f64 {
        return Err(none(NoHomography::Ambiguous {
            inliers: inliers.len(),
            runner_up,
        }));
    }
    let (mut h, mut refined, mut sigma) = (h, 0, f64::INFINITY);
    if c.refine {
        // Sharp images first; then both smoothed, for a pair of which one is blurred (the
        // smoothing brings their blurs closer).
        for smooth in REFINE_SMOOTHING {
            let mut current = h;
            // A second round starts from a warp the first made closer.
            for _ in 0..REFINE_ROUNDS {
                let r = refine(a, b, &fa, &inliers, current, smooth, c, &mut rng);
                if r.confirmed == 0 {
                    break;
                }
                (current, refined, sigma) = (r.h, r.confirmed, r.corner_sigma_px);
            }
            if refined > 0 {
                h = current;
                break;
            }
        }
        // The alignment is the independent check of the descriptors' verdict: the images
        // warped by a wrong homography do not align, and then there is none.
        if refined == 0 {
            return Err(none(NoHomography::NotAligned {
                inliers: inliers.len(),
            }));
        }
        if !(sigma <= c.max_corner_sigma_px) {
            return Err(none(NoHomography::Uncertain {
                corner_sigma_px: sigma,
            }));
        }
    }
    Ok(PlanarMatch {
        h: h / h[(2, 2)],
        inliers,
        matches: pairs.len(),
        runner_up,
        refined,
        corner_sigma_px: sigma,
        features_a: fa,
        features_b: fb,
    })
}

/// For each feature of `from`, its nearest and second-nearest features of `to` (same
/// Laplacian sign).
fn nearest(from: &[Feature], to: &[Feature]) -> Vec<NearestTwo> {
    from.iter()
        .map(|f| {
            let mut near = NearestTwo::default();
            for (j, t) in to.iter().enumerate() {
                if t.dark_blob == f.dark_blob {
                    near.offer(j, distance2(&f.descriptor, &t.descriptor));
                }
            }
            near
        })
        .collect()
}

/// Mutual nearest neighbours that pass the ratio test both ways.
fn mutual_matches(fa: &[Feature], fb: &[Feature], ratio: f32) -> Vec<(usize, usize)> {
    let (ab, ba) = (nearest(fa, fb), nearest(fb, fa));
    ab.iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let (j, _) = m.passing(ratio)?;
            let (back, _) = ba.get(j)?.passing(ratio)?;
            (back == i).then_some((i, j))
        })
        .collect()
}

fn ransac(
    fa: &[Feature],
    fb: &[Feature],
    pairs: &[(usize, usize)],
    c: &HomographyConfig,
    rng: &mut SplitMix64,
) -> Option<(Matrix3<f64>, Vec<bool>)> {
    ransac_capped(fa, fb, pairs, c.ransac_px, c.max_iterations, rng)
}

fn ransac_capped(
    fa: &[Feature],
    fb: &[Feature],
    pairs: &[(usize, usize)],
    threshold_px: f64,
    max_iterations: usize,
    rng: &mut SplitMix64,
) -> Option<(Matrix3<f64>, Vec<bool>)> {
    if pairs.len() < 4 {
        return None;
    }
    let pa: Vec<Vector2<f64>> = pairs.iter().map(|p| pixel(&fa[p.0])).collect();
    let pb: Vec<Vector2<f64>> = pairs.iter().map(|p| pixel(&fb[p.1])).collect();
    let mut mask = vec![false; pairs.len()];
    let est = estimate_homography(
        &pa,
        &pb,
        threshold_px,
        max_iterations.max(1),
        rng,
        &mut mask,
    )
    .ok()
    .flatten()?;
    Some((est.h.0, mask))
}

/// Inliers of the best homography among `rest`, searched with the samples a competitor
/// of more than `max_runner_up × inliers` needs.
fn runner_up(
    fa: &[Feature],
    fb: &[Feature],
    rest: &[(usize, usize)],
    inliers: usize,
    c: &HomographyConfig,
    rng: &mut SplitMix64,
) -> usize {
    let needed = (c.max_runner_up * inliers as f64).floor() as usize + 1;
    if rest.len() < needed.max(4) {
        return 0;
    }
    let w = needed as f64 / rest.len() as f64;
    let samples = ((0.001f64).ln() / (1.0 - w.powi(4)).ln()).ceil();
    let samples = if samples.is_finite() {
        (samples as usize).min(c.max_iterations)
    } else {
        c.max_iterations
    };
    ransac_capped(fa, fb, rest, c.ransac_px, samples, rng)
        .map_or(0, |(_, m)| m.iter().filter(|x| **x).count())
}

/// Square root of the share of the image the points' bounding box covers.
fn spread(points: impl Iterator<Item = Vector2<f64>>, width: usize, height: usize) -> f64 {
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in points {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let area = ((hi.x - lo.x) * (hi.y - lo.y)).max(0.0);
    (area / (width as f64 * height as f64)).sqrt()
}

/// Largest factor by which the map may scale an area (either way).
const MAX_AREA_SCALE: f64 = 16.0;

/// Whether `h` is a plausible map between two views of a plane for an image of this size.
fn plausible(h: &Matrix3<f64>, width: usize, height: usize) -> bool {
    let (w, ht) = (width as f64, height as f64);
    let corners = [
        Vector2::new(0.0, 0.0),
        Vector2::new(w, 0.0),
        Vector2::new(w, ht),
        Vector2::new(0.0, ht),
    ];
    let mut mapped = [Vector2::zeros(); 4];
    for (m, c) in mapped.iter_mut().zip(&corners) {
        let p = h * Vector3::new(c.x, c.y, 1.0);
        // The sign of the last coordinate must be the same at every corner (no horizon
        // crosses the image) and positive after normalisation by h₃₃.
        if !(p.z * h[(2, 2)] > 0.0) {
            return false;
        }
        *m = Vector2::new(p.x / p.z, p.y / p.z);
        if !m.iter().all(|v| v.is_finite()) {
            return false;
        }
    }
    // Shoelace areas, signed: the same sign keeps the orientation.
    let area = |q: &[Vector2<f64>; 4]| {
        0.5 * (0..4)
            .map(|i| q[i].x * q[(i + 1) % 4].y - q[(i + 1) % 4].x * q[i].y)
            .sum::<f64>()
    };
    let ratio = area(&mapped) / area(&corners);
    ratio > 1.0 / MAX_AREA_SCALE && ratio < MAX_AREA_SCALE
}

/// Pyramid levels of the refinement: the estimate is within a few pixels already.
const REFINE_LEVELS: usize = 2;
/// Smoothing (Gaussian σ, pixels) of the refinement's tries: none, then both images.
const REFINE_SMOOTHING: [f32; 3] = [0.0, 2.0, 4.0];
/// Rounds of refinement.
const REFINE_ROUNDS: usize = 2;
/// Inlier threshold of the refit on refined correspondences, pixels.
const REFINED_RANSAC_PX: f64 = 1.0;

/// `h` refined: the image that `h` magnifies less is warped into the other's frame; the
/// strongest corner of each grid cell of the other image, over the region its inliers
/// cover, is followed by Lucas–Kanade (translation, gain and bias, forward–backward
/// checked) into the warped one, and the homography is fitted again to the corrected
/// correspondences. Corners, not the SURF blob centres, because a corner's position is
/// well determined in every direction, blurred or not. Kept only when most corners were
/// followed within the MSAC threshold of the estimate and most of those agree on the
/// refit to a pixel; otherwise `confirmed` is 0.
#[allow(clippy::too_many_arguments)]
fn refine(
    a: &ImageView<'_, u8>,
    b: &ImageView<'_, u8>,
    fa: &[Feature],
    inliers: &[(usize, usize)],
    h: Matrix3<f64>,
    smooth: f32,
    c: &HomographyConfig,
    rng: &mut SplitMix64,
) -> Refined {
    let unrefined = Refined {
        h,
        confirmed: 0,
        corner_sigma_px: f64::INFINITY,
    };
    let Some(h_inv) = h.try_inverse() else {
        return unrefined;
    };
    // Track in the frame of A, on B warped back (B is upsampled where H shrinks A), or in
    // the frame of B, on A warped forward (where H enlarges A).
    let centre = Vector2::new(a.width() as f64 / 2.0, a.height() as f64 / 2.0);
    let forward = local_scale(&h, &centre) <= 1.0;
    let (fixed, moving, map) = if forward { (a, b, h) } else { (b, a, h_inv) };
    let region: Vec<Vector2<f64>> = inliers
        .iter()
        .filter_map(|p| {
            let q = pixel(&fa[p.0]);
            if forward {
                Some(q)
            } else {
                apply(&h, &q)
            }
        })
        .collect();
    let (w, ht) = (fixed.width(), fixed.height());
    let mut warped = warp(moving, &map, w, ht);
    let mut still: Vec<f32> = (0..ht)
        .flat_map(|y| fixed.row(y).unwrap_or(&[]).iter().map(|&v| f32::from(v)))
        .collect();
    if smooth > 0.0 {
        gaussian_blur(&mut warped, w, ht, smooth);
        gaussian_blur(&mut still, w, ht, smooth);
    }
    let (Ok(warped_view), Ok(still_view)) = (
        ImageView::new(&warped, w, ht, w),
        ImageView::new(&still, w, ht, w),
    ) else {
        return unrefined;
    };
    // Corners of the image as tracked (smoothed too, so that the blocks of a heavily
    // compressed image or the grain of a noisy one give none).
    let still_u8: Vec<u8> = still
        .iter()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect();
    let Ok(corner_view) = ImageView::new(&still_u8, w, ht, w) else {
        return unrefined;
    };
    let points = grid_corners(&corner_view, moving, &map, &region);
    if points.len() < c.min_inliers {
        return unrefined;
    }
    let Some(moved) = track_points(&still_view, &warped_view, &points) else {
        return unrefined;
    };
    // Back to correspondences (pixel of A, pixel of B): a point p of the fixed image is
    // seen at m in the warped one, which is `map · m` in the moving image.
    let (mut src, mut dst) = (Vec::new(), Vec::new());
    for (p, m) in points.iter().zip(&moved) {
        let Some(m) = m else { continue };
        if (m - p).norm() > c.ransac_px {
            continue;
        }
        let Some(other) = apply(&map, m) else {
            continue;
        };
        let (pa, pb) = if forward { (*p, other) } else { (other, *p) };
        src.push(pa);
        dst.push(pb);
    }
    if src.len() < c.min_inliers || 2 * src.len() < points.len() {
        return unrefined;
    }
    let mut mask = vec![false; src.len()];
    let Some(est) = estimate_homography(
        &src,
        &dst,
        REFINED_RANSAC_PX,
        c.max_iterations,
        rng,
        &mut mask,
    )
    .ok()
    .flatten() else {
        return unrefined;
    };
    // Most corrected correspondences must agree on one homography to a pixel; each was
    // kept within the MSAC threshold of the estimate, so the refit cannot stray from it
    // where the inliers are.
    if est.inlier_count < c.min_inliers || 2 * est.inlier_count < src.len() {
        return unrefined;
    }
    let refined = est.h.0 / est.h.0[(2, 2)];
    let kept: Vec<(Vector2<f64>, Vector2<f64>)> = src
        .iter()
        .zip(&dst)
        .zip(&mask)
        .filter(|(_, m)| **m)
        .map(|((p, q), _)| (*p, *q))
        .collect();
    Refined {
        h: refined,
        confirmed: est.inlier_count,
        corner_sigma_px: corner_sigma(&refined, &kept, a.width(), a.height()),
    }
}

/// Side of the grid cells of the refinement's corners, pixels.
const GRID_CELL: usize = 24;
/// Margin a corner keeps from the edges of both images (the tracker's window), pixels.
const GRID_MARGIN: f64 = 16.0;

/// The strongest Shi–Tomasi corner of each grid cell of `fixed` inside the bounding box
/// of `region`, where `map` takes it well inside `moving` (cells with no texture give
/// none: a corner weaker than 1 % of the strongest is dropped).
fn grid_corners(
    fixed: &ImageView<'_, u8>,
    moving: &ImageView<'_, u8>,
    map: &Matrix3<f64>,
    region: &[Vector2<f64>],
) -> Vec<Vector2<f64>> {
    use relais_features::{harris_response, CornerMeasure, HarrisConfig};
    let (w, h) = (fixed.width(), fixed.height());
    let mut config = HarrisConfig::default();
    config.measure = CornerMeasure::ShiTomasi;
    let mut scratch = vec![0.0f32; HarrisConfig::scratch_len(w, h)];
    let mut response = vec![0.0f32; w * h];
    if harris_response(fixed, &config, &mut scratch, &mut response).is_err() || region.is_empty() {
        return Vec::new();
    }
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in region {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let strongest = response.iter().copied().fold(0.0f32, f32::max);
    let inside = |p: &Vector2<f64>, w: usize, h: usize| {
        p.x >= GRID_MARGIN
            && p.y >= GRID_MARGIN
            && p.x < w as f64 - GRID_MARGIN
            && p.y < h as f64 - GRID_MARGIN
    };
    let mut out = Vec::new();
    for cy in (0..h).step_by(GRID_CELL) {
        for cx in (0..w).step_by(GRID_CELL) {
            let mut best: Option<(f32, usize, usize)> = None;
            for y in cy..(cy + GRID_CELL).min(h) {
                for x in cx..(cx + GRID_CELL).min(w) {
                    let r = response[y * w + x];
                    if best.is_none_or(|b| r > b.0) {
                        best = Some((r, x, y));
                    }
                }
            }
            let Some((r, x, y)) = best else { continue };
            let p = Vector2::new(x as f64, y as f64);
            let in_region = p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y;
            let mapped =
                apply(map, &p).is_some_and(|q| inside(&q, moving.width(), moving.height()));
            if r > 0.01 * strongest && in_region && inside(&p, w, h) && mapped {
                out.push(p);
            }
        }
    }
    out
}

fn apply(h: &Matrix3<f64>, p: &Vector2<f64>) -> Option<Vector2<f64>> {
    Homography(*h).apply(p)
}

/// √|det J| of the map at `p`: how much it scales lengths there.
fn local_scale(h: &Matrix3<f64>, p: &Vector2<f64>) -> f64 {
    let e = 0.5;
    let (Some(c), Some(x), Some(y)) = (
        apply(h, p),
        apply(h, &(p + Vector2::new(e, 0.0))),
        apply(h, &(p + Vector2::new(0.0, e))),
    ) else {
        return 1.0;
    };
    let (dx, dy) = ((x - c) / e, (y - c) / e);
    (dx.x * dy.y - dx.y * dy.x).abs().sqrt()
}

/// A refinement's outcome.
struct Refined {
    /// The homography, H₃₃ = 1.
    h: Matrix3<f64>,
    /// Correspondences it was fitted to (0: not refined).
    confirmed: usize,
    /// The largest standard deviation of a corner of A mapped by it, pixels of B.
    corner_sigma_px: f64,
}

/// The standard deviation of the corners of A mapped by `h`, from the fit to
/// `pairs` (Gauss–Newton covariance σ² (JᵀJ)⁻¹ of H's eight parameters, σ the residual
/// RMS): the largest over the corners, along its worst direction, pixels of B. It grows as
/// the pairs shrink to a small part of A and the corners are extrapolations.
fn corner_sigma(
    h: &Matrix3<f64>,
    pairs: &[(Vector2<f64>, Vector2<f64>)],
    width: usize,
    height: usize,
) -> f64 {
    use nalgebra::SMatrix;
    type J = SMatrix<f64, 2, 8>;
    let jacobian = |p: &Vector2<f64>| -> Option<(Vector2<f64>, J)> {
        let v = h * Vector3::new(p.x, p.y, 1.0);
        if !(v.z.abs() > 1e-12) {
            return None;
        }
        let (u, w) = (Vector2::new(v.x / v.z, v.y / v.z), 1.0 / v.z);
        let row = [p.x, p.y, 1.0];
        let mut j = J::zeros();
        for k in 0..3 {
            j[(0, k)] = row[k] * w;
            j[(1, 3 + k)] = row[k] * w;
        }
        for k in 0..2 {
            j[(0, 6 + k)] = -u.x * row[k] * w;
            j[(1, 6 + k)] = -u.y * row[k] * w;
        }
        Some((u, j))
    };
    let (mut jtj, mut sse) = (SMatrix::<f64, 8, 8>::zeros(), 0.0);
    for (p, q) in pairs {
        let Some((u, j)) = jacobian(p) else {
            return f64::INFINITY;
        };
        jtj += j.transpose() * j;
        sse += (u - q).norm_squared();
    }
    let dof = (2 * pairs.len()).saturating_sub(8).max(1) as f64;
    let Some(cov) = jtj.try_inverse().map(|m| m * (sse / dof)) else {
        return f64::INFINITY;
    };
    let (w, ht) = (width as f64, height as f64);
    [
        Vector2::new(0.0, 0.0),
        Vector2::new(w, 0.0),
        Vector2::new(w, ht),
        Vector2::new(0.0, ht),
    ]
    .iter()
    .map(|c| match jacobian(c) {
        Some((_, j)) => (j * cov * j.transpose())
            .symmetric_eigenvalues()
            .max()
            .max(0.0)
            .sqrt(),
        None => f64::INFINITY,
    })
    .fold(0.0, f64::max)
}

/// Separable Gaussian blur of σ `sigma` in place (the edge repeated).
fn gaussian_blur(image: &mut [f32], width: usize, height: usize, sigma: f32) {
    let r = (3.0 * sigma).ceil() as isize;
    let taps: Vec<f32> = (-r..=r)
        .map(|i| (-((i * i) as f32) / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f32 = taps.iter().sum();
    let mut tmp = vec![0.0f32; image.len()];
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    for y in 0..height {
        for x in 0..width {
            let s: f32 = taps
                .iter()
                .enumerate()
                .map(|(k, t)| t * image[y * width + clamp(x as isize + k as isize - r, width)])
                .sum();
            tmp[y * width + x] = s / norm;
        }
    }
    for y in 0..height {
        for x in 0..width {
            let s: f32 = taps
                .iter()
                .enumerate()
                .map(|(k, t)| t * tmp[clamp(y as isize + k as isize - r, height) * width + x])
                .sum();
            image[y * width + x] = s / norm;
        }
    }
}

/// `image` resampled (bilinear) into a `width × height` frame: pixel x of the result is
/// `image` at `map · x`; outside `image`, NaN-free zero.
fn warp(image: &ImageView<'_, u8>, map: &Matrix3<f64>, width: usize, height: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; width * height];
    for y in 0..height {
        for x in 0..width {
            let p = map * Vector3::new(x as f64, y as f64, 1.0);
            if !(p.z.abs() > 1e-12) {
                continue;
            }
            let (u, v) = (p.x / p.z, p.y / p.z);
            if let Some(g) = image.bilinear(u as f32, v as f32) {
                out[y * width + x] = g;
            }
        }
    }
    out
}

/// Lucas–Kanade (translation, gain and bias, forward–backward checked) of `points` from
/// `fixed` to `warped`; `None` for each point not followed.
fn track_points(
    fixed: &ImageView<'_, f32>,
    warped: &ImageView<'_, f32>,
    points: &[Vector2<f64>],
) -> Option<Vec<Option<Vector2<f64>>>> {
    let (w, h) = (fixed.width(), fixed.height());
    let len = PyramidBuffer::<Vec<f32>>::buffer_len(w, h, REFINE_LEVELS).ok()?;
    let mut pa = PyramidBuffer::new(vec![0.0; len]);
    let mut pb = PyramidBuffer::new(vec![0.0; len]);
    pa.build(fixed, REFINE_LEVELS).ok()?;
    pb.build(warped, REFINE_LEVELS).ok()?;
    let (pa, pb) = (pa.pyramid()?, pb.pyramid()?);
    let mut config = KltConfig::default();
    config.photometric = true;
    config.consensus_retry = false;
    config.fb_threshold = Some(0.3);
    let start: Vec<[f32; 2]> = points.iter().map(|p| [p.x as f32, p.y as f32]).collect();
    let mut out = vec![Track::default(); start.len()];
    track(&pa, &pb, &start, None, &config, &mut out).ok()?;
    Some(
        out.iter()
            .map(|t| {
                (t.status == Status::Tracked).then(|| Vector2::new(f64::from(t.x), f64::from(t.y)))
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plausible_maps_keep_orientation_and_area() {
        let id = Matrix3::identity();
        assert!(plausible(&id, 640, 480));
        let mirror = Matrix3::new(-1.0, 0.0, 640.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(!plausible(&mirror, 640, 480));
        let tiny = Matrix3::new(0.1, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0);
        assert!(!plausible(&tiny, 640, 480));
        // A horizon through the image.
        let horizon = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0 / 200.0, 1.0);
        assert!(!plausible(&horizon, 640, 480));
        let tilt = Matrix3::new(1.0, 0.1, 5.0, 0.02, 0.9, 3.0, 1e-4, 2e-5, 1.0);
        assert!(plausible(&tilt, 640, 480));
    }

    /// A smooth random texture (sums of sines with seeded phases), w × h.
    fn texture(w: usize, h: usize, seed: u64) -> Vec<u8> {
        let mut rng = SplitMix64::new(seed);
        use rand_core::RngCore;
        let waves: Vec<(f64, f64, f64)> = (0..40)
            .map(|_| {
                let r = |rng: &mut SplitMix64| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                (
                    0.05 + 0.4 * r(&mut rng),
                    0.05 + 0.4 * r(&mut rng),
                    6.3 * r(&mut rng),
                )
            })
            .collect();
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                let v: f64 = waves
                    .iter()
                    .map(|(a, b, p)| (a * x + b * y + p).sin())
                    .sum();
                (128.0 + 14.0 * v).clamp(0.0, 255.0) as u8
            })
            .collect()
    }

    fn warped(src: &[u8], w: usize, h: usize, hm: &Matrix3<f64>) -> Vec<u8> {
        let view = ImageView::new(src, w, h, w).unwrap();
        let inv = hm.try_inverse().unwrap();
        warp(&view, &inv, w, h)
            .iter()
            .map(|v| v.round() as u8)
            .collect()
    }

    #[test]
    fn a_known_homography_is_found_to_a_tenth_of_a_pixel() {
        let (w, h) = (400, 300);
        let a = texture(w, h, 3);
        let truth = Matrix3::new(0.95, -0.1, 12.0, 0.08, 1.02, -7.0, 1e-4, -5e-5, 1.0);
        let b = warped(&a, w, h, &truth);
        let (va, vb) = (
            ImageView::new(&a, w, h, w).unwrap(),
            ImageView::new(&b, w, h, w).unwrap(),
        );
        let m = match_images(&va, &vb, &HomographyConfig::default()).unwrap();
        assert!(m.refined > 0 && m.corner_sigma_px < 1.0);
        for p in [
            Vector2::new(50.0, 50.0),
            Vector2::new(350.0, 250.0),
            Vector2::new(200.0, 150.0),
        ] {
            let e = (apply(&m.h, &p).unwrap() - apply(&truth, &p).unwrap()).norm();
            assert!(e < 0.1, "{e} px at {p}");
        }
        // Unrefined, the MSAC estimate is coarser but near.
        let coarse = HomographyConfig {
            refine: false,
            ..HomographyConfig::default()
        };
        let m = match_images(&va, &vb, &coarse).unwrap();
        assert_eq!(m.refined, 0);
        assert!(
            (apply(&m.h, &Vector2::new(200.0, 150.0)).unwrap()
                - apply(&truth, &Vector2::new(200.0, 150.0)).unwrap())
            .norm()
                < 3.0
        );
    }

    #[test]
    fn unrelated_or_mirrored_images_give_no_homography() {
        let (w, h) = (400, 300);
        let a = texture(w, h, 3);
        let other = texture(w, h, 4);
        let va = ImageView::new(&a, w, h, w).unwrap();
        let vo = ImageView::new(&other, w, h, w).unwrap();
        assert!(matches!(
            match_images(&va, &vo, &HomographyConfig::default()),
            Err(HomographyMatchError::NoHomography(_))
        ));
        let mirrored: Vec<u8> = (0..w * h)
            .map(|i| a[(i / w) * w + (w - 1 - i % w)])
            .collect();
        let vm = ImageView::new(&mirrored, w, h, w).unwrap();
        assert!(matches!(
            match_images(&va, &vm, &HomographyConfig::default()),
            Err(HomographyMatchError::NoHomography(_))
        ));
        let bad = HomographyConfig {
            ratio: 0.0,
            ..HomographyConfig::default()
        };
        assert_eq!(
            match_images(&va, &va, &bad),
            Err(HomographyMatchError::InvalidConfig)
        );
    }

    #[test]
    fn the_local_scale_of_a_zoom_is_the_zoom() {
        let z = Matrix3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0);
        assert!((local_scale(&z, &Vector2::new(10.0, 20.0)) - 2.0).abs() < 1e-9);
    }
}
