use crate::{CameraError, Distortion, Intrinsics, ProjectError, UnprojectError};
use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// Undistortion stops when the re-distorted point is this close to the pixel, pixels.
const UNDISTORT_TOLERANCE_PX: f64 = 1e-10;
/// Newton iterations allowed for undistortion (3–5 are typical).
const UNDISTORT_MAX_ITERATIONS: usize = 30;

/// A calibrated camera: intrinsics, distortion and image size.
///
/// Frames: points are in the camera frame C (X right, Y down, Z forward along the optical
/// axis, metres or any unit); pixels are (u, v) from the top-left corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    intrinsics: Intrinsics,
    distortion: Distortion,
    width: u32,
    height: u32,
}

impl Camera {
    /// A camera from validated parts.
    ///
    /// # Errors
    /// [`CameraError`] for invalid intrinsics or an empty image.
    pub fn new(
        intrinsics: Intrinsics,
        distortion: Distortion,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        intrinsics.validate()?;
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage);
        }
        Ok(Camera {
            intrinsics,
            distortion,
            width,
            height,
        })
    }

    /// The thesis's camera (SPEC §1, thesis Table 2.2): uEye UI-2220RE, 768×576, 8 mm lens,
    /// fx = 985.19821, fy = 992.33987, cx = 403.08131, cy = 279.27419,
    /// k1 = −0.34326, k2 = 1.29673, p1 = 0.00058, p2 = 0.00033. (The thesis's αu is
    /// negative by the Faugeras–Toscani axis convention; here fx > 0, right-handed.)
    pub fn ueye_ui_2220re() -> Self {
        Camera {
            intrinsics: Intrinsics {
                fx: 985.198_21,
                fy: 992.339_87,
                cx: 403.081_31,
                cy: 279.274_19,
                skew: 0.0,
            },
            distortion: Distortion::from_finite(-0.343_26, 1.296_73, 0.000_58, 0.000_33, 0.0),
            width: 768,
            height: 576,
        }
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The distortion.
    pub fn distortion(&self) -> &Distortion {
        &self.distortion
    }

    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether a pixel lies inside the image, `[0, width) × [0, height)`.
    pub fn contains(&self, pixel: &Vector2<f64>) -> bool {
        pixel.x >= 0.0
            && pixel.y >= 0.0
            && pixel.x < f64::from(self.width)
            && pixel.y < f64::from(self.height)
    }

    fn normalise(p_c: &Vector3<f64>) -> Result<Vector2<f64>, ProjectError> {
        if !p_c.iter().all(|v| v.is_finite()) {
            return Err(ProjectError::NonFinite);
        }
        if p_c.z <= 0.0 {
            return Err(ProjectError::BehindCamera);
        }
        let n = Vector2::new(p_c.x / p_c.z, p_c.y / p_c.z);
        if !n.iter().all(|v| v.is_finite()) {
            return Err(ProjectError::BehindCamera);
        }
        Ok(n)
    }

    /// Pixel of a camera-frame point `p_c` (distortion applied). The pixel may lie outside
    /// the image; see [`Camera::contains`].
    ///
    /// # Errors
    /// [`ProjectError::BehindCamera`] for Z ≤ 0, [`ProjectError::NonFinite`],
    /// [`ProjectError::OutsideDistortionDomain`].
    pub fn project(&self, p_c: &Vector3<f64>) -> Result<Vector2<f64>, ProjectError> {
        let n = Self::normalise(p_c)?;
        if !self.distortion.in_domain(&n) {
            return Err(ProjectError::OutsideDistortionDomain);
        }
        let pixel = self.intrinsics.to_pixel(&self.distortion.apply(&n));
        if pixel.iter().all(|v| v.is_finite()) {
            Ok(pixel)
        } else {
            Err(ProjectError::OutsideDistortionDomain)
        }
    }

    /// Pixel of `p_c` and the 2×3 Jacobian ∂(u, v)/∂(X, Y, Z), pixels per unit of `p_c`.
    ///
    /// # Errors
    /// As [`Camera::project`].
    pub fn project_with_jacobian(
        &self,
        p_c: &Vector3<f64>,
    ) -> Result<(Vector2<f64>, Matrix2x3<f64>), ProjectError> {
        let n = Self::normalise(p_c)?;
        if !self.distortion.in_domain(&n) {
            return Err(ProjectError::OutsideDistortionDomain);
        }
        let (d, j_dist) = self.distortion.apply_with_jacobian(&n);
        let k = &self.intrinsics;
        let j_k = Matrix2::new(k.fx, k.skew, 0.0, k.fy);
        let inv_z = 1.0 / p_c.z;
        let j_norm = Matrix2x3::new(inv_z, 0.0, -n.x * inv_z, 0.0, inv_z, -n.y * inv_z);
        let (pixel, jacobian) = (k.to_pixel(&d), j_k * j_dist * j_norm);
        if pixel.iter().chain(jacobian.iter()).all(|v| v.is_finite()) {
            Ok((pixel, jacobian))
        } else {
            Err(ProjectError::OutsideDistortionDomain)
        }
    }

    /// Undistorted normalised image point `(x, y)` of a pixel: the ray is `(x, y, 1)` in the
    /// camera frame. Newton's method on the distortion, iterated until re-distorting the
    /// result lands within 1e-10 px of the pixel.
    ///
    /// # Errors
    /// [`UnprojectError::NonFinite`], [`UnprojectError::NotConverged`],
    /// [`UnprojectError::OutsideDistortionDomain`].
    pub fn undistort(&self, pixel: &Vector2<f64>) -> Result<Vector2<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) {
            return Err(UnprojectError::NonFinite);
        }
        let k = &self.intrinsics;
        let target = k.to_normalised(pixel);
        let mut x = target;
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            if !self.distortion.in_domain(&x) {
                return Err(UnprojectError::OutsideDistortionDomain);
            }
            let (d, j) = self.distortion.apply_with_jacobian(&x);
            let r = d - target;
            // Residual in pixels: the skew term is folded into u.
            let r_px_u = k.fx * r.x + k.skew * r.y;
            let r_px_v = k.fy * r.y;
            if r_px_u.abs() <= UNDISTORT_TOLERANCE_PX && r_px_v.abs() <= UNDISTORT_TOLERANCE_PX {
                return Ok(x);
            }
            let det = j.m11 * j.m22 - j.m12 * j.m21;
            if !(det.is_finite() && det > 0.0) {
                return Err(UnprojectError::OutsideDistortionDomain);
            }
            x -= Vector2::new(
                (j.m22 * r.x - j.m12 * r.y) / det,
                (j.m11 * r.y - j.m21 * r.x) / det,
            );
            if !x.iter().all(|v| v.is_finite()) {
                return Err(UnprojectError::NotConverged);
            }
        }
        Err(UnprojectError::NotConverged)
    }

    /// Unit-length ray in the camera frame through a pixel.
    ///
    /// # Errors
    /// As [`Camera::undistort`].
    pub fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        let n = self.undistort(pixel)?;
        Ok(Vector3::new(n.x, n.y, 1.0).normalize())
    }
}
