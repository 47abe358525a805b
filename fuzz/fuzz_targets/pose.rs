//! Arbitrary point sets into OI, P3P, the robust solver and the pose covariance: no panic;
//! any pose returned is finite, a proper rotation, with the points in front of the camera;
//! any covariance finite with a non-negative diagonal.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Vector2, Vector3};
use relais_camera_model::Camera;
use relais_pose_oi::{
    p3p, pose_covariance, solve_oi, solve_robust, Init, OiConfig, Pose, RobustConfig,
};
use relais_ransac::SplitMix64;

fn check(pose: &Pose, points: &[Vector3<f64>]) {
    assert!(all_finite(pose.r_cw.matrix().as_slice()) && all_finite(pose.t_cw.as_slice()));
    assert!((pose.r_cw.matrix().determinant() - 1.0).abs() < 1e-6);
    for p in points {
        assert!(pose.transform(p).z > 0.0);
    }
}

fuzz_target!(|data: &[u8]| {
    // Up to 24 correspondences of 5 floats (x, y, z, u, v).
    let n = (data.len() / 40).min(24);
    let mut world = [Vector3::zeros(); 24];
    let mut image = [Vector2::zeros(); 24];
    for i in 0..n {
        let f = floats::<5>(&data[40 * i..]);
        world[i] = Vector3::new(f[0], f[1], f[2]);
        image[i] = Vector2::new(f[3], f[4]);
    }
    let (world, image) = (&world[..n], &image[..n]);
    if let Ok(sol) = solve_oi(world, image, Init::Auto, &OiConfig::default()) {
        check(&sol.pose, world);
    }
    if n >= 3 {
        let rays = [0, 1, 2].map(|i| Vector3::new(image[i].x, image[i].y, 1.0));
        if let Ok(solutions) = p3p(&[world[0], world[1], world[2]], &rays) {
            for s in &solutions {
                check(s, &world[..3]);
            }
        }
    }
    // The same numbers as pixels for the robust solver.
    let camera = Camera::ueye_ui_2220re();
    let mut scratch = [Vector2::zeros(); 24];
    let mut mask = [false; 24];
    let config = RobustConfig::default().with_max_iterations(50);
    if let Ok(Some(sol)) = solve_robust(
        &camera,
        world,
        image,
        &config,
        &mut SplitMix64::new(1),
        &mut scratch,
        &mut mask,
    ) {
        assert_eq!(sol.inlier_count, mask[..n].iter().filter(|m| **m).count());
        assert!(all_finite(sol.pose.t_cw.as_slice()));
        let sigma = data.first().map_or(1.0, |b| f64::from(*b) / 16.0);
        if let Ok(c) = pose_covariance(&camera, &sol.pose, world, image, Some(&mask[..n]), sigma) {
            for m in [c.centre_w, c.rotation_c] {
                assert!(all_finite(m.as_slice()));
                assert!((0..3).all(|i| m[(i, i)] >= 0.0));
            }
        }
    }
});
