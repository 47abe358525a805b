//! `relais pose solve` end to end on a committed OpenCV oracle scene.

fn solve(input: &str) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(
        env!("CARGO_BIN_EXE_relais"),
        &["pose", "solve", "-"],
        input.as_bytes(),
    )
}

fn scene(corrupt: bool, ransac: bool) -> (String, serde_json::Value) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/pose-oi/opencv_pose_vectors.json"
    );
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json");
    let case = data["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .find(|c| c["n"] == 42)
        .expect("a 42-point case")
        .clone();
    let mut points2d = case["points2d"].clone();
    if corrupt {
        points2d[0] = serde_json::json!([10.0, 10.0]);
        points2d[1] = serde_json::json!([700.0, 500.0]);
    }
    let mut input = serde_json::json!({
        "K": data["K"], "dist": data["dist"], "points3d": case["points3d"], "points2d": points2d,
    });
    if ransac {
        input["ransac_px"] = serde_json::json!(3.0);
    }
    (input.to_string(), case)
}

fn rotation_error_deg(out: &serde_json::Value, case: &serde_json::Value) -> f64 {
    let r = |v: &serde_json::Value, i: usize, j: usize| v[i][j].as_f64().expect("number");
    // trace(R_outᵀ R_true) = 1 + 2 cos θ
    let trace: f64 = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .map(|(i, j)| r(&out["R"], i, j) * r(&case["R_true"], i, j))
        .sum();
    ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn solves_clean_and_corrupted_matches() {
    let (input, case) = scene(false, false);
    let (code, stdout, stderr) = solve(&input);
    assert_eq!(code, Some(0), "{stderr}");
    let out: serde_json::Value = serde_json::from_str(&stdout).expect("json output");
    assert!(rotation_error_deg(&out, &case) < 1.0);
    assert!(out["rms_px"].as_f64().expect("rms") < 3.0);
    assert_eq!(out["inliers"].as_array().expect("mask").len(), 42);

    let (input, case) = scene(true, true);
    let (code, stdout, stderr) = solve(&input);
    assert_eq!(code, Some(0), "{stderr}");
    let out: serde_json::Value = serde_json::from_str(&stdout).expect("json output");
    assert!(rotation_error_deg(&out, &case) < 1.0);
    let mask = out["inliers"].as_array().expect("mask");
    assert_eq!(mask[0], false);
    assert_eq!(mask[1], false);
}

#[test]
fn bad_input_is_exit_code_2_with_a_message() {
    let (code, _, stderr) =
        solve(r#"{"K":[985,992,403,279],"points3d":[[0,0,0]],"points2d":[[1,2]]}"#);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("needed"), "{stderr}");
    let (code, _, stderr) = solve(r#"{"K":[985,992],"points3d":[],"points2d":[]}"#);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("K"), "{stderr}");
    let (code, _, _) = solve("not json");
    assert_eq!(code, Some(2));
}
