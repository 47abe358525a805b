use crate::{Ecef, Ellipsoid, Error, Geodetic};

/// A three-parameter geocentric translation from a datum to WGS84, metres:
/// `X_wgs84 = X_datum + (tx, ty, tz)` (PROJ's `+towgs84=tx,ty,tz`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HelmertShift {
    /// Translation along ECEF X, metres.
    pub tx: f64,
    /// Translation along ECEF Y, metres.
    pub ty: f64,
    /// Translation along ECEF Z, metres.
    pub tz: f64,
}

impl HelmertShift {
    /// No shift: the datum is taken as WGS84 (RGF93 ≡ WGS84, as PROJ does).
    pub const NONE: HelmertShift = HelmertShift {
        tx: 0.0,
        ty: 0.0,
        tz: 0.0,
    };

    /// NTF → WGS84 with IGN's published translation (−168, −60, +320) m: EPSG:1193,
    /// PROJ's default route for NTF, about 2 m accurate. IGN's grid GR3DF97A differs from
    /// this route by 1.7 m on average and up to 4 m over France.
    pub const NTF_TO_WGS84: HelmertShift = HelmertShift {
        tx: -168.0,
        ty: -60.0,
        tz: 320.0,
    };
}

/// A geodetic datum: an ellipsoid, the longitude of its prime meridian east of Greenwich
/// (radians) and its shift to WGS84.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Datum {
    /// The datum's ellipsoid.
    pub ellipsoid: Ellipsoid,
    /// Prime meridian, radians east of Greenwich (Paris: 2°20′14.025″ = 2.5969213 grad).
    pub prime_meridian: f64,
    /// Translation from this datum to WGS84.
    pub to_wgs84: HelmertShift,
}

impl Datum {
    /// WGS84 itself.
    pub const WGS84: Datum = Datum {
        ellipsoid: Ellipsoid::WGS84,
        prime_meridian: 0.0,
        to_wgs84: HelmertShift::NONE,
    };

    /// RGF93 (GRS80, Greenwich), taken as identical to WGS84 as PROJ does.
    pub const RGF93: Datum = Datum {
        ellipsoid: Ellipsoid::GRS80,
        prime_meridian: 0.0,
        to_wgs84: HelmertShift::NONE,
    };

    /// NTF (Clarke 1880 IGN, Paris meridian), with the EPSG:1193 shift to WGS84.
    pub const NTF_PARIS: Datum = Datum {
        ellipsoid: Ellipsoid::CLARKE_1880_IGN,
        prime_meridian: 2.596_921_296_296_3 * core::f64::consts::PI / 200.0,
        to_wgs84: HelmertShift::NTF_TO_WGS84,
    };

    fn is_wgs84_geometry(&self) -> bool {
        self.to_wgs84 == HelmertShift::NONE && self.ellipsoid.a() == Ellipsoid::WGS84.a()
    }

    /// Converts WGS84 geodetic coordinates to this datum; the longitude returned is
    /// measured from this datum's prime meridian.
    ///
    /// With no shift and an ellipsoid of WGS84's size (RGF93), latitude and longitude pass
    /// through unchanged, as in PROJ.
    ///
    /// # Errors
    /// Input validation of [`Geodetic::new`]; errors of [`Ecef::to_geodetic`].
    pub fn from_wgs84(&self, p: &Geodetic) -> Result<Geodetic, Error> {
        p.validate()?;
        let on_datum = if self.is_wgs84_geometry() {
            *p
        } else {
            let w = Ecef::from_geodetic(&Ellipsoid::WGS84, p)?;
            let d = Ecef {
                x: w.x - self.to_wgs84.tx,
                y: w.y - self.to_wgs84.ty,
                z: w.z - self.to_wgs84.tz,
            };
            d.to_geodetic(&self.ellipsoid)?
        };
        Ok(Geodetic {
            longitude: on_datum.longitude - self.prime_meridian,
            ..on_datum
        })
    }

    /// Converts geodetic coordinates on this datum (longitude from its prime meridian) to
    /// WGS84.
    ///
    /// # Errors
    /// As [`Datum::from_wgs84`].
    pub fn to_wgs84(&self, p: &Geodetic) -> Result<Geodetic, Error> {
        p.validate()?;
        let greenwich = Geodetic {
            longitude: p.longitude + self.prime_meridian,
            ..*p
        };
        if self.is_wgs84_geometry() {
            return Ok(greenwich);
        }
        let d = Ecef::from_geodetic(&self.ellipsoid, &greenwich)?;
        let w = Ecef {
            x: d.x + self.to_wgs84.tx,
            y: d.y + self.to_wgs84.ty,
            z: d.z + self.to_wgs84.tz,
        };
        w.to_geodetic(&Ellipsoid::WGS84)
    }
}
