//! `relais run` on recordings: a simulated scenario exported as one gives the replay's
//! trajectory exactly; the real visp-cube video is followed to its last frame; bad folders
//! are refused by name.

use relais::recording;
use relais::replay::{self, ReplayOptions};
use relais_localizer::edge_vision::VisionMode;
use relais_localizer::Settings;
use relais_pose_oi::Pose;
use relais_supply_fsm::{Source, SupervisorConfig};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relais-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn an_exported_scenario_runs_as_it_replays() {
    let dir = scratch("export");
    let files = replay::default_scenario().unwrap();
    let seconds = 4.0;
    let n = recording::export(&files, &dir, Some(seconds)).unwrap();
    assert_eq!(n, 40);
    let rec = recording::load(&dir).unwrap();
    assert_eq!(rec.present, [true; 4]);
    let run = recording::run(&rec, Settings::default(), SupervisorConfig::default()).unwrap();
    // The recording's model has no SURF features, so `run` has no locator: neither has
    // the replay compared with it.
    let options = ReplayOptions {
        duration_s: Some(seconds),
        locator: false,
        ..ReplayOptions::default()
    };
    let replayed = replay::run(files, &options).unwrap();
    assert_eq!(run.records.len(), replayed.records.len());
    for (k, (a, b)) in run.records.iter().zip(&replayed.records).enumerate() {
        assert_eq!(a.output.source, b.output.source, "frame {k}");
        assert_eq!(a.output.pose, b.output.pose, "frame {k}");
        assert_eq!(a.output.transition, b.output.transition, "frame {k}");
    }
    assert!(
        run.records
            .iter()
            .filter(|r| r.output.source == Source::Vision)
            .count()
            > 30
    );
    let out = dir.join("out");
    recording::write_outputs(&rec, &run, &out).unwrap();
    for f in [
        "trajectory.csv",
        "estimate.tum",
        "events.csv",
        "timings.csv",
        "report.md",
        "truth.tum",
        "vision_points.svg",
        "registration.svg",
        "position.svg",
        "top_view.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn angle_deg(a: &Pose, b: &Pose) -> f64 {
    let m = (a.r_cw.inverse() * b.r_cw).into_inner();
    let c = (0.5 * (m.trace() - 1.0)).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

/// The visp-cube recording (frames.csv over the shared frames, which are not copied);
/// `None` when the shared real data is absent.
fn cube_recording(name: &str) -> Option<(recording::Recording, PathBuf)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real/visp-cube");
    if !src.is_dir() {
        eprintln!(
            "SKIPPED: {} is absent (the shared real data)",
            src.display()
        );
        return None;
    }
    let dir = scratch(name);
    for f in ["camera.json", "init.json", "model.cao"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    let mut names: Vec<String> = std::fs::read_dir(src.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    // 30 frames a second; absolute paths, since frames/ is not copied.
    let csv: String = std::iter::once("file,t\n".to_string())
        .chain(names.iter().enumerate().map(|(k, n)| {
            format!(
                "{},{}\n",
                src.join("frames").join(n).display(),
                k as f64 / 30.0
            )
        }))
        .collect();
    std::fs::write(dir.join("frames.csv"), csv).unwrap();
    Some((recording::load(&dir).unwrap(), dir))
}

/// The cube followed in `mode`: every frame a vision pose, continuous, the cube's centre
/// in the image. Returns the poses.
fn follow_the_cube(mode: VisionMode) -> Option<Vec<Pose>> {
    let (rec, dir) = cube_recording(&format!("cube-{mode:?}"))?;
    let run = recording::run_with_requests(
        &rec,
        Settings::default(),
        SupervisorConfig::default(),
        &[],
        mode,
    )
    .unwrap();
    assert_eq!(run.records.len(), 218);
    let poses: Vec<Pose> = run
        .records
        .iter()
        .enumerate()
        .map(|(k, r)| {
            assert_eq!(
                r.output.source,
                Source::Vision,
                "{mode:?}, frame {k}: {:?}",
                r.output
            );
            r.output.pose.unwrap()
        })
        .collect();
    // No truth: the pose is continuous and the cube's centre stays in the image. The
    // camera, hand-held at 30 fps, moves 5 mm a frame (median) and 26 mm at most; a lock on
    // something else would jump.
    for (k, w) in poses.windows(2).enumerate() {
        let moved = (w[0].camera_centre() - w[1].camera_centre()).norm();
        let turned = angle_deg(&w[0], &w[1]);
        assert!(
            moved < 0.05 && turned < 5.0,
            "{mode:?}, frame {}: {moved} m, {turned}°",
            k + 1
        );
    }
    let centre = nalgebra::Vector3::new(-0.042, 0.042, 0.042);
    for (k, p) in poses.iter().enumerate() {
        let px = rec.camera.project(&p.transform(&centre)).unwrap();
        assert!(
            rec.camera.contains(&px),
            "{mode:?}, frame {k}: cube centre at {px}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    Some(poses)
}

#[test]
fn the_visp_cube_video_is_followed_to_its_last_frame() {
    follow_the_cube(VisionMode::Points);
}

/// ViSP 3.5's edges + KLT tracker on the same frames (fixtures/edges/oracle.py): R_CW, t.
fn visp_poses() -> Vec<Pose> {
    let text = include_str!("../../../fixtures/edges/visp-cube-edges-klt.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            let r = nalgebra::Matrix3::from_row_slice(&v[..9]);
            let r = nalgebra::Rotation3::from_matrix(&r);
            Pose::new(r, nalgebra::Vector3::new(v[9], v[10], v[11]))
        })
        .collect()
}

/// Mean and largest over the frames of the cube corners' mean reprojection difference
/// between `poses` and ViSP's, px.
fn against_visp(rec_camera: &relais_camera_model::Camera, poses: &[Pose]) -> (f64, f64) {
    let visp = visp_poses();
    assert_eq!(visp.len(), poses.len());
    // The cube's corners (model.cao: 0.084 m, x ≤ 0, y, z ≥ 0).
    let s = 0.084;
    let corners: Vec<nalgebra::Vector3<f64>> = (0..8)
        .map(|k| {
            nalgebra::Vector3::new(
                -s * f64::from(k & 1),
                s * f64::from((k >> 1) & 1),
                s * f64::from((k >> 2) & 1),
            )
        })
        .collect();
    let per_frame: Vec<f64> = poses
        .iter()
        .zip(&visp)
        .map(|(a, b)| {
            corners
                .iter()
                .map(|c| {
                    let pa = rec_camera.project(&a.transform(c)).unwrap();
                    let pb = rec_camera.project(&b.transform(c)).unwrap();
                    (pa - pb).norm()
                })
                .sum::<f64>()
                / corners.len() as f64
        })
        .collect();
    let mean = per_frame.iter().sum::<f64>() / per_frame.len() as f64;
    (mean, per_frame.iter().copied().fold(0.0, f64::max))
}

#[test]
fn the_visp_cube_is_followed_by_its_edges_and_by_the_hybrid() {
    let camera = match cube_recording("cube-camera") {
        Some((rec, dir)) => {
            let _ = std::fs::remove_dir_all(dir);
            rec.camera
        }
        None => return,
    };
    for (mode, bound) in [
        (VisionMode::Edges, (1.5, 4.0)),
        (VisionMode::Hybrid, (1.5, 4.0)),
    ] {
        let poses = follow_the_cube(mode).unwrap();
        let (mean, worst) = against_visp(&camera, &poses);
        eprintln!("{mode:?}: cube corners against ViSP edges + KLT: mean {mean:.2} px, worst {worst:.2} px");
        assert!(
            mean < bound.0 && worst < bound.1,
            "{mode:?}: {mean} px mean, {worst} px worst from ViSP's edges + KLT"
        );
    }
}

#[test]
fn bad_recordings_are_refused_by_name() {
    let dir = scratch("bad");
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("camera.json"), "{err}");
    std::fs::write(
        dir.join("camera.json"),
        r#"{"K": [500, 500, 320, 240], "size": [640, 480]}"#,
    )
    .unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("no model.json or model.cao"), "{err}");
    std::fs::write(dir.join("model.cao"), "V1\n0\n0\n0\n0\n").unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("frames.csv"), "{err}");
    std::fs::write(dir.join("frames.csv"), "file,t\na.png,0.0\nb.png,x\n").unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("frames.csv: line 3"), "{err}");
    std::fs::write(dir.join("frames.csv"), "file,t\na.png,0.5\nb.png,0.2\n").unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("times must increase"), "{err}");
    std::fs::write(dir.join("frames.csv"), "file,t\na.png,0.0\n").unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(err.contains("init.json"), "{err}");
    std::fs::write(
        dir.join("init.json"),
        r#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 1]}"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("calibration.json"),
        r#"{"R_CI": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "gps_latency": 0.1}"#,
    )
    .unwrap();
    let err = recording::load(&dir).unwrap_err();
    assert!(
        err.contains("calibration.json") && err.contains("unknown field"),
        "{err}"
    );
    std::fs::remove_file(dir.join("calibration.json")).unwrap();
    // Loads; the frame itself is missing.
    let rec = recording::load(&dir).unwrap();
    let err = recording::run(&rec, Settings::default(), SupervisorConfig::default()).unwrap_err();
    assert!(err.contains("a.png"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `relais run --user-reinit T=ALIGNMENT.json`: at T the user asks for a new
/// initialisation (transition (5)) with their alignment of that frame, and the system
/// initialises again from it; a malformed request is refused by name.
#[test]
fn a_user_request_for_a_new_initialisation_reaches_run() {
    let dir = scratch("user-reinit");
    let files = replay::default_scenario().unwrap();
    recording::export(&files, &dir, Some(4.0)).unwrap();
    let later = files.scenario.init.apply(&files.truth[25]);
    let pose = relais::files::pose_json(&later);
    let json = serde_json::json!({"R": pose["R"], "t": pose["t"]});
    std::fs::write(dir.join("align_25.json"), json.to_string()).unwrap();
    let out = dir.join("out");
    let bin = env!("CARGO_BIN_EXE_relais");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", dir.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        relais_test_support::run_with_stdin(bin, &args, b"")
    };
    let (code, _, stderr) = run(&["--user-reinit", "2.5=align_25.json"]);
    assert_eq!(code, Some(0), "{stderr}");
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let lines: Vec<&str> = events.lines().collect();
    let k = lines
        .iter()
        .position(|l| l.contains("(5) user_request"))
        .unwrap_or_else(|| panic!("no request in\n{events}"));
    assert!(lines[k].starts_with("2.500,"), "{events}");
    assert!(
        lines[k + 1..]
            .iter()
            .any(|l| l.contains("(1) init_validated")),
        "{events}"
    );
    for bad in ["2.5", "x=align_25.json", "2.5=missing.json"] {
        let (code, _, stderr) = run(&["--user-reinit", bad]);
        assert_ne!(code, Some(0), "{bad}");
        assert!(
            stderr.contains("user-reinit") || stderr.contains("missing.json"),
            "{bad}: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without the MTi and the GPS, vision still comes back after the total occlusion (the
/// locator over the reference frames), and the frames between are held poses, counted
/// apart from the available ones.
#[test]
fn vision_comes_back_in_the_replay_without_sensors_and_held_poses_are_not_available() {
    let mut files = replay::default_scenario().unwrap();
    files.imu.clear();
    files.gps.clear();
    let options = ReplayOptions {
        duration_s: Some(25.0),
        ..ReplayOptions::default()
    };
    let r = replay::run(files, &options).unwrap();
    let s = &r.summary;
    let total = s
        .recoveries
        .iter()
        .find(|e| e.event == "TotalOcclusion")
        .expect("the total occlusion");
    assert!(total.lost, "vision lost in the total occlusion");
    let back = total.back_after_s.expect("vision back");
    assert!(back <= 1.0, "vision back {back} s after the occlusion");
    assert!(s.by_source[2] > 0, "held frames: {:?}", s.by_source);
    assert!(s.availability < 1.0, "held poses counted as available");
    assert_eq!(s.by_source[1], 0, "no assistance without sensors");
    let verdicts: Vec<String> = r.streams.iter().map(|x| x.verdict(25.0)).collect();
    assert_eq!(verdicts, ["absent", "absent"], "{:?}", r.streams);
}
