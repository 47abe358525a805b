use crate::isometric::{isometric_latitude, isometric_latitude_raw, latitude_from_isometric};
use crate::{Ellipsoid, Error};
use core::f64::consts::{FRAC_PI_2, PI};

/// Convergence tolerance of the inverse isometric latitude inside the projection, radians
/// (≈ 6 nm on the ground; tighter than IGN's 1e-11 so round trips stay below 1e-10°).
const LATITUDE_TOLERANCE: f64 = 1e-14;

/// Projected (map) coordinates, metres: `x` easting, `y` northing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    /// Easting X, metres.
    pub x: f64,
    /// Northing Y, metres.
    pub y: f64,
}

/// A Lambert conformal conic projection on an ellipsoid, in IGN's form (NT/G 71):
/// exponent `n`, constant `c` (m), longitude of the central meridian `λc` and the pole's
/// projected coordinates `(Xs, Ys)`.
///
/// Build it from standard parallels ([`LambertConic::secant`], ALG0054) or from a tangent
/// parallel with a scale factor ([`LambertConic::tangent`], ALG0019), or from IGN's
/// published constants ([`LambertConic::from_constants`]). Longitudes are measured from the
/// datum's prime meridian: the caller subtracts Paris for NTF (see
/// [`crate::LambertProjection`], which does it for the presets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LambertConic {
    e: f64,
    n: f64,
    c: f64,
    lambda_c: f64,
    xs: f64,
    ys: f64,
}

fn finite(values: &[f64]) -> Result<(), Error> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite)
    }
}

/// `angle` wrapped into (−π, π].
fn wrap_pi(angle: f64) -> f64 {
    let wrapped = libm::remainder(angle, 2.0 * PI);
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else {
        wrapped
    }
}

impl LambertConic {
    /// A projection from IGN's constants: eccentricity `e`, exponent `n`, constant `c` (m),
    /// central meridian `lambda_c` (radians) and pole coordinates `xs`, `ys` (m).
    ///
    /// # Errors
    /// [`Error::NonFinite`]; [`Error::InvalidProjection`] if `n` is 0 or |n| ≥ 1, `c` is 0,
    /// or `e` is outside [0, 1).
    pub fn from_constants(
        e: f64,
        n: f64,
        c: f64,
        lambda_c: f64,
        xs: f64,
        ys: f64,
    ) -> Result<Self, Error> {
        finite(&[e, n, c, lambda_c, xs, ys])?;
        if !(0.0..1.0).contains(&e) || n == 0.0 || n.abs() >= 1.0 || c == 0.0 {
            return Err(Error::InvalidProjection);
        }
        Ok(LambertConic {
            e,
            n,
            c,
            lambda_c,
            xs,
            ys,
        })
    }

    /// The secant case (IGN ALG0054): standard parallels `phi1`, `phi2`, origin latitude
    /// `phi0` and central meridian `lambda0` (radians), false easting/northing `x0`, `y0` (m).
    ///
    /// # Errors
    /// [`Error::NonFinite`]; [`Error::InvalidProjection`] when the parallels are equal, on
    /// both sides of the equator, or at a pole.
    #[allow(clippy::too_many_arguments)]
    pub fn secant(
        ellipsoid: &Ellipsoid,
        lambda0: f64,
        phi0: f64,
        phi1: f64,
        phi2: f64,
        x0: f64,
        y0: f64,
    ) -> Result<Self, Error> {
        finite(&[lambda0, phi0, phi1, phi2, x0, y0])?;
        if phi1 == phi2
            || phi1 * phi2 <= 0.0
            || phi1.abs() >= FRAC_PI_2
            || phi2.abs() >= FRAC_PI_2
            || phi0.abs() > FRAC_PI_2
        {
            return Err(Error::InvalidProjection);
        }
        let p = LambertConic::secant_raw(ellipsoid, lambda0, phi0, phi1, phi2, x0, y0);
        LambertConic::from_constants(p.e, p.n, p.c, p.lambda_c, p.xs, p.ys)
    }

    /// ALG0054 for parameters already checked (or constant, as in the presets).
    pub(crate) fn secant_raw(
        ellipsoid: &Ellipsoid,
        lambda0: f64,
        phi0: f64,
        phi1: f64,
        phi2: f64,
        x0: f64,
        y0: f64,
    ) -> Self {
        let e = ellipsoid.e();
        let l1 = isometric_latitude_raw(phi1, e);
        let l2 = isometric_latitude_raw(phi2, e);
        let m1 = ellipsoid.prime_vertical_radius(phi1) * libm::cos(phi1);
        let m2 = ellipsoid.prime_vertical_radius(phi2) * libm::cos(phi2);
        let n = libm::log(m2 / m1) / (l1 - l2);
        let c = m1 / n * libm::exp(n * l1);
        let ys = if (phi0.abs() - FRAC_PI_2).abs() < 1e-12 {
            y0
        } else {
            y0 + c * libm::exp(-n * isometric_latitude_raw(phi0, e))
        };
        LambertConic {
            e,
            n,
            c,
            lambda_c: lambda0,
            xs: x0,
            ys,
        }
    }

    /// The tangent case with a scale factor (IGN ALG0019): tangent parallel `phi0`, central
    /// meridian `lambda0` (radians), scale factor `k0` on that parallel, false
    /// easting/northing `x0`, `y0` (m) of the point (λ0, φ0).
    ///
    /// # Errors
    /// [`Error::NonFinite`]; [`Error::InvalidProjection`] for φ0 = 0, |φ0| ≥ 90° or k0 ≤ 0.
    pub fn tangent(
        ellipsoid: &Ellipsoid,
        lambda0: f64,
        phi0: f64,
        k0: f64,
        x0: f64,
        y0: f64,
    ) -> Result<Self, Error> {
        finite(&[lambda0, phi0, k0, x0, y0])?;
        if phi0 == 0.0 || phi0.abs() >= FRAC_PI_2 || k0 <= 0.0 {
            return Err(Error::InvalidProjection);
        }
        let p = LambertConic::tangent_raw(ellipsoid, lambda0, phi0, k0, x0, y0);
        LambertConic::from_constants(p.e, p.n, p.c, p.lambda_c, p.xs, p.ys)
    }

    /// ALG0019 for parameters already checked (or constant, as in the presets).
    pub(crate) fn tangent_raw(
        ellipsoid: &Ellipsoid,
        lambda0: f64,
        phi0: f64,
        k0: f64,
        x0: f64,
        y0: f64,
    ) -> Self {
        let e = ellipsoid.e();
        let n = libm::sin(phi0);
        let r0 = k0 * ellipsoid.prime_vertical_radius(phi0) / libm::tan(phi0);
        let c = r0 * libm::exp(n * isometric_latitude_raw(phi0, e));
        LambertConic {
            e,
            n,
            c,
            lambda_c: lambda0,
            xs: x0,
            ys: y0 + r0,
        }
    }

    /// Exponent of the projection n.
    pub fn n(&self) -> f64 {
        self.n
    }

    /// Constant of the projection c, metres.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Longitude of the central meridian λc, radians.
    pub fn lambda_c(&self) -> f64 {
        self.lambda_c
    }

    /// Projected coordinates of the pole (Xs, Ys), metres.
    pub fn pole(&self) -> Projected {
        Projected {
            x: self.xs,
            y: self.ys,
        }
    }

    /// Projects a latitude and longitude (radians, on the projection's ellipsoid and
    /// prime meridian) to map coordinates (IGN ALG0003).
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::LatitudeOutOfRange`] for |φ| ≥ 90° (a pole maps to
    /// the apex or to infinity).
    pub fn forward(&self, latitude: f64, longitude: f64) -> Result<Projected, Error> {
        finite(&[latitude, longitude])?;
        let l = isometric_latitude(latitude, self.e)?;
        let r = self.c * libm::exp(-self.n * l);
        let gamma = self.n * wrap_pi(longitude - self.lambda_c);
        let (s, c) = libm::sincos(gamma);
        let p = Projected {
            x: self.xs + r * s,
            y: self.ys - r * c,
        };
        finite(&[p.x, p.y]).map_err(|_| Error::OutsideProjectionDomain)?;
        Ok(p)
    }

    /// Latitude and longitude (radians) of map coordinates (IGN ALG0004), the latitude
    /// converged to 1e-14 rad.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::OutsideProjectionDomain`] at the apex or for points
    /// that map to no latitude, [`Error::NotConverged`].
    pub fn inverse(&self, p: &Projected) -> Result<(f64, f64), Error> {
        finite(&[p.x, p.y])?;
        let dx = p.x - self.xs;
        let dy = self.ys - p.y;
        let sign = if self.n > 0.0 { 1.0 } else { -1.0 };
        let r = libm::hypot(dx, dy);
        if r == 0.0 || !r.is_finite() {
            return Err(Error::OutsideProjectionDomain);
        }
        let gamma = libm::atan2(sign * dx, sign * dy);
        let longitude = self.lambda_c + gamma / self.n;
        let l = -libm::log(r / self.c.abs()) / self.n;
        if !l.is_finite() {
            return Err(Error::OutsideProjectionDomain);
        }
        let latitude = latitude_from_isometric(l, self.e, LATITUDE_TOLERANCE)?;
        if latitude.abs() >= FRAC_PI_2 {
            return Err(Error::OutsideProjectionDomain);
        }
        Ok((latitude, longitude))
    }
}
