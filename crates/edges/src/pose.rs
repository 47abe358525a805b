//! The pose from point-to-line distances: each site's found pixel against the line its
//! segment projects to, minimised over SE(3) by Levenberg–Marquardt with Tukey weights
//! (iteratively reweighted; the scale from the residuals' median absolute deviation).
//!
//! Hybrid ([`estimate_pose_hybrid`]): tracked points (a model point and its pixel) join
//! the sites in the same estimation, each coordinate one more residual. Each kind has its
//! own robust scale σ (edges' and points' errors differ by a factor of several), and each
//! residual counts as r / σ: the kinds weighed by their own noise.
//!
//! Pose: X_c = R_CW X_w + t_CW (model frame → camera, m). The update is a left
//! perturbation: R ← Exp(ω) R, t ← Exp(ω) t + v. Residuals in pixels.

use crate::moving_edge::{clip_near, Site};
use crate::wireframe::Wireframe;
use heapless::Vec;
use nalgebra::{Matrix6, Rotation3, Vector2, Vector3, Vector6};
use relais_camera_model::Camera;
use relais_pose_oi::{Pose, PoseCovariance};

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
    /// Fewest sites with a weight a pose is estimated from (default 12; in the hybrid,
    /// sites and point coordinates together).
    pub min_sites: usize,
    /// Smallest residual scale of tracked points in the hybrid, px (default 0.1: a
    /// tracked corner's accuracy).
    pub min_point_scale_px: f64,
}

impl Default for EdgePoseConfig {
    fn default() -> Self {
        EdgePoseConfig {
            max_iterations: 30,
            tukey_c: 4.685,
            min_scale_px: 0.5,
            min_sites: 12,
            min_point_scale_px: 0.1,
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
    /// The robust Gauss–Newton information of the twist (ω, v) at the pose: Σ w JᵀJ over
    /// every residual, w Tukey's weight over the kind's scale² (px⁻²), a segment's sites
    /// together counting as two residuals (they share the edge's offset and slant). Its
    /// inverse is the twist's covariance.
    pub information: Matrix6<f64>,
}

impl EdgePose {
    /// The pose's covariance from [`EdgePose::information`]; `None` when it is singular.
    /// The twist perturbs R ← Exp(ω) R (ω in the camera frame), t ← t + v, so the camera
    /// centre C = −Rᵀ t moves by −Rᵀ v.
    pub fn covariance(&self) -> Option<PoseCovariance> {
        let c = self.information.try_inverse()?;
        let rt = self.pose.r_cw.matrix().transpose();
        let vv = c.fixed_view::<3, 3>(3, 3).into_owned();
        let wv = c.fixed_view::<3, 3>(0, 3).into_owned();
        let cov = PoseCovariance {
            centre_w: rt * vv * rt.transpose(),
            rotation_c: c.fixed_view::<3, 3>(0, 0).into_owned(),
            rotation_centre: -(wv * rt.transpose()),
        };
        cov.centre_w.iter().all(|v| v.is_finite()).then_some(cov)
    }
}

/// A tracked point for the hybrid estimation: a model point (model frame, m) and the
/// pixel it was tracked to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMatch {
    /// The model point, m.
    pub model: [f64; 3],
    /// Its pixel in the image, px.
    pub found: [f64; 2],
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
    finite_row(r, &x_c, &j, &n)
}

/// The residual `r` along the image direction `n` of a point at `x_c` (camera frame, m)
/// whose projection has Jacobian `j`, with its 1×6 Jacobian over the twist (ω, v):
/// ∂X_c/∂ω = −[X_c]×, ∂X_c/∂v = I. `None` when a number is not finite.
fn finite_row(
    r: f64,
    x_c: &Vector3<f64>,
    j: &nalgebra::Matrix2x3<f64>,
    n: &Vector2<f64>,
) -> Option<(f64, Vector6<f64>)> {
    let g = j.transpose() * n;
    let dw = x_c.cross(&g);
    let jac = Vector6::new(dw.x, dw.y, dw.z, g.x, g.y, g.z);
    (r.is_finite() && jac.iter().all(|v| v.is_finite())).then_some((r, jac))
}

/// One coordinate (`axis` 0: u, 1: v) of a tracked point's reprojection residual and its
/// 1×6 Jacobian.
fn point_residual(
    camera: &Camera,
    pose: &Pose,
    point: &PointMatch,
    axis: usize,
) -> Option<(f64, Vector6<f64>)> {
    let x_c = pose.transform(&Vector3::from(point.model));
    if !(x_c.z > 1e-3) {
        return None;
    }
    let (p, j) = camera.project_with_jacobian(&x_c).ok()?;
    let n = if axis == 0 {
        Vector2::new(1.0, 0.0)
    } else {
        Vector2::new(0.0, 1.0)
    };
    let r = n.dot(&(p - Vector2::from(point.found)));
    finite_row(r, &x_c, &j, &n)
}

/// The residuals of one estimation: the sites', then two per point.
struct Rows<'a, const S: usize, const F: usize, const V: usize> {
    camera: &'a Camera,
    wire: &'a Wireframe<S, F, V>,
    sites: &'a [Site],
    points: &'a [PointMatch],
}

impl<const S: usize, const F: usize, const V: usize> Rows<'_, S, F, V> {
    fn len(&self) -> usize {
        self.sites.len() + 2 * self.points.len()
    }

    /// Whether row `k` is a point's.
    fn is_point(&self, k: usize) -> bool {
        k >= self.sites.len()
    }

    fn at(&self, pose: &Pose, k: usize) -> Option<(f64, Vector6<f64>)> {
        match self.sites.get(k) {
            Some(s) => residual(self.camera, pose, self.wire, s),
            None => {
                let i = k - self.sites.len();
                point_residual(self.camera, pose, self.points.get(i / 2)?, i % 2)
            }
        }
    }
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

/// Tukey's biweight of a residual `r` (in units of its scale) at constant `c`.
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
    estimate_pose_hybrid::<N, S, F, V>(camera, wire, sites, &[], start, config)
}

/// [`estimate_pose`] with tracked points too: the sites' point-to-line distances and the
/// points' reprojection errors in one estimation, each kind in units of its own robust
/// scale. `N` bounds the sites plus twice the points. The returned `rms_px`, `scale_px`
/// and `inliers` are the sites' (the points' when there are no sites).
///
/// # Errors
/// [`EdgePoseError`].
pub fn estimate_pose_hybrid<const N: usize, const S: usize, const F: usize, const V: usize>(
    camera: &Camera,
    wire: &Wireframe<S, F, V>,
    sites: &[Site],
    points: &[PointMatch],
    start: &Pose,
    config: &EdgePoseConfig,
) -> Result<EdgePose, EdgePoseError> {
    let rows = Rows {
        camera,
        wire,
        sites,
        points,
    };
    let min = config.min_sites.max(6);
    if rows.len() < min || rows.len() > N {
        return Err(EdgePoseError::TooFewSites);
    }
    let mut pose = *start;
    let mut lambda = 1e-3;
    let mut scales = (config.min_scale_px, config.min_point_scale_px);
    let mut iterations = 0;
    let mut weights: Vec<f64, N> = Vec::new();
    // With points the scales are those at the start (the edges' pose, in the tracker):
    // re-estimated as the points pull the pose their way, their residuals would shrink
    // and their weight grow with it.
    let hold_scales = !points.is_empty();
    if hold_scales {
        scales = robust_scales::<N, S, F, V>(&rows, &pose, config)?;
    }
    for it in 0..config.max_iterations {
        iterations = it + 1;
        if !hold_scales {
            scales = robust_scales::<N, S, F, V>(&rows, &pose, config)?;
        }
        let (mut h, mut g, mut cost, mut used) = (Matrix6::zeros(), Vector6::zeros(), 0.0, 0);
        weights.clear();
        for k in 0..rows.len() {
            let (r, j) = rows.at(&pose, k).ok_or(EdgePoseError::Diverged)?;
            let sigma = if rows.is_point(k) { scales.1 } else { scales.0 };
            // Tukey's weight on r / σ, and the residual counted in units of σ.
            let w = tukey(r / sigma, config.tukey_c) / (sigma * sigma);
            let _ = weights.push(w);
            if w > 0.0 {
                h += j * j.transpose() * w;
                g += j * (w * r);
                cost += w * r * r;
                used += 1;
            }
        }
        if used < min {
            return Err(EdgePoseError::TooFewSites);
        }
        match lm_step(&rows, &pose, &h, &g, cost, &weights, &mut lambda) {
            Some((candidate, small)) => {
                pose = candidate;
                if small {
                    break;
                }
            }
            None => break,
        }
    }
    finish(&rows, pose, config.tukey_c, scales, iterations)
}

/// The residuals' robust scales at `pose` (1.4826 × their median absolute value, at least
/// the configured smallest): the sites' and the points'.
fn robust_scales<const N: usize, const S: usize, const F: usize, const V: usize>(
    rows: &Rows<'_, S, F, V>,
    pose: &Pose,
    config: &EdgePoseConfig,
) -> Result<(f64, f64), EdgePoseError> {
    let mut abs: Vec<f64, N> = Vec::new();
    let mut scale = |range: core::ops::Range<usize>, floor: f64| {
        abs.clear();
        for k in range {
            let (r, _) = rows.at(pose, k).ok_or(EdgePoseError::Diverged)?;
            let _ = abs.push(r.abs());
        }
        Ok((1.4826 * median(&mut abs)).max(floor))
    };
    let ns = rows.sites.len();
    Ok((
        scale(0..ns, config.min_scale_px)?,
        scale(ns..rows.len(), config.min_point_scale_px)?,
    ))
}

/// One Levenberg–Marquardt step on the weighted problem (the weights held fixed): the
/// pose it accepts and whether the step was negligible; `None` when no damping lowers
/// the cost.
fn lm_step<const S: usize, const F: usize, const V: usize>(
    rows: &Rows<'_, S, F, V>,
    pose: &Pose,
    h: &Matrix6<f64>,
    g: &Vector6<f64>,
    cost: f64,
    weights: &[f64],
    lambda: &mut f64,
) -> Option<(Pose, bool)> {
    for _ in 0..8 {
        let damped = h + Matrix6::from_diagonal(&h.diagonal()) * *lambda;
        let Some(delta) = damped.cholesky().map(|ch| ch.solve(&(-g))) else {
            *lambda *= 10.0;
            continue;
        };
        let candidate = apply(pose, &delta);
        let new_cost: Option<f64> = (0..rows.len())
            .zip(weights)
            .map(|(k, w)| rows.at(&candidate, k).map(|(r, _)| w * r * r))
            .sum();
        match new_cost {
            Some(nc) if nc <= cost => {
                *lambda = (*lambda * 0.3).max(1e-9);
                return Some((candidate, delta.norm() < 1e-9));
            }
            _ => *lambda *= 10.0,
        }
    }
    None
}

/// Independent residuals a segment's sites are worth in [`EdgePose::information`].
const SEGMENT_DOF: f64 = 2.0;

/// The result at `pose`: the sites' weighted RMS and inlier count at Tukey constant `c`
/// (the points' when there are no sites), and the information of every residual.
fn finish<const S: usize, const F: usize, const V: usize>(
    rows: &Rows<'_, S, F, V>,
    pose: Pose,
    c: f64,
    scales: (f64, f64),
    iterations: usize,
) -> Result<EdgePose, EdgePoseError> {
    let edges = !rows.sites.is_empty();
    // Sites per segment: a segment's sites share most of their error (the edge's offset
    // and slant), so a segment informs the pose as about SEGMENT_DOF independent
    // residuals however many sites it has.
    let mut per_segment: Vec<u16, S> = Vec::new();
    for _ in 0..rows.wire.segments.len() {
        let _ = per_segment.push(0);
    }
    for s in rows.sites {
        if let Some(n) = per_segment.get_mut(usize::from(s.segment)) {
            *n = n.saturating_add(1);
        }
    }
    let (mut sw, mut swr, mut inliers) = (0.0, 0.0, 0);
    let mut information = Matrix6::zeros();
    for k in 0..rows.len() {
        let (r, j) = rows.at(&pose, k).ok_or(EdgePoseError::Diverged)?;
        let point = rows.is_point(k);
        let sigma = if point { scales.1 } else { scales.0 };
        let w = tukey(r / sigma, c);
        if w > 0.0 {
            let share = match rows.sites.get(k) {
                Some(s) => {
                    let n = per_segment
                        .get(usize::from(s.segment))
                        .copied()
                        .unwrap_or(1);
                    (SEGMENT_DOF / f64::from(n.max(1))).min(1.0)
                }
                None => 1.0,
            };
            information += j * j.transpose() * (share * w / (sigma * sigma));
            if point != edges {
                sw += w;
                swr += w * r * r;
                inliers += 1;
            }
        }
    }
    if !(sw > 0.0) {
        return Err(EdgePoseError::TooFewSites);
    }
    Ok(EdgePose {
        pose,
        rms_px: libm::sqrt(swr / sw),
        inliers: if edges { inliers } else { inliers / 2 },
        scale_px: if edges { scales.0 } else { scales.1 },
        iterations,
        information,
    })
}

/// The pose moved by the twist `delta` = (ω, v): R ← Exp(ω) R, t ← Exp(ω) t + v.
fn apply(pose: &Pose, delta: &Vector6<f64>) -> Pose {
    let dr = Rotation3::from_scaled_axis(Vector3::new(delta[0], delta[1], delta[2]));
    let v = Vector3::new(delta[3], delta[4], delta[5]);
    Pose::new(dr * pose.r_cw, dr * pose.t_cw + v)
}
