//! In-place Cholesky solve of the small normal equations of the generic tracker.

/// Solves H x = g for the leading `m × m` block of the symmetric positive definite `h`
/// (lower triangle used), or `None` when a pivot is not positive (singular system).
pub(crate) fn solve_spd(h: &mut [[f64; 8]; 8], g: &mut [f64; 8], m: usize) -> Option<[f64; 8]> {
    for j in 0..m {
        let mut d = h[j][j];
        for k in 0..j {
            d -= h[j][k] * h[j][k];
        }
        if !(d > 1e-12 * (1.0 + h[j][j].abs())) {
            return None;
        }
        let d = libm::sqrt(d);
        h[j][j] = d;
        for i in j + 1..m {
            let mut v = h[i][j];
            for k in 0..j {
                v -= h[i][k] * h[j][k];
            }
            h[i][j] = v / d;
        }
    }
    // Forward then back substitution.
    for i in 0..m {
        let mut v = g[i];
        for k in 0..i {
            v -= h[i][k] * g[k];
        }
        g[i] = v / h[i][i];
    }
    for i in (0..m).rev() {
        let mut v = g[i];
        for k in i + 1..m {
            v -= h[k][i] * g[k];
        }
        g[i] = v / h[i][i];
    }
    Some(*g)
}

/// The translation step δ solving [[Σgx², Σgxgy], [Σgxgy, Σgy²]] δ = [bx, by]; `None`
/// when the tensor is singular or the step is not finite.
pub(crate) fn solve2([sxx, sxy, syy]: [f32; 3], [bx, by]: [f32; 2]) -> Option<[f32; 2]> {
    let det = sxx * syy - sxy * sxy;
    if !(det > f32::EPSILON) {
        return None;
    }
    let d = [(syy * bx - sxy * by) / det, (sxx * by - sxy * bx) / det];
    (d[0].is_finite() && d[1].is_finite()).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::solve_spd;

    #[test]
    fn solves_a_known_system_and_refuses_a_singular_one() {
        let mut h = [[0.0; 8]; 8];
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        for i in 0..3 {
            h[i][..3].copy_from_slice(&a[i]);
        }
        let x = [1.0, -2.0, 0.5];
        let mut g = [0.0; 8];
        for i in 0..3 {
            g[i] = (0..3).map(|k| a[i][k] * x[k]).sum();
        }
        let got = solve_spd(&mut h, &mut g, 3).unwrap();
        for i in 0..3 {
            assert!((got[i] - x[i]).abs() < 1e-12, "{got:?}");
        }
        let mut s = [[0.0; 8]; 8];
        s[0][0] = 1.0;
        s[1][0] = 1.0;
        s[1][1] = 1.0;
        assert!(solve_spd(&mut s, &mut [1.0; 8], 2).is_none());
    }
}
