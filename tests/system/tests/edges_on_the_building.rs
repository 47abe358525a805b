//! The simulator's building tracked by its edges alone (relais-edges) from the default
//! scenario's `model.json` wireframe: the first 4 s of the walk, from the first frame's
//! true pose, every frame against the truth.

use relais_edges::{EdgeTracker, ImageView, TrackerConfig, Wireframe};
use relais_pose_oi::rotation_angle;
use relais_sim::{Scenario, World};

#[test]
fn the_building_is_followed_by_its_wireframe() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/scenario/default"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}/model.json")).unwrap())
            .unwrap();
    let segments: Vec<[[f64; 3]; 2]> = serde_json::from_value(model["wireframe"].clone()).unwrap();
    let wire: Wireframe<2048, 256, 2048> = Wireframe::from_segments(&segments, [], 1e-6).unwrap();
    let scenario: Scenario = relais_sim::ScenarioFiles::load(std::path::Path::new(dir))
        .unwrap()
        .scenario;
    let mut world = World::new(scenario).unwrap();
    let cam = *world.camera();
    let (w, h) = (cam.width() as usize, cam.height() as usize);
    let mut img = vec![0u8; w * h];
    let mut tracker: EdgeTracker<2048, 2048> = EdgeTracker::new(TrackerConfig::default());
    let mut pose = world.pose(0);
    let (mut worst_rot, mut worst_pos) = (0.0f64, 0.0f64);
    for k in 0..40 {
        world.render(k, &mut img);
        let view = ImageView::new(&img, w, h, w).unwrap();
        let p = tracker
            .track(&view, &cam, &wire, &pose, Some(if k == 0 { 3 } else { 1 }))
            .unwrap_or_else(|e| panic!("frame {k}: {e}"));
        pose = p.pose;
        let truth = world.pose(k);
        worst_rot = worst_rot.max(rotation_angle(&pose.r_cw, &truth.r_cw).to_degrees());
        worst_pos = worst_pos.max((pose.camera_centre() - truth.camera_centre()).norm());
    }
    eprintln!(
        "40 frames: worst rotation error {worst_rot:.3}°, worst position error {worst_pos:.3} m"
    );
    // A façade of repeated windows seen 15–20 m away: the edges pin the image (the
    // rotation), the distance less.
    assert!(worst_rot < 0.6, "{worst_rot}°");
    assert!(worst_pos < 0.35, "{worst_pos} m");
}
