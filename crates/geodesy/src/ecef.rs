use crate::{Ellipsoid, Error, Geodetic};

/// Earth-centred, Earth-fixed Cartesian coordinates, metres (X towards the prime meridian
/// on the equator, Z towards the north pole).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecef {
    /// X, metres.
    pub x: f64,
    /// Y, metres.
    pub y: f64,
    /// Z, metres.
    pub z: f64,
}

/// Points closer than this to the Earth's centre have no meaningful geodetic coordinates.
const MIN_RADIUS_M: f64 = 1.0;
/// Iteration cap of the ECEF → geodetic solution (it needs 2–4 near the surface).
const MAX_ITERATIONS: usize = 16;

impl Ecef {
    /// ECEF coordinates of a geodetic point on `ellipsoid` (IGN ALG0009).
    ///
    /// # Errors
    /// Input validation of [`Geodetic::new`].
    pub fn from_geodetic(ellipsoid: &Ellipsoid, p: &Geodetic) -> Result<Ecef, Error> {
        p.validate()?;
        let n = ellipsoid.prime_vertical_radius(p.latitude);
        let (sin_phi, cos_phi) = libm::sincos(p.latitude);
        let (sin_lam, cos_lam) = libm::sincos(p.longitude);
        Ok(Ecef {
            x: (n + p.height) * cos_phi * cos_lam,
            y: (n + p.height) * cos_phi * sin_lam,
            z: (n * (1.0 - ellipsoid.e2()) + p.height) * sin_phi,
        })
    }

    /// Geodetic coordinates of this point on `ellipsoid` (the role of IGN ALG0012),
    /// iterated until the latitude changes by less than 1e-15 rad.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::NearEarthCentre`] within 1 m of the centre,
    /// [`Error::NotConverged`] if the iteration fails (deep inside the Earth).
    pub fn to_geodetic(&self, ellipsoid: &Ellipsoid) -> Result<Geodetic, Error> {
        let Ecef { x, y, z } = *self;
        if !x.is_finite() || !y.is_finite() || !z.is_finite() {
            return Err(Error::NonFinite);
        }
        let p = libm::hypot(x, y);
        if libm::hypot(p, z) < MIN_RADIUS_M {
            return Err(Error::NearEarthCentre);
        }
        let a = ellipsoid.a();
        let e2 = ellipsoid.e2();
        let longitude = libm::atan2(y, x);
        // Start from the geocentric-to-geodetic guess and iterate the fixed point
        // φ = atan2(z, p (1 − e² N / (N + h))) with the height formula that stays
        // well conditioned at the poles: h = p cos φ + z sin φ − a² / N.
        let mut latitude = libm::atan2(z, p * (1.0 - e2));
        for _ in 0..MAX_ITERATIONS {
            let (s, c) = libm::sincos(latitude);
            let n = a / libm::sqrt(1.0 - e2 * s * s);
            let height = p * c + z * s - a * a / n;
            let denominator = n + height;
            if denominator <= 0.0 {
                return Err(Error::NotConverged);
            }
            let next = libm::atan2(z, p * (1.0 - e2 * n / denominator));
            let done = (next - latitude).abs() < 1e-15;
            latitude = next;
            if done {
                let (s, c) = libm::sincos(latitude);
                let n = a / libm::sqrt(1.0 - e2 * s * s);
                let height = p * c + z * s - a * a / n;
                return Geodetic::new(latitude, longitude, height).map_err(|_| Error::NotConverged);
            }
        }
        Err(Error::NotConverged)
    }
}
