//! Everything Orthogonal Iteration needs from the data, computed once in O(n) so that each
//! iteration costs O(1), whatever the number of points.
//!
//! With r = vec(R) (column-major), the optimal translation for a rotation is linear in r,
//! t(R) = T r (Lu et al. 2000, eq. 20); the image-space projections
//! q_i = V̂_i (R p_i + t(R)) are linear in r, hence so is their cross-covariance with the
//! (centred) world points: vec(Σ q_i p_iᵀ) = G r; and the object-space error
//! E(R) = Σ ‖(I − V̂_i)(R p_i + t(R))‖² = rᵀ Q r. T (3×9), G and Q (9×9) are sums of
//! Kronecker products of per-point 3×3 terms.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

pub(crate) type Mat9 = SMatrix<f64, 9, 9>;
pub(crate) type Vec9 = SVector<f64, 9>;
pub(crate) type Mat3x9 = SMatrix<f64, 3, 9>;

/// The precomputed quadratic forms of one problem.
pub(crate) struct Precomputed {
    /// Centroid of the world points; the problem is solved for centred points.
    pub centroid: Vector3<f64>,
    /// t'(R) = T vec(R) for centred points (t = t' − R centroid).
    pub t: Mat3x9,
    /// vec(Σ q_i p_iᵀ) = G vec(R).
    pub g: Mat9,
    /// E(R) = vec(R)ᵀ Q vec(R).
    pub q: Mat9,
    /// Sum of the squared distances of the centred points to their centroid (scale).
    pub spread: f64,
}

/// V̂ = v vᵀ / (vᵀ v) for the ray v = (x, y, 1).
pub(crate) fn line_of_sight(x: &Vector2<f64>) -> Matrix3<f64> {
    let v = Vector3::new(x.x, x.y, 1.0);
    v * v.transpose() / v.norm_squared()
}

/// Correspondences selected from the caller's slices (all, or those of a mask).
pub(crate) trait Pairs: Iterator<Item = (Vector3<f64>, Vector2<f64>)> + Clone {}
impl<I: Iterator<Item = (Vector3<f64>, Vector2<f64>)> + Clone> Pairs for I {}

/// The correspondences whose mask entry is set (all of them without a mask).
pub(crate) fn select<'a>(
    points: &'a [Vector3<f64>],
    image: &'a [Vector2<f64>],
    mask: Option<&'a [bool]>,
) -> impl Pairs + 'a {
    points
        .iter()
        .zip(image)
        .enumerate()
        .filter(move |(i, _)| mask.is_none_or(|m| m.get(*i).copied().unwrap_or(false)))
        .map(|(_, (p, x))| (*p, *x))
}

pub(crate) fn centroid(pairs: impl Pairs) -> Vector3<f64> {
    let (sum, n) = pairs.fold((Vector3::zeros(), 0usize), |(a, n), (p, _)| (a + p, n + 1));
    sum / n.max(1) as f64
}

impl Precomputed {
    /// `None` when Σ (I − V̂_i) is singular (all rays parallel: impossible for n ≥ 2
    /// distinct finite image points).
    pub(crate) fn new(pairs: impl Pairs) -> Option<Self> {
        let n = pairs.clone().count() as f64;
        let centroid = centroid(pairs.clone());
        let mut sum_v = Matrix3::zeros();
        // c[a] = Σ p_ia V_i, d[a][b] = Σ p_ia p_ib V_i, s[a][b] = Σ p_ia p_ib.
        let mut c = [Matrix3::zeros(); 3];
        let mut d = [[Matrix3::zeros(); 3]; 3];
        let mut s = Matrix3::zeros();
        for (p, x) in pairs {
            let p = p - centroid;
            let v = line_of_sight(&x);
            sum_v += v;
            for a in 0..3 {
                c[a] += v * p[a];
                for b in a..3 {
                    d[a][b] += v * (p[a] * p[b]);
                }
            }
            s += p * p.transpose();
        }
        for a in 0..3 {
            for b in 0..a {
                d[a][b] = d[b][a];
            }
        }
        let sum_f = Matrix3::identity() * n - sum_v;
        let sum_f_inv = sum_f.try_inverse()?;
        let mut c_row = Mat3x9::zeros();
        for a in 0..3 {
            c_row.fixed_view_mut::<3, 3>(0, 3 * a).copy_from(&c[a]);
        }
        // Σ F_i A_i = −[C_0 C_1 C_2] for centred points, so T = (ΣF)⁻¹ [C_0 C_1 C_2].
        let t = sum_f_inv * c_row;
        // c_stack = [C_0; C_1; C_2] (9×3) = c_rowᵀ since each C_a is symmetric.
        let c_stack = c_row.transpose();
        let mut g = c_stack * t;
        let mut q = -(c_stack * t) - (c_stack * t).transpose() + t.transpose() * sum_f * t;
        for a in 0..3 {
            for b in 0..3 {
                let mut gb = g.fixed_view_mut::<3, 3>(3 * a, 3 * b);
                gb += d[a][b];
                let mut qb = q.fixed_view_mut::<3, 3>(3 * a, 3 * b);
                qb += Matrix3::identity() * s[(a, b)] - d[a][b];
            }
        }
        let all_finite = t
            .iter()
            .chain(g.iter())
            .chain(q.iter())
            .all(|v| v.is_finite());
        all_finite.then_some(Precomputed {
            centroid,
            t,
            g,
            q,
            spread: s.trace(),
        })
    }

    /// Object-space error of a rotation (with its optimal translation), ≥ 0.
    pub(crate) fn error(&self, r: &Vec9) -> f64 {
        r.dot(&(self.q * r)).max(0.0)
    }
}
