//! `relais nmea decode FILE|- [--fixes]`: NMEA 0183 sentences (or fixes) as JSON lines.

use clap::{Args, Subcommand};
use relais_nmea::nmea0183::ParseResult;
use relais_nmea::{
    decode, f32_decimal, Decoded, FixAssembler, Framed, Framer, FramerStats, GpsFix, Sentence,
};
use serde_json::{json, Map, Value};

use crate::lines::{cannot_write, print_lines, read_input, report_write, write_line};
use std::process::ExitCode;

/// `relais nmea` subcommands.
#[derive(Debug, Subcommand)]
pub enum NmeaCommand {
    /// Decode a log or a stream: one JSON object per accepted sentence ({"talker", "type",
    /// fields…; positions as signed decimal degrees in "lat", "lon"}), or with --fixes
    /// one fix per epoch; a summary of what was rejected and why on stderr.
    Decode(DecodeArgs),
    /// Stream a live receiver: one JSON object per sentence (or per fix with --fixes),
    /// reopening the port if it goes away, until nothing arrives for --timeout seconds.
    Read(ReadArgs),
}

/// Arguments of `relais nmea read`.
#[derive(Debug, Args)]
pub struct ReadArgs {
    /// Serial device, e.g. /dev/ttyUSB0.
    #[arg(long)]
    port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 4800)]
    baud: u32,
    /// Seconds without a sentence before giving up.
    #[arg(long, default_value_t = 10.0)]
    timeout: f64,
    /// One GpsFix per epoch instead of one object per sentence.
    #[arg(long)]
    fixes: bool,
}

fn read(args: &ReadArgs) -> Result<(), String> {
    use relais_nmea::{Receiver, ReceiverError};
    use std::time::Duration;
    if !(args.timeout > 0.0 && args.timeout.is_finite()) {
        return Err("--timeout must be a positive number of seconds".into());
    }
    let timeout = Duration::from_secs_f64(args.timeout);
    let mut stdout = std::io::stdout().lock();
    if args.fixes {
        let mut rx = relais_nmea::Reconnecting::new(
            &args.port,
            args.baud,
            Duration::from_millis(50),
            Duration::from_millis(500),
        );
        loop {
            let fix = rx.next_fix(timeout).map_err(|e| e.to_string())?;
            if !write_line(&mut stdout, fix_json(&fix)).map_err(cannot_write)? {
                return Ok(());
            }
        }
    }
    let mut rx = Receiver::open(&args.port, args.baud, Duration::from_millis(50))
        .map_err(|e| e.to_string())?;
    loop {
        let s = match rx.next_sentence(timeout) {
            Ok(s) => s,
            Err(ReceiverError::Ended) => return Err("receiver went away".into()),
            Err(e) => return Err(e.to_string()),
        };
        if let Some(d) = &s.decoded {
            if !write_line(&mut stdout, sentence_json(&s.text, d)).map_err(cannot_write)? {
                return Ok(());
            }
        }
    }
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
    let args = match command {
        NmeaCommand::Decode(args) => args,
        NmeaCommand::Read(args) => {
            return match read(args) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("relais nmea read: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    };
    let bytes = match read_input(&args.file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("relais nmea decode: {}: {e}", args.file);
            return ExitCode::FAILURE;
        }
    };
    let (out, stats, refused) = decode_bytes(&bytes, args.fixes);
    let written = print_lines(&out);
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
    report_write("relais nmea decode", written)
}
