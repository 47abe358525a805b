//! `relais track` on generated images moved by a known translation.

use nalgebra::Matrix3;
use relais_features::io::write_image;
use relais_features::ImageView;
use relais_test_support::{texture, warp};
use std::path::PathBuf;
use std::process::Command;

fn relais(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_relais"))
        .args(args)
        .output()
        .expect("run relais");
    (
        out.status.code(),
        String::from_utf8(out.stdout).expect("utf-8"),
        String::from_utf8(out.stderr).expect("utf-8"),
    )
}

fn scratch_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relais-track-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn track_follows_a_known_translation_and_reports_statuses() {
    let dir = scratch_dir("ok");
    let (w, h) = (200, 150);
    let a = texture(w, h, 31);
    let b = warp(
        &a,
        w,
        h,
        &Matrix3::new(1.0, 0.0, 4.25, 0.0, 1.0, -3.5, 0.0, 0.0, 1.0),
    );
    let (pa, pb) = (dir.join("a.png"), dir.join("b.pgm"));
    write_image(&pa, &ImageView::new(&a, w, h, w).expect("view")).expect("write a");
    write_image(&pb, &ImageView::new(&b, w, h, w).expect("view")).expect("write b");
    let points = dir.join("points.json");
    std::fs::write(&points, "[[60, 50], [100.5, 80.25], [140, 100], [-20, 10]]").expect("points");
    let (code, stdout, stderr) = relais(&[
        "track",
        pa.to_str().expect("path"),
        pb.to_str().expect("path"),
        "--points",
        points.to_str().expect("path"),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    let items = v.as_array().expect("array");
    assert_eq!(items.len(), 4);
    let start = [[60.0, 50.0], [100.5, 80.25], [140.0, 100.0]];
    for (item, p) in items.iter().zip(start) {
        assert_eq!(item["status"], "tracked", "{item}");
        let (x, y) = (
            item["x"].as_f64().expect("x"),
            item["y"].as_f64().expect("y"),
        );
        assert!(
            (x - p[0] - 4.25).abs() < 0.1 && (y - p[1] + 3.5).abs() < 0.1,
            "{item}"
        );
        assert!(item["error"].as_f64().expect("error") < 10.0, "{item}");
    }
    assert_eq!(items[3]["status"], "out_of_image");
    // The same with the gain/bias model, a forward-backward check, hints and no retry.
    let hints = dir.join("hints.json");
    std::fs::write(&hints, "[[64, 46], [105, 77], [144, 96], [-16, 6]]").expect("hints");
    let (code, stdout, stderr) = relais(&[
        "track",
        pa.to_str().expect("path"),
        pb.to_str().expect("path"),
        "--points",
        points.to_str().expect("path"),
        "--photometric",
        "--fb",
        "0.5",
        "--hints",
        hints.to_str().expect("path"),
        "--no-retry",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    assert!(
        v.as_array().expect("array")[..3]
            .iter()
            .all(|i| i["status"] == "tracked"),
        "{v}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn track_rejects_bad_input_with_a_message() {
    let dir = scratch_dir("bad");
    let a = texture(64, 48, 2);
    let b = texture(48, 64, 2);
    let (pa, pb) = (dir.join("a.pgm"), dir.join("b.pgm"));
    write_image(&pa, &ImageView::new(&a, 64, 48, 64).expect("view")).expect("write a");
    write_image(&pb, &ImageView::new(&b, 48, 64, 48).expect("view")).expect("write b");
    let good = dir.join("good.json");
    std::fs::write(&good, "[[10, 10]]").expect("points");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "[[10, \"x\"]]").expect("points");
    let (pa, pb, good, bad) = (
        pa.to_str().expect("path"),
        pb.to_str().expect("path"),
        good.to_str().expect("path"),
        bad.to_str().expect("path"),
    );
    for (args, needle) in [
        (vec!["track", pa, pb, "--points", good], "differ in size"),
        (vec!["track", pa, pa, "--points", bad], "not an [x, y] pair"),
        (
            vec!["track", pa, pa, "--points", good, "--window", "4"],
            "window side 4",
        ),
        (
            vec!["track", pa, pa, "--points", good, "--levels", "0"],
            "0 pyramid levels",
        ),
        (
            vec!["track", pa, "missing.png", "--points", good],
            "missing.png",
        ),
    ] {
        let (code, _, stderr) = relais(&args);
        assert_eq!(code, Some(1), "{args:?}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    // `relais track … | head -c 10`: the pipe closes before the output is written. The
    // command ends as it would have (success), without a panic on the broken pipe.
    let dir = scratch_dir("pipe");
    let (w, h) = (120, 90);
    let a = texture(w, h, 7);
    let pa = dir.join("a.png");
    write_image(&pa, &ImageView::new(&a, w, h, w).expect("view")).expect("write a");
    let points = dir.join("points.json");
    std::fs::write(&points, "[[60, 45], [30, 30]]").expect("points");
    let path = pa.to_str().expect("path");
    let mut child = Command::new(env!("CARGO_BIN_EXE_relais"))
        .args([
            "track",
            path,
            path,
            "--points",
            points.to_str().expect("path"),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run relais");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}
