//! The typed sentences: GGA, RMC, GLL, GNS, GSA, VTG, ZDA and GSV, read field by field
//! (NMEA 0183 up to 4.11; fields a version lacks, or a receiver leaves empty, are `None`).
//! Ranges: latitude ±90°, longitude ±180°, minutes below 60; DOPs 0–99.99; altitudes and
//! geoid separations within ±100 km; speeds 0–10 000 knots; courses 0–360°.

use crate::fields::{BadFields, Fields};
use crate::sentence::Sentence;

const ALT_M: f64 = 1e5;
const DOP_MAX: f64 = 99.99;

/// GGA: the fix of an epoch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gga {
    /// UTC time of day, s.
    pub time_s: Option<f64>,
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// Fix quality (0 none, 1 GPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float, 6 estimated,
    /// 7 manual, 8 simulated).
    pub quality: Option<u8>,
    /// Satellites used.
    pub satellites: Option<u8>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Antenna altitude above mean sea level, m.
    pub alt_msl: Option<f64>,
    /// Geoid separation (ellipsoid above MSL), m.
    pub geoid_sep: Option<f64>,
    /// Age of the differential corrections, s.
    pub dgps_age_s: Option<f64>,
    /// Differential reference station.
    pub dgps_station: Option<u16>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a GGA.
pub fn parse_gga(s: Sentence<'_>) -> Gga {
    let mut f = Fields::new(s.body);
    Gga {
        time_s: f.time(1),
        lat: f.coordinate(2, 2),
        lon: f.coordinate(4, 3),
        quality: f.whole(6, 0, 9).map(|q| q as u8),
        satellites: f.whole(7, 0, 99).map(|n| n as u8),
        hdop: f.real(8, 0.0, DOP_MAX),
        alt_msl: f.real(9, -ALT_M, ALT_M),
        geoid_sep: f.real(11, -ALT_M, ALT_M),
        dgps_age_s: f.real(13, 0.0, 1e6),
        dgps_station: f.whole(14, 0, 4095).map(|n| n as u16),
        bad: f.bad,
    }
}

/// RMC: recommended minimum data.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rmc {
    /// UTC time of day, s.
    pub time_s: Option<f64>,
    /// `A` valid, `V` warning (no fix).
    pub status: Option<u8>,
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// Speed over ground, knots.
    pub speed_knots: Option<f64>,
    /// Course over ground, degrees from true north.
    pub course_deg: Option<f64>,
    /// UTC date (year, month, day).
    pub date: Option<(u16, u8, u8)>,
    /// Magnetic variation, degrees (east positive).
    pub magnetic_variation_deg: Option<f64>,
    /// FAA mode (NMEA 2.3): A, D, E, F, M, N, P, R, S.
    pub mode: Option<u8>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

const MODES: &[u8] = b"ADEFMNPRSV";

/// Reads an RMC.
pub fn parse_rmc(s: Sentence<'_>) -> Rmc {
    let mut f = Fields::new(s.body);
    let variation = f.real(10, 0.0, 180.0);
    let sign = match f.letter(11, b"EW") {
        Some(b'W') => -1.0,
        _ => 1.0,
    };
    Rmc {
        time_s: f.time(1),
        status: f.letter(2, b"AV"),
        lat: f.coordinate(3, 2),
        lon: f.coordinate(5, 3),
        speed_knots: f.real(7, 0.0, 1e4),
        course_deg: f.real(8, 0.0, 360.0),
        date: f.date_ddmmyy(9),
        magnetic_variation_deg: variation.map(|v| sign * v),
        mode: f.letter(12, MODES),
        bad: f.bad,
    }
}

/// GLL: geographic position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gll {
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// UTC time of day, s.
    pub time_s: Option<f64>,
    /// `A` valid, `V` invalid.
    pub status: Option<u8>,
    /// FAA mode (NMEA 2.3).
    pub mode: Option<u8>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a GLL.
pub fn parse_gll(s: Sentence<'_>) -> Gll {
    let mut f = Fields::new(s.body);
    Gll {
        lat: f.coordinate(1, 2),
        lon: f.coordinate(3, 3),
        time_s: f.time(5),
        status: f.letter(6, b"AV"),
        mode: f.letter(7, MODES),
        bad: f.bad,
    }
}

/// GNS: the fix of a multi-constellation receiver.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gns {
    /// UTC time of day, s.
    pub time_s: Option<f64>,
    /// Latitude, degrees north.
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    pub lon: Option<f64>,
    /// The best mode among the constellations' mode letters, as a GGA quality (N 0, A 1,
    /// D 2, P 3, R 4, F 5, E 6, M 7, S 8).
    pub quality: Option<u8>,
    /// Satellites used.
    pub satellites: Option<u8>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Antenna altitude above mean sea level, m.
    pub alt_msl: Option<f64>,
    /// Geoid separation, m.
    pub geoid_sep: Option<f64>,
    /// Age of the differential corrections, s.
    pub dgps_age_s: Option<f64>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// A FAA / GNS mode letter as a GGA quality, with its rank (higher is better).
fn mode_quality(c: u8) -> Option<(u8, u8)> {
    // (quality, rank): RTK fixed > float > precise > differential > autonomous > rest.
    Some(match c {
        b'R' => (4, 8),
        b'F' => (5, 7),
        b'P' => (3, 6),
        b'D' => (2, 5),
        b'A' => (1, 4),
        b'E' => (6, 3),
        b'M' => (7, 2),
        b'S' => (8, 1),
        b'N' | b'V' => (0, 0),
        _ => return None,
    })
}

/// The quality a FAA mode letter (RMC, GLL, VTG) stands for.
pub fn mode_as_quality(mode: u8) -> Option<u8> {
    mode_quality(mode).map(|(q, _)| q)
}

/// Reads a GNS.
pub fn parse_gns(s: Sentence<'_>) -> Gns {
    let mut f = Fields::new(s.body);
    let quality = f.text(6).and_then(|m| {
        let best = m
            .bytes()
            .map(mode_quality)
            .try_fold(None::<(u8, u8)>, |best, q| {
                let q = q?;
                Some(Some(match best {
                    Some(b) if b.1 >= q.1 => b,
                    _ => q,
                }))
            });
        match best {
            Some(b) => b.map(|(q, _)| q),
            None => {
                f.mark(6);
                None
            }
        }
    });
    Gns {
        time_s: f.time(1),
        lat: f.coordinate(2, 2),
        lon: f.coordinate(4, 3),
        quality,
        satellites: f.whole(7, 0, 99).map(|n| n as u8),
        hdop: f.real(8, 0.0, DOP_MAX),
        alt_msl: f.real(9, -ALT_M, ALT_M),
        geoid_sep: f.real(10, -ALT_M, ALT_M),
        dgps_age_s: f.real(11, 0.0, 1e6),
        bad: f.bad,
    }
}

/// GSA: DOPs and the satellites used.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gsa {
    /// `M` manual or `A` automatic 2D/3D.
    pub selection: Option<u8>,
    /// 1 no fix, 2 2D, 3 3D.
    pub fix_type: Option<u8>,
    /// Satellites used (PRNs), in the twelve slots.
    pub satellites: [Option<u16>; 12],
    /// Position dilution of precision.
    pub pdop: Option<f64>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Vertical dilution of precision.
    pub vdop: Option<f64>,
    /// GNSS system (NMEA 4.10: 1 GPS, 2 GLONASS, 3 Galileo, 4 BeiDou, 5 QZSS, 6 NavIC).
    pub system_id: Option<u8>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a GSA.
pub fn parse_gsa(s: Sentence<'_>) -> Gsa {
    let mut f = Fields::new(s.body);
    let mut satellites = [None; 12];
    for (k, slot) in satellites.iter_mut().enumerate() {
        *slot = f.whole(3 + k, 1, 999).map(|p| p as u16);
    }
    Gsa {
        selection: f.letter(1, b"MA"),
        fix_type: f.whole(2, 1, 3).map(|t| t as u8),
        satellites,
        pdop: f.real(15, 0.0, DOP_MAX),
        hdop: f.real(16, 0.0, DOP_MAX),
        vdop: f.real(17, 0.0, DOP_MAX),
        system_id: f.whole(18, 0, 15).map(|n| n as u8),
        bad: f.bad,
    }
}

/// VTG: course and speed over ground.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vtg {
    /// Course, degrees from true north.
    pub course_true_deg: Option<f64>,
    /// Course, degrees from magnetic north.
    pub course_magnetic_deg: Option<f64>,
    /// Speed, knots.
    pub speed_knots: Option<f64>,
    /// Speed, km/h.
    pub speed_kmh: Option<f64>,
    /// FAA mode (NMEA 2.3; absent from NMEA 2.0's VTG).
    pub mode: Option<u8>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a VTG: NMEA 2.0+ (`c,T,c,M,s,N,s,K[,mode]`) or the NMEA 1.5 form without the
/// unit letters (`c,c,s,s`).
pub fn parse_vtg(s: Sentence<'_>) -> Vtg {
    let mut f = Fields::new(s.body);
    let old = f
        .text(2)
        .is_some_and(|v| v.bytes().any(|b| b.is_ascii_digit()));
    let at = |new: usize, old_at: usize| if old { old_at } else { new };
    Vtg {
        course_true_deg: f.real(1, 0.0, 360.0),
        course_magnetic_deg: f.real(at(3, 2), 0.0, 360.0),
        speed_knots: f.real(at(5, 3), 0.0, 1e4),
        speed_kmh: f.real(at(7, 4), 0.0, 2e4),
        mode: if old { None } else { f.letter(9, MODES) },
        bad: f.bad,
    }
}

/// ZDA: UTC date and time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Zda {
    /// UTC time of day, s.
    pub time_s: Option<f64>,
    /// UTC date (year, month, day), when all three fields are there.
    pub date: Option<(u16, u8, u8)>,
    /// Local zone offset, minutes (east positive).
    pub zone_minutes: Option<i16>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a ZDA.
pub fn parse_zda(s: Sentence<'_>) -> Zda {
    let mut f = Fields::new(s.body);
    let time_s = f.time(1);
    let (d, m, y) = (f.whole(2, 1, 31), f.whole(3, 1, 12), f.whole(4, 1980, 2200));
    let date = match (y, m, d) {
        (Some(y), Some(m), Some(d)) => Some((y as u16, m as u8, d as u8)),
        _ => None,
    };
    let hours = f
        .text(5)
        .map(|h| h.parse::<i16>().ok().filter(|h| h.abs() <= 13));
    let minutes = f.whole(6, 0, 59).unwrap_or(0) as i16;
    let zone_minutes = match hours {
        Some(Some(h)) => Some(h * 60 + if h < 0 { -minutes } else { minutes }),
        Some(None) => {
            f.mark(5);
            None
        }
        None => None,
    };
    Zda {
        time_s,
        date,
        zone_minutes,
        bad: f.bad,
    }
}

/// One satellite of a GSV sentence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SatelliteInView {
    /// PRN or satellite number.
    pub prn: Option<u16>,
    /// Elevation, degrees.
    pub elevation_deg: Option<f64>,
    /// Azimuth, degrees from true north.
    pub azimuth_deg: Option<f64>,
    /// Signal-to-noise ratio, dB-Hz.
    pub snr_db: Option<f64>,
}

/// GSV: satellites in view (one of several sentences).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gsv {
    /// Sentences in the group.
    pub sentences: Option<u8>,
    /// This sentence's number in the group.
    pub number: Option<u8>,
    /// Satellites in view.
    pub in_view: Option<u8>,
    /// Up to four satellites.
    pub satellites: [Option<SatelliteInView>; 4],
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Reads a GSV.
pub fn parse_gsv(s: Sentence<'_>) -> Gsv {
    let mut f = Fields::new(s.body);
    let mut satellites = [None; 4];
    for (k, slot) in satellites.iter_mut().enumerate() {
        let at = 4 + 4 * k;
        let sat = SatelliteInView {
            prn: f.whole(at, 0, 999).map(|p| p as u16),
            elevation_deg: f.real(at + 1, -90.0, 90.0),
            azimuth_deg: f.real(at + 2, 0.0, 360.0),
            snr_db: f.real(at + 3, 0.0, 99.0),
        };
        if sat != SatelliteInView::default() {
            *slot = Some(sat);
        }
    }
    Gsv {
        sentences: f.whole(1, 1, 99).map(|n| n as u8),
        number: f.whole(2, 1, 99).map(|n| n as u8),
        in_view: f.whole(3, 0, 255).map(|n| n as u8),
        satellites,
        bad: f.bad,
    }
}
