//! Xbus decoder throughput on the real captures (markvilar's 4936-frame MTi-G capture
//! and einride's five, when ../shared/corpus is present; a synthetic stream otherwise):
//! `cargo bench -p relais-mti`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use relais_mti::{
    CoordinateFrame, DataId, Decoder, ImuSample, Message, MtData2Writer, Precision, Quantity,
    BID_MASTER,
};
use std::hint::black_box;

fn capture() -> Vec<u8> {
    let dir = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/mti"
    ));
    let mut all = std::fs::read(dir.join("markvilar-mti-gnss.bin")).unwrap_or_default();
    for n in 1..=5 {
        all.extend(std::fs::read(dir.join(format!("einride-{n}/output.bin"))).unwrap_or_default());
    }
    if all.is_empty() {
        for c in 0..5000u16 {
            let mut payload = [0u8; 96];
            let mut w = MtData2Writer::new(&mut payload);
            let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
            w.unsigned(id(Quantity::PacketCounter), c.into()).unwrap();
            w.reals(id(Quantity::Quaternion), &[1.0, 0.0, 0.0, 0.0])
                .unwrap();
            w.reals(id(Quantity::Acceleration), &[0.0, 0.0, 9.81])
                .unwrap();
            w.reals(id(Quantity::RateOfTurn), &[0.0; 3]).unwrap();
            let n = w.len();
            let mut buf = [0u8; 128];
            let m = Message::MtData2(&payload[..n])
                .encode(BID_MASTER, &mut buf)
                .unwrap();
            all.extend_from_slice(&buf[..m]);
        }
    }
    all
}

fn benches(c: &mut Criterion) {
    let bytes = capture();
    let mut group = c.benchmark_group("mti decoder");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("frames", |b| {
        b.iter(|| {
            let mut d = Decoder::new();
            let mut n = 0usize;
            d.feed(black_box(&bytes), |f| n += f.data.len());
            n
        })
    });
    group.bench_function("frames + messages + ImuSample", |b| {
        b.iter(|| {
            let mut d = Decoder::new();
            let mut n = 0usize;
            d.feed(black_box(&bytes), |f| {
                if let Ok(Message::MtData2(p)) = Message::decode(&f) {
                    n += usize::from(ImuSample::from_mtdata2(p).is_ok());
                }
            });
            n
        })
    });
    group.finish();
}

criterion_group!(decode, benches);
criterion_main!(decode);
