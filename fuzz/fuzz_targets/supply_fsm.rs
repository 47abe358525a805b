//! Arbitrary event sequences (IMU rotations, GPS fixes, vision results with any floats,
//! user requests) into the supervisor: no panic, never a non-finite pose, only the
//! diagram's transitions, a pose at every frame after the first.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use relais_handeye::ImuCamera;
use relais_pose_oi::Pose;
use relais_supply_fsm::{GpsFix, Supervisor, SupervisorConfig, VisionResult};

#[path = "floats.rs"]
mod floats;
use floats::{all_finite, floats};

fuzz_target!(|data: &[u8]| {
    let calib = ImuCamera::identity();
    let Ok(mut s) = Supervisor::new(SupervisorConfig::default(), &calib) else {
        return;
    };
    let mut seen = false;
    for chunk in data.chunks(57) {
        let Some((&op, rest)) = chunk.split_first() else {
            continue;
        };
        let v: [f64; 7] = floats(rest);
        match op % 4 {
            0 => s.imu(
                v[0],
                Rotation3::from_scaled_axis(Vector3::new(v[1], v[2], v[3])),
            ),
            1 => s.gps(GpsFix {
                t: v[0],
                xy: Vector2::new(v[1], v[2]),
                covariance: (op & 4 != 0).then(|| Matrix2::new(v[3], v[4], v[4], v[5])),
            }),
            2 => {
                let _ = s.user_reinit(v[0]);
            }
            _ => {
                let r = Rotation3::from_scaled_axis(Vector3::new(v[1], v[2], v[3]));
                let vision = (op & 4 != 0).then(|| VisionResult {
                    pose: Some(Pose::new(r, Vector3::new(v[4], v[5], v[6]))),
                    points: usize::from(op >> 3),
                    reprojection_mse: v[6].abs(),
                });
                let before = s.state();
                let out = s.frame(v[0], vision);
                if let Some(t) = out.transition {
                    assert!(t.transition.allowed(before, t.to));
                }
                match out.pose {
                    Some(p) => {
                        assert!(
                            all_finite(p.r_cw.matrix().as_slice()) && all_finite(p.t_cw.as_slice())
                        );
                        seen = true;
                    }
                    None => assert!(!seen),
                }
            }
        }
    }
});
