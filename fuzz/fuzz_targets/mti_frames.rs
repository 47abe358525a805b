//! Arbitrary bytes into the Xbus decoder, in arbitrary chunks: no panic; every frame
//! re-encodes to bytes whose checksum verifies; the same frames whatever the chunking;
//! every frame goes through the typed messages, MTData2 packets, `ImuSample` (and
//! `Attitude`, which must agree with it where it accepts) and the
//! legacy layout without a panic, and a typed message re-encodes to its own frame.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_mti::{encode, packets, Attitude, Decoder, Frame, ImuSample, LegacyConfig, Message};

fn decode(data: &[u8], chunk: usize) -> Vec<(u8, u8, Vec<u8>)> {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    for part in data.chunks(chunk.max(1)) {
        d.feed(part, |f| out.push((f.bid, f.mid, f.data.to_vec())));
    }
    d.finish(|f| out.push((f.bid, f.mid, f.data.to_vec())));
    out
}

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, rest)) = data.split_first() else {
        return;
    };
    let whole = decode(rest, rest.len());
    assert_eq!(whole, decode(rest, usize::from(chunk)));
    for (bid, mid, payload) in &whole {
        let mut buf = vec![0u8; payload.len() + 7];
        let n = encode(*bid, *mid, payload, &mut buf).expect("encode");
        assert_eq!(buf[1..n].iter().fold(0u8, |a, b| a.wrapping_add(*b)), 0);
        let frame = Frame {
            bid: *bid,
            mid: *mid,
            data: payload,
        };
        if let Ok(msg) = Message::decode(&frame) {
            let mut again = vec![0u8; payload.len() + 7];
            let m = msg.encode(*bid, &mut again).expect("re-encode");
            // Product codes lose trailing NULs and spaces; everything else is exact.
            if !matches!(msg, Message::ProductCode(_)) {
                assert_eq!(&again[..m], &buf[..n]);
            }
        }
        for p in packets(payload) {
            if p.is_err() {
                break;
            }
        }
        // The attitude-only decoder agrees with the full one wherever that one accepts.
        let attitude = Attitude::from_mtdata2(payload);
        if let Ok(sample) = ImuSample::from_mtdata2(payload) {
            let a = attitude.expect("the full decoder accepted the payload");
            assert_eq!(a.orientation, sample.orientation);
            assert_eq!(a.time_s.map(f64::to_bits), sample.time_s().map(f64::to_bits));
        }
        let _ = LegacyConfig {
            mode: u16::from(chunk) << 8 | 0x07,
            settings: u32::from(chunk),
        }
        .decode(payload);
    }
});
