//! ViSP's real cube video (`../shared/real/visp-cube`): followed by its edges alone from
//! the tutorial's initial pose. No ground truth: the test asks for a pose at every frame,
//! a small edge residual and a continuous motion; a hand and a cylinder pass in front.

use nalgebra::{Matrix3, Rotation3, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_edges::{CaoModel, EdgeTracker, ImageView, TrackerConfig, Wireframe};
use relais_pose_oi::{rotation_angle, Pose};
use std::path::Path;

const DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/real/visp-cube"
);

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    let mut out = Vec::new();
    match v {
        serde_json::Value::Array(a) => a.iter().for_each(|x| out.extend(numbers(x))),
        x => out.push(x.as_f64().unwrap()),
    }
    out
}

#[test]
fn the_cube_is_followed_by_its_edges_to_the_last_frame() {
    let dir = Path::new(DIR);
    if !dir.join("model.cao").exists() {
        eprintln!("skipped: {DIR} is not there (../shared beside the checkout)");
        return;
    }
    let k = numbers(&json(&dir.join("camera.json"))["K"]);
    let cam = Camera::new(
        Intrinsics::new(k[0], k[1], k[2], k[3], 0.0).unwrap(),
        Distortion::NONE,
        640,
        480,
    )
    .unwrap();
    let init = json(&dir.join("init.json"));
    let r = numbers(&init["R_CW"]);
    let c = numbers(&init["C"]);
    let r_cw = Rotation3::from_matrix(&Matrix3::from_row_slice(&r));
    let mut pose = Pose::new(r_cw, -(r_cw * Vector3::new(c[0], c[1], c[2])));
    let model: CaoModel =
        CaoModel::parse(&std::fs::read_to_string(dir.join("model.cao")).unwrap()).unwrap();
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    let mut frames: Vec<_> = std::fs::read_dir(dir.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    let mut tracker: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    let (mut worst_rms, mut worst_turn, mut worst_jump, mut fewest) =
        (0.0f64, 0.0f64, 0.0f64, usize::MAX);
    let mut tracking_s = 0.0;
    let mut least_support = f64::INFINITY;
    for (i, f) in frames.iter().enumerate() {
        let g = relais_features::io::read_image(f).unwrap();
        let img = ImageView::new(&g.pixels, g.width, g.height, g.width).unwrap();
        let before = pose;
        let clock = std::time::Instant::now();
        // The first frame starts from a rough pose: more rounds.
        let p = tracker
            .track(&img, &cam, &wire, &pose, Some(if i == 0 { 8 } else { 1 }))
            .unwrap_or_else(|e| panic!("frame {i}: {e}"));
        pose = p.pose;
        if i > 0 {
            worst_rms = worst_rms.max(p.rms_px);
            fewest = fewest.min(p.inliers);
            least_support = least_support.min(tracker.support());
        }
        if i > 0 {
            tracking_s += clock.elapsed().as_secs_f64();
        }
        if let Ok(out) = std::env::var("EDGES_OVERLAY_DIR") {
            overlay(
                &g.pixels,
                &cam,
                &pose,
                &wire,
                &Path::new(&out).join(format!("{i:04}.png")),
            );
        }
        if i > 0 {
            // The cube's centre in the image: its motion between frames. (The rotation
            // alone is ill-conditioned when two faces are seen nearly front on.)
            let centre = Vector3::new(-0.042, 0.042, 0.042);
            let at = |p: &Pose| cam.project(&p.transform(&centre)).unwrap();
            worst_jump = worst_jump.max((at(&pose) - at(&before)).norm());
            worst_turn = worst_turn.max(rotation_angle(&before.r_cw, &pose.r_cw).to_degrees());
        }
    }
    eprintln!(
        "{} frames: worst edge RMS {worst_rms:.2} px, fewest sites {fewest}, largest motion of the cube's centre between frames {worst_jump:.1} px, largest turn {worst_turn:.1}°, least support {least_support:.2}; {:.2} ms a frame",
        frames.len(),
        1e3 * tracking_s / (frames.len() - 1) as f64
    );
    assert_eq!(frames.len(), 218);
    assert!(worst_rms < 2.0, "edge RMS {worst_rms} px");
    assert!(
        worst_jump < 25.0,
        "the cube's centre jumped {worst_jump} px between frames"
    );
    assert!(fewest >= 20, "{fewest} sites");
}

/// Writes `pixels` with the visible segments drawn white at `pose` (for docs/edges.md).
fn overlay(pixels: &[u8], cam: &Camera, pose: &Pose, wire: &Wireframe, path: &Path) {
    let mut img = pixels.to_vec();
    let eye = pose.camera_centre();
    for s in wire
        .segments
        .iter()
        .filter(|s| wire.visible(s, &[eye.x, eye.y, eye.z]))
    {
        let (Ok(a), Ok(b)) = (
            cam.project(&pose.transform(&Vector3::from(s.a))),
            cam.project(&pose.transform(&Vector3::from(s.b))),
        ) else {
            continue;
        };
        let n = (b - a).norm().ceil() as usize + 1;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            let (x, y) = (p.x.round() as i64, p.y.round() as i64);
            if (0..640).contains(&x) && (0..480).contains(&y) {
                img[y as usize * 640 + x as usize] = 255;
            }
        }
    }
    let view = relais_features::ImageView::new(&img, 640, 480, 640).unwrap();
    relais_features::io::write_image(path, &view).unwrap();
}
