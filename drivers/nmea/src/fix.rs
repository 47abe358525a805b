//! One `GpsFix` per position epoch from the decoded sentences of a receiver, whatever
//! sentences carry it: an epoch is the run of sentences with one time of day (GGA, RMC,
//! GLL, GNS, GST and ZDA carry it; GSA, VTG, GSV and HDT join the epoch they arrive in).
//! Position and heights from GGA, else GNS, else a valid RMC, else a valid GLL; date from
//! RMC or ZDA; DOPs from GSA (HDOP from GGA or GNS first); the horizontal covariance from
//! GST — σlat / σlon first, the ellipse when all its fields are present, positive σ only —
//! or from HDOP when the receiver sends no usable GST.

use crate::decode::Decoded;

/// Where a fix's horizontal covariance came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CovarianceSource {
    /// GST σlat and σlon.
    GstSigmas,
    /// GST error ellipse (a, b, orientation).
    GstEllipse,
    /// HDOP × the user equivalent range error.
    Hdop,
}

/// A position fix of one epoch, ready for `geodesy` (WGS84 degrees, metres).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpsFix {
    /// UTC time of day, seconds.
    pub time_s: Option<f64>,
    /// UTC date (year, month, day) from RMC or ZDA.
    pub date: Option<(u16, u8, u8)>,
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// Altitude above mean sea level, metres.
    pub alt_msl: Option<f64>,
    /// Height above the WGS84 ellipsoid (MSL + geoid separation), metres.
    pub alt_ellipsoid: Option<f64>,
    /// Fix quality as GGA codes (0 none, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, …),
    /// from GGA, else the GNS or FAA mode letters.
    pub quality: Option<u8>,
    /// Satellites used.
    pub satellites: Option<u8>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Position dilution of precision.
    pub pdop: Option<f64>,
    /// Vertical dilution of precision.
    pub vdop: Option<f64>,
    /// Horizontal covariance [[σN², σNE], [σNE, σE²]], m².
    pub covariance_ne: Option<[[f64; 2]; 2]>,
    /// Where the covariance came from.
    pub covariance_source: Option<CovarianceSource>,
    /// 1σ altitude error from GST, metres.
    pub sigma_alt: Option<f64>,
    /// Speed over ground (the receiver's Doppler velocity), m/s, from a valid RMC or VTG.
    pub speed_m_s: Option<f64>,
    /// Course over ground, degrees clockwise from true north, from a valid RMC or VTG
    /// (receivers leave it empty when they do not move).
    pub course_deg: Option<f64>,
}

/// Metres per second in a knot.
const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// Which sentence gave the epoch's position (higher wins).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
enum Rank {
    #[default]
    None,
    Gll,
    Rmc,
    Gns,
    Gga,
}

/// Collects sentences into fixes: a sentence with another time of day than the current
/// epoch's closes it; an epoch with a position gives a fix.
#[derive(Debug, Clone)]
pub struct FixAssembler {
    current: GpsFix,
    rank: Rank,
    gst: Option<crate::Gst>,
    /// User equivalent range error for the HDOP fallback, metres (default 5).
    pub uere_m: f64,
}

impl Default for FixAssembler {
    fn default() -> Self {
        FixAssembler {
            current: GpsFix::default(),
            rank: Rank::None,
            gst: None,
            uere_m: 5.0,
        }
    }
}

/// A position, its heights, quality and satellites from one sentence.
struct Position {
    rank: Rank,
    lat: f64,
    lon: f64,
    alt_msl: Option<f64>,
    geoid_sep: Option<f64>,
    quality: Option<u8>,
    satellites: Option<u8>,
    hdop: Option<f64>,
}

/// The GGA quality an FAA mode letter stands for.
fn mode_quality(m: Option<u8>) -> Option<u8> {
    m.and_then(crate::sentences::mode_as_quality)
}

/// The position a sentence gives, if it gives a usable one (a GGA or GNS of quality 0,
/// an RMC or GLL of status V, is no fix).
fn position(d: &Decoded) -> Option<Position> {
    let p = match d {
        Decoded::Gga(g) if g.quality != Some(0) => Position {
            rank: Rank::Gga,
            lat: g.lat?,
            lon: g.lon?,
            alt_msl: g.alt_msl,
            geoid_sep: g.geoid_sep,
            quality: g.quality,
            satellites: g.satellites,
            hdop: g.hdop,
        },
        Decoded::Gns(g) if g.quality != Some(0) => Position {
            rank: Rank::Gns,
            lat: g.lat?,
            lon: g.lon?,
            alt_msl: g.alt_msl,
            geoid_sep: g.geoid_sep,
            quality: g.quality,
            satellites: g.satellites,
            hdop: g.hdop,
        },
        Decoded::Rmc(r) if r.status != Some(b'V') && mode_quality(r.mode) != Some(0) => Position {
            rank: Rank::Rmc,
            lat: r.lat?,
            lon: r.lon?,
            alt_msl: None,
            geoid_sep: None,
            quality: mode_quality(r.mode),
            satellites: None,
            hdop: None,
        },
        Decoded::Gll(g) if g.status != Some(b'V') && mode_quality(g.mode) != Some(0) => Position {
            rank: Rank::Gll,
            lat: g.lat?,
            lon: g.lon?,
            alt_msl: None,
            geoid_sep: None,
            quality: mode_quality(g.mode),
            satellites: None,
            hdop: None,
        },
        _ => return None,
    };
    Some(p)
}

impl FixAssembler {
    /// An assembler with the default UERE.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one decoded sentence; returns the previous epoch's fix when this sentence
    /// opens a new epoch and the previous one had a position.
    pub fn push(&mut self, d: &Decoded) -> Option<GpsFix> {
        let mut out = None;
        if let Some(t) = d.time_s() {
            if self
                .current
                .time_s
                .is_some_and(|cur| (t - cur).abs() > 1e-3)
            {
                out = self.take();
            }
            self.current.time_s = Some(t);
        }
        if let Some(p) = position(d).filter(|p| p.rank > self.rank) {
            let c = &mut self.current;
            self.rank = p.rank;
            c.lat = Some(p.lat);
            c.lon = Some(p.lon);
            c.alt_msl = p.alt_msl.or(c.alt_msl);
            c.alt_ellipsoid = p
                .alt_msl
                .zip(p.geoid_sep)
                .map(|(m, s)| m + s)
                .or(c.alt_ellipsoid);
            c.quality = p.quality.or(c.quality);
            c.satellites = p.satellites.or(c.satellites);
            c.hdop = p.hdop.or(c.hdop);
        }
        match d {
            Decoded::Rmc(r) => {
                let c = &mut self.current;
                c.date = c.date.or(r.date);
                if r.status == Some(b'A') && mode_quality(r.mode) != Some(0) {
                    c.speed_m_s = c.speed_m_s.or(r.speed_knots.map(|k| k * KNOT_M_S));
                    c.course_deg = c.course_deg.or(r.course_deg);
                }
            }
            Decoded::Vtg(v) if mode_quality(v.mode) != Some(0) => {
                let c = &mut self.current;
                let speed = v
                    .speed_knots
                    .map(|k| k * KNOT_M_S)
                    .or(v.speed_kmh.map(|k| k / 3.6));
                c.speed_m_s = c.speed_m_s.or(speed);
                c.course_deg = c.course_deg.or(v.course_true_deg);
            }
            Decoded::Zda(z) => self.current.date = z.date.or(self.current.date),
            Decoded::Gsa(g) => {
                let c = &mut self.current;
                c.pdop = c.pdop.or(g.pdop);
                c.hdop = c.hdop.or(g.hdop);
                c.vdop = c.vdop.or(g.vdop);
            }
            Decoded::Gst(g) => self.gst = Some(*g),
            _ => {}
        }
        out
    }

    /// The last epoch's fix, at the end of the stream.
    pub fn finish(&mut self) -> Option<GpsFix> {
        self.take()
    }

    /// Closes the current epoch: its fix when it had a position.
    fn take(&mut self) -> Option<GpsFix> {
        let mut fix = core::mem::take(&mut self.current);
        let gst = self.gst.take();
        let had_position = core::mem::take(&mut self.rank) != Rank::None;
        if !had_position {
            return None;
        }
        let positive = |v: Option<f64>| v.filter(|x| *x > 0.0);
        if let Some(g) = gst {
            fix.sigma_alt = positive(g.alt);
            if let (Some(sn), Some(se)) = (positive(g.lat), positive(g.lon)) {
                fix.covariance_ne = Some([[sn * sn, 0.0], [0.0, se * se]]);
                fix.covariance_source = Some(CovarianceSource::GstSigmas);
            } else if let (Some(a), Some(b), Some(t)) =
                (positive(g.major), positive(g.minor), g.orientation_deg)
            {
                let (s, c) = (libm::sin(t.to_radians()), libm::cos(t.to_radians()));
                let nn = a * a * c * c + b * b * s * s;
                let ee = a * a * s * s + b * b * c * c;
                let ne = (a * a - b * b) * s * c;
                fix.covariance_ne = Some([[nn, ne], [ne, ee]]);
                fix.covariance_source = Some(CovarianceSource::GstEllipse);
            }
        }
        if fix.covariance_ne.is_none() {
            if let Some(h) = fix.hdop.filter(|h| h.is_finite() && *h > 0.0) {
                let v = 0.5 * (h * self.uere_m) * (h * self.uere_m);
                fix.covariance_ne = Some([[v, 0.0], [0.0, v]]);
                fix.covariance_source = Some(CovarianceSource::Hdop);
            }
        }
        Some(fix)
    }
}
