//! gpsd's NMEA regression logs (../shared/corpus/nmea, not in this repository) through the
//! framer: every line pynmea2 accepts with its checksum check is a sentence here, in
//! order (fixtures/nmea/pynmea2_accepts.py lists them by line number).

use relais_nmea::{Framed, Framer};
use std::path::PathBuf;

fn corpus() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/nmea"
    ));
    dir.is_dir().then_some(dir)
}

/// fixtures/nmea/pynmea2_accepts.json: pynmea2's accepted line numbers and values.
fn oracle() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/nmea/pynmea2_accepts.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("oracle")).expect("JSON")
}

/// Line `number` of a log as pynmea2 saw it: CR dropped, leading white space skipped.
fn line_text<'a>(lines: &[&'a [u8]], number: usize) -> &'a str {
    let line = lines[number];
    std::str::from_utf8(line.strip_suffix(b"\r").unwrap_or(line))
        .expect("ASCII")
        .trim_start()
}

#[test]
fn every_sentence_pynmea2_accepts_is_framed() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let oracle = oracle();
    let logs = oracle["logs"].as_object().expect("logs");
    assert!(logs.len() >= 10);
    for (name, entry) in logs {
        let bytes = std::fs::read(dir.join(name)).expect("log");
        let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
        let expected: Vec<String> = entry["accepted"]
            .as_array()
            .expect("accepted")
            .iter()
            .map(|n| line_text(&lines, n.as_u64().expect("line number") as usize).to_string())
            .collect();
        // gpsd's '#' header lines are the log format's comments, not receiver output.
        let mut stream = Vec::with_capacity(bytes.len());
        for line in &lines {
            if !line.starts_with(b"#") {
                stream.extend_from_slice(line);
                stream.push(b'\n');
            }
        }
        let mut framer = Framer::<160>::new();
        let mut ours = Vec::new();
        for &b in &stream {
            if let Some(Framed::Sentence(s)) = framer.push(b) {
                ours.push(s.to_string());
            }
        }
        // pynmea2's sentences, in order, are a subsequence of ours.
        let mut it = ours.iter();
        for e in &expected {
            assert!(it.any(|o| o == e), "{name}: pynmea2's {e:?} not framed");
        }
        let stats = framer.stats();
        eprintln!(
            "{name}: {} framed ({} by pynmea2), rejected {:?}",
            ours.len(),
            expected.len(),
            stats
        );
        if name == "isync.log" {
            // The injected collision "$GPGSV,…,0$PTNTA,…*18": pynmea2 drops the whole line;
            // here the GSV cut short is the one rejection, and the PTNTA sentence behind it
            // (its checksum is right) is recovered.
            assert_eq!((stats.truncated, stats.rejected()), (1, 1), "{stats:?}");
            assert_eq!(ours.len(), expected.len() + 1);
            assert!(ours.iter().any(|s| s.starts_with("$PTNTA,20160203131539")));
        } else {
            assert_eq!(stats.rejected(), 0, "{name}: {stats:?}");
            assert_eq!(ours.len(), expected.len(), "{name}");
        }
    }
}

#[test]
fn gst_and_hdt_fields_equal_pynmea2s() {
    use relais_nmea::{parse_gst, parse_hdt, Sentence};
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let oracle = oracle();
    let mut checked = (0, 0);
    for (name, entry) in oracle["logs"].as_object().expect("logs") {
        let bytes = std::fs::read(dir.join(name)).expect("log");
        let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
        for (number, v) in entry["values"].as_object().expect("values") {
            if v.get("GST").is_none() && v.get("HDT").is_none() {
                continue;
            }
            let line = line_text(&lines, number.parse().expect("line number"));
            let s = Sentence::split(line).expect("sentence");
            let want: Vec<Option<f64>> = v
                .as_object()
                .and_then(|o| o.values().next())
                .and_then(|a| a.as_array())
                .expect("numbers")
                .iter()
                .map(|x| x.as_f64())
                .collect();
            let got: Vec<Option<f64>> = if v.get("GST").is_some() {
                checked.0 += 1;
                let g = parse_gst(&s).unwrap_or_else(|e| panic!("{name}:{number} {line}: {e}"));
                vec![
                    g.rms,
                    g.major,
                    g.minor,
                    g.orientation_deg,
                    g.lat,
                    g.lon,
                    g.alt,
                ]
            } else {
                checked.1 += 1;
                vec![
                    parse_hdt(&s)
                        .unwrap_or_else(|e| panic!("{name}:{number} {line}: {e}"))
                        .heading_deg,
                ]
            };
            for (g, w) in got.iter().zip(&want) {
                match (g, w) {
                    (Some(a), Some(b)) => assert!(
                        (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                        "{name}:{number} {line}"
                    ),
                    (None, None) => {}
                    _ => panic!("{name}:{number} {line}: {got:?} vs {want:?}"),
                }
            }
        }
    }
    eprintln!(
        "{} GST and {} HDT sentences equal pynmea2's",
        checked.0, checked.1
    );
    assert!(checked.0 > 150 && checked.1 > 150);
}

#[test]
fn every_accepted_sentence_decodes_and_positions_equal_pynmea2s() {
    use relais_nmea::{decode, Decoded};
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let oracle = oracle();
    let (mut decoded, mut unsupported, mut positions) = (0, 0, 0);
    let mut failures = Vec::new();
    for (name, entry) in oracle["logs"].as_object().expect("logs") {
        let bytes = std::fs::read(dir.join(name)).expect("log");
        let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
        let values = entry["values"].as_object().expect("values");
        for n in entry["accepted"].as_array().expect("accepted") {
            let number = n.as_u64().expect("line") as usize;
            let line = line_text(&lines, number);
            match decode(line) {
                Ok(Decoded::Unsupported | Decoded::Proprietary) => unsupported += 1,
                Ok(d) => {
                    decoded += 1;
                    let (lat, lon) = match &d {
                        Decoded::Gga(g) => (g.lat, g.lon),
                        Decoded::Rmc(r) => (r.lat, r.lon),
                        Decoded::Gll(g) => (g.lat, g.lon),
                        _ => (None, None),
                    };
                    let positional =
                        matches!(d, Decoded::Gga(_) | Decoded::Rmc(_) | Decoded::Gll(_));
                    if let Some(v) = values.get(&number.to_string()).filter(|_| positional) {
                        let want: Vec<Option<f64>> = v
                            .as_object()
                            .and_then(|o| o.values().next())
                            .and_then(|a| a.as_array())
                            .expect("lat lon")
                            .iter()
                            .map(|x| x.as_f64())
                            .collect();
                        for (g, w) in [lat, lon].iter().zip(&want) {
                            match (g, w) {
                                (Some(a), Some(b)) => {
                                    assert!(
                                        (a - b).abs() < 1e-9,
                                        "{name}:{number} {line}: {a} vs {b}"
                                    )
                                }
                                (None, None) => {}
                                _ => panic!("{name}:{number} {line}: {lat:?} {lon:?} vs {want:?}"),
                            }
                        }
                        positions += 1;
                    }
                }
                Err(e) => failures.push(format!("{name}:{number} {line}: {e}")),
            }
        }
    }
    eprintln!("{decoded} decoded, {unsupported} of unsupported types, {positions} positions equal pynmea2's");
    for f in failures.iter().take(30) {
        eprintln!("{f}");
    }
    assert!(failures.is_empty(), "{} refused", failures.len());
    assert!(decoded > 4000 && positions > 1000);
}

#[test]
fn fixes_agree_with_gpsd() {
    use relais_nmea::{decode, FixAssembler, Framed, Framer};
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let (mut matched, mut worst) = (0usize, 0.0f64);
    let (mut speeds, mut worst_speed, mut worst_track) = (0usize, 0.0f64, 0.0f64);
    for entry in std::fs::read_dir(&dir).expect("corpus") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "log") {
            continue;
        }
        let bytes = std::fs::read(&path).expect("log");
        let mut framer = Framer::<160>::new();
        let mut assembler = FixAssembler::new();
        let mut fixes = Vec::new();
        for line in bytes
            .split(|&b| b == b'\n')
            .filter(|l| !l.starts_with(b"#"))
        {
            for &b in line.iter().chain(b"\n") {
                if let Some(Framed::Sentence(s)) = framer.push(b) {
                    if let Ok(d) = decode(s) {
                        fixes.extend(assembler.push(&d));
                    }
                }
            }
        }
        fixes.extend(assembler.finish());
        for f in &fixes {
            for v in [f.lat, f.lon, f.alt_msl, f.hdop].into_iter().flatten() {
                assert!(v.is_finite(), "{path:?}: {f:?}");
            }
        }
        // gpsd's TPV reports: time of day and position to 9 decimals.
        let chk = std::fs::read_to_string(path.with_extension("log.chk")).expect("chk");
        for line in chk.lines().filter(|l| l.contains("\"class\":\"TPV\"")) {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
                continue;
            };
            let (Some(lat), Some(lon), Some(time)) =
                (v["lat"].as_f64(), v["lon"].as_f64(), v["time"].as_str())
            else {
                continue;
            };
            let Some(clock) = time.split('T').nth(1) else {
                continue;
            };
            let parts: Vec<f64> = clock
                .trim_end_matches('Z')
                .split(':')
                .filter_map(|p| p.parse().ok())
                .collect();
            if parts.len() != 3 {
                continue;
            }
            let t = parts[0] * 3600.0 + parts[1] * 60.0 + parts[2];
            if let Some(f) = fixes
                .iter()
                .find(|f| f.time_s.is_some_and(|ft| (ft - t).abs() < 2e-3) && f.lat.is_some())
            {
                let d = (f.lat.unwrap_or(0.0) - lat)
                    .abs()
                    .max((f.lon.unwrap_or(0.0) - lon).abs());
                worst = worst.max(d);
                matched += 1;
                // gpsd's speed over ground (m/s, 3 decimals) and track (degrees). For
                // three receivers gpsd reports a speed differenced from the positions
                // instead of the one the receiver sent (beidou-bd: RMC 0.30 kn where the
                // TPV says 33 m/s; hemi: VTG 0.00 kn, TPV 0.28 m/s): not compared.
                let differenced = ["beidou-bd.log", "beidou-gb.log", "hemi.log"]
                    .iter()
                    .any(|n| path.ends_with(n));
                if let (Some(ours), Some(theirs), false) =
                    (f.speed_m_s, v["speed"].as_f64(), differenced)
                {
                    worst_speed = worst_speed.max((ours - theirs).abs());
                    speeds += 1;
                }
                if let (Some(ours), Some(theirs)) = (f.course_deg, v["track"].as_f64()) {
                    let d = (ours - theirs).rem_euclid(360.0);
                    worst_track = worst_track.max(d.min(360.0 - d));
                }
            }
        }
    }
    eprintln!(
        "{matched} fixes matched gpsd's TPV; worst difference {worst:e}°; {speeds} speeds, worst {worst_speed:e} m/s, worst track {worst_track:e}°"
    );
    assert!(
        matched > 400 && worst <= 1e-9,
        "{matched} matched, worst {worst}"
    );
    assert!(
        speeds > 100 && worst_speed <= 6e-4 && worst_track <= 1e-3,
        "{speeds} speeds, worst {worst_speed} m/s, track {worst_track}°"
    );
}

/// Our value of the field pynmea2's oracle names, as JSON.
fn ours(d: &relais_nmea::Decoded, field: &str) -> serde_json::Value {
    use relais_nmea::Decoded;
    use serde_json::json;
    let date = |d: Option<(u16, u8, u8)>| d.map(|(y, m, d)| format!("{y:04}-{m:02}-{d:02}"));
    let letter = |c: Option<u8>| c.map(|c| char::from(c).to_string());
    match (d, field) {
        (Decoded::Gga(g), "time_s") => json!(g.time_s),
        (Decoded::Gga(g), "lat") => json!(g.lat),
        (Decoded::Gga(g), "lon") => json!(g.lon),
        (Decoded::Gga(g), "quality") => json!(g.quality.map(f64::from)),
        (Decoded::Gga(g), "satellites") => json!(g.satellites.map(f64::from)),
        (Decoded::Gga(g), "hdop") => json!(g.hdop),
        (Decoded::Gga(g), "alt_msl") => json!(g.alt_msl),
        (Decoded::Gga(g), "geoid_sep") => json!(g.geoid_sep),
        (Decoded::Rmc(r), "time_s") => json!(r.time_s),
        (Decoded::Rmc(r), "lat") => json!(r.lat),
        (Decoded::Rmc(r), "lon") => json!(r.lon),
        (Decoded::Rmc(r), "status") => json!(letter(r.status)),
        (Decoded::Rmc(r), "speed_knots") => json!(r.speed_knots),
        (Decoded::Rmc(r), "course_deg") => json!(r.course_deg),
        (Decoded::Rmc(r), "date") => json!(date(r.date)),
        (Decoded::Gll(g), "time_s") => json!(g.time_s),
        (Decoded::Gll(g), "lat") => json!(g.lat),
        (Decoded::Gll(g), "lon") => json!(g.lon),
        (Decoded::Gll(g), "status") => json!(letter(g.status)),
        (Decoded::Gns(g), "time_s") => json!(g.time_s),
        (Decoded::Gns(g), "lat") => json!(g.lat),
        (Decoded::Gns(g), "lon") => json!(g.lon),
        (Decoded::Gns(g), "satellites") => json!(g.satellites.map(f64::from)),
        (Decoded::Gns(g), "hdop") => json!(g.hdop),
        (Decoded::Gns(g), "alt_msl") => json!(g.alt_msl),
        (Decoded::Gns(g), "geoid_sep") => json!(g.geoid_sep),
        (Decoded::Gsa(g), "fix_type") => json!(g.fix_type.map(f64::from)),
        (Decoded::Gsa(g), "pdop") => json!(g.pdop),
        (Decoded::Gsa(g), "hdop") => json!(g.hdop),
        (Decoded::Gsa(g), "vdop") => json!(g.vdop),
        (Decoded::Vtg(v), "course_true_deg") => json!(v.course_true_deg),
        (Decoded::Vtg(v), "course_magnetic_deg") => json!(v.course_magnetic_deg),
        (Decoded::Vtg(v), "speed_knots") => json!(v.speed_knots),
        (Decoded::Vtg(v), "speed_kmh") => json!(v.speed_kmh),
        (Decoded::Zda(z), "time_s") => json!(z.time_s),
        _ => json!("not read"),
    }
}

fn agree(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9 * x.abs().max(1.0),
        _ => a == b,
    }
}

/// Every field relais-nmea reads in GGA, RMC, GLL, GNS, GSA, VTG and ZDA against
/// pynmea2's value of it (fixtures/nmea/pynmea2_accepts.py): at least 99 % agree (all of
/// them on these logs; a field pynmea2 converts but relais finds out of range would
/// differ).
#[test]
fn fields_agree_with_pynmea2s() {
    use relais_nmea::decode;
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let oracle = oracle();
    let (mut same, mut all) = (0usize, 0usize);
    let mut differ = Vec::new();
    for (name, entry) in oracle["logs"].as_object().expect("logs") {
        let bytes = std::fs::read(dir.join(name)).expect("log");
        let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
        for (number, v) in entry["fields"].as_object().expect("fields") {
            let line = line_text(&lines, number.parse().expect("line number"));
            let d = decode(line).unwrap_or_else(|e| panic!("{name}:{number} {line}: {e}"));
            for (field, want) in v["fields"].as_object().expect("fields") {
                all += 1;
                let got = ours(&d, field);
                if agree(&got, want) {
                    same += 1;
                } else {
                    differ.push(format!(
                        "{name}:{number} {field}: ours {got}, pynmea2 {want} ({line})"
                    ));
                }
            }
        }
    }
    eprintln!("{same} of {all} fields equal pynmea2's");
    for d in differ.iter().take(20) {
        eprintln!("  {d}");
    }
    assert!(all > 10_000, "{all} fields");
    assert!(same * 100 >= all * 99, "{same} of {all}");
}

/// One fix per position epoch: the epochs counted from pynmea2's fields (the distinct
/// times of the sentences with a usable position — GGA or GNS of non-zero quality, RMC or
/// GLL of status A — in each log) against the fixes of `FixAssembler`, within one epoch
/// at each end of a log.
#[test]
fn every_position_epoch_gives_one_fix() {
    use relais_nmea::{decode, FixAssembler, Framed, Framer};
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/nmea is absent on this machine");
        return;
    };
    let oracle = oracle();
    let mut total = 0;
    for (name, entry) in oracle["logs"].as_object().expect("logs") {
        let mut numbers: Vec<(usize, &serde_json::Value)> = entry["fields"]
            .as_object()
            .expect("fields")
            .iter()
            .map(|(k, v)| (k.parse().expect("line"), v))
            .collect();
        numbers.sort_by_key(|(n, _)| *n);
        let mut times: Vec<f64> = Vec::new();
        for (_, v) in numbers {
            let f = &v["fields"];
            let usable = f["lat"].is_number()
                && f["lon"].is_number()
                && f["quality"].as_f64() != Some(0.0)
                && f["status"].as_str() != Some("V");
            if let (true, Some(t)) = (usable, f["time_s"].as_f64()) {
                if times.last().is_none_or(|l| (l - t).abs() > 1e-3) && !times.contains(&t) {
                    times.push(t);
                }
            }
        }
        let bytes = std::fs::read(dir.join(name)).expect("log");
        let (mut framer, mut assembler, mut fixes) =
            (Framer::<160>::new(), FixAssembler::new(), 0usize);
        for line in bytes
            .split(|&b| b == b'\n')
            .filter(|l| !l.starts_with(b"#"))
        {
            for &b in line.iter().chain(b"\n") {
                if let Some(Framed::Sentence(s)) = framer.push(b) {
                    if let Ok(d) = decode(s) {
                        fixes += usize::from(assembler.push(&d).is_some());
                    }
                }
            }
        }
        fixes += usize::from(assembler.finish().is_some());
        eprintln!("{name}: {} position epochs, {fixes} fixes", times.len());
        assert!(
            fixes.abs_diff(times.len()) <= 2,
            "{name}: {} position epochs, {fixes} fixes",
            times.len()
        );
        total += fixes;
    }
    assert!(total > 400, "{total} fixes");
}
