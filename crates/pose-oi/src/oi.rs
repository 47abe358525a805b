//! Orthogonal Iteration (Lu, Hager & Mjolsness, "Fast and globally convergent pose
//! estimation from video images", IEEE PAMI 22(6), 2000; SPEC §3, thesis eq. A.27–A.29).

use crate::absolute_orientation::rotation_from_covariance;
use crate::homography_init::{planar_rotation, plane_basis};
use crate::precompute::{centroid, select, Pairs, Precomputed, Vec9};
use crate::refine::refine_pixels;
use crate::{reprojection_stats, ReprojectionStats};
use crate::{Pose, PoseError};
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_camera_model::Camera;

/// Where the iteration starts.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Init {
    /// From a known rotation (tracking: the last frame's pose; its translation is not
    /// needed, OI computes the optimal one).
    Pose(Pose),
    /// The paper's weak-perspective start: absolute orientation between the world points
    /// and the image points placed at unit depth.
    WeakPerspective,
    /// The homography between the best-fit plane of the points and the image (façades).
    Planar,
    /// Weak perspective, the planar start when the points are nearly coplanar, and for
    /// small sets (n ≤ 16, where OI's error can have several minima) the P3P solutions of
    /// three well-spread points; the solution with the lowest object-space error and all
    /// points in front wins.
    Auto,
}

/// Stopping rules of the iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct OiConfig {
    /// Stop when the object-space error decreases by less than this fraction (default 1e-10).
    pub relative_tolerance: f64,
    /// Stop when the object-space error, relative to the points' spread, is below this
    /// (noise-free data; default 1e-24).
    pub absolute_tolerance: f64,
    /// Iteration cap per start (default 200).
    pub max_iterations: usize,
    /// Thickness ratio (smallest / largest scatter eigenvalue) under which [`Init::Auto`]
    /// also tries the planar start (default 1e-2).
    pub planar_ratio: f64,
    /// Gauss–Newton steps on the pixel reprojection error (thesis eq. 2.4) after OI, in
    /// [`solve_pose`] and [`crate::solve_robust`]; 0 keeps the object-space optimum
    /// (default 3). [`solve_oi`], which has no camera, never refines.
    pub image_refinement_iterations: usize,
}

impl Default for OiConfig {
    fn default() -> Self {
        OiConfig {
            relative_tolerance: 1e-10,
            absolute_tolerance: 1e-24,
            max_iterations: 200,
            planar_ratio: 1e-2,
            image_refinement_iterations: 3,
        }
    }
}

impl OiConfig {
    /// Sets the relative tolerance.
    #[must_use]
    pub fn with_relative_tolerance(mut self, tolerance: f64) -> Self {
        self.relative_tolerance = tolerance;
        self
    }

    /// Sets the iteration cap.
    #[must_use]
    pub fn with_max_iterations(mut self, iterations: usize) -> Self {
        self.max_iterations = iterations;
        self
    }

    /// Sets the number of pixel-space Gauss–Newton steps after OI (0: none).
    #[must_use]
    pub fn with_image_refinement(mut self, iterations: usize) -> Self {
        self.image_refinement_iterations = iterations;
        self
    }

    fn validate(&self) -> Result<(), PoseError> {
        let ok = self.relative_tolerance.is_finite()
            && self.relative_tolerance >= 0.0
            && self.absolute_tolerance.is_finite()
            && self.absolute_tolerance >= 0.0
            && self.max_iterations > 0
            && self.planar_ratio.is_finite();
        ok.then_some(()).ok_or(PoseError::InvalidConfig)
    }
}

/// Result of [`solve_oi`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OiSolution {
    /// The pose, X_c = R_CW X_w + t_CW, all points in front of the camera.
    pub pose: Pose,
    /// Iterations run (OI and Gauss–Newton steps, summed over starts for [`Init::Auto`]; at
    /// most [`MAX_STARTS`] × [`OiConfig::max_iterations`]).
    pub iterations: usize,
    /// Final object-space error Σ ‖(I − V̂_i)(R p_i + t)‖², world units squared.
    pub object_space_error: f64,
    /// Whether a tolerance was reached before the iteration cap.
    pub converged: bool,
    /// Pixel-space Gauss–Newton steps applied after OI (0 from [`solve_oi`]).
    pub refinement_steps: usize,
}

fn vec9(r: &Matrix3<f64>) -> Vec9 {
    Vec9::from_column_slice(r.as_slice())
}

/// Validates a correspondence set shared by the solvers.
pub(crate) fn validate(
    points_w: &[Vector3<f64>],
    image: &[Vector2<f64>],
    needed: usize,
) -> Result<(), PoseError> {
    if points_w.len() != image.len() {
        return Err(PoseError::LengthMismatch);
    }
    if points_w.len() < needed {
        return Err(PoseError::TooFewPoints {
            needed,
            got: points_w.len(),
        });
    }
    let finite = points_w.iter().all(|p| p.iter().all(|v| v.is_finite()))
        && image.iter().all(|p| p.iter().all(|v| v.is_finite()));
    if !finite {
        return Err(PoseError::NonFinite);
    }
    Ok(())
}

/// Whether the points span at least a plane (second scatter eigenvalue not negligible).
fn check_not_collinear(pairs: impl Pairs, c: &Vector3<f64>) -> Result<(), PoseError> {
    let scatter = pairs.fold(Matrix3::zeros(), |a, (p, _)| {
        let d = p - c;
        a + d * d.transpose()
    });
    let e = scatter.symmetric_eigenvalues();
    let (largest, smallest) = (e.max(), e.min());
    let middle = e.sum() - largest - smallest;
    if largest > 0.0 && middle > 1e-12 * largest && largest.is_finite() {
        Ok(())
    } else {
        Err(PoseError::Collinear)
    }
}

struct Run {
    r: Rotation3<f64>,
    iterations: usize,
    converged: bool,
}

/// OI hands over to Gauss–Newton once a step decreases the error by less than this
/// fraction: OI converges globally but linearly (slowly on narrow fields of view), GN on
/// the same object-space error quadratically near the minimum. If GN cannot make progress
/// OI resumes, with a ten times stricter hand-over.
const OI_SWITCH: f64 = 0.3;
/// Gauss–Newton steps allowed per hand-over.
const MAX_GAUSS_NEWTON: usize = 8;
/// A Gauss–Newton step smaller than this (radians) ends the solve.
const GN_STEP_TOLERANCE: f64 = 1e-13;

/// One Orthogonal Iteration step: absolute orientation of the points onto their
/// projections on the lines of sight.
fn oi_step(pre: &Precomputed, rv: &Vec9) -> Option<Rotation3<f64>> {
    let s = pre.g * rv;
    rotation_from_covariance(&Matrix3::from_column_slice(s.as_slice()))
}

/// The Gauss–Newton step ω on E(exp([ω]×) R) = vec(·)ᵀ Q vec(·), linearised in ω.
fn gauss_newton_direction(
    pre: &Precomputed,
    r: &Rotation3<f64>,
    rv: &Vec9,
) -> Option<Vector3<f64>> {
    // ∂ vec([ω]× R) / ∂ω: block j (rows 3j..3j+3) is −[R_j]×, R_j the j-th column.
    let mut j = nalgebra::SMatrix::<f64, 9, 3>::zeros();
    for c in 0..3 {
        let col = r.matrix().column(c);
        j.fixed_view_mut::<3, 3>(3 * c, 0)
            .copy_from(&(-col.cross_matrix()));
    }
    let qj = pre.q * j;
    let h = j.transpose() * qj;
    let g = qj.transpose() * rv;
    let omega = -(h.cholesky()?.solve(&g));
    omega.iter().all(|v| v.is_finite()).then_some(omega)
}

enum Polish {
    /// The step became negligible: converged.
    Converged,
    /// No step decreased the error: back to OI.
    Stalled,
    /// The iteration cap was reached.
    Budget,
}

/// Gauss–Newton with step halving. E = rᵀ Q r is evaluated with an absolute error of
/// about ε‖Q‖, so near the minimum steps are judged by their size (the gradient is
/// accurate where E is not), and a step is kept unless it clearly increases E.
fn polish(
    pre: &Precomputed,
    state: &mut (Rotation3<f64>, Vec9, f64),
    iterations: &mut usize,
    max_iterations: usize,
) -> Polish {
    let noise = 1e-13 * pre.q.norm();
    for step in 0..MAX_GAUSS_NEWTON {
        if *iterations >= max_iterations {
            return Polish::Budget;
        }
        let (r, rv, error) = *state;
        let Some(omega) = gauss_newton_direction(pre, &r, &rv) else {
            return Polish::Stalled;
        };
        let mut accepted = false;
        let mut scale = 1.0;
        for _ in 0..3 {
            let next = Rotation3::new(omega * scale) * r;
            let next_v = vec9(next.matrix());
            let next_error = pre.error(&next_v);
            if next_error <= error + noise {
                *state = (next, next_v, next_error);
                accepted = true;
                break;
            }
            scale *= 0.5;
        }
        *iterations += 1;
        if !accepted {
            return if step == 0 {
                Polish::Stalled
            } else {
                Polish::Converged
            };
        }
        if omega.norm() * scale < GN_STEP_TOLERANCE {
            return Polish::Converged;
        }
    }
    Polish::Converged
}

fn iterate(pre: &Precomputed, start: Rotation3<f64>, config: &OiConfig) -> Run {
    let rv = vec9(start.matrix());
    let mut state = (start, rv, pre.error(&rv));
    let floor = config.absolute_tolerance * pre.spread;
    let mut iterations = 0;
    let mut switch = OI_SWITCH;
    let mut converged = false;
    // E is computed with an absolute error of about ε‖Q‖, so a tiny E does not end the
    // solve by itself: the Gauss–Newton polish (judged by step size) always runs last.
    while iterations < config.max_iterations {
        let Some(next) = oi_step(pre, &state.1) else {
            break;
        };
        iterations += 1;
        let next_v = vec9(next.matrix());
        let next_error = pre.error(&next_v);
        let decrease = state.2 - next_error;
        let previous = state.2;
        state = (next, next_v, next_error);
        let small =
            decrease <= switch * previous || decrease <= config.relative_tolerance * previous;
        if small || state.2 <= floor {
            match polish(pre, &mut state, &mut iterations, config.max_iterations) {
                Polish::Converged => {
                    converged = true;
                    break;
                }
                Polish::Stalled => switch *= 0.1,
                Polish::Budget => break,
            }
        }
    }
    Run {
        r: state.0,
        iterations,
        converged: converged || state.2 <= floor,
    }
}

/// Most starts [`Init::Auto`] tries (weak perspective, planar, four P3P solutions):
/// [`OiSolution::iterations`] ≤ `MAX_STARTS × OiConfig::max_iterations`.
pub const MAX_STARTS: usize = 6;

/// Point sets up to this size also start from P3P solutions under [`Init::Auto`].
const AUTO_P3P_MAX_POINTS: usize = 16;

/// P3P solutions of three well-spread correspondences: the first, the one farthest from
/// it, and the one making the largest triangle with both.
fn p3p_starts(pairs: impl Pairs) -> crate::P3pSolutions {
    let Some((p0, x0)) = pairs.clone().next() else {
        return crate::P3pSolutions::new();
    };
    let far = pairs.clone().max_by(|a, b| {
        (a.0 - p0)
            .norm_squared()
            .total_cmp(&(b.0 - p0).norm_squared())
    });
    let Some((p1, x1)) = far else {
        return crate::P3pSolutions::new();
    };
    let wide = pairs.max_by(|a, b| {
        let area = |p: &Vector3<f64>| (p1 - p0).cross(&(p - p0)).norm_squared();
        area(&a.0).total_cmp(&area(&b.0))
    });
    let Some((p2, x2)) = wide else {
        return crate::P3pSolutions::new();
    };
    let ray = |x: Vector2<f64>| Vector3::new(x.x, x.y, 1.0);
    crate::p3p(&[p0, p1, p2], &[ray(x0), ray(x1), ray(x2)]).unwrap_or_default()
}

fn pose_of(pre: &Precomputed, r: &Rotation3<f64>) -> Pose {
    let t_centred = pre.t * vec9(r.matrix());
    Pose::new(*r, t_centred - r * pre.centroid)
}

/// Σ ‖(I − V̂_i)(R p_i + t)‖², summed point by point (no cancellation).
fn object_space_error(pairs: impl Pairs, pose: &Pose) -> f64 {
    pairs
        .map(|(p, x)| {
            let c = pose.transform(&p);
            let v = Vector3::new(x.x, x.y, 1.0);
            (c - v * (v.dot(&c) / v.norm_squared())).norm_squared()
        })
        .sum()
}

fn in_front(pose: &Pose, mut pairs: impl Pairs) -> bool {
    pairs.all(|(p, _)| pose.transform(&p).z > 0.0)
}

/// Camera pose from n ≥ 4 world points and their **normalised, undistorted** image points
/// (x, y) — the rays (x, y, 1) — by Orthogonal Iteration. Planar and non-planar point sets.
/// Each iteration costs O(1) after an O(n) precomputation (see the crate docs).
///
/// ```
/// use nalgebra::{Rotation3, Vector2, Vector3};
/// use relais_pose_oi::{solve_oi, Init, OiConfig, Pose};
/// let truth = Pose::new(Rotation3::from_euler_angles(0.1, -0.3, 0.05), Vector3::new(0.5, -0.2, 30.0));
/// let world: Vec<Vector3<f64>> = (0..8)
///     .map(|i| Vector3::new((i % 4) as f64 * 3.0, (i / 4) as f64 * 4.0, (i % 3) as f64))
///     .collect();
/// let image: Vec<Vector2<f64>> = world
///     .iter()
///     .map(|p| { let c = truth.transform(p); Vector2::new(c.x / c.z, c.y / c.z) })
///     .collect();
/// let sol = solve_oi(&world, &image, Init::Auto, &OiConfig::default())?;
/// assert!((sol.pose.t_cw - truth.t_cw).norm() < 1e-8);
/// # Ok::<(), relais_pose_oi::PoseError>(())
/// ```
///
/// # Errors
/// [`PoseError`]: fewer than 4 points (use [`crate::p3p`] for 3), mismatched lengths, NaN,
/// collinear points, an invalid configuration, or [`PoseError::BehindCamera`] when no start
/// converges to a pose with every point in front of the camera.
pub fn solve_oi(
    points_w: &[Vector3<f64>],
    image: &[Vector2<f64>],
    init: Init,
    config: &OiConfig,
) -> Result<OiSolution, PoseError> {
    config.validate()?;
    validate(points_w, image, 4)?;
    solve_selected(select(points_w, image, None), init, config)
}

/// [`solve_oi`] on the correspondences of a mask (the inliers of a robust fit), after
/// validation by the caller.
pub(crate) fn solve_selected(
    pairs: impl Pairs,
    init: Init,
    config: &OiConfig,
) -> Result<OiSolution, PoseError> {
    let count = pairs.clone().count();
    if count < 4 {
        return Err(PoseError::TooFewPoints {
            needed: 4,
            got: count,
        });
    }
    let c = centroid(pairs.clone());
    check_not_collinear(pairs.clone(), &c)?;
    let pre = Precomputed::new(pairs.clone()).ok_or(PoseError::Collinear)?;

    let weak = || {
        let v_sum = pairs.clone().fold(Vector2::zeros(), |a, (_, x)| a + x);
        let v_mean = v_sum / count as f64;
        let s = pairs.clone().fold(Matrix3::zeros(), |a, (p, x)| {
            let v = Vector3::new(x.x - v_mean.x, x.y - v_mean.y, 0.0);
            a + v * (p - c).transpose()
        });
        // Degenerate image spread: start from the identity.
        rotation_from_covariance(&s).unwrap_or_else(Rotation3::identity)
    };
    let planar = |basis: &Matrix3<f64>| planar_rotation(pairs.clone(), &c, basis);

    let mut starts: [Option<Rotation3<f64>>; MAX_STARTS] = [None; MAX_STARTS];
    match init {
        Init::Pose(p) => {
            if !p.is_finite() {
                return Err(PoseError::NonFinite);
            }
            starts[0] = Some(p.r_cw);
        }
        Init::WeakPerspective => starts[0] = Some(weak()),
        Init::Planar => {
            let (basis, _) = plane_basis(pairs.clone(), &c);
            starts[0] = Some(planar(&basis).unwrap_or_else(weak));
        }
        Init::Auto => {
            starts[0] = Some(weak());
            let (basis, ratio) = plane_basis(pairs.clone(), &c);
            if ratio < config.planar_ratio {
                starts[1] = planar(&basis);
            }
            if count <= AUTO_P3P_MAX_POINTS {
                for (slot, pose) in starts[2..].iter_mut().zip(p3p_starts(pairs.clone())) {
                    *slot = Some(pose.r_cw);
                }
            }
        }
    }

    let mut best: Option<OiSolution> = None;
    let mut iterations = 0;
    for start in starts.into_iter().flatten() {
        let run = iterate(&pre, start, config);
        iterations += run.iterations;
        let pose = pose_of(&pre, &run.r);
        if !pose.is_finite() || !in_front(&pose, pairs.clone()) {
            continue;
        }
        // rᵀ Q r loses its digits near zero; starts are compared on the error summed
        // point by point.
        let error = object_space_error(pairs.clone(), &pose);
        if best.is_none_or(|b| error < b.object_space_error) {
            best = Some(OiSolution {
                pose,
                iterations: 0,
                object_space_error: error,
                converged: run.converged,
                refinement_steps: 0,
            });
        }
    }
    let mut best = best.ok_or(PoseError::BehindCamera)?;
    best.iterations = iterations;
    Ok(best)
}

/// Camera pose from pixels: undistorts `pixels` through `camera` into `scratch`
/// (caller-owned, at least as long as the data), runs [`solve_oi`], then refines the pose
/// by Gauss–Newton on the pixel reprojection error with the distortion model
/// ([`OiConfig::image_refinement_iterations`] steps). Returns the solution and its
/// reprojection statistics. No allocation.
///
/// # Errors
/// As [`solve_oi`]; [`PoseError::LengthMismatch`] for a short scratch buffer;
/// [`PoseError::NonFinite`] for a pixel outside the distortion model's domain.
pub fn solve_pose(
    camera: &Camera,
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    init: Init,
    config: &OiConfig,
    scratch: &mut [Vector2<f64>],
) -> Result<(OiSolution, ReprojectionStats), PoseError> {
    config.validate()?;
    validate(points_w, pixels, 4)?;
    let n = points_w.len();
    let image = scratch.get_mut(..n).ok_or(PoseError::LengthMismatch)?;
    for (x, px) in image.iter_mut().zip(pixels) {
        *x = camera.undistort(px).map_err(|_| PoseError::NonFinite)?;
    }
    let mut solution = solve_selected(select(points_w, image, None), init, config)?;
    let (pose, steps, stats) = refine_pixels(
        camera,
        select(points_w, pixels, None),
        solution.pose,
        config.image_refinement_iterations,
    );
    solution.pose = pose;
    solution.refinement_steps = steps;
    let stats = match stats {
        Some(s) => s,
        None => reprojection_stats(camera, &solution.pose, points_w, pixels, None)?,
    };
    Ok((solution, stats))
}

/// [`solve_pose`]'s refinement for the robust solver: pixels of the inliers of `mask`.
pub(crate) fn refine_masked(
    camera: &Camera,
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    mask: &[bool],
    pose: Pose,
    iterations: usize,
) -> Pose {
    refine_pixels(
        camera,
        select(points_w, pixels, Some(mask)),
        pose,
        iterations,
    )
    .0
}
