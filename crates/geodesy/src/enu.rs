use crate::{Ecef, Ellipsoid, Error, Geodetic};

/// Local East-North-Up coordinates at an origin, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enu {
    /// East, metres.
    pub east: f64,
    /// North, metres.
    pub north: f64,
    /// Up (along the ellipsoid normal at the origin), metres.
    pub up: f64,
}

/// A local tangent-plane frame (ENU) at a geodetic origin.
///
/// Uses the exact ECEF-difference formula, `enu = R (ecef(p) − ecef(origin))`, so it stays
/// exact hundreds of kilometres from the origin (the plane is tangent at the origin only,
/// so "up" far away is not the local vertical there). This is PROJ's `topocentric`
/// conversion.
///
/// ```
/// use relais_geodesy::{Ellipsoid, Geodetic, LocalFrame};
/// let origin = Geodetic::from_degrees(48.6244, 2.4444, 80.0)?; // Évry
/// let frame = LocalFrame::new(Ellipsoid::WGS84, origin)?;
/// let p = Geodetic::from_degrees(48.6254, 2.4444, 80.0)?;
/// let enu = frame.to_enu(&p)?;
/// assert!((enu.north - 111.2).abs() < 0.1 && enu.east.abs() < 1e-6);
/// # Ok::<(), relais_geodesy::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    ellipsoid: Ellipsoid,
    origin: Geodetic,
    origin_ecef: Ecef,
    /// Rows: east, north, up unit vectors in ECEF.
    r_enu_ecef: [[f64; 3]; 3],
}

impl LocalFrame {
    /// The ENU frame at `origin` on `ellipsoid`.
    ///
    /// # Errors
    /// Input validation of [`Geodetic::new`].
    pub fn new(ellipsoid: Ellipsoid, origin: Geodetic) -> Result<Self, Error> {
        let origin_ecef = Ecef::from_geodetic(&ellipsoid, &origin)?;
        let (sp, cp) = libm::sincos(origin.latitude);
        let (sl, cl) = libm::sincos(origin.longitude);
        Ok(LocalFrame {
            ellipsoid,
            origin,
            origin_ecef,
            r_enu_ecef: [
                [-sl, cl, 0.0],
                [-sp * cl, -sp * sl, cp],
                [cp * cl, cp * sl, sp],
            ],
        })
    }

    /// The frame's origin.
    pub fn origin(&self) -> Geodetic {
        self.origin
    }

    /// ENU coordinates of an ECEF point.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or infinite input.
    pub fn ecef_to_enu(&self, p: &Ecef) -> Result<Enu, Error> {
        if !p.x.is_finite() || !p.y.is_finite() || !p.z.is_finite() {
            return Err(Error::NonFinite);
        }
        let d = [
            p.x - self.origin_ecef.x,
            p.y - self.origin_ecef.y,
            p.z - self.origin_ecef.z,
        ];
        let r = &self.r_enu_ecef;
        let row = |i: usize| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2];
        Ok(Enu {
            east: row(0),
            north: row(1),
            up: row(2),
        })
    }

    /// ECEF coordinates of an ENU point.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or infinite input.
    pub fn enu_to_ecef(&self, p: &Enu) -> Result<Ecef, Error> {
        if !p.east.is_finite() || !p.north.is_finite() || !p.up.is_finite() {
            return Err(Error::NonFinite);
        }
        let r = &self.r_enu_ecef;
        let v = [p.east, p.north, p.up];
        let col = |j: usize| r[0][j] * v[0] + r[1][j] * v[1] + r[2][j] * v[2];
        Ok(Ecef {
            x: self.origin_ecef.x + col(0),
            y: self.origin_ecef.y + col(1),
            z: self.origin_ecef.z + col(2),
        })
    }

    /// ENU coordinates of a geodetic point (same ellipsoid as the frame).
    ///
    /// # Errors
    /// Input validation of [`Geodetic::new`].
    pub fn to_enu(&self, p: &Geodetic) -> Result<Enu, Error> {
        self.ecef_to_enu(&Ecef::from_geodetic(&self.ellipsoid, p)?)
    }

    /// Geodetic coordinates of an ENU point.
    ///
    /// # Errors
    /// [`Error::NonFinite`], and those of [`Ecef::to_geodetic`].
    pub fn to_geodetic(&self, p: &Enu) -> Result<Geodetic, Error> {
        self.enu_to_ecef(p)?.to_geodetic(&self.ellipsoid)
    }
}
