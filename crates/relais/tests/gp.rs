//! `relais gp predict` against scikit-learn's vectors (fixtures/gp-predict) and bad input.

use serde_json::{json, Value};

fn relais_stdin(args: &[&str], input: &str) -> (Option<i32>, String, String) {
    relais_test_support::run_with_stdin(env!("CARGO_BIN_EXE_relais"), args, input.as_bytes())
}

#[test]
fn predict_agrees_with_scikit_learn() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/gp-predict/sklearn_vectors.json"
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("vectors")).expect("JSON");
    let cases = v["cases"].as_array().expect("cases");
    for c in cases.iter().step_by(5) {
        let input = json!({
            "kernel": {"type": c["kernel"], "variance": c["variance"], "length_scales": c["length_scales"],
                       "noise": c["noise"], "jitter": c["jitter"]},
            "prior_mean": c["prior_mean"], "x": c["x"], "y": c["y"], "query": c["query"],
        });
        let (code, stdout, stderr) = relais_stdin(&["gp", "predict", "-"], &input.to_string());
        assert_eq!(code, Some(0), "{stderr}");
        let out: Value = serde_json::from_str(&stdout).expect("output JSON");
        let close = |a: &Value, b: &Value, what: &str| {
            let (a, b) = (a.as_f64().expect("num"), b.as_f64().expect("num"));
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{what}: {a} vs {b}"
            );
        };
        close(
            &out["log_marginal_likelihood"],
            &c["log_marginal_likelihood"],
            "lml",
        );
        for key in ["mean", "std", "std_latent"] {
            for (ro, rc) in out[key]
                .as_array()
                .expect("rows")
                .iter()
                .zip(c[key].as_array().expect("rows"))
            {
                for (a, b) in ro
                    .as_array()
                    .expect("row")
                    .iter()
                    .zip(rc.as_array().expect("row"))
                {
                    close(a, b, key);
                }
            }
        }
    }
}

#[test]
fn predict_rejects_bad_input_with_a_message() {
    let base = json!({"kernel": {"type": "se", "variance": 1.0, "length_scales": [1.0], "noise": 0.01},
                      "x": [[0.0], [1.0]], "y": [[0.0], [1.0]], "query": [[0.5]]});
    let (code, stdout, _) = relais_stdin(&["gp", "predict", "-"], &base.to_string());
    assert_eq!(code, Some(0));
    assert!(stdout.contains("\"mean\""));
    let mut cases: Vec<(Value, &str)> = Vec::new();
    let mut bad = base.clone();
    bad["kernel"]["type"] = json!("cubic");
    cases.push((bad, "kernel \"type\""));
    let mut bad = base.clone();
    bad["y"] = json!([[0.0]]);
    cases.push((bad, "same, non-zero number of rows"));
    let mut bad = base.clone();
    bad["kernel"]["variance"] = json!(-1.0);
    cases.push((bad, "variance"));
    let mut bad = base.clone();
    bad["query"] = json!([[0.5, 1.0]]);
    cases.push((bad, "same 1 to 8 inputs"));
    let mut bad = base.clone();
    bad["kernel"]["length_scales"] = json!([1.0, 2.0]);
    cases.push((bad, "length scales"));
    for (input, needle) in cases {
        let (code, _, stderr) = relais_stdin(&["gp", "predict", "-"], &input.to_string());
        assert_eq!(code, Some(1), "{input}");
        assert!(stderr.contains(needle), "{input}: {stderr}");
    }
    let (code, _, stderr) = relais_stdin(&["gp", "predict", "-"], "{not json");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("relais gp predict"), "{stderr}");
}

/// Duplicate inputs with neither noise nor jitter: a finite, sensible mean (the jitter
/// needed is added), not 1e45; a misspelt key is refused by name.
#[test]
fn duplicate_inputs_without_noise_give_a_sensible_mean_and_typos_are_refused() {
    let input = json!({"kernel": {"type": "se", "variance": 1.0, "length_scales": [1.0],
                                  "noise": 0.0, "jitter": 0.0},
                       "x": [[0.0], [0.0], [1.0]], "y": [[1.0], [1.0], [2.0]], "query": [[0.0], [0.5]]});
    let (code, stdout, stderr) = relais_stdin(&["gp", "predict", "-"], &input.to_string());
    assert_eq!(code, Some(0), "{stderr}");
    let out: Value = serde_json::from_str(&stdout).expect("JSON");
    let mean = out["mean"].as_array().expect("mean");
    for m in mean {
        let v = m[0].as_f64().expect("number");
        assert!(v.is_finite() && (0.0..3.0).contains(&v), "{out}");
    }
    assert!((mean[0][0].as_f64().unwrap() - 1.0).abs() < 1e-3, "{out}");
    let mut typo = input.clone();
    typo["kernel"]["lenght_scales"] = json!([1.0]);
    let (code, _, stderr) = relais_stdin(&["gp", "predict", "-"], &typo.to_string());
    assert_eq!(code, Some(1));
    assert!(stderr.contains("unknown key \"lenght_scales\""), "{stderr}");
}
