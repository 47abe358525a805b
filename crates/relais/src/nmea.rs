//! `relais nmea decode FILE|- [--fixes]`: NMEA 0183 sentences (or fixes) as JSON lines.

use clap::{Args, Subcommand};
use relais_nmea::{decode, Decoded, FixAssembler, Framed, Framer, FramerStats, GpsFix, Sentence};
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
    use relais_nmea::{ReceiverError, Reconnecting};
    use std::time::Duration;
    let timeout = crate::lines::timeout_arg(args.timeout)?;
    let mut stdout = std::io::stdout().lock();
    let mut rx = Reconnecting::new(
        &args.port,
        args.baud,
        Duration::from_millis(50),
        Duration::from_millis(500),
    );
    let mut seen = 0;
    let failed = |e: ReceiverError| match e {
        ReceiverError::Open(e) => format!("cannot open {}: {e}", args.port),
        ReceiverError::Timeout => {
            format!("nothing received from {} for {} s", args.port, args.timeout)
        }
        e => format!("{}: {e}", args.port),
    };
    loop {
        let line = if args.fixes {
            fix_json(&rx.next_fix(timeout).map_err(failed)?)
        } else {
            let s = rx.next_sentence(timeout).map_err(failed)?;
            match &s.decoded {
                Some(d) => sentence_json(&s.text, d),
                None => continue,
            }
        };
        if rx.reconnections() > seen {
            seen = rx.reconnections();
            eprintln!("relais nmea read: {} went away and was reopened", args.port);
        }
        if !write_line(&mut stdout, line).map_err(cannot_write)? {
            return Ok(());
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

fn date_json(d: Option<(u16, u8, u8)>) -> Value {
    d.map_or(Value::Null, |(y, m, d)| {
        json!(format!("{y:04}-{m:02}-{d:02}"))
    })
}

fn letter(c: Option<u8>) -> Value {
    c.map_or(Value::Null, |c| json!(char::from(c).to_string()))
}

/// The JSON object of one decoded sentence: talker, type, its fields (absent ones as
/// null; times as `time_s`, seconds of the UTC day; dates as `YYYY-MM-DD`), and
/// `bad_fields` listing the positions of fields present but malformed or out of range.
pub fn sentence_json(line: &str, d: &Decoded) -> Value {
    let mut m = Map::new();
    if let Ok(s) = Sentence::split(line) {
        m.insert("talker".into(), json!(s.talker));
        m.insert("type".into(), json!(s.kind));
    }
    let mut put = |k: &str, v: Value| {
        m.insert(k.into(), v);
    };
    match d {
        Decoded::Gga(g) => {
            put("time_s", opt(g.time_s));
            put("lat", opt(g.lat));
            put("lon", opt(g.lon));
            put("quality", json!(g.quality));
            put("satellites", json!(g.satellites));
            put("hdop", opt(g.hdop));
            put("alt_msl", opt(g.alt_msl));
            put("geoid_sep", opt(g.geoid_sep));
            put("dgps_age_s", opt(g.dgps_age_s));
            put("dgps_station", json!(g.dgps_station));
        }
        Decoded::Rmc(r) => {
            put("time_s", opt(r.time_s));
            put("date", date_json(r.date));
            put("status", letter(r.status));
            put("lat", opt(r.lat));
            put("lon", opt(r.lon));
            put("speed_knots", opt(r.speed_knots));
            put("course_deg", opt(r.course_deg));
            put("magnetic_variation_deg", opt(r.magnetic_variation_deg));
            put("mode", letter(r.mode));
        }
        Decoded::Gll(g) => {
            put("time_s", opt(g.time_s));
            put("lat", opt(g.lat));
            put("lon", opt(g.lon));
            put("status", letter(g.status));
            put("mode", letter(g.mode));
        }
        Decoded::Gns(g) => {
            put("time_s", opt(g.time_s));
            put("lat", opt(g.lat));
            put("lon", opt(g.lon));
            put("quality", json!(g.quality));
            put("satellites", json!(g.satellites));
            put("hdop", opt(g.hdop));
            put("alt_msl", opt(g.alt_msl));
            put("geoid_sep", opt(g.geoid_sep));
        }
        Decoded::Gsa(g) => {
            put("fix_type", json!(g.fix_type));
            put(
                "satellites",
                json!(g.satellites.iter().flatten().collect::<Vec<_>>()),
            );
            put("pdop", opt(g.pdop));
            put("hdop", opt(g.hdop));
            put("vdop", opt(g.vdop));
            put("system_id", json!(g.system_id));
        }
        Decoded::Vtg(v) => {
            put("course_true_deg", opt(v.course_true_deg));
            put("course_magnetic_deg", opt(v.course_magnetic_deg));
            put("speed_knots", opt(v.speed_knots));
            put("speed_kmh", opt(v.speed_kmh));
            put("mode", letter(v.mode));
        }
        Decoded::Zda(z) => {
            put("time_s", opt(z.time_s));
            put("date", date_json(z.date));
            put("zone_minutes", json!(z.zone_minutes));
        }
        Decoded::Gsv(g) => {
            put("in_view", json!(g.in_view));
            put(
                "satellites",
                json!(g
                    .satellites
                    .iter()
                    .flatten()
                    .map(
                        |s| json!({"prn": s.prn, "elevation_deg": opt(s.elevation_deg),
                        "azimuth_deg": opt(s.azimuth_deg), "snr_db": opt(s.snr_db)})
                    )
                    .collect::<Vec<_>>()),
            );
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
                put(k, opt(v));
            }
        }
        Decoded::Hdt(h) => put("heading_deg", opt(h.heading_deg)),
        _ => {}
    }
    let bad = d.bad_fields();
    if !bad.is_empty() {
        m.insert("bad_fields".into(), json!(bad.iter().collect::<Vec<_>>()));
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

/// What `decode_bytes` counted beyond the framer's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecodeCounts {
    /// Sentences of the types read.
    pub decoded: u64,
    /// Proprietary sentences (`$P…`), framed and skipped.
    pub proprietary: u64,
    /// Standard sentences of other types, framed and skipped.
    pub other: u64,
    /// Sentences with at least one bad field.
    pub with_bad_fields: u64,
    /// Lines that were framed but are not sentences.
    pub refused: u64,
}

/// Decodes a byte stream: the output objects, the framer's counters and what the
/// decoder made of the framed sentences.
pub fn decode_bytes(bytes: &[u8], fixes: bool) -> (Vec<Value>, FramerStats, DecodeCounts) {
    let mut framer = Framer::<160>::new();
    let mut assembler = FixAssembler::new();
    let (mut out, mut counts) = (Vec::new(), DecodeCounts::default());
    for &b in bytes {
        if let Some(Framed::Sentence(s)) = framer.push(b) {
            match decode(s) {
                Ok(d) => {
                    match d {
                        Decoded::Proprietary => counts.proprietary += 1,
                        Decoded::Unsupported => counts.other += 1,
                        _ => counts.decoded += 1,
                    }
                    counts.with_bad_fields += u64::from(!d.bad_fields().is_empty());
                    if fixes {
                        out.extend(assembler.push(&d).map(|f| fix_json(&f)));
                    } else {
                        out.push(sentence_json(s, &d));
                    }
                }
                Err(_) => counts.refused += 1,
            }
        }
    }
    framer.finish();
    if fixes {
        out.extend(assembler.finish().map(|f| fix_json(&f)));
    }
    (out, *framer.stats(), counts)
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
    let (out, stats, counts) = decode_bytes(&bytes, args.fixes);
    let written = print_lines(&out);
    eprintln!(
        "relais nmea decode: {} sentences accepted ({} read, {} proprietary and {} of other types skipped, {} with bad fields), {} lines rejected (checksum {}, no checksum {}, too long {}, cut short {}, bad byte {}), {} bytes skipped, {} not sentences",
        stats.accepted,
        counts.decoded,
        counts.proprietary,
        counts.other,
        counts.with_bad_fields,
        stats.rejected(),
        stats.bad_checksum,
        stats.missing_checksum,
        stats.too_long,
        stats.truncated,
        stats.invalid_byte,
        stats.bytes_skipped,
        counts.refused
    );
    if stats.accepted == 0 {
        eprintln!(
            "relais nmea decode: {}: no NMEA sentence in {} bytes",
            args.file,
            bytes.len()
        );
        return ExitCode::FAILURE;
    }
    report_write("relais nmea decode", written)
}
