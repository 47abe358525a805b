//! Moving edges (Bouthemy; Comport et al.): sites sampled along each visible segment
//! projected with the predicted pose, each searched along the projected line's normal for
//! the strongest intensity step, and the sites of a segment that do not fall on one line
//! (RANSAC) dropped.
//!
//! Pixels: the camera's (distortion applied). A segment is projected end to end (its
//! image is taken as straight between the ends: the distortion's bending over one
//! segment is assumed below a pixel).

use crate::image::GreyImage;
use crate::wireframe::Wireframe;
use heapless::Vec;
use nalgebra::Vector3;
use relais_camera_model::Camera;
use relais_pose_oi::Pose;

/// Settings of the moving-edge search.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MovingEdgeConfig {
    /// Distance between sites along a projected segment, px (default 8).
    pub sample_step_px: f64,
    /// Search range on each side of the predicted position along the normal, px
    /// (default 12): the largest image motion followed in one frame.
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
}

impl Default for MovingEdgeConfig {
    fn default() -> Self {
        MovingEdgeConfig {
            sample_step_px: 8.0,
            range_px: 12,
            step_half_width_px: 2,
            min_contrast: 12.0,
            margin_px: 4.0,
            line_fit_threshold_px: 1.5,
            near_m: 0.01,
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

/// The image step across the edge at `p` along the unit normal `n`: the mean of the
/// `h` pixels ahead minus the `h` behind; `None` when it leaves the image.
fn step(image: &GreyImage<'_>, p: [f64; 2], n: [f64; 2], h: usize) -> Option<f32> {
    let mut s = 0.0;
    for j in 1..=h {
        let d = j as f64;
        let ahead = image.sample(p[0] + d * n[0], p[1] + d * n[1])?;
        let behind = image.sample(p[0] - d * n[0], p[1] - d * n[1])?;
        s += ahead - behind;
    }
    Some(s / h as f32)
}

/// The strongest step within the range around `p` along `n`, sub-pixel by a parabola
/// through its neighbours: (offset along n, step).
fn search(
    image: &GreyImage<'_>,
    p: [f64; 2],
    n: [f64; 2],
    c: &MovingEdgeConfig,
) -> Option<(f64, f32)> {
    let r = c.range_px as isize;
    let mut best: Option<(isize, f32)> = None;
    let at = |k: isize| {
        step(
            image,
            [p[0] + k as f64 * n[0], p[1] + k as f64 * n[1]],
            n,
            c.step_half_width_px,
        )
    };
    for k in -r..=r {
        if let Some(v) = at(k) {
            if best.is_none_or(|(_, b)| v.abs() > b.abs()) {
                best = Some((k, v));
            }
        }
    }
    let (k, v) = best?;
    if !(v.abs() >= c.min_contrast) {
        return None;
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
/// along its normal in `image`, and keeps those on their segment's line. `sites` is
/// cleared first; sampling stops when it is full.
pub fn find_sites<const N: usize, const S: usize, const F: usize>(
    image: &GreyImage<'_>,
    camera: &Camera,
    pose: &Pose,
    wire: &Wireframe<S, F>,
    config: &MovingEdgeConfig,
    sites: &mut Vec<Site, N>,
) {
    sites.clear();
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
        let count = ((len - 2.0 * config.margin_px) / config.sample_step_px) as usize + 1;
        for i in 0..count {
            // Evenly spread within the margins, in the image; the model point by the
            // same fraction in camera space corrected for perspective.
            let s = (config.margin_px + i as f64 * config.sample_step_px) / len;
            let p = pa + d * s;
            if !image.inside(p.x, p.y, config.margin_px) {
                continue;
            }
            let Some(model) = model_point(&ends, s, pose) else {
                continue;
            };
            let Some((offset, contrast)) = search(image, [p.x, p.y], n, config) else {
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
                return;
            }
        }
        keep_on_line(sites, first, config.line_fit_threshold_px);
    }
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
