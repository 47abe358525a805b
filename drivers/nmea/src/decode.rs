//! Sentences into typed values, field by field: GGA, RMC, GLL, GNS, GSA, VTG, ZDA, GSV,
//! GST and HDT from any talker (GP, GL, GA, GB, BD, GQ, QZ, GI, GN, …). An empty field
//! is absent and leaves the others as they are; a malformed or out-of-range field is
//! absent and named in the sentence's `bad` fields; a sentence is refused only when it
//! is not `$` + talker + type + fields (as gpsd and pynmea2 read it).

use crate::fields::BadFields;
use crate::sentence::{parse_gst, parse_hdt, Gst, Hdt, ParseError, Sentence};
use crate::sentences::{
    parse_gga, parse_gll, parse_gns, parse_gsa, parse_gsv, parse_rmc, parse_vtg, parse_zda, Gga,
    Gll, Gns, Gsa, Gsv, Rmc, Vtg, Zda,
};

/// A decoded sentence.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Decoded {
    /// GGA.
    Gga(Gga),
    /// RMC.
    Rmc(Rmc),
    /// GLL.
    Gll(Gll),
    /// GNS.
    Gns(Gns),
    /// GSA.
    Gsa(Gsa),
    /// VTG.
    Vtg(Vtg),
    /// ZDA.
    Zda(Zda),
    /// GSV.
    Gsv(Gsv),
    /// GST.
    Gst(Gst),
    /// HDT.
    Hdt(Hdt),
    /// A proprietary sentence (`$P…`): framed, not read.
    Proprietary,
    /// A standard sentence of another type (GBS, TXT, DTM, …): framed, not read.
    Unsupported,
}

impl Decoded {
    /// UTC time of day the sentence carries, s.
    pub fn time_s(&self) -> Option<f64> {
        match self {
            Decoded::Gga(g) => g.time_s,
            Decoded::Rmc(r) => r.time_s,
            Decoded::Gll(g) => g.time_s,
            Decoded::Gns(g) => g.time_s,
            Decoded::Zda(z) => z.time_s,
            Decoded::Gst(g) => g.time_s,
            _ => None,
        }
    }

    /// Latitude and longitude, degrees, when the sentence carries both.
    pub fn position(&self) -> Option<(f64, f64)> {
        let (lat, lon) = match self {
            Decoded::Gga(g) => (g.lat, g.lon),
            Decoded::Rmc(r) => (r.lat, r.lon),
            Decoded::Gll(g) => (g.lat, g.lon),
            Decoded::Gns(g) => (g.lat, g.lon),
            _ => return None,
        };
        lat.zip(lon)
    }

    /// The fields that were present but malformed or out of range.
    pub fn bad_fields(&self) -> BadFields {
        match self {
            Decoded::Gga(v) => v.bad,
            Decoded::Rmc(v) => v.bad,
            Decoded::Gll(v) => v.bad,
            Decoded::Gns(v) => v.bad,
            Decoded::Gsa(v) => v.bad,
            Decoded::Vtg(v) => v.bad,
            Decoded::Zda(v) => v.bad,
            Decoded::Gsv(v) => v.bad,
            Decoded::Gst(v) => v.bad,
            Decoded::Hdt(v) => v.bad,
            Decoded::Proprietary | Decoded::Unsupported => BadFields::default(),
        }
    }
}

/// Why a sentence could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// Not `$` + talker + type + fields + checksum.
    Parse(ParseError),
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::Parse(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for DecodeError {}

/// Decodes one framed sentence (checksum already verified by the framer).
///
/// ```
/// use relais_nmea::{decode, Decoded};
/// let d = decode("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")?;
/// let Decoded::Gga(g) = d else { panic!() };
/// assert!((g.lat.unwrap() - 48.1173).abs() < 1e-9 && (g.lon.unwrap() - 11.516_666_666).abs() < 1e-8);
/// assert_eq!((g.quality, g.satellites, g.alt_msl), (Some(1), Some(8), Some(545.4)));
/// // A no-fix GGA: empty fields are absent, the others stay.
/// let Decoded::Gga(g) = decode("$GPGGA,123520,,,,,0,00,,,M,,M,,*61")? else { panic!() };
/// assert_eq!((g.quality, g.satellites, g.lat), (Some(0), Some(0), None));
/// # Ok::<(), relais_nmea::DecodeError>(())
/// ```
///
/// # Errors
/// [`DecodeError`] when the line is not a sentence.
pub fn decode(line: &str) -> Result<Decoded, DecodeError> {
    let s = Sentence::split(line).map_err(DecodeError::Parse)?;
    if s.talker == "P" {
        return Ok(Decoded::Proprietary);
    }
    Ok(match s.kind {
        "GGA" => Decoded::Gga(parse_gga(s)),
        "RMC" => Decoded::Rmc(parse_rmc(s)),
        "GLL" => Decoded::Gll(parse_gll(s)),
        "GNS" => Decoded::Gns(parse_gns(s)),
        "GSA" => Decoded::Gsa(parse_gsa(s)),
        "VTG" => Decoded::Vtg(parse_vtg(s)),
        "ZDA" => Decoded::Zda(parse_zda(s)),
        "GSV" => Decoded::Gsv(parse_gsv(s)),
        "GST" => Decoded::Gst(parse_gst(&s).map_err(DecodeError::Parse)?),
        "HDT" => Decoded::Hdt(parse_hdt(&s).map_err(DecodeError::Parse)?),
        _ => Decoded::Unsupported,
    })
}
