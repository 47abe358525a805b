//! `relais mti decode FILE|-`: Xbus frames as JSON lines.

use clap::{Args, Subcommand};
use relais_mti::{
    packets, Decoder, DecoderStats, Device, Message, OutputConfiguration, Quantity, UtcTime,
    Value as Packet,
};
use serde_json::{json, Map, Value};

use crate::lines::{cannot_write, print_lines, read_input, report_write, write_line};
use std::process::ExitCode;
use std::time::Duration;

/// `relais mti` subcommands.
#[derive(Debug, Subcommand)]
pub enum MtiCommand {
    /// Decode a capture or a stream: one JSON object per frame ({"mid", "name",
    /// "packets": {name: value}} for MTData2), then a summary on stderr.
    Decode(DecodeArgs),
    /// Stream a live device's frames as JSON lines until it goes away (exit 1) or stays
    /// silent longer than --timeout.
    Read(PortArgs),
    /// Configure a live device's MTData2 outputs and rate, then put it back into
    /// measurement; prints the configuration the device accepted.
    Config(ConfigArgs),
}

/// A serial port.
#[derive(Debug, Args)]
pub struct PortArgs {
    /// Serial device, e.g. /dev/ttyUSB0.
    #[arg(long)]
    port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Seconds without a frame before giving up.
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
}

/// Arguments of `relais mti config`.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    port: PortArgs,
    /// Outputs: quat, euler, matrix, acc, freeacc, gyr, mag, dv, dq, temp, pressure,
    /// utc, status, latlon, alt, vel (packet counter and sample time are always added).
    #[arg(long, value_delimiter = ',', default_value = "quat,acc,gyr,mag")]
    outputs: Vec<String>,
    /// Output rate, Hz.
    #[arg(long, default_value_t = 100)]
    rate: u16,
    /// Number format: float32, fp1220, fp1632, float64.
    #[arg(long, default_value = "float32")]
    precision: String,
    /// Global frame of orientation outputs: enu, ned, nwu.
    #[arg(long, default_value = "enu")]
    frame: String,
}

/// The output configuration `relais mti config` asks for.
///
/// # Errors
/// A message naming the unknown output, precision or frame.
pub fn output_configuration(
    outputs: &[String],
    rate: u16,
    precision: &str,
    frame: &str,
) -> Result<OutputConfiguration, String> {
    use relais_mti::{CoordinateFrame, DataId, OutputEntry, Precision};
    let precision = match precision {
        "float32" => Precision::Float32,
        "fp1220" => Precision::Fp1220,
        "fp1632" => Precision::Fp1632,
        "float64" => Precision::Float64,
        other => return Err(format!("unknown precision {other:?}")),
    };
    let frame = match frame {
        "enu" => CoordinateFrame::Enu,
        "ned" => CoordinateFrame::Ned,
        "nwu" => CoordinateFrame::Nwu,
        other => return Err(format!("unknown frame {other:?}")),
    };
    let mut config = OutputConfiguration::new();
    let mut add = |q: Quantity, rate_hz: u16| -> Result<(), String> {
        let id = DataId::new(q, frame, precision);
        if config.iter().any(|e| e.id == id) {
            return Ok(());
        }
        config
            .push(OutputEntry { id, rate_hz })
            .map_err(|_| "more than 32 outputs".to_string())
    };
    add(Quantity::PacketCounter, relais_mti::RATE_MAX)?;
    add(Quantity::SampleTimeFine, relais_mti::RATE_MAX)?;
    for name in outputs {
        let q = match name.trim() {
            "quat" => Quantity::Quaternion,
            "euler" => Quantity::EulerAngles,
            "matrix" => Quantity::RotationMatrix,
            "acc" => Quantity::Acceleration,
            "freeacc" => Quantity::FreeAcceleration,
            "gyr" => Quantity::RateOfTurn,
            "mag" => Quantity::MagneticField,
            "dv" => Quantity::DeltaV,
            "dq" => Quantity::DeltaQ,
            "temp" => Quantity::Temperature,
            "pressure" => Quantity::BaroPressure,
            "utc" => Quantity::UtcTime,
            "status" => Quantity::StatusWord,
            "latlon" => Quantity::LatLon,
            "alt" => Quantity::AltitudeEllipsoid,
            "vel" => Quantity::VelocityXyz,
            other => return Err(format!("unknown output {other:?}")),
        };
        add(q, rate)?;
    }
    Ok(config)
}

fn open(args: &PortArgs) -> Result<(Device<Box<dyn serialport::SerialPort>>, Duration), String> {
    let timeout = crate::lines::timeout_arg(args.timeout)?;
    let dev = Device::open(&args.port, args.baud, Duration::from_millis(50))
        .map_err(|e| format!("cannot open {}: {e}", args.port))?;
    Ok((dev, timeout))
}

fn read(args: &PortArgs) -> Result<(), String> {
    let (mut dev, timeout) = open(args)?;
    let mut stdout = std::io::stdout().lock();
    loop {
        let f = dev.next_frame(timeout).map_err(|e| e.to_string())?;
        let frame = relais_mti::Frame {
            bid: f.bid,
            mid: f.mid,
            data: &f.data,
        };
        if !write_line(&mut stdout, frame_json(&frame)).map_err(cannot_write)? {
            return Ok(());
        }
    }
}

fn config(args: &ConfigArgs) -> Result<(), String> {
    let wanted = output_configuration(&args.outputs, args.rate, &args.precision, &args.frame)?;
    let (mut dev, timeout) = open(&args.port)?;
    let e = |e: relais_mti::DeviceError| e.to_string();
    dev.go_to_config(timeout).map_err(e)?;
    let accepted = dev.set_output_configuration(&wanted, timeout).map_err(e)?;
    dev.go_to_measurement(timeout).map_err(e)?;
    print_lines(&[outputs(&accepted)]).map_err(cannot_write)?;
    if accepted != wanted {
        eprintln!("relais mti config: the device changed the configuration it was given");
    }
    Ok(())
}

/// Arguments of `relais mti decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// Capture file, or "-" for standard input.
    file: String,
}

fn utc(t: &UtcTime) -> String {
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:09}Z",
        t.calendar.year,
        t.calendar.month,
        t.calendar.day,
        t.calendar.hour,
        t.calendar.minute,
        t.calendar.second,
        t.nanos
    )
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn outputs(entries: &OutputConfiguration) -> Value {
    entries
        .iter()
        .map(|e| {
            json!({
                "xdi": e.id.0,
                "name": e.id.quantity().map(Quantity::name),
                "precision": e.id.precision().name(),
                "rate_hz": if e.rate_hz == relais_mti::RATE_MAX { json!("max") } else { json!(e.rate_hz) },
            })
        })
        .collect()
}

/// The `packets` object of an MTData2 payload (unknown identifiers under `"unknown"`,
/// the coordinate frame of orientation/velocity packets under `"frames"`).
pub fn mtdata2_json(payload: &[u8]) -> Value {
    let mut m = Map::new();
    let mut frames = Map::new();
    let mut unknown = Vec::new();
    for p in packets(payload) {
        let p = match p {
            Ok(p) => p,
            Err(e) => {
                m.insert("error".into(), json!(e.to_string()));
                break;
            }
        };
        let Some(q) = p.quantity else {
            if let Packet::Bytes(d) = p.value {
                unknown.push(json!({"xdi": p.id.0, "data": hex(d)}));
            }
            continue;
        };
        if q.has_frame() {
            if let Some(f) = p.id.frame() {
                frames.insert(q.name().into(), json!(f.name()));
            }
        }
        let v = match p.value {
            Packet::Reals(r) if r.as_slice().len() == 1 => json!(r.as_slice()[0]),
            // Sent column-major (a..i is R = [[a d g], [b e h], [c f i]]): printed as
            // rows, as every rotation relais prints.
            Packet::Reals(r) if q == Quantity::RotationMatrix && r.as_slice().len() == 9 => {
                let m = r.as_slice();
                json!([[m[0], m[3], m[6]], [m[1], m[4], m[7]], [m[2], m[5], m[8]]])
            }
            Packet::Reals(r) => json!(r.as_slice()),
            Packet::Unsigned(u) => json!(u),
            Packet::UtcTime(t) => json!(utc(&t)),
            Packet::GnssPvt(g) => json!({
                "itow_ms": g.itow_ms, "fix_type": g.fix_type, "num_sv": g.num_sv,
                "lat": g.lat_deg(), "lon": g.lon_deg(),
                "height_m": f64::from(g.height_mm) * 1e-3,
                "height_msl_m": f64::from(g.height_msl_mm) * 1e-3,
                "h_acc_m": f64::from(g.horizontal_accuracy_mm) * 1e-3,
                "v_acc_m": f64::from(g.vertical_accuracy_mm) * 1e-3,
                "vel_ned_m_s": ([g.vel_n_mm_s, g.vel_e_mm_s, g.vel_d_mm_s].map(|v| f64::from(v) * 1e-3)),
                "pdop": f64::from(g.pdop) * 0.01, "hdop": f64::from(g.hdop) * 0.01,
                "vdop": f64::from(g.vdop) * 0.01,
            }),
            Packet::GnssSatInfo(s) => json!({
                "itow_ms": s.itow_ms, "num_svs": s.num_svs,
                "satellites": s.satellites().collect::<Vec<_>>(),
            }),
            Packet::Bytes(d) => json!(hex(d)),
        };
        m.insert(q.name().into(), v);
    }
    if !frames.is_empty() {
        m.insert("frames".into(), Value::Object(frames));
    }
    if !unknown.is_empty() {
        m.insert("unknown".into(), Value::Array(unknown));
    }
    Value::Object(m)
}

/// The JSON object of one frame.
pub fn frame_json(frame: &relais_mti::Frame<'_>) -> Value {
    let mut m = Map::new();
    m.insert("mid".into(), json!(frame.mid));
    if frame.bid != relais_mti::BID_MASTER {
        m.insert("bid".into(), json!(frame.bid));
    }
    let msg = match Message::decode(frame) {
        Ok(msg) => msg,
        Err(e) => {
            m.insert("error".into(), json!(e.to_string()));
            m.insert("data".into(), json!(hex(frame.data)));
            return Value::Object(m);
        }
    };
    m.insert("name".into(), json!(msg.name()));
    let value = match &msg {
        Message::MtData2(d) => {
            m.insert("packets".into(), mtdata2_json(d));
            None
        }
        Message::DeviceId(v) => Some(json!(format!("{v:08X}"))),
        Message::ProductCode(s) => Some(json!(s)),
        Message::FirmwareRevision(f) => Some(json!({
            "major": f.major, "minor": f.minor, "revision": f.revision,
            "build": f.build, "svn": f.svn,
        })),
        Message::SetOutputConfiguration(e) | Message::OutputConfiguration(e) => Some(outputs(e)),
        Message::SetOutputMode(v) | Message::OutputModeAck(Some(v)) => Some(json!(v)),
        Message::SetPeriod(v) | Message::PeriodAck(Some(v)) => Some(json!(v)),
        Message::SetOutputSettings(v) | Message::OutputSettingsAck(Some(v)) => Some(json!(v)),
        Message::SetBaudrate(b) | Message::BaudrateAck(Some(b)) => Some(json!(b.bps())),
        Message::Error(code) => Some(json!({"code": code.0, "description": code.description()})),
        Message::MtData(d) | Message::Other { data: d, .. } => Some(json!(hex(d))),
        _ => None,
    };
    if let Some(v) = value {
        m.insert("value".into(), v);
    }
    Value::Object(m)
}

/// Decodes a byte stream: one object per frame and the decoder's counters.
pub fn decode_bytes(bytes: &[u8]) -> (Vec<Value>, DecoderStats) {
    let mut decoder = Decoder::new();
    let mut out = Vec::new();
    decoder.feed(bytes, |f| out.push(frame_json(&f)));
    decoder.finish(|f| out.push(frame_json(&f)));
    (out, *decoder.stats())
}

/// Runs `relais mti`.
pub fn run(command: &MtiCommand) -> ExitCode {
    let (name, result) = match command {
        MtiCommand::Decode(args) => return decode_file(args),
        MtiCommand::Read(args) => ("read", read(args)),
        MtiCommand::Config(args) => ("config", config(args)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("relais mti {name}: {e}");
            ExitCode::FAILURE
        }
    }
}

fn decode_file(args: &DecodeArgs) -> ExitCode {
    let bytes = match read_input(&args.file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("relais mti decode: {}: {e}", args.file);
            return ExitCode::FAILURE;
        }
    };
    let (out, stats) = decode_bytes(&bytes);
    let written = print_lines(&out);
    eprintln!(
        "relais mti decode: {} frames, {} bytes skipped, rejected: checksum {}, too long {}, bad extended length {}, cut short {}, overlapping a frame {}",
        stats.frames, stats.bytes_skipped, stats.bad_checksum, stats.too_long, stats.bad_extended_length,
        stats.truncated, stats.overlapped
    );
    if stats.frames == 0 {
        eprintln!(
            "relais mti decode: {}: no Xbus frame in {} bytes",
            args.file,
            bytes.len()
        );
        return ExitCode::FAILURE;
    }
    report_write("relais mti decode", written)
}
