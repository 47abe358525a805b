//! A framed sentence split into talker, type and fields, and the GST (pseudorange error
//! statistics) and HDT (true heading) parsers.

use crate::fields::{BadFields, Fields};

/// Why a sentence's fields could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ParseError {
    /// Not `$` + 5-character tag + fields + `*hh` (or `$P` + proprietary tag).
    Malformed,
    /// Another sentence type than the parser's.
    WrongType,
}

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParseError::Malformed => write!(f, "not an NMEA sentence"),
            ParseError::WrongType => write!(f, "another sentence type"),
        }
    }
}

impl core::error::Error for ParseError {}

/// A sentence from the framer (checksum already verified): `$` + talker + type, fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sentence<'a> {
    /// Two-letter talker (`GP`, `GN`, `GB`, …), or `P` + manufacturer for proprietary ones.
    pub talker: &'a str,
    /// Sentence type (`GGA`, `GST`, …; for proprietary sentences the rest of the tag).
    pub kind: &'a str,
    /// The fields after the tag, comma-separated, without the checksum.
    pub body: &'a str,
}

impl<'a> Sentence<'a> {
    /// Splits a framed sentence (`$GPHDT,274.07,T*03`).
    ///
    /// # Errors
    /// [`ParseError::Malformed`].
    pub fn split(line: &'a str) -> Result<Self, ParseError> {
        let inner = line
            .strip_prefix('$')
            .or_else(|| line.strip_prefix('!'))
            .ok_or(ParseError::Malformed)?;
        let star = inner.rfind('*').ok_or(ParseError::Malformed)?;
        let inner = &inner[..star];
        let (tag, body) = inner.split_once(',').unwrap_or((inner, ""));
        if !tag.is_ascii() || tag.len() < 3 {
            return Err(ParseError::Malformed);
        }
        let (talker, kind) = if tag.starts_with('P') {
            tag.split_at(1.min(tag.len()))
        } else if tag.len() == 5 {
            tag.split_at(2)
        } else {
            return Err(ParseError::Malformed);
        };
        Ok(Sentence { talker, kind, body })
    }

    /// Field `i` (from 1), `None` past the end.
    pub fn field(&self, i: usize) -> Option<&'a str> {
        self.body.split(',').nth(i.checked_sub(1)?)
    }
}

/// GST: pseudorange error statistics (1σ, metres; orientation in degrees from true north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gst {
    /// UTC time of the associated fix, seconds since midnight.
    pub time_s: Option<f64>,
    /// RMS of the range residuals (receivers disagree on what it means: do not use).
    pub rms: Option<f64>,
    /// σ of the error ellipse's semi-major axis.
    pub major: Option<f64>,
    /// σ of the semi-minor axis.
    pub minor: Option<f64>,
    /// Orientation of the semi-major axis, degrees clockwise from true north.
    pub orientation_deg: Option<f64>,
    /// σ of latitude, metres.
    pub lat: Option<f64>,
    /// σ of longitude, metres.
    pub lon: Option<f64>,
    /// σ of altitude, metres.
    pub alt: Option<f64>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Largest σ accepted, m: beyond it a receiver reports no fix, not a statistic.
const SIGMA_MAX_M: f64 = 1e5;

/// Parses a GST sentence. A σ that is negative or over 100 km (the RMS: 10⁹) is a bad field (`None`,
/// named in `bad`); a σ of 0 is kept as sent (a fix does not take a zero covariance).
///
/// ```
/// use relais_nmea::{parse_gst, Sentence};
/// let s = Sentence::split("$GPGST,172814.0,0.006,0.023,0.020,273.6,0.023,0.020,0.031*6A")?;
/// let g = parse_gst(&s)?;
/// assert_eq!((g.lat, g.lon, g.alt), (Some(0.023), Some(0.020), Some(0.031)));
/// # Ok::<(), relais_nmea::ParseError>(())
/// ```
///
/// # Errors
/// [`ParseError::WrongType`].
pub fn parse_gst(s: &Sentence<'_>) -> Result<Gst, ParseError> {
    if s.kind != "GST" {
        return Err(ParseError::WrongType);
    }
    let mut f = Fields::new(s.body);
    Ok(Gst {
        time_s: f.time(1),
        rms: f.real(2, 0.0, 1e9),
        major: f.real(3, 0.0, SIGMA_MAX_M),
        minor: f.real(4, 0.0, SIGMA_MAX_M),
        orientation_deg: f.real(5, -360.0, 360.0),
        lat: f.real(6, 0.0, SIGMA_MAX_M),
        lon: f.real(7, 0.0, SIGMA_MAX_M),
        alt: f.real(8, 0.0, SIGMA_MAX_M),
        bad: f.bad,
    })
}

/// HDT: true heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hdt {
    /// Heading, degrees from true north (`None` when the receiver has none).
    pub heading_deg: Option<f64>,
    /// Fields present but malformed or out of range.
    pub bad: BadFields,
}

/// Parses an HDT sentence (`$GPHDT,274.07,T*03`); a heading outside 0–360° or a second
/// field other than `T` is a bad field.
///
/// # Errors
/// [`ParseError::WrongType`].
pub fn parse_hdt(s: &Sentence<'_>) -> Result<Hdt, ParseError> {
    if s.kind != "HDT" {
        return Err(ParseError::WrongType);
    }
    let mut f = Fields::new(s.body);
    let heading_deg = f.real(1, 0.0, 360.0);
    f.letter(2, b"T");
    Ok(Hdt {
        heading_deg,
        bad: f.bad,
    })
}
