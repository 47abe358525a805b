use crate::Estimator;

/// A 2-D line `a x + b y + c = 0` with (a, b) a unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line2 {
    /// Unit normal (a, b).
    pub normal: [f64; 2],
    /// Offset c: the signed distance of the origin is −c.
    pub c: f64,
}

impl Line2 {
    /// Signed distance of a point to the line.
    pub fn signed_distance(&self, p: &[f64; 2]) -> f64 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.c
    }
}

/// Fits [`Line2`] to 2-D points: two-point minimal solver, orthogonal-distance residual,
/// total-least-squares refit on inliers.
#[derive(Debug, Clone, Copy)]
pub struct LineEstimator<'a> {
    points: &'a [[f64; 2]],
}

impl<'a> LineEstimator<'a> {
    /// An estimator over `points`.
    pub fn new(points: &'a [[f64; 2]]) -> Self {
        LineEstimator { points }
    }
}

impl Estimator for LineEstimator<'_> {
    type Model = Line2;
    type Models = Option<Line2>;
    const SAMPLE_SIZE: usize = 2;

    fn len(&self) -> usize {
        self.points.len()
    }

    fn is_degenerate(&self, sample: &[usize]) -> bool {
        let (p, q) = (self.points[sample[0]], self.points[sample[1]]);
        p == q
    }

    fn fit(&self, sample: &[usize]) -> Option<Line2> {
        let (p, q) = (self.points[sample[0]], self.points[sample[1]]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = libm::hypot(dx, dy);
        if !(len > 0.0) || !len.is_finite() {
            return None;
        }
        let normal = [-dy / len, dx / len];
        let c = -(normal[0] * p[0] + normal[1] * p[1]);
        c.is_finite().then_some(Line2 { normal, c })
    }

    fn residual(&self, model: &Line2, index: usize) -> f64 {
        model.signed_distance(&self.points[index]).abs()
    }

    fn refit(&self, _model: &Line2, inliers: &[bool]) -> Option<Line2> {
        let selected = || {
            self.points
                .iter()
                .zip(inliers)
                .filter(|(_, &m)| m)
                .map(|(p, _)| p)
        };
        let n = selected().count();
        if n < 2 {
            return None;
        }
        let (mut mx, mut my) = (0.0, 0.0);
        for p in selected() {
            mx += p[0];
            my += p[1];
        }
        mx /= n as f64;
        my /= n as f64;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in selected() {
            let (x, y) = (p[0] - mx, p[1] - my);
            sxx += x * x;
            sxy += x * y;
            syy += y * y;
        }
        // Direction of largest scatter: angle θ with tan 2θ = 2 sxy / (sxx − syy).
        let theta = 0.5 * libm::atan2(2.0 * sxy, sxx - syy);
        let normal = [-libm::sin(theta), libm::cos(theta)];
        let c = -(normal[0] * mx + normal[1] * my);
        (c.is_finite() && (sxx + syy) > 0.0).then_some(Line2 { normal, c })
    }
}
