//! One `GpsFix` per epoch from the decoded sentences of a receiver: position and heights
//! from GGA (RMC or GLL when there is no GGA), date from RMC, DOPs from GSA, and the
//! horizontal covariance from GST — σlat / σlon first, the ellipse only when all its
//! fields are present — or from HDOP when the receiver sends no GST.

use crate::decode::Decoded;
use nmea0183::ParseResult;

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
    /// UTC date (year, month, day) from RMC.
    pub date: Option<(u16, u8, u8)>,
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// Altitude above mean sea level, metres.
    pub alt_msl: Option<f64>,
    /// Height above the WGS84 ellipsoid (MSL + geoid separation), metres.
    pub alt_ellipsoid: Option<f64>,
    /// GGA fix quality (0 none, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, …).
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
}

/// Collects sentences into fixes: a sentence with another time of day than the current
/// epoch's closes it.
#[derive(Debug, Clone)]
pub struct FixAssembler {
    current: GpsFix,
    gst: Option<crate::Gst>,
    started: bool,
    /// User equivalent range error for the HDOP fallback, metres (default 5).
    pub uere_m: f64,
}

impl Default for FixAssembler {
    fn default() -> Self {
        FixAssembler {
            current: GpsFix::default(),
            gst: None,
            started: false,
            uere_m: 5.0,
        }
    }
}

fn quality_code(q: &nmea0183::GPSQuality) -> u8 {
    use nmea0183::GPSQuality::*;
    match q {
        NoFix => 0,
        GPS => 1,
        DGPS => 2,
        PPS => 3,
        RTK => 4,
        FRTK => 5,
        Estimated => 6,
        Manual => 7,
        Simulated => 8,
    }
}

fn seconds(t: &nmea0183::datetime::Time) -> f64 {
    f64::from(t.hours) * 3600.0 + f64::from(t.minutes) * 60.0 + decimal(t.seconds)
}

/// An f32 from `nmea0183` as the f64 of its shortest decimal form (218.1, not
/// 218.10000610351562): the receiver sent decimal digits, not binary ones. The decimal
/// with the fewest fraction digits (up to 9) that rounds to the same f32 — no float
/// formatting, which would cost a microcontroller 8 KiB of flash.
pub fn decimal(x: f32) -> f64 {
    let v = f64::from(x);
    if !v.is_finite() {
        return v;
    }
    let mut scale = 1.0f64;
    for _ in 0..=9 {
        let d = libm::round(v * scale) / scale;
        if d as f32 == x {
            return d;
        }
        scale *= 10.0;
    }
    v
}

impl FixAssembler {
    /// An assembler with the default UERE.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one decoded sentence; returns the previous epoch's fix when this sentence
    /// opens a new epoch.
    pub fn push(&mut self, d: &Decoded) -> Option<GpsFix> {
        let time = match d {
            Decoded::Standard {
                value: ParseResult::GGA(Some(g)),
                ..
            } => Some(seconds(&g.time)),
            Decoded::Standard {
                value: ParseResult::RMC(Some(r)),
                ..
            } => Some(seconds(&r.datetime.time)),
            Decoded::Gst(g) => g.time_s,
            _ => None,
        };
        let mut out = None;
        if let (Some(t), Some(cur)) = (time, self.current.time_s) {
            if (t - cur).abs() > 1e-3 {
                out = self.take();
            }
        }
        if let Some(t) = time {
            self.current.time_s = Some(t);
        }
        self.started = true;
        match d {
            Decoded::Standard {
                value: ParseResult::GGA(Some(g)),
                lat,
                lon,
            } => {
                self.current.lat = *lat;
                self.current.lon = *lon;
                self.current.quality = Some(quality_code(&g.gps_quality));
                self.current.satellites = Some(g.sat_in_use);
                self.current.hdop = Some(decimal(g.hdop));
                let msl = g.altitude.as_ref().map(|a| decimal(a.meters));
                self.current.alt_msl = msl;
                self.current.alt_ellipsoid =
                    msl.zip(g.geoidal_separation).map(|(m, s)| m + decimal(s));
            }
            Decoded::Standard {
                value: ParseResult::RMC(Some(r)),
                lat,
                lon,
            } => {
                let d = &r.datetime.date;
                self.current.date = Some((d.year, d.month, d.day));
                if self.current.lat.is_none() {
                    self.current.lat = *lat;
                    self.current.lon = *lon;
                }
            }
            Decoded::Standard {
                value: ParseResult::GSA(Some(g)),
                ..
            } => {
                self.current.pdop = Some(decimal(g.pdop));
                self.current.hdop = self.current.hdop.or(Some(decimal(g.hdop)));
                self.current.vdop = Some(decimal(g.vdop));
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

    fn take(&mut self) -> Option<GpsFix> {
        if !self.started {
            return None;
        }
        let mut fix = core::mem::take(&mut self.current);
        let gst = self.gst.take();
        self.started = false;
        if let Some(g) = gst {
            fix.sigma_alt = g.alt;
            if let (Some(sn), Some(se)) = (g.lat, g.lon) {
                fix.covariance_ne = Some([[sn * sn, 0.0], [0.0, se * se]]);
                fix.covariance_source = Some(CovarianceSource::GstSigmas);
            } else if let (Some(a), Some(b), Some(t)) = (g.major, g.minor, g.orientation_deg) {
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
