//! Line and plane recovery with 0–70 % outliers, determinism, the iteration formula and
//! input validation.

use proptest::prelude::*;
use rand_core::RngCore;
use relais_ransac::{
    ransac, required_iterations, Config, Error, Estimator, LineEstimator, PlaneEstimator, Scoring,
    SplitMix64, StopReason,
};

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

/// Points on the line through `(0, c)` with slope `m`, ±`noise`, and a fraction of
/// uniform outliers; returns the points and which are inliers.
fn line_data(seed: u64, n: usize, outlier_ratio: f64, noise: f64) -> (Vec<[f64; 2]>, Vec<bool>) {
    let mut rng = SplitMix64::new(seed);
    let (m, c) = (uniform(&mut rng, -2.0, 2.0), uniform(&mut rng, -5.0, 5.0));
    let n_out = (n as f64 * outlier_ratio).round() as usize;
    let mut pts = Vec::new();
    let mut truth = Vec::new();
    for i in 0..n {
        if i < n_out {
            pts.push([
                uniform(&mut rng, -20.0, 20.0),
                uniform(&mut rng, -60.0, 60.0),
            ]);
            truth.push(false);
        } else {
            let x = uniform(&mut rng, -20.0, 20.0);
            // Offset along the normal, so `noise` is the orthogonal error bound.
            let e = uniform(&mut rng, -noise, noise);
            let norm = (1.0 + m * m).sqrt();
            pts.push([x - e * m / norm, m * x + c + e / norm]);
            truth.push(true);
        }
    }
    (pts, truth)
}

#[test]
fn line_with_0_to_70_percent_outliers() {
    for (case, ratio) in [0.0, 0.1, 0.3, 0.5, 0.7].into_iter().enumerate() {
        for seed in 0..20u64 {
            let (pts, truth) = line_data(seed * 31 + case as u64, 200, ratio, 0.05);
            let mut mask = vec![false; pts.len()];
            let config = Config::new(0.1).with_max_iterations(5000);
            let est = ransac(
                &LineEstimator::new(&pts),
                &config,
                &mut SplitMix64::new(seed),
                &mut mask,
            )
            .unwrap()
            .unwrap();
            // Every true inlier is within the threshold of the true line; random outliers
            // may fall near it too, so count misses and false alarms separately.
            let missed = truth.iter().zip(&mask).filter(|(t, m)| **t && !**m).count();
            let true_inliers = truth.iter().filter(|t| **t).count();
            assert!(
                missed * 50 <= true_inliers,
                "ratio {ratio} seed {seed}: missed {missed} of {true_inliers}"
            );
            assert_eq!(est.inlier_count, mask.iter().filter(|m| **m).count());
            assert_eq!(
                est.stop,
                StopReason::Confidence,
                "ratio {ratio} seed {seed}"
            );
        }
    }
}

#[test]
fn plane_with_0_to_70_percent_outliers() {
    for ratio in [0.0, 0.3, 0.5, 0.7] {
        for seed in 0..20u64 {
            let mut rng = SplitMix64::new(1000 + seed);
            // A façade-like plane: normal roughly horizontal.
            let normal = nalgebra::Vector3::new(
                uniform(&mut rng, -1.0, 1.0),
                uniform(&mut rng, -1.0, 1.0),
                0.2,
            )
            .normalize();
            let d = uniform(&mut rng, -30.0, 30.0);
            let (u, v) = {
                let a = normal.cross(&nalgebra::Vector3::z()).normalize();
                (a, normal.cross(&a))
            };
            let n_out = (300.0 * ratio) as usize;
            let pts: Vec<[f64; 3]> = (0..300)
                .map(|i| {
                    if i < n_out {
                        [
                            uniform(&mut rng, -40.0, 40.0),
                            uniform(&mut rng, -40.0, 40.0),
                            uniform(&mut rng, -40.0, 40.0),
                        ]
                    } else {
                        let p = -normal * d
                            + u * uniform(&mut rng, -15.0, 15.0)
                            + v * uniform(&mut rng, -10.0, 10.0)
                            + normal * uniform(&mut rng, -0.02, 0.02);
                        [p.x, p.y, p.z]
                    }
                })
                .collect();
            let mut mask = vec![false; pts.len()];
            let est = ransac(
                &PlaneEstimator::new(&pts),
                &Config::new(0.05),
                &mut SplitMix64::new(seed),
                &mut mask,
            )
            .unwrap()
            .unwrap();
            let angle = est
                .model
                .normal
                .dot(&normal)
                .abs()
                .min(1.0)
                .acos()
                .to_degrees();
            assert!(
                angle < 0.5,
                "ratio {ratio} seed {seed}: normal off by {angle}°"
            );
            assert!((est.model.d.abs() - d.abs()).abs() < 0.05);
            assert!(est.inlier_count >= 300 - n_out - 3);
        }
    }
}

#[test]
fn same_seed_same_result_other_seed_other_samples() {
    let (pts, _) = line_data(5, 150, 0.6, 0.05);
    let run = |seed| {
        let mut mask = vec![false; pts.len()];
        let config = Config::new(0.1).with_local_optimisation(false);
        let e = ransac(
            &LineEstimator::new(&pts),
            &config,
            &mut SplitMix64::new(seed),
            &mut mask,
        )
        .unwrap()
        .unwrap();
        (e, mask)
    };
    assert_eq!(run(42), run(42));
    // Different seeds draw different samples: without local optimisation the best
    // minimal-sample models differ.
    let models: Vec<_> = (0..10).map(|s| run(s).0.model).collect();
    assert!(models.iter().any(|m| *m != models[0]), "{models:?}");
}

#[test]
fn iteration_formula() {
    // ⌈ln(0.01) / ln(1 − 0.5²)⌉ = ⌈16.008⌉.
    assert_eq!(required_iterations(0.5, 2, 0.99), 17);
    // ⌈ln(0.01) / ln(1 − 0.3⁴)⌉ = ⌈566.4⌉.
    assert_eq!(required_iterations(0.3, 4, 0.99), 567);
    // ⌈ln(0.001) / ln(1 − 0.8³)⌉ = ⌈9.66⌉.
    assert_eq!(required_iterations(0.8, 3, 0.999), 10);
    assert_eq!(required_iterations(1.0, 4, 0.99), 1);
    assert_eq!(required_iterations(0.0, 4, 0.99), usize::MAX);
    assert_eq!(required_iterations(1e-300, 16, 0.99), usize::MAX);
    assert_eq!(required_iterations(f64::NAN, 3, 0.99), usize::MAX);
}

#[test]
fn stops_at_the_cap_when_the_consensus_is_too_small() {
    let (pts, _) = line_data(9, 100, 0.9, 0.05);
    let mut mask = vec![false; pts.len()];
    let config = Config::new(0.1).with_max_iterations(30);
    let est = ransac(
        &LineEstimator::new(&pts),
        &config,
        &mut SplitMix64::new(1),
        &mut mask,
    )
    .unwrap()
    .unwrap();
    assert_eq!(est.iterations, 30);
    assert_eq!(est.stop, StopReason::MaxIterations);
}

#[test]
fn degenerate_samples_are_rejected_not_fitted() {
    // All points on one line: every plane sample is collinear.
    let pts: Vec<[f64; 3]> = (0..20)
        .map(|i| [f64::from(i), 2.0 * f64::from(i), 0.5])
        .collect();
    let mut mask = vec![true; pts.len()];
    let config = Config::new(0.1).with_max_iterations(50);
    let out = ransac(
        &PlaneEstimator::new(&pts),
        &config,
        &mut SplitMix64::new(3),
        &mut mask,
    )
    .unwrap();
    assert!(out.is_none());
    assert!(mask.iter().all(|m| !m));
}

#[test]
fn bad_inputs_are_errors() {
    let pts = [[0.0, 0.0]];
    let mut mask = [false; 1];
    let mut rng = SplitMix64::new(0);
    assert_eq!(
        ransac(
            &LineEstimator::new(&pts),
            &Config::new(1.0),
            &mut rng,
            &mut mask
        ),
        Err(Error::TooFewData { needed: 2, got: 1 })
    );
    let pts = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
    assert_eq!(
        ransac(
            &LineEstimator::new(&pts),
            &Config::new(1.0),
            &mut rng,
            &mut mask
        ),
        Err(Error::MaskTooShort { needed: 3, got: 1 })
    );
    let mut mask = [false; 3];
    for bad in [
        Config::new(0.0),
        Config::new(f64::NAN),
        Config::new(1.0).with_confidence(1.0),
        Config::new(1.0).with_max_iterations(0),
        Config::new(1.0)
            .with_min_iterations(5)
            .with_max_iterations(4),
    ] {
        assert_eq!(
            ransac(&LineEstimator::new(&pts), &bad, &mut rng, &mut mask),
            Err(Error::InvalidConfig)
        );
    }
}

#[test]
fn ransac_and_msac_scoring_both_find_the_line() {
    let (pts, _) = line_data(77, 120, 0.4, 0.02);
    for scoring in [Scoring::Ransac, Scoring::Msac] {
        for lo in [false, true] {
            let mut mask = vec![false; pts.len()];
            let config = Config::new(0.05)
                .with_scoring(scoring)
                .with_local_optimisation(lo);
            let est = ransac(
                &LineEstimator::new(&pts),
                &config,
                &mut SplitMix64::new(2),
                &mut mask,
            )
            .unwrap()
            .unwrap();
            assert!(
                est.inlier_count >= 70,
                "{scoring:?} lo={lo}: {}",
                est.inlier_count
            );
        }
    }
}

proptest! {
    #[test]
    fn noise_free_line_is_exact(seed in 0u64..10_000, ratio in 0.0f64..0.6) {
        let (pts, truth) = line_data(seed, 80, ratio, 0.0);
        let mut mask = vec![false; pts.len()];
        let est = ransac(&LineEstimator::new(&pts), &Config::new(1e-6), &mut SplitMix64::new(seed), &mut mask)
            .unwrap()
            .unwrap();
        for (p, t) in pts.iter().zip(&truth) {
            if *t {
                prop_assert!(est.model.signed_distance(p).abs() < 1e-9);
            }
        }
        prop_assert!(truth.iter().zip(&mask).all(|(t, m)| !*t || *m));
    }

    #[test]
    fn mask_matches_count_and_never_panics_on_arbitrary_points(
        pts in prop::collection::vec(prop::array::uniform2(prop::num::f64::ANY), 0..40),
        threshold in 1e-6f64..10.0,
        seed in any::<u64>(),
    ) {
        let mut mask = vec![false; pts.len()];
        let est = LineEstimator::new(&pts);
        match ransac(&est, &Config::new(threshold).with_max_iterations(200), &mut SplitMix64::new(seed), &mut mask) {
            Ok(Some(e)) => {
                prop_assert_eq!(e.inlier_count, mask.iter().filter(|m| **m).count());
                prop_assert!(e.inlier_count >= 2);
                prop_assert!(e.model.normal.iter().all(|v| v.is_finite()));
            }
            Ok(None) => prop_assert!(mask.iter().all(|m| !m)),
            Err(e) => prop_assert_eq!(e, Error::TooFewData { needed: 2, got: pts.len() }),
        }
        prop_assert!(est.len() == pts.len());
    }
}
