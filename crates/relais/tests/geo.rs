//! `relais geo` end to end: conversions, comments, bad lines and exit codes.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn geo(args: &[&str], input: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_relais"))
        .arg("geo")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A usage error exits before reading standard input: a closed pipe is not a failure.
    if let Err(e) = child.stdin.take().unwrap().write_all(input.as_bytes()) {
        assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe, "{e}");
    }
    child.wait_with_output().unwrap()
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect()
}

#[test]
fn lambert93_matches_proj_with_four_decimals() {
    // PROJ 9.5 (pyproj 3.7.2): EPSG:4326 → EPSG:2154.
    let out = geo(&["--to", "lambert93"], "48.84277 2.43527\n");
    assert!(out.status.success());
    let v = numbers(std::str::from_utf8(&out.stdout).unwrap().trim());
    assert_eq!(v.len(), 2);
    assert!(
        (v[0] - 658_553.001_4).abs() < 1.5e-4 && (v[1] - 6_860_450.683_8).abs() < 1.5e-4,
        "{v:?}"
    );
}

#[test]
fn comments_blank_lines_and_bad_lines() {
    let input = "# a header\n\n46.5 3.0 100 # origin of Lambert-93\nnot a number\n-33.86 151.21\n46.5 3.0\n";
    let out = geo(&["--to", "lambert93"], input);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout,
        "700000.0000 6600000.0000 100.0000\n700000.0000 6600000.0000\n"
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("line 4:"), "{stderr}");
    assert!(
        stderr.contains("line 5:") && stderr.contains("outside"),
        "{stderr}"
    );
}

#[test]
fn every_target_round_trips_through_inverse() {
    let point = "48.6244 2.4444 80\n";
    for args in [
        vec!["--to", "lambert93"],
        vec!["--to", "lambert2e"],
        vec!["--to", "ecef"],
        vec!["--to", "enu", "--origin", "48.62,2.44,70"],
    ] {
        let forward = geo(&args, point);
        assert!(forward.status.success(), "{args:?}");
        let mut inv = args.clone();
        inv.push("--inverse");
        let back = geo(&inv, std::str::from_utf8(&forward.stdout).unwrap());
        assert!(
            back.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&back.stderr)
        );
        let v = numbers(std::str::from_utf8(&back.stdout).unwrap().trim());
        // 4 decimals of metres ≈ 1e-9 degrees.
        assert!(
            (v[0] - 48.6244).abs() < 2e-9 && (v[1] - 2.4444).abs() < 2e-9,
            "{args:?}: {v:?}"
        );
        assert!((v[2] - 80.0).abs() < 2e-4, "{args:?}: {v:?}");
    }
}

#[test]
fn enu_without_origin_is_a_usage_error() {
    let out = geo(&["--to", "enu"], "48 2\n");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr).unwrap().contains("--origin"));
}
