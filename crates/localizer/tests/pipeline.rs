//! The localizer's stages on frames of the simulated scenario, and its sensor alignment
//! and filter on constructed data.

use nalgebra::{Matrix2, Rotation3, UnitQuaternion, Vector2, Vector3};
use proptest::prelude::*;
use relais_features::surf::Descriptor;
use relais_localizer::{
    gps_fixes, Calibration, Ekf, EkfConfig, GridToLocal, ImuTrack, Localizer, LocalizerError,
    ModelPoint, ModelSupport, Settings, Vision,
};
use relais_mti::{CoordinateFrame, DataId, Message, MtData2Writer, Precision, Quantity};
use relais_pose_oi::Pose;
use relais_sim::{Scenario, World};
use relais_supply_fsm::{State, SupervisorConfig};

fn world() -> (World, Vec<ModelPoint>) {
    let mut w = World::new(Scenario::default_with(2010, 60.0).unwrap()).unwrap();
    let model = w.model(0);
    let points = model
        .points
        .iter()
        .map(|p| ModelPoint {
            p_w: Vector3::from(p.point.p_w),
            plane: p.point.facade,
            descriptor: <[f32; 64]>::try_from(p.descriptor.as_slice())
                .ok()
                .map(Descriptor),
        })
        .collect();
    (w, points)
}

/// A localizer without sensors, with an identity calibration.
fn localizer(
    w: &World,
    model: Vec<ModelPoint>,
    fsm: SupervisorConfig,
) -> Result<Localizer, LocalizerError> {
    let cal = Calibration::identity();
    Localizer::new(
        *w.camera(),
        cal,
        model,
        ImuTrack::default(),
        Vec::new(),
        Settings::default(),
        fsm,
    )
}

/// The default scenario's world, a vision subsystem with the default settings, and frame
/// `frame` rendered.
fn vision_on_frame(frame: usize) -> (World, Vision, Vec<u8>) {
    let (mut w, model) = world();
    let vision = Vision::new(*w.camera(), model, Settings::default());
    let mut img = vec![0u8; 768 * 576];
    w.render(frame, &mut img);
    (w, vision, img)
}

/// `pose` with its camera centre moved by `dx` metres along W's x (façade 0's axis).
fn moved_along(pose: &Pose, dx: f64) -> Pose {
    let c = pose.camera_centre() + Vector3::new(dx, 0.0, 0.0);
    Pose::new(pose.r_cw, -(pose.r_cw * c))
}

fn centre_error(a: &Pose, b: &Pose) -> f64 {
    (a.camera_centre() - b.camera_centre()).norm()
}

#[test]
fn init_then_tracking_then_reinit_on_rendered_frames() {
    let (mut w, mut vision, mut img) = vision_on_frame(0);
    let truth = w.pose(0);
    let predefined = w.scenario.init.apply(&truth);
    assert!(vision.begin_frame(&img));
    let r = vision.init(&predefined);
    let pose = r.pose.expect("init succeeds from the scripted alignment");
    assert!(r.points >= 15, "{} points", r.points);
    assert!(
        centre_error(&pose, &truth) < 0.1,
        "{}",
        centre_error(&pose, &truth)
    );
    vision.accept(&pose, true);
    vision.end_frame();
    // Tracking over 3 s.
    let mut last = pose;
    for k in 1..=30 {
        w.render(k, &mut img);
        vision.begin_frame(&img);
        let r = vision.track(Some(&last));
        let p = r.pose.expect("tracked");
        assert!(centre_error(&p, &w.pose(k)) < 0.1, "frame {k}");
        assert!(
            r.reprojection_mse < 1.0,
            "frame {k}: {}",
            r.reprojection_mse
        );
        vision.accept(&p, true);
        vision.end_frame();
        last = p;
    }
    // Re-initialisation 2 s later from an assistance pose 1 m and 1.5° off.
    w.render(50, &mut img);
    let t = w.pose(50);
    let off = Rotation3::from_euler_angles(0.0, 0.026, 0.0) * t.r_cw;
    let c = t.camera_centre() + Vector3::new(0.8, -0.6, 0.0);
    let al = Pose::new(off, -(off * c));
    vision.clear();
    vision.begin_frame(&img);
    let r = vision.reinit(&al);
    let p = r.pose.expect("re-initialised");
    assert!(centre_error(&p, &t) < 0.1, "{}", centre_error(&p, &t));
    assert!(r.points >= 10);
}

/// The pyramid built for a tracked frame becomes the next step's previous one at
/// `end_frame`: tracking with it is the same as with a rebuilt pyramid, and a frame begun
/// again with another image (its pyramid not built) is what the next step tracks from.
#[test]
fn the_previous_pyramid_is_kept_only_for_the_image_it_was_built_from() {
    let (mut w, model) = world();
    let camera = *w.camera();
    let mut img = vec![0u8; 768 * 576];
    w.render(0, &mut img);
    let predefined = w.scenario.init.apply(&w.pose(0));
    let (mut kept, mut rebuilt) = (
        Vision::new(camera, model.clone(), Settings::default()),
        Vision::new(camera, model, Settings::default()),
    );
    let blank = vec![128u8; 768 * 576];
    let mut last = [predefined; 2];
    for (k, v) in [&mut kept, &mut rebuilt].into_iter().enumerate() {
        v.begin_frame(&img);
        last[k] = v.init(&predefined).pose.expect("init");
        v.accept(&last[k], true);
        v.end_frame();
    }
    for frame in 1..=8 {
        w.render(frame, &mut img);
        let mut poses = Vec::new();
        for (k, v) in [&mut kept, &mut rebuilt].into_iter().enumerate() {
            v.begin_frame(&img);
            let r = v.track(Some(&last[k]));
            last[k] = r.pose.expect("tracked");
            poses.push((r, v.tracked().to_vec()));
            v.accept(&last[k], true);
            if k == 1 {
                // The same frame begun again: its pyramid is built anew next step.
                v.begin_frame(&img);
            }
            v.end_frame();
        }
        assert_eq!(poses[0], poses[1], "frame {frame}");
    }
    // The blank image begun after tracking frame 9: the next step tracks from it, not
    // from frame 9's pyramid.
    w.render(9, &mut img);
    kept.begin_frame(&img);
    let r = kept.track(Some(&last[0]));
    assert!(r.pose.is_some());
    kept.begin_frame(&blank);
    kept.end_frame();
    w.render(10, &mut img);
    kept.begin_frame(&img);
    let r = kept.track(Some(&last[0]));
    assert!(r.pose.is_none() || r.points < 4, "{r:?}");
    // A frame of the wrong size is refused, and finds no pose.
    assert!(!kept.begin_frame(&img[1..]));
    assert!(kept.track(Some(&last[0])).pose.is_none());
}

/// A pose one façade bay (2.9 m) along the street puts the model points beside the next
/// windows' crosses (the bays vary by ±0.35 m): few are borne out by a corner, and the
/// shift by the model's own spacing finds the true pose again.
#[test]
fn a_pose_one_bay_off_is_not_borne_out_and_its_lattice_shift_is_the_truth() {
    let (w, mut vision, img) = vision_on_frame(150);
    let truth = w.pose(150);
    let right = vision.model_support(&img, &truth);
    assert!(right.in_view >= 15 && right.share() >= 0.9, "{right:?}");
    for bay in [-2.9, 2.9] {
        let shifted = moved_along(&truth, bay);
        let wrong = vision.model_support(&img, &shifted);
        assert!(wrong.share() < 0.5, "{bay} m: {wrong:?}");
        let (found, support) = vision
            .best_lattice_shift(&img, &shifted)
            .expect("a shift is borne out by more points");
        assert!(centre_error(&found, &truth) < 0.05, "{bay} m: {found:?}");
        assert!(support.confirmed >= right.confirmed - 1, "{support:?}");
    }
    // Half a window (0.6 m) along: the crosses land on the frames' T-junctions, corners
    // too, but not looking like the crosses.
    let half = vision.model_support(&img, &moved_along(&truth, 0.6));
    assert!(half.share() < 0.5, "{half:?}");
    // The true pose has no better shift, and a wrong-sized image gives nothing.
    assert!(vision.best_lattice_shift(&img, &truth).is_none());
    assert_eq!(
        vision.model_support(&img[1..], &truth),
        ModelSupport::default()
    );
}

#[test]
fn the_localizer_refuses_a_model_without_descriptors() {
    let (w, mut model) = world();
    for m in &mut model {
        m.descriptor = None;
    }
    let err = localizer(&w, model, SupervisorConfig::default());
    assert_eq!(err.err(), Some(LocalizerError::EmptyModel));
    let mut bad = SupervisorConfig::default();
    bad.reinit_delay_s = -1.0;
    let (w, model) = world();
    let err = localizer(&w, model, bad);
    assert!(matches!(err.err(), Some(LocalizerError::Config(_))));
}

#[test]
fn without_sensors_or_alignment_there_is_no_pose_and_no_panic() {
    let (w, model) = world();
    let mut loc = localizer(&w, model, SupervisorConfig::default()).unwrap();
    let black = vec![0u8; 768 * 576];
    for k in 0..5 {
        let rec = loc.process(k as f64 * 0.1, &black, None);
        assert!(rec.output.pose.is_none());
        assert_eq!(loc.state(), State::Initialisation);
    }
    // A wrong-sized image is not an alignment success either.
    let rec = loc.process(0.6, &black[..100], Some(&w.pose(6)));
    assert!(rec.output.pose.is_none());
}

fn imu_bytes(samples: &[(u32, UnitQuaternion<f64>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for (tick, q) in samples {
        let mut payload = [0u8; 64];
        let mut wr = MtData2Writer::new(&mut payload);
        let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float64);
        wr.unsigned(id(Quantity::SampleTimeFine), u64::from(*tick))
            .unwrap();
        // The device sends q_GS = R_IGᵀ.
        let g = q.inverse();
        wr.reals(id(Quantity::Quaternion), &[g.w, g.i, g.j, g.k])
            .unwrap();
        let n = wr.len();
        let mut frame = [0u8; 80];
        let m = Message::MtData2(&payload[..n])
            .encode(0xFF, &mut frame)
            .unwrap();
        out.extend_from_slice(&frame[..m]);
    }
    out
}

proptest! {
    #[test]
    fn imu_interpolation_is_slerp_between_samples(a in -3.0f64..3.0, b in -0.5f64..0.5, s in 0.0f64..1.0) {
        let q0 = UnitQuaternion::from_euler_angles(0.1, -0.2, a);
        let q1 = UnitQuaternion::from_euler_angles(0.1, -0.2, a + b);
        let track = ImuTrack::from_bytes(&imu_bytes(&[(10_000, q0), (10_100, q1)]), 1.0);
        prop_assert_eq!(track.len(), 2);
        let r = track.at(s * 0.01, 0.05).unwrap();
        let expected = q0.slerp(&q1, s).to_rotation_matrix();
        prop_assert!((r.matrix() - expected.matrix()).norm() < 1e-9);
        prop_assert!(track.at(-0.001, 0.05).is_none());
        prop_assert!(track.at(0.0101, 0.05).is_none());
        prop_assert!(track.at(0.005, 0.001).is_none(), "a gap longer than allowed");
    }

    #[test]
    fn the_filter_never_diverges_and_converges_on_a_fixed_point(
        noise in proptest::collection::vec((-2.0f64..2.0, -2.0f64..2.0), 30..60),
        vision_every in 1usize..10,
    ) {
        let mut ekf = Ekf::new(EkfConfig::default());
        let p = Vector2::new(12.0, -25.0);
        for (k, (dx, dy)) in noise.iter().enumerate() {
            let t = k as f64 * 0.1;
            ekf.update_gps(t, p + Vector2::new(*dx, *dy), Some(Matrix2::identity() * 4.0));
            if k % vision_every == 0 {
                ekf.update_vision(t, p);
            }
            prop_assert!(ekf.position().iter().all(|v| v.is_finite()));
        }
        prop_assert!((ekf.position() - p).norm() < 0.5, "{}", ekf.position());
        // A far outlier is gated out.
        prop_assert!(!ekf.update_vision(10.0, p + Vector2::new(50.0, 0.0)));
        prop_assert!(!ekf.update_gps(10.0, Vector2::new(f64::NAN, 0.0), None));
    }
}

#[test]
fn gps_fixes_are_mapped_into_w_with_latency() {
    // One GGA + GST epoch; the registration puts its Lambert-93 point at (3, 4).
    let sentence = |body: &str| {
        let sum = body.bytes().fold(0u8, |a, b| a ^ b);
        format!("${body}*{sum:02X}\r\n")
    };
    let text =
        sentence("GPGGA,100005.00,4837.543684,N,00225.984492,E,2,09,1.0,32.172,M,45.000,M,,")
            + &sentence("GPGST,100005.00,1.8,1.3,1.3,0.0,1.5,1.0,2.0")
            + &sentence("GPGGA,100006.00,,,,,0,00,99.9,,M,,M,,");
    let proj = relais_geodesy::LambertProjection::lambert93();
    let g = relais_geodesy::Geodetic::from_degrees(
        48.0 + 37.543684 / 60.0,
        2.0 + 25.984492 / 60.0,
        0.0,
    )
    .unwrap();
    let (l, _) = proj.from_wgs84(&g).unwrap();
    let reg = GridToLocal {
        origin: [l.x - 3.0, l.y - 4.0],
        angle_deg: 90.0,
        t: [0.0, 0.0],
    };
    let fixes = gps_fixes(text.as_bytes(), &reg, 36_000.0, 0.2);
    assert_eq!(fixes.len(), 1, "the no-fix epoch is skipped");
    let f = fixes[0];
    assert!((f.t - 5.0).abs() < 1e-9 && (f.available - 5.2).abs() < 1e-9);
    // Rotated by 90°: (3, 4) → (−4, 3).
    assert!((f.xy - Vector2::new(-4.0, 3.0)).norm() < 1e-6, "{}", f.xy);
    // σ north 1.5, east 1.0 → W: x ← −north, y ← east.
    let c = f.covariance.unwrap();
    assert!(
        (c[(0, 0)] - 2.25).abs() < 1e-6 && (c[(1, 1)] - 1.0).abs() < 1e-6,
        "{c}"
    );
}
