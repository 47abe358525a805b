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
