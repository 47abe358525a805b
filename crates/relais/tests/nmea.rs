//! `relais nmea decode` on a constructed stream with garbage, a cut sentence and a bad
//! checksum.

fn relais_stdin(args: &[&str], input: &[u8]) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, input)
}

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}")
}

fn stream() -> Vec<u8> {
    let gga = |t: &str, ns: &str, ew: &str| {
        sentence(&format!(
            "GPGGA,{t},4807.038,{ns},01131.000,{ew},1,08,0.9,545.4,M,46.9,M,,"
        ))
    };
    let hdt = sentence("GPHDT,274.07,T");
    let bad = hdt.replace("*03", "*04");
    format!(
        "noise{}\r\n{}\n{}\n$GPRMC,cut{hdt}\n{bad}\n{}\n",
        gga("123519", "N", "E"),
        sentence("GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1"),
        sentence("GPGST,123519,0.006,0.023,0.020,273.6,0.5,0.4,0.9"),
        gga("123520", "S", "W"),
    )
    .into_bytes()
}

#[test]
fn decode_prints_sentences_and_a_summary() {
    let (code, stdout, stderr) = relais_stdin(&["nmea", "decode", "-"], &stream());
    assert_eq!(code, Some(0), "{stderr}");
    let v: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON"))
        .collect();
    let types: Vec<&str> = v
        .iter()
        .map(|o| o["type"].as_str().expect("type"))
        .collect();
    assert_eq!(types, ["GGA", "GSA", "GST", "HDT", "GGA"]);
    assert_eq!(v[0]["talker"], "GP");
    assert!((v[0]["lat"].as_f64().expect("lat") - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
    assert!((v[4]["lat"].as_f64().expect("lat") + (48.0 + 7.038 / 60.0)).abs() < 1e-12);
    assert!((v[4]["lon"].as_f64().expect("lon") + (11.0 + 31.0 / 60.0)).abs() < 1e-12);
    assert_eq!(v[0]["alt_msl"], 545.4);
    assert_eq!(v[3]["heading_deg"], 274.07);
    assert!(
        stderr.contains("5 sentences accepted (5 read, 0 proprietary"),
        "{stderr}"
    );
    assert!(stderr.contains("2 lines rejected (checksum 1,"), "{stderr}");
    assert!(stderr.contains("cut short 1"), "{stderr}");
    // Every sentence with a time carries it.
    assert_eq!(v[0]["time_s"], 12.0 * 3600.0 + 35.0 * 60.0 + 19.0);
    assert_eq!(v[2]["time_s"], 12.0 * 3600.0 + 35.0 * 60.0 + 19.0);
}

#[test]
fn decode_of_input_without_a_sentence_fails() {
    let (code, stdout, stderr) = relais_stdin(&["nmea", "decode", "-"], b"no sentence here\n");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("no NMEA sentence"), "{stderr}");
    let (code, _, stderr) = relais_stdin(&["mti", "decode", "-"], b"\x00\x01 no frame");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("no Xbus frame"), "{stderr}");
}

#[test]
fn decode_fixes_gives_one_fix_per_epoch() {
    let (code, stdout, stderr) = relais_stdin(&["nmea", "decode", "-", "--fixes"], &stream());
    assert_eq!(code, Some(0), "{stderr}");
    let v: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON"))
        .collect();
    assert_eq!(v.len(), 2);
    assert_eq!(v[0]["covariance_source"], "GstSigmas");
    assert_eq!(v[0]["alt_ellipsoid"], 545.4 + 46.9);
    assert_eq!(v[1]["covariance_source"], "Hdop");
    let (code, _, stderr) = relais_stdin(&["nmea", "decode", "/nonexistent/log"], b"");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("/nonexistent/log"));
}

fn relais(args: &[&str]) -> (Option<i32>, String, String) {
    relais_stdin(args, b"")
}

/// Hostile options and missing ports: one-line errors naming the option or the port, no
/// panic.
#[test]
fn read_refuses_absurd_timeouts_and_names_a_missing_port() {
    for cmd in [
        &["nmea", "read", "--port", "/dev/relais-none"][..],
        &["nmea", "read", "--port", "/dev/relais-none", "--fixes"],
        &["mti", "read", "--port", "/dev/relais-none"],
        &[
            "mti",
            "config",
            "--port",
            "/dev/relais-none",
            "--outputs",
            "quat",
            "--rate",
            "100",
        ],
    ] {
        for t in ["1e20", "1e19", "-1", "0", "nan"] {
            let mut args = cmd.to_vec();
            let option = format!("--timeout={t}");
            args.push(&option);
            let (code, _, stderr) = relais(&args);
            assert_eq!(code, Some(1), "{args:?}: {stderr}");
            assert!(stderr.contains("--timeout"), "{args:?}: {stderr}");
            assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        }
        let mut args = cmd.to_vec();
        args.extend(["--timeout", "0.5"]);
        let (code, _, stderr) = relais(&args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("cannot open /dev/relais-none"),
            "{args:?}: {stderr}"
        );
    }
}
