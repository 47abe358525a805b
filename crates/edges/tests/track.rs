//! Moving edges and the robust pose on rendered views of a box: from a start a few
//! degrees and millimetres off, back to the rendering's pose.

use nalgebra::{Rotation3, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_edges::{
    estimate_pose, find_sites, CaoModel, EdgePoseConfig, ImageView, MovingEdgeConfig, Site,
    Wireframe,
};
use relais_pose_oi::{rotation_angle, Pose};

/// A 10 × 8 × 6 cm box with a corner at the origin, faces counter-clockwise from outside.
const BOX: &str = "V1
8
0 0 0
0.1 0 0
0.1 0.08 0
0 0.08 0
0 0 0.06
0.1 0 0.06
0.1 0.08 0.06
0 0.08 0.06
0
0
6
4 0 3 2 1
4 4 5 6 7
4 0 1 5 4
4 1 2 6 5
4 2 3 7 6
4 3 0 4 7
0
0
";

const W: usize = 640;
const H: usize = 480;

fn camera() -> Camera {
    Camera::new(
        Intrinsics::new(600.0, 600.0, 319.5, 239.5, 0.0).unwrap(),
        Distortion::NONE,
        W as u32,
        H as u32,
    )
    .unwrap()
}

/// A camera at `eye` looking at `target` (up: +z of the model).
fn look_at(eye: Vector3<f64>, target: Vector3<f64>) -> Pose {
    let z = (target - eye).normalize();
    let x = z.cross(&Vector3::z()).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        x.transpose(),
        y.transpose(),
        z.transpose(),
    ]));
    Pose::new(r, -(r * eye))
}

/// The box rendered from `pose`: a grey level per face, a darker noisy background,
/// 4 × 4 supersampled.
fn render(pose: &Pose) -> Vec<u8> {
    let (lo, hi) = (Vector3::zeros(), Vector3::new(0.1, 0.08, 0.06));
    let shade = [150.0, 210.0, 120.0, 180.0, 95.0, 235.0];
    let c = pose.camera_centre();
    let r_wc = pose.r_cw.inverse();
    let mut img = vec![0u8; W * H];
    for v in 0..H {
        for u in 0..W {
            let mut sum = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let x = (u as f64 - 319.5 + (sx as f64 + 0.5) / 4.0 - 0.5) / 600.0;
                    let y = (v as f64 - 239.5 + (sy as f64 + 0.5) / 4.0 - 0.5) / 600.0;
                    let d = r_wc * Vector3::new(x, y, 1.0);
                    // Slab intersection with the box; the face is the slab entered last.
                    let (mut t0, mut t1, mut face) = (0.0f64, f64::INFINITY, usize::MAX);
                    for k in 0..3 {
                        if d[k].abs() < 1e-12 {
                            if c[k] < lo[k] || c[k] > hi[k] {
                                t0 = f64::INFINITY;
                            }
                            continue;
                        }
                        let (a, b) = ((lo[k] - c[k]) / d[k], (hi[k] - c[k]) / d[k]);
                        let (near, far, f) = if a < b {
                            (a, b, 2 * k)
                        } else {
                            (b, a, 2 * k + 1)
                        };
                        if near > t0 {
                            t0 = near;
                            face = f;
                        }
                        t1 = t1.min(far);
                    }
                    sum += if t0 <= t1 && face != usize::MAX {
                        shade[face]
                    } else {
                        40.0
                    };
                }
            }
            let noise = ((u * 7919 + v * 104_729) % 13) as f64 - 6.0;
            img[v * W + u] = (sum / 16.0 + noise * 0.5).clamp(0.0, 255.0) as u8;
        }
    }
    img
}

fn track(image: &[u8], start: &Pose, rounds: usize) -> (Pose, usize) {
    let model: CaoModel = CaoModel::parse(BOX).unwrap();
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    let img = ImageView::new(image, W, H, W).unwrap();
    let cam = camera();
    let mut pose = *start;
    let mut sites: heapless::Vec<Site, 1024> = heapless::Vec::new();
    let mut used = 0;
    for _ in 0..rounds {
        find_sites(
            &img,
            &cam,
            &pose,
            &wire,
            &MovingEdgeConfig::default(),
            &[],
            &mut sites,
        );
        let p = estimate_pose::<1024, 1024, 256, 2048>(
            &cam,
            &wire,
            &sites,
            &pose,
            &EdgePoseConfig::default(),
        )
        .unwrap();
        pose = p.pose;
        used = p.inliers;
    }
    (pose, used)
}

#[test]
fn a_box_seen_from_a_start_two_degrees_and_a_centimetre_off_comes_back() {
    let truth = look_at(
        Vector3::new(0.32, -0.28, 0.3),
        Vector3::new(0.05, 0.04, 0.03),
    );
    let image = render(&truth);
    let turn = Rotation3::from_euler_angles(0.02, -0.025, 0.015);
    let start = Pose::new(
        turn * truth.r_cw,
        turn * truth.t_cw + Vector3::new(0.006, -0.004, 0.005),
    );
    let (pose, used) = track(&image, &start, 4);
    let rot = rotation_angle(&pose.r_cw, &truth.r_cw).to_degrees();
    let centre = (pose.camera_centre() - truth.camera_centre()).norm();
    eprintln!("rot {rot:.4}° centre {:.3} mm, {used} sites", centre * 1e3);
    assert!(used > 60, "{used} sites");
    assert!(rot < 0.1, "rotation {rot}°");
    assert!(centre < 0.002, "centre {centre} m");
}

#[test]
fn a_view_without_edges_gives_no_pose() {
    let truth = look_at(
        Vector3::new(0.32, -0.28, 0.3),
        Vector3::new(0.05, 0.04, 0.03),
    );
    let flat = vec![128u8; W * H];
    let model: CaoModel = CaoModel::parse(BOX).unwrap();
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    let img = ImageView::new(&flat, W, H, W).unwrap();
    let mut sites: heapless::Vec<Site, 1024> = heapless::Vec::new();
    find_sites(
        &img,
        &camera(),
        &truth,
        &wire,
        &MovingEdgeConfig::default(),
        &[],
        &mut sites,
    );
    assert!(sites.is_empty());
    assert!(estimate_pose::<1024, 1024, 256, 2048>(
        &camera(),
        &wire,
        &sites,
        &truth,
        &EdgePoseConfig::default()
    )
    .is_err());
}

/// A start 2.5° off about the camera's vertical moves the box 26 px in the image, beyond
/// the 10 px search range: the half-resolution level brings it within; the full
/// resolution alone says it has no pose.
#[test]
fn the_pyramid_follows_a_motion_beyond_the_search_range() {
    use relais_edges::{EdgeTracker, TrackerConfig};
    let truth = look_at(
        Vector3::new(0.32, -0.28, 0.3),
        Vector3::new(0.05, 0.04, 0.03),
    );
    let image = render(&truth);
    let turn = Rotation3::from_axis_angle(&Vector3::y_axis(), 2.5f64.to_radians());
    let start = Pose::new(turn * truth.r_cw, turn * truth.t_cw);
    let model: CaoModel = CaoModel::parse(BOX).unwrap();
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    let img = ImageView::new(&image, W, H, W).unwrap();
    let error = |p: &Pose| rotation_angle(&p.r_cw, &truth.r_cw).to_degrees();
    let mut flat: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    // The full resolution alone locks onto other edges: a pose 9° off that fits under a
    // third of the sites searched for, refused rather than given.
    let single = flat
        .track(&img, &camera(), &wire, &start, None)
        .map(|p| error(&p.pose));
    assert_eq!(
        single,
        Err(relais_edges::EdgePoseError::Unsupported),
        "{single:?}"
    );
    let mut buffer = vec![0u8; (W / 2) * (H / 2)];
    let mut tracker: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    let p = tracker
        .track_pyramid(&img, &camera(), &wire, &start, &mut buffer)
        .unwrap();
    let pyramid = error(&p.pose);
    // Within the full resolution's reach now: two more rounds converge.
    let q = tracker
        .track(&img, &camera(), &wire, &p.pose, Some(2))
        .unwrap();
    let refined = error(&q.pose);
    eprintln!(
        "pyramid: {pyramid:.3}°, then {refined:.3}° (support {:.2})",
        tracker.support()
    );
    assert!(pyramid < 0.5, "pyramid {pyramid}°");
    assert!(refined < 0.05, "refined {refined}°");
    assert!(tracker.support() > 0.9);
}

/// The box's corners and face centres seen by `truth`, with pixel noise (±0.2 px) and
/// every third moved 15 px (a tracker that slipped).
fn tracked_points(truth: &Pose) -> Vec<relais_edges::PointMatch> {
    let cam = camera();
    let mut out = Vec::new();
    let (a, b, c) = (0.1, 0.08, 0.06);
    let mut k = 0u32;
    for x in [0.0, a / 2.0, a] {
        for y in [0.0, b / 2.0, b] {
            for z in [0.0, c / 2.0, c] {
                let p = Vector3::new(x, y, z);
                let q = truth.transform(&p);
                let Ok(px) = cam.project(&q) else { continue };
                k += 1;
                let jitter = 0.2 * (f64::from(k * 37 % 11) / 5.0 - 1.0);
                let slip = if k % 3 == 0 { 15.0 } else { 0.0 };
                out.push(relais_edges::PointMatch {
                    model: [x, y, z],
                    found: [px.x + jitter + slip, px.y - jitter],
                });
            }
        }
    }
    out
}

#[test]
fn the_hybrid_holds_the_pose_through_slipped_points_and_hidden_edges() {
    use relais_edges::{EdgeTracker, TrackerConfig};
    let truth = look_at(
        Vector3::new(0.32, -0.28, 0.3),
        Vector3::new(0.05, 0.04, 0.03),
    );
    let model: CaoModel = CaoModel::parse(BOX).unwrap();
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    let cam = camera();
    let turn = Rotation3::from_euler_angles(0.01, -0.012, 0.008);
    let start = Pose::new(
        turn * truth.r_cw,
        turn * truth.t_cw + Vector3::new(0.003, -0.002, 0.002),
    );
    let points = tracked_points(&truth);
    assert!(points.len() > 15);
    let error = |p: &Pose| rotation_angle(&p.r_cw, &truth.r_cw).to_degrees();
    // The whole box in view: a third of the points slipped, the edges and the rest hold.
    let image = render(&truth);
    let view = ImageView::new(&image, W, H, W).unwrap();
    let mut tracker: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    let seen = tracker
        .track_hybrid(&view, &cam, &wire, &start, &points, Some(4))
        .unwrap();
    assert!(
        error(&seen.pose) < 0.1,
        "slipped points: {}°",
        error(&seen.pose)
    );
    // A grey occluder over all but the image's left quarter: the edges lose their
    // support, the points hold the pose.
    let mut covered = image.clone();
    for row in covered.chunks_mut(W) {
        for v in &mut row[W / 4..] {
            *v = 128;
        }
    }
    let view = ImageView::new(&covered, W, H, W).unwrap();
    let mut alone: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    assert!(alone.track(&view, &cam, &wire, &start, Some(4)).is_err());
    let mut tracker: EdgeTracker = EdgeTracker::new(TrackerConfig::default());
    let held = tracker
        .track_hybrid(&view, &cam, &wire, &start, &points, Some(4))
        .unwrap();
    eprintln!(
        "hybrid: {:.3}° with slipped points, {:.3}° with three quarters of the image covered",
        error(&seen.pose),
        error(&held.pose)
    );
    assert!(error(&held.pose) < 0.3, "covered: {}°", error(&held.pose));
}
