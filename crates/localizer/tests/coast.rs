//! The output through gaps (the coast filter), the gyro's integration and the IMU clock
//! offset from UtcTime, on constructed data and the simulator's streams.

use nalgebra::{Matrix2, Rotation3, Vector2, Vector3};
use relais_localizer::coast::{Coast, CoastConfig};
use relais_localizer::ImuTrack;
use relais_pose_oi::Pose;
use relais_sim::{Scenario, World};

/// A camera at `c` looking along +y (R_CW fixed).
fn pose_at(c: Vector3<f64>) -> Pose {
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0,
    ));
    Pose::new(r, -(r * c))
}

/// A walk at 0.5 m/s along x seen by vision for `seen` seconds at 10 Hz, with GPS fixes
/// at 1 Hz biased by (2, −1) m plus `jump` from `jump_at` on.
fn walk(
    coast: &mut Coast,
    seen: f64,
    until: f64,
    jump_at: f64,
    jump: Vector2<f64>,
) -> Vec<(f64, f64)> {
    let truth = |t: f64| Vector3::new(0.5 * t, -25.0, 1.6);
    let bias = Vector2::new(2.0, -1.0);
    let mut errors = Vec::new();
    let mut k = 0;
    while f64::from(k) * 0.1 <= until + 1e-9 {
        let t = f64::from(k) * 0.1;
        if k % 10 == 0 {
            let extra = if t >= jump_at { jump } else { Vector2::zeros() };
            let fix = truth(t).xy() + bias + extra;
            coast.gps(t, t, fix, Some(Matrix2::identity() * 4.0), t < seen);
        }
        if t < seen {
            coast.vision(t, &pose_at(truth(t)), None);
        } else if let Some((p, _)) = coast.pose(t, None) {
            errors.push((t, (p.camera_centre() - truth(t)).norm()));
        }
        k += 1;
    }
    errors
}

#[test]
fn a_gap_is_bridged_by_the_velocity_and_the_corrected_gps() {
    let mut coast = Coast::new(CoastConfig::default());
    assert!(coast.pose(0.0, None).is_none(), "no pose before vision");
    let errors = walk(&mut coast, 20.0, 40.0, f64::INFINITY, Vector2::zeros());
    let worst = errors.iter().map(|e| e.1).fold(0.0, f64::max);
    // The GPS is 2.2 m off; the learned error takes it out, the velocity carries on.
    assert!(worst < 0.3, "worst coast error over a 20 s gap: {worst} m");
}

#[test]
fn a_gps_jump_in_a_gap_is_refused() {
    let mut coast = Coast::new(CoastConfig::default());
    let errors = walk(&mut coast, 20.0, 26.0, 21.0, Vector2::new(9.0, 6.0));
    let worst = errors.iter().map(|e| e.1).fold(0.0, f64::max);
    assert!(worst < 1.0, "worst error through a 10.8 m jump: {worst} m");
}

#[test]
fn the_gyro_integrates_to_the_simulated_rotation() {
    let world = World::new(Scenario::default_with(2010, 6.0).unwrap()).unwrap();
    let (bytes, values) = world.imu_stream();
    let offset = ImuTrack::clock_offset_from_utc(&bytes, 36_000.0).unwrap();
    assert!(
        (offset - 123.45).abs() < 1e-3,
        "clock offset from UtcTime: {offset} s"
    );
    let track = ImuTrack::from_bytes(&bytes, offset);
    let imu = &world.scenario.imu;
    let bias = Vector3::new(imu.gyro[1], -0.6 * imu.gyro[1], 0.4 * imu.gyro[1]);
    let (a, b) = (&values[100], &values[400]);
    let truth = b.r_ig_true * a.r_ig_true.inverse();
    let gyro = track.gyro_rotation(a.t, b.t, &bias, 0.05).unwrap();
    let err = (gyro * truth.inverse()).angle().to_degrees();
    assert!(err < 0.2, "3 s of gyro against the truth: {err}°");
    let biased = track
        .gyro_rotation(a.t, b.t, &Vector3::zeros(), 0.05)
        .unwrap();
    let drift = (biased * truth.inverse()).angle().to_degrees();
    assert!(drift > 0.5, "without the bias the gyro drifts ({drift}°)");
    assert!(
        track.gyro_rotation(a.t, 1e3, &bias, 0.05).is_none(),
        "past the stream"
    );
}
