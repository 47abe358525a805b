//! Stationary covariance functions k(a, b) of the scaled distance
//! r = ‖(a − b) / ℓ‖ (one length scale ℓ_d per input dimension).

use crate::GpError;

/// The kernel's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum KernelKind {
    /// Squared exponential σ² exp(−r²/2) (infinitely smooth).
    SquaredExponential,
    /// Matérn ν = 1/2: σ² exp(−r) (the Ornstein–Uhlenbeck process: rough).
    Matern12,
    /// Matérn ν = 3/2: σ² (1 + √3 r) exp(−√3 r).
    Matern32,
    /// Matérn ν = 5/2: σ² (1 + √5 r + 5r²/3) exp(−√5 r).
    Matern52,
}

/// A stationary kernel plus a white-noise term: cov(y_i, y_j) = k(x_i, x_j) + σ_w² δ_ij.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernel<const D: usize> {
    /// Shape.
    pub kind: KernelKind,
    /// Signal variance σ² (units of y squared).
    pub variance: f64,
    /// Length scale per input dimension (units of x).
    pub length_scales: [f64; D],
    /// White-noise variance σ_w² (units of y squared): the observation noise.
    pub noise: f64,
}

impl<const D: usize> Kernel<D> {
    /// A kernel; checked when used.
    pub fn new(kind: KernelKind, variance: f64, length_scales: [f64; D], noise: f64) -> Self {
        Kernel {
            kind,
            variance,
            length_scales,
            noise,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), GpError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if positive(self.variance)
            && self.length_scales.iter().all(|l| positive(*l))
            && self.noise.is_finite()
            && self.noise >= 0.0
        {
            Ok(())
        } else {
            Err(GpError::InvalidKernel)
        }
    }

    /// Per-dimension squared scaled differences s_d = ((a_d − b_d)/ℓ_d)².
    fn scaled(&self, a: &[f64; D], b: &[f64; D]) -> [f64; D] {
        core::array::from_fn(|d| {
            let u = (a[d] - b[d]) / self.length_scales[d];
            u * u
        })
    }

    /// k(a, b) without the noise term.
    pub fn eval(&self, a: &[f64; D], b: &[f64; D]) -> f64 {
        let r2: f64 = self.scaled(a, b).iter().sum();
        self.variance * shape(self.kind, r2)
    }

    /// k(a, b) and its derivatives with respect to ln ℓ_d (∂k/∂ln σ² is k itself).
    pub(crate) fn eval_with_gradient(&self, a: &[f64; D], b: &[f64; D]) -> (f64, [f64; D]) {
        let s = self.scaled(a, b);
        let r2: f64 = s.iter().sum();
        let k = self.variance * shape(self.kind, r2);
        // ∂k/∂ln ℓ_d = g(r) s_d with g from dk/dr and ∂r/∂ln ℓ_d = −s_d / r.
        let g = match self.kind {
            KernelKind::SquaredExponential => k,
            KernelKind::Matern12 => {
                let r = libm::sqrt(r2);
                if r > 0.0 {
                    k / r
                } else {
                    0.0
                }
            }
            KernelKind::Matern32 => {
                let r = libm::sqrt(r2);
                3.0 * self.variance * libm::exp(-SQRT3 * r)
            }
            KernelKind::Matern52 => {
                let r = libm::sqrt(r2);
                5.0 / 3.0 * self.variance * (1.0 + SQRT5 * r) * libm::exp(-SQRT5 * r)
            }
        };
        (k, core::array::from_fn(|d| g * s[d]))
    }
}

const SQRT3: f64 = 1.732_050_807_568_877_2;
const SQRT5: f64 = 2.236_067_977_499_79;

/// The kernel shape at squared scaled distance r².
fn shape(kind: KernelKind, r2: f64) -> f64 {
    match kind {
        KernelKind::SquaredExponential => libm::exp(-0.5 * r2),
        KernelKind::Matern12 => libm::exp(-libm::sqrt(r2)),
        KernelKind::Matern32 => {
            let a = SQRT3 * libm::sqrt(r2);
            (1.0 + a) * libm::exp(-a)
        }
        KernelKind::Matern52 => {
            let a = SQRT5 * libm::sqrt(r2);
            (1.0 + a + a * a / 3.0) * libm::exp(-a)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn length_scale_gradients_match_finite_differences() {
        let a = [0.3, -1.2, 2.0];
        let b = [1.1, 0.4, 1.5];
        for kind in [
            KernelKind::SquaredExponential,
            KernelKind::Matern12,
            KernelKind::Matern32,
            KernelKind::Matern52,
        ] {
            let k = Kernel::new(kind, 1.7, [0.8, 1.9, 0.6], 0.0);
            let (v, g) = k.eval_with_gradient(&a, &b);
            assert!((v - k.eval(&a, &b)).abs() < 1e-15);
            for d in 0..3 {
                let h = 1e-6;
                let mut kp = k;
                kp.length_scales[d] *= f64::exp(h);
                let mut km = k;
                km.length_scales[d] *= f64::exp(-h);
                let fd = (kp.eval(&a, &b) - km.eval(&a, &b)) / (2.0 * h);
                assert!((fd - g[d]).abs() < 1e-8, "{kind:?} d {d}: {fd} vs {}", g[d]);
            }
        }
    }
}
