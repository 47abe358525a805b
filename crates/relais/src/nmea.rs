//! `relais nmea decode FILE|- [--fixes]`: NMEA 0183 sentences (or fixes) as JSON lines.

use clap::{Args, Subcommand};
use relais_nmea::nmea0183::ParseResult;
use relais_nmea::{
    decode, f32_decimal, Decoded, FixAssembler, Framed, Framer, FramerStats, GpsFix, Sentence,
};
use serde_json::{json, Map, Value};
use std::io::{Read, Write};
use std::process::ExitCode;

/// `relais nmea` subcommands.
#[derive(Debug, Subcommand)]
pub enum NmeaCommand {
    /// Decode a log or a stream: one JSON object per accepted sentence ({"talker", "type",
    /// fields…; positions as signed decimal degrees in "lat", "lon"}), or with --fixes
    /// one fix per epoch; a summary of what was rejected and why on stderr.
    Decode(DecodeArgs),
}

/// Arguments of `relais nmea decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// Log file, or "-" for standard input.
    file: String,
    /// One GpsFix per epoch instead of one object per sentence.
    #[arg(long)]
    fixes: bool,
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

/// The JSON object of one decoded sentence.
pub fn sentence_json(line: &str, d: &Decoded) -> Value {
    let mut m = Map::new();
    if let Ok(s) = Sentence::split(line) {
        m.insert("talker".into(), json!(s.talker));
        m.insert("type".into(), json!(s.kind));
    }
    match d {
        Decoded::Standard { value, lat, lon } => {
            if lat.is_some() || lon.is_some() {
                m.insert("lat".into(), opt(*lat));
                m.insert("lon".into(), opt(*lon));
            }
            match value {
                ParseResult::GGA(Some(g)) => {
                    m.insert("quality".into(), json!(format!("{:?}", g.gps_quality)));
                    m.insert("satellites".into(), json!(g.sat_in_use));
                    m.insert("hdop".into(), json!(f32_decimal(g.hdop)));
                    m.insert(
                        "alt_msl".into(),
                        opt(g.altitude.as_ref().map(|a| f32_decimal(a.meters))),
                    );
                    m.insert(
                        "geoid_sep".into(),
                        opt(g.geoidal_separation.map(f32_decimal)),
                    );
                }
                ParseResult::RMC(Some(r)) => {
                    let d = &r.datetime.date;
                    m.insert(
                        "date".into(),
                        json!(format!("{:04}-{:02}-{:02}", d.year, d.month, d.day)),
                    );
                }
                ParseResult::GSA(Some(g)) => {
                    m.insert("pdop".into(), json!(f32_decimal(g.pdop)));
                    m.insert("hdop".into(), json!(f32_decimal(g.hdop)));
                    m.insert("vdop".into(), json!(f32_decimal(g.vdop)));
                }
                _ => {}
            }
        }
        Decoded::Gst(g) => {
            for (k, v) in [
                ("time_s", g.time_s),
                ("rms", g.rms),
                ("major", g.major),
                ("minor", g.minor),
                ("orientation_deg", g.orientation_deg),
                ("sigma_lat", g.lat),
                ("sigma_lon", g.lon),
                ("sigma_alt", g.alt),
            ] {
                m.insert(k.into(), opt(v));
            }
        }
        Decoded::Hdt(h) => {
            m.insert("heading_deg".into(), opt(h.heading_deg));
        }
        _ => {}
    }
    Value::Object(m)
}

/// The JSON object of one fix.
pub fn fix_json(f: &GpsFix) -> Value {
    json!({
        "time_s": opt(f.time_s),
        "date": f.date.map(|(y, m, d)| format!("{y:04}-{m:02}-{d:02}")),
        "lat": opt(f.lat), "lon": opt(f.lon),
        "alt_msl": opt(f.alt_msl), "alt_ellipsoid": opt(f.alt_ellipsoid),
        "quality": f.quality, "satellites": f.satellites,
        "hdop": opt(f.hdop), "pdop": opt(f.pdop), "vdop": opt(f.vdop),
        "covariance_ne": f.covariance_ne,
        "covariance_source": f.covariance_source.map(|s| format!("{s:?}")),
        "sigma_alt": opt(f.sigma_alt),
    })
}

/// Decodes a byte stream: the output objects, the framer's counters and the sentences
/// the decoder refused.
pub fn decode_bytes(bytes: &[u8], fixes: bool) -> (Vec<Value>, FramerStats, u64) {
    let mut framer = Framer::<160>::new();
    let mut assembler = FixAssembler::new();
    let (mut out, mut refused) = (Vec::new(), 0u64);
    for &b in bytes {
        if let Some(Framed::Sentence(s)) = framer.push(b) {
            match decode(s) {
                Ok(d) if fixes => out.extend(assembler.push(&d).map(|f| fix_json(&f))),
                Ok(d) => out.push(sentence_json(s, &d)),
                Err(_) => refused += 1,
            }
        }
    }
    if fixes {
        out.extend(assembler.finish().map(|f| fix_json(&f)));
    }
    (out, *framer.stats(), refused)
}

/// Runs `relais nmea`.
pub fn run(command: &NmeaCommand) -> ExitCode {
    let NmeaCommand::Decode(args) = command;
    let mut bytes = Vec::new();
    let read = if args.file == "-" {
        std::io::stdin().read_to_end(&mut bytes).map(|_| ())
    } else {
        std::fs::read(&args.file).map(|b| bytes = b)
    };
    if let Err(e) = read {
        eprintln!("relais nmea decode: {}: {e}", args.file);
        return ExitCode::FAILURE;
    }
    let (out, stats, refused) = decode_bytes(&bytes, args.fixes);
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    // A closed pipe (`| head`) ends the output quietly.
    for v in &out {
        if writeln!(stdout, "{v}").is_err() {
            return ExitCode::SUCCESS;
        }
    }
    if stdout.flush().is_err() {
        return ExitCode::SUCCESS;
    }
    eprintln!(
        "relais nmea decode: {} sentences accepted, {} rejected (checksum {}, no checksum {}, too long {}, cut short {}, bad byte {}), {} bytes skipped, {} not decodable",
        stats.accepted,
        stats.rejected(),
        stats.bad_checksum,
        stats.missing_checksum,
        stats.too_long,
        stats.truncated,
        stats.invalid_byte,
        stats.bytes_skipped,
        refused
    );
    ExitCode::SUCCESS
}
