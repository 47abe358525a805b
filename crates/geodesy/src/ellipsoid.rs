use crate::Error;

/// A reference ellipsoid of revolution, given by its semi-major axis `a` (metres) and its
/// flattening `f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    a: f64,
    f: f64,
    e2: f64,
}

impl Ellipsoid {
    /// WGS84 (EPSG:7030): a = 6 378 137 m, 1/f = 298.257223563.
    pub const WGS84: Ellipsoid = Ellipsoid::from_constants(6_378_137.0, 1.0 / 298.257_223_563);
    /// GRS80 (EPSG:7019), the ellipsoid of RGF93 and Lambert-93: 1/f = 298.257222101.
    pub const GRS80: Ellipsoid = Ellipsoid::from_constants(6_378_137.0, 1.0 / 298.257_222_101);
    /// Clarke 1880 (IGN) (EPSG:7011), the ellipsoid of NTF and Lambert II étendu:
    /// a = 6 378 249.2 m, b = 6 356 515.0 m.
    pub const CLARKE_1880_IGN: Ellipsoid =
        Ellipsoid::from_constants(6_378_249.2, 1.0 - 6_356_515.0 / 6_378_249.2);

    const fn from_constants(a: f64, f: f64) -> Self {
        Ellipsoid {
            a,
            f,
            e2: f * (2.0 - f),
        }
    }

    /// An ellipsoid from its semi-major axis (m) and flattening.
    ///
    /// # Errors
    /// [`Error::InvalidEllipsoid`] unless `a > 0` and `0 ≤ f < 1`, [`Error::NonFinite`] for
    /// NaN or infinite values.
    pub fn new(a: f64, f: f64) -> Result<Self, Error> {
        if !a.is_finite() || !f.is_finite() {
            return Err(Error::NonFinite);
        }
        if a <= 0.0 || !(0.0..1.0).contains(&f) {
            return Err(Error::InvalidEllipsoid);
        }
        Ok(Ellipsoid::from_constants(a, f))
    }

    /// An ellipsoid from its semi-major axis (m) and first eccentricity `e`, the form in
    /// which IGN's technical notes give them.
    ///
    /// # Errors
    /// As [`Ellipsoid::new`], with `0 ≤ e < 1`.
    pub fn from_eccentricity(a: f64, e: f64) -> Result<Self, Error> {
        if !e.is_finite() {
            return Err(Error::NonFinite);
        }
        if !(0.0..1.0).contains(&e) {
            return Err(Error::InvalidEllipsoid);
        }
        Ellipsoid::new(a, 1.0 - libm::sqrt(1.0 - e * e))
    }

    /// Semi-major axis, metres.
    pub fn a(&self) -> f64 {
        self.a
    }

    /// Semi-minor axis, metres.
    pub fn b(&self) -> f64 {
        self.a * (1.0 - self.f)
    }

    /// Flattening.
    pub fn f(&self) -> f64 {
        self.f
    }

    /// Square of the first eccentricity, e² = f (2 − f).
    pub fn e2(&self) -> f64 {
        self.e2
    }

    /// First eccentricity e.
    pub fn e(&self) -> f64 {
        libm::sqrt(self.e2)
    }

    /// Radius of curvature in the prime vertical ("grande normale", IGN ALG0021) at
    /// geodetic latitude `latitude` (radians): N = a / √(1 − e² sin² φ), metres.
    pub fn prime_vertical_radius(&self, latitude: f64) -> f64 {
        let s = libm::sin(latitude);
        self.a / libm::sqrt(1.0 - self.e2 * s * s)
    }
}
