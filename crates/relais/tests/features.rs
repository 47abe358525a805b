//! `relais features detect` and `match` on generated images with a known homography.

use nalgebra::Matrix3;
use relais_features::io::write_image;
use relais_features::ImageView;
use relais_test_support::{texture, warp};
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

#[test]
fn match_recovers_a_known_homography() {
    let dir = std::env::temp_dir().join(format!("relais-features-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (w, h) = (320, 240);
    let a = texture(w, h, 21);
    let hm = Matrix3::new(0.96, -0.12, 14.0, 0.1, 0.98, -6.0, 2e-5, -1e-5, 1.0);
    let b = warp(&a, w, h, &hm);
    let (pa, pb) = (dir.join("a.pgm"), dir.join("b.png"));
    write_image(&pa, &ImageView::new(&a, w, h, w).expect("view")).expect("write a");
    write_image(&pb, &ImageView::new(&b, w, h, w).expect("view")).expect("write b");

    let (code, stdout, stderr) = relais(&[
        "features",
        "match",
        pa.to_str().expect("path"),
        pb.to_str().expect("path"),
        "--threshold",
        "40",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let found = Matrix3::from_fn(|i, j| v["H"][i][j].as_f64().expect("number"));
    // Compare the mappings over the image.
    let mut worst = 0.0f64;
    for (x, y) in [
        (40.0, 40.0),
        (280.0, 40.0),
        (40.0, 200.0),
        (280.0, 200.0),
        (160.0, 120.0),
    ] {
        let p = nalgebra::Vector3::new(x, y, 1.0);
        let (q, r) = (hm * p, found * p);
        worst =
            worst.max(((q.x / q.z - r.x / r.z).powi(2) + (q.y / q.z - r.y / r.z).powi(2)).sqrt());
    }
    assert!(worst < 1.0, "worst mapping difference {worst} px");
    assert!(v["inliers"].as_u64().expect("count") >= 20);

    let (code, stdout, _) = relais(&[
        "features",
        "detect",
        pa.to_str().expect("path"),
        "--method",
        "harris",
        "--max",
        "5",
        "--zone",
        "160,120,40",
    ]);
    assert_eq!(code, Some(0));
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(!lines.is_empty() && lines.len() <= 5);
    for l in lines {
        let k: serde_json::Value = serde_json::from_str(l).expect("json line");
        let (x, y) = (k["x"].as_f64().expect("x"), k["y"].as_f64().expect("y"));
        assert!((x - 160.0).abs() <= 40.0 && (y - 120.0).abs() <= 40.0);
    }
    let (code, _, stderr) = relais(&[
        "features",
        "detect",
        dir.join("missing.pgm").to_str().expect("path"),
    ]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("missing.pgm"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unrelated_images_give_no_homography() {
    let dir = std::env::temp_dir().join(format!("relais-unrelated-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (w, h) = (320, 240);
    let (pa, pb) = (dir.join("a.png"), dir.join("b.png"));
    write_image(
        &pa,
        &ImageView::new(&texture(w, h, 5), w, h, w).expect("view"),
    )
    .expect("a");
    write_image(
        &pb,
        &ImageView::new(&texture(w, h, 77), w, h, w).expect("view"),
    )
    .expect("b");
    let (code, stdout, stderr) = relais(&[
        "features",
        "match",
        pa.to_str().expect("path"),
        pb.to_str().expect("path"),
        "--threshold",
        "40",
    ]);
    assert_eq!(code, Some(1), "{stdout}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("no homography: "), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
