//! Arbitrary bytes into the readers of the files a user writes (docs/recording.md):
//! `camera.json`, a pose, `model.json`, a ViSP `.cao` wireframe and an image (PNG, JPEG,
//! PGM): a value or an error naming the field, never a panic; nothing non-finite in a
//! value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais::files::{cao, parse_camera, parse_pose};
use relais_features::io::decode_image;
use relais_localizer::model_file::ModelFile;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let text = String::from_utf8_lossy(rest);
    match selector % 5 {
        0 => {
            if let Ok(c) = parse_camera(&text) {
                let k = c.intrinsics();
                assert!(k.fx.is_finite() && k.fy.is_finite() && c.width() > 0);
            }
        }
        1 => {
            if let Ok(p) = parse_pose(&text) {
                assert!(p
                    .t_cw
                    .iter()
                    .chain(p.r_cw.matrix().iter())
                    .all(|v| v.is_finite()));
                assert!((p.r_cw.matrix().determinant() - 1.0).abs() < 1e-6);
            }
        }
        2 => {
            if let Ok(m) = ModelFile::parse(&text) {
                let _ = m.locate_model();
                let _ = m.model_points();
                assert!(!m.points.is_empty());
            }
        }
        3 => {
            // Loads resolve beside a folder that does not exist: they fail, quickly.
            if let Ok(w) = cao::parse(&text, Path::new("/nonexistent-relais-fuzz/model.cao")) {
                assert!(w.points.iter().flatten().all(|v| v.is_finite()));
            }
        }
        _ => {
            if let Ok(img) = decode_image(rest) {
                assert_eq!(img.pixels.len(), img.width * img.height);
            }
        }
    }
});
