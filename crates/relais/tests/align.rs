//! `relais align`'s HTTP API: the page and its data, the pose from clicks (the same as
//! `relais pose solve`), the saved `init.json` that `relais run` starts from, automatic
//! refinement, and bad requests answered with a 4xx while the server goes on serving.
//!
//! The façade is the simulator's building exported as a one-frame recording (its true pose
//! known); the real cube is `../shared/real/visp-cube` (skipped when absent).

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais::align::{self, Session, StartPose};
use relais::{recording, replay};
use relais_localizer::Settings;
use relais_pose_oi::Pose;
use relais_supply_fsm::SupervisorConfig;
use relais_test_support::{pose_errors, run_with_stdin, Rng};
use serde_json::{json, Value};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relais-align-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The default scenario's first frame as a recording folder, and that frame's true pose.
fn facade(name: &str) -> (PathBuf, Pose) {
    let dir = scratch(name);
    let files = replay::default_scenario().unwrap();
    assert_eq!(recording::export(&files, &dir, Some(0.1)).unwrap(), 1);
    (dir, files.truth[0])
}

fn pose_of(v: &Value) -> Pose {
    let r = Matrix3::from_fn(|i, j| v["R"][i][j].as_f64().unwrap());
    let t = Vector3::from_fn(|i, _| v["t"][i].as_f64().unwrap());
    Pose::new(Rotation3::from_matrix_unchecked(r), t)
}

fn post(session: &Session, path: &str, body: &Value) -> (u16, Value) {
    let reply = align::handle(session, "POST", path, body.to_string().as_bytes());
    (reply.status, serde_json::from_slice(&reply.body).unwrap())
}

/// The session's vertices seen by `truth` inside the frame, with their pixels plus
/// Gaussian noise of `sigma_px`.
fn clicks(
    session: &Session,
    truth: &Pose,
    sigma_px: f64,
    seed: u64,
) -> (Vec<[f64; 3]>, Vec<[f64; 2]>) {
    let mut rng = Rng::new(seed);
    let (mut w, mut px) = (Vec::new(), Vec::new());
    for v in &session.vertices {
        let Ok(p) = session.camera.project(&(truth.r_cw * v + truth.t_cw)) else {
            continue;
        };
        if !session.camera.contains(&p) || (truth.r_cw * v + truth.t_cw).z <= 0.0 {
            continue;
        }
        let noisy = p + Vector2::new(rng.gaussian(sigma_px), rng.gaussian(sigma_px));
        w.push([v.x, v.y, v.z]);
        px.push([noisy.x, noisy.y]);
    }
    (w, px)
}

#[test]
fn the_page_the_frame_and_the_model_are_served() {
    let (dir, _) = facade("served");
    let session = Session::open(&dir, None).unwrap();
    assert!(matches!(session.start, StartPose::InitJson(_)));
    let page = align::handle(&session, "GET", "/", b"");
    assert_eq!(page.status, 200);
    let html = String::from_utf8(page.body).unwrap();
    assert!(html.contains("<canvas") && html.contains("/api/solve"));
    let frame = align::handle(&session, "GET", "/api/frame", b"");
    assert_eq!((frame.status, frame.content_type), (200, "image/png"));
    assert_eq!(&frame.body[..8], b"\x89PNG\r\n\x1a\n");
    let model: Value =
        serde_json::from_slice(&align::handle(&session, "GET", "/api/model?x=1", b"").body)
            .unwrap();
    assert_eq!(
        model["vertices"].as_array().unwrap().len(),
        session.vertices.len()
    );
    assert!(
        session.edges.len() >= session.vertices.len(),
        "a wireframe has more edges than corners"
    );
    assert_eq!(model["pose_source"], "init.json");
    assert_eq!(model["camera"]["width"], session.camera.width());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn clicks_at_the_true_vertices_give_the_true_pose_and_pose_solve_agrees() {
    let (dir, truth) = facade("solve");
    let session = Session::open(&dir, None).unwrap();
    let (points3d, points2d) = clicks(&session, &truth, 0.5, 7);
    assert!(points3d.len() >= 6, "{} vertices in view", points3d.len());
    let (status, v) = post(
        &session,
        "/api/solve",
        &json!({"points2d": points2d, "points3d": points3d}),
    );
    assert_eq!(status, 200, "{v}");
    let (deg, m) = pose_errors(&pose_of(&v), &truth);
    eprintln!(
        "solve: {} clicks, {deg:.4}° / {:.1} mm from the truth",
        points3d.len(),
        m * 1e3
    );
    assert!(
        deg < 0.2,
        "{deg}° from the truth ({m} m), {} clicks",
        points3d.len()
    );
    assert_eq!(v["residuals_px"].as_array().unwrap().len(), points3d.len());
    // `relais pose solve` on the same matches with the recording's camera.
    let k = session.camera.intrinsics();
    let input = json!({
        "K": [k.fx, k.fy, k.cx, k.cy],
        "dist": session.camera.distortion().coefficients(),
        "points3d": points3d,
        "points2d": points2d,
    });
    let (code, out, err) = run_with_stdin(
        env!("CARGO_BIN_EXE_relais"),
        &["pose", "solve", "-"],
        input.to_string().as_bytes(),
    );
    assert_eq!(code, Some(0), "{err}");
    let cli: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(cli["R"], v["R"]);
    assert_eq!(cli["t"], v["t"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_saved_pose_is_the_init_json_that_run_starts_from() {
    let (dir, truth) = facade("save");
    std::fs::remove_file(dir.join("init.json")).unwrap();
    let session = Session::open(&dir, None).unwrap();
    let StartPose::Front(front, why) = &session.start else {
        panic!("no init.json, yet the start is {:?}", session.start);
    };
    assert!(why.contains("no init.json"), "{why}");
    // The front pose shows the model: most vertices in front of the camera, in the image.
    let seen = session
        .vertices
        .iter()
        .filter_map(|v| session.camera.project(&(front.r_cw * v + front.t_cw)).ok())
        .filter(|p| session.camera.contains(p))
        .count();
    assert!(
        2 * seen > session.vertices.len(),
        "{seen} of {} vertices seen",
        session.vertices.len()
    );
    let (points3d, points2d) = clicks(&session, &truth, 0.5, 11);
    let (_, solved) = post(
        &session,
        "/api/solve",
        &json!({"points2d": points2d, "points3d": points3d}),
    );
    let (status, saved) = post(
        &session,
        "/api/save",
        &json!({"R": solved["R"], "t": solved["t"]}),
    );
    assert_eq!(status, 200, "{saved}");
    assert_eq!(
        Path::new(saved["path"].as_str().unwrap()),
        dir.join("init.json")
    );
    let rec = recording::load(&dir).unwrap();
    let (deg, m) = pose_errors(&rec.init, &pose_of(&solved));
    assert!(
        deg < 1e-9 && m < 1e-9,
        "init.json read back {deg}° / {m} m off"
    );
    let run = recording::run(&rec, Settings::default(), SupervisorConfig::default()).unwrap();
    let first = run.records[0]
        .output
        .pose
        .expect("a pose on the first frame");
    let (deg, m) = pose_errors(&first, &truth);
    assert!(
        deg < 0.5 && m < 0.1,
        "run's first pose {deg}° / {m} m from the truth"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn refinement_by_the_edges_brings_a_rough_alignment_onto_the_facade() {
    let (dir, truth) = facade("refine");
    let session = Session::open(&dir, None).unwrap();
    assert_eq!(session.refine_kind(), Some("edges"));
    // A hand alignment: 1° and 10 cm off.
    let nudge = Rotation3::from_euler_angles(0.6f64.to_radians(), -0.8f64.to_radians(), 0.0);
    let rough = Pose::new(
        nudge * truth.r_cw,
        truth.t_cw + Vector3::new(0.08, -0.05, 0.03),
    );
    let (before, _) = pose_errors(&rough, &truth);
    let (status, v) = post(&session, "/api/refine", &relais::align::pose_json(&rough));
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["method"], "edges");
    let refined = pose_of(&v);
    let (after, m) = pose_errors(&refined, &truth);
    let (px_before, px_after) = (
        corner_px(&session, &rough, &truth),
        corner_px(&session, &refined, &truth),
    );
    eprintln!(
        "refine by edges: {before:.2}° / {px_before:.1} px before, {after:.3}° / {:.1} mm / {px_after:.2} px after",
        m * 1e3
    );
    assert!(
        after < 0.3 * before && px_after < 0.3 * px_before,
        "{before:.2}° / {px_before:.1} px before, {after:.2}° / {m:.3} m / {px_after:.2} px after"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn cube() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real/visp-cube");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("SKIPPED: {} is absent (the shared real data)", p.display());
        None
    }
}

#[test]
fn the_real_cube_is_refined_by_its_edges_near_visp() {
    let Some(cube) = cube() else { return };
    let dir = scratch("cube");
    for f in ["camera.json", "model.cao"] {
        std::fs::copy(cube.join(f), dir.join(f)).unwrap();
    }
    std::fs::write(
        dir.join("frames.csv"),
        format!("file,t\n{},0\n", cube.join("frames/0000.png").display()),
    )
    .unwrap();
    let session = Session::open(&dir, None).unwrap();
    assert_eq!((session.vertices.len(), session.edges.len()), (8, 12));
    // ViSP's edges + KLT (fixtures/edges/oracle.py): row 0 is the tutorial's starting pose
    // (approximate, 3.8 px off the cube's edges at the corners); row 1 its first tracked
    // pose, the camera having barely moved.
    let oracle = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/edges/visp-cube-edges-klt.csv"),
    )
    .unwrap();
    let (start, tracked) = (visp_pose(&oracle, 0), visp_pose(&oracle, 1));
    let nudge = Rotation3::from_euler_angles(1.5f64.to_radians(), 0.0, -1.0f64.to_radians());
    let rough = Pose::new(
        nudge * start.r_cw,
        start.t_cw + Vector3::new(0.004, 0.003, 0.0),
    );
    let (status, v) = post(&session, "/api/refine", &relais::align::pose_json(&rough));
    assert_eq!(status, 200, "{v}");
    let refined = pose_of(&v);
    let (before, after) = (
        corner_px(&session, &rough, &tracked),
        corner_px(&session, &refined, &tracked),
    );
    let given = corner_px(&session, &start, &tracked);
    eprintln!("cube corners from ViSP's frame 1: {before:.1} px rough, {after:.2} px refined, {given:.2} px at ViSP's start");
    assert!(
        after < 2.5 && after < given,
        "cube corners from ViSP's first tracked pose: {before:.1} px rough, {after:.1} px refined, {given:.1} px at ViSP's start"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The largest distance between the model's vertices projected by `a` and by `b`, px.
/// The largest distance between the model's vertices projected by `a` and by `b`, over
/// those `b` puts in the image, px.
fn corner_px(session: &Session, a: &Pose, b: &Pose) -> f64 {
    session
        .vertices
        .iter()
        .filter_map(|v| {
            let pb = session.camera.project(&(b.r_cw * v + b.t_cw)).ok()?;
            if !session.camera.contains(&pb) {
                return None;
            }
            let pa = session.camera.project(&(a.r_cw * v + a.t_cw)).ok()?;
            Some((pa - pb).norm())
        })
        .fold(0.0, f64::max)
}

/// Row `k` of the ViSP oracle CSV: `frame,` then R_CW's nine entries by rows and t.
fn visp_pose(csv: &str, k: usize) -> Pose {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<f64> = csv
        .lines()
        .nth(1 + k)
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    let col = |name: &str| {
        row[header
            .iter()
            .position(|h| h.trim() == name)
            .unwrap_or_else(|| panic!("{name} in {header:?}"))]
    };
    let r = Matrix3::from_fn(|i, j| col(&format!("r{i}{j}")));
    let t = Vector3::new(col("tx"), col("ty"), col("tz"));
    Pose::new(Rotation3::from_matrix_unchecked(r), t)
}

/// One raw HTTP/1.1 exchange: status and body.
fn http(addr: SocketAddr, request: &[u8]) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    let _ = s.write_all(request);
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map_or(String::new(), |(_, b)| b.to_string());
    (status, body)
}

fn request(method: &str, path: &str, body: &[u8]) -> Vec<u8> {
    let mut r = format!("{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: {}\r\n\r\n", body.len()).into_bytes();
    r.extend_from_slice(body);
    r
}

#[test]
fn bad_requests_get_a_4xx_and_the_server_goes_on() {
    let (dir, _) = facade("bad");
    let session = Session::open(&dir, None).unwrap();
    let (server, addr) = align::bind(0).unwrap();
    assert!(addr.ip().is_loopback(), "{addr}");
    std::thread::scope(|scope| {
        scope.spawn(|| align::serve(&server, &session));
        let cases: Vec<(Vec<u8>, u16)> = vec![
            (
                request("POST", "/api/solve", b"{\"points2d\": [[1, 2]"),
                400,
            ),
            (request("POST", "/api/solve", b"[1, 2, 3]"), 400),
            (
                request(
                    "POST",
                    "/api/solve",
                    br#"{"points2d": [[1, 2]], "points3d": [[0, 0, 1]]}"#,
                ),
                422,
            ),
            (
                request(
                    "POST",
                    "/api/solve",
                    br#"{"points2d": [[1, 2]], "points3d": [[0, 0, 1]], "K": [1, 1, 0, 0]}"#,
                ),
                400,
            ),
            (
                request(
                    "POST",
                    "/api/save",
                    br#"{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]], "t": [0, 0, 0]}"#,
                ),
                422,
            ),
            (request("POST", "/api/refine", br#"{"R": "up"}"#), 422),
            (request("GET", "/api/solve", b""), 405),
            (request("DELETE", "/", b""), 405),
            (request("GET", "/etc/passwd", b""), 404),
            (request("GET", "/../camera.json", b""), 404),
            (
                request(
                    "POST",
                    "/api/solve",
                    &vec![b' '; align::MAX_BODY_BYTES + 10],
                ),
                413,
            ),
        ];
        for (req, want) in &cases {
            let (status, body) = http(addr, req);
            assert_eq!(
                status,
                *want,
                "{}: {body}",
                String::from_utf8_lossy(&req[..req.len().min(80)])
            );
            if *want != 413 {
                let v: Value =
                    serde_json::from_str(&body).unwrap_or_else(|e| panic!("{e}: {body}"));
                assert!(v["error"].as_str().is_some_and(|m| !m.is_empty()), "{body}");
            }
        }
        // Not HTTP at all, then a client that hangs up mid-request.
        let _ = http(addr, b"\x00\x01garbage\r\n\r\n");
        drop(TcpStream::connect(addr).unwrap());
        let (status, body) = http(addr, &request("GET", "/api/model", b""));
        assert_eq!(status, 200, "{body}");
        assert!(serde_json::from_str::<Value>(&body).is_ok());
        server.unblock();
    });
    let _ = std::fs::remove_dir_all(&dir);
}
