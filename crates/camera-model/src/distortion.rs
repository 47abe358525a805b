use crate::CameraError;
use nalgebra::{Matrix2, Vector2};

/// Brown–Conrady lens distortion in OpenCV's convention, on normalised image points:
///
/// ```text
/// r² = x² + y²,  ρ = 1 + k1 r² + k2 r⁴ + k3 r⁶
/// x_d = x ρ + 2 p1 x y + p2 (r² + 2 x²)
/// y_d = y ρ + p1 (r² + 2 y²) + 2 p2 x y
/// ```
///
/// Beyond some radius the radial polynomial folds back (r ρ(r) stops increasing) and the
/// model cannot be inverted; [`Distortion::max_radius`] is that radius, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distortion {
    k1: f64,
    k2: f64,
    p1: f64,
    p2: f64,
    k3: f64,
    max_r2: f64,
}

/// Squared radius past which no fold is searched for (an 89° half field of view): a
/// distorted camera's domain ends there even if its polynomial never folds.
const SEARCH_R2: f64 = 3.3e3;

impl Distortion {
    /// No distortion.
    pub const NONE: Distortion = Distortion {
        k1: 0.0,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
        max_r2: f64::INFINITY,
    };

    /// Distortion with radial `k1, k2, k3` and tangential `p1, p2` coefficients
    /// (`k3 = 0.0` for the four-parameter model of the thesis).
    ///
    /// # Errors
    /// [`CameraError::NonFinite`].
    pub fn new(k1: f64, k2: f64, p1: f64, p2: f64, k3: f64) -> Result<Self, CameraError> {
        if ![k1, k2, p1, p2, k3].iter().all(|v| v.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        Ok(Distortion::from_finite(k1, k2, p1, p2, k3))
    }

    /// [`Distortion::new`] for coefficients known to be finite (the presets).
    pub(crate) fn from_finite(k1: f64, k2: f64, p1: f64, p2: f64, k3: f64) -> Self {
        Distortion {
            k1,
            k2,
            p1,
            p2,
            k3,
            max_r2: fold_radius2(k1, k2, k3),
        }
    }

    /// Coefficients `[k1, k2, p1, p2, k3]` (OpenCV's order).
    pub fn coefficients(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Radius (normalised units) up to which `r ρ(r)` increases, so the model is
    /// invertible: the first fold of the radial polynomial, at most √3300 (89° off-axis),
    /// infinite without radial distortion.
    pub fn max_radius(&self) -> f64 {
        libm::sqrt(self.max_r2)
    }

    /// Whether a normalised undistorted point is inside the invertible domain.
    pub fn in_domain(&self, p: &Vector2<f64>) -> bool {
        p.norm_squared() < self.max_r2
    }

    /// Distorted normalised point of an undistorted one.
    pub fn apply(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let rho = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        Vector2::new(
            x * rho + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * rho + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Distorted point and the 2×2 Jacobian ∂(x_d, y_d)/∂(x, y).
    pub fn apply_with_jacobian(&self, p: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let rho = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // dρ/d(r²) · 2, so that ∂ρ/∂x = drho · x.
        let drho = 2.0 * self.k1 + r2 * (4.0 * self.k2 + 6.0 * self.k3 * r2);
        let d = Vector2::new(
            x * rho + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * rho + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        );
        let cross = drho * x * y + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let j = Matrix2::new(
            rho + drho * x * x + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            cross,
            cross,
            rho + drho * y * y + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (d, j)
    }
}

/// Smallest r² > 0 where d(r ρ(r))/dr = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶ reaches zero,
/// [`SEARCH_R2`] if there is none below it, infinity without radial distortion. Scans
/// s = r² geometrically, then bisects the bracket.
fn fold_radius2(k1: f64, k2: f64, k3: f64) -> f64 {
    if k1 == 0.0 && k2 == 0.0 && k3 == 0.0 {
        return f64::INFINITY;
    }
    let g = |s: f64| 1.0 + s * (3.0 * k1 + s * (5.0 * k2 + s * 7.0 * k3));
    let mut lo = 0.0;
    let mut s = 1e-4;
    while s < SEARCH_R2 {
        if g(s) <= 0.0 {
            let mut hi = s;
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if g(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        lo = s;
        s *= 1.05;
    }
    SEARCH_R2
}
