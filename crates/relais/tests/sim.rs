//! `relais sim generate`: the walk's periods, and bad values refused.

use serde_json::Value;

fn relais(args: &[&str]) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, b"")
}

#[test]
fn generate_sets_the_walk_periods_and_refuses_bad_ones() {
    let dir = std::env::temp_dir().join(format!("relais-sim-periods-{}", std::process::id()));
    let d = dir.to_str().expect("UTF-8 path");
    let (code, _, stderr) = relais(&[
        "sim",
        "generate",
        "--duration",
        "0.5",
        "--periods",
        "44,31",
        d,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let text = std::fs::read_to_string(dir.join("scenario.json")).expect("scenario.json");
    let v: Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(v["trajectory"]["periods"], serde_json::json!([44.0, 31.0]));
    let _ = std::fs::remove_dir_all(&dir);
    for bad in ["44", "44,-1", "44,31,2", "0,31", "inf,31"] {
        let other = format!("{d}-bad");
        let (code, _, stderr) = relais(&["sim", "generate", "--periods", bad, &other]);
        assert_ne!(code, Some(0), "{bad}");
        assert!(stderr.contains("periods"), "{bad}: {stderr}");
        assert!(
            !std::path::Path::new(&other).exists(),
            "{bad}: wrote {other}"
        );
    }
}

/// `--config`: any subset of scenario.json's keys; what is missing takes the default,
/// arrays replace, a misspelt key or a bad value is refused by name and nothing written.
#[test]
fn generate_takes_a_partial_scenario_file_and_names_a_bad_key() {
    let dir = std::env::temp_dir().join(format!("relais-sim-config-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let good = write(
        "good.json",
        r#"{"fps": 5, "camera": {"size": [640, 480]}, "events": [], "gps": {}}"#,
    );
    let out = dir.join("scenario");
    let o = out.to_str().unwrap();
    let (code, _, stderr) = relais(&["sim", "generate", "--duration", "1", "--config", &good, o]);
    assert_eq!(code, Some(0), "{stderr}");
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scenario.json")).unwrap()).unwrap();
    assert_eq!(v["fps"], 5.0);
    assert_eq!(v["camera"]["size"], serde_json::json!([640, 480]));
    assert_eq!(v["events"], serde_json::json!([]));
    assert_eq!(v["duration_s"], 1.0);
    // Untouched keys keep the default's values (the intrinsics among the camera's).
    assert!(v["camera"]["k"][0].as_f64().unwrap() > 100.0);
    for (text, needle) in [
        (r#"{"camera": {"sise": [640, 480]}}"#, "camera.sise"),
        (r#"{"fpss": 5}"#, "fpss"),
        (r#"{"fps": -5}"#, "fps"),
        (r#"{"camera": {"size": [100000, 100]}}"#, "camera.size"),
        (r#"{"fps": "fast"}"#, "fps"),
        ("[1, 2]", "JSON object"),
    ] {
        let bad = write("bad.json", text);
        let other = dir.join("not-written");
        let (code, _, stderr) =
            relais(&["sim", "generate", "--config", &bad, other.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{text}: {stderr}");
        assert!(stderr.contains(needle), "{text}: {stderr}");
        assert!(stderr.contains("bad.json"), "{text}: {stderr}");
        assert!(!other.exists(), "{text}: wrote {}", other.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A world whose calibration is left to the localizer, with a `user_reinit` event: the
/// user's request appears as transition (5), the system initialises again from the
/// fresh alignment, and the report says what the calibration in the loop found.
#[test]
fn a_user_reinit_event_and_calibration_in_the_loop_reach_the_replay() {
    let dir = std::env::temp_dir().join(format!("relais-sim-reinit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("world.json");
    std::fs::write(
        &config,
        r#"{"seed": 8, "events": [{"start": 7.0, "end": 7.0, "kind": {"type": "user_reinit"}}],
            "calibration": {"r_ci": "estimate", "r_gw_deg": "estimate", "imu_clock_offset_s": null}}"#,
    )
    .unwrap();
    let scenario = dir.join("scenario");
    let out = dir.join("out");
    let (code, _, stderr) = relais(&[
        "sim",
        "generate",
        "--duration",
        "10",
        "--config",
        config.to_str().unwrap(),
        scenario.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, _, stderr) = relais(&[
        "replay",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let lines: Vec<&str> = events.lines().collect();
    let request = lines
        .iter()
        .position(|l| l.contains("(5) user_request"))
        .unwrap_or_else(|| panic!("no user request in\n{events}"));
    assert!(
        lines[request].starts_with("7.000,vision,initialisation"),
        "{events}"
    );
    assert!(
        lines[request + 1..]
            .iter()
            .any(|l| l.contains("(1) init_validated")),
        "initialised again after the request:\n{events}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let row = report
        .lines()
        .find(|l| l.starts_with("| R_CI |"))
        .unwrap_or_else(|| panic!("no R_CI row in the report"));
    // "| R_CI | 3.0 | 0.72° (residual ...) |": found, and within 2° of the truth.
    let error: f64 = row
        .split('|')
        .nth(3)
        .unwrap()
        .trim()
        .split('°')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(error < 2.0, "{row}");
    let _ = std::fs::remove_dir_all(&dir);
}
