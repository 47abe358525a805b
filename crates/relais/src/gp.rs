//! `relais gp predict FILE.json`: Gaussian-process regression with a fixed kernel.

use clap::{Args, Subcommand};
use relais_gp_predict::{
    CovarianceModel, GaussianProcess, GpConfig, Kernel, KernelKind, PriorMean,
};
use serde_json::{json, Value};
use std::process::ExitCode;

/// Input dimensions the command accepts (unused ones are padded with zeros, which a
/// stationary kernel ignores).
const MAX_D: usize = 8;
/// Training samples the command accepts.
const MAX_N: usize = 64;

/// `relais gp` subcommands.
#[derive(Debug, Subcommand)]
pub enum GpCommand {
    /// Predict at query points from training samples with a fixed kernel. Input (FILE or
    /// "-"): {"kernel": {"type": "se"|"matern12"|"matern32"|"matern52", "variance": c,
    /// "length_scales": [..], "noise": σw², "jitter": 1e-10}, "prior_mean":
    /// "zero"|"window_mean", "model": "kernel"|"eq5.8"|"output_autocovariance" (optional; eq. 5.8 is the thesis's autocovariance of the inputs), "x": [[..]...],
    /// "y": [[..]...], "query": [[..]...]}. Output: {"mean": [[..]...], "std": [[..]...]
    /// (noise included), "std_latent": [[..]...], "log_marginal_likelihood": ..}.
    Predict(PredictArgs),
}

/// Arguments of `relais gp predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// JSON input file, or "-" for standard input.
    file: String,
}

fn matrix(v: &Value, name: &str) -> Result<Vec<Vec<f64>>, String> {
    let rows = v[name]
        .as_array()
        .ok_or_else(|| format!("\"{name}\" must be an array of arrays of numbers"))?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            r.as_array()
                .ok_or_else(|| format!("\"{name}\"[{i}] must be an array of numbers"))?
                .iter()
                .map(|x| {
                    x.as_f64()
                        .ok_or_else(|| format!("\"{name}\"[{i}] holds a non-number"))
                })
                .collect()
        })
        .collect()
}

fn number(v: &Value, name: &str, default: Option<f64>) -> Result<f64, String> {
    match (v.get(name), default) {
        (Some(x), _) => x
            .as_f64()
            .ok_or_else(|| format!("kernel \"{name}\" must be a number")),
        (None, Some(d)) => Ok(d),
        (None, None) => Err(format!("kernel \"{name}\" is missing")),
    }
}

fn pad(row: &[f64]) -> [f64; MAX_D] {
    core::array::from_fn(|d| row.get(d).copied().unwrap_or(0.0))
}

fn run_inner(args: &PredictArgs) -> Result<Value, String> {
    let text = if args.file == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| format!("standard input: {e}"))?
    } else {
        std::fs::read_to_string(&args.file).map_err(|e| format!("{}: {e}", args.file))?
    };
    predict_json(&text).map_err(|e| format!("{}: {e}", args.file))
}

/// `relais gp predict` on the JSON text of its input: the output object, or the message.
///
/// # Errors
/// A message for malformed JSON, missing or inconsistent fields, or a GP error.
pub fn predict_json(text: &str) -> Result<Value, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    crate::files::known_keys(
        &v,
        &["kernel", "x", "y", "query", "prior_mean", "model"],
        "",
    )?;
    let k = v.get("kernel").ok_or("\"kernel\" is missing")?;
    crate::files::known_keys(
        k,
        &["type", "length_scales", "variance", "noise", "jitter"],
        "kernel",
    )?;
    let kind = match k["type"].as_str() {
        Some("se") => KernelKind::SquaredExponential,
        Some("matern12") => KernelKind::Matern12,
        Some("matern32") => KernelKind::Matern32,
        Some("matern52") => KernelKind::Matern52,
        other => {
            return Err(format!(
                "kernel \"type\" {other:?}: se, matern12, matern32 or matern52"
            ))
        }
    };
    let (x, y, query) = (matrix(&v, "x")?, matrix(&v, "y")?, matrix(&v, "query")?);
    if x.is_empty() || x.len() != y.len() {
        return Err(format!(
            "\"x\" and \"y\" need the same, non-zero number of rows ({} and {})",
            x.len(),
            y.len()
        ));
    }
    if x.len() > MAX_N {
        return Err(format!("{} samples: at most {MAX_N}", x.len()));
    }
    let d = x[0].len();
    let m = y[0].len();
    if d == 0 || d > MAX_D || x.iter().chain(&query).any(|r| r.len() != d) {
        return Err(format!(
            "every \"x\" and \"query\" row needs the same 1 to {MAX_D} inputs"
        ));
    }
    if m == 0 || y.iter().any(|r| r.len() != m) {
        return Err("every \"y\" row needs the same, non-zero number of outputs".into());
    }
    let ls: Vec<f64> = k["length_scales"]
        .as_array()
        .ok_or("kernel \"length_scales\" must be an array")?
        .iter()
        .map(|l| {
            l.as_f64()
                .ok_or("kernel \"length_scales\" holds a non-number")
        })
        .collect::<Result<_, _>>()?;
    if ls.len() != d && ls.len() != 1 {
        return Err(format!(
            "{} length scales for {d} inputs (give {d}, or 1 for all)",
            ls.len()
        ));
    }
    let scales: [f64; MAX_D] = core::array::from_fn(|i| {
        if i < d {
            ls[if ls.len() == 1 { 0 } else { i }]
        } else {
            1.0
        }
    });
    let kernel = Kernel::new(
        kind,
        number(k, "variance", None)?,
        scales,
        number(k, "noise", Some(0.0))?,
    );
    let mut config = GpConfig::<MAX_D, 1>::new(kernel);
    config.jitter = number(k, "jitter", Some(1e-10))?;
    config.prior = match v
        .get("prior_mean")
        .and_then(Value::as_str)
        .unwrap_or("zero")
    {
        "zero" => PriorMean::Zero,
        "window_mean" => PriorMean::WindowMean,
        other => return Err(format!("\"prior_mean\" {other:?}: zero or window_mean")),
    };
    config.model = match v.get("model").and_then(Value::as_str).unwrap_or("kernel") {
        "kernel" => CovarianceModel::Kernel,
        "eq5.8" => CovarianceModel::InputAutocovariance,
        "output_autocovariance" => CovarianceModel::OutputAutocovariance,
        other => {
            return Err(format!(
                "\"model\" {other:?}: kernel, eq5.8 or output_autocovariance"
            ))
        }
    };
    // Outputs are independent GPs with one covariance: one GP per output column.
    let mut mean = vec![vec![0.0; m]; query.len()];
    let mut std = mean.clone();
    let mut latent = mean.clone();
    let mut lml = 0.0;
    for j in 0..m {
        let mut gp = GaussianProcess::<MAX_N, MAX_D, 1>::new(config).map_err(|e| e.to_string())?;
        for (xi, yi) in x.iter().zip(&y) {
            gp.push(pad(xi), [yi[j]]).map_err(|e| e.to_string())?;
        }
        if config.model == CovarianceModel::Kernel {
            lml += gp.log_marginal_likelihood().map_err(|e| e.to_string())?;
        }
        for (qi, q) in query.iter().enumerate() {
            let p = gp.predict(&pad(q)).map_err(|e| e.to_string())?;
            mean[qi][j] = p.mean[0];
            std[qi][j] = p.std[0];
            latent[qi][j] = p.std_latent[0];
        }
    }
    let lml = if config.model == CovarianceModel::Kernel {
        json!(lml)
    } else {
        Value::Null
    };
    Ok(json!({"mean": mean, "std": std, "std_latent": latent, "log_marginal_likelihood": lml}))
}

/// Runs `relais gp`.
pub fn run(command: &GpCommand) -> ExitCode {
    let GpCommand::Predict(args) = command;
    match run_inner(args) {
        Ok(v) => crate::print_result("relais gp predict", v),
        Err(e) => {
            eprintln!("relais gp predict: {e}");
            ExitCode::FAILURE
        }
    }
}
