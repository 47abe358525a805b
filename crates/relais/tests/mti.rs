//! `relais mti decode` on a constructed stream: garbage, a configuration exchange, an
//! MTData2 frame with an unknown identifier, a damaged frame and an Error message.

use relais_mti::{
    CoordinateFrame, DataId, ErrorCode, Message, MtData2Writer, Precision, Quantity, BID_MASTER,
};

fn relais_stdin(args: &[&str], input: &[u8]) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, input)
}

fn push(stream: &mut Vec<u8>, msg: &Message<'_>) {
    let mut buf = [0u8; 512];
    let n = msg.encode(BID_MASTER, &mut buf).unwrap();
    stream.extend_from_slice(&buf[..n]);
}

fn stream() -> Vec<u8> {
    let mut payload = [0u8; 128];
    let mut w = MtData2Writer::new(&mut payload);
    let id = |q| DataId::new(q, CoordinateFrame::Ned, Precision::Fp1220);
    w.unsigned(id(Quantity::PacketCounter), 17).unwrap();
    w.reals(id(Quantity::Quaternion), &[0.5, 0.5, -0.5, 0.5])
        .unwrap();
    w.raw(DataId(0x0F00), &[0xAB, 0xCD]).unwrap();
    let n = w.len();
    let mut s = b"garbage\xFA\xFF".to_vec();
    push(&mut s, &Message::GoToConfigAck);
    push(&mut s, &Message::MtData2(&payload[..n]));
    let mut damaged = Vec::new();
    push(&mut damaged, &Message::MtData2(&payload[..n]));
    damaged[8] ^= 0x40;
    s.extend_from_slice(&damaged);
    push(&mut s, &Message::Error(ErrorCode(0x04)));
    s
}

#[test]
fn decode_prints_frames_and_a_summary() {
    let (code, stdout, stderr) = relais_stdin(&["mti", "decode", "-"], &stream());
    assert_eq!(code, Some(0), "{stderr}");
    let v: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(v.len(), 3, "{stdout}");
    assert_eq!(v[0]["name"], "GoToConfigAck");
    assert_eq!(v[1]["mid"], 54);
    let p = &v[1]["packets"];
    assert_eq!(p["PacketCounter"], 17);
    assert_eq!(p["Quaternion"], serde_json::json!([0.5, 0.5, -0.5, 0.5]));
    assert_eq!(p["frames"]["Quaternion"], "NED");
    assert_eq!(p["unknown"][0]["xdi"], 0x0F00);
    assert_eq!(p["unknown"][0]["data"], "abcd");
    assert_eq!(v[2]["name"], "Error");
    assert_eq!(v[2]["value"]["description"], "invalid message");
    assert!(stderr.contains("3 frames"), "{stderr}");
    assert!(stderr.contains("checksum 1"), "{stderr}");
}

#[test]
fn unreadable_file_is_an_error() {
    let (code, _, stderr) = relais_stdin(&["mti", "decode", "/nonexistent/capture"], b"");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("/nonexistent/capture"));
}

/// A simulated MTi on a pseudo-terminal: streams `samples` measurement frames, answers
/// the configuration exchange and goes silent (for 10 s, then hangs up).
#[cfg(unix)]
fn simulated_device(samples: u16) -> (String, std::thread::JoinHandle<()>) {
    use relais_test_support::fake_mti::FakeMti;
    use serialport::{SerialPort, TTYPort};
    let (mut master, slave) = TTYPort::pair().unwrap();
    master
        .set_timeout(std::time::Duration::from_millis(20))
        .unwrap();
    let name = slave.name().unwrap();
    let fake = FakeMti {
        preamble: samples,
        on_measurement: None,
        lifetime: std::time::Duration::from_secs(10),
    };
    let handle = std::thread::spawn(move || {
        let _slave = slave;
        fake.serve(&mut master);
    });
    (name, handle)
}

#[cfg(unix)]
#[test]
fn config_then_read_a_simulated_device() {
    let (port, _device) = simulated_device(0);
    let args = [
        "mti",
        "config",
        "--port",
        &port,
        "--outputs",
        "quat,gyr",
        "--rate",
        "50",
        "--precision",
        "fp1632",
        "--frame",
        "ned",
        "--timeout",
        "2",
    ];
    let (code, stdout, stderr) = relais_stdin(&args, b"");
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let names: Vec<_> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "PacketCounter",
            "SampleTimeFine",
            "Quaternion",
            "RateOfTurn"
        ]
    );
    assert_eq!(v[2]["precision"], "Fp1632");
    assert_eq!(v[2]["rate_hz"], 50);
    assert_eq!(v[0]["rate_hz"], "max");

    let (port, _device) = simulated_device(3);
    let (code, stdout, stderr) =
        relais_stdin(&["mti", "read", "--port", &port, "--timeout", "0.5"], b"");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("no answer"), "{stderr}");
    let counters: Vec<u64> = stdout
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["packets"]["PacketCounter"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(counters, [0, 1, 2]);
}

#[test]
fn config_rejects_unknown_outputs() {
    let (code, _, stderr) = relais_stdin(
        &[
            "mti",
            "config",
            "--port",
            "/dev/null",
            "--outputs",
            "quat,bogus",
        ],
        b"",
    );
    assert_eq!(code, Some(1));
    assert!(stderr.contains("unknown output \"bogus\""), "{stderr}");
}

/// A RotationMatrix packet (sent column-major) is printed as a 3 × 3 array of rows.
#[test]
fn a_rotation_matrix_prints_as_rows() {
    let mut payload = [0u8; 128];
    let mut w = MtData2Writer::new(&mut payload);
    let id = DataId::new(
        Quantity::RotationMatrix,
        CoordinateFrame::Enu,
        Precision::Float32,
    );
    // R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]] (a 90° turn about z), columns first.
    w.reals(id, &[0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        .unwrap();
    let n = w.len();
    let mut s = Vec::new();
    push(&mut s, &Message::MtData2(&payload[..n]));
    let (code, stdout, stderr) = relais_stdin(&["mti", "decode", "-"], &s);
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
    assert_eq!(
        v["packets"]["RotationMatrix"],
        serde_json::json!([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        "{stdout}"
    );
}
