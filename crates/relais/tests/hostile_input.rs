//! Inputs a hostile or careless user gives: a replay of no frame, an output folder that
//! cannot be written, a scenario asking for an image no machine holds, a misspelt key.
//! Each is one line naming what is wrong, exit 1 or 2, never a panic or an abort.

use std::path::PathBuf;

fn relais(args: &[&str], input: &[u8]) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, input)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relais-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_replay_of_no_frame_or_into_an_unwritable_folder_fails_before_the_work() {
    let dir = scratch("replay");
    let out = dir.join("out");
    let (code, _, stderr) = relais(
        &[
            "replay",
            "--duration",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ],
        b"",
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("no frame to replay"), "{stderr}");
    // A file where the output folder should be: refused at once, naming it.
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let start = std::time::Instant::now();
    let (code, _, stderr) = relais(&["replay", "--out", file.to_str().unwrap()], b"");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("a-file"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    // Refused before the 600-frame replay, which takes tens of seconds.
    assert!(start.elapsed().as_secs_f64() < 10.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_asking_for_a_huge_image_is_refused_not_aborted() {
    let dir = scratch("huge");
    let scen = dir.join("scenario");
    let (code, _, stderr) = relais(
        &["sim", "generate", scen.to_str().unwrap(), "--duration", "2"],
        b"",
    );
    assert_eq!(code, Some(0), "{stderr}");
    let path = scen.join("scenario.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v["camera"]["size"] = serde_json::json!([100000, 100000]);
    std::fs::write(&path, v.to_string()).unwrap();
    let out = dir.join("out");
    for args in [
        vec![
            "replay",
            scen.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "sim",
            "render",
            scen.to_str().unwrap(),
            "--frame",
            "0",
            out.to_str().unwrap(),
        ],
    ] {
        let (code, _, stderr) = relais(&args, b"");
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("camera.size"), "{args:?}: {stderr}");
    }
    // A misspelt key in the scenario is refused by name.
    v["camera"]["size"] = serde_json::json!([768, 576]);
    v["fpss"] = serde_json::json!(10);
    std::fs::write(&path, v.to_string()).unwrap();
    let (code, _, stderr) = relais(
        &[
            "replay",
            scen.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        b"",
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("fpss"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_misspelt_key_in_a_pose_problem_is_refused() {
    let input = r#"{"K":[985,992,403,279],"points3d":[[0,0,5],[1,0,5],[0,1,5],[1,1,6]],
                    "points2d":[[403,279],[600,279],[403,477],[567,444]],"ransac-px":2}"#;
    let (code, _, stderr) = relais(&["pose", "solve", "-"], input.as_bytes());
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("unknown key \"ransac-px\""), "{stderr}");
}
