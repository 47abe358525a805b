//! Arbitrary text as a ViSP `.cao` model (with a resolver that gives the same text for
//! any `load`): a model or a typed error, never a panic; a model's wireframe is built,
//! and every segment's visibility asked from a point of the input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_edges::{CaoModel, Wireframe};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = CaoModel::<64, 64, 64, 256>::parse_with(text, &mut |_| Some(text)) else {
        return;
    };
    assert!(model.points.iter().flatten().all(|v| v.is_finite()));
    if let Ok(w) = Wireframe::<256, 64, 512>::from_cao(&model) {
        let eye = model.points.first().copied().unwrap_or([0.0; 3]);
        let from = [eye[0] + 1.0, eye[1] - 2.0, eye[2] + 3.0];
        for s in &w.segments {
            let _ = w.visible(s, &from);
            let _ = w.hidden(s, &s.a, &from, 0.002);
        }
    }
});
