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
