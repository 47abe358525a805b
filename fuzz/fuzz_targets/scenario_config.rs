//! Arbitrary text as a scenario configuration file (`sim generate --config`) over the
//! default scenario, and as a GPS error trace: a typed error or a value, never a panic.
//! A configuration that parses builds its scene only when its walls are small (the
//! textures of a large valid building take seconds, not a fuzzing step).
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_sim::{scenario_from_config, GpsTrace, Scenario};
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    if which % 2 == 0 {
        if let Ok(t) = GpsTrace::parse(text) {
            let e = t.at(1.5);
            assert!(e.iter().all(|v| v.is_finite()));
        }
        return;
    }
    static BASE: OnceLock<Scenario> = OnceLock::new();
    let base = BASE.get_or_init(|| Scenario::default_with(1, 2.0).expect("the default scenario"));
    let Ok(s) = scenario_from_config(base, text) else {
        return;
    };
    let small = s.building.as_ref().is_none_or(|b| {
        b.facades.len() <= 3
            && b.facades.iter().all(|f| {
                let (dx, dy) = (f.to[0] - f.from[0], f.to[1] - f.from[1]);
                dx.hypot(dy) * f.height <= 200.0
            })
    });
    if small && s.camera.size[0] * s.camera.size[1] <= 320 * 240 {
        let _ = s.scene();
    }
});
