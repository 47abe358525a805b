//! Framing rules on constructed streams, and recovery from random corruption.

use proptest::prelude::*;
use relais_nmea::{Framed, Framer, Rejection};

fn frame(bytes: &[u8]) -> (Vec<String>, Vec<Rejection>) {
    let mut framer = Framer::<160>::new();
    let (mut good, mut bad) = (Vec::new(), Vec::new());
    for &b in bytes {
        match framer.push(b) {
            Some(Framed::Sentence(s)) => good.push(s.to_string()),
            Some(Framed::Rejected(r)) => bad.push(r),
            None => {}
        }
    }
    (good, bad)
}

/// A sentence with its checksum, uppercase or lowercase hex.
fn sentence(body: &str, lower: bool) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    if lower {
        format!("${body}*{sum:02x}")
    } else {
        format!("${body}*{sum:02X}")
    }
}

#[test]
fn line_ends_hex_case_and_checksums() {
    let a = sentence(
        "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
        false,
    );
    let b = sentence("GPHDT,274.07,T", true);
    let stream = format!("{a}\r\n{b}\n{a}\n");
    let (good, bad) = frame(stream.as_bytes());
    assert_eq!(good, [a.clone(), b.clone(), a.clone()]);
    assert!(bad.is_empty());
    // A wrong checksum, a missing one, a non-hex one.
    let wrong = a
        .replace("*", "*0")
        .chars()
        .take(a.len())
        .collect::<String>();
    let (good, bad) = frame(format!("{wrong}\n$GPHDT,274.07,T\n$GPHDT,1,T*zz\n{b}\n").as_bytes());
    assert_eq!(good, std::slice::from_ref(&b));
    assert_eq!(
        bad,
        [
            Rejection::BadChecksum,
            Rejection::MissingChecksum,
            Rejection::MissingChecksum
        ]
    );
}

#[test]
fn a_cut_sentence_never_swallows_the_next_and_length_is_bounded() {
    let b = sentence("GPHDT,274.07,T", false);
    let (good, bad) = frame(format!("$GPGGA,123519,4807.0{b}\r\n").as_bytes());
    assert_eq!(good, std::slice::from_ref(&b));
    assert_eq!(bad, [Rejection::Truncated]);
    let long = sentence(&format!("GPTXT,{}", "x".repeat(200)), false);
    let (good, bad) = frame(format!("{long}\n{b}\n").as_bytes());
    assert_eq!(good, std::slice::from_ref(&b));
    assert_eq!(bad, [Rejection::TooLong]);
    // 91 characters, as Trimble's GGA, pass the default bound.
    let trimble = sentence(&format!("GPGGA,{}", "1".repeat(81)), false);
    assert_eq!(trimble.len(), 91);
    assert_eq!(frame(format!("{trimble}\n").as_bytes()).0, [trimble]);
    // Control bytes inside a line.
    let (good, bad) = frame(b"$GPHDT,27\x004.07,T*03\n");
    assert!(good.is_empty());
    assert_eq!(bad, [Rejection::InvalidByte]);
}

fn stream(n: usize) -> (Vec<u8>, Vec<(usize, usize, String)>) {
    // n sentences with garbage between some; the byte range of each sentence line.
    let mut bytes = Vec::new();
    let mut spans = Vec::new();
    for i in 0..n {
        if i % 3 == 0 {
            bytes.extend_from_slice(b"noise ");
        }
        let s = sentence(
            &format!(
                "GPGGA,{:06},4807.{:03},N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
                i,
                i % 1000
            ),
            i % 2 == 0,
        );
        let start = bytes.len();
        bytes.extend_from_slice(s.as_bytes());
        bytes.extend_from_slice(if i % 4 == 0 { b"\n" } else { b"\r\n" });
        spans.push((start, bytes.len(), s));
    }
    (bytes, spans)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Random flips, insertions and deletions: every sentence whose bytes (line end
    /// included) and the byte before it were untouched is recovered.
    #[test]
    fn corruption_loses_only_what_it_touches(edits in proptest::collection::vec((0usize..4000, 0u8..3, any::<u8>()), 0..12)) {
        let (clean, spans) = stream(60);
        let mut touched = vec![false; clean.len() + 1];
        // Apply edits from the end so earlier positions stay valid.
        let mut edits: Vec<_> = edits.into_iter().map(|(p, k, v)| (p % clean.len(), k, v)).collect();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        let mut bytes = clean.clone();
        for &(p, kind, v) in &edits {
            touched[p] = true;
            match kind {
                0 => bytes[p] ^= v | 1,
                1 => bytes.insert(p, v),
                _ => { bytes.remove(p); }
            }
        }
        let (good, _) = frame(&bytes);
        for (start, end, s) in &spans {
            // Untouched: its bytes, and the byte just before (an edit there can be a new
            // start character, legitimately cutting the line).
            let lo = start.saturating_sub(1);
            if !touched[lo..*end].iter().any(|t| *t) {
                prop_assert!(good.contains(s), "lost {}", s);
            }
        }
    }
}

#[test]
fn gst_and_hdt_parsers_check_their_fields() {
    use relais_nmea::{parse_gst, parse_hdt, ParseError, Sentence};
    // u-blox ZED-F9P: the ellipse fields empty.
    let s = Sentence::split("$GNGST,003956.00,235111,,,,2.3,3.5,4.0*7B").unwrap();
    assert_eq!((s.talker, s.kind), ("GN", "GST"));
    let g = parse_gst(&s).unwrap();
    assert_eq!((g.major, g.minor, g.orientation_deg), (None, None, None));
    assert_eq!((g.lat, g.lon, g.alt), (Some(2.3), Some(3.5), Some(4.0)));
    assert_eq!(g.time_s, Some(39.0 * 60.0 + 56.0));
    assert_eq!(
        parse_hdt(&Sentence::split("$GPHDT,274.07,T*03").unwrap())
            .unwrap()
            .heading_deg,
        Some(274.07)
    );
    assert_eq!(
        parse_hdt(&Sentence::split("$GPHDT,,T*1B").unwrap())
            .unwrap()
            .heading_deg,
        None
    );
    assert_eq!(parse_hdt(&s), Err(ParseError::WrongType));
    // A malformed or out-of-range field is absent and named; the sentence is kept.
    let h = parse_hdt(&Sentence::split("$GPHDT,27x,T*00").unwrap()).unwrap();
    assert_eq!(
        (h.heading_deg, h.bad.iter().collect::<Vec<_>>()),
        (None, vec![1])
    );
    let h = parse_hdt(&Sentence::split("$GPHDT,1e308,T*00").unwrap()).unwrap();
    assert_eq!(
        (h.heading_deg, h.bad.iter().collect::<Vec<_>>()),
        (None, vec![1])
    );
    // A sentence that ends early: the missing fields are absent.
    let h = parse_hdt(&Sentence::split("$GPHDT,274.07*00").unwrap()).unwrap();
    assert_eq!((h.heading_deg, h.bad.is_empty()), (Some(274.07), true));
    let g = parse_gst(&Sentence::split("$GPGST,256000.00,1*00").unwrap()).unwrap();
    assert_eq!(
        (g.time_s, g.rms, g.bad.iter().collect::<Vec<_>>()),
        (None, Some(1.0), vec![1])
    );
    // Negative and absurd σ are bad fields, not a covariance.
    let g =
        parse_gst(&Sentence::split("$GPGST,123519,0.006,,,,-0.5,1e200,0.9*00").unwrap()).unwrap();
    assert_eq!((g.lat, g.lon, g.alt), (None, None, Some(0.9)));
    assert_eq!(g.bad.iter().collect::<Vec<_>>(), vec![6, 7]);
    assert_eq!(Sentence::split("GPHDT,1,T*00"), Err(ParseError::Malformed));
    let p = Sentence::split("$PTNTA,20160203131539,2*18").unwrap();
    assert_eq!((p.talker, p.kind), ("P", "TNTA"));
}

#[test]
fn an_epoch_becomes_one_fix_with_the_gst_covariance() {
    use relais_nmea::{decode, CovarianceSource, FixAssembler};
    let lines = [
        "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
        "$GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1*39",
        "$GPGST,123519,0.006,0.023,0.020,273.6,0.5,0.4,0.9*5D",
        "$GPGGA,123520,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4D",
    ];
    let mut a = FixAssembler::new();
    let mut fixes = Vec::new();
    for l in lines {
        let d = decode(l).unwrap_or_else(|e| panic!("{l}: {e}"));
        fixes.extend(a.push(&d));
    }
    fixes.extend(a.finish());
    assert_eq!(fixes.len(), 2);
    let f = &fixes[0];
    assert_eq!(f.time_s, Some(12.0 * 3600.0 + 35.0 * 60.0 + 19.0));
    assert!((f.lat.unwrap() - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
    assert!((f.alt_ellipsoid.unwrap() - (545.4 + 46.9)).abs() < 1e-3);
    assert_eq!((f.quality, f.satellites), (Some(1), Some(8)));
    assert!((f.pdop.unwrap() - 2.5).abs() < 1e-6 && (f.vdop.unwrap() - 2.1).abs() < 1e-6);
    assert_eq!(f.covariance_source, Some(CovarianceSource::GstSigmas));
    let c = f.covariance_ne.unwrap();
    assert!((c[0][0] - 0.25).abs() < 1e-12 && (c[1][1] - 0.16).abs() < 1e-12);
    // The next epoch has no GST: the covariance comes from HDOP.
    assert_eq!(fixes[1].covariance_source, Some(CovarianceSource::Hdop));
}
