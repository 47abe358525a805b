//! Arbitrary poses, orientation pairs and point tracks into every calibration: no panic,
//! and every `Ok` rotation is a rotation (orthonormal, det +1) with finite residuals.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_handeye::{
    hand_eye, imu_camera_gravity, imu_camera_thesis, register_thesis, register_umeyama,
    register_umeyama_2d, HandEyeMethod, OrientationPair, Rigid,
};

fn is_rotation(m: &Matrix3<f64>) -> bool {
    (m.transpose() * m - Matrix3::identity()).norm() < 1e-6 && (m.determinant() - 1.0).abs() < 1e-6
}

fn rot(v: &[f64]) -> Rotation3<f64> {
    Rotation3::from_scaled_axis(Vector3::new(v[0], v[1], v[2]))
}

fuzz_target!(|data: &[u8]| {
    let v = floats::<60>(data);
    let rigid = |k: usize| Rigid {
        r: rot(&v[6 * k..6 * k + 3]),
        t: Vector3::new(v[6 * k + 3], v[6 * k + 4], v[6 * k + 5]),
    };
    let g: Vec<Rigid> = (0..5).map(rigid).collect();
    let c: Vec<Rigid> = (5..10).map(rigid).collect();
    for method in [
        HandEyeMethod::Park,
        HandEyeMethod::Tsai {
            pair_range_deg: (0.0, 180.0),
        },
        HandEyeMethod::Horaud,
        HandEyeMethod::Andreff,
        HandEyeMethod::Daniilidis,
        HandEyeMethod::AxisAlignment,
    ] {
        if let Ok(x) = hand_eye(&g, &c, method) {
            assert!(is_rotation(x.cam2gripper.r.matrix()));
            assert!(all_finite(x.cam2gripper.t.as_slice()));
            if let Ok(r) = relais_handeye::refine_hand_eye(&g, &c, &x, 3) {
                assert!(is_rotation(r.cam2gripper.r.matrix()));
            }
        }
    }
    let pairs: Vec<OrientationPair> = (0..5)
        .map(|k| OrientationPair {
            r_cw: g[k].r,
            r_ig: c[k].r,
        })
        .collect();
    for f in [imu_camera_thesis, imu_camera_gravity] {
        if let Ok(cal) = f(&pairs) {
            assert!(is_rotation(cal.r_ci.matrix()) && is_rotation(cal.r_gw.matrix()));
            assert!(all_finite(&[
                cal.theta_gw_deg,
                cal.residual_deg,
                cal.theta_spread_deg
            ]));
        }
    }
    let gps: Vec<Vector3<f64>> = (0..10)
        .map(|k| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]))
        .collect();
    let cam: Vec<Vector3<f64>> = (10..20)
        .map(|k| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]))
        .collect();
    for reg in [
        register_thesis(&gps, &cam),
        register_umeyama(&gps, &cam, true),
    ]
    .into_iter()
    .flatten()
    {
        assert!(is_rotation(&reg.r), "{reg:?}");
        assert!(all_finite(reg.t.as_slice()) && reg.scale.is_finite());
    }
    let g2: Vec<Vector2<f64>> = gps.iter().map(|p| p.xy()).collect();
    let c2: Vec<Vector2<f64>> = cam.iter().map(|p| p.xy()).collect();
    if let Ok(reg) = register_umeyama_2d(&g2, &c2, true) {
        assert!((reg.r.determinant() - 1.0).abs() < 1e-9);
    }
});
