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

/// A walk on a circle of 5 m at 1 m/s (0.2 m/s² towards the centre) whose camera turns
/// with the walk, seen by vision at 10 Hz until `seen` (positions ±3.5 cm uniform),
/// with 100 Hz IMU samples (specific force ±0.05 m/s² uniform per axis, R_CI the
/// identity; the coast is told `r_ci_used`) and no GPS; the coast's position errors
/// after `seen`.
fn circle(
    coast: &mut Coast,
    seen: f64,
    until: f64,
    imu: bool,
    r_ci_used: Rotation3<f64>,
) -> Vec<f64> {
    let (r, w) = (5.0, 0.2);
    let truth = |t: f64| Vector3::new(r * (w * t).cos(), r * (w * t).sin(), 1.6);
    let accel = |t: f64| -w * w * Vector3::new(r * (w * t).cos(), r * (w * t).sin(), 0.0);
    let base = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0,
    ));
    // R_CW(t) = R_CW0 Rz(−ψ): the camera's heading turns with the walk. R_WI = R_WC.
    let r_cw = |t: f64| base * Rotation3::from_axis_angle(&Vector3::z_axis(), -w * t);
    let r_wi = |t: f64| r_cw(t).inverse();
    coast.set_imu_camera(Some(r_ci_used));
    let mut errors = Vec::new();
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut noise = move |amplitude: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        amplitude * (2.0 * (state >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
    };
    let dt = 0.01;
    for k in 0..=((until / dt).round() as u32) {
        let t = f64::from(k) * dt;
        if imu && k > 0 {
            let omega = (r_wi(t - dt).inverse() * r_wi(t)).scaled_axis() / dt;
            let g = Vector3::new(0.0, 0.0, 9.81);
            let force = r_wi(t).inverse() * (accel(t - dt / 2.0) + g)
                + Vector3::new(noise(0.05), noise(0.05), noise(0.05));
            coast.imu(t, &omega, &force);
        }
        if k % 10 != 0 {
            continue;
        }
        let c = truth(t);
        if t < seen {
            let seen_at = c + Vector3::new(noise(0.035), noise(0.035), 0.0);
            coast.vision(t, &Pose::new(r_cw(t), -(r_cw(t) * seen_at)), None);
        } else if let Some((p, _)) = coast.pose(t, None) {
            errors.push((p.camera_centre() - c).norm());
        }
    }
    errors
}

#[test]
fn the_accelerometer_carries_a_curving_walk_through_a_gap() {
    let worst = |e: Vec<f64>| e.into_iter().fold(0.0, f64::max);
    let inertial = worst(circle(
        &mut Coast::new(CoastConfig::default()),
        20.0,
        26.0,
        true,
        Rotation3::identity(),
    ));
    let blind = worst(circle(
        &mut Coast::new(CoastConfig::default()),
        20.0,
        26.0,
        false,
        Rotation3::identity(),
    ));
    // Constant velocity through 6 s of a 0.2 m/s² turn is 3.6 m off by the end.
    assert!(blind > 2.0, "without the IMU: {blind} m");
    assert!(inertial < 0.3, "with the accelerometer: {inertial} m");
    // R_CI 1° off leaks 0.17 m/s² of gravity; the bias learned against vision takes it.
    let tilted = Rotation3::from_axis_angle(&Vector3::x_axis(), 1f64.to_radians());
    let leak = worst(circle(
        &mut Coast::new(CoastConfig::default()),
        20.0,
        26.0,
        true,
        tilted,
    ));
    assert!(leak < 0.4, "with R_CI 1° off: {leak} m");
    eprintln!("coast worst over 6 s: blind {blind:.2} m, accelerometer {inertial:.3} m, R_CI 1° off {leak:.3} m");
}

/// A 10 s gap without IMU in a 0.2 m/s² turn, the GPS error drifting: the receiver's
/// ground velocity tells the turn from the drift, the fixes alone cannot.
#[test]
fn the_receivers_ground_velocity_tells_a_turn_from_a_gps_drift() {
    let (r, w) = (5.0, 0.2);
    let truth = |t: f64| Vector3::new(r * (w * t).cos(), r * (w * t).sin(), 1.6);
    let velocity = |t: f64| Vector2::new(-r * w * (w * t).sin(), r * w * (w * t).cos());
    let run = |with_velocity: bool| {
        let mut coast = Coast::new(CoastConfig::default());
        let mut worst: f64 = 0.0;
        for k in 0..=300 {
            let t = f64::from(k) * 0.1;
            if k % 10 == 0 {
                // 2 m of bias drifting along x at 0.1 m/s all along, as a GPS error does
                // over some seconds (a Gauss–Markov error of σ 1 m, τ 25 s).
                let fix = truth(t).xy() + Vector2::new(2.0 + 0.1 * t, -1.0);
                coast.gps(t, t, fix, Some(Matrix2::identity() * 4.0), t < 20.0);
                if with_velocity {
                    // A 0.05 m/s error of one sign all along (the worst case); none is
                    // used before the filter starts (the first vision pose).
                    let used = coast.gps_velocity(t, velocity(t) + Vector2::new(0.05, -0.05));
                    assert_eq!(used, k > 0, "t = {t}");
                }
            }
            if t < 20.0 {
                coast.vision(t, &pose_at(truth(t)), None);
            } else if let Some((p, _)) = coast.pose(t, None) {
                worst = worst.max((p.camera_centre() - truth(t)).norm());
            }
        }
        worst
    };
    let (without, with) = (run(false), run(true));
    // What is left is the drift, which the filter takes as a random walk (learned while
    // vision was valid) and is linear here.
    assert!(
        with < 1.1,
        "with the ground velocity: {with} m off at worst"
    );
    assert!(
        with < 0.7 * without,
        "{with} m with it against {without} m without"
    );
}

/// Standard normal draws from a fixed seed (xorshift64*, Box–Muller).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn draw(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
    }
}

/// Mean NEES / 2 of the coast's x, y at the end of `gap`-second gaps, each after 15 s of
/// vision (5 mm), on a circular walk (radius 5 m, 0.2 rad/s) with 100 Hz IMU samples
/// whose specific force has white noise of density `accel_density` (m/s^(3/2)) and 1 Hz
/// GPS fixes (0.15 m of new noise each): with the reported covariance and with the
/// filter's own.
fn gap_ratios(gap: f64, accel_density: f64, seed: u64) -> (f64, f64) {
    let mut n = Normal(seed);
    let mut coast = Coast::new(CoastConfig::default());
    let (r, w) = (5.0, 0.2);
    let truth = |t: f64| {
        Vector3::new(
            r * (w * t).cos(),
            r * (w * t).sin(),
            1.6 + 0.03 * (1.9 * t).sin(),
        )
    };
    let accel = |t: f64| -w * w * Vector3::new(r * (w * t).cos(), r * (w * t).sin(), 0.0);
    let base = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0,
    ));
    let r_cw = |t: f64| base * Rotation3::from_axis_angle(&Vector3::z_axis(), -w * t);
    let r_wi = |t: f64| r_cw(t).inverse();
    coast.set_imu_camera(Some(Rotation3::identity()));
    let bias = Vector2::new(2.0, -1.0);
    let (mut reported, mut own, mut gaps) = (0.0, 0.0, 0);
    let cycle = 15.0 + gap;
    let dt: f64 = 0.01;
    let sample_sigma = accel_density / dt.sqrt();
    for k in 1..=((12.0 * cycle / dt).round() as u32) {
        let t = f64::from(k) * dt;
        let omega = (r_wi(t - dt).inverse() * r_wi(t)).scaled_axis() / dt;
        let g = Vector3::new(0.0, 0.0, 9.81);
        let noise = Vector3::new(n.draw(), n.draw(), n.draw()) * sample_sigma;
        coast.imu(
            t,
            &omega,
            &(r_wi(t).inverse() * (accel(t - dt / 2.0) + g) + noise),
        );
        if k % 10 != 0 {
            continue;
        }
        let in_cycle = t % cycle;
        let seen = in_cycle < 15.0 - 1e-9;
        let c = truth(t);
        if k % 100 == 0 {
            let noise = Vector2::new(n.draw(), n.draw()) * 0.15;
            coast.gps(t, t, c.xy() + bias + noise, None, seen);
        }
        if seen {
            let at = c + Vector3::new(n.draw(), n.draw(), 0.0) * 0.005;
            let pose = Pose::new(r_cw(t), -(r_cw(t) * at));
            coast.vision_measured(t, &pose, None, Some(Matrix2::identity() * 2.5e-5));
        } else if let Some((p, cov)) = coast.pose(t, None) {
            // The gap's last frame, from the second cycle on.
            if in_cycle + 0.1 >= cycle - 1e-6 && t > cycle {
                let e = (p.camera_centre() - c).xy();
                let full = coast.reported_covariance(t, &cov, 2.5e-5);
                let xy = full.fixed_view::<2, 2>(0, 0).into_owned();
                reported += (e.transpose() * xy.try_inverse().unwrap() * e)[(0, 0)] / 2.0;
                own += (e.transpose() * cov.try_inverse().unwrap() * e)[(0, 0)] / 2.0;
                gaps += 1;
            }
        }
    }
    (reported / f64::from(gaps), own / f64::from(gaps))
}

#[test]
fn the_shadows_calibrate_the_reported_covariance() {
    // An accelerometer ten times better than the filter assumes (0.05), and three times
    // worse.
    for density in [0.005, 0.15] {
        for gap in [1.0, 3.0, 6.0] {
            let (mut reported, mut own) = (0.0, 0.0);
            let seeds = 8;
            for seed in 1..=seeds {
                let (r, o) = gap_ratios(gap, density, 0x9e37_79b9 * seed);
                reported += r / seeds as f64;
                own += o / seeds as f64;
            }
            eprintln!(
                "accelerometer {density} m/s^1.5, {gap} s gaps: mean NEES / 2 reported {reported:.2}, the filter's own {own:.2}"
            );
            assert!(
                (0.6..1.6).contains(&reported),
                "{gap} s gaps: mean NEES / 2 of the reported covariance {reported} (1 when honest)"
            );
            assert!(
                reported.ln().abs() < own.ln().abs(),
                "{gap} s gaps: the reported covariance ({reported}) is no closer to honest than the filter's ({own})"
            );
        }
    }
}
