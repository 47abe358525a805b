//! Property and exactness tests.

use nalgebra::{Rotation3, Vector2, Vector3};
use proptest::prelude::*;
use relais_camera_model::{
    calibrate_dlt, CalibrationError, Camera, Distortion, Intrinsics, ProjectError, UnprojectError,
};

#[test]
fn preset_round_trip_over_the_whole_image_below_1e9_px() {
    let cam = Camera::ueye_ui_2220re();
    let mut worst = 0.0f64;
    for v in 0..=576 {
        for u in 0..=768 {
            let pixel = Vector2::new(f64::from(u), f64::from(v));
            let ray = cam.unproject(&pixel).unwrap();
            let back = cam.project(&(ray * 7.0)).unwrap();
            worst = worst.max((back - pixel).norm());
        }
    }
    assert!(worst < 1e-9, "worst round trip {worst} px");
}

fn check_jacobian(cam: &Camera, p: Vector3<f64>) {
    let (_, j) = cam.project_with_jacobian(&p).unwrap();
    for axis in 0..3 {
        let h = 1e-6 * p.norm();
        let mut a = p;
        let mut b = p;
        a[axis] += h;
        b[axis] -= h;
        let numeric = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
        let analytic = j.column(axis);
        assert!(
            (numeric - analytic).norm() < 1e-5 * (1.0 + analytic.norm()),
            "axis {axis}: {numeric} vs {analytic}"
        );
    }
}

fn arb_camera() -> impl Strategy<Value = Camera> {
    (
        (
            300.0f64..2000.0,
            0.9f64..1.1,
            300.0f64..500.0,
            200.0f64..350.0,
            -2.0f64..2.0,
        ),
        (
            -0.4f64..0.2,
            -0.2f64..0.4,
            -0.002f64..0.002,
            -0.002f64..0.002,
            -0.05f64..0.05,
        ),
    )
        .prop_map(|((f, aspect, cx, cy, skew), (k1, k2, p1, p2, k3))| {
            Camera::new(
                Intrinsics::new(f, f * aspect, cx, cy, skew).unwrap(),
                Distortion::new(k1, k2, p1, p2, k3).unwrap(),
                768,
                576,
            )
            .unwrap()
        })
}

proptest! {
    #[test]
    fn unproject_inverts_project(cam in arb_camera(), u in 0.0f64..768.0, v in 0.0f64..576.0) {
        let pixel = Vector2::new(u, v);
        match cam.undistort(&pixel) {
            Ok(n) => {
                let back = cam.project(&Vector3::new(n.x, n.y, 1.0)).unwrap();
                prop_assert!((back - pixel).norm() < 1e-9, "{}", (back - pixel).norm());
            }
            // Only pixels beyond the fold of the distortion may fail.
            Err(e) => prop_assert_eq!(e, UnprojectError::OutsideDistortionDomain),
        }
    }

    #[test]
    fn jacobian_matches_finite_differences(
        cam in arb_camera(), x in -0.4f64..0.4, y in -0.3f64..0.3, z in 0.5f64..50.0,
    ) {
        check_jacobian(&cam, Vector3::new(x * z, y * z, z));
    }

    #[test]
    fn noise_free_dlt_recovers_k_r_t(
        f in 400.0f64..3000.0, aspect in 0.8f64..1.2, cx in 200.0f64..600.0, cy in 150.0f64..450.0,
        skew in -3.0f64..3.0, angles in prop::array::uniform3(-3.0f64..3.0),
        t in prop::array::uniform3(-5.0f64..5.0), seed in 0u64..1000,
    ) {
        let k = Intrinsics::new(f, f * aspect, cx, cy, skew).unwrap();
        let r_cw = Rotation3::from_euler_angles(angles[0], angles[1], angles[2]);
        // A box of points 10–20 units in front of the camera.
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let t_cw = Vector3::new(t[0], t[1], t[2]);
        let mut world = Vec::new();
        let mut pixels = Vec::new();
        for _ in 0..20 {
            let p_c = Vector3::new(next() * 8.0 - 4.0, next() * 6.0 - 3.0, 10.0 + next() * 10.0);
            let p_w = r_cw.inverse() * (p_c - t_cw);
            world.push(p_w);
            pixels.push(k.to_pixel(&Vector2::new(p_c.x / p_c.z, p_c.y / p_c.z)));
        }
        let cal = calibrate_dlt(&world, &pixels).unwrap();
        let d = cal.decomposition;
        prop_assert!((d.intrinsics.matrix() - k.matrix()).norm() < 1e-8 * f);
        prop_assert!((d.r_cw.matrix() - r_cw.matrix()).norm() < 1e-8);
        prop_assert!((d.t_cw - t_cw).norm() < 1e-8 * (1.0 + t_cw.norm()));
        prop_assert!(cal.rms_px < 1e-8);
    }
}

#[test]
fn jacobian_of_preset() {
    check_jacobian(&Camera::ueye_ui_2220re(), Vector3::new(3.0, -2.0, 25.0));
}

#[test]
fn bad_inputs_are_typed_errors() {
    let cam = Camera::ueye_ui_2220re();
    assert_eq!(
        cam.project(&Vector3::new(0.0, 0.0, -1.0)),
        Err(ProjectError::BehindCamera)
    );
    assert_eq!(
        cam.project(&Vector3::new(0.0, 0.0, 0.0)),
        Err(ProjectError::BehindCamera)
    );
    assert_eq!(
        cam.project(&Vector3::new(f64::NAN, 0.0, 1.0)),
        Err(ProjectError::NonFinite)
    );
    assert_eq!(
        cam.undistort(&Vector2::new(f64::INFINITY, 0.0)),
        Err(UnprojectError::NonFinite)
    );
    assert!(Intrinsics::new(-1.0, 1.0, 0.0, 0.0, 0.0).is_err());
    assert!(Camera::new(*cam.intrinsics(), *cam.distortion(), 0, 576).is_err());

    // Barrel distortion folds: beyond the fold radius there is no pixel.
    let barrel = Distortion::new(-0.5, 0.0, 0.0, 0.0, 0.0).unwrap();
    let r_max = barrel.max_radius();
    assert!(
        (r_max - (1.0f64 / 1.5).sqrt()).abs() < 1e-9,
        "fold at {r_max}"
    );
    let wide = Camera::new(*cam.intrinsics(), barrel, 768, 576).unwrap();
    assert_eq!(
        wide.project(&Vector3::new(1.0, 0.0, 1.0)),
        Err(ProjectError::OutsideDistortionDomain)
    );

    let world: Vec<_> = (0..8)
        .map(|i| Vector3::new(f64::from(i), 2.0 * f64::from(i), 0.0))
        .collect();
    let pixels: Vec<_> = (0..8).map(|i| Vector2::new(f64::from(i), 0.0)).collect();
    assert_eq!(
        calibrate_dlt(&world, &pixels),
        Err(CalibrationError::Coplanar)
    );
    assert_eq!(
        calibrate_dlt(&world[..5], &pixels[..5]),
        Err(CalibrationError::TooFewPoints { got: 5 })
    );
    assert!(matches!(
        calibrate_dlt(&world, &pixels[..7]),
        Err(CalibrationError::LengthMismatch { .. })
    ));
}
