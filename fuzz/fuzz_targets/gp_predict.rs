//! Arbitrary kernels, samples and queries into the GP (push, predict, likelihood, fit):
//! no panic, and every `Ok` prediction is finite with non-negative spreads.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use relais_gp_predict::{
    CovarianceModel, FitOptions, GaussianProcess, GpConfig, Kernel, KernelKind, PriorMean,
};

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let v = floats::<40>(rest);
    let kind = match selector % 4 {
        0 => KernelKind::SquaredExponential,
        1 => KernelKind::Matern12,
        2 => KernelKind::Matern32,
        _ => KernelKind::Matern52,
    };
    let kernel = Kernel::new(kind, v[0], [v[1], v[2]], v[3]);
    let mut config = GpConfig::<2, 2>::new(kernel);
    config.prior = match (selector >> 2) % 3 {
        0 => PriorMean::Zero,
        1 => PriorMean::Constant([v[4], v[5]]),
        _ => PriorMean::WindowMean,
    };
    config.model = match (selector >> 5) % 3 {
        0 => CovarianceModel::Kernel,
        1 => CovarianceModel::InputAutocovariance,
        _ => CovarianceModel::OutputAutocovariance,
    };
    let Ok(mut gp) = GaussianProcess::<5, 2, 2>::new(config) else {
        return;
    };
    for s in v[6..34].chunks_exact(4) {
        let _ = gp.push([s[0], s[1]], [s[2], s[3]]);
    }
    let check = |gp: &GaussianProcess<5, 2, 2>| {
        if let Ok(p) = gp.predict(&[v[34], v[35]]) {
            assert!(all_finite(&p.mean) && all_finite(&p.std) && all_finite(&p.std_latent));
            assert!(p.std.iter().chain(&p.std_latent).all(|s| *s >= 0.0));
        }
        if let Ok(l) = gp.log_marginal_likelihood() {
            assert!(!l.is_nan());
        }
    };
    check(&gp);
    if selector & 0x40 != 0 {
        let mut options = FitOptions::default();
        options.max_iterations = 6;
        if let Ok(report) = gp.fit(&options) {
            assert!(report.log_marginal_likelihood >= report.initial_log_marginal_likelihood);
        }
        check(&gp);
    }
});
