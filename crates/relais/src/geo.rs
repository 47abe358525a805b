//! `relais geo`: line-by-line coordinate conversion.

use clap::{Args, ValueEnum};
use relais_geodesy::{Ecef, Ellipsoid, Enu, Geodetic, LambertProjection, LocalFrame, Projected};
use std::fmt::Write as _;
use std::io::{self, BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::ExitCode;

/// Target coordinate system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Target {
    /// Lambert-93 (EPSG:2154), metres.
    Lambert93,
    /// Lambert II étendu (EPSG:27572, NTF via the EPSG:1193 shift), metres.
    Lambert2e,
    /// WGS84 Earth-centred Earth-fixed, metres.
    Ecef,
    /// Local East-North-Up at --origin, metres.
    Enu,
}

/// Arguments of `relais geo`.
#[derive(Debug, Args)]
#[command(after_help = "\
Input: one point per line, `LAT LON [H]` in degrees and metres (WGS84); with --inverse,
`X Y [Z]` in the target system. `#` starts a comment; blank lines are skipped.
Output: `X Y [Z]` in metres with 4 decimals (ECEF and ENU always have 3 values; Lambert
has Z when H is given: the ellipsoidal height on the target datum). With --inverse:
`LAT LON [H]`, degrees with 9 decimals and metres with 4.
A bad line is reported on stderr with its number and skipped; the exit code is then 1.

Example: echo '48.8583 2.2945 35' | relais geo --to lambert93")]
pub(crate) struct GeoArgs {
    /// Input file (standard input when absent or `-`).
    file: Option<PathBuf>,
    /// Target coordinate system.
    #[arg(long, value_enum)]
    to: Target,
    /// Origin of the ENU frame: LAT,LON,H (degrees, degrees, metres).
    #[arg(long, value_name = "LAT,LON,H", allow_hyphen_values = true)]
    origin: Option<String>,
    /// Convert from the target system back to WGS84.
    #[arg(long)]
    inverse: bool,
}

enum Converter {
    Lambert(LambertProjection),
    Ecef,
    Enu(LocalFrame),
}

fn parse_numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{s}` is not a finite number"))
        })
        .collect()
}

fn parse_origin(origin: &str) -> Result<Geodetic, String> {
    let v = parse_numbers(origin)?;
    if v.len() != 3 {
        return Err(format!(
            "--origin takes LAT,LON,H, got {} value(s)",
            v.len()
        ));
    }
    Geodetic::from_degrees(v[0], v[1], v[2]).map_err(|e| format!("--origin: {e}"))
}

impl Converter {
    fn new(args: &GeoArgs) -> Result<Self, String> {
        match (args.to, &args.origin) {
            (Target::Enu, None) => Err("--to enu needs --origin LAT,LON,H".into()),
            (Target::Enu, Some(o)) => LocalFrame::new(Ellipsoid::WGS84, parse_origin(o)?)
                .map(Converter::Enu)
                .map_err(|e| format!("--origin: {e}")),
            (_, Some(_)) => Err("--origin is only used with --to enu".into()),
            (Target::Lambert93, None) => Ok(Converter::Lambert(LambertProjection::lambert93())),
            (Target::Lambert2e, None) => {
                Ok(Converter::Lambert(LambertProjection::lambert2_etendu()))
            }
            (Target::Ecef, None) => Ok(Converter::Ecef),
        }
    }

    fn forward(&self, v: &[f64]) -> Result<String, String> {
        let g = Geodetic::from_degrees(v[0], v[1], v.get(2).copied().unwrap_or(0.0))
            .map_err(|e| e.to_string())?;
        let out = match self {
            Converter::Lambert(p) => {
                let (xy, h) = p.from_wgs84(&g).map_err(|e| e.to_string())?;
                if v.len() == 3 {
                    format!("{:.4} {:.4} {:.4}", xy.x, xy.y, h)
                } else {
                    format!("{:.4} {:.4}", xy.x, xy.y)
                }
            }
            Converter::Ecef => {
                let c = Ecef::from_geodetic(&Ellipsoid::WGS84, &g).map_err(|e| e.to_string())?;
                format!("{:.4} {:.4} {:.4}", c.x, c.y, c.z)
            }
            Converter::Enu(frame) => {
                let e = frame.to_enu(&g).map_err(|e| e.to_string())?;
                format!("{:.4} {:.4} {:.4}", e.east, e.north, e.up)
            }
        };
        Ok(out)
    }

    fn inverse(&self, v: &[f64]) -> Result<String, String> {
        let third = v.get(2).copied();
        let g = match self {
            Converter::Lambert(p) => p
                .to_wgs84(&Projected { x: v[0], y: v[1] }, third.unwrap_or(0.0))
                .map_err(|e| e.to_string())?,
            Converter::Ecef => {
                let z = third.ok_or("ECEF needs X Y Z")?;
                Ecef {
                    x: v[0],
                    y: v[1],
                    z,
                }
                .to_geodetic(&Ellipsoid::WGS84)
                .map_err(|e| e.to_string())?
            }
            Converter::Enu(frame) => frame
                .to_geodetic(&Enu {
                    east: v[0],
                    north: v[1],
                    up: third.unwrap_or(0.0),
                })
                .map_err(|e| e.to_string())?,
        };
        let mut out = format!("{:.9} {:.9}", g.latitude_deg(), g.longitude_deg());
        if third.is_some() || !matches!(self, Converter::Lambert(_)) {
            let _ = write!(out, " {:.4}", g.height);
        }
        Ok(out)
    }
}

/// Runs `relais geo`.
pub(crate) fn run(args: &GeoArgs) -> ExitCode {
    let converter = match Converter::new(args) {
        Ok(c) => c,
        Err(message) => {
            eprintln!("relais geo: {message}");
            return ExitCode::from(2);
        }
    };
    let input: Box<dyn BufRead> = match &args.file {
        None => Box::new(BufReader::new(io::stdin())),
        Some(p) if p.as_os_str() == "-" => Box::new(BufReader::new(io::stdin())),
        Some(p) => match std::fs::File::open(p) {
            Ok(f) => Box::new(BufReader::new(f)),
            Err(e) => {
                eprintln!("relais geo: cannot open {}: {e}", p.display());
                return ExitCode::from(2);
            }
        },
    };
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let mut failures = 0usize;
    for (index, line) in input.lines().enumerate() {
        let number = index + 1;
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("relais geo: line {number}: cannot read: {e}");
                failures += 1;
                break;
            }
        };
        let data = line.split('#').next().unwrap_or("").trim();
        if data.is_empty() {
            continue;
        }
        let result = parse_numbers(data).and_then(|v| {
            if !(2..=3).contains(&v.len()) {
                return Err(format!("expected 2 or 3 numbers, found {}", v.len()));
            }
            if args.inverse {
                converter.inverse(&v)
            } else {
                converter.forward(&v)
            }
        });
        match result {
            Ok(text) => match relais::write_line(&mut out, text) {
                Ok(true) => {}
                // The reader has gone away (`| head`): it has what it wanted.
                Ok(false) => break,
                Err(e) => {
                    eprintln!("relais geo: cannot write the output: {e}");
                    return ExitCode::from(2);
                }
            },
            Err(message) => {
                eprintln!("relais geo: line {number}: {message}");
                failures += 1;
            }
        }
    }
    if let Err(e) = out.flush() {
        if e.kind() != io::ErrorKind::BrokenPipe {
            eprintln!("relais geo: cannot write the output: {e}");
            return ExitCode::from(2);
        }
    }
    if failures > 0 {
        eprintln!("relais geo: {failures} line(s) not converted");
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
