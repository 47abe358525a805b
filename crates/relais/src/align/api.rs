//! The page's POST endpoints: solve from clicks, refine automatically, save `init.json`.

use super::session::{pose_json, Session};
use super::Reply;
use crate::files;
use relais_localizer::edge_vision::{EdgeVision, TrackerConfig, VisionMode};
use relais_localizer::locate::{LocateError, Prior};
use relais_pose_oi::Pose;
use serde_json::{json, Value};

/// σ of a hand-aligned pose's position for refinement by matching, as a share of the
/// camera's distance to the model: clicks within a few pixels on a frame a few hundred
/// pixels wide.
const ALIGNED_SIGMA_DISTANCE_SHARE: f64 = 0.1;

/// σ of a hand-aligned pose's orientation for refinement by matching, degrees.
const ALIGNED_SIGMA_DEG: f64 = 5.0;

/// Parses the body as JSON and hands it on; 400 when it is not JSON.
pub(super) fn with_json(body: &[u8], f: impl FnOnce(&Value) -> Reply) -> Reply {
    match serde_json::from_slice::<Value>(body) {
        Ok(v) => f(&v),
        Err(e) => Reply::error(400, format!("invalid JSON: {e}")),
    }
}

/// `POST /api/solve`: the body completed with the session's camera and solved as
/// `relais pose solve` solves it (same parser, same solver, same JSON).
pub(super) fn solve(session: &Session, body: &Value) -> Reply {
    let Some(map) = body.as_object() else {
        return Reply::error(400, "expected a JSON object");
    };
    if map.contains_key("K") || map.contains_key("dist") {
        return Reply::error(
            400,
            "K and dist come from the recording's camera.json; leave them out",
        );
    }
    let mut problem = map.clone();
    let k = session.camera.intrinsics();
    problem.insert("K".into(), json!([k.fx, k.fy, k.cx, k.cy]));
    problem.insert(
        "dist".into(),
        json!(session.camera.distortion().coefficients()),
    );
    let mut parsed = match crate::pose_solve::parse(&Value::Object(problem).to_string()) {
        Ok(p) => p,
        Err(e) => return Reply::error(422, e),
    };
    parsed.camera = session.camera;
    match crate::pose_solve::solve(&parsed, 0) {
        Ok(Some(v)) => Reply::json(200, &v),
        Ok(None) => Reply::error(422, "no pose has enough inliers"),
        Err(e) => Reply::error(422, e),
    }
}

fn pose_of(body: &Value) -> Result<Pose, Reply> {
    files::parse_pose_value(body).map_err(|(field, what)| {
        Reply::error(
            422,
            if field.is_empty() {
                what
            } else {
                format!("{field}: {what}")
            },
        )
    })
}

/// `POST /api/refine`: the automatic pose from the aligned one — matching the model's
/// reference descriptors around it (the thesis's initialisation), or the wireframe's
/// moving edges from it when the model has no descriptors.
pub(super) fn refine(session: &Session, body: &Value) -> Reply {
    let pose = match pose_of(body) {
        Ok(p) => p,
        Err(r) => return r,
    };
    let view = match session.frame.view() {
        Ok(v) => v,
        Err(e) => return Reply::error(422, e.to_string()),
    };
    if let Some(locator) = &session.locator {
        let depth = mean_depth(session, &pose);
        let prior = Prior {
            pose,
            sigma_m: ALIGNED_SIGMA_DISTANCE_SHARE * depth,
            sigma_deg: ALIGNED_SIGMA_DEG,
        };
        return match locator.locate(&view, Some(&prior)) {
            Ok(l) => {
                let mut v = crate::model::located_json(&l);
                v["method"] = json!("features");
                Reply::json(200, &v)
            }
            Err(LocateError::NoPose(why)) => Reply::error(422, format!("no pose: {why}")),
            Err(e) => Reply::error(422, e.to_string()),
        };
    }
    refine_by_edges(session, &pose)
}

fn refine_by_edges(session: &Session, pose: &Pose) -> Reply {
    let model = &session.model;
    let edges = match EdgeVision::new(
        VisionMode::Edges,
        session.camera,
        &model.wireframe,
        &model.faces,
        TrackerConfig::default(),
    ) {
        Ok(e) => e,
        Err(e) => return Reply::error(422, format!("cannot refine: {e}")),
    };
    let mut edges = edges;
    match edges.track(&session.frame.pixels, pose, None, std::iter::empty()) {
        Ok(e) => {
            let mut v = pose_json(&e.pose);
            v["method"] = json!("edges");
            v["inliers"] = json!(e.inliers);
            v["rms_px"] = json!(e.rms_px);
            v["iterations"] = json!(e.iterations);
            Reply::json(200, &v)
        }
        Err(e) => Reply::error(422, format!("no pose from the edges: {e}")),
    }
}

/// The mean depth of the model's vertices at `pose`, metres (1 when none is in front).
fn mean_depth(session: &Session, pose: &Pose) -> f64 {
    let depths: Vec<f64> = session
        .vertices
        .iter()
        .map(|v| (pose.r_cw * v + pose.t_cw).z)
        .filter(|z| *z > 0.0)
        .collect();
    if depths.is_empty() {
        1.0
    } else {
        depths.iter().sum::<f64>() / depths.len() as f64
    }
}

/// `POST /api/save`: writes the pose as `DIR/init.json` (`{"R", "t"}`, which `relais run`
/// reads), through a temporary file so that a failed write leaves the old one.
pub(super) fn save(session: &Session, body: &Value) -> Reply {
    let pose = match pose_of(body) {
        Ok(p) => p,
        Err(r) => return r,
    };
    let path = session.dir.join("init.json");
    let temporary = session.dir.join(".init.json.part");
    let text = format!("{}\n", pose_json(&pose));
    let written =
        std::fs::write(&temporary, text).and_then(|()| std::fs::rename(&temporary, &path));
    match written {
        Ok(()) => Reply::json(200, &json!({ "path": path.display().to_string() })),
        Err(e) => Reply::error(500, format!("cannot write {}: {e}", path.display())),
    }
}
