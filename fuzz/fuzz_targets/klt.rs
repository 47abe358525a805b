//! Arbitrary small image pairs, points, hints and settings into the pyramid builder and
//! the tracker: no panic, and a tracked point always has finite coordinates inside the
//! image and a finite residual.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use relais_features::ImageView;
use relais_klt::{track, KltConfig, Motion, Pyramid, Status, Track};

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let (head, rest) = data.split_at(8);
    let w = usize::from(head[0] % 48) + 1;
    let h = usize::from(head[1] % 48) + 1;
    let levels = usize::from(head[2] % 5);
    let n = w * h;
    if rest.len() < 2 * n {
        return;
    }
    let (a, rest) = rest.split_at(n);
    let (b, rest) = rest.split_at(n);
    let mut config = KltConfig::default();
    config.window = usize::from(head[3] % 35);
    config.photometric = head[4] & 1 == 1;
    if head[4] & 2 == 2 {
        config.motion = Motion::Affine;
    }
    if head[4] & 4 == 4 {
        config.fb_threshold = Some(f32::from(head[5]) / 16.0);
    }
    config.max_iterations = u32::from(head[6] % 40);
    let (Ok(va), Ok(vb)) = (ImageView::new(a, w, h, w), ImageView::new(b, w, h, w)) else {
        return;
    };
    let Ok(len) = Pyramid::buffer_len(w, h, levels) else {
        return;
    };
    let (mut ba, mut bb) = (vec![0.0f32; len], vec![0.0f32; len]);
    let (Ok(pa), Ok(pb)) = (
        Pyramid::build(&va, levels, &mut ba),
        Pyramid::build(&vb, levels, &mut bb),
    ) else {
        return;
    };
    let coords = floats::<16>(rest);
    let pts: Vec<[f32; 2]> = coords
        .chunks_exact(2)
        .take(8)
        .map(|c| [c[0] as f32, c[1] as f32])
        .collect();
    let hints: Vec<[f32; 2]> = pts.iter().map(|p| [p[0] + 1.5, p[1] - 0.5]).collect();
    let mut out = vec![Track::default(); pts.len()];
    let use_hints = head[7] & 1 == 1;
    let result = track(
        &pa,
        &pb,
        &pts,
        use_hints.then_some(&hints[..]),
        &config,
        &mut out,
    );
    if result.is_ok() {
        for t in &out {
            if t.status == Status::Tracked {
                assert!(
                    all_finite(&[f64::from(t.x), f64::from(t.y)])
                        && t.error.is_some_and(f32::is_finite),
                    "{t:?}"
                );
                assert!(t.x >= 0.0 && t.y >= 0.0 && t.x <= (w - 1) as f32 && t.y <= (h - 1) as f32);
            }
        }
    }
});
