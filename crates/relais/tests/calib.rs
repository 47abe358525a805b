//! `relais calib` against OpenCV's hand-eye vectors and on synthetic IMU and GPS data.

use serde_json::{json, Value};

fn relais_stdin(args: &[&str], input: &str) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, input.as_bytes())
}

fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().expect("f64")],
        other => panic!("{other}"),
    }
}

#[test]
fn handeye_park_reproduces_opencv() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/handeye/opencv_vectors.json"
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("vectors")).expect("JSON");
    for c in v["cases"].as_array().expect("cases").iter().step_by(2) {
        let input = json!({"R_gripper2base": c["R_gripper2base"], "t_gripper2base": c["t_gripper2base"],
                           "R_target2cam": c["R_target2cam"], "t_target2cam": c["t_target2cam"]});
        let (code, stdout, stderr) = relais_stdin(
            &["calib", "handeye", "-", "--method", "park"],
            &input.to_string(),
        );
        assert_eq!(code, Some(0), "{stderr}");
        let out: Value = serde_json::from_str(&stdout).expect("JSON");
        for (a, b) in flat(&out["R_cam2gripper"])
            .iter()
            .zip(flat(&c["park"]["R"]))
        {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        for (a, b) in flat(&out["t_cam2gripper"])
            .iter()
            .zip(flat(&c["park"]["t"]))
        {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        assert!(out["residual_rot_deg"].as_f64().expect("residual") >= 0.0);
    }
}

fn rot(rx: f64, ry: f64, rz: f64) -> [[f64; 3]; 3] {
    let (a, b, c) = (rx.to_radians(), ry.to_radians(), rz.to_radians());
    let m = nalgebra::Rotation3::from_euler_angles(a, b, c);
    let m = m.matrix();
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

#[test]
fn imu_camera_and_gps_camera_recover_known_calibrations() {
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let r_ci = Rotation3::from_euler_angles(1.2, -0.3, 0.5);
    let r_gw = Rotation3::from_axis_angle(&Vector3::z_axis(), 25f64.to_radians());
    let tilts = [
        (10.0, 0.0, 30.0),
        (-15.0, 20.0, 100.0),
        (5.0, -25.0, 200.0),
        (30.0, 10.0, -60.0),
    ];
    let (mut cw, mut ig) = (Vec::new(), Vec::new());
    for (a, b, c) in tilts {
        let r = rot(a, b, c);
        let r_ig = Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| r[i][j]));
        let m = (r_ci * r_ig * r_gw).into_inner();
        cw.push(
            (0..3)
                .map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
        );
        ig.push(r);
    }
    for (method, refine) in [
        ("thesis", true),
        ("thesis", false),
        ("gravity", true),
        ("shah", false),
    ] {
        let input = json!({"R_CW": cw, "R_IG": ig});
        let mut args = vec!["calib", "imu-camera", "-", "--method", method];
        if refine {
            args.push("--refine");
        }
        let (code, stdout, stderr) = relais_stdin(&args, &input.to_string());
        assert_eq!(code, Some(0), "{stderr}");
        let out: Value = serde_json::from_str(&stdout).expect("JSON");
        assert!(
            (out["theta_GW_deg"].as_f64().expect("theta") - 25.0).abs() < 1e-9,
            "{out}"
        );
        assert!(out["residual_deg"].as_f64().expect("res") < 1e-9);
    }
    // --refine with a robot-world solver is refused, not ignored; a misspelt key too.
    for method in ["shah", "li"] {
        let (code, _, stderr) = relais_stdin(
            &["calib", "imu-camera", "-", "--method", method, "--refine"],
            &json!({"R_CW": cw, "R_IG": ig}).to_string(),
        );
        assert_eq!(code, Some(1), "{stderr}");
        assert!(stderr.contains("--refine"), "{stderr}");
    }
    let (code, _, stderr) = relais_stdin(
        &["calib", "imu-camera", "-"],
        &json!({"R_CW": cw, "R_IG": ig, "t_cw": []}).to_string(),
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("unknown key \"t_cw\""), "{stderr}");
    let (code, _, stderr) = relais_stdin(
        &["calib", "imu-camera", "-", "--method", "li"],
        &json!({"R_CW": cw, "R_IG": ig}).to_string(),
    );
    assert_eq!(code, Some(1));
    assert!(stderr.contains("needs translations"), "{stderr}");
    // A 2-D track turned by 30° and moved.
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let gps: Vec<[f64; 2]> = (0..8)
        .map(|i| [i as f64 * 2.0, (i as f64 * 0.7).sin() * 3.0])
        .collect();
    let cam: Vec<[f64; 2]> = gps
        .iter()
        .map(|p| [c * p[0] - s * p[1] + 5.0, s * p[0] + c * p[1] - 2.0])
        .collect();
    for method in ["thesis", "umeyama"] {
        let input = json!({"p_gps": gps, "p_cam": cam});
        let (code, stdout, stderr) = relais_stdin(
            &["calib", "gps-camera", "-", "--method", method],
            &input.to_string(),
        );
        assert_eq!(code, Some(0), "{stderr}");
        let out: Value = serde_json::from_str(&stdout).expect("JSON");
        let r = flat(&out["R"]);
        assert_eq!(r.len(), 4);
        assert!(
            (r[2] - s).abs() < 1e-9 && (flat(&out["t"])[0] - 5.0).abs() < 1e-9,
            "{method}: {out}"
        );
    }
    let (code, _, stderr) = relais_stdin(
        &["calib", "gps-camera", "-", "--method", "thesis", "--scale"],
        &json!({"p_gps": gps, "p_cam": cam}).to_string(),
    );
    assert_eq!(code, Some(1));
    assert!(stderr.contains("--scale needs"));
    let (code, _, stderr) = relais_stdin(
        &["calib", "imu-camera", "-"],
        &json!({"R_CW": cw, "R_IG": &ig[..2]}).to_string(),
    );
    assert_eq!(code, Some(1));
    assert!(stderr.contains("one of each"), "{stderr}");
}
