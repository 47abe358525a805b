//! Plane-to-plane homographies (Hartley & Zisserman 2004, Alg. 4.2 and §4.2.2): the
//! normalised DLT from ≥ 4 matches, robust estimation through `relais-ransac` with a
//! 4-point minimal solver and the symmetric transfer error, and Gauss–Newton refinement
//! on the inliers.

use core::fmt;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use rand_core::RngCore;
use relais_ransac::{ransac, Config, Estimator};

/// A homography H mapping pixels of image A to image B: x_B ~ H x_A, normalised so
/// ‖H‖_F = 1 and H₃₃ ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

impl Homography {
    /// Maps a point of A to B, `None` at infinity.
    pub fn apply(&self, p: &Vector2<f64>) -> Option<Vector2<f64>> {
        let h = self.0 * Vector3::new(p.x, p.y, 1.0);
        if h.z.abs() <= 1e-15 * h.xy().norm().max(1.0) {
            return None;
        }
        let q = Vector2::new(h.x / h.z, h.y / h.z);
        q.iter().all(|v| v.is_finite()).then_some(q)
    }

    /// The inverse mapping (B to A), `None` when H is singular.
    pub fn inverse(&self) -> Option<Homography> {
        normalise(self.0.try_inverse()?)
    }
}

/// Why a homography could not be estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum HomographyError {
    /// Fewer than 4 matches.
    TooFewMatches {
        /// Matches given.
        got: usize,
    },
    /// The point slices (or the mask) differ in length.
    LengthMismatch,
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// The points are (nearly) collinear, or H is (nearly) singular.
    Degenerate,
    /// An invalid threshold or RANSAC setting.
    InvalidConfig,
}

impl fmt::Display for HomographyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HomographyError::TooFewMatches { got } => write!(f, "{got} matches given, 4 needed"),
            HomographyError::LengthMismatch => write!(f, "point lists differ in length"),
            HomographyError::NonFinite => write!(f, "coordinate is NaN or infinite"),
            HomographyError::Degenerate => write!(
                f,
                "degenerate configuration (collinear points or singular H)"
            ),
            HomographyError::InvalidConfig => write!(f, "invalid configuration"),
        }
    }
}

impl core::error::Error for HomographyError {}

fn normalise(h: Matrix3<f64>) -> Option<Homography> {
    let n = h.norm();
    if !(n > 0.0) || !n.is_finite() {
        return None;
    }
    let h = if h[(2, 2)] < 0.0 { -h / n } else { h / n };
    // Near-singular: the smallest singular value is negligible.
    let sv = h.singular_values();
    (sv.min() > 1e-10 * sv.max()).then_some(Homography(h))
}

fn similarity(points: impl Iterator<Item = Vector2<f64>> + Clone) -> Matrix3<f64> {
    let n = points.clone().count() as f64;
    let c = points.clone().fold(Vector2::zeros(), |a, p| a + p) / n;
    let d = points.map(|p| (p - c).norm()).sum::<f64>() / n;
    let s = if d > 0.0 {
        core::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// The normalised DLT on the correspondences selected by `pick` (indices into a and b).
fn dlt(
    a: &[Vector2<f64>],
    b: &[Vector2<f64>],
    pick: impl Iterator<Item = usize> + Clone,
) -> Option<Homography> {
    let ta = similarity(pick.clone().map(|i| a[i]));
    let tb = similarity(pick.clone().map(|i| b[i]));
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for i in pick {
        let p = ta * Vector3::new(a[i].x, a[i].y, 1.0);
        let q = tb * Vector3::new(b[i].x, b[i].y, 1.0);
        let rows = [
            [
                0.0,
                0.0,
                0.0,
                -q.z * p.x,
                -q.z * p.y,
                -q.z * p.z,
                q.y * p.x,
                q.y * p.y,
                q.y * p.z,
            ],
            [
                q.z * p.x,
                q.z * p.y,
                q.z * p.z,
                0.0,
                0.0,
                0.0,
                -q.x * p.x,
                -q.x * p.y,
                -q.x * p.z,
            ],
        ];
        for row in rows {
            let r = SVector::<f64, 9>::from_row_slice(&row);
            ata += r * r.transpose();
        }
    }
    let eigen = ata.symmetric_eigen();
    let mut order: [usize; 9] = core::array::from_fn(|i| i);
    order.sort_unstable_by(|&x, &y| eigen.eigenvalues[x].total_cmp(&eigen.eigenvalues[y]));
    // A second (near-)null direction: the points do not determine H (collinear sets).
    if !(eigen.eigenvalues[order[1]] > 1e-12 * eigen.eigenvalues[order[8]]) {
        return None;
    }
    let h = eigen.eigenvectors.column(order[0]);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    normalise(tb.try_inverse()? * hn * ta)
}

fn validate(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> Result<(), HomographyError> {
    if a.len() != b.len() {
        return Err(HomographyError::LengthMismatch);
    }
    if a.len() < 4 {
        return Err(HomographyError::TooFewMatches { got: a.len() });
    }
    if !a.iter().chain(b).all(|p| p.iter().all(|v| v.is_finite())) {
        return Err(HomographyError::NonFinite);
    }
    Ok(())
}

/// Whether three points are (nearly) collinear (relative to their spread).
fn collinear(p: &Vector2<f64>, q: &Vector2<f64>, r: &Vector2<f64>) -> bool {
    let (u, v) = (q - p, r - p);
    let cross = u.x * v.y - u.y * v.x;
    !(cross.abs() > 1e-9 * u.norm_squared().max(v.norm_squared()))
}

/// The homography through ≥ 4 matches `a[i] → b[i]` (pixels), by the normalised DLT:
/// exact for noise-free data, least squares on the algebraic error otherwise.
///
/// # Errors
/// [`HomographyError`]: too few matches, mismatched lengths, NaN, collinear or
/// otherwise degenerate points.
pub fn homography_dlt(
    a: &[Vector2<f64>],
    b: &[Vector2<f64>],
) -> Result<Homography, HomographyError> {
    validate(a, b)?;
    dlt(a, b, 0..a.len()).ok_or(HomographyError::Degenerate)
}

/// Symmetric transfer error of a match, pixels: √(d(b, H a)² + d(a, H⁻¹ b)²); infinite
/// when a point maps to infinity.
pub fn transfer_error(
    h: &Homography,
    h_inv: &Homography,
    a: &Vector2<f64>,
    b: &Vector2<f64>,
) -> f64 {
    match (h.apply(a), h_inv.apply(b)) {
        (Some(fb), Some(fa)) => libm::sqrt((fb - b).norm_squared() + (fa - a).norm_squared()),
        _ => f64::INFINITY,
    }
}

/// A homography with its inverse (kept for the residuals).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Model {
    h: Homography,
    h_inv: Homography,
}

struct Solver<'a> {
    a: &'a [Vector2<f64>],
    b: &'a [Vector2<f64>],
}

fn model(h: Homography) -> Option<Model> {
    Some(Model {
        h,
        h_inv: h.inverse()?,
    })
}

impl Estimator for Solver<'_> {
    type Model = Model;
    type Models = Option<Model>;
    const SAMPLE_SIZE: usize = 4;

    fn len(&self) -> usize {
        self.a.len()
    }

    fn is_degenerate(&self, s: &[usize]) -> bool {
        [self.a, self.b].iter().any(|p| {
            collinear(&p[s[0]], &p[s[1]], &p[s[2]])
                || collinear(&p[s[0]], &p[s[1]], &p[s[3]])
                || collinear(&p[s[0]], &p[s[2]], &p[s[3]])
                || collinear(&p[s[1]], &p[s[2]], &p[s[3]])
        })
    }

    fn fit(&self, s: &[usize]) -> Option<Model> {
        model(dlt(self.a, self.b, s.iter().copied())?)
    }

    fn residual(&self, m: &Model, i: usize) -> f64 {
        transfer_error(&m.h, &m.h_inv, &self.a[i], &self.b[i])
    }

    fn refit(&self, _m: &Model, inliers: &[bool]) -> Option<Model> {
        let pick = (0..self.a.len()).filter(|&i| inliers[i]);
        if pick.clone().count() < 4 {
            return None;
        }
        model(dlt(self.a, self.b, pick)?)
    }
}

/// Gauss–Newton on the forward transfer error Σ ‖b − H a‖² over the inliers, H₃₃ fixed by
/// the parametrisation H + δ (8 parameters, h₃₃ held), steps kept while the symmetric
/// transfer cost decreases.
fn refine(a: &[Vector2<f64>], b: &[Vector2<f64>], mask: &[bool], start: Model) -> Model {
    let cost = |m: &Model| -> f64 {
        (0..a.len())
            .filter(|&i| mask[i])
            .map(|i| {
                let e = transfer_error(&m.h, &m.h_inv, &a[i], &b[i]);
                e * e
            })
            .sum()
    };
    let mut best = start;
    let mut best_cost = cost(&best);
    for _ in 0..10 {
        let h = best.h.0 / best.h.0[(2, 2)].abs().max(1e-300) * best.h.0[(2, 2)].signum();
        let mut jtj = SMatrix::<f64, 8, 8>::zeros();
        let mut jtr = SVector::<f64, 8>::zeros();
        for i in (0..a.len()).filter(|&i| mask[i]) {
            let p = Vector3::new(a[i].x, a[i].y, 1.0);
            let q = h * p;
            if q.z.abs() < 1e-12 {
                continue;
            }
            let (u, v) = (q.x / q.z, q.y / q.z);
            let r = [u - b[i].x, v - b[i].y];
            let iz = 1.0 / q.z;
            let ju = [
                p.x * iz,
                p.y * iz,
                iz,
                0.0,
                0.0,
                0.0,
                -u * p.x * iz,
                -u * p.y * iz,
            ];
            let jv = [
                0.0,
                0.0,
                0.0,
                p.x * iz,
                p.y * iz,
                iz,
                -v * p.x * iz,
                -v * p.y * iz,
            ];
            for (row, res) in [(ju, r[0]), (jv, r[1])] {
                let jr = SVector::<f64, 8>::from_row_slice(&row);
                jtj += jr * jr.transpose();
                jtr += jr * res;
            }
        }
        let Some(chol) = jtj.cholesky() else { break };
        let step = -chol.solve(&jtr);
        let mut next = h;
        for k in 0..8 {
            next[(k / 3, k % 3)] += step[k];
        }
        let Some(candidate) = normalise(next).and_then(model) else {
            break;
        };
        let c = cost(&candidate);
        if !(c < best_cost) {
            break;
        }
        let done = best_cost - c <= 1e-12 * best_cost;
        best = candidate;
        best_cost = c;
        if done {
            break;
        }
    }
    best
}

/// A robust homography with its support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomographyEstimate {
    /// H mapping pixels of A to B.
    pub h: Homography,
    /// Inliers (entries set in the mask).
    pub inlier_count: usize,
    /// Median symmetric transfer error over the inliers, pixels.
    pub median_error_px: f64,
    /// RANSAC iterations.
    pub iterations: usize,
}

/// Robust homography from matches with outliers: MSAC over 4-point samples (collinear
/// samples rejected), symmetric transfer error against `threshold_px`, refit and
/// Gauss–Newton refinement on the inliers. The inlier mask goes to `inliers`.
/// `Ok(None)` when no homography gathers 4 inliers.
///
/// # Errors
/// [`HomographyError`] for bad input or configuration.
pub fn estimate_homography<R: RngCore>(
    a: &[Vector2<f64>],
    b: &[Vector2<f64>],
    threshold_px: f64,
    max_iterations: usize,
    rng: &mut R,
    inliers: &mut [bool],
) -> Result<Option<HomographyEstimate>, HomographyError> {
    validate(a, b)?;
    if inliers.len() < a.len() {
        return Err(HomographyError::LengthMismatch);
    }
    let solver = Solver { a, b };
    let config = Config::new(threshold_px).with_max_iterations(max_iterations);
    let mask = &mut inliers[..a.len()];
    let Some(est) =
        ransac(&solver, &config, rng, mask).map_err(|_| HomographyError::InvalidConfig)?
    else {
        return Ok(None);
    };
    let refined = refine(a, b, mask, est.model);
    let mut count = 0;
    for (i, m) in mask.iter_mut().enumerate() {
        *m = solver.residual(&refined, i) <= threshold_px;
        count += usize::from(*m);
    }
    if count < 4 {
        mask.fill(false);
        return Ok(None);
    }
    // Median of the inlier errors without allocation: select in a fixed window.
    let median = median_inlier_error(&solver, &refined, mask, count);
    Ok(Some(HomographyEstimate {
        h: refined.h,
        inlier_count: count,
        median_error_px: median,
        iterations: est.iterations,
    }))
}

/// The median of the inliers' errors without a buffer: three counting passes over
/// 256-bin histograms, each zooming into the bin that holds the median, resolve it to the
/// largest error / 2²⁴.
fn median_inlier_error(solver: &Solver<'_>, m: &Model, mask: &[bool], count: usize) -> f64 {
    let errors = || {
        (0..mask.len())
            .filter(|&i| mask[i])
            .map(|i| solver.residual(m, i))
    };
    let (mut lo, mut width) = (0.0f64, errors().fold(0.0f64, f64::max));
    // Rank (0-based) of the upper median.
    let rank = count / 2;
    for _ in 0..3 {
        if !(width > 0.0) {
            break;
        }
        let mut bins = [0usize; 256];
        let mut below = 0usize;
        for e in errors() {
            if e < lo {
                below += 1;
                continue;
            }
            let b = (((e - lo) / width) * 256.0) as usize;
            if b < 256 {
                bins[b] += 1;
            } else if e - lo <= width {
                bins[255] += 1;
            }
        }
        let mut seen = below;
        let mut chosen = 255;
        for (b, c) in bins.iter().enumerate() {
            if seen + c > rank {
                chosen = b;
                break;
            }
            seen += c;
        }
        lo += width * chosen as f64 / 256.0;
        width /= 256.0;
    }
    lo + 0.5 * width
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_known_errors() {
        // H = I and b = a + (d_i, 0): the symmetric transfer error is √2 d_i.
        let a: [Vector2<f64>; 9] = core::array::from_fn(|i| Vector2::new(10.0 * i as f64, 3.0));
        let b: [Vector2<f64>; 9] = core::array::from_fn(|i| {
            a[i] + Vector2::new([7.0, 1.0, 9.0, 3.0, 5.0, 2.0, 8.0, 4.0, 6.0][i], 0.0)
        });
        let m = model(Homography(Matrix3::identity() / 3f64.sqrt())).unwrap();
        let solver = Solver { a: &a, b: &b };
        let mask = [true; 9];
        let median = median_inlier_error(&solver, &m, &mask, 9);
        assert!(
            (median - 5.0 * core::f64::consts::SQRT_2).abs() < 1e-5,
            "{median}"
        );
        let mut some = [false; 9];
        some[..4].fill(true); // errors 7, 1, 9, 3 (·√2): upper median 7
        let median = median_inlier_error(&solver, &m, &some, 4);
        assert!(
            (median - 7.0 * core::f64::consts::SQRT_2).abs() < 1e-5,
            "{median}"
        );
    }
}
