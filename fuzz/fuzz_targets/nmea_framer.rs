//! Arbitrary bytes into the NMEA framer, the decoder and the GST / HDT parsers: no panic; every
//! sentence starts with `$` or `!`, fits the bound, is printable ASCII and carries a
//! checksum that verifies; parsed numbers are finite and in range, a fix's covariance
//! positive; the counters add up.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_nmea::{decode, parse_gst, parse_hdt, Decoded, Framed, Framer, Sentence};

fuzz_target!(|data: &[u8]| {
    let mut framer = Framer::<96>::new();
    let mut framed = 0u64;
    let mut rejected = 0u64;
    for &b in data {
        match framer.push(b) {
            Some(Framed::Sentence(s)) => {
                framed += 1;
                let bytes = s.as_bytes();
                assert!(bytes[0] == b'$' || bytes[0] == b'!');
                assert!(bytes.len() <= 96 && bytes.iter().all(|c| (0x20..0x7f).contains(c)));
                let n = bytes.len();
                assert_eq!(bytes[n - 3], b'*');
                let sum = bytes[1..n - 3].iter().fold(0u8, |a, c| a ^ c);
                let want = u8::from_str_radix(&s[n - 2..], 16).expect("hex");
                assert_eq!(sum, want);
                if let Ok(d) = decode(s) {
                    if let Some((lat, lon)) = d.position() {
                        assert!(lat.abs() <= 90.0 && lon.abs() <= 180.0);
                    }
                    if let Decoded::Gga(g) = d {
                        let v = [g.time_s, g.hdop, g.alt_msl, g.geoid_sep, g.dgps_age_s];
                        assert!(v.iter().flatten().all(|x| x.is_finite()));
                    }
                    let mut assembler = relais_nmea::FixAssembler::new();
                    assembler.push(&d);
                    if let Some(f) = assembler.finish() {
                        if let Some(c) = f.covariance_ne {
                            assert!(c[0][0] > 0.0 && c[1][1] > 0.0 && c.iter().flatten().all(|x| x.is_finite()));
                        }
                    }
                }
                if let Ok(sentence) = Sentence::split(s) {
                    if let Ok(g) = parse_gst(&sentence) {
                        let v = [
                            g.time_s,
                            g.rms,
                            g.major,
                            g.minor,
                            g.orientation_deg,
                            g.lat,
                            g.lon,
                            g.alt,
                        ];
                        assert!(v.iter().flatten().all(|x| x.is_finite()));
                    }
                    if let Ok(h) = parse_hdt(&sentence) {
                        assert!(h.heading_deg.is_none_or(f64::is_finite));
                    }
                }
            }
            Some(Framed::Rejected(_)) => rejected += 1,
            None => {}
        }
    }
    if framer.finish().is_some() {
        rejected += 1;
    }
    let stats = framer.stats();
    assert_eq!(stats.accepted, framed);
    assert_eq!(stats.rejected(), rejected);
});
