//! Arbitrary cameras, points, pixels and calibration data: no panic, no NaN in an `Ok`.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Vector2, Vector3};
use relais_camera_model::{calibrate_dlt, Camera, Distortion, Intrinsics};

fuzz_target!(|data: &[u8]| {
    let v = floats::<16>(data);
    let preset = Camera::ueye_ui_2220re();
    let custom = Intrinsics::new(v[0], v[1], v[2], v[3], v[4]).and_then(|k| {
        Distortion::new(v[5], v[6], v[7], v[8], v[9]).and_then(|d| Camera::new(k, d, 768, 576))
    });
    for cam in core::iter::once(preset).chain(custom) {
        if let Ok((px, j)) = cam.project_with_jacobian(&Vector3::new(v[10], v[11], v[12])) {
            assert!(all_finite(px.as_slice()) && all_finite(j.as_slice()));
        }
        if let Ok(n) = cam.undistort(&Vector2::new(v[13], v[14])) {
            assert!(all_finite(n.as_slice()));
        }
    }
    // Calibration from the bytes after the first 16 floats: up to 12 pairs of 5 floats.
    let rest = data.get(128..).unwrap_or(&[]);
    let pairs = (rest.len() / 40).min(12);
    let mut world = [Vector3::zeros(); 12];
    let mut pixels = [Vector2::zeros(); 12];
    for i in 0..pairs {
        let f = floats::<5>(&rest[40 * i..]);
        world[i] = Vector3::new(f[0], f[1], f[2]);
        pixels[i] = Vector2::new(f[3], f[4]);
    }
    if let Ok(c) = calibrate_dlt(&world[..pairs], &pixels[..pairs]) {
        assert!(all_finite(c.projection.as_slice()));
    }
});
