//! Agreement with scikit-learn's GaussianProcessRegressor (fixed kernels): vectors made
//! by fixtures/gp-predict/make_vectors.py.

use relais_gp_predict::{GaussianProcess, GpConfig, Kernel, KernelKind, PriorMean};
use serde_json::Value;

fn vectors() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/gp-predict/sklearn_vectors.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("vectors")).expect("JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(floats).collect()
}

fn kind(name: &str) -> KernelKind {
    match name {
        "se" => KernelKind::SquaredExponential,
        "matern12" => KernelKind::Matern12,
        "matern32" => KernelKind::Matern32,
        "matern52" => KernelKind::Matern52,
        other => panic!("kernel {other}"),
    }
}

fn close(got: f64, want: f64, what: &str) {
    let tol = 1e-9 * want.abs().max(1.0);
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} vs {want} (Δ {:e})",
        got - want
    );
}

fn run<const D: usize, const M: usize>(c: &Value) {
    let ls = floats(&c["length_scales"]);
    let kernel = Kernel::new(
        kind(c["kernel"].as_str().expect("kernel")),
        c["variance"].as_f64().expect("variance"),
        core::array::from_fn(|d| ls[d]),
        c["noise"].as_f64().expect("noise"),
    );
    let mut config = GpConfig::<D, M>::new(kernel);
    config.jitter = c["jitter"].as_f64().expect("jitter");
    config.prior = match c["prior_mean"].as_str().expect("prior") {
        "zero" => PriorMean::Zero,
        _ => PriorMean::WindowMean,
    };
    let mut gp = GaussianProcess::<8, D, M>::new(config).expect("gp");
    for (x, y) in rows(&c["x"]).iter().zip(rows(&c["y"])) {
        gp.push(
            core::array::from_fn(|d| x[d]),
            core::array::from_fn(|m| y[m]),
        )
        .expect("push");
    }
    let what = format!("{} D{D} M{M} n{}", c["kernel"], gp.len());
    close(
        gp.log_marginal_likelihood().expect("lml"),
        c["log_marginal_likelihood"].as_f64().expect("lml"),
        &format!("{what} log marginal likelihood"),
    );
    let (means, stds, latents) = (rows(&c["mean"]), rows(&c["std"]), rows(&c["std_latent"]));
    for (qi, q) in rows(&c["query"]).iter().enumerate() {
        let p = gp
            .predict(&core::array::from_fn(|d| q[d]))
            .expect("predict");
        for m in 0..M {
            close(p.mean[m], means[qi][m], &format!("{what} mean q{qi} y{m}"));
            close(p.std[m], stds[qi][m], &format!("{what} std q{qi} y{m}"));
            close(
                p.std_latent[m],
                latents[qi][m],
                &format!("{what} latent std q{qi} y{m}"),
            );
        }
    }
}

#[test]
fn mean_std_and_likelihood_agree_with_scikit_learn_to_1e_9() {
    let v = vectors();
    let cases = v["cases"].as_array().expect("cases");
    assert!(cases.len() >= 40);
    for c in cases {
        match (c["d"].as_u64(), c["m"].as_u64()) {
            (Some(1), Some(1)) => run::<1, 1>(c),
            (Some(2), Some(3)) => run::<2, 3>(c),
            (Some(5), Some(5)) => run::<5, 5>(c),
            other => panic!("no instantiation for {other:?}"),
        }
    }
}
