//! A framed sentence split into talker, type and fields, and the parsers the `nmea0183`
//! crate lacks: GST (pseudorange error statistics) and HDT (true heading).

/// Why a sentence's fields could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ParseError {
    /// Not `$` + 5-character tag + fields + `*hh` (or `$P` + proprietary tag).
    Malformed,
    /// Another sentence type than the parser's.
    WrongType,
    /// A field is not a number (or not the letter) its position requires.
    BadField {
        /// Field position after the tag, from 1.
        index: usize,
    },
    /// Fewer fields than the sentence type has.
    MissingField {
        /// Field position after the tag, from 1.
        index: usize,
    },
}

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParseError::Malformed => write!(f, "not an NMEA sentence"),
            ParseError::WrongType => write!(f, "another sentence type"),
            ParseError::BadField { index } => write!(f, "field {index} is malformed"),
            ParseError::MissingField { index } => write!(f, "field {index} is missing"),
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

/// An optional number: empty → `None`.
fn number(s: &Sentence<'_>, i: usize) -> Result<Option<f64>, ParseError> {
    match s.field(i) {
        None => Err(ParseError::MissingField { index: i }),
        Some("") => Ok(None),
        Some(v) => v
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .map(Some)
            .ok_or(ParseError::BadField { index: i }),
    }
}

/// UTC time of day `hhmmss.ss` → seconds since midnight (60 accepted for leap seconds).
fn time_of_day(s: &Sentence<'_>, i: usize) -> Result<Option<f64>, ParseError> {
    let Some(v) = s.field(i) else {
        return Err(ParseError::MissingField { index: i });
    };
    if v.is_empty() {
        return Ok(None);
    }
    let bad = ParseError::BadField { index: i };
    if v.len() < 6 || !v.as_bytes()[..6].iter().all(u8::is_ascii_digit) {
        return Err(bad);
    }
    let h: f64 = v[0..2].parse().map_err(|_| bad)?;
    let m: f64 = v[2..4].parse().map_err(|_| bad)?;
    let sec: f64 = v[4..].parse().map_err(|_| bad)?;
    if h >= 24.0 || m >= 60.0 || !(0.0..61.0).contains(&sec) {
        return Err(bad);
    }
    Ok(Some(h * 3600.0 + m * 60.0 + sec))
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
}

/// Parses a GST sentence.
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
/// [`ParseError::WrongType`], [`ParseError::MissingField`], [`ParseError::BadField`].
pub fn parse_gst(s: &Sentence<'_>) -> Result<Gst, ParseError> {
    if s.kind != "GST" {
        return Err(ParseError::WrongType);
    }
    Ok(Gst {
        time_s: time_of_day(s, 1)?,
        rms: number(s, 2)?,
        major: number(s, 3)?,
        minor: number(s, 4)?,
        orientation_deg: number(s, 5)?,
        lat: number(s, 6)?,
        lon: number(s, 7)?,
        alt: number(s, 8)?,
    })
}

/// HDT: true heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hdt {
    /// Heading, degrees from true north (`None` when the receiver has none).
    pub heading_deg: Option<f64>,
}

/// Parses an HDT sentence (`$GPHDT,274.07,T*03`).
///
/// # Errors
/// [`ParseError::WrongType`], [`ParseError::MissingField`], [`ParseError::BadField`]
/// (including a second field other than `T` or empty).
pub fn parse_hdt(s: &Sentence<'_>) -> Result<Hdt, ParseError> {
    if s.kind != "HDT" {
        return Err(ParseError::WrongType);
    }
    let heading_deg = number(s, 1)?;
    match s.field(2) {
        Some("T") | Some("") => {}
        Some(_) => return Err(ParseError::BadField { index: 2 }),
        None => return Err(ParseError::MissingField { index: 2 }),
    }
    Ok(Hdt { heading_deg })
}
