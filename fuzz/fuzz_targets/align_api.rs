//! Arbitrary requests into `relais align`'s API (`relais::align::handle`): every answer is
//! a status below 500 but for a failed write, with a JSON body that has no NaN; never a
//! panic. The session is a cube wireframe seen by a 64 × 48 camera.
#![no_main]

#[path = "json.rs"]
mod json;

use json::no_nan;
use libfuzzer_sys::fuzz_target;
use relais::align::{handle, Session};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_features::io::GrayImage;
use relais_localizer::model_file::ModelFile;
use serde_json::Value;
use std::sync::OnceLock;

const PATHS: [&str; 8] = [
    "/",
    "/api/frame",
    "/api/model",
    "/api/solve",
    "/api/refine",
    "/api/save",
    "/api/solve?x=1",
    "/nowhere",
];

fn session() -> &'static Session {
    static SESSION: OnceLock<Session> = OnceLock::new();
    SESSION.get_or_init(|| {
        let dir = std::env::temp_dir().join("relais-fuzz-align");
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        let camera = Camera::new(
            Intrinsics::new(60.0, 60.0, 31.5, 23.5, 0.0).expect("intrinsics"),
            Distortion::new(0.0, 0.0, 0.0, 0.0, 0.0).expect("no distortion"),
            64,
            48,
        )
        .expect("camera");
        let c = |x: f64, y: f64, z: f64| [x, y, z];
        let p = [
            c(0., 0., 0.), c(1., 0., 0.), c(1., 1., 0.), c(0., 1., 0.),
            c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.),
        ];
        let faces = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]];
        let model = ModelFile {
            faces: faces.iter().map(|f| f.iter().map(|&i| p[i]).collect()).collect(),
            ..ModelFile::default()
        };
        let pixels = (0..64 * 48).map(|i| ((i % 64) * 4) as u8).collect();
        let frame = GrayImage { pixels, width: 64, height: 48 };
        Session::from_parts(&dir, camera, model, dir.join("frame.png"), frame, None)
            .expect("the cube session")
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&selector, body)) = data.split_first() else {
        return;
    };
    let method = if selector & 0x80 != 0 { "GET" } else { "POST" };
    let path = PATHS[usize::from(selector) % PATHS.len()];
    let reply = handle(session(), method, path, body);
    assert!(reply.status < 500 || path == "/api/save", "{} on {method} {path}", reply.status);
    if reply.content_type == "application/json" {
        let v: Value = serde_json::from_slice(&reply.body).expect("a JSON answer");
        assert!(no_nan(&v), "{v}");
    }
});
