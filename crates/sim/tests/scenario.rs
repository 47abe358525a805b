//! The quality bars of the scenario: determinism, sensor bytes that decode back to the
//! simulated values, and model points that land on the rendered corners.

use nalgebra::Vector3;
use relais_features::{
    corners_in_zone, refine_corner, HarrisConfig, ImageView, RefineConfig, Zone,
};
use relais_mti::{Decoder, ImuSample, Message};
use relais_nmea::{decode, FixAssembler, Framed, Framer};
use relais_sim::{generate, Scenario, World};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("relais-sim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_same_seed_gives_byte_identical_files_and_another_seed_does_not() {
    let s = Scenario::default_with(11, 4.0).unwrap();
    let (a, b) = (tmp("a"), tmp("b"));
    generate(&s, &a).unwrap();
    generate(&s, &b).unwrap();
    let files = [
        "scenario.json",
        "truth.csv",
        "imu.mtb",
        "gps.nmea",
        "gps_truth.csv",
        "model.json",
        "frames/0000.png",
    ];
    for f in files {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(!x.is_empty(), "{f}");
        assert!(x == y, "{f} differs between two runs");
    }
    let c = tmp("c");
    generate(&Scenario::default_with(12, 4.0).unwrap(), &c).unwrap();
    for f in ["imu.mtb", "gps.nmea", "frames/0000.png"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() != std::fs::read(c.join(f)).unwrap(),
            "{f}"
        );
    }
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_committed_default_scenario_is_what_the_generator_writes() {
    let dir = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/scenario/default"
    ));
    let files = relais_sim::ScenarioFiles::load(&dir).unwrap();
    let fresh = tmp("default");
    generate(&files.scenario, &fresh).unwrap();
    for f in [
        "scenario.json",
        "truth.csv",
        "imu.mtb",
        "gps.nmea",
        "gps_truth.csv",
        "model.json",
    ] {
        assert!(
            std::fs::read(dir.join(f)).unwrap() == std::fs::read(fresh.join(f)).unwrap(),
            "fixtures/scenario/default/{f} is stale: regenerate it (docs/scenario.md)"
        );
    }
    // The stored reference frames render again within one grey level (the PNG is exact;
    // the tolerance covers floating-point differences between builds).
    let mut world = World::new(files.scenario.clone()).unwrap();
    let mut img = vec![0u8; 768 * 576];
    for k in &files.scenario.reference_frames {
        let stored =
            relais_features::io::read_image(&dir.join(format!("frames/{k:04}.png"))).unwrap();
        world.render(*k, &mut img);
        let off = stored
            .pixels
            .iter()
            .zip(&img)
            .filter(|(a, b)| a.abs_diff(**b) > 1)
            .count();
        assert!(off * 1000 < img.len(), "frame {k}: {off} pixels differ");
    }
    let _ = std::fs::remove_dir_all(fresh);
}

#[test]
fn imu_bytes_decode_back_to_the_simulated_values() {
    let world = World::new(Scenario::default_with(5, 6.0).unwrap()).unwrap();
    let (bytes, values) = world.imu_stream();
    let mut samples = Vec::new();
    let mut d = Decoder::new();
    d.feed(&bytes, |f| {
        if let Ok(Message::MtData2(p)) = Message::decode(&f) {
            samples.push(ImuSample::from_mtdata2(p).unwrap());
        }
    });
    assert_eq!(d.stats().bytes_skipped, 0);
    assert_eq!(samples.len(), values.len());
    assert_eq!(samples.len(), 601);
    for (k, (got, want)) in samples.iter().zip(&values).enumerate() {
        assert_eq!(got.packet_counter, Some(k as u16));
        assert_eq!(got.sample_time_fine, Some(want.tick));
        let q = got.orientation.unwrap().r_ig.inverse();
        let w = relais_sim::quat(want.q_gs);
        assert!(q.angle_to(&w) < 1e-6, "sample {k}: quaternion");
        for (a, b) in [
            (got.acceleration, want.acc),
            (got.rate_of_turn, want.gyr),
            (got.magnetic_field, want.mag),
        ] {
            let a = a.unwrap();
            assert!(
                (a - b).norm() <= 1e-6 * b.norm().max(1e-3),
                "sample {k}: {a} vs {b}"
            );
        }
        // The simulated errors stay within the model: heading ≤ 10°, tilt ≤ 1°.
        let err = got.orientation.unwrap().r_ig.to_rotation_matrix().inverse() * want.r_ig_true;
        assert!(err.angle().to_degrees() < 10.0);
        // Gravity dominates the accelerometer (the walking bob adds up to 1.9 m/s²;
        // pauses start and end smoothly, so there is no spike).
        let g = want.r_ig_true * Vector3::new(0.0, 0.0, 9.81);
        assert!((got.acceleration.unwrap() - g).norm() < 2.5, "sample {k}");
    }
}

#[test]
fn gps_text_decodes_back_to_the_simulated_fixes() {
    let world = World::new(Scenario::default_with(5, 50.0).unwrap()).unwrap();
    let s = &world.scenario;
    let (text, fixes) = world.gps_stream().unwrap();
    let mut framer = Framer::<160>::new();
    let mut asm = FixAssembler::new();
    let mut decoded = Vec::new();
    for b in text.bytes() {
        if let Some(Framed::Sentence(line)) = framer.push(b) {
            if let Some(f) = asm.push(&decode(line).unwrap()) {
                decoded.push(f);
            }
        }
    }
    decoded.extend(asm.finish());
    assert_eq!(framer.stats().rejected(), 0);
    // Outage epochs (GGA quality 0, no position) assemble into no fix.
    let valid: Vec<_> = fixes
        .iter()
        .filter(|f| f.reported_w[0].is_finite())
        .collect();
    assert_eq!(
        fixes.len() - valid.len(),
        3,
        "the default script has a 3 s outage"
    );
    assert_eq!(decoded.len(), valid.len());
    let frame = s.extrinsics.local_frame().unwrap();
    let r_we = s.extrinsics.r_ew().inverse();
    for (got, want) in decoded.iter().zip(valid) {
        assert_eq!(got.time_s, Some(36000.0 + want.t));
        match (got.lat, got.lon) {
            (Some(lat), Some(lon)) => {
                let h = got.alt_ellipsoid.unwrap();
                let g = relais_geodesy::Geodetic::from_degrees(lat, lon, h).unwrap();
                let e = frame.to_enu(&g).unwrap();
                let w = r_we * Vector3::new(e.east, e.north, e.up);
                let r = Vector3::from(want.reported_w);
                // 1e-6 arc-minute is 1.9 mm; heights have 1 mm.
                assert!((w.xy() - r.xy()).norm() < 0.005, "t {}: {w} vs {r}", want.t);
                assert!((w.z - r.z).abs() < 0.005);
                let cov = got.covariance_ne.unwrap();
                assert!((cov[0][0].sqrt() - want.sigma_m).abs() < 1e-3);
            }
            _ => panic!("t {}: no position", want.t),
        }
    }
}

#[test]
fn model_points_land_on_the_rendered_corners() {
    let mut world = World::new(Scenario::default_with(2010, 60.0).unwrap()).unwrap();
    let camera = *world.camera();
    let points: Vec<_> = world
        .scene
        .points
        .iter()
        .map(|p| Vector3::from(p.p_w))
        .collect();
    let mut img = vec![0u8; 768 * 576];
    let mut scratch = vec![0f32; 4096];
    let (mut errors, mut frames) = (Vec::new(), 0);
    // Frames without events, spread over the walk.
    for k in [0, 37, 74, 150, 260, 350, 420, 560] {
        world.render(k, &mut img);
        frames += 1;
        let view = ImageView::new(&img, 768, 576, 768).unwrap();
        let pose = world.pose(k);
        for p in &points {
            let Ok(px) = camera.project(&pose.transform(p)) else {
                continue;
            };
            if px.x < 20.0 || px.y < 20.0 || px.x > 748.0 || px.y > 556.0 {
                continue;
            }
            let zone = Zone::new(px.x as f32, px.y as f32, 4.0).unwrap();
            let c = corners_in_zone::<1>(&view, &zone, &HarrisConfig::default(), 1.0, &mut scratch)
                .unwrap();
            let c = c.first().expect("a corner at every visible model point");
            // Harris finds the corner; gradient orthogonality places it (cornerSubPix).
            let (x, y) = refine_corner(&view, c.x, c.y, &RefineConfig::default())
                .unwrap()
                .unwrap();
            let c = relais_features::Corner {
                x,
                y,
                response: c.response,
            };
            errors.push(((f64::from(c.x) - px.x).powi(2) + (f64::from(c.y) - px.y).powi(2)).sqrt());
        }
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let (median, p95, max) = (errors[n / 2], errors[n * 95 / 100], errors[n - 1]);
    eprintln!(
        "{n} projections in {frames} frames: median {median:.3} px, 95% {p95:.3}, max {max:.3}"
    );
    assert!(n > 100);
    assert!(max < 0.5, "max {max}");
}
