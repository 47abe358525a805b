//! A 2-D rigid map from projected grid coordinates to a local horizontal frame.

/// p_local = R(angle) (p_grid − origin) + t: grid coordinates (Lambert easting, northing,
/// metres) to a local frame's (x, y) in metres — the GPS ↔ model registration of SPEC §4.
/// The origin is subtracted first so the rotation works on small numbers.
///
/// ```
/// use relais_geodesy::GridToLocal;
/// let g = GridToLocal { origin: [658_000.0, 6_836_000.0], angle_deg: 90.0, t: [1.0, 2.0] };
/// let [x, y] = g.apply(658_003.0, 6_836_004.0);
/// assert!((x - -3.0).abs() < 1e-9 && (y - 5.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GridToLocal {
    /// Grid point subtracted first (easting, northing), m.
    pub origin: [f64; 2],
    /// Rotation angle, degrees (counter-clockwise from grid east to local x).
    pub angle_deg: f64,
    /// Translation, m.
    pub t: [f64; 2],
}

impl GridToLocal {
    fn sin_cos(&self) -> (f64, f64) {
        let a = self.angle_deg.to_radians();
        (libm::sin(a), libm::cos(a))
    }

    /// Local (x, y) of a grid point.
    pub fn apply(&self, easting: f64, northing: f64) -> [f64; 2] {
        let (s, c) = self.sin_cos();
        let (x, y) = (easting - self.origin[0], northing - self.origin[1]);
        [c * x - s * y + self.t[0], s * x + c * y + self.t[1]]
    }

    /// A vector given in grid axes (east, north), in local axes: R v (a velocity, a
    /// displacement; no translation).
    pub fn rotate(&self, v: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1]]
    }

    /// A covariance given in grid axes (east, north), in local axes: R C Rᵀ.
    pub fn rotate_covariance(&self, c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
        let (s, co) = self.sin_cos();
        let r = [[co, -s], [s, co]];
        let mut rc = [[0.0; 2]; 2];
        let mut out = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                rc[i][j] = r[i][0] * c[0][j] + r[i][1] * c[1][j];
            }
        }
        for i in 0..2 {
            for j in 0..2 {
                out[i][j] = rc[i][0] * r[j][0] + rc[i][1] * r[j][1];
            }
        }
        out
    }
}
