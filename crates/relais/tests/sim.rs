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
    let (dir, out) = generate_and_replay(
        "reinit",
        r#"{"seed": 8, "events": [{"start": 7.0, "end": 7.0, "kind": {"type": "user_reinit"}}],
            "calibration": {"r_ci": "estimate", "r_gw_deg": "estimate", "imu_clock_offset_s": null}}"#,
        "10",
    );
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

/// Generates a `duration`-second world from the scenario file text `config` and replays
/// it; the test's directory (remove it at the end) and the replay's output directory.
fn generate_and_replay(
    tag: &str,
    config: &str,
    duration: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("relais-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("world.json");
    std::fs::write(&file, config).unwrap();
    let scenario = dir.join("scenario");
    let out = dir.join("out");
    let (code, _, stderr) = relais(&[
        "sim",
        "generate",
        "--duration",
        duration,
        "--config",
        file.to_str().unwrap(),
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
    (dir, out)
}

/// (t, source, registration px, position m) of a replay's trajectory.csv.
fn trajectory(out: &std::path::Path) -> Vec<(f64, String, f64, f64)> {
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |i: usize| c[i].parse::<f64>().unwrap_or(f64::NAN);
            (num(0), c[8].to_string(), num(10), num(11))
        })
        .collect()
}

#[test]
fn a_sliding_tracker_and_a_neighbouring_bay_are_caught_within_a_second() {
    // The image turns 1°/s away from the truth (a tracker sliding along the façade), then
    // shows the view from 3.5 m aside (a lock on the neighbouring bay); IMU and GPS follow
    // the truth.
    let (dir, out) = generate_and_replay(
        "drift",
        r#"{"seed": 5, "events": [
            {"start": 5.0, "end": 8.0, "kind": {"type": "vision_drift", "deg_per_s": 1.0}},
            {"start": 10.0, "end": 13.0, "kind": {"type": "vision_shift", "offset_m": [3.5, 0.0]}}]}"#,
        "14",
    );
    let rows = trajectory(&out);
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    // Good frames before the drift are all vision.
    assert!(
        rows.iter().filter(|r| r.0 < 5.0).all(|r| r.1 == "vision"),
        "a good frame rejected before the drift:\n{events}"
    );
    // Caught within a second of each onset, and no accepted run of vision inside an
    // event lasts longer than a second.
    for (start, end) in [(5.0, 8.0), (10.0, 13.0)] {
        let inside: Vec<_> = rows.iter().filter(|r| r.0 >= start && r.0 < end).collect();
        let caught = inside.iter().find(|r| r.1 != "vision").map(|r| r.0);
        assert!(
            caught.is_some_and(|c| c <= start + 1.0),
            "event at {start} s caught at {caught:?}:\n{events}"
        );
        let mut run = 0.0f64;
        let mut longest = 0.0f64;
        for w in inside.windows(2) {
            run = if w[1].1 == "vision" {
                run + (w[1].0 - w[0].0)
            } else {
                0.0
            };
            longest = longest.max(run);
        }
        assert!(
            longest <= 1.0,
            "event at {start} s: vision accepted for {longest} s:\n{events}"
        );
    }
    // The neighbouring bay is never accepted: no vision pose 1 m off.
    let worst = rows
        .iter()
        .filter(|r| r.1 == "vision")
        .map(|r| r.3)
        .fold(0.0, f64::max);
    assert!(worst < 1.0, "a vision pose {worst} m off:\n{events}");
    assert!(events.contains("gyro_disagreement"), "{events}");
    assert!(events.contains("inertial_disagreement"), "{events}");
    let _ = std::fs::remove_dir_all(&dir);
}
