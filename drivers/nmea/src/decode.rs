//! Sentences into typed values: GGA, RMC, GSA, GLL, VTG, GSV and ZDA through the
//! `nmea0183` crate, GST and HDT through ours. In front of `nmea0183`: the line gets the
//! exact CR LF it requires, an uppercase checksum, and the BeiDou talker `GB` becomes
//! `BD` (which it knows). Latitudes and longitudes are re-read from the fields in f64
//! (`nmea0183` keeps the seconds in f32, which is 1e-9° coarse).

use crate::sentence::{parse_gst, parse_hdt, Gst, Hdt, ParseError, Sentence};

/// A decoded sentence.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Decoded {
    /// A sentence `nmea0183` knows, with latitude and longitude in f64 degrees when the
    /// sentence carries a position (`None` when empty).
    Standard {
        /// The parsed sentence.
        value: nmea0183::ParseResult,
        /// Latitude, degrees (north positive).
        lat: Option<f64>,
        /// Longitude, degrees (east positive).
        lon: Option<f64>,
    },
    /// GST.
    Gst(Gst),
    /// HDT.
    Hdt(Hdt),
    /// A sentence type neither parser has (GBS, TXT, proprietary, …).
    Unsupported,
}

/// Why a sentence could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// Our split or GST / HDT parser refused it.
    Parse(ParseError),
    /// `nmea0183` refused it, with its message.
    Nmea0183(&'static str),
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::Parse(e) => write!(f, "{e}"),
            DecodeError::Nmea0183(e) => write!(f, "nmea0183: {e}"),
        }
    }
}

impl core::error::Error for DecodeError {}

const KNOWN: [&str; 7] = ["GGA", "RMC", "GSA", "GLL", "VTG", "GSV", "ZDA"];
const TALKERS: [&str; 6] = ["GP", "GL", "GA", "BD", "GB", "GN"];

/// `ddmm.mmmm` (or `dddmm.mmmm`) and a hemisphere letter → signed degrees, in f64.
fn coordinate(value: &str, hemi: &str, degree_digits: usize) -> Option<f64> {
    if value.is_empty() {
        return None;
    }
    let deg: f64 = value.get(..degree_digits)?.parse().ok()?;
    let min: f64 = value.get(degree_digits..)?.parse().ok()?;
    let v = deg + min / 60.0;
    match hemi {
        "N" | "E" => Some(v),
        "S" | "W" => Some(-v),
        _ => None,
    }
}

/// Appends `bytes` at `n` when they fit.
fn put(buf: &mut [u8], n: &mut usize, bytes: &[u8]) -> bool {
    let Some(dst) = buf.get_mut(*n..*n + bytes.len()) else {
        return false;
    };
    dst.copy_from_slice(bytes);
    *n += bytes.len();
    true
}

/// Field indices (from 1) of latitude, its hemisphere, longitude, its hemisphere.
fn position_fields(kind: &str) -> Option<(usize, usize)> {
    match kind {
        "GGA" => Some((2, 4)),
        "RMC" => Some((3, 5)),
        "GLL" => Some((1, 3)),
        _ => None,
    }
}

/// Decodes one framed sentence (checksum already verified by the framer).
///
/// ```
/// use relais_nmea::{decode, Decoded};
/// let d = decode("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")?;
/// let Decoded::Standard { lat, lon, .. } = d else { panic!() };
/// assert!((lat.unwrap() - 48.1173).abs() < 1e-9 && (lon.unwrap() - 11.516_666_666).abs() < 1e-8);
/// # Ok::<(), relais_nmea::DecodeError>(())
/// ```
///
/// # Errors
/// [`DecodeError`] when a parser refuses the fields.
pub fn decode(line: &str) -> Result<Decoded, DecodeError> {
    let s = Sentence::split(line).map_err(DecodeError::Parse)?;
    match s.kind {
        "GST" => return parse_gst(&s).map(Decoded::Gst).map_err(DecodeError::Parse),
        "HDT" => return parse_hdt(&s).map(Decoded::Hdt).map_err(DecodeError::Parse),
        _ => {}
    }
    if !KNOWN.contains(&s.kind) || !TALKERS.contains(&s.talker) {
        return Ok(Decoded::Unsupported);
    }
    // Rebuild the line as nmea0183 wants it: BD for GB, uppercase checksum, CR LF.
    let mut buf = [0u8; 200];
    let talker = if s.talker == "GB" { "BD" } else { s.talker };
    let mut n = 0;
    let ok = put(&mut buf, &mut n, b"$")
        && put(&mut buf, &mut n, talker.as_bytes())
        && put(&mut buf, &mut n, s.kind.as_bytes())
        && put(&mut buf, &mut n, b",")
        && put(&mut buf, &mut n, s.body.as_bytes());
    if !ok {
        return Err(DecodeError::Parse(ParseError::Malformed));
    }
    let sum = buf[1..n].iter().fold(0u8, |a, b| a ^ b);
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let tail = [
        b'*',
        HEX[usize::from(sum >> 4)],
        HEX[usize::from(sum & 15)],
        b'\r',
        b'\n',
    ];
    if !put(&mut buf, &mut n, &tail) {
        return Err(DecodeError::Parse(ParseError::Malformed));
    }
    let mut parser = nmea0183::Parser::new();
    let mut result = None;
    for r in parser.parse_from_bytes(&buf[..n]) {
        result = Some(r);
    }
    let value = match result {
        Some(Ok(v)) => v,
        Some(Err(e)) => return Err(DecodeError::Nmea0183(e)),
        None => return Err(DecodeError::Nmea0183("no sentence")),
    };
    let (lat, lon) = match position_fields(s.kind) {
        Some((la, lo)) => (
            s.field(la)
                .zip(s.field(la + 1))
                .and_then(|(v, h)| coordinate(v, h, 2)),
            s.field(lo)
                .zip(s.field(lo + 1))
                .and_then(|(v, h)| coordinate(v, h, 3)),
        ),
        None => (None, None),
    };
    Ok(Decoded::Standard { value, lat, lon })
}
