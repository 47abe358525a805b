//! Homography: noise-free exactness, robustness to outliers, degeneracy.

use nalgebra::{Matrix3, Vector2};
use proptest::prelude::*;
use relais_features::{estimate_homography, homography_dlt, HomographyError};
use relais_ransac::SplitMix64;
use relais_test_support::Rng;

fn random_h(rng: &mut Rng) -> Matrix3<f64> {
    // Rotation, scale, shear, translation and a mild perspective, as between two views of
    // a façade.
    let (s, c) = rng.uniform(-3.1, 3.1).sin_cos();
    let k = rng.uniform(0.6, 1.6);
    Matrix3::new(
        k * c + rng.uniform(-0.1, 0.1),
        -k * s,
        rng.uniform(-50.0, 50.0),
        k * s,
        k * c + rng.uniform(-0.1, 0.1),
        rng.uniform(-50.0, 50.0),
        rng.uniform(-4e-4, 4e-4),
        rng.uniform(-4e-4, 4e-4),
        1.0,
    )
}

fn map(h: &Matrix3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let q = h * nalgebra::Vector3::new(p.x, p.y, 1.0);
    Vector2::new(q.x / q.z, q.y / q.z)
}

fn same(h: &Matrix3<f64>, g: &Matrix3<f64>) -> f64 {
    let (h, g) = (h / h.norm(), g / g.norm());
    (h - g).norm().min((h + g).norm())
}

proptest! {
    #[test]
    fn dlt_is_exact_on_noise_free_data(seed in any::<u64>(), n in 4usize..60) {
        let mut rng = Rng::new(seed);
        let h = random_h(&mut rng);
        let a: Vec<_> = (0..n).map(|_| Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0))).collect();
        let b: Vec<_> = a.iter().map(|p| map(&h, p)).collect();
        // Four points close to a line leave H ill-determined for any method: the test
        // needs one well-spread quadruple (every triangle of the first four points with a
        // sine above 0.15: at 0.05 the minimal case loses digits to 2e-9).
        let spread = |p: &Vector2<f64>, q: &Vector2<f64>, r: &Vector2<f64>| {
            let (u, v) = (q - p, r - p);
            (u.x * v.y - u.y * v.x).abs() / (u.norm() * v.norm())
        };
        let tri = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)];
        prop_assume!(tri.iter().all(|&(i, j, k)| spread(&a[i], &a[j], &a[k]) > 0.15));
        match homography_dlt(&a, &b) {
            Ok(found) => prop_assert!(same(&found.0, &h) < 1e-9, "{}", same(&found.0, &h)),
            // Four random points may be nearly collinear.
            Err(e) => prop_assert_eq!(e, HomographyError::Degenerate),
        }
    }
}

#[test]
fn ransac_recovers_h_with_30_percent_outliers() {
    let mut rng = Rng::new(5);
    for trial in 0..20 {
        let h = random_h(&mut rng);
        let n = 500;
        let a: Vec<_> = (0..n)
            .map(|_| Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0)))
            .collect();
        let mut outlier = vec![false; n];
        let b: Vec<_> = a
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i % 10 < 3 {
                    outlier[i] = true;
                    Vector2::new(rng.uniform(0.0, 768.0), rng.uniform(0.0, 576.0))
                } else {
                    map(&h, p) + Vector2::new(rng.gaussian(0.5), rng.gaussian(0.5))
                }
            })
            .collect();
        let mut mask = vec![false; n];
        let est = estimate_homography(&a, &b, 3.0, 1000, &mut SplitMix64::new(trial), &mut mask)
            .unwrap()
            .unwrap();
        let missed = (0..n).filter(|&i| !outlier[i] && !mask[i]).count();
        assert!(missed < 10, "trial {trial}: missed {missed} inliers");
        // Symmetric error of 0.5 px noise seen through H and H⁻¹ (scales 0.6–1.6): the
        // backward half grows by up to 1/0.6, a median up to about 1.2 px.
        assert!(
            est.median_error_px < 1.5,
            "trial {trial}: median {}",
            est.median_error_px
        );
        let worst = a
            .iter()
            .map(|p| (est.h.apply(p).unwrap() - map(&h, p)).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1.0, "trial {trial}: worst mapping error {worst} px");
    }
}

#[test]
fn degenerate_matches_are_errors() {
    let line: Vec<_> = (0..8)
        .map(|i| Vector2::new(f64::from(i), 2.0 * f64::from(i)))
        .collect();
    assert_eq!(
        homography_dlt(&line, &line),
        Err(HomographyError::Degenerate)
    );
    assert_eq!(
        homography_dlt(&line[..3], &line[..3]),
        Err(HomographyError::TooFewMatches { got: 3 })
    );
    let mut nan = line.clone();
    nan[1].x = f64::NAN;
    assert_eq!(homography_dlt(&nan, &line), Err(HomographyError::NonFinite));
    let mut mask = vec![false; 8];
    let r =
        estimate_homography(&line, &line, 2.0, 100, &mut SplitMix64::new(1), &mut mask).unwrap();
    assert!(r.is_none());
}
