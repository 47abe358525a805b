//! Framer throughput on gpsd's logs concatenated (when ../shared/corpus is present) and on
//! a synthetic stream, beside the `nmea` crate on the same sentences:
//! `cargo bench -p relais-nmea`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use relais_nmea::{decode, Framed, Framer};
use std::hint::black_box;

fn corpus_bytes() -> Vec<u8> {
    let dir = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/corpus/nmea"
    ));
    let mut all = Vec::new();
    if let Ok(entries) = std::fs::read_dir(&dir) {
        let mut paths: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        paths.sort();
        for p in paths
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "log"))
        {
            all.extend(std::fs::read(p).unwrap());
        }
    }
    if all.is_empty() {
        for i in 0..20000 {
            let body = format!("GPGGA,{i:06},4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
            let sum = body.bytes().fold(0u8, |a, b| a ^ b);
            all.extend(format!("${body}*{sum:02X}\r\n").bytes());
        }
    }
    all
}

fn benches(c: &mut Criterion) {
    let bytes = corpus_bytes();
    let mut group = c.benchmark_group("nmea framer");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("frame + verify checksums", |b| {
        b.iter(|| {
            let mut framer = Framer::<160>::new();
            let mut n = 0usize;
            for &byte in black_box(&bytes) {
                if let Some(Framed::Sentence(s)) = framer.push(byte) {
                    n += s.len();
                }
            }
            n
        })
    });
    group.bench_function("frame + verify + decode", |b| {
        b.iter(|| {
            let mut framer = Framer::<160>::new();
            let mut n = 0usize;
            for &byte in black_box(&bytes) {
                if let Some(Framed::Sentence(s)) = framer.push(byte) {
                    n += usize::from(decode(s).is_ok());
                }
            }
            n
        })
    });
    // The `nmea` crate cannot frame a byte stream; it gets the lines already split and
    // trimmed (an advantage), and parses each with its checksum check.
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let lines: Vec<&str> = text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .filter(|l| l.starts_with('$'))
        .collect();
    group.bench_function("nmea 0.8 crate: parse_str per pre-split line", |b| {
        b.iter(|| {
            black_box(&lines)
                .iter()
                .filter(|l| nmea::parse_str(l).is_ok())
                .count()
        })
    });
    group.finish();
}

criterion_group!(framer, benches);
criterion_main!(framer);
