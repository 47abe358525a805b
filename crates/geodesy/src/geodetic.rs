use crate::Error;

/// Geodetic coordinates on some ellipsoid: latitude and longitude in **radians**
/// (longitude east-positive, from the datum's prime meridian), ellipsoidal height in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Geodetic latitude φ, radians, in [−π/2, π/2].
    pub latitude: f64,
    /// Longitude λ, radians, east-positive.
    pub longitude: f64,
    /// Ellipsoidal height h, metres.
    pub height: f64,
}

impl Geodetic {
    /// Geodetic coordinates from radians and metres, validated.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or infinite inputs, [`Error::LatitudeOutOfRange`] for
    /// |φ| > π/2.
    pub fn new(latitude: f64, longitude: f64, height: f64) -> Result<Self, Error> {
        if !latitude.is_finite() || !longitude.is_finite() || !height.is_finite() {
            return Err(Error::NonFinite);
        }
        if latitude.abs() > core::f64::consts::FRAC_PI_2 {
            return Err(Error::LatitudeOutOfRange {
                latitude_deg: latitude.to_degrees(),
            });
        }
        Ok(Geodetic {
            latitude,
            longitude,
            height,
        })
    }

    /// Geodetic coordinates from degrees and metres, validated as [`Geodetic::new`].
    ///
    /// # Errors
    /// As [`Geodetic::new`].
    pub fn from_degrees(latitude_deg: f64, longitude_deg: f64, height: f64) -> Result<Self, Error> {
        if latitude_deg.is_finite() && latitude_deg.abs() > 90.0 {
            return Err(Error::LatitudeOutOfRange { latitude_deg });
        }
        let latitude = latitude_deg
            .to_radians()
            .clamp(-core::f64::consts::FRAC_PI_2, core::f64::consts::FRAC_PI_2);
        Geodetic::new(latitude, longitude_deg.to_radians(), height)
    }

    /// Latitude in degrees.
    pub fn latitude_deg(&self) -> f64 {
        self.latitude.to_degrees()
    }

    /// Longitude in degrees.
    pub fn longitude_deg(&self) -> f64 {
        self.longitude.to_degrees()
    }

    pub(crate) fn validate(&self) -> Result<(), Error> {
        Geodetic::new(self.latitude, self.longitude, self.height).map(|_| ())
    }
}
