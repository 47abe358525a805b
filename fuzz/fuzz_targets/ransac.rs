//! Arbitrary points, thresholds and configurations into RANSAC: no panic, a consistent
//! mask, finite models.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use relais_ransac::{ransac, Config, LineEstimator, PlaneEstimator, Scoring, SplitMix64};

fuzz_target!(|data: &[u8]| {
    if data.len() < 10 {
        return;
    }
    let (head, body) = data.split_at(10);
    let threshold = f64::from(head[0]) / 16.0;
    let config = Config::new(threshold)
        .with_max_iterations(usize::from(head[1]) * 4)
        .with_min_iterations(usize::from(head[2] % 8))
        .with_confidence(f64::from(head[3]) / 256.0)
        .with_scoring(if head[4] & 1 == 0 {
            Scoring::Msac
        } else {
            Scoring::Ransac
        })
        .with_local_optimisation(head[4] & 2 == 0);
    let seed = u64::from_le_bytes([head[5], head[6], head[7], head[8], head[9], 0, 0, 0]);

    let n2 = (body.len() / 16).min(64);
    let line: [[f64; 2]; 64] = core::array::from_fn(|i| {
        let f = floats::<2>(body.get(16 * i..).unwrap_or(&[]));
        [f[0], f[1]]
    });
    let mut mask = [false; 64];
    if let Ok(Some(e)) = ransac(
        &LineEstimator::new(&line[..n2]),
        &config,
        &mut SplitMix64::new(seed),
        &mut mask,
    ) {
        assert_eq!(e.inlier_count, mask[..n2].iter().filter(|m| **m).count());
        assert!(all_finite(&e.model.normal));
    }

    let n3 = (body.len() / 24).min(64);
    let plane: [[f64; 3]; 64] = core::array::from_fn(|i| {
        let f = floats::<3>(body.get(24 * i..).unwrap_or(&[]));
        [f[0], f[1], f[2]]
    });
    if let Ok(Some(e)) = ransac(
        &PlaneEstimator::new(&plane[..n3]),
        &config,
        &mut SplitMix64::new(seed),
        &mut mask,
    ) {
        assert_eq!(e.inlier_count, mask[..n3].iter().filter(|m| **m).count());
        assert!(all_finite(e.model.normal.as_slice()));
    }
});
