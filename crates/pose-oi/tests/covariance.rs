//! The pose covariance against Monte Carlo: the spread of poses solved from pixels with
//! Gaussian noise, on façade scenes.

use nalgebra::{Matrix3, Vector2, Vector3};
use relais_camera_model::{Camera, Distortion, Intrinsics};
use relais_pose_oi::{pose_covariance, solve_pose, Init, OiConfig, PoseError};
use relais_test_support::{facade_scene, Rng};

fn camera() -> Camera {
    Camera::new(
        Intrinsics::new(800.0, 800.0, 384.0, 288.0, 0.0).unwrap(),
        Distortion::new(-0.1, 0.02, 0.0, 0.0, 0.0).unwrap(),
        768,
        576,
    )
    .unwrap()
}

#[test]
fn the_covariance_matches_the_spread_of_noisy_solutions() {
    let camera = camera();
    let sigma = 0.5;
    let mut rng = Rng::new(7);
    for scene_index in 0..4 {
        let scene = facade_scene(&mut rng, &camera, 12 + 8 * scene_index, 0.0, 0.0);
        let cov = pose_covariance(
            &camera,
            &scene.truth,
            &scene.points_w,
            &scene.pixels,
            None,
            sigma,
        )
        .unwrap();
        let config = OiConfig::default().with_image_refinement(20);
        let mut scratch = vec![Vector2::zeros(); scene.points_w.len()];
        let runs = 400;
        let mut spread = Matrix3::zeros();
        let mut angle2 = 0.0;
        for _ in 0..runs {
            let noisy: Vec<_> = scene
                .pixels
                .iter()
                .map(|p| p + Vector2::new(rng.gaussian(sigma), rng.gaussian(sigma)))
                .collect();
            let (sol, _) = solve_pose(
                &camera,
                &scene.points_w,
                &noisy,
                Init::Pose(scene.truth),
                &config,
                &mut scratch,
            )
            .unwrap();
            let d: Vector3<f64> = sol.pose.camera_centre() - scene.truth.camera_centre();
            spread += d * d.transpose() / f64::from(runs);
            let delta = (sol.pose.r_cw * scene.truth.r_cw.inverse()).scaled_axis();
            angle2 += delta.norm_squared() / f64::from(runs);
        }
        // Trace ratios: Monte Carlo over first order; 400 runs give about ±10 %.
        let centre = spread.trace() / cov.centre_w.trace();
        let rotation = angle2 / cov.rotation_c.trace();
        eprintln!(
            "scene {scene_index}: {} points, centre σ {:.3} m, spread/predicted: centre {centre:.2}, rotation {rotation:.2}",
            scene.points_w.len(),
            cov.centre_sigma_m()
        );
        assert!((0.75..1.33).contains(&centre), "centre: {centre}");
        assert!((0.75..1.33).contains(&rotation), "rotation: {rotation}");
    }
}

#[test]
fn bad_input_is_an_error() {
    let camera = camera();
    let mut rng = Rng::new(3);
    let s = facade_scene(&mut rng, &camera, 10, 0.0, 0.0);
    let cov = |pts: &[Vector3<f64>], px: &[Vector2<f64>], sigma: f64| {
        pose_covariance(&camera, &s.truth, pts, px, None, sigma)
    };
    assert_eq!(
        cov(&s.points_w, &s.pixels[..9], 1.0),
        Err(PoseError::LengthMismatch)
    );
    assert_eq!(cov(&s.points_w, &s.pixels, 0.0), Err(PoseError::NonFinite));
    assert_eq!(
        cov(&s.points_w, &s.pixels, f64::NAN),
        Err(PoseError::NonFinite)
    );
    assert!(matches!(
        cov(&s.points_w[..2], &s.pixels[..2], 1.0),
        Err(PoseError::TooFewPoints { .. })
    ));
    // Three copies of one point: the pose is not determined.
    let same = [s.points_w[0]; 4];
    let px = [s.pixels[0]; 4];
    assert_eq!(cov(&same, &px, 1.0), Err(PoseError::Collinear));
    let mut bad = s.pixels.clone();
    bad[3].x = f64::INFINITY;
    assert_eq!(cov(&s.points_w, &bad, 1.0), Err(PoseError::NonFinite));
}
