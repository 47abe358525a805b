use crate::Estimator;
use nalgebra::{Matrix3, Vector3};

/// A plane `n · p + d = 0` with `n` a unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane3 {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Offset d: the signed distance of the origin is −d.
    pub d: f64,
}

impl Plane3 {
    /// Signed distance of a point to the plane.
    pub fn signed_distance(&self, p: &[f64; 3]) -> f64 {
        self.normal.dot(&Vector3::from(*p)) + self.d
    }
}

/// Fits [`Plane3`] to 3-D points (a ground plane, a façade): three-point minimal solver,
/// collinear samples rejected, orthogonal-distance residual, total-least-squares refit.
#[derive(Debug, Clone, Copy)]
pub struct PlaneEstimator<'a> {
    points: &'a [[f64; 3]],
}

impl<'a> PlaneEstimator<'a> {
    /// An estimator over `points`.
    pub fn new(points: &'a [[f64; 3]]) -> Self {
        PlaneEstimator { points }
    }

    fn cross(&self, sample: &[usize]) -> (Vector3<f64>, f64) {
        let p = Vector3::from(self.points[sample[0]]);
        let u = Vector3::from(self.points[sample[1]]) - p;
        let v = Vector3::from(self.points[sample[2]]) - p;
        (u.cross(&v), u.norm() * v.norm())
    }
}

/// Samples whose triangle has |sin| of its angle at the first vertex below this are
/// collinear.
const COLLINEAR_SINE: f64 = 1e-9;

impl Estimator for PlaneEstimator<'_> {
    type Model = Plane3;
    type Models = Option<Plane3>;
    const SAMPLE_SIZE: usize = 3;

    fn len(&self) -> usize {
        self.points.len()
    }

    fn is_degenerate(&self, sample: &[usize]) -> bool {
        let (c, scale) = self.cross(sample);
        !(c.norm() > COLLINEAR_SINE * scale)
    }

    fn fit(&self, sample: &[usize]) -> Option<Plane3> {
        let (c, _) = self.cross(sample);
        let normal = c.try_normalize(0.0)?;
        let d = -normal.dot(&Vector3::from(self.points[sample[0]]));
        (d.is_finite() && normal.iter().all(|v| v.is_finite())).then_some(Plane3 { normal, d })
    }

    fn residual(&self, model: &Plane3, index: usize) -> f64 {
        model.signed_distance(&self.points[index]).abs()
    }

    fn refit(&self, _model: &Plane3, inliers: &[bool]) -> Option<Plane3> {
        let selected = || {
            self.points
                .iter()
                .zip(inliers)
                .filter(|(_, &m)| m)
                .map(|(p, _)| Vector3::from(*p))
        };
        let n = selected().count();
        if n < 3 {
            return None;
        }
        let centroid = selected().fold(Vector3::zeros(), |a, p| a + p) / n as f64;
        let scatter = selected().fold(Matrix3::zeros(), |a, p| {
            let d = p - centroid;
            a + d * d.transpose()
        });
        let eigen = scatter.symmetric_eigen();
        let (imin, _) = eigen
            .eigenvalues
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))?;
        let normal = eigen.eigenvectors.column(imin).try_normalize(0.0)?;
        let d = -normal.dot(&centroid);
        (d.is_finite() && normal.iter().all(|v| v.is_finite())).then_some(Plane3 { normal, d })
    }
}
