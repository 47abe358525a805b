//! `relais model build` + `relais locate` on real façades: the Strecha scenes of
//! `../shared/real/strecha` (laser-registered poses). The model comes from the two middle
//! views with their true poses; every other view must be located within 1° and 0.25 m,
//! and no pose outside those bounds may be printed. docs/real.md has the same run beside
//! OpenCV's SIFT pipeline (fixtures/real/eval_real.py).

use relais::model::{self, LocateOutcome};
use relais::recording;
use relais_localizer::model_file::FeatureKind;
use relais_localizer::Settings;
use relais_supply_fsm::{Source, SupervisorConfig};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn strecha() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real/strecha");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("SKIPPED: {} is absent (the shared real data)", p.display());
        None
    }
}

fn rotation_error_deg(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> f64 {
    // trace(Aᵀ B) = 1 + 2 cos θ.
    let mut trace = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            trace += a[i][j] * b[i][j];
        }
    }
    ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

fn matrix(v: &Value) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = v[i][j].as_f64().unwrap();
        }
    }
    m
}

fn vector(v: &Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

/// Writes `camera.json`, one pose file per view and `model.json` (built from the two middle
/// views) into `work`; returns the scene's `cameras.json` and the two views' indices.
fn build_model(scene: &Path, work: &Path) -> (Value, [usize; 2]) {
    let cams: Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("cameras.json")).unwrap())
            .unwrap();
    let camera =
        serde_json::json!({"K": cams["K"], "distortion": [0, 0, 0, 0], "size": cams["size"]});
    std::fs::write(work.join("camera.json"), camera.to_string()).unwrap();
    let views = cams["views"].as_array().unwrap();
    for v in views {
        let pose = serde_json::json!({"R_CW": v["R_CW"], "C": v["C"]});
        std::fs::write(
            work.join(format!("{}.json", v["image"].as_str().unwrap())),
            pose.to_string(),
        )
        .unwrap();
    }
    let n = views.len();
    let (a, b) = ((n - 1) / 2, (n - 1) / 2 + 1);
    let image = |i: usize| scene.join(views[i]["image"].as_str().unwrap());
    let pose = |i: usize| work.join(format!("{}.json", views[i]["image"].as_str().unwrap()));
    let built = model::build(
        &work.join("camera.json"),
        &[(image(a), pose(a)), (image(b), pose(b))],
        None,
        FeatureKind::SurfUpright,
    )
    .unwrap();
    assert!(
        built.model.points.len() > 200,
        "{} model points",
        built.model.points.len()
    );
    std::fs::write(work.join("model.json"), built.model.to_json()).unwrap();
    (cams, [a, b])
}

/// (views within the bounds, views in all, wrong poses printed).
fn run_scene(scene: &Path, work: &Path) -> (usize, usize, Vec<String>) {
    let (cams, [a, b]) = build_model(scene, work);
    let views = cams["views"].as_array().unwrap();
    let n = views.len();
    let image = |i: usize| scene.join(views[i]["image"].as_str().unwrap());
    let setup = model::locate_setup(&work.join("camera.json"), &work.join("model.json")).unwrap();
    let (mut within, mut wrong) = (0, Vec::new());
    for (i, v) in views.iter().enumerate() {
        if i == a || i == b {
            continue;
        }
        match model::locate(&setup, &image(i), None).unwrap() {
            LocateOutcome::Pose(p) => {
                let rot = rotation_error_deg(&matrix(&p["R_CW"]), &matrix(&v["R_CW"]));
                let (c, t) = (vector(&p["C"]), vector(&v["C"]));
                let pos =
                    ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt();
                eprintln!(
                    "{}: {rot:.3}° {pos:.3} m, {} inliers",
                    image(i).display(),
                    p["inliers"]
                );
                if rot <= 1.0 && pos <= 0.25 {
                    within += 1;
                } else {
                    wrong.push(format!("{}: {rot:.2}° {pos:.3} m", image(i).display()));
                }
            }
            LocateOutcome::NoPose(why) => eprintln!("{}: no pose: {why}", image(i).display()),
        }
    }
    (within, n - 2, wrong)
}

#[test]
fn strecha_views_are_located_within_one_degree_and_a_quarter_metre_and_never_wrong() {
    let Some(root) = strecha() else { return };
    let work = std::env::temp_dir().join(format!("relais-strecha-{}", std::process::id()));
    for scene in ["fountain-P11", "Herz-Jesus-P8"] {
        let dir = work.join(scene);
        std::fs::create_dir_all(&dir).unwrap();
        let (within, all, wrong) = run_scene(&root.join(scene), &dir);
        assert!(wrong.is_empty(), "{scene}: wrong poses printed: {wrong:?}");
        // The OpenCV SIFT pipeline localises every view of both scenes (docs/real.md).
        assert_eq!(within, all, "{scene}: {within} of {all} views located");
    }
    let _ = std::fs::remove_dir_all(&work);
}

/// A recording made of a scene's views (one a second, no IMU, no GPS, init.json the first
/// view's pose): `relais run` gives every frame a vision pose near the truth — tracked
/// from the frame before, or located from the image alone where tracking follows too few
/// points.
#[test]
fn a_strecha_recording_runs_with_a_vision_pose_at_every_frame() {
    let Some(root) = strecha() else { return };
    let work = std::env::temp_dir().join(format!("relais-strecha-run-{}", std::process::id()));
    for scene in ["fountain-P11", "Herz-Jesus-P8"] {
        let dir = work.join(scene);
        std::fs::create_dir_all(dir.join("frames")).unwrap();
        let (cams, _) = build_model(&root.join(scene), &dir);
        let views = cams["views"].as_array().unwrap();
        let mut frames = String::from("file,t\n");
        for (k, v) in views.iter().enumerate() {
            let path = root.join(scene).join(v["image"].as_str().unwrap());
            frames += &format!("{},{k}\n", path.display());
        }
        std::fs::write(dir.join("frames.csv"), frames).unwrap();
        std::fs::copy(
            dir.join(format!("{}.json", views[0]["image"].as_str().unwrap())),
            dir.join("init.json"),
        )
        .unwrap();
        let rec = recording::load(&dir).unwrap();
        let run = recording::run(&rec, Settings::default(), SupervisorConfig::default()).unwrap();
        for (k, (r, v)) in run.records.iter().zip(views).enumerate() {
            assert_eq!(
                r.output.source,
                Source::Vision,
                "{scene} frame {k}: {:?}",
                r.output
            );
            let p = r.output.pose.unwrap();
            let rot =
                rotation_error_deg(&p.r_cw.into_inner().transpose().into(), &matrix(&v["R_CW"]));
            let c = p.camera_centre();
            let t = vector(&v["C"]);
            let pos = ((c.x - t[0]).powi(2) + (c.y - t[1]).powi(2) + (c.z - t[2]).powi(2)).sqrt();
            eprintln!(
                "{scene} frame {k}: {rot:.3}° {pos:.3} m ({} points)",
                r.vision_points
            );
            // Tracked across a Strecha baseline a pose is a little less accurate than a
            // located one (docs/real.md): 1.1° and 0.15 m at worst here.
            assert!(
                rot <= 1.5 && pos <= 0.25,
                "{scene} frame {k}: {rot:.2}° {pos:.3} m"
            );
        }
        recording::write_outputs(&rec, &run, &dir.join("out")).unwrap();
        let report = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
        assert!(
            report.contains("Every frame has a vision pose."),
            "{report}"
        );
    }
    let _ = std::fs::remove_dir_all(&work);
}

/// A frame of another building in the middle of a recording: no vision pose there, the
/// reason written in trajectory.csv, and vision back on the scene's own frames after it.
#[test]
fn a_foreign_frame_in_a_recording_gets_no_vision_pose_and_says_why() {
    let Some(root) = strecha() else { return };
    let dir = std::env::temp_dir().join(format!("relais-strecha-foreign-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    let scene = root.join("fountain-P11");
    let (cams, _) = build_model(&scene, &dir);
    let views = cams["views"].as_array().unwrap();
    let mut files: Vec<PathBuf> = views
        .iter()
        .map(|v| scene.join(v["image"].as_str().unwrap()))
        .collect();
    let foreign = 4;
    files.insert(foreign, root.join("Herz-Jesus-P8/0003.png"));
    let mut frames = String::from("file,t\n");
    for (k, f) in files.iter().enumerate() {
        frames += &format!("{},{}\n", f.display(), k as f64 * 0.5);
    }
    std::fs::write(dir.join("frames.csv"), frames).unwrap();
    std::fs::copy(dir.join("0000.png.json"), dir.join("init.json")).unwrap();
    let rec = recording::load(&dir).unwrap();
    let run = recording::run(&rec, Settings::default(), SupervisorConfig::default()).unwrap();
    assert_ne!(run.records[foreign].output.source, Source::Vision);
    recording::write_outputs(&rec, &run, &dir.join("out")).unwrap();
    let traj = std::fs::read_to_string(dir.join("out/trajectory.csv")).unwrap();
    let row = traj.lines().nth(1 + foreign).unwrap();
    eprintln!("{row}");
    assert!(row.contains("no pose: "), "{row}");
    let back = run.records[foreign + 1..]
        .iter()
        .position(|r| r.output.source == Source::Vision)
        .expect("vision never came back");
    eprintln!("vision back {} frame(s) after the foreign one", back + 1);
    assert!(back <= 2, "vision back only {} frames later", back + 1);
    let _ = std::fs::remove_dir_all(&dir);
}
