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
