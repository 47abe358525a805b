//! MTData2 and configuration messages against the real captures of ../shared/corpus/mti
//! (einride/xsens-go's `output.golden` and `outputconfig.golden`, written by its own
//! decoder), typed-message round trips and the packet writer at every precision.

use proptest::prelude::*;
use relais_mti::{
    output_mode, output_settings, packets, Baudrate, CoordinateFrame, DataId, Decoder, ErrorCode,
    FirmwareRevision, ImuSample, Layout, LegacyConfig, LegacyError, Message, MtData2Error,
    MtData2Writer, Orientation, OutputConfiguration, OutputEntry, Packet, Precision, Quantity,
    UtcTime, Value, BID_MASTER, RATE_MAX,
};
use std::path::PathBuf;

fn corpus() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/mti"
    ));
    dir.is_dir().then_some(dir)
}

fn frames(bytes: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    d.feed(bytes, |f| out.push((f.mid, f.data.to_vec())));
    d.finish(|f| out.push((f.mid, f.data.to_vec())));
    out
}

/// einride/xsens-go's names.
fn go_name(q: Quantity) -> &'static str {
    match q {
        Quantity::UtcTime => "UTCTime",
        Quantity::PositionEcef => "PositionECEF",
        Quantity::GnssPvtData => "GNSSPVTData",
        Quantity::GnssSatInfo => "GNSSSatInfo",
        other => other.name(),
    }
}

fn go_precision(p: Precision) -> &'static str {
    match p {
        Precision::Float32 => "Float32",
        Precision::Fp1220 => "FP1220",
        Precision::Fp1632 => "FP1632",
        Precision::Float64 => "Float64",
    }
}

fn go_header(id: DataId) -> String {
    let q = id.quantity().expect("every XDI of the captures is known");
    match q.layout() {
        Layout::Reals(_) if q.has_frame() && q != Quantity::FreeAcceleration => {
            let frame = match id.frame() {
                Some(CoordinateFrame::Enu) => "EastNorthUp",
                Some(CoordinateFrame::Ned) => "NorthEastDown",
                Some(CoordinateFrame::Nwu) => "NorthWestUp",
                None => "?",
            };
            format!("{}({frame},{})", go_name(q), go_precision(id.precision()))
        }
        Layout::Reals(_) => format!("{}({})", go_name(q), go_precision(id.precision())),
        _ => go_name(q).to_string(),
    }
}

/// RFC 3339 with the fraction's trailing zeros dropped, as Go prints it.
fn rfc3339(t: &UtcTime) -> String {
    let mut s = format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
        t.calendar.year,
        t.calendar.month,
        t.calendar.day,
        t.calendar.hour,
        t.calendar.minute,
        t.calendar.second
    );
    if t.nanos != 0 {
        let frac = format!("{:09}", t.nanos);
        s.push('.');
        s.push_str(frac.trim_end_matches('0'));
    }
    s.push('Z');
    s
}

/// A golden value line: a label (may be empty) and its text.
type Line = (String, String);

fn our_lines(p: &Packet<'_>) -> Vec<Line> {
    let q = p.quantity.unwrap();
    let unlabelled = |v: String| vec![(String::new(), v)];
    match p.value {
        Value::Reals(r) => {
            let labels: &[&str] = match (q, r.as_slice().len()) {
                (Quantity::LatLon, _) => &["Lat", "Lon"],
                (_, 1) => &[""],
                (_, 3) => &["X", "Y", "Z"],
                (_, 4) => &["Q0", "Q1", "Q2", "Q3"],
                _ => &["A", "B", "C", "D", "E", "F", "G", "H", "I"],
            };
            labels
                .iter()
                .zip(r.as_slice())
                .map(|(l, v)| (l.to_string(), format!("{v}")))
                .collect()
        }
        Value::Unsigned(v) => match q {
            Quantity::StatusWord => unlabelled(format!("{v:032b}")),
            Quantity::StatusByte => unlabelled(format!("{v:08b}")),
            _ => unlabelled(v.to_string()),
        },
        Value::UtcTime(t) => unlabelled(rfc3339(&t)),
        Value::GnssPvt(g) => {
            let fields: [(&str, i64); 35] = [
                ("ITOW", g.itow_ms.into()),
                ("Year", g.calendar.year.into()),
                ("Month", g.calendar.month.into()),
                ("Day", g.calendar.day.into()),
                ("Hour", g.calendar.hour.into()),
                ("Min", g.calendar.minute.into()),
                ("Sec", g.calendar.second.into()),
                ("Valid", g.valid.into()),
                ("TAcc", g.time_accuracy_ns.into()),
                ("Nano", g.nano.into()),
                ("FixType", g.fix_type.into()),
                ("Flags", g.flags.into()),
                ("NumSV", g.num_sv.into()),
                ("Reserved1", g.reserved.into()),
                ("Lon", g.lon_1e7.into()),
                ("Lat", g.lat_1e7.into()),
                ("Height", g.height_mm.into()),
                ("HMSL", g.height_msl_mm.into()),
                ("HAcc", g.horizontal_accuracy_mm.into()),
                ("VAcc", g.vertical_accuracy_mm.into()),
                ("VelN", g.vel_n_mm_s.into()),
                ("VelE", g.vel_e_mm_s.into()),
                ("VelD", g.vel_d_mm_s.into()),
                ("GSpeed", g.ground_speed_mm_s.into()),
                ("HeadMot", g.heading_motion_1e5.into()),
                ("SAcc", g.speed_accuracy_mm_s.into()),
                ("HeadAcc", g.heading_accuracy_1e5.into()),
                ("HeadVeh", g.heading_vehicle_1e5.into()),
                ("GDOP", g.gdop.into()),
                ("PDOP", g.pdop.into()),
                ("TDOP", g.tdop.into()),
                ("VDOP", g.vdop.into()),
                ("HDOP", g.hdop.into()),
                ("NDOP", g.ndop.into()),
                ("EDOP", g.edop.into()),
            ];
            fields
                .iter()
                .map(|(l, v)| (l.to_string(), v.to_string()))
                .collect()
        }
        Value::GnssSatInfo(s) => vec![
            ("ITOW".into(), s.itow_ms.to_string()),
            ("NumSVS".into(), s.num_svs.to_string()),
            ("Res1".into(), "0".into()),
            ("Res2".into(), "0".into()),
            ("Res3".into(), "0".into()),
        ],
        Value::Bytes(_) => panic!("raw packet in a capture"),
    }
}

/// The golden file as frames of (header, lines).
fn golden_blocks(text: &str) -> Vec<Vec<(String, Vec<Line>)>> {
    text.split("\n\n")
        .filter(|b| !b.trim().is_empty())
        .map(|block| {
            let mut packets: Vec<(String, Vec<Line>)> = Vec::new();
            for line in block.lines() {
                if let Some(value) = line.strip_prefix("  ") {
                    let (label, v) = match value.split_once(':') {
                        // UTC times contain ':' but start with a digit.
                        Some((l, v)) if !l.starts_with(|c: char| c.is_ascii_digit()) => {
                            (l.to_string(), v.to_string())
                        }
                        _ => (String::new(), value.to_string()),
                    };
                    packets.last_mut().unwrap().1.push((label, v));
                } else {
                    packets.push((line.trim_end_matches(':').to_string(), Vec::new()));
                }
            }
            packets
        })
        .collect()
}

/// Equal text, or equal numbers (the golden decoder prints shortest round-trip decimals,
/// as Rust does, so in practice the text is equal).
fn same(ours: &str, golden: &str) -> bool {
    ours == golden
        || matches!((ours.parse::<f64>(), golden.parse::<f64>()), (Ok(a), Ok(b)) if a == b)
}

#[test]
fn einride_outputs_decode_to_their_golden_values_at_every_precision() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    let mut precisions_seen = std::collections::BTreeSet::new();
    for n in 1..=5 {
        let case = dir.join(format!("einride-{n}"));
        let bytes = std::fs::read(case.join("output.bin")).unwrap();
        let golden = golden_blocks(&std::fs::read_to_string(case.join("output.golden")).unwrap());
        let ours: Vec<Vec<u8>> = frames(&bytes)
            .into_iter()
            .filter(|(mid, _)| *mid == 0x36)
            .map(|(_, d)| d)
            .collect();
        assert_eq!(ours.len(), golden.len(), "einride-{n}: frames");
        let mut values = 0usize;
        for (k, (payload, gold)) in ours.iter().zip(&golden).enumerate() {
            let decoded: Vec<Packet<'_>> = packets(payload).collect::<Result<_, _>>().unwrap();
            assert_eq!(decoded.len(), gold.len(), "einride-{n} frame {k}: packets");
            for (p, (header, lines)) in decoded.iter().zip(gold) {
                assert_eq!(&go_header(p.id), header, "einride-{n} frame {k}");
                if matches!(p.value, Value::Reals(_)) {
                    precisions_seen.insert(go_precision(p.id.precision()));
                }
                let mine = our_lines(p);
                assert_eq!(mine.len(), lines.len(), "einride-{n} frame {k} {header}");
                for ((l1, v1), (l2, v2)) in mine.iter().zip(lines) {
                    assert_eq!(l1, l2, "einride-{n} frame {k} {header}");
                    assert!(
                        same(v1, v2),
                        "einride-{n} frame {k} {header} {l1}: ours {v1}, golden {v2}"
                    );
                    values += 1;
                }
            }
        }
        eprintln!("einride-{n}: {} frames, {values} values equal", ours.len());
    }
    assert_eq!(precisions_seen.len(), 4, "{precisions_seen:?}");
}

#[test]
fn einride_output_configurations_decode_to_their_golden_entries() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    for n in 1..=5 {
        let case = dir.join(format!("einride-{n}"));
        let text = std::fs::read_to_string(case.join("outputconfig.golden")).unwrap();
        let golden: Vec<(String, Vec<Line>)> = golden_blocks(&text).concat();
        let raw = std::fs::read(case.join("outputconfig.bin")).unwrap();
        // The capture is the bare payload of a SetOutputConfiguration.
        let mut buf = vec![0u8; raw.len() + 7];
        let len = relais_mti::encode(BID_MASTER, 0xC0, &raw, &mut buf).unwrap();
        let msgs = frames(&buf[..len]);
        let frame = relais_mti::Frame {
            bid: BID_MASTER,
            mid: msgs[0].0,
            data: &msgs[0].1,
        };
        let Ok(Message::SetOutputConfiguration(entries)) = Message::decode(&frame) else {
            panic!("einride-{n}: not a SetOutputConfiguration");
        };
        assert_eq!(entries.len(), golden.len());
        for (e, (header, lines)) in entries.iter().zip(&golden) {
            assert_eq!(&go_header(e.id), header);
            let rate = if e.rate_hz == RATE_MAX {
                "Max".to_string()
            } else {
                format!("{} Hz", e.rate_hz)
            };
            assert_eq!(lines, &[(String::new(), rate)]);
        }
        // And it encodes back to the same bytes.
        let mut again = vec![0u8; buf.len()];
        let m = Message::SetOutputConfiguration(entries)
            .encode(BID_MASTER, &mut again)
            .unwrap();
        assert_eq!(&again[..m], &buf[..len]);
    }
}

#[test]
fn typed_messages_encode_golden_bytes_and_round_trip() {
    let golden: [(Message<'_>, &[u8]); 6] = [
        (Message::GoToConfig, &[0xFA, 0xFF, 0x30, 0x00, 0xD1]),
        (Message::GoToConfigAck, &[0xFA, 0xFF, 0x31, 0x00, 0xD0]),
        (Message::GoToMeasurement, &[0xFA, 0xFF, 0x10, 0x00, 0xF1]),
        (Message::ReqDeviceId, &[0xFA, 0xFF, 0x00, 0x00, 0x01]),
        (
            Message::ReqFirmwareRevision,
            &[0xFA, 0xFF, 0x12, 0x00, 0xEF],
        ),
        (
            Message::SetBaudrate(Baudrate::B921600),
            &[0xFA, 0xFF, 0x18, 0x01, 0x80, 0x68],
        ),
    ];
    for (msg, bytes) in &golden {
        let mut buf = [0u8; 16];
        let n = msg.encode(BID_MASTER, &mut buf).unwrap();
        assert_eq!(&buf[..n], *bytes, "{}", msg.name());
    }
    let mut config = OutputConfiguration::new();
    for (q, rate) in [
        (Quantity::PacketCounter, RATE_MAX),
        (Quantity::Quaternion, 100),
    ] {
        let id = DataId::new(q, CoordinateFrame::Ned, Precision::Fp1632);
        config.push(OutputEntry { id, rate_hz: rate }).unwrap();
    }
    let all = [
        Message::WakeUp,
        Message::WakeUpAck,
        Message::GoToMeasurementAck,
        Message::Reset,
        Message::ResetAck,
        Message::DeviceId(0x0370_0123),
        Message::ReqProductCode,
        Message::ProductCode("MTi-G-28A53G35"),
        Message::FirmwareRevision(FirmwareRevision {
            major: 1,
            minor: 2,
            revision: 3,
            build: None,
            svn: None,
        }),
        Message::FirmwareRevision(FirmwareRevision {
            major: 4,
            minor: 7,
            revision: 2,
            build: Some(51),
            svn: Some(88_000),
        }),
        Message::ReqOutputConfiguration,
        Message::SetOutputConfiguration(config.clone()),
        Message::OutputConfiguration(config),
        Message::ReqOutputMode,
        Message::SetOutputMode(0x0006),
        Message::OutputModeAck(None),
        Message::OutputModeAck(Some(0x0006)),
        Message::ReqOutputSettings,
        Message::SetOutputSettings(0x8000_0105),
        Message::OutputSettingsAck(Some(1)),
        Message::ReqPeriod,
        Message::SetPeriod(1152),
        Message::PeriodAck(None),
        Message::ReqBaudrate,
        Message::BaudrateAck(Some(Baudrate::B115200)),
        Message::Error(ErrorCode(0x04)),
        Message::MtData(&[1, 2, 3]),
        Message::MtData2(&[0x10, 0x20, 0x02, 0, 1]),
        Message::Other {
            mid: 0x64,
            data: &[0, 2],
        },
    ];
    for msg in &all {
        let mut buf = [0u8; 256];
        let n = msg.encode(BID_MASTER, &mut buf).unwrap();
        let mut d = Decoder::new();
        let mut back = Vec::new();
        d.feed(&buf[..n], |f| {
            back.push(format!("{:?}", Message::decode(&f)))
        });
        assert_eq!(back, [format!("{:?}", Ok::<_, ()>(msg.clone()))]);
    }
    assert_eq!(ErrorCode(0x04).description(), Some("invalid message"));
    assert_eq!(Baudrate::from_code(0x0A), Some(Baudrate::B921600));
    assert_eq!(Baudrate::from_bps(115_200).map(Baudrate::code), Some(0x02));
}

#[test]
fn malformed_messages_and_packets_are_typed_errors() {
    let f = |mid, data: &'static [u8]| relais_mti::Frame {
        bid: BID_MASTER,
        mid,
        data,
    };
    use relais_mti::MessageError::*;
    assert_eq!(
        Message::decode(&f(0x30, &[1])),
        Err(BadLength { mid: 0x30, len: 1 })
    );
    assert_eq!(
        Message::decode(&f(0x01, &[1, 2])),
        Err(BadLength { mid: 0x01, len: 2 })
    );
    assert_eq!(
        Message::decode(&f(0x18, &[0x55])),
        Err(UnknownBaudrate(0x55))
    );
    assert_eq!(Message::decode(&f(0x1D, &[0xC3, 0xA9])), Err(NotAscii));
    assert_eq!(
        Message::decode(&f(0xC0, &[0, 1, 2])),
        Err(BadLength { mid: 0xC0, len: 3 })
    );
    // A quaternion packet announcing 12 bytes, a truncated header, a truncated packet,
    // and the reserved frame bits.
    let bad_size = [0x20, 0x10, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    assert!(matches!(
        packets(&bad_size).next(),
        Some(Err(MtData2Error::BadSize { size: 12, .. }))
    ));
    assert_eq!(
        packets(&[0x10, 0x20]).next(),
        Some(Err(MtData2Error::Truncated { offset: 0 }))
    );
    assert_eq!(
        packets(&[0x10, 0x20, 0x02, 0x00]).next(),
        Some(Err(MtData2Error::Truncated { offset: 0 }))
    );
    let reserved = [0x20, 0x3C, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    assert!(matches!(
        packets(&reserved).next(),
        Some(Err(MtData2Error::ReservedFrame { .. }))
    ));
    // The iterator stops after the first error.
    assert_eq!(packets(&[0x10, 0x20]).count(), 1);
    // Unknown identifiers are skipped by their size and reported.
    let unknown = [0x0F, 0x00, 0x01, 0xAB, 0x10, 0x20, 0x02, 0x00, 0x05];
    let all: Vec<_> = packets(&unknown).collect::<Result<_, _>>().unwrap();
    assert_eq!(all[0].quantity, None);
    assert_eq!(all[0].value, Value::Bytes(&[0xAB]));
    assert_eq!(all[1].value, Value::Unsigned(5));
    // Writer range checks.
    let mut buf = [0u8; 8];
    let mut w = MtData2Writer::new(&mut buf);
    let id = DataId::new(
        Quantity::Temperature,
        CoordinateFrame::Enu,
        Precision::Fp1220,
    );
    assert_eq!(w.reals(id, &[4096.0]), Err(MtData2Error::OutOfRange { id }));
    assert_eq!(
        w.reals(id, &[f64::NAN]),
        Err(MtData2Error::OutOfRange { id })
    );
    assert_eq!(
        w.reals(id, &[1.0, 2.0]),
        Err(MtData2Error::WrongLayout { id })
    );
    assert!(w.is_empty());
}

#[test]
fn imu_samples_of_a_capture_agree_between_quaternion_matrix_and_euler() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    let mut compared = 0;
    for n in 1..=5 {
        let bytes = std::fs::read(dir.join(format!("einride-{n}/output.bin"))).unwrap();
        let mut last_fine = None;
        for (mid, payload) in frames(&bytes) {
            if mid != 0x36 {
                continue;
            }
            let s = ImuSample::from_mtdata2(&payload).unwrap();
            // GNSS frames carry the (earlier) time of the GNSS solution.
            if s.gnss_pvt.is_some() || s.acceleration.is_none() && s.orientation.is_none() {
                continue;
            }
            let fine = s.sample_time_fine.unwrap();
            if let Some(prev) = last_fine {
                assert!(fine > prev && fine - prev <= 100, "{prev} -> {fine}");
            }
            last_fine = Some(fine);
            let (mut quat, mut matrix, mut euler) = (None, None, None);
            for p in packets(&payload) {
                let p = p.unwrap();
                let frame = p.id.frame().unwrap();
                match (p.quantity, p.reals()) {
                    (Some(Quantity::Quaternion), Some(r)) => {
                        quat = Orientation::from_device_quaternion(r.try_into().unwrap(), frame)
                    }
                    (Some(Quantity::RotationMatrix), Some(r)) => {
                        matrix = Orientation::from_device_matrix(r.try_into().unwrap(), frame)
                    }
                    (Some(Quantity::EulerAngles), Some(r)) => {
                        euler = Orientation::from_euler_deg(r.try_into().unwrap(), frame)
                    }
                    _ => {}
                }
            }
            if let (Some(q), Some(m)) = (quat, matrix) {
                assert!(q.r_ig.angle_to(&m.r_ig) < 1e-5, "quaternion vs matrix");
                assert_eq!(s.orientation.unwrap().r_ig, q.r_ig);
                compared += 1;
            }
            if let (Some(e), Some(acc)) = (euler, s.acceleration) {
                // Gravity (up in ENU) seen in the sensor frame through the Euler
                // orientation is what the accelerometer of the same sample reads, to
                // within the vehicle's motion.
                let g = e.r_ig * nalgebra::Vector3::new(0.0, 0.0, 9.81);
                assert!((g - acc).norm() < 1.0, "{g} vs {acc}");
                compared += 1;
            }
        }
    }
    assert!(compared > 300, "{compared}");
}

#[test]
fn legacy_mtdata_default_layout_and_every_orientation_form_round_trip() {
    assert_eq!(LegacyConfig::default().data_len(), Ok(18));
    let r_ig = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let sample = ImuSample {
        orientation: Some(Orientation {
            r_ig,
            frame: CoordinateFrame::Enu,
        }),
        acceleration: Some(nalgebra::Vector3::new(0.1, -0.2, 9.8)),
        rate_of_turn: Some(nalgebra::Vector3::new(0.01, 0.02, -0.03)),
        magnetic_field: Some(nalgebra::Vector3::new(0.3, 0.1, -0.5)),
        temperature: Some(24.5),
        packet_counter: Some(65_000),
        ..ImuSample::default()
    };
    for orientation in [
        output_settings::ORIENTATION_QUATERNION,
        output_settings::ORIENTATION_EULER,
        output_settings::ORIENTATION_MATRIX,
    ] {
        for format in [0, output_settings::FORMAT_FP1220] {
            let config = LegacyConfig {
                mode: output_mode::TEMPERATURE | output_mode::CALIBRATED | output_mode::ORIENTATION,
                settings: output_settings::TIMESTAMP_COUNTER | orientation | format,
            };
            let mut buf = [0u8; 128];
            let n = config.encode(&sample, &mut buf).unwrap();
            assert_eq!(Ok(n), config.data_len());
            let back = config.decode(&buf[..n]).unwrap();
            assert!(back.orientation.unwrap().r_ig.angle_to(&r_ig) < 1e-5);
            assert!((back.acceleration.unwrap() - sample.acceleration.unwrap()).norm() < 1e-5);
            assert!((back.temperature.unwrap() - 24.5).abs() < 1e-5);
            assert_eq!(back.packet_counter, Some(65_000));
            assert_eq!(
                config.decode(&buf[..n - 1]),
                Err(LegacyError::BadLength {
                    expected: n,
                    got: n - 1
                })
            );
        }
    }
    let raw_and_orientation = LegacyConfig {
        mode: output_mode::RAW | output_mode::ORIENTATION,
        settings: 0,
    };
    assert_eq!(
        raw_and_orientation.data_len(),
        Err(LegacyError::BadConfiguration)
    );
    let disabled = LegacyConfig {
        mode: output_mode::CALIBRATED,
        settings: output_settings::NO_MAG | output_settings::NO_GYR,
    };
    assert_eq!(disabled.data_len(), Ok(12));
}

fn quantum(p: Precision, v: f64) -> f64 {
    match p {
        Precision::Float32 => v.abs() * 6e-8,
        Precision::Fp1220 => 0.5 / 1_048_576.0,
        Precision::Fp1632 => 0.5 / 4_294_967_296.0,
        Precision::Float64 => 0.0,
    }
}

proptest! {
    #[test]
    fn every_real_quantity_round_trips_at_every_precision(
        values in proptest::collection::vec(-2000.0f64..2000.0, 9),
        frame in 0usize..3,
        precision in 0usize..4,
    ) {
        let frame = [CoordinateFrame::Enu, CoordinateFrame::Ned, CoordinateFrame::Nwu][frame];
        let precision = [Precision::Float32, Precision::Fp1220, Precision::Fp1632, Precision::Float64][precision];
        let mut buf = [0u8; 4096];
        let mut w = MtData2Writer::new(&mut buf);
        let mut written = Vec::new();
        for q in Quantity::ALL {
            if let Layout::Reals(n) = q.layout() {
                let id = DataId::new(*q, frame, precision);
                w.reals(id, &values[..n]).unwrap();
                written.push((id, n));
            }
        }
        let n = w.len();
        let decoded: Vec<Packet<'_>> = packets(&buf[..n]).collect::<Result<_, _>>().unwrap();
        prop_assert_eq!(decoded.len(), written.len());
        for (p, (id, len)) in decoded.iter().zip(&written) {
            prop_assert_eq!(p.id, *id);
            prop_assert_eq!(p.id.precision(), precision);
            if p.quantity.unwrap().has_frame() {
                prop_assert_eq!(p.id.frame(), Some(frame));
            }
            let r = p.reals().unwrap();
            prop_assert_eq!(r.len(), *len);
            for (a, b) in r.iter().zip(&values) {
                prop_assert!((a - b).abs() <= quantum(precision, *b), "{:?}: {} vs {}", p.quantity, a, b);
            }
        }
    }

    #[test]
    fn arbitrary_payloads_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let mut total = 0;
        for p in packets(&bytes) {
            total += 1;
            if let Ok(p) = p {
                // A decoded known packet has the shape of its layout.
                match p.quantity.map(Quantity::layout) {
                    Some(Layout::Reals(n)) => prop_assert_eq!(p.reals().map(<[f64]>::len), Some(n)),
                    Some(Layout::Unsigned(_)) => prop_assert!(matches!(p.value, Value::Unsigned(_))),
                    None => prop_assert!(matches!(p.value, Value::Bytes(_))),
                    _ => {}
                }
            }
        }
        prop_assert!(total <= bytes.len() / 3 + 1);
        let _ = relais_mti::ImuSample::from_mtdata2(&bytes);
    }
}
