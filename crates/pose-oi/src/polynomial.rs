//! Real roots of polynomials of degree ≤ 4, by isolating each root between consecutive
//! critical points (roots of the derivative, recursively) and a safeguarded Newton
//! iteration: robust where closed forms (Ferrari) lose digits.

use heapless::Vec;

/// Roots, ascending.
pub(crate) type Roots = Vec<f64, 4>;

fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

/// Safeguarded Newton on [lo, hi] where p(lo) and p(hi) have opposite signs.
fn polish(c: &[f64], d: &[f64], mut lo: f64, mut hi: f64) -> f64 {
    let flo = eval(c, lo);
    if flo > 0.0 {
        core::mem::swap(&mut lo, &mut hi);
    }
    // Now p(lo) < 0 < p(hi) (lo may be above hi).
    let mut x = 0.5 * (lo + hi);
    for _ in 0..100 {
        let fx = eval(c, x);
        if fx == 0.0 {
            return x;
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let dfx = eval(d, x);
        let newton = x - fx / dfx;
        let inside = (newton - lo) * (newton - hi) < 0.0;
        let next = if dfx != 0.0 && newton.is_finite() && inside {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 1e-15 * (1.0 + x.abs()) {
            return next;
        }
        x = next;
    }
    x
}

/// Real roots of c[0] + c[1] x + … + c[deg] x^deg (deg ≤ 4), each once, ascending.
pub(crate) fn real_roots(c: &[f64]) -> Roots {
    let mut out = Roots::new();
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() || c.len() > 5 {
        return out;
    }
    // Drop negligible leading coefficients.
    let mut deg = c.len() - 1;
    while deg > 0 && c[deg].abs() <= 1e-14 * scale {
        deg -= 1;
    }
    let c = &c[..=deg];
    match deg {
        0 => {}
        1 => {
            let _ = out.push(-c[0] / c[1]);
        }
        _ => {
            let mut d = [0.0; 4];
            for i in 1..=deg {
                d[i - 1] = c[i] * i as f64;
            }
            let d = &d[..deg];
            let critical = real_roots(d);
            // Cauchy's bound on the roots' magnitude.
            let bound = 1.0
                + c[..deg]
                    .iter()
                    .fold(0.0f64, |m, v| m.max((v / c[deg]).abs()));
            let mut points: Vec<f64, 6> = Vec::new();
            let _ = points.push(-bound);
            for &x in &critical {
                if x > -bound && x < bound {
                    let _ = points.push(x);
                }
            }
            let _ = points.push(bound);
            let tiny = 1e-12 * scale;
            for w in points.windows(2) {
                let (a, b) = (w[0], w[1]);
                let (fa, fb) = (eval(c, a), eval(c, b));
                if fa.abs() <= tiny && a > -bound {
                    // A (near-)double root at a critical point.
                    if out
                        .last()
                        .is_none_or(|&l| (l - a).abs() > 1e-12 * (1.0 + a.abs()))
                    {
                        let _ = out.push(a);
                    }
                } else if fa * fb < 0.0 && fb.abs() > tiny {
                    let _ = out.push(polish(c, d, a, b));
                }
            }
            if let Some(&last) = points.get(points.len().wrapping_sub(2)) {
                let f = eval(c, last);
                if f.abs() <= tiny && last > -bound && out.last() != Some(&last) {
                    let _ = out.push(last);
                }
            }
        }
    }
    out
}

/// [`real_roots`] of a quartic plus, at each critical point x where |p| is within
/// `relative` × (largest coefficient) of zero, the pair x ± √|2 p(x) / p''(x)|: a
/// near-double root, which rounding of the coefficients may have merged or pushed off the
/// axis. Callers polish and verify every candidate.
pub(crate) fn candidate_roots(c: &[f64; 5], relative: f64) -> Vec<f64, 12> {
    let mut out: Vec<f64, 12> = real_roots(c).into_iter().collect();
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let d = [c[1], 2.0 * c[2], 3.0 * c[3], 4.0 * c[4]];
    let dd = [d[1], 2.0 * d[2], 3.0 * d[3]];
    for x in real_roots(&d) {
        let spread = (1.0 + x.abs()) * (1.0 + x.abs());
        let magnitude = scale * spread * spread;
        let px = eval(c, x);
        if px.abs() > relative * magnitude {
            continue;
        }
        let curvature = eval(&dd, x);
        let half_gap = if curvature != 0.0 {
            libm::sqrt((2.0 * px / curvature).abs())
        } else {
            0.0
        };
        for candidate in [x - half_gap, x, x + half_gap] {
            if candidate.is_finite() && !out.contains(&candidate) {
                let _ = out.push(candidate);
            }
        }
    }
    out
}
