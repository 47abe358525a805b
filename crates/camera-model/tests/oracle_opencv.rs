//! Agreement with OpenCV on vectors made by `fixtures/camera-model/make_vectors.py`.

use nalgebra::{Matrix3, Matrix3x4, Vector2, Vector3};
use relais_camera_model::{decompose_projection, Camera, Distortion, Intrinsics};
use serde_json::Value;

fn vectors() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/camera-model/opencv_vectors.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn camera(c: &Value) -> Camera {
    let k = floats(&c["K"]);
    let d = floats(&c["dist"]);
    let size = floats(&c["size"]);
    Camera::new(
        Intrinsics::new(k[0], k[1], k[2], k[3], 0.0).unwrap(),
        Distortion::new(d[0], d[1], d[2], d[3], d[4]).unwrap(),
        size[0] as u32,
        size[1] as u32,
    )
    .unwrap()
}

#[test]
fn project_agrees_with_opencv_project_points() {
    let v = vectors();
    for (name, c) in v["cameras"].as_object().unwrap() {
        let cam = camera(c);
        let mut worst = 0.0f64;
        for row in c["project"].as_array().unwrap() {
            let r = floats(row);
            let px = cam.project(&Vector3::new(r[0], r[1], r[2])).unwrap();
            worst = worst.max((px - Vector2::new(r[3], r[4])).norm());
        }
        assert!(
            worst < 1e-9,
            "{name}: projectPoints disagreement {worst} px"
        );
    }
}

#[test]
fn undistort_agrees_with_converged_opencv_undistort_points() {
    let v = vectors();
    for (name, c) in v["cameras"].as_object().unwrap() {
        let cam = camera(c);
        let fx = cam.intrinsics().fx;
        let mut worst = 0.0f64;
        for row in c["undistort"].as_array().unwrap() {
            let r = floats(row);
            let n = cam.undistort(&Vector2::new(r[0], r[1])).unwrap();
            worst = worst.max((n - Vector2::new(r[2], r[3])).norm() * fx);
        }
        // OpenCV's fixed-point iteration stops at its own criterion; both solve the
        // same equation.
        assert!(
            worst < 1e-6,
            "{name}: undistortPoints disagreement {worst} px"
        );
    }
}

#[test]
fn converged_undistortion_beats_opencv_default_five_iterations() {
    let v = vectors();
    let c = &v["cameras"]["wide"];
    let cam = camera(c);
    let (mut ours, mut theirs) = (0.0f64, 0.0f64);
    for row in c["undistort_default"].as_array().unwrap() {
        let r = floats(row);
        let pixel = Vector2::new(r[0], r[1]);
        let n = cam.undistort(&pixel).unwrap();
        let round_trip =
            |p: Vector2<f64>| (cam.project(&Vector3::new(p.x, p.y, 1.0)).unwrap() - pixel).norm();
        ours = ours.max(round_trip(n));
        theirs = theirs.max(round_trip(Vector2::new(r[2], r[3])));
    }
    assert!(ours < 1e-9, "ours {ours} px");
    assert!(
        theirs > 1e-3,
        "OpenCV's default was expected to be visibly off: {theirs} px"
    );
}

#[test]
fn decomposition_agrees_with_opencv_decompose_projection_matrix() {
    let v = vectors();
    for case in v["decompose"].as_array().unwrap() {
        let p = floats(
            &case["P"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap().clone())
                .collect(),
        );
        let p = Matrix3x4::from_row_slice(&p);
        let k_cv = Matrix3::from_row_slice(&floats(
            &case["K"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap().clone())
                .collect(),
        ));
        let r_cv = Matrix3::from_row_slice(&floats(
            &case["R"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap().clone())
                .collect(),
        ));
        let t_cv = Vector3::from_row_slice(&floats(&case["t"]));
        let d = decompose_projection(&p).unwrap();
        let k = d.intrinsics.matrix();
        assert!((k - k_cv).norm() < 1e-8 * k_cv.norm(), "K {k} vs {k_cv}");
        assert!((d.r_cw.matrix() - r_cv).norm() < 1e-10, "R");
        assert!((d.t_cw - t_cv).norm() < 1e-9 * (1.0 + t_cv.norm()), "t");
    }
}
