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
        let mut push = |f: relais_mti::Frame<'_>| {
            let mut buf = vec![0u8; f.data.len() + 7];
            let n = encode(f.bid, f.mid, f.data, &mut buf).unwrap();
            ours.push(hex(&buf[..n]));
        };
        d.feed(&bytes, &mut push);
        d.finish(&mut push);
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

fn frame_bytes(mid: u8, data: &[u8]) -> Vec<u8> {
    let mut buf = vec![0u8; data.len() + 7];
    let n = encode(BID_MASTER, mid, data, &mut buf).unwrap();
    buf.truncate(n);
    buf
}

/// Frames of the einride-1 capture (real MTData2 frames), when the corpus is here.
fn real_frames() -> Option<Vec<Vec<u8>>> {
    let dir = corpus()?;
    let bytes = std::fs::read(dir.join("einride-1/output.bin")).ok()?;
    let mut out = Vec::new();
    let mut d = Decoder::new();
    d.feed(&bytes, |f| out.push(frame_bytes(f.mid, f.data)));
    d.finish(|f| out.push(frame_bytes(f.mid, f.data)));
    Some(out)
}

#[test]
fn a_frame_after_a_false_start_and_before_an_idle_byte_is_kept() {
    let f: Vec<Vec<u8>> = (0..3u8)
        .map(|i| frame_bytes(0x36, &[i, 0x10, 0x20, 0x30, 0x40, i ^ 0x5A]))
        .collect();
    let mut bytes = vec![0xFA];
    bytes.extend(&f[0]);
    bytes.push(0x00);
    bytes.extend(&f[1]);
    bytes.extend(&f[2]);
    let (got, d) = frames(&bytes);
    let want: Vec<Vec<u8>> = (0..3u8)
        .map(|i| vec![i, 0x10, 0x20, 0x30, 0x40, i ^ 0x5A])
        .collect();
    assert_eq!(
        got.iter().map(|g| g.2.clone()).collect::<Vec<_>>(),
        want,
        "{:?}",
        d.stats()
    );
    assert_eq!(d.stats().bytes_skipped, 2);
}

#[test]
fn real_frames_with_junk_between_are_all_recovered_and_a_truncated_last_one_costs_only_itself() {
    let Some(real) = real_frames() else {
        eprintln!("SKIPPED: ../shared/corpus/mti is absent on this machine");
        return;
    };
    let real = &real[..23];
    let junk: [&[u8]; 6] = [
        &[0x00],
        &[0xFA],
        &[0xFF, 0xFF],
        &[0x36, 0xFA, 0xFF],
        &[0xFA, 0xFF, 0x36, 0x10],
        &[0x13, 0xFA, 0x00, 0x99, 0xFA],
    ];
    let mut bytes = Vec::new();
    for (k, f) in real.iter().enumerate() {
        bytes.extend_from_slice(junk[k % junk.len()]);
        bytes.extend_from_slice(f);
    }
    let (got, d) = frames(&bytes);
    let want: Vec<Vec<u8>> = real.iter().map(|f| f[4..f.len() - 1].to_vec()).collect();
    let got_data: Vec<Vec<u8>> = got.iter().map(|g| g.2.clone()).collect();
    assert_eq!(got_data, want, "{:?}", d.stats());
    // Byte by byte: the same frames.
    let mut one = Decoder::new();
    let mut n = 0;
    for b in &bytes {
        one.feed(&[*b], |_| n += 1);
    }
    one.finish(|_| n += 1);
    assert_eq!(n, real.len());
    // The last frame cut short: every other one still comes out.
    let cut = &bytes[..bytes.len() - 7];
    let (got, _) = frames(cut);
    assert_eq!(got.len(), real.len() - 1);
}

/// Junk from bytes a serial line and a confused device produce: idle bytes, preambles,
/// bus identifiers, MTData2 message identifiers, anything.
fn junk() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(
        prop_oneof![
            Just(0x00u8),
            Just(0xFAu8),
            Just(0xFFu8),
            Just(0x36u8),
            any::<u8>()
        ],
        0..12,
    )
    // Junk that holds a valid frame of its own is a frame, not junk.
    .prop_filter("junk holding a frame", |j| frames(j).0.is_empty())
}

/// Spans (start, end) of the frames a decoder returns, located in `bytes`.
fn returned_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut d = Decoder::new();
    let mut found = Vec::new();
    let mut push = |f: relais_mti::Frame<'_>| found.push(frame_bytes(f.mid, f.data));
    d.feed(bytes, &mut push);
    d.finish(&mut push);
    // Each returned frame is the first occurrence at or after the previous one's start.
    let mut spans = Vec::new();
    let mut from = 0;
    for f in found {
        let at = (from..=bytes.len() - f.len())
            .find(|&i| bytes[i..i + f.len()] == f[..])
            .unwrap();
        spans.push((at, at + f.len()));
        from = at + 1;
    }
    spans
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    /// Junk between valid frames: every frame comes out, or, where the bytes read as well
    /// another way (an 8-bit checksum passes by chance), a frame overlapping it does.
    #[test]
    fn junk_between_frames_loses_no_frame_but_to_an_equally_valid_reading(
        payloads in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..60), 1..12),
        gaps in proptest::collection::vec(junk(), 12),
    ) {
        let mut bytes = Vec::new();
        let mut sent = Vec::new();
        for (k, p) in payloads.iter().enumerate() {
            bytes.extend_from_slice(&gaps[k]);
            let f = frame_bytes(0x36, p);
            sent.push((bytes.len(), bytes.len() + f.len()));
            bytes.extend_from_slice(&f);
        }
        let got = returned_spans(&bytes);
        for (s, e) in &sent {
            let kept = got.contains(&(*s, *e));
            let overlapped = got.iter().any(|(a, b)| a < e && s < b);
            prop_assert!(kept || overlapped, "lost the frame at {s}..{e} to nothing");
        }
    }
}

/// A fixed sample of 20 000 streams: frames of 0–59 random bytes after junk of 0–11
/// preambles, bus and message identifiers and noise (nine frames in ten after junk), and
/// clean streams of 100-byte frames. The share of frames lost to an equally valid reading.
#[test]
fn frames_lost_to_chance_readings_are_rare_with_junk_and_absent_without() {
    let mut s: u64 = 0x5EED;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    for with_junk in [true, false] {
        let (mut lost, mut total) = (0usize, 0usize);
        for _ in 0..20_000 {
            let n = 1 + (rnd() % 11) as usize;
            let mut bytes = Vec::new();
            let mut sent = Vec::new();
            for _ in 0..n {
                let jl = if with_junk { (rnd() % 12) as usize } else { 0 };
                let junk: Vec<u8> = loop {
                    let j: Vec<u8> = (0..jl)
                        .map(|_| match rnd() % 5 {
                            0 => 0x00,
                            1 => 0xFA,
                            2 => 0xFF,
                            3 => 0x36,
                            _ => rnd() as u8,
                        })
                        .collect();
                    if frames(&j).0.is_empty() {
                        break j;
                    }
                };
                let len = if with_junk {
                    (rnd() % 60) as usize
                } else {
                    100
                };
                let p: Vec<u8> = (0..len).map(|_| rnd() as u8).collect();
                bytes.extend(&junk);
                sent.push(p.clone());
                bytes.extend(frame_bytes(0x36, &p));
            }
            let got: Vec<Vec<u8>> = frames(&bytes).0.into_iter().map(|g| g.2).collect();
            total += sent.len();
            lost += sent.iter().filter(|p| !got.contains(p)).count();
        }
        eprintln!("junk {with_junk}: {lost} of {total} frames lost");
        if with_junk {
            assert!(lost * 10_000 <= total, "{lost} of {total} lost");
        } else {
            assert_eq!(lost, 0, "{lost} of {total} lost on clean streams");
        }
    }
}
