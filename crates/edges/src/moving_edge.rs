//! Moving edges (Bouthemy; Comport et al.): sites sampled along each visible segment
//! projected with the predicted pose, each searched along the projected line's normal for
//! the strongest intensity step, and the sites of a segment that do not fall on one line
//! (RANSAC) dropped.
//!
//! Pixels: the camera's (distortion applied). A segment is projected end to end (its
//! image is taken as straight between the ends: the distortion's bending over one
//! segment is assumed below a pixel).

use crate::wireframe::Wireframe;
use heapless::Vec;
use nalgebra::{Vector2, Vector3};
use relais_camera_model::Camera;
use relais_features::ImageView;
use relais_pose_oi::Pose;

/// Settings of the moving-edge search.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MovingEdgeConfig {
    /// Distance between sites along a projected segment, px (default 8).
    pub sample_step_px: f64,
    /// Search range on each side of the predicted position along the normal, px
    /// (default 10): the largest image motion followed in one frame.
    pub range_px: usize,
    /// Half-width of the step detector across the edge, px (default 2).
    pub step_half_width_px: usize,
    /// Smallest intensity step accepted, grey levels (default 12).
    pub min_contrast: f32,
    /// Sites this close to the image border or to a segment's ends are not sampled, px
    /// (default 4).
    pub margin_px: f64,
    /// Distance to the segment's fitted line beyond which a site is an outlier, px
    /// (default 1.5).
    pub line_fit_threshold_px: f64,
    /// Cameras nearer than this to a segment's end do not see it, m (default 0.01).
    pub near_m: f64,
    /// A site's step must be within this ratio of its segment's mean step in the
    /// previous frame, and of its sign (0, the default: no such test). Assumes a
    /// segment's contrast is even along it, which a textured face's is not
    /// (docs/edges.md).
    pub contrast_ratio: f32,
    /// Take the local maximum of the step nearest the prediction among those at least
    /// this share of the strongest (default 0.7; 0: the strongest). Assumes the motion
    /// since the prediction is small against the distance to the next edge inside a
    /// face: a textured face's edges a few pixels in are often a little stronger than its
    /// border (docs/edges.md measures the choice).
    pub nearest_share: f32,
    /// Drop the sites another face hides from the camera (default on; a convex model
    /// has none, a building's wing hides part of the other).
    pub hidden_lines: bool,
    /// How far in front of a site a face must cross the line of sight to hide it, m
    /// (default 0.002: the faces that meet at the site's segment do not).
    pub hidden_margin_m: f64,
    /// Keep only the sites of the sign most of their segment's sites have (default off).
    /// Assumes one background along a segment; a box over a paper and a darker desk has
    /// both signs along one edge.
    pub polarity: bool,
}

impl Default for MovingEdgeConfig {
    fn default() -> Self {
        MovingEdgeConfig {
            sample_step_px: 8.0,
            range_px: 10,
            step_half_width_px: 2,
            min_contrast: 12.0,
            margin_px: 4.0,
            line_fit_threshold_px: 1.5,
            near_m: 0.01,
            contrast_ratio: 0.0,
            nearest_share: 0.7,
            hidden_lines: true,
            hidden_margin_m: 0.002,
            polarity: false,
        }
    }
}

/// One site: a point of a model segment, where it was predicted in the image and where
/// the edge was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Index of its segment in the wireframe.
    pub segment: u16,
    /// The model point it samples, model frame, m.
    pub model: [f64; 3],
    /// Its predicted pixel.
    pub predicted: [f64; 2],
    /// Where the edge was found, px.
    pub found: [f64; 2],
    /// The intensity step found (signed along the normal), grey levels.
    pub contrast: f32,
}

/// Whether (x, y) is at least `margin` pixels inside the image's pixel centres.
pub(crate) fn inside(image: &ImageView<'_, u8>, x: f64, y: f64, margin: f64) -> bool {
    x >= margin
        && y >= margin
        && x <= image.width() as f64 - 1.0 - margin
        && y <= image.height() as f64 - 1.0 - margin
}

/// The bilinear intensity at (x, y), `None` outside the image.
pub(crate) fn sample(image: &ImageView<'_, u8>, x: f64, y: f64) -> Option<f32> {
    if !inside(image, x, y, 0.0) {
        return None;
    }
    image.bilinear(x as f32, y as f32)
}

/// Longest intensity profile along a normal: range and step half-width are bounded so
/// that 2 (range + half-width + 1) + 1 samples fit.
const MAX_PROFILE: usize = 129;

/// The intensity profile across the edge at `p` along the unit normal `n`, from
/// −`half` to +`half` px, each value the mean of three lines 1 px apart along the edge
/// (with the step detector, an oriented mask: a texture edge across the segment adds
/// little); `None` when it leaves the image.
fn profile(
    image: &ImageView<'_, u8>,
    p: [f64; 2],
    n: [f64; 2],
    half: usize,
    out: &mut [f32; MAX_PROFILE],
) -> Option<()> {
    let t = [-n[1], n[0]];
    for (i, v) in out.iter_mut().enumerate().take(2 * half + 1) {
        let k = i as f64 - half as f64;
        let q = [p[0] + k * n[0], p[1] + k * n[1]];
        let mut s = 0.0;
        for j in [-1.0, 0.0, 1.0] {
            s += sample(image, q[0] + j * t[0], q[1] + j * t[1])?;
        }
        *v = s / 3.0;
    }
    Some(())
}

/// The strongest step within the range around `p` along `n`, sub-pixel by a parabola
/// through its neighbours: (offset along n, step). With an `expected` step (the
/// segment's in the previous frame), only steps of its sign and within
/// [`MovingEdgeConfig::contrast_ratio`] of its size count (Bouthemy's contrast test).
fn search(
    image: &ImageView<'_, u8>,
    p: [f64; 2],
    n: [f64; 2],
    c: &MovingEdgeConfig,
    expected: Option<f32>,
) -> Option<(f64, f32)> {
    let r = c.range_px as isize;
    let accepts = |v: f32| match expected.filter(|_| c.contrast_ratio > 0.0) {
        Some(e) => {
            v * e > 0.0
                && v.abs() >= e.abs() * c.contrast_ratio
                && v.abs() * c.contrast_ratio <= e.abs()
        }
        None => true,
    };
    let h = c.step_half_width_px.max(1);
    let half = c.range_px + h + 1;
    if 2 * half + 1 > MAX_PROFILE {
        return None;
    }
    let mut prof = [0.0f32; MAX_PROFILE];
    profile(image, p, n, half, &mut prof)?;
    // The step at offset k: the mean of the h values ahead minus the h behind.
    let at = |k: isize| -> Option<f32> {
        let centre = usize::try_from(half as isize + k).ok()?;
        if centre < h || centre + h > 2 * half {
            return None;
        }
        let ahead: f32 = prof[centre + 1..=centre + h].iter().sum();
        let behind: f32 = prof[centre - h..centre].iter().sum();
        Some((ahead - behind) / h as f32)
    };
    let mut best: Option<(isize, f32)> = None;
    for k in -r..=r {
        if let Some(v) = at(k).filter(|v| accepts(*v)) {
            if best.is_none_or(|(_, b)| v.abs() > b.abs()) {
                best = Some((k, v));
            }
        }
    }
    let (mut k, mut v) = best?;
    if !(v.abs() >= c.min_contrast) {
        return None;
    }
    // The local maximum nearest the prediction among those nearly as strong as the best
    // (a texture edge a few pixels inside a face is often a little stronger than the
    // face's border, which the prediction is nearer to).
    if c.nearest_share > 0.0 {
        let floor = (v.abs() * c.nearest_share).max(c.min_contrast);
        let local_max = |j: isize, x: f32| {
            x.abs() >= floor
                && at(j - 1).is_none_or(|y| y.abs() <= x.abs())
                && at(j + 1).is_none_or(|y| y.abs() <= x.abs())
        };
        for d in 0..=r {
            let hit = [-d, d].into_iter().find_map(|j| {
                at(j)
                    .filter(|x| accepts(*x) && local_max(j, *x))
                    .map(|x| (j, x))
            });
            if let Some((j, x)) = hit {
                (k, v) = (j, x);
                break;
            }
        }
    }
    let offset = match (at(k - 1), at(k + 1)) {
        (Some(a), Some(b)) => {
            let (a, m, b) = (a.abs(), v.abs(), b.abs());
            let den = a - 2.0 * m + b;
            if den < 0.0 {
                f64::from((0.5 * (a - b) / den).clamp(-0.5, 0.5))
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    Some((k as f64 + offset, v))
}

/// The camera-frame ends of a segment clipped to the near plane; `None` behind it.
pub(crate) fn clip_near(
    a: Vector3<f64>,
    b: Vector3<f64>,
    near: f64,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    match (a.z >= near, b.z >= near) {
        (true, true) => Some((a, b)),
        (false, false) => None,
        (ina, _) => {
            let s = (near - a.z) / (b.z - a.z);
            let m = a + (b - a) * s;
            Some(if ina { (a, m) } else { (m, b) })
        }
    }
}

/// Samples the sites of every segment `wire` shows the camera at `pose`, searches each
/// along its normal in `image`, and keeps those of the segment's polarity (the sign most
/// of its sites have) on its line. `expected[k]`, when there and not zero, is segment k's
/// step in the previous frame (signed along the normal from a to b's left): only steps
/// like it count. `sites` is cleared first; sampling stops when it is full. Returns the
/// sites searched (seen, inside the image, not hidden): those found are a share of it.
pub fn find_sites<const N: usize, const S: usize, const F: usize, const V: usize>(
    image: &ImageView<'_, u8>,
    camera: &Camera,
    pose: &Pose,
    wire: &Wireframe<S, F, V>,
    config: &MovingEdgeConfig,
    expected: &[f32],
    sites: &mut Vec<Site, N>,
) -> usize {
    sites.clear();
    let mut searched = 0;
    let centre = pose.camera_centre();
    let eye = [centre.x, centre.y, centre.z];
    for (k, seg) in wire.segments.iter().enumerate() {
        if !wire.visible(seg, &eye) {
            continue;
        }
        let (Some(ends), Ok(id)) = (
            clip_near(
                pose.transform(&Vector3::from(seg.a)),
                pose.transform(&Vector3::from(seg.b)),
                config.near_m,
            ),
            u16::try_from(k),
        ) else {
            continue;
        };
        let (Ok(pa), Ok(pb)) = (camera.project(&ends.0), camera.project(&ends.1)) else {
            continue;
        };
        let d = pb - pa;
        let len = d.norm();
        if !(len > 2.0 * config.margin_px + config.sample_step_px) {
            continue;
        }
        let n = [-d.y / len, d.x / len];
        let first = sites.len();
        // Only the samples inside the image are visited: a segment nearly in the camera's
        // plane projects to millions of pixels.
        let Some((t0, t1)) = image_span(pa, d, image, config.margin_px) else {
            continue;
        };
        let count = ((len - 2.0 * config.margin_px) / config.sample_step_px) as usize + 1;
        let step_of = |t: f64| (t * len - config.margin_px) / config.sample_step_px;
        // A sample on the border is kept by `inside` below, as before.
        let lo = libm::ceil(step_of(t0) - 1e-9).max(0.0) as usize;
        let hi = (libm::floor(step_of(t1) + 1e-9).max(-1.0) + 1.0) as usize;
        for i in lo..hi.min(count) {
            // Evenly spread within the margins, in the image; the model point by the
            // same fraction in camera space corrected for perspective.
            let s = (config.margin_px + i as f64 * config.sample_step_px) / len;
            let p = pa + d * s;
            if !inside(image, p.x, p.y, config.margin_px) {
                continue;
            }
            let Some(model) = model_point(&ends, s, pose) else {
                continue;
            };
            if config.hidden_lines && wire.hidden(seg, &model, &eye, config.hidden_margin_m) {
                continue;
            }
            searched += 1;
            let e = expected.get(k).copied().filter(|e| *e != 0.0);
            let Some((offset, contrast)) = search(image, [p.x, p.y], n, config, e) else {
                continue;
            };
            let site = Site {
                segment: id,
                model,
                predicted: [p.x, p.y],
                found: [p.x + offset * n[0], p.y + offset * n[1]],
                contrast,
            };
            if sites.push(site).is_err() {
                return searched;
            }
        }
        if config.polarity {
            keep_polarity(sites, first);
        }
        keep_on_line(sites, first, config.line_fit_threshold_px);
    }
    searched
}

/// The part of the image segment `pa + t d`, t in [0, 1], that is at least `margin` px
/// inside `image` (Liang–Barsky): its range of t, `None` when it misses the image.
fn image_span(
    pa: Vector2<f64>,
    d: Vector2<f64>,
    image: &ImageView<'_, u8>,
    margin: f64,
) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let bounds = [
        (pa.x, d.x, margin, image.width() as f64 - 1.0 - margin),
        (pa.y, d.y, margin, image.height() as f64 - 1.0 - margin),
    ];
    for (p, v, lo, hi) in bounds {
        if v == 0.0 {
            if p < lo || p > hi {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo - p) / v, (hi - p) / v);
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        t0 = t0.max(a);
        t1 = t1.min(b);
    }
    (t0 <= t1 && t0.is_finite() && t1.is_finite()).then_some((t0, t1))
}

/// Drops the sites from `first` on whose step has the sign fewer of them have.
fn keep_polarity<const N: usize>(sites: &mut Vec<Site, N>, first: usize) {
    let positive = sites[first..].iter().filter(|s| s.contrast > 0.0).count();
    let keep_positive = 2 * positive >= sites.len() - first;
    let mut w = first;
    for i in first..sites.len() {
        if (sites[i].contrast > 0.0) == keep_positive {
            sites[w] = sites[i];
            w += 1;
        }
    }
    sites.truncate(w);
}

/// The model point seen at the fraction `s` of the segment's image from `ends.0` to
/// `ends.1` (camera frame): perspective makes the image fraction s the 3-D fraction
/// s z₀ / ((1 − s) z₁ + s z₀).
fn model_point(ends: &(Vector3<f64>, Vector3<f64>), s: f64, pose: &Pose) -> Option<[f64; 3]> {
    let (a, b) = ends;
    let den = (1.0 - s) * b.z + s * a.z;
    if !(den > 0.0) {
        return None;
    }
    let u = s * a.z / den;
    let x_c = a + (b - a) * u;
    let x_w = pose.r_cw.inverse() * (x_c - pose.t_cw);
    Some([x_w.x, x_w.y, x_w.z])
}

/// Drops the sites from `first` on that are more than `threshold` px off the line
/// RANSAC fits to their found positions (with fewer than 4, all are kept).
fn keep_on_line<const N: usize>(sites: &mut Vec<Site, N>, first: usize, threshold: f64) {
    let n = sites.len() - first;
    if n < 4 {
        return;
    }
    let mut pts: Vec<[f64; 2], N> = Vec::new();
    for s in &sites[first..] {
        let _ = pts.push(s.found);
    }
    let mut mask: Vec<bool, N> = Vec::new();
    for _ in 0..n {
        let _ = mask.push(false);
    }
    let estimator = relais_ransac::LineEstimator::new(&pts);
    let config = relais_ransac::Config::new(threshold);
    let mut rng = relais_ransac::SplitMix64::new(0x5eed ^ first as u64);
    let Ok(Some(_)) = relais_ransac::ransac(&estimator, &config, &mut rng, &mut mask) else {
        sites.truncate(first);
        return;
    };
    let mut w = first;
    for i in 0..n {
        if mask[i] {
            sites[w] = sites[first + i];
            w += 1;
        }
    }
    sites.truncate(w);
}
