//! Agreement with OpenCV's solvePnP on noisy scenes (fixtures/pose-oi/make_vectors.py):
//! relais's OI + pixel refinement and OpenCV's Levenberg–Marquardt (ITERATIVE, polished
//! to convergence) minimise the same reprojection error, so they must meet.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_pose_oi::{reprojection_stats, rotation_angle, solve_pose, Init, OiConfig, Pose};
use serde_json::Value;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn matrix(v: &Value) -> Matrix3<f64> {
    let rows: Vec<f64> = v.as_array().unwrap().iter().flat_map(floats).collect();
    Matrix3::from_row_slice(&rows)
}

#[test]
fn refined_pose_meets_opencv_iterative() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/pose-oi/opencv_pose_vectors.json"
    );
    let data: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let k = floats(&data["K"]);
    let d = floats(&data["dist"]);
    let camera = Camera::new(
        Intrinsics::new(k[0], k[1], k[2], k[3], 0.0).unwrap(),
        Distortion::new(d[0], d[1], d[2], d[3], d[4]).unwrap(),
        768,
        576,
    )
    .unwrap();
    let config = OiConfig::default().with_image_refinement(20);
    let cases = data["cases"].as_array().unwrap();
    let (mut worst_angle, mut worst_t, mut opencv_invalid) = (0.0f64, 0.0f64, 0usize);
    for case in cases {
        let points: Vec<Vector3<f64>> = case["points3d"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Vector3::from_vec(floats(p)))
            .collect();
        let pixels: Vec<Vector2<f64>> = case["points2d"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Vector2::from_vec(floats(p)))
            .collect();
        let mut scratch = vec![Vector2::zeros(); points.len()];
        let (sol, stats) =
            solve_pose(&camera, &points, &pixels, Init::Auto, &config, &mut scratch).unwrap();
        let r_true = Rotation3::from_matrix_unchecked(matrix(&case["R_true"]));
        assert!(
            rotation_angle(&sol.pose.r_cw, &r_true).to_degrees() < 5.0,
            "relais failed a scene"
        );
        let cv = &case["iterative"];
        let r_cv = Rotation3::from_matrix_unchecked(matrix(&cv["R"]));
        let t_cv = Vector3::from_vec(floats(&cv["t"]));
        match reprojection_stats(&camera, &Pose::new(r_cv, t_cv), &points, &pixels, None) {
            // OpenCV's LM stops a little early: ours is at least as low, and close.
            Ok(cv_stats) => {
                assert!(
                    stats.rms_px <= cv_stats.rms_px + 1e-12,
                    "{} > {}",
                    stats.rms_px,
                    cv_stats.rms_px
                );
                worst_angle = worst_angle.max(rotation_angle(&sol.pose.r_cw, &r_cv));
                worst_t = worst_t.max((sol.pose.t_cw - t_cv).norm() / t_cv.norm());
            }
            // ITERATIVE converged to a pose with the scene behind the camera.
            Err(_) => opencv_invalid += 1,
        }
    }
    assert!(cases.len() >= 50);
    assert!(
        opencv_invalid * 10 < cases.len(),
        "OpenCV failed {opencv_invalid} scenes"
    );
    assert!(
        worst_angle < 1e-4,
        "worst rotation difference {worst_angle:e} rad"
    );
    assert!(
        worst_t < 1e-4,
        "worst relative translation difference {worst_t:e}"
    );
}
