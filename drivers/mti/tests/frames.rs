//! Golden frames of PROTOCOLS.md §1, extended frames, the real captures of
//! ../shared/corpus/mti, and recovery from corruption.

use proptest::prelude::*;
use relais_mti::{encode, Decoder, FrameError, BID_MASTER};
use std::path::PathBuf;

fn frames(bytes: &[u8]) -> (Vec<(u8, u8, Vec<u8>)>, Decoder) {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    d.feed(bytes, |f| out.push((f.bid, f.mid, f.data.to_vec())));
    d.finish(|f| out.push((f.bid, f.mid, f.data.to_vec())));
    (out, d)
}

#[test]
fn golden_frames_encode_byte_for_byte() {
    let cases: [(u8, &[u8], &[u8]); 8] = [
        (0x30, &[], &[0xFA, 0xFF, 0x30, 0x00, 0xD1]),
        (0x31, &[], &[0xFA, 0xFF, 0x31, 0x00, 0xD0]),
        (0x10, &[], &[0xFA, 0xFF, 0x10, 0x00, 0xF1]),
        (0x00, &[], &[0xFA, 0xFF, 0x00, 0x00, 0x01]),
        (0x12, &[], &[0xFA, 0xFF, 0x12, 0x00, 0xEF]),
        (0x0C, &[], &[0xFA, 0xFF, 0x0C, 0x00, 0xF5]),
        (0x18, &[0x80], &[0xFA, 0xFF, 0x18, 0x01, 0x80, 0x68]),
        (
            0x64,
            &[0x00, 0x02],
            &[0xFA, 0xFF, 0x64, 0x02, 0x00, 0x02, 0x99],
        ),
    ];
    for (mid, data, golden) in cases {
        let mut buf = [0u8; 16];
        let n = encode(BID_MASTER, mid, data, &mut buf).unwrap();
        assert_eq!(&buf[..n], golden, "MID {mid:#04x}");
        let (f, _) = frames(golden);
        assert_eq!(f, [(BID_MASTER, mid, data.to_vec())]);
    }
    let mut small = [0u8; 4];
    assert_eq!(
        encode(BID_MASTER, 0x30, &[], &mut small),
        Err(FrameError::BufferTooSmall { needed: 5 })
    );
    assert_eq!(
        encode(BID_MASTER, 0x36, &[0; 2049], &mut [0u8; 4096]),
        Err(FrameError::TooLong { len: 2049 })
    );
}

#[test]
fn extended_frames_round_trip() {
    for len in [254usize, 255, 256, 600, 2048] {
        let data: Vec<u8> = (0..len).map(|i| (i * 7 + 3) as u8).collect();
        let mut buf = vec![0u8; len + 7];
        let n = encode(BID_MASTER, 0x36, &data, &mut buf).unwrap();
        assert_eq!(n, len + if len >= 255 { 7 } else { 5 });
        if len >= 255 {
            assert_eq!(buf[3], 0xFF);
        }
        let (f, d) = frames(&buf[..n]);
        assert_eq!(f, [(BID_MASTER, 0x36, data)], "len {len}");
        assert_eq!(d.stats().bytes_skipped, 0);
    }
}

fn corpus() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/mti"
    ));
    dir.is_dir().then_some(dir)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn einride_captures_split_into_their_golden_frames() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    for k in 1..=5 {
        let sub = dir.join(format!("einride-{k}"));
        let bytes = std::fs::read(sub.join("output.bin")).unwrap();
        let golden = std::fs::read_to_string(sub.join("messages.golden")).unwrap();
        let mut d = Decoder::new();
        let mut ours = Vec::new();
        d.feed(&bytes, |f| {
            let mut buf = vec![0u8; f.data.len() + 7];
            let n = encode(f.bid, f.mid, f.data, &mut buf).unwrap();
            ours.push(hex(&buf[..n]));
        });
        let want: Vec<&str> = golden.lines().filter(|l| !l.is_empty()).collect();
        assert_eq!(ours.len(), want.len(), "einride-{k}");
        for (o, w) in ours.iter().zip(&want) {
            assert_eq!(o, &w.to_lowercase(), "einride-{k}");
        }
        assert_eq!(d.stats().bytes_skipped, 0, "einride-{k}: {:?}", d.stats());
    }
}

/// PacketCounter (XDI 0x1020) of an MTData2 payload: packets of XDI (2 B), size, data.
fn packet_counter(data: &[u8]) -> Option<u16> {
    let mut i = 0;
    while i + 3 <= data.len() {
        let (xdi, size) = (
            u16::from(data[i]) << 8 | u16::from(data[i + 1]),
            usize::from(data[i + 2]),
        );
        let body = data.get(i + 3..i + 3 + size)?;
        if xdi & 0xFFF0 == 0x1020 && size == 2 {
            return Some(u16::from(body[0]) << 8 | u16::from(body[1]));
        }
        i += 3 + size;
    }
    None
}

#[test]
fn markvilar_capture_starts_mid_frame_and_every_frame_follows() {
    let Some(dir) = corpus() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    let bytes = std::fs::read(dir.join("markvilar-mti-gnss.bin")).unwrap();
    let (f, d) = frames(&bytes);
    let counters: Vec<u16> = f
        .iter()
        .filter(|(_, mid, _)| *mid == 0x36)
        .filter_map(|(_, _, data)| packet_counter(data))
        .collect();
    assert_eq!(counters.len(), 4936, "{:?}", d.stats());
    for w in counters.windows(2) {
        assert_eq!(w[1], w[0].wrapping_add(1));
    }
    assert!(d.stats().bytes_skipped > 0, "the capture starts mid-frame");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Random flips, insertions and deletions in a long valid stream: every frame the
    /// corruption did not touch is recovered.
    #[test]
    fn corruption_loses_only_the_frames_it_touches(edits in proptest::collection::vec((0usize..100_000, 0u8..3, any::<u8>()), 0..10)) {
        let mut stream = Vec::new();
        let mut spans = Vec::new();
        for i in 0..200usize {
            let len = [0usize, 3, 40, 254, 255, 300][i % 6];
            let data: Vec<u8> = (0..len).map(|j| ((i * 31 + j * 7) % 256) as u8).collect();
            let mut buf = vec![0u8; len + 7];
            let n = encode(BID_MASTER, (0x30 + i % 8) as u8, &data, &mut buf).unwrap();
            let start = stream.len();
            stream.extend_from_slice(&buf[..n]);
            spans.push((start, stream.len(), data));
        }
        let mut touched = vec![false; stream.len() + 1];
        let mut edits: Vec<_> = edits.into_iter().map(|(p, k, v)| (p % stream.len(), k, v)).collect();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        let mut bytes = stream.clone();
        for &(p, kind, v) in &edits {
            touched[p] = true;
            match kind {
                0 => bytes[p] ^= v | 1,
                1 => bytes.insert(p, v),
                _ => { bytes.remove(p); }
            }
        }
        let (f, _) = frames(&bytes);
        let got: Vec<&Vec<u8>> = f.iter().map(|(_, _, d)| d).collect();
        for (start, end, data) in &spans {
            if !touched[*start..*end].iter().any(|t| *t) {
                prop_assert!(got.contains(&data), "lost the frame at {}", start);
            }
        }
    }
}
