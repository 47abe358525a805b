use core::fmt;

/// Everything that can go wrong in a coordinate conversion.
///
/// Every public function of this crate validates its input and returns one of these
/// instead of a NaN or a panic.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// An input coordinate or parameter is NaN or infinite.
    NonFinite,
    /// A latitude outside [−90°, +90°] (the value is in degrees).
    LatitudeOutOfRange {
        /// The rejected latitude, degrees.
        latitude_deg: f64,
    },
    /// A point outside the area where a projection is defined (degrees, on the datum of
    /// the projection's users: WGS84 for the presets).
    OutsideArea {
        /// Latitude of the rejected point, degrees.
        latitude_deg: f64,
        /// Longitude of the rejected point, degrees.
        longitude_deg: f64,
    },
    /// A point the conic projection cannot represent (its apex pole, or a projected point
    /// that maps to no latitude).
    OutsideProjectionDomain,
    /// An iterative solution (inverse isometric latitude, ECEF → geodetic) did not reach
    /// its tolerance within its iteration cap.
    NotConverged,
    /// A Cartesian point so close to the Earth's centre that its geodetic coordinates are
    /// undefined.
    NearEarthCentre,
    /// Invalid ellipsoid parameters (semi-major axis not positive, flattening outside [0, 1)).
    InvalidEllipsoid,
    /// Invalid projection parameters (standard parallels on both sides of the equator,
    /// equal to ±90°, scale factor not positive…).
    InvalidProjection,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite => write!(f, "coordinate or parameter is NaN or infinite"),
            Error::LatitudeOutOfRange { latitude_deg } => {
                write!(f, "latitude {latitude_deg}° is outside [-90°, 90°]")
            }
            Error::OutsideArea {
                latitude_deg,
                longitude_deg,
            } => write!(
                f,
                "point ({latitude_deg}°, {longitude_deg}°) is outside the projection's area of use"
            ),
            Error::OutsideProjectionDomain => {
                write!(
                    f,
                    "point is outside the mathematical domain of the projection"
                )
            }
            Error::NotConverged => write!(f, "iterative solution did not converge"),
            Error::NearEarthCentre => {
                write!(
                    f,
                    "point too close to the Earth's centre for geodetic coordinates"
                )
            }
            Error::InvalidEllipsoid => write!(f, "invalid ellipsoid parameters"),
            Error::InvalidProjection => write!(f, "invalid projection parameters"),
        }
    }
}

impl core::error::Error for Error {}
