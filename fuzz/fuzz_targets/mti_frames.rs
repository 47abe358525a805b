//! Arbitrary bytes into the Xbus decoder, in arbitrary chunks: no panic; every frame
//! re-encodes to bytes whose checksum verifies; the same frames whatever the chunking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_mti::{encode, Decoder};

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
    }
});
