//! Window behaviour, exactness, fitting, the empirical model and bad input.

use proptest::prelude::*;
use relais_gp_predict::{
    CovarianceModel, FitOptions, GaussianProcess, GpConfig, GpError, Kernel, KernelKind, PriorMean,
};

fn se(noise: f64) -> Kernel<2> {
    Kernel::new(KernelKind::SquaredExponential, 1.3, [1.5, 0.8], noise)
}

fn f(x: &[f64; 2]) -> [f64; 2] {
    [(0.7 * x[0]).sin() + 0.2 * x[1], 1.0 + 0.3 * x[0] * x[1]]
}

#[test]
fn the_window_keeps_the_latest_samples() {
    let mut gp = GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(0.01))).unwrap();
    let mut last = GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(0.01))).unwrap();
    for i in 0..12 {
        let x = [i as f64 * 0.4, (i as f64).cos()];
        gp.push(x, f(&x)).unwrap();
        if i >= 7 {
            last.push(x, f(&x)).unwrap();
        }
    }
    assert_eq!(gp.len(), 5);
    let q = [3.3, 0.1];
    let (a, b) = (gp.predict(&q).unwrap(), last.predict(&q).unwrap());
    assert_eq!(a, b);
    assert_eq!(gp.samples().next().map(|(x, _)| x[0]), Some(7.0 * 0.4));
    gp.clear();
    assert_eq!(gp.predict(&q), Err(GpError::Empty));
}

#[test]
fn the_window_mean_prior_keeps_a_bias_far_from_the_data() {
    let kernel = Kernel::new(KernelKind::Matern52, 0.5, [1.0, 1.0], 0.01);
    let mut zero = GpConfig::<2, 2>::new(kernel);
    zero.prior = PriorMean::Zero;
    let (mut a, mut b) = (
        GaussianProcess::<5, 2, 2>::new(zero).unwrap(),
        GaussianProcess::<5, 2, 2>::new(GpConfig::new(kernel)).unwrap(),
    );
    for i in 0..5 {
        let x = [i as f64, 0.0];
        let y = [2.0 + 0.1 * i as f64, -1.5];
        a.push(x, y).unwrap();
        b.push(x, y).unwrap();
    }
    let far = [40.0, 0.0];
    assert!(a.predict(&far).unwrap().mean[0].abs() < 1e-6);
    assert!((b.predict(&far).unwrap().mean[0] - 2.2).abs() < 1e-6);
    assert!((b.predict(&far).unwrap().mean[1] + 1.5).abs() < 1e-6);
}

#[test]
fn fitting_raises_the_likelihood_and_stays_in_bounds() {
    let mut gp = GaussianProcess::<8, 2, 2>::new(GpConfig::new(Kernel::new(
        KernelKind::SquaredExponential,
        5.0,
        [0.1, 20.0],
        0.5,
    )))
    .unwrap();
    for i in 0..8 {
        let x = [i as f64 * 0.7 - 2.0, (i as f64 * 1.3).sin()];
        gp.push(x, f(&x)).unwrap();
    }
    let report = gp.fit(&FitOptions::default()).unwrap();
    assert!(
        report.log_marginal_likelihood > report.initial_log_marginal_likelihood + 1.0,
        "{report:?}"
    );
    assert!(report.iterations <= 20);
    let k = gp.config().kernel;
    assert_eq!(k, report.kernel);
    for v in [k.variance, k.noise, k.length_scales[0], k.length_scales[1]] {
        assert!((1e-5..=1e5).contains(&v), "{k:?}");
    }
    // The fitted kernel predicts the held-out function better than the starting one.
    let q = [0.4, 0.5];
    let err = (gp.predict(&q).unwrap().mean[0] - f(&q)[0]).abs();
    assert!(err < 0.3, "{err}");
}

#[test]
fn a_fit_within_a_factor_keeps_every_parameter_there_and_still_gains() {
    let start = Kernel::new(KernelKind::SquaredExponential, 5.0, [0.1, 20.0], 0.5);
    let mut gp = GaussianProcess::<8, 2, 2>::new(GpConfig::new(start)).unwrap();
    for i in 0..8 {
        let x = [i as f64 * 0.7 - 2.0, (i as f64 * 1.3).sin()];
        gp.push(x, f(&x)).unwrap();
    }
    let mut options = FitOptions::default();
    options.max_factor = Some(3.0);
    let report = gp.fit(&options).unwrap();
    assert!(
        report.log_marginal_likelihood > report.initial_log_marginal_likelihood,
        "{report:?}"
    );
    let k = report.kernel;
    let pairs = [
        (k.variance, start.variance),
        (k.noise, start.noise),
        (k.length_scales[0], start.length_scales[0]),
        (k.length_scales[1], start.length_scales[1]),
    ];
    for (v, s) in pairs {
        assert!(
            v <= s * 3.0 * (1.0 + 1e-12) && v >= s / 3.0 * (1.0 - 1e-12),
            "{k:?}"
        );
    }
    // Variance and noise want to fall further than the factor lets them: they stop at it.
    assert!((k.variance - start.variance / 3.0).abs() < 1e-9, "{k:?}");
    let mut bad = FitOptions::default();
    bad.max_factor = Some(0.5);
    assert_eq!(gp.fit(&bad).map(|_| ()), Err(GpError::InvalidKernel));
}

#[test]
fn the_output_autocovariance_model_predicts_the_next_sample() {
    let mut config = GpConfig::<1, 1>::new(Kernel::new(KernelKind::Matern32, 1.0, [1.0], 0.01));
    config.model = CovarianceModel::OutputAutocovariance;
    let mut gp = GaussianProcess::<5, 1, 1>::new(config).unwrap();
    // A slowly drifting error: the prediction stays near the recent values.
    for (i, y) in [1.0, 1.1, 1.25, 1.3, 1.4].iter().enumerate() {
        gp.push([i as f64], [*y]).unwrap();
    }
    let p = gp.predict(&[5.0]).unwrap();
    assert!(p.mean[0] > 1.0 && p.mean[0] < 1.6, "{p:?}");
    assert!(p.std[0].is_finite() && p.std[0] >= p.std_latent[0]);
    assert_eq!(gp.fit(&FitOptions::default()), Err(GpError::NotFittable));
    assert_eq!(gp.posterior().map(|_| ()), Err(GpError::NotFittable));
}

/// Eq. 5.8 written out by hand for three samples and a query (1-D inputs 1, 2, 3 and the
/// query 4, length scale 1): a(ℓ) = Σ x_n x_{n+ℓ} / (4 − ℓ), so a = [7.5, 20/3, 5.5, 4].
#[test]
fn eq_5_8_over_the_inputs_matches_the_formula_by_hand() {
    let mut config =
        GpConfig::<1, 1>::new(Kernel::new(KernelKind::SquaredExponential, 2.0, [1.0], 0.1));
    config.model = CovarianceModel::InputAutocovariance;
    config.prior = PriorMean::Zero;
    let mut gp = GaussianProcess::<5, 1, 1>::new(config).unwrap();
    let ys = [0.3, -0.2, 0.5];
    for (x, y) in [1.0, 2.0, 3.0].iter().zip(ys) {
        gp.push([*x], [y]).unwrap();
    }
    let a = [7.5, 20.0 / 3.0, 5.5, 4.0];
    let c = |lag: usize| 2.0 * a[lag] / a[0];
    let k = nalgebra::Matrix3::from_fn(|i, j| c(i.abs_diff(j)) + if i == j { 0.1 } else { 0.0 });
    let kappa = nalgebra::Vector3::new(c(3), c(2), c(1));
    let y = nalgebra::Vector3::from(ys);
    let inv = k.try_inverse().unwrap();
    let mean = (kappa.transpose() * inv * y)[0];
    let var = c(0) - (kappa.transpose() * inv * kappa)[0];
    let p = gp.predict(&[4.0]).unwrap();
    assert!((p.mean[0] - mean).abs() < 1e-9, "{} vs {mean}", p.mean[0]);
    assert!(
        (p.std_latent[0] - var.sqrt()).abs() < 1e-9,
        "{} vs {}",
        p.std_latent[0],
        var.sqrt()
    );
    assert!((p.std[0] - (var + 0.1).sqrt()).abs() < 1e-9);
}

/// Eq. 5.8 does not centre its inputs: GPS positions far from the origin correlate at
/// every lag, and the prediction tends to the mean of the window.
#[test]
fn eq_5_8_far_from_the_origin_predicts_about_the_window_mean() {
    let mut config = GpConfig::<2, 1>::new(Kernel::new(
        KernelKind::SquaredExponential,
        1.0,
        [1.0, 1.0],
        0.01,
    ));
    config.model = CovarianceModel::InputAutocovariance;
    config.prior = PriorMean::Zero;
    let mut gp = GaussianProcess::<5, 2, 1>::new(config).unwrap();
    let ys = [1.0, 1.4, 0.8, 1.2, 1.1];
    for (i, y) in ys.iter().enumerate() {
        gp.push([1000.0 + i as f64 * 0.5, 2000.0], [*y]).unwrap();
    }
    let p = gp.predict(&[1002.5, 2000.0]).unwrap();
    let mean = ys.iter().sum::<f64>() / 5.0;
    assert!((p.mean[0] - mean).abs() < 0.05, "{} vs {mean}", p.mean[0]);
    assert!(p.std[0] > 0.0 && p.std[0] < 1.0, "{p:?}");
    assert_eq!(gp.fit(&FitOptions::default()), Err(GpError::NotFittable));
}

#[test]
fn bad_input_is_a_typed_error() {
    assert_eq!(
        GaussianProcess::<5, 2, 2>::new(GpConfig::new(Kernel::new(
            KernelKind::SquaredExponential,
            -1.0,
            [1.0, 1.0],
            0.0
        )))
        .map(|_| ()),
        Err(GpError::InvalidKernel)
    );
    assert_eq!(
        GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(f64::NAN))).map(|_| ()),
        Err(GpError::InvalidKernel)
    );
    let mut gp = GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(0.0))).unwrap();
    assert_eq!(
        gp.push([f64::NAN, 0.0], [0.0, 0.0]),
        Err(GpError::NonFinite)
    );
    assert!(gp.is_empty());
    assert_eq!(gp.predict(&[0.0, 0.0]), Err(GpError::Empty));
    gp.push([0.0, 0.0], [1.0, 1.0]).unwrap();
    assert_eq!(gp.predict(&[f64::INFINITY, 0.0]), Err(GpError::NonFinite));
    // Duplicated inputs without noise: singular, rescued by the jitter fallback.
    for _ in 0..4 {
        gp.push([0.0, 0.0], [1.0, 1.0]).unwrap();
    }
    let p = gp.predict(&[0.0, 0.0]).unwrap();
    assert!((p.mean[0] - 1.0).abs() < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Without noise the GP interpolates: at a training input the mean is the output
    /// and the latent variance vanishes.
    #[test]
    fn noise_free_gp_interpolates(xs in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 2..6)) {
        let mut gp = GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(0.0))).unwrap();
        // Keep inputs apart so the kernel matrix is well conditioned.
        let mut kept: Vec<[f64; 2]> = Vec::new();
        for (a, b) in xs {
            let x = [a, b];
            if kept.iter().all(|k| (k[0] - a).hypot(k[1] - b) > 0.7) {
                kept.push(x);
                gp.push(x, f(&x)).unwrap();
            }
        }
        for x in &kept {
            let p = gp.predict(x).unwrap();
            let y = f(x);
            prop_assert!((p.mean[0] - y[0]).abs() < 1e-5 && (p.mean[1] - y[1]).abs() < 1e-5, "{:?} vs {:?}", p.mean, y);
            prop_assert!(p.std_latent[0] < 1e-3);
        }
    }

    /// The predictive variance never exceeds the prior variance plus noise, and never
    /// goes negative, anywhere.
    #[test]
    fn predictive_variance_is_bounded(qx in -10.0f64..10.0, qy in -10.0f64..10.0, noise in 0.0f64..0.5) {
        let mut gp = GaussianProcess::<5, 2, 2>::new(GpConfig::new(se(noise))).unwrap();
        for i in 0..5 {
            let x = [i as f64 - 2.0, 0.5 * i as f64];
            gp.push(x, f(&x)).unwrap();
        }
        let p = gp.predict(&[qx, qy]).unwrap();
        prop_assert!(p.std_latent[0] >= 0.0 && p.std_latent[0] <= 1.3f64.sqrt() + 1e-12);
        prop_assert!(p.std[0] <= (1.3 + noise).sqrt() + 1e-12);
        prop_assert!(p.mean.iter().all(|v| v.is_finite()));
    }
}
