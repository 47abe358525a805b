use crate::{Datum, Ellipsoid, Error, Geodetic, LambertConic, Projected};
use core::f64::consts::PI;

/// A latitude/longitude box (degrees, WGS84, Greenwich) where a projection is used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaOfUse {
    /// Southern bound, degrees.
    pub south_deg: f64,
    /// Northern bound, degrees.
    pub north_deg: f64,
    /// Western bound, degrees.
    pub west_deg: f64,
    /// Eastern bound, degrees.
    pub east_deg: f64,
}

impl AreaOfUse {
    /// Whether a WGS84 point lies in the box.
    pub fn contains(&self, p: &Geodetic) -> bool {
        let lat = p.latitude_deg();
        let lon = libm::remainder(p.longitude_deg(), 360.0);
        (self.south_deg..=self.north_deg).contains(&lat)
            && (self.west_deg..=self.east_deg).contains(&lon)
    }
}

/// A projected coordinate reference system: a datum, a Lambert conic on its ellipsoid and
/// the area where it is valid. Converts WGS84 geodetic coordinates (what a GPS gives) to
/// map metres and back.
///
/// ```
/// use relais_geodesy::{Geodetic, LambertProjection};
/// let l93 = LambertProjection::lambert93();
/// // The origin of Lambert-93: 46.5° N, 3° E → (700 000, 6 600 000) m.
/// let (p, _h) = l93.from_wgs84(&Geodetic::from_degrees(46.5, 3.0, 0.0)?)?;
/// assert!((p.x - 700_000.0).abs() < 1e-6 && (p.y - 6_600_000.0).abs() < 1e-6);
/// # Ok::<(), relais_geodesy::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LambertProjection {
    /// The datum of the projection.
    pub datum: Datum,
    /// The conic, with longitudes from the datum's prime meridian.
    pub conic: LambertConic,
    /// Where the projection may be used; points outside are rejected.
    pub area: AreaOfUse,
}

fn deg(d: f64) -> f64 {
    d * PI / 180.0
}

fn grad(g: f64) -> f64 {
    g * PI / 200.0
}

impl LambertProjection {
    /// Lambert-93 (EPSG:2154): RGF93 (taken as WGS84), GRS80, standard parallels 44° and
    /// 49° N, origin 46.5° N 3° E at (700 000, 6 600 000) m. Area of use: EPSG's box for
    /// France, 41.15–51.56° N, 9.86° W–10.38° E.
    pub fn lambert93() -> Self {
        let conic = LambertConic::secant_raw(
            &Ellipsoid::GRS80,
            deg(3.0),
            deg(46.5),
            deg(44.0),
            deg(49.0),
            700_000.0,
            6_600_000.0,
        );
        LambertProjection {
            datum: Datum::RGF93,
            conic,
            area: AreaOfUse {
                south_deg: 41.15,
                north_deg: 51.56,
                west_deg: -9.86,
                east_deg: 10.38,
            },
        }
    }

    /// Lambert II étendu (EPSG:27572): NTF (Clarke 1880 IGN, Paris meridian), tangent at
    /// 52 grad with scale factor 0.99987742, false origin (600 000, 2 200 000) m, reached
    /// from WGS84 by the EPSG:1193 translation (see [`crate::HelmertShift::NTF_TO_WGS84`]).
    /// Area of use: EPSG's box for mainland France, 42.33–51.14° N, 4.87° W–8.23° E.
    pub fn lambert2_etendu() -> Self {
        let conic = LambertConic::tangent_raw(
            &Ellipsoid::CLARKE_1880_IGN,
            0.0,
            grad(52.0),
            0.999_877_42,
            600_000.0,
            2_200_000.0,
        );
        LambertProjection {
            datum: Datum::NTF_PARIS,
            conic,
            area: AreaOfUse {
                south_deg: 42.33,
                north_deg: 51.14,
                west_deg: -4.87,
                east_deg: 8.23,
            },
        }
    }

    /// Map coordinates of a WGS84 point, with its ellipsoidal height on the projection's
    /// datum (metres; equal to the WGS84 height for Lambert-93, changed by the datum shift
    /// for Lambert II étendu).
    ///
    /// # Errors
    /// Input validation of [`Geodetic::new`]; [`Error::OutsideArea`] outside
    /// [`LambertProjection::area`].
    pub fn from_wgs84(&self, p: &Geodetic) -> Result<(Projected, f64), Error> {
        p.validate()?;
        if !self.area.contains(p) {
            return Err(Error::OutsideArea {
                latitude_deg: p.latitude_deg(),
                longitude_deg: p.longitude_deg(),
            });
        }
        let d = self.datum.from_wgs84(p)?;
        Ok((self.conic.forward(d.latitude, d.longitude)?, d.height))
    }

    /// The WGS84 point of map coordinates `p` and a height on the projection's datum.
    ///
    /// # Errors
    /// [`Error::NonFinite`], the errors of [`LambertConic::inverse`], and
    /// [`Error::OutsideArea`] when the point falls outside [`LambertProjection::area`].
    pub fn to_wgs84(&self, p: &Projected, height: f64) -> Result<Geodetic, Error> {
        if !height.is_finite() {
            return Err(Error::NonFinite);
        }
        let (latitude, longitude) = self.conic.inverse(p)?;
        let w = self
            .datum
            .to_wgs84(&Geodetic::new(latitude, longitude, height)?)?;
        if !self.area.contains(&w) {
            return Err(Error::OutsideArea {
                latitude_deg: w.latitude_deg(),
                longitude_deg: w.longitude_deg(),
            });
        }
        Ok(w)
    }
}
