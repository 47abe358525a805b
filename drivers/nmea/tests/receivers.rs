//! What other receivers do: positions in GLL and GNS only, empty fields, NMEA 2.0
//! sentences, `$$` line starts, CR-only line ends, every talker, proprietary sentences
//! and values out of range.

use relais_nmea::{decode, CovarianceSource, Decoded, FixAssembler, Framed, Framer, GpsFix};

/// `$BODY*hh` with its checksum.
fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}")
}

fn fixes(lines: &[String]) -> Vec<GpsFix> {
    let mut a = FixAssembler::new();
    let mut out = Vec::new();
    for l in lines {
        out.extend(a.push(&decode(l).unwrap_or_else(|e| panic!("{l}: {e}"))));
    }
    out.extend(a.finish());
    out
}

#[test]
fn a_receiver_sending_only_gll_gns_and_zda_gets_a_fix_per_epoch() {
    // An ST Teseo III's output: no GGA, no RMC.
    let mut lines = Vec::new();
    for k in 0..5 {
        let t = format!("1025{:02}.000", 10 + k);
        lines.push(sentence(&format!(
            "GNGNS,{t},4542.{:04},N,00445.1234,E,AAN,12,0.8,250.0,48.5,,",
            1000 + k
        )));
        lines.push(sentence(&format!(
            "GPGLL,4542.{:04},N,00445.1234,E,{t},A,A",
            1000 + k
        )));
        lines.push(sentence(&format!("GPZDA,{t},24,12,2026,00,00")));
    }
    let f = fixes(&lines);
    assert_eq!(f.len(), 5);
    for (k, fix) in f.iter().enumerate() {
        assert_eq!(
            fix.time_s,
            Some(10.0 * 3600.0 + 25.0 * 60.0 + 10.0 + k as f64)
        );
        assert_eq!(fix.date, Some((2026, 12, 24)));
        assert_eq!((fix.quality, fix.satellites), (Some(1), Some(12)));
        let lat = 45.0 + (42.0 + (1000 + k) as f64 * 1e-4) / 60.0;
        assert!((fix.lat.unwrap() - lat).abs() < 1e-12);
        assert!((fix.alt_ellipsoid.unwrap() - 298.5).abs() < 1e-9);
        assert_eq!(fix.covariance_source, Some(CovarianceSource::Hdop));
    }
}

#[test]
fn an_empty_field_is_absent_and_its_neighbours_stay() {
    // A no-fix GGA keeps its quality and satellite count.
    let Decoded::Gga(g) = decode(&sentence("GPGGA,123520,,,,,0,03,,,M,,M,,")).unwrap() else {
        panic!()
    };
    assert_eq!(
        (g.quality, g.satellites, g.lat, g.hdop),
        (Some(0), Some(3), None, None)
    );
    assert!(g.bad.is_empty());
    // An RMC with status V keeps its date and time.
    let Decoded::Rmc(r) = decode(&sentence("GPRMC,123520,V,,,,,,,241226,,,N")).unwrap() else {
        panic!()
    };
    assert_eq!(
        (r.status, r.date, r.time_s),
        (Some(b'V'), Some((2026, 12, 24)), Some(45320.0))
    );
    // A GSA with an empty PDOP keeps HDOP and VDOP.
    let Decoded::Gsa(g) = decode(&sentence("GPGSA,A,3,04,05,,09,12,,,24,,,,,,1.3,2.1")).unwrap()
    else {
        panic!()
    };
    assert_eq!((g.pdop, g.hdop, g.vdop), (None, Some(1.3), Some(2.1)));
    assert_eq!(g.satellites.iter().flatten().count(), 5);
    // A no-fix epoch gives no fix; its date is not lost for the next.
    let f = fixes(&[
        sentence("GPGGA,123520,,,,,0,03,,,M,,M,,"),
        sentence("GPRMC,123520,V,,,,,,,241226,,,N"),
        sentence("GPGGA,123521,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
        sentence("GPRMC,123521,A,4807.038,N,01131.000,E,0.1,12.0,241226,,,A"),
    ]);
    assert_eq!(f.len(), 1);
    assert_eq!(
        (f[0].time_s, f[0].date),
        (Some(45321.0), Some((2026, 12, 24)))
    );
}

#[test]
fn sentences_of_older_and_sparser_receivers_decode() {
    // NMEA 2.0 VTG without the mode field (Garmin GPSmap 76S).
    let Decoded::Vtg(v) = decode(&sentence("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K")).unwrap()
    else {
        panic!()
    };
    assert_eq!(
        (
            v.course_true_deg,
            v.course_magnetic_deg,
            v.speed_knots,
            v.speed_kmh,
            v.mode
        ),
        (Some(54.7), Some(34.4), Some(5.5), Some(10.2), None)
    );
    // NMEA 1.5's VTG without the unit letters.
    let Decoded::Vtg(v) = decode(&sentence("GPVTG,054.7,034.4,005.5,010.2")).unwrap() else {
        panic!()
    };
    assert_eq!(
        (v.course_magnetic_deg, v.speed_knots),
        (Some(34.4), Some(5.5))
    );
    // An RMC with an empty time (Garmin Foretrex).
    let Decoded::Rmc(r) = decode(&sentence(
        "GPRMC,,A,4807.038,N,01131.000,E,0.0,0.0,241226,1.1,W",
    ))
    .unwrap() else {
        panic!()
    };
    assert_eq!((r.time_s, r.date), (None, Some((2026, 12, 24))));
    assert!((r.lat.unwrap() - 48.1173).abs() < 1e-9);
    assert_eq!(r.magnetic_variation_deg, Some(-1.1));
}

#[test]
fn every_talker_decodes_and_proprietary_sentences_are_skipped() {
    for talker in ["GP", "GL", "GA", "GB", "BD", "GQ", "QZ", "GI", "GN"] {
        let s = sentence(&format!(
            "{talker}GGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
        ));
        assert!(
            matches!(decode(&s), Ok(Decoded::Gga(g)) if g.quality == Some(1)),
            "{talker}"
        );
    }
    assert_eq!(
        decode(&sentence("PSTI,030,123519,A")),
        Ok(Decoded::Proprietary)
    );
    assert_eq!(
        decode(&sentence("GPTXT,01,01,02,ANTSTATUS=OK")),
        Ok(Decoded::Unsupported)
    );
}

/// Framed lines of `bytes` and the framer after `finish`.
fn framed(bytes: &[u8]) -> (Vec<String>, Framer) {
    let mut framer = Framer::<160>::new();
    let mut out = Vec::new();
    for &b in bytes {
        if let Some(Framed::Sentence(s)) = framer.push(b) {
            out.push(s.to_string());
        }
    }
    framer.finish();
    (out, framer)
}

#[test]
fn line_starts_and_ends_of_other_receivers_are_counted_true() {
    let a = sentence("GPHDT,274.07,T");
    let b = sentence("GPGGA,123520,,,,,0,03,,,M,,M,,");
    // `$$` line starts (a Teseo LIV4F log): no line rejected, one byte skipped each.
    let text = format!("${a}\r\n${b}\r\n");
    let (got, f) = framed(text.as_bytes());
    assert_eq!(got, [a.clone(), b.clone()]);
    assert_eq!((f.stats().rejected(), f.stats().bytes_skipped), (0, 2));
    // CR-only line ends, and LF-only.
    let (got, f) = framed(format!("{a}\r{b}\r{a}\n").as_bytes());
    assert_eq!(got.len(), 3);
    assert_eq!((f.stats().rejected(), f.stats().bytes_skipped), (0, 0));
    // A sentence cut short by the end of the stream is counted.
    let (got, f) = framed(format!("{a}\r\n$GPGGA,1235").as_bytes());
    assert_eq!(got, [a]);
    assert_eq!(f.stats().truncated, 1);
}

#[test]
fn values_out_of_range_are_bad_fields_and_never_a_covariance() {
    let d = decode(&sentence("GPHDT,1e308,T")).unwrap();
    assert!(matches!(d, Decoded::Hdt(h) if h.heading_deg.is_none()));
    assert_eq!(d.bad_fields().iter().collect::<Vec<_>>(), [1]);
    let d = decode(&sentence(
        "GPGGA,123519,9107.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
    ))
    .unwrap();
    assert!(matches!(d, Decoded::Gga(g) if g.lat.is_none() && g.lon.is_some()));
    assert_eq!(d.bad_fields().iter().collect::<Vec<_>>(), [2]);
    let gga = sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
    for gst in [
        "GPGST,123519,0.006,,,,-0.5,-0.4,0.9",
        "GPGST,123519,0.006,,,,0.0,0.0,0.9",
        "GPGST,123519,0.006,,,,1e200,1e200,0.9",
    ] {
        let f = fixes(&[gga.clone(), sentence(gst)]);
        assert_eq!(f.len(), 1);
        // The GST gives nothing usable: the covariance comes from HDOP.
        assert_eq!(
            f[0].covariance_source,
            Some(CovarianceSource::Hdop),
            "{gst}"
        );
        let c = f[0].covariance_ne.unwrap();
        assert!(c[0][0] > 0.0 && c[0][0].is_finite(), "{gst}");
    }
}
