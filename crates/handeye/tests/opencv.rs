//! Hand-eye against OpenCV's calibrateHandEye (fixtures/handeye/make_vectors.py).

use nalgebra::{Matrix3, Rotation3, Vector3};
use relais_handeye::so3::distance_deg;
use relais_handeye::{hand_eye, HandEyeMethod, Rigid, TSAI_OPENCV_RANGE_DEG};
use serde_json::Value;

fn mat(v: &Value) -> Matrix3<f64> {
    let r: Vec<Vec<f64>> = v
        .as_array()
        .expect("rows")
        .iter()
        .map(|row| {
            row.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("num"))
                .collect()
        })
        .collect();
    Matrix3::from_fn(|i, j| r[i][j])
}

fn vec3(v: &Value) -> Vector3<f64> {
    let a: Vec<f64> = v
        .as_array()
        .expect("vec")
        .iter()
        .map(|x| x.as_f64().expect("num"))
        .collect();
    Vector3::new(a[0], a[1], a[2])
}

fn rigids(c: &Value, r: &str, t: &str) -> Vec<Rigid> {
    c[r].as_array()
        .expect("R")
        .iter()
        .zip(c[t].as_array().expect("t"))
        .map(|(r, t)| Rigid {
            r: Rotation3::from_matrix_unchecked(mat(r)),
            t: vec3(t),
        })
        .collect()
}

#[test]
fn park_and_filtered_tsai_equal_opencv_and_every_method_is_exact_without_noise() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/handeye/opencv_vectors.json"
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("vectors")).expect("JSON");
    for c in v["cases"].as_array().expect("cases") {
        let g = rigids(c, "R_gripper2base", "t_gripper2base");
        let t = rigids(c, "R_target2cam", "t_target2cam");
        let noise = c["noise_deg"].as_f64().expect("noise");
        let truth = Rotation3::from_matrix_unchecked(mat(&c["R_true"]));
        let t_true = vec3(&c["t_true"]);
        let park = hand_eye(&g, &t, HandEyeMethod::Park).expect("park");
        let cv_park = Rotation3::from_matrix_unchecked(mat(&c["park"]["R"]));
        let d = distance_deg(&park.cam2gripper.r, &cv_park);
        assert!(d < 1e-9, "noise {noise}: Park vs OpenCV PARK {d}°");
        assert!((park.cam2gripper.t - vec3(&c["park"]["t"])).norm() < 1e-9);
        let tsai = hand_eye(
            &g,
            &t,
            HandEyeMethod::Tsai {
                pair_range_deg: (0.0, 180.0),
            },
        )
        .expect("tsai");
        let horaud = hand_eye(&g, &t, HandEyeMethod::Horaud).expect("horaud");
        let andreff = hand_eye(&g, &t, HandEyeMethod::Andreff).expect("andreff");
        let axes = hand_eye(&g, &t, HandEyeMethod::AxisAlignment).expect("axes");
        if noise == 0.0 {
            assert!(distance_deg(&axes.cam2gripper.r, &truth) < 1e-9);
            assert!((axes.cam2gripper.t - t_true).norm() < 1e-9);
        } else {
            assert!(distance_deg(&axes.cam2gripper.r, &truth) < 3.0 * noise);
        }
        let dq = hand_eye(&g, &t, HandEyeMethod::Daniilidis).expect("daniilidis");
        let cv = Rotation3::from_matrix_unchecked(mat(&c["daniilidis"]["R"]));
        let d = distance_deg(&dq.cam2gripper.r, &cv);
        assert!(
            d < 1e-9,
            "noise {noise}: Daniilidis vs OpenCV DANIILIDIS {d}°"
        );
        assert!((dq.cam2gripper.t - vec3(&c["daniilidis"]["t"])).norm() < 1e-9);
        // Horaud equals OpenCV's HORAUD on every set, noisy ones included.
        let cv = Rotation3::from_matrix_unchecked(mat(&c["horaud"]["R"]));
        let d = distance_deg(&horaud.cam2gripper.r, &cv);
        assert!(d < 1e-9, "noise {noise}: Horaud vs OpenCV HORAUD {d}°");
        assert!((horaud.cam2gripper.t - vec3(&c["horaud"]["t"])).norm() < 1e-9);
        // Andreff: OpenCV solves rotation and translation jointly, we solve the rotation
        // alone; equal without noise, equally far from the truth with it.
        let cv = Rotation3::from_matrix_unchecked(mat(&c["andreff"]["R"]));
        if noise == 0.0 {
            assert!(distance_deg(&andreff.cam2gripper.r, &cv) < 1e-9);
            assert!(distance_deg(&andreff.cam2gripper.r, &truth) < 1e-9);
            assert!((andreff.cam2gripper.t - t_true).norm() < 1e-9);
        } else {
            let (ours, theirs) = (
                distance_deg(&andreff.cam2gripper.r, &truth),
                distance_deg(&cv, &truth),
            );
            assert!(
                ours < 1.25 * theirs + 0.01,
                "Andreff {ours}° vs OpenCV's {theirs}°"
            );
        }
        if noise == 0.0 {
            for (name, r) in [("park", &park), ("tsai", &tsai)] {
                let e = distance_deg(&r.cam2gripper.r, &truth);
                assert!(e < 1e-9, "{name} noise-free: {e}°");
                assert!((r.cam2gripper.t - t_true).norm() < 1e-9, "{name} t");
                assert!(r.residual_rot_deg < 1e-9);
            }
            let cv_tsai = Rotation3::from_matrix_unchecked(mat(&c["tsai"]["R"]));
            assert!(distance_deg(&tsai.cam2gripper.r, &cv_tsai) < 1e-7);
        } else {
            // OpenCV's TSAI with its pair filter, on the same noisy pairs.
            let f = hand_eye(
                &g,
                &t,
                HandEyeMethod::Tsai {
                    pair_range_deg: TSAI_OPENCV_RANGE_DEG,
                },
            )
            .expect("filtered tsai");
            let cv_tsai = Rotation3::from_matrix_unchecked(mat(&c["tsai"]["R"]));
            let d = distance_deg(&f.cam2gripper.r, &cv_tsai);
            assert!(
                d < 1e-9,
                "noise {noise}: Tsai with OpenCV's filter vs TSAI {d}°"
            );
            assert!(
                (f.cam2gripper.t - vec3(&c["tsai"]["t"])).norm() < 1e-9,
                "Tsai t"
            );
            // Near the truth at the noise level.
            assert!(distance_deg(&park.cam2gripper.r, &truth) < 3.0 * noise);
            assert!(distance_deg(&tsai.cam2gripper.r, &truth) < 3.0 * noise);
        }
    }
}

#[test]
fn shah_and_li_equal_opencv_robot_world_and_are_exact_without_noise() {
    use relais_handeye::robot_world_shah;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/handeye/opencv_vectors.json"
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("vectors")).expect("JSON");
    for c in v["robot_world"].as_array().expect("robot_world") {
        let a = rigids(c, "R_world2cam", "t_world2cam");
        let b = rigids(c, "R_base2gripper", "t_base2gripper");
        let noise = c["noise_deg"].as_f64().expect("noise");
        let rw = robot_world_shah(&a, &b).expect("shah");
        let (rx, rz) = (
            Rotation3::from_matrix_unchecked(mat(&c["R_X"])),
            Rotation3::from_matrix_unchecked(mat(&c["R_Z"])),
        );
        let cv_x = Rotation3::from_matrix_unchecked(mat(&c["shah"]["R_base2world"]));
        let cv_z = Rotation3::from_matrix_unchecked(mat(&c["shah"]["R_gripper2cam"]));
        let (dx, dz) = (distance_deg(&rw.x.r, &cv_x), distance_deg(&rw.z.r, &cv_z));
        assert!(
            dx < 1e-9 && dz < 1e-9,
            "noise {noise}: Shah vs OpenCV SHAH {dx}°, {dz}°"
        );
        assert!((rw.x.t - vec3(&c["shah"]["t_base2world"])).norm() < 1e-9);
        assert!((rw.z.t - vec3(&c["shah"]["t_gripper2cam"])).norm() < 1e-9);
        let li = relais_handeye::robot_world_li(&a, &b).expect("li");
        let cv_x = Rotation3::from_matrix_unchecked(mat(&c["li"]["R_base2world"]));
        let cv_z = Rotation3::from_matrix_unchecked(mat(&c["li"]["R_gripper2cam"]));
        let (dx, dz) = (distance_deg(&li.x.r, &cv_x), distance_deg(&li.z.r, &cv_z));
        assert!(
            dx < 1e-9 && dz < 1e-9,
            "noise {noise}: Li vs OpenCV LI {dx}°, {dz}°"
        );
        assert!((li.x.t - vec3(&c["li"]["t_base2world"])).norm() < 1e-9);
        assert!((li.z.t - vec3(&c["li"]["t_gripper2cam"])).norm() < 1e-9);
        if noise == 0.0 {
            assert!(distance_deg(&rw.x.r, &rx) < 1e-9 && distance_deg(&rw.z.r, &rz) < 1e-9);
            assert!(
                (rw.x.t - vec3(&c["t_X"])).norm() < 1e-9
                    && (rw.z.t - vec3(&c["t_Z"])).norm() < 1e-9
            );
        }
    }
}
