//! Model-based property tests: random event sequences never yield a NaN pose, never take
//! a transition the diagram does not have, and after the first pose give one every frame;
//! plus the scenario of the thesis (valid vision, failure, assistance, re-initialisation).

use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use proptest::prelude::*;
use relais_camera_model::Pose;
use relais_handeye::ImuCamera;
use relais_supply_fsm::{
    validate, FsmError, GpsFix, MotionPrediction, Reference, Rejection, Source, State, Supervisor,
    SupervisorConfig, Transition, ValidationConfig, VisionResult,
};

fn calibration(theta_deg: f64) -> ImuCamera {
    ImuCamera::given(Rotation3::from_euler_angles(-1.5, 0.1, 0.2), theta_deg)
}

/// The true world: camera pose at t, IMU R_IG consistent with it.
fn truth(t: f64) -> Pose {
    let r = Rotation3::from_euler_angles(-1.6 + 0.05 * t.sin(), 0.02, 0.3 + 0.01 * t);
    let c = Vector3::new(10.0 + 0.5 * t, -25.0, 1.6);
    Pose::new(r, -(r * c))
}

fn r_ig(calib: &ImuCamera, pose: &Pose) -> Rotation3<f64> {
    calib.r_ci.inverse() * pose.r_cw * calib.r_gw.inverse()
}

#[derive(Debug, Clone)]
enum Ev {
    Imu { noise: f64 },
    Gps { err: (f64, f64), cov: bool },
    Frame { kind: u8, dt: f64 },
    User,
    Garbage,
}

fn event() -> impl Strategy<Value = Ev> {
    prop_oneof![
        (0.0f64..0.05).prop_map(|noise| Ev::Imu { noise }),
        ((-4.0f64..4.0, -4.0f64..4.0), any::<bool>()).prop_map(|(err, cov)| Ev::Gps { err, cov }),
        (0u8..6, 0.0f64..0.3).prop_map(|(kind, dt)| Ev::Frame { kind, dt }),
        Just(Ev::User),
        Just(Ev::Garbage),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_sequences_respect_the_diagram(events in proptest::collection::vec(event(), 1..300)) {
        let calib = calibration(30.0);
        let mut s = Supervisor::new(SupervisorConfig::default(), &calib).unwrap();
        let mut t = 0.0;
        let mut seen_pose = false;
        let mut last_imu = f64::NEG_INFINITY;
        for ev in events {
            match ev {
                Ev::Imu { noise } => {
                    let r = Rotation3::from_scaled_axis(Vector3::new(noise, -noise, noise)) * r_ig(&calib, &truth(t));
                    s.imu(t, r);
                    last_imu = t;
                }
                Ev::Gps { err, cov } => {
                    let c = truth(t).camera_centre();
                    s.gps(GpsFix {
                        t,
                        xy: Vector2::new(c.x + err.0, c.y + err.1),
                        covariance: cov.then(|| Matrix2::identity() * 2.0),
                    });
                }
                Ev::User => {
                    let before = s.state();
                    let rec = s.user_reinit(t);
                    prop_assert!(rec.transition.allowed(before, rec.to));
                    prop_assert_eq!(s.state(), State::Initialisation);
                }
                Ev::Garbage => {
                    s.imu(f64::NAN, Rotation3::identity());
                    s.gps(GpsFix { t, xy: Vector2::new(f64::NAN, 0.0), covariance: None });
                    s.gps(GpsFix { t, xy: Vector2::zeros(), covariance: Some(Matrix2::zeros()) });
                }
                Ev::Frame { kind, dt } => {
                    t += dt;
                    let p = truth(t);
                    let vision = match kind {
                        0 => None,
                        1 => Some(VisionResult { pose: Some(p), points: 40, reprojection_mse: 0.5 }),
                        2 => Some(VisionResult { pose: Some(p), points: 3, reprojection_mse: 0.5 }),
                        3 => Some(VisionResult {
                            pose: Some(Pose::new(p.r_cw, p.t_cw + Vector3::new(f64::NAN, 0.0, 0.0))),
                            points: 40,
                            reprojection_mse: 0.5,
                        }),
                        4 => Some(VisionResult {
                            pose: Some(Pose::new(Rotation3::from_euler_angles(0.0, 1.0, 0.0) * p.r_cw, p.t_cw)),
                            points: 40,
                            reprojection_mse: 0.5,
                        }),
                        _ => Some(VisionResult { pose: Some(p), points: 40, reprojection_mse: f64::NAN }),
                    };
                    let before = s.state();
                    let out = s.frame(t, vision);
                    if let Some(rec) = out.transition {
                        prop_assert!(rec.transition.allowed(before, rec.to), "{:?}", rec);
                        prop_assert_eq!(rec.from, before);
                        prop_assert_eq!(rec.to, out.state);
                    } else {
                        prop_assert_eq!(out.state, before);
                    }
                    if let Some(p) = out.pose {
                        prop_assert!(p.r_cw.matrix().iter().chain(p.t_cw.iter()).all(|v| v.is_finite()));
                        seen_pose = true;
                    } else {
                        prop_assert!(!seen_pose, "a frame without a pose after the first");
                        prop_assert_eq!(out.source, Source::None);
                    }
                    // Only finite, validated vision is shown as vision; a pose 57° off the
                    // IMU only when no recent IMU sample could refute it.
                    if out.source == Source::Vision {
                        prop_assert!(kind == 1 || (kind == 4 && t - last_imu > 0.1), "kind {}", kind);
                    }
                }
            }
        }
    }
}

#[test]
fn the_thesis_cycle_vision_assist_reinit_vision() {
    let calib = calibration(30.0);
    let mut s = Supervisor::new(SupervisorConfig::default(), &calib).unwrap();
    let mut transitions = Vec::new();
    let mut gps_err = Vec::new();
    for k in 0..200 {
        let t = k as f64 * 0.1;
        let p = truth(t);
        s.imu(t, r_ig(&calib, &p));
        if k % 10 == 0 {
            let c = p.camera_centre();
            // A GPS biased by (1.5, -1.0) m: the GP learns it.
            s.gps(GpsFix {
                t,
                xy: Vector2::new(c.x + 1.5, c.y - 1.0),
                covariance: None,
            });
        }
        // Vision fails between 8 s and 12 s (occlusion).
        let occluded = (8.0..12.0).contains(&t);
        let vision = match s.state() {
            State::AssistDominant => None,
            _ if occluded => Some(VisionResult {
                pose: None,
                points: 2,
                reprojection_mse: 0.0,
            }),
            _ => Some(VisionResult {
                pose: Some(p),
                points: 40,
                reprojection_mse: 0.8,
            }),
        };
        let out = s.frame(t, vision);
        if let Some(r) = out.transition {
            transitions.push((r.transition, (r.t * 10.0).round() as i64));
        }
        if out.source == Source::Assistance {
            let e = (out.pose.unwrap().camera_centre() - p.camera_centre())
                .xy()
                .norm();
            gps_err.push(e);
        }
        assert!(out.pose.is_some());
    }
    assert_eq!(
        transitions,
        [
            (Transition::InitValidated, 0),
            (Transition::VisionRejected, 80),
            (Transition::DelayElapsed, 85),
            (Transition::ReinitSucceeded, 120),
        ]
    );
    // The GP removed the GPS bias (1.8 m) from the assistance position.
    let worst = gps_err.iter().cloned().fold(0.0, f64::max);
    assert!(worst < 0.5, "{worst}");
}

#[test]
fn a_gps_jump_does_not_reject_tracked_vision_but_rejects_a_jumped_pose() {
    let calib = calibration(0.0);
    let mut s = Supervisor::new(SupervisorConfig::default(), &calib).unwrap();
    for k in 0..60 {
        let t = k as f64 * 0.1;
        let p = truth(t);
        s.imu(t, r_ig(&calib, &p));
        let c = p.camera_centre();
        let jump = if t >= 3.0 { 12.0 } else { 0.0 };
        if k % 10 == 0 {
            s.gps(GpsFix {
                t,
                xy: Vector2::new(c.x + jump, c.y),
                covariance: Some(Matrix2::identity()),
            });
        }
        let out = s.frame(
            t,
            Some(VisionResult {
                pose: Some(p),
                points: 40,
                reprojection_mse: 0.5,
            }),
        );
        assert_eq!(out.source, Source::Vision, "t {t}");
        assert_eq!(out.gps_outlier, t >= 3.0, "t {t}");
    }
    // A pose 20 m away from both the GPS and the last vision pose is rejected.
    let t = 6.0;
    let p = truth(t);
    let far = Pose::new(p.r_cw, p.t_cw - p.r_cw * Vector3::new(20.0, 0.0, 0.0));
    let out = s.frame(
        t,
        Some(VisionResult {
            pose: Some(far),
            points: 40,
            reprojection_mse: 0.5,
        }),
    );
    assert!(
        matches!(out.rejection, Some(Rejection::OutsideGpsEllipse { .. })),
        "{:?}",
        out.rejection
    );
    assert_eq!(out.state, State::AssistDominant);
}

#[test]
fn each_criterion_rejects_with_its_reason() {
    let calib = calibration(0.0);
    let p = truth(0.0);
    let reject = |v: VisionResult| {
        let mut s = Supervisor::new(SupervisorConfig::default(), &calib).unwrap();
        s.imu(0.0, r_ig(&calib, &p));
        s.gps(GpsFix {
            t: 0.0,
            xy: p.camera_centre().xy(),
            covariance: None,
        });
        s.frame(0.0, Some(v)).rejection
    };
    assert!(matches!(
        reject(VisionResult {
            pose: Some(p),
            points: 5,
            reprojection_mse: 0.5
        }),
        Some(Rejection::TooFewPoints { got: 5, min: 10 })
    ));
    assert!(matches!(
        reject(VisionResult {
            pose: Some(p),
            points: 50,
            reprojection_mse: 150.0
        }),
        Some(Rejection::Reprojection { .. })
    ));
    let turned = Pose::new(Rotation3::from_euler_angles(0.0, 0.4, 0.0) * p.r_cw, p.t_cw);
    let c = p.camera_centre();
    let turned = Pose::new(turned.r_cw, -(turned.r_cw * c));
    match reject(VisionResult {
        pose: Some(turned),
        points: 50,
        reprojection_mse: 0.5,
    }) {
        Some(Rejection::ImuDisagreement { angle_deg, .. }) => {
            assert!((angle_deg - 22.9).abs() < 0.1)
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        reject(VisionResult {
            pose: None,
            points: 0,
            reprojection_mse: 0.0
        }),
        Some(Rejection::NoPose)
    );
    // Each bad setting is named.
    type Bad = fn(&mut SupervisorConfig);
    let cases: [(Bad, &str); 5] = [
        (|c| c.reinit_delay_s = f64::NAN, "reinit_delay_s"),
        (|c| c.gps_max_age_s = 0.0, "gps_max_age_s"),
        (|c| c.eye_height_m = f64::INFINITY, "eye_height_m"),
        (|c| c.continuity_slack_m = -0.1, "continuity_slack_m"),
        (
            |c| c.validation.gps_k_sigma = -3.0,
            "validation.gps_k_sigma",
        ),
    ];
    for (spoil, field) in cases {
        let mut config = SupervisorConfig::default();
        spoil(&mut config);
        let err = Supervisor::new(config, &calib).unwrap_err();
        assert_eq!(err, FsmError::InvalidConfig { field });
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn the_motion_prediction_refuses_a_turned_or_jumped_pose() {
    let p = truth(3.0);
    let c = p.camera_centre();
    let cov = Matrix2::identity() * 0.01;
    let prediction = MotionPrediction {
        r_cw: Some((p.r_cw, 0.5)),
        centre: Some((c.xy(), cov, 6.0)),
    };
    let reference = Reference {
        gps: None,
        imu_r_cw: None,
        motion: Some(prediction),
    };
    let result = |pose: Pose| VisionResult {
        pose: Some(pose),
        points: 30,
        reprojection_mse: 0.2,
    };
    let config = ValidationConfig::default();
    assert_eq!(validate(&config, &result(p), &reference), Ok(p));
    // 0.8° about the vertical: a slide the gyro did not see.
    let r = p.r_cw * Rotation3::from_axis_angle(&Vector3::z_axis(), 0.8f64.to_radians());
    match validate(&config, &result(Pose::new(r, -(r * c))), &reference) {
        Err(Rejection::GyroDisagreement { angle_deg, max_deg }) => {
            assert!(
                (angle_deg - 0.8).abs() < 1e-6 && max_deg == 0.5,
                "{angle_deg}"
            );
        }
        other => panic!("{other:?}"),
    }
    // A neighbouring bay, 3.5 m aside: 35σ of a 10 cm prediction.
    let shifted = c + Vector3::new(3.5, 0.0, 0.0);
    match validate(
        &config,
        &result(Pose::new(p.r_cw, -(p.r_cw * shifted))),
        &reference,
    ) {
        Err(Rejection::InertialDisagreement { distance_sigma, .. }) => {
            assert!((distance_sigma - 35.0).abs() < 1e-6, "{distance_sigma}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        Rejection::GyroDisagreement {
            angle_deg: 1.0,
            max_deg: 0.5
        }
        .name(),
        "gyro_disagreement"
    );
}
