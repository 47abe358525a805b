//! In-place Cholesky factorisation and triangular solves on the leading n × n block of
//! a fixed-capacity matrix.

use crate::GpError;

/// Smallest pivot accepted, relative to its diagonal entry: below it the pivot is the
/// rounding left of a zero (a duplicate input without noise or jitter), and dividing by it
/// would amplify rounding into the mean.
const PIVOT_REL: f64 = 1e-13;

/// Factorises the symmetric positive definite leading `n × n` block of `a` in place into
/// its lower Cholesky factor L (A = L Lᵀ; the upper triangle is left as is). Returns
/// `false` when a pivot is not positive, or not above [`PIVOT_REL`] of its diagonal entry.
pub(crate) fn cholesky<const N: usize>(a: &mut [[f64; N]; N], n: usize) -> bool {
    for j in 0..n {
        let diag = a[j][j];
        let mut d = diag;
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if !(d > PIVOT_REL * diag) || !d.is_finite() {
            return false;
        }
        let d = libm::sqrt(d);
        a[j][j] = d;
        for i in j + 1..n {
            let mut v = a[i][j];
            for k in 0..j {
                v -= a[i][k] * a[j][k];
            }
            a[i][j] = v / d;
        }
    }
    true
}

/// Solves L x = b in place (forward substitution).
pub(crate) fn solve_lower<const N: usize>(l: &[[f64; N]; N], n: usize, b: &mut [f64; N]) {
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i][k] * b[k];
        }
        b[i] = v / l[i][i];
    }
}

/// Solves Lᵀ x = b in place (back substitution).
pub(crate) fn solve_upper<const N: usize>(l: &[[f64; N]; N], n: usize, b: &mut [f64; N]) {
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= l[k][i] * b[k];
        }
        b[i] = v / l[i][i];
    }
}

/// Cholesky of the leading block with the jitter raised while it fails; returns the
/// jitter used.
pub(crate) fn factor_with_jitter<const N: usize>(
    k: &mut [[f64; N]; N],
    n: usize,
    jitter: f64,
) -> Result<f64, GpError> {
    let original = *k;
    let mean_diag = (0..n).map(|i| k[i][i].abs()).sum::<f64>() / n.max(1) as f64;
    let ceiling = 1e-4 * mean_diag.max(f64::MIN_POSITIVE);
    let mut j = jitter;
    loop {
        *k = original;
        for i in 0..n {
            k[i][i] += j;
        }
        if cholesky(k, n) {
            return Ok(j);
        }
        if j >= ceiling {
            return Err(GpError::Singular);
        }
        j = (j * 10.0)
            .max(1e-12 * mean_diag.max(f64::MIN_POSITIVE))
            .min(ceiling);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve_a_known_system() {
        let mut a = [[4.0, 2.0, 0.6], [2.0, 5.0, 1.0], [0.6, 1.0, 3.0]];
        let orig = a;
        assert!(cholesky(&mut a, 3));
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = (0..3).map(|k| orig[i][k] * x[k]).sum();
        }
        solve_lower(&a, 3, &mut b);
        solve_upper(&a, 3, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-12);
        }
        let mut singular = [[1.0, 1.0], [1.0, 1.0]];
        assert!(!cholesky(&mut singular, 2));
    }
}
