//! Linear camera calibration (SPEC §3, thesis App. A): the normalised DLT of Hartley &
//! Zisserman (2004, Alg. 7.1), the linear estimate of the 3×4 projection matrix that the
//! Faugeras–Toscani method also starts from, decomposed into K, R_CW, t_CW.

use crate::{decompose_projection, CalibrationError, Decomposition};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, SMatrix, SVector, Vector2, Vector3};

/// Correspondences needed by [`calibrate_dlt`]: 11 unknowns, 2 equations per point.
pub const MIN_CALIBRATION_POINTS: usize = 6;

/// Result of a linear calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The projection matrix, scaled so that its third row's left block has unit norm and
    /// points in front of the camera have positive depth.
    pub projection: Matrix3x4<f64>,
    /// K, R_CW and t_CW.
    pub decomposition: Decomposition,
    /// Root-mean-square reprojection error of the pinhole model on the input, pixels.
    pub rms_px: f64,
}

/// 12 unknowns of the homogeneous DLT system.
type Row = SVector<f64, 12>;

/// Upper-triangular factor of the design matrix, updated one row at a time with Givens
/// rotations: the singular values of R are those of the 2n×12 design matrix, so the
/// solution is as accurate as an SVD of the full matrix, with 1 KiB of stack and no heap.
struct StreamingQr {
    r: SMatrix<f64, 12, 12>,
}

impl StreamingQr {
    fn new() -> Self {
        StreamingQr {
            r: SMatrix::zeros(),
        }
    }

    fn push(&mut self, mut a: Row) {
        for k in 0..12 {
            if a[k] == 0.0 {
                continue;
            }
            let rkk = self.r[(k, k)];
            let h = libm::hypot(rkk, a[k]);
            let (c, s) = (rkk / h, a[k] / h);
            for j in k..12 {
                let (rj, aj) = (self.r[(k, j)], a[j]);
                self.r[(k, j)] = c * rj + s * aj;
                a[j] = c * aj - s * rj;
            }
        }
    }
}

/// Similarity that moves the centroid of `points` to the origin and scales their mean
/// distance to it to √D (Hartley's normalisation), as (centroid, scale).
fn normalisation<const D: usize>(
    points: impl Iterator<Item = SVector<f64, D>> + Clone,
) -> (SVector<f64, D>, f64) {
    let n = points.clone().count() as f64;
    let centroid = points
        .clone()
        .fold(SVector::<f64, D>::zeros(), |a, p| a + p)
        / n;
    let mean_distance = points.map(|p| (p - centroid).norm()).sum::<f64>() / n;
    let scale = if mean_distance > 0.0 {
        libm::sqrt(D as f64) / mean_distance
    } else {
        1.0
    };
    (centroid, scale)
}

/// Linear calibration from ≥ 6 world points `points_w` (any unit; non-coplanar) and their
/// pixels, without distortion (calibrate distortion separately, or use distortion-free
/// pixels). Noise-free data are recovered to machine precision.
///
/// ```
/// use nalgebra::{Rotation3, Vector2, Vector3};
/// use relais_camera_model::{calibrate_dlt, Intrinsics};
/// let k = Intrinsics::new(985.0, 992.0, 403.0, 279.0, 0.0)?;
/// let r_cw = Rotation3::from_euler_angles(0.1, -0.2, 0.05);
/// let t_cw = Vector3::new(0.2, -0.1, 5.0);
/// let world: Vec<Vector3<f64>> = (0..8)
///     .map(|i| Vector3::new((i % 2) as f64, ((i / 2) % 2) as f64, (i / 4) as f64))
///     .collect();
/// let pixels: Vec<Vector2<f64>> = world
///     .iter()
///     .map(|p| {
///         let c = r_cw * p + t_cw;
///         k.to_pixel(&Vector2::new(c.x / c.z, c.y / c.z))
///     })
///     .collect();
/// let cal = calibrate_dlt(&world, &pixels)?;
/// assert!((cal.decomposition.intrinsics.fx - 985.0).abs() < 1e-6);
/// assert!((cal.decomposition.t_cw - t_cw).norm() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`CalibrationError`]: too few points, mismatched lengths, NaN, coplanar points, a
/// degenerate system, points behind the camera.
pub fn calibrate_dlt(
    points_w: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
) -> Result<Calibration, CalibrationError> {
    if points_w.len() != pixels.len() {
        return Err(CalibrationError::LengthMismatch {
            points: points_w.len(),
            pixels: pixels.len(),
        });
    }
    if points_w.len() < MIN_CALIBRATION_POINTS {
        return Err(CalibrationError::TooFewPoints {
            got: points_w.len(),
        });
    }
    if !points_w.iter().all(|p| p.iter().all(|v| v.is_finite()))
        || !pixels.iter().all(|p| p.iter().all(|v| v.is_finite()))
    {
        return Err(CalibrationError::NonFinite);
    }
    let (c3, s3) = normalisation(points_w.iter().copied());
    let (c2, s2) = normalisation(pixels.iter().copied());
    check_not_coplanar(points_w, &c3, s3)?;

    let mut qr = StreamingQr::new();
    for (pw, px) in points_w.iter().zip(pixels) {
        let x = (pw - c3) * s3;
        let u = (px - c2) * s2;
        let xh = [x.x, x.y, x.z, 1.0];
        let mut row_u = Row::zeros();
        let mut row_v = Row::zeros();
        for j in 0..4 {
            // u (p3 · X) − p1 · X = 0 and v (p3 · X) − p2 · X = 0.
            row_u[j] = -xh[j];
            row_u[8 + j] = u.x * xh[j];
            row_v[4 + j] = -xh[j];
            row_v[8 + j] = u.y * xh[j];
        }
        qr.push(row_u);
        qr.push(row_v);
    }
    let svd = qr.r.svd(false, true);
    let v_t = svd.v_t.ok_or(CalibrationError::Degenerate)?;
    let mut order: [usize; 12] = core::array::from_fn(|i| i);
    order.sort_unstable_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
    let (smallest, second) = (svd.singular_values[order[0]], svd.singular_values[order[1]]);
    // A second (near-)null direction means the solution is not unique.
    if !(second > 1e-10 * svd.singular_values[order[11]]) || !smallest.is_finite() {
        return Err(CalibrationError::Degenerate);
    }
    let h = v_t.row(order[0]);
    let p_norm = Matrix3x4::from_fn(|i, j| h[4 * i + j]);

    // Undo the normalisations: P = T₂⁻¹ P̃ T₃.
    let t2_inv = Matrix3::new(1.0 / s2, 0.0, c2.x, 0.0, 1.0 / s2, c2.y, 0.0, 0.0, 1.0);
    let mut t3 = Matrix4::identity() * s3;
    t3[(3, 3)] = 1.0;
    for i in 0..3 {
        t3[(i, 3)] = -s3 * c3[i];
    }
    let mut projection = t2_inv * p_norm * t3;
    let scale = projection.fixed_view::<1, 3>(2, 0).norm();
    if !(scale > 0.0) {
        return Err(CalibrationError::Degenerate);
    }
    projection /= scale;
    if projection.fixed_view::<3, 3>(0, 0).determinant() < 0.0 {
        projection = -projection;
    }
    let depth = |p: &Vector3<f64>| projection.row(2).dot(&p.push(1.0).transpose());
    if points_w.iter().filter(|p| depth(p) > 0.0).count() * 2 < points_w.len() {
        return Err(CalibrationError::BehindCamera);
    }
    let decomposition = decompose_projection(&projection)?;

    let mut sum2 = 0.0;
    for (pw, px) in points_w.iter().zip(pixels) {
        let h = projection * pw.push(1.0);
        sum2 += (Vector2::new(h.x / h.z, h.y / h.z) - px).norm_squared();
    }
    Ok(Calibration {
        projection,
        decomposition,
        rms_px: libm::sqrt(sum2 / points_w.len() as f64),
    })
}

/// Rejects point sets whose normalised scatter has a (near-)zero extent in some direction.
fn check_not_coplanar(
    points: &[Vector3<f64>],
    centroid: &Vector3<f64>,
    scale: f64,
) -> Result<(), CalibrationError> {
    let scatter = points.iter().fold(Matrix3::zeros(), |acc, p| {
        let d = (p - centroid) * scale;
        acc + d * d.transpose()
    }) / points.len() as f64;
    let eigen = scatter.symmetric_eigenvalues();
    let (lo, hi) = (eigen.min(), eigen.max());
    if !(lo > 1e-8 * hi) {
        return Err(CalibrationError::Coplanar);
    }
    Ok(())
}
