//! The scenario file's world beyond the default: a building of its own (materials and a
//! photograph, with model points found on the reference frame), harsher sensors, a GPS
//! error trace, outages and calibration values left to estimate.

use nalgebra::Vector3;
use relais_features::{refine_corner, ImageView, RefineConfig};
use relais_sim::{scenario_from_config, Estimable, Scenario, World};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relais-worlds-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn base(seconds: f64) -> Scenario {
    Scenario::default_with(77, seconds).unwrap()
}

/// A Strecha view from ../shared/real, when it is there.
fn photo() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/real/strecha/Herz-Jesus-P8/0003.png");
    p.exists().then_some(p)
}

#[test]
fn a_photographed_facade_gets_model_points_that_other_views_confirm() {
    let Some(photo) = photo() else {
        eprintln!("skipped: ../shared/real/strecha is not there");
        return;
    };
    let config = format!(
        r#"{{"building": {{"facades": [
            {{"from": [0, 0], "to": [20, 0], "height": 13.33, "texture": {{"photo": "{}"}}}},
            {{"from": [20, 0], "to": [26, -5], "height": 11, "windows": [2, 3], "texture": "plaster"}},
            {{"from": [-6, -6], "to": [0, 0], "height": 10, "windows": [0, 0], "texture": "stone"}}]}},
            "trajectory": {{"centre": [10, -24], "target": [10, 0, 5]}}}}"#,
        photo.display()
    );
    let s = scenario_from_config(&base(6.0), &config).unwrap();
    let mut world = World::new(s).unwrap();
    let model = world.model(0);
    let detected: Vec<_> = model
        .points
        .iter()
        .filter(|p| p.point.facade == 0)
        .collect();
    assert!(
        detected.len() >= 20,
        "{} points on the photograph",
        detected.len()
    );
    assert_eq!(
        model.points.iter().filter(|p| p.point.facade == 1).count(),
        6,
        "the plaster wall's 2 x 3 window crosses"
    );
    // Another view, 4 s later: the points' projections land on the corners they came from.
    let k = 40;
    let pose = world.pose(k);
    let camera = *world.camera();
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut img = vec![0u8; w * h];
    world.render(k, &mut img);
    let view = ImageView::new(&img, w, h, w).unwrap();
    let (mut seen, mut close) = (0, 0);
    for p in &detected {
        let Ok(px) = camera.project(&pose.transform(&Vector3::from(p.point.p_w))) else {
            continue;
        };
        if px.x < 20.0 || px.y < 20.0 || px.x > w as f64 - 20.0 || px.y > h as f64 - 20.0 {
            continue;
        }
        seen += 1;
        if let Ok(Some((x, y))) =
            refine_corner(&view, px.x as f32, px.y as f32, &RefineConfig::default())
        {
            if (f64::from(x) - px.x).hypot(f64::from(y) - px.y) < 1.5 {
                close += 1;
            }
        }
    }
    assert!(seen >= 15, "{seen} points in view");
    assert!(
        close * 10 >= seen * 7,
        "{close} of {seen} detected points confirmed within 1.5 px in another view"
    );
}

#[test]
fn materials_render_textured_and_a_bad_facade_is_named() {
    let config = r#"{"building": {"facades": [
        {"from": [0, 0], "to": [24, 0], "height": 12, "texture": "stone"},
        {"from": [24, 0], "to": [31, -6], "height": 12, "texture": "plaster"}]}}"#;
    let s = scenario_from_config(&base(1.0), config).unwrap();
    let mut world = World::new(s).unwrap();
    let (w, h) = (768, 576);
    let mut img = vec![0u8; w * h];
    world.render(0, &mut img);
    let row = &img[200 * w..201 * w];
    let (lo, hi) = row
        .iter()
        .fold((255u8, 0u8), |(a, b), v| (a.min(*v), b.max(*v)));
    assert!(
        hi - lo > 40,
        "a textured façade, not a flat one ({lo}..{hi})"
    );
    let bad = r#"{"building": {"facades": [{"from": [0, 0], "to": [0, 0], "height": 12}]}}"#;
    let e = World::new(scenario_from_config(&base(1.0), bad).unwrap()).unwrap_err();
    assert!(e.to_string().contains("building.facades[0]"), "{e}");
    let unknown =
        r#"{"building": {"facades": [{"from": [0, 0], "to": [9, 0], "height": 1, "colour": 3}]}}"#;
    assert!(scenario_from_config(&base(1.0), unknown).is_err());
}

#[test]
fn calibration_values_may_be_left_to_estimate_and_round_trip() {
    let config = r#"{"calibration": {"r_ci": "estimate", "r_gw_deg": null,
        "lambert_to_w": "estimate", "imu_clock_offset_s": null, "gps_latency_s": "estimate"}}"#;
    let s = scenario_from_config(&base(1.0), config).unwrap();
    let c = &s.calibration;
    assert_eq!(c.r_ci, Estimable::Estimate);
    assert_eq!(c.r_gw_deg, Estimable::Estimate);
    assert_eq!(c.lambert_to_w, Estimable::Estimate);
    assert_eq!(c.gps_latency_s, Estimable::Estimate);
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains(r#""r_ci":"estimate""#), "{text}");
    let back: Scenario = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s);
    let wrong = r#"{"calibration": {"r_gw_deg": "guess"}}"#;
    let e = scenario_from_config(&base(1.0), wrong).unwrap_err();
    assert!(e.to_string().contains("estimate"), "{e}");
}

#[test]
fn an_imu_outage_leaves_a_gap_and_harsher_errors_reach_the_orientation() {
    let config = r#"{"events": [{"start": 1.0, "end": 2.0, "kind": {"type": "imu_outage"}}],
        "imu": {"tilt_bias_deg": [2.0, 0.0], "magnetic_patches": [{"centre": [13, -27], "radius_m": 50, "heading_deg": 10}]}}"#;
    let s = scenario_from_config(&base(3.0), config).unwrap();
    let world = World::new(s).unwrap();
    let (_, values) = world.imu_stream();
    let (bytes, _) = world.imu_stream();
    let mut times = Vec::new();
    let mut d = relais_mti::Decoder::new();
    let mut push = |f: relais_mti::Frame<'_>| {
        if let Ok(relais_mti::Message::MtData2(p)) = relais_mti::Message::decode(&f) {
            if let Ok(s) = relais_mti::ImuSample::from_mtdata2(p) {
                times.push(f64::from(s.sample_time_fine.unwrap()) / 1e4);
            }
        }
    };
    d.feed(&bytes, &mut push);
    let t0 = times[0];
    let gap = times.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!((gap - 1.0).abs() < 0.02, "the longest gap is {gap} s");
    assert!(times
        .iter()
        .all(|t| !(t - t0 > 1.0 + 1e-6 && t - t0 < 2.0 - 1e-6)));
    // The orientation written differs from the truth by the tilt bias and the patch.
    let v = &values[50];
    let q = relais_sim::quat(v.q_gs).to_rotation_matrix();
    let err = (q.inverse() * v.r_ig_true.inverse()).angle().to_degrees();
    assert!(err > 8.0, "orientation error {err}°");
}

#[test]
fn a_gps_trace_replaces_the_error_model_and_gst_reports_its_factor() {
    let dir = tmp("trace");
    let trace = dir.join("trace.csv");
    std::fs::write(&trace, "t,dE,dN,dU\n0,3.0,-2.0,0.5\n10,3.0,-2.0,0.5\n").unwrap();
    let config = format!(
        r#"{{"gps": {{"trace": "{}", "gst_factor": 0.5, "horizontal": [2.0, 25.0], "multipath_gain": 0.0}}}}"#,
        trace.display()
    );
    let s = scenario_from_config(&base(3.0), &config).unwrap();
    let world = World::new(s.clone()).unwrap();
    let (_, fixes) = world.gps_stream().unwrap();
    let r_ew = s.extrinsics.r_ew();
    for f in &fixes {
        let e = r_ew * (Vector3::from(f.reported_w) - Vector3::from(f.truth_w));
        assert!((e.x - 3.0).abs() < 1e-6 && (e.y + 2.0).abs() < 1e-6, "{e}");
        assert!((f.sigma_m - 1.0).abs() < 1e-9, "GST σ {}", f.sigma_m);
    }
    std::fs::write(&trace, "0,1,2\n").unwrap();
    let e = world.gps_stream().unwrap_err();
    assert!(e.to_string().contains("line 1"), "{e}");
}
