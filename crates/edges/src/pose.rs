//! The pose from point-to-line distances: each site's found pixel against the line its
//! segment projects to, minimised over SE(3) by Levenberg–Marquardt with Tukey weights
//! (iteratively reweighted; the scale from the residuals' median absolute deviation).
//!
//! Pose: X_c = R_CW X_w + t_CW (model frame → camera, m). The update is a left
//! perturbation: R ← Exp(ω) R, t ← Exp(ω) t + v. Residuals in pixels.

use crate::moving_edge::{clip_near, Site};
use crate::wireframe::Wireframe;
use heapless::Vec;
use nalgebra::{Matrix6, Rotation3, Vector2, Vector3, Vector6};
use relais_camera_model::Camera;
use relais_pose_oi::Pose;

/// Settings of the robust pose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct EdgePoseConfig {
    /// Iterations at most (default 30).
    pub max_iterations: usize,
    /// Tukey's constant in units of the residuals' scale (default 4.685).
    pub tukey_c: f64,
    /// Smallest residual scale, px (default 0.5): below it, sharp edges would make every
    /// site but the best an outlier.
    pub min_scale_px: f64,
    /// Fewest sites with a weight a pose is estimated from (default 12).
    pub min_sites: usize,
}

impl Default for EdgePoseConfig {
    fn default() -> Self {
        EdgePoseConfig {
            max_iterations: 30,
            tukey_c: 4.685,
            min_scale_px: 0.5,
            min_sites: 12,
        }
    }
}

/// The estimated pose and how well the sites support it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePose {
    /// The pose.
    pub pose: Pose,
    /// Weighted RMS of the point-to-line distances, px.
    pub rms_px: f64,
    /// Sites used (weight above zero).
    pub inliers: usize,
    /// The residuals' robust scale at the end, px.
    pub scale_px: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Why no pose came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum EdgePoseError {
    /// Fewer sites than [`EdgePoseConfig::min_sites`] (before or after weighting).
    TooFewSites,
    /// The normal equations are singular (the sites do not constrain six degrees of
    /// freedom: one segment, or parallel ones).
    Degenerate,
    /// A site's segment went behind the camera, or a number stopped being finite.
    Diverged,
    /// The pose fits too small a share of the sites searched for (the edges found are
    /// others than the model's: a pose off by more than the search range, an occlusion).
    Unsupported,
}

impl core::fmt::Display for EdgePoseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EdgePoseError::TooFewSites => write!(f, "too few edge sites for a pose"),
            EdgePoseError::Degenerate => write!(f, "the edge sites do not constrain the pose"),
            EdgePoseError::Diverged => write!(f, "the pose estimation diverged"),
            EdgePoseError::Unsupported => {
                write!(f, "too few of the edges searched for support the pose")
            }
        }
    }
}

impl core::error::Error for EdgePoseError {}

/// One site's residual (signed distance of its found pixel to its segment's projected
/// line) and its 1×6 Jacobian [∂r/∂ω, ∂r/∂v].
fn residual<const S: usize, const F: usize, const V: usize>(
    camera: &Camera,
    pose: &Pose,
    wire: &Wireframe<S, F, V>,
    site: &Site,
) -> Option<(f64, Vector6<f64>)> {
    let seg = wire.segments.get(usize::from(site.segment))?;
    let (a, b) = clip_near(
        pose.transform(&Vector3::from(seg.a)),
        pose.transform(&Vector3::from(seg.b)),
        1e-3,
    )?;
    let (pa, pb) = (camera.project(&a).ok()?, camera.project(&b).ok()?);
    let d = pb - pa;
    let len = d.norm();
    if !(len > 1e-6) {
        return None;
    }
    let n = Vector2::new(-d.y / len, d.x / len);
    let x_c = pose.transform(&Vector3::from(site.model));
    let (p, j) = camera.project_with_jacobian(&x_c).ok()?;
    let found = Vector2::from(site.found);
    // The site's model point projects onto the line; its distance along n from the
    // found pixel is the point-to-line distance.
    let r = n.dot(&(p - found));
    // ∂X_c/∂ω = −[X_c]×, ∂X_c/∂v = I.
    let g = j.transpose() * n;
    let dw = x_c.cross(&g);
    let jac = Vector6::new(dw.x, dw.y, dw.z, g.x, g.y, g.z);
    (r.is_finite() && jac.iter().all(|v| v.is_finite())).then_some((r, jac))
}

/// The median of the first `n` values (reordered).
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    v.sort_unstable_by(f64::total_cmp);
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Tukey's biweight of a residual `r` at scale `c`.
fn tukey(r: f64, c: f64) -> f64 {
    let u = r / c;
    if u.abs() >= 1.0 {
        0.0
    } else {
        let w = 1.0 - u * u;
        w * w
    }
}

/// The pose that puts every site's found pixel on its segment's projected line, from
/// `start`. `N` bounds the sites.
///
/// # Errors
/// [`EdgePoseError`].
pub fn estimate_pose<const N: usize, const S: usize, const F: usize, const V: usize>(
    camera: &Camera,
    wire: &Wireframe<S, F, V>,
    sites: &[Site],
    start: &Pose,
    config: &EdgePoseConfig,
) -> Result<EdgePose, EdgePoseError> {
    if sites.len() < config.min_sites.max(6) || sites.len() > N {
        return Err(EdgePoseError::TooFewSites);
    }
    let mut pose = *start;
    let mut lambda = 1e-3;
    let mut scale = config.min_scale_px;
    let mut iterations = 0;
    let mut abs: Vec<f64, N> = Vec::new();
    let mut weights: Vec<f64, N> = Vec::new();
    for it in 0..config.max_iterations {
        iterations = it + 1;
        // Residuals at the current pose and their robust scale.
        abs.clear();
        for s in sites {
            let (r, _) = residual(camera, &pose, wire, s).ok_or(EdgePoseError::Diverged)?;
            let _ = abs.push(r.abs());
        }
        scale = (1.4826 * median(&mut abs)).max(config.min_scale_px);
        let c = config.tukey_c * scale;
        let (mut h, mut g, mut cost, mut used) = (Matrix6::zeros(), Vector6::zeros(), 0.0, 0);
        weights.clear();
        for s in sites {
            let (r, j) = residual(camera, &pose, wire, s).ok_or(EdgePoseError::Diverged)?;
            let w = tukey(r, c);
            let _ = weights.push(w);
            if w > 0.0 {
                h += j * j.transpose() * w;
                g += j * (w * r);
                cost += w * r * r;
                used += 1;
            }
        }
        if used < config.min_sites.max(6) {
            return Err(EdgePoseError::TooFewSites);
        }
        // Levenberg–Marquardt step on the weighted problem; the weights held fixed.
        let mut accepted = false;
        for _ in 0..8 {
            let damped = h + Matrix6::from_diagonal(&h.diagonal()) * lambda;
            let Some(delta) = damped.cholesky().map(|ch| ch.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = apply(&pose, &delta);
            let new_cost: Option<f64> = sites
                .iter()
                .zip(&weights)
                .map(|(s, w)| residual(camera, &candidate, wire, s).map(|(r, _)| w * r * r))
                .sum();
            match new_cost {
                Some(nc) if nc <= cost => {
                    pose = candidate;
                    lambda = (lambda * 0.3).max(1e-9);
                    accepted = true;
                    let small = delta.norm() < 1e-9;
                    if small {
                        return finish(camera, wire, sites, pose, c, scale, iterations);
                    }
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !accepted {
            break;
        }
    }
    finish(
        camera,
        wire,
        sites,
        pose,
        config.tukey_c * scale,
        scale,
        iterations,
    )
}

/// The result at `pose`: weighted RMS and inlier count at Tukey scale `c`.
fn finish<const S: usize, const F: usize, const V: usize>(
    camera: &Camera,
    wire: &Wireframe<S, F, V>,
    sites: &[Site],
    pose: Pose,
    c: f64,
    scale: f64,
    iterations: usize,
) -> Result<EdgePose, EdgePoseError> {
    let (mut sw, mut swr, mut inliers) = (0.0, 0.0, 0);
    for s in sites {
        let (r, _) = residual(camera, &pose, wire, s).ok_or(EdgePoseError::Diverged)?;
        let w = tukey(r, c);
        if w > 0.0 {
            sw += w;
            swr += w * r * r;
            inliers += 1;
        }
    }
    if !(sw > 0.0) {
        return Err(EdgePoseError::TooFewSites);
    }
    Ok(EdgePose {
        pose,
        rms_px: libm::sqrt(swr / sw),
        inliers,
        scale_px: scale,
        iterations,
    })
}

/// The pose moved by the twist `delta` = (ω, v): R ← Exp(ω) R, t ← Exp(ω) t + v.
fn apply(pose: &Pose, delta: &Vector6<f64>) -> Pose {
    let dr = Rotation3::from_scaled_axis(Vector3::new(delta[0], delta[1], delta[2]));
    let v = Vector3::new(delta[3], delta[4], delta[5]);
    Pose::new(dr * pose.r_cw, dr * pose.t_cw + v)
}
