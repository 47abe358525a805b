//! Noise-free exactness, degenerate data and 180° motions for the IMU/camera, hand-eye
//! and GPS calibrations.

use nalgebra::{Matrix3, Rotation3, Unit, Vector2, Vector3};
use proptest::prelude::*;
use relais_handeye::so3::distance_deg;
use relais_handeye::{
    hand_eye, imu_camera_gravity, imu_camera_thesis, register_thesis, register_umeyama,
    register_umeyama_2d, CalibError, HandEyeMethod, OnlineRgw, OrientationPair, Rigid,
};

fn rz(deg: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), deg.to_radians())
}

/// Vision/IMU pairs of a device tilted in several directions, from known R_CI, R_GW.
fn orientation_pairs(r_ci: &Rotation3<f64>, r_gw: &Rotation3<f64>) -> Vec<OrientationPair> {
    [
        (10.0, 0.0, 30.0),
        (-15.0, 20.0, 100.0),
        (5.0, -25.0, 200.0),
        (30.0, 10.0, -60.0),
        (-8.0, -12.0, 15.0),
    ]
    .iter()
    .map(|&(a, b, c): &(f64, f64, f64)| {
        let r_ig = Rotation3::from_euler_angles(a.to_radians(), b.to_radians(), c.to_radians());
        OrientationPair {
            r_cw: r_ci * r_ig * r_gw,
            r_ig,
        }
    })
    .collect()
}

#[test]
fn imu_camera_methods_are_exact_without_noise() {
    let r_ci = Rotation3::from_euler_angles(1.4, -0.2, 0.7);
    let r_gw = rz(37.0);
    let pairs = orientation_pairs(&r_ci, &r_gw);
    for (name, f) in [
        ("thesis", imu_camera_thesis as fn(&[OrientationPair]) -> _),
        ("gravity", imu_camera_gravity),
    ] {
        let c = f(&pairs).unwrap();
        assert!(distance_deg(&c.r_ci, &r_ci) < 1e-9, "{name}");
        assert!(
            (c.theta_gw_deg - 37.0).abs() < 1e-9,
            "{name}: {}",
            c.theta_gw_deg
        );
        assert!(
            c.residual_deg < 1e-9 && c.theta_spread_deg < 1e-5,
            "{name}: {c:?}"
        );
        assert!((c.r_ci.matrix().determinant() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn the_online_update_follows_a_drifting_heading() {
    let r_ci = Rotation3::from_euler_angles(0.3, 0.1, -1.1);
    let pairs = orientation_pairs(&r_ci, &rz(10.0));
    let calib = imu_camera_thesis(&pairs).unwrap();
    let mut online = OnlineRgw::new(&calib);
    // The magnetic heading drifts by 8°: the next frame's prediction is right again.
    let r_ig = Rotation3::from_euler_angles(0.1, -0.2, 0.4);
    let truth = r_ci * r_ig * rz(18.0);
    assert!(distance_deg(&online.predict(&r_ig), &truth) > 7.0);
    let seen = online
        .update(&OrientationPair { r_cw: truth, r_ig })
        .unwrap();
    assert!((seen - 18.0).abs() < 1e-9);
    assert!(distance_deg(&online.predict(&r_ig), &truth) < 1e-9);
    online
        .update(&OrientationPair {
            r_cw: r_ci * r_ig * rz(20.0),
            r_ig,
        })
        .unwrap();
    assert!(online.spread_deg() > 0.5 && online.spread_deg() < 2.0);
}

#[test]
fn degenerate_orientation_data_is_an_error() {
    let r_ci = Rotation3::from_euler_angles(0.3, 0.1, -1.1);
    // Only headings change: the IMU vertical is always the same direction.
    let pairs: Vec<OrientationPair> = [0.0, 50.0, 120.0, 200.0]
        .iter()
        .map(|&h| {
            let r_ig = rz(h);
            OrientationPair {
                r_cw: r_ci * r_ig * rz(5.0),
                r_ig,
            }
        })
        .collect();
    assert_eq!(
        imu_camera_thesis(&pairs).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    assert_eq!(
        imu_camera_gravity(&pairs).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    assert_eq!(
        imu_camera_thesis(&pairs[..2]).map(|_| ()),
        Err(CalibError::NotEnoughData { got: 2, needed: 3 })
    );
    let mut bad = pairs.clone();
    bad[0].r_cw = Rotation3::from_matrix_unchecked(Matrix3::from_diagonal_element(2.0));
    assert_eq!(
        imu_camera_gravity(&bad).map(|_| ()),
        Err(CalibError::InvalidInput)
    );
}

fn stations(x: &Rigid, motions: &[(Vector3<f64>, f64, Vector3<f64>)]) -> (Vec<Rigid>, Vec<Rigid>) {
    let target = Rigid {
        r: Rotation3::from_euler_angles(0.5, -0.3, 2.0),
        t: Vector3::new(0.4, -0.2, 1.5),
    };
    let mut g = Vec::new();
    let mut c = Vec::new();
    for (axis, deg, t) in motions {
        let bg = Rigid {
            r: Rotation3::from_axis_angle(&Unit::new_normalize(*axis), deg.to_radians()),
            t: *t,
        };
        // T_ct = (T_bg X)⁻¹ T_bt
        let bc_r = bg.r * x.r;
        let bc_t = bg.r * x.t + bg.t;
        let ct_r = bc_r.inverse() * target.r;
        let ct_t = bc_r.inverse() * (target.t - bc_t);
        g.push(bg);
        c.push(Rigid { r: ct_r, t: ct_t });
    }
    (g, c)
}

#[test]
fn hand_eye_survives_motions_of_exactly_180_degrees() {
    let x = Rigid {
        r: Rotation3::from_euler_angles(-0.4, 0.9, 0.2),
        t: Vector3::new(0.05, -0.02, 0.1),
    };
    let motions = [
        (Vector3::new(1.0, 0.0, 0.0), 0.0, Vector3::zeros()),
        (
            Vector3::new(1.0, 0.0, 0.0),
            180.0,
            Vector3::new(0.1, 0.0, 0.0),
        ),
        (
            Vector3::new(0.0, 1.0, 0.0),
            180.0,
            Vector3::new(0.0, 0.2, 0.0),
        ),
        (
            Vector3::new(0.0, 0.3, 1.0),
            90.0,
            Vector3::new(0.0, 0.0, 0.3),
        ),
    ];
    let (g, c) = stations(&x, &motions);
    for method in [
        HandEyeMethod::Park,
        HandEyeMethod::Tsai {
            pair_range_deg: (0.0, 180.0),
        },
        HandEyeMethod::Horaud,
        HandEyeMethod::Andreff,
        HandEyeMethod::Daniilidis,
    ] {
        let r = hand_eye(&g, &c, method).unwrap();
        assert!(
            distance_deg(&r.cam2gripper.r, &x.r) < 1e-8,
            "{method:?}: {r:?}"
        );
        assert!((r.cam2gripper.t - x.t).norm() < 1e-8, "{method:?}");
    }
}

#[test]
fn parallel_motion_axes_are_degenerate() {
    let x = Rigid {
        r: Rotation3::from_euler_angles(-0.4, 0.9, 0.2),
        t: Vector3::new(0.05, -0.02, 0.1),
    };
    let z = Vector3::new(0.0, 0.0, 1.0);
    let motions = [
        (z, 0.0, Vector3::zeros()),
        (z, 30.0, Vector3::new(0.1, 0.0, 0.0)),
        (z, 75.0, Vector3::new(0.0, 0.2, 0.0)),
        (z, 140.0, Vector3::new(0.1, 0.1, 0.0)),
    ];
    let (g, c) = stations(&x, &motions);
    assert_eq!(
        hand_eye(&g, &c, HandEyeMethod::Park).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    assert_eq!(
        hand_eye(&g[..2], &c[..2], HandEyeMethod::Park).map(|_| ()),
        Err(CalibError::NotEnoughData { got: 2, needed: 3 })
    );
    assert_eq!(
        hand_eye(&g, &c[..3], HandEyeMethod::Park).map(|_| ()),
        Err(CalibError::LengthMismatch)
    );
}

#[test]
fn gps_registration_is_exact_without_noise_and_rejects_bad_tracks() {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7);
    let t = Vector3::new(650_000.0 * 0.0 + 12.0, -4.0, 1.6);
    let gps: Vec<Vector3<f64>> = (0..10)
        .map(|i| {
            let s = i as f64;
            Vector3::new(3.0 * s, 1.5 * s * s * 0.1 + (s * 0.9).sin() * 4.0, 0.0)
        })
        .collect();
    let cam: Vec<Vector3<f64>> = gps.iter().map(|p| r * p + t).collect();
    for reg in [
        register_thesis(&gps, &cam).unwrap(),
        register_umeyama(&gps, &cam, false).unwrap(),
    ] {
        assert!((reg.r - r.matrix()).norm() < 1e-9, "{reg:?}");
        assert!((reg.t - t).norm() < 1e-8);
        assert!(reg.rms.norm() < 1e-8);
    }
    let scaled: Vec<Vector3<f64>> = gps.iter().map(|p| 1.3 * (r * p) + t).collect();
    let reg = register_umeyama(
        &gps.iter()
            .map(|p| p + Vector3::new(0.0, 0.0, p.x * 0.1))
            .collect::<Vec<_>>(),
        &scaled
            .iter()
            .zip(&gps)
            .map(|(c, p)| c + 1.3 * (r * Vector3::new(0.0, 0.0, p.x * 0.1)))
            .collect::<Vec<_>>(),
        true,
    )
    .unwrap();
    assert!((reg.scale - 1.3).abs() < 1e-9, "{reg:?}");
    let g2: Vec<Vector2<f64>> = gps.iter().map(|p| p.xy()).collect();
    let c2: Vec<Vector2<f64>> = cam.iter().map(|p| p.xy()).collect();
    let reg = register_umeyama_2d(&g2, &c2, false).unwrap();
    assert!((reg.r[(1, 0)] - 0.7f64.sin()).abs() < 1e-12 && (reg.t - t.xy()).norm() < 1e-9);
    // A track with every point at one place.
    let same = vec![Vector3::new(1.0, 2.0, 0.0); 6];
    assert_eq!(
        register_umeyama(&same, &same, false).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    assert_eq!(
        register_thesis(&same, &same).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    let mut nan = gps.clone();
    nan[3].x = f64::NAN;
    assert_eq!(
        register_umeyama(&nan, &cam, false).map(|_| ()),
        Err(CalibError::InvalidInput)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Umeyama's rotation is a rotation (det +1) whatever the data, reflection-like
    /// configurations included.
    #[test]
    fn registration_never_returns_a_reflection(pts in proptest::collection::vec((-50.0f64..50.0, -50.0f64..50.0, -5.0f64..5.0, -50.0f64..50.0, -50.0f64..50.0, -5.0f64..5.0), 3..12)) {
        let gps: Vec<Vector3<f64>> = pts.iter().map(|p| Vector3::new(p.0, p.1, p.2)).collect();
        let cam: Vec<Vector3<f64>> = pts.iter().map(|p| Vector3::new(p.3, p.4, p.5)).collect();
        if let Ok(reg) = register_umeyama(&gps, &cam, true) {
            prop_assert!((reg.r.determinant() - 1.0).abs() < 1e-9);
            prop_assert!((reg.r.transpose() * reg.r - Matrix3::identity()).norm() < 1e-9);
        }
    }

    /// Noise-free hand-eye data give back X for random motions.
    #[test]
    fn hand_eye_is_exact_on_random_motions(seed in 0u64..1000) {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1); ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0 };
        let x = Rigid { r: Rotation3::from_euler_angles(next() * 3.0, next(), next() * 3.0), t: Vector3::new(next(), next(), next()) * 0.1 };
        let motions: Vec<(Vector3<f64>, f64, Vector3<f64>)> = (0..5)
            .map(|_| (Vector3::new(next(), next(), next()) + Vector3::new(0.0, 0.0, 0.01), 170.0 * next().abs(), Vector3::new(next(), next(), next())))
            .collect();
        let (g, c) = stations(&x, &motions);
        if let Ok(r) = hand_eye(&g, &c, HandEyeMethod::Park) {
            prop_assert!(distance_deg(&r.cam2gripper.r, &x.r) < 1e-7);
            prop_assert!((r.cam2gripper.t - x.t).norm() < 1e-7);
        }
    }
}

#[test]
fn pure_rotations_are_solved_by_every_method() {
    // No translation anywhere (the IMU/camera case as AX = XB): the dual-quaternion null
    // space is then exactly two-dimensional with a root of the constraint at infinity.
    let x = Rigid {
        r: Rotation3::from_euler_angles(-0.4, 0.9, 0.2),
        t: Vector3::zeros(),
    };
    let z = Vector3::zeros();
    let motions = [
        (Vector3::new(1.0, 0.0, 0.0), 0.0, z),
        (Vector3::new(1.0, 0.2, 0.0), 40.0, z),
        (Vector3::new(0.0, 1.0, 0.3), 70.0, z),
        (Vector3::new(0.0, 0.3, 1.0), 90.0, z),
    ];
    let (g, c) = stations(&x, &motions);
    let g: Vec<Rigid> = g.iter().map(|p| Rigid { r: p.r, t: z }).collect();
    let c: Vec<Rigid> = c.iter().map(|p| Rigid { r: p.r, t: z }).collect();
    for method in [
        HandEyeMethod::Park,
        HandEyeMethod::Horaud,
        HandEyeMethod::Andreff,
        HandEyeMethod::Daniilidis,
        HandEyeMethod::AxisAlignment,
    ] {
        let r = hand_eye(&g, &c, method).unwrap();
        assert!(distance_deg(&r.cam2gripper.r, &x.r) < 1e-9, "{method:?}");
        assert!(r.cam2gripper.t.norm() < 1e-9, "{method:?}");
    }
}

#[test]
fn geodesic_refinement_lowers_the_residual_and_keeps_exact_solutions() {
    use relais_handeye::{refine_hand_eye, refine_imu_camera};
    // IMU/camera: noisy observations, refined from the thesis's estimate.
    let r_ci = Rotation3::from_euler_angles(1.4, -0.2, 0.7);
    let mut pairs = orientation_pairs(&r_ci, &rz(37.0));
    let exact = imu_camera_thesis(&pairs).unwrap();
    let kept = refine_imu_camera(&pairs, &exact, 10).unwrap();
    assert!(distance_deg(&kept.r_ci, &r_ci) < 1e-9 && (kept.theta_gw_deg - 37.0).abs() < 1e-9);
    for (k, p) in pairs.iter_mut().enumerate() {
        let wobble = Rotation3::from_euler_angles(0.01 * (k as f64).sin(), -0.008 * k as f64, 0.02);
        p.r_ig = wobble * p.r_ig;
    }
    let start = imu_camera_thesis(&pairs).unwrap();
    let better = refine_imu_camera(&pairs, &start, 20).unwrap();
    assert!(
        better.residual_deg <= start.residual_deg + 1e-12,
        "{better:?} vs {start:?}"
    );
    // Hand-eye: the same for a noisy Tsai start.
    let x = Rigid {
        r: Rotation3::from_euler_angles(-0.4, 0.9, 0.2),
        t: Vector3::new(0.05, -0.02, 0.1),
    };
    let motions = [
        (Vector3::new(1.0, 0.0, 0.0), 0.0, Vector3::zeros()),
        (
            Vector3::new(1.0, 0.2, 0.0),
            40.0,
            Vector3::new(0.1, 0.0, 0.0),
        ),
        (
            Vector3::new(0.0, 1.0, 0.3),
            70.0,
            Vector3::new(0.0, 0.2, 0.0),
        ),
        (
            Vector3::new(0.0, 0.3, 1.0),
            90.0,
            Vector3::new(0.0, 0.0, 0.3),
        ),
        (
            Vector3::new(1.0, 1.0, 0.0),
            120.0,
            Vector3::new(0.1, 0.1, 0.0),
        ),
    ];
    let (g, mut c) = stations(&x, &motions);
    let tsai = HandEyeMethod::Tsai {
        pair_range_deg: (0.0, 180.0),
    };
    let exact = hand_eye(&g, &c, tsai).unwrap();
    let kept = refine_hand_eye(&g, &c, &exact, 10).unwrap();
    assert!(
        distance_deg(&kept.cam2gripper.r, &x.r) < 1e-9 && (kept.cam2gripper.t - x.t).norm() < 1e-9
    );
    for (k, p) in c.iter_mut().enumerate() {
        p.r =
            Rotation3::from_euler_angles(0.004 * k as f64, -0.006, 0.003 * (k as f64).cos()) * p.r;
    }
    let start = hand_eye(&g, &c, tsai).unwrap();
    let better = refine_hand_eye(&g, &c, &start, 20).unwrap();
    assert!(
        better.residual_rot_deg <= start.residual_rot_deg + 1e-12,
        "{better:?} vs {start:?}"
    );
}

/// Motions that cannot determine X are refused by every hand-eye method: all poses the
/// same, and every rotation about one axis; collinear
/// points are refused by the thesis's GPS registration as by Umeyama's.
#[test]
fn unobservable_calibrations_are_refused_by_every_method() {
    let x = Rigid {
        r: Rotation3::from_euler_angles(0.3, -0.2, 1.1),
        t: Vector3::new(0.05, -0.02, 0.1),
    };
    let pose = |r: Rotation3<f64>, t: Vector3<f64>| Rigid { r, t };
    let same: Vec<Rigid> = (0..5)
        .map(|_| pose(rz(20.0), Vector3::new(0.1, 0.2, 0.3)))
        .collect();
    let one_axis: Vec<Rigid> = (0..5)
        .map(|k| pose(rz(15.0 * k as f64), Vector3::new(0.1 * k as f64, 0.0, 0.2)))
        .collect();
    for gripper in [same, one_axis] {
        // The camera side: the gripper's poses seen through X (any consistent list; the
        // motions alone make the data degenerate).
        let cam: Vec<Rigid> = gripper
            .iter()
            .map(|g| Rigid {
                r: x.r.inverse() * g.r * x.r,
                t: x.r.inverse() * g.t,
            })
            .collect();
        for method in [
            HandEyeMethod::Park,
            HandEyeMethod::Horaud,
            HandEyeMethod::Andreff,
            HandEyeMethod::Daniilidis,
            HandEyeMethod::Tsai {
                pair_range_deg: (0.0, 180.0),
            },
        ] {
            assert_eq!(
                hand_eye(&gripper, &cam, method).map(|_| ()),
                Err(CalibError::Degenerate),
                "{method:?}"
            );
        }
    }
    let line: Vec<Vector3<f64>> = (0..6)
        .map(|k| Vector3::new(k as f64, 2.0 * k as f64, 0.0))
        .collect();
    let moved: Vec<Vector3<f64>> = line
        .iter()
        .map(|p| rz(30.0) * p + Vector3::new(1.0, 0.0, 0.0))
        .collect();
    assert_eq!(
        register_thesis(&line, &moved).map(|_| ()),
        Err(CalibError::Degenerate)
    );
    assert_eq!(
        register_umeyama(&line, &moved, false).map(|_| ()),
        Err(CalibError::Degenerate)
    );
}
