//! Noise-free exactness, invariants and input validation of OI and P3P.

use nalgebra::{Rotation3, Vector2, Vector3};
use proptest::prelude::*;
use relais_camera_model::Camera;
use relais_pose_oi::{
    p3p, p3p_disambiguated, solve_oi, Init, OiConfig, Pose, PoseError, MAX_STARTS,
};
use relais_test_support::{facade_scene, normalised, pose_errors, Rng};

fn project_all(pose: &Pose, points: &[Vector3<f64>]) -> Vec<Vector2<f64>> {
    points
        .iter()
        .map(|p| {
            let c = pose.transform(p);
            Vector2::new(c.x / c.z, c.y / c.z)
        })
        .collect()
}

fn random_pose(rng: &mut Rng) -> Pose {
    let r = Rotation3::from_euler_angles(
        rng.uniform(-3.1, 3.1),
        rng.uniform(-1.5, 1.5),
        rng.uniform(-3.1, 3.1),
    );
    // Points are around the world origin; put the camera 5–40 units away, looking at them.
    let t = Vector3::new(
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(5.0, 40.0),
    );
    Pose::new(r, t)
}

fn assert_pose_close(found: &Pose, truth: &Pose, tol: f64) {
    let dr = (found.r_cw.matrix() - truth.r_cw.matrix()).norm();
    let dt = (found.t_cw - truth.t_cw).norm() / (1.0 + truth.t_cw.norm());
    assert!(dr < tol && dt < tol, "rotation {dr:e}, translation {dt:e}");
    assert!((found.r_cw.matrix().determinant() - 1.0).abs() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn oi_is_exact_on_noise_free_data(seed in any::<u64>(), n in 4usize..60, planar in any::<bool>()) {
        let mut rng = Rng::new(seed);
        let truth = random_pose(&mut rng);
        let points: Vec<_> = (0..n)
            .map(|_| Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), if planar { 0.0 } else { rng.uniform(-2.0, 2.0) }))
            .collect();
        let image = project_all(&truth, &points);
        let sol = solve_oi(&points, &image, Init::Auto, &OiConfig::default()).unwrap();
        assert_pose_close(&sol.pose, &truth, 1e-9);
        prop_assert!(sol.iterations <= MAX_STARTS * OiConfig::default().max_iterations);
        for p in &points {
            prop_assert!(sol.pose.transform(p).z > 0.0);
        }
    }

    #[test]
    fn p3p_contains_the_truth_on_noise_free_data(seed in any::<u64>()) {
        let mut rng = Rng::new(seed);
        let truth = random_pose(&mut rng);
        let world: [Vector3<f64>; 4] = core::array::from_fn(|_| Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-2.0, 2.0)));
        let rays = world.map(|p| truth.transform(&p));
        // Near the "danger cylinder" (the camera centre on the circumscribed cylinder of
        // the three points) P3P is ill-conditioned for every method: the Jacobian of the
        // three law-of-cosines equations in the ray distances becomes singular. Such
        // configurations are skipped; the conditioning bound keeps 1e-9 meaningful.
        let s: [f64; 3] = core::array::from_fn(|i| rays[i].norm());
        let y: [Vector3<f64>; 3] = core::array::from_fn(|i| rays[i] / s[i]);
        let mut jac = nalgebra::Matrix3::zeros();
        for (k, (a, b)) in [(1usize, 2usize), (0, 2), (0, 1)].into_iter().enumerate() {
            let c = y[a].dot(&y[b]);
            jac[(k, a)] = 2.0 * s[a] - 2.0 * s[b] * c;
            jac[(k, b)] = 2.0 * s[b] - 2.0 * s[a] * c;
        }
        let sv = jac.singular_values();
        prop_assume!(sv.min() > 1e-3 * sv.max());
        // A nearly collinear triplet leaves the rotation about its line ill-determined.
        let (u, v) = (world[1] - world[0], world[2] - world[0]);
        prop_assume!(u.cross(&v).norm() > 0.05 * u.norm() * v.norm());
        let sols = p3p(&[world[0], world[1], world[2]], &[rays[0], rays[1], rays[2]]).unwrap();
        prop_assert!(!sols.is_empty());
        let best = sols
            .iter()
            .map(|s| (s.r_cw.matrix() - truth.r_cw.matrix()).norm() + (s.t_cw - truth.t_cw).norm() / (1.0 + truth.t_cw.norm()))
            .fold(f64::INFINITY, f64::min);
        // 1e-8, not 1e-9: distant, narrow triplets (rays within a few degrees, the
        // thesis's façades 20–50 m away) lose digits in the ray angles; 1e-9 failed on
        // such cases (1.1e-9 to 3.1e-9 seen) that pass the conditioning gates above.
        prop_assert!(best < 1e-8, "best {best:e}");
        for s in &sols {
            prop_assert!((s.r_cw.matrix().determinant() - 1.0).abs() < 1e-12);
            for p in &world[..3] {
                prop_assert!(s.transform(p).z > 0.0);
            }
        }
        let chosen = p3p_disambiguated(&world, &rays).unwrap().unwrap();
        assert_pose_close(&chosen, &truth, 1e-8);
    }

    #[test]
    fn oi_never_panics_on_arbitrary_input(
        pts in prop::collection::vec((prop::array::uniform3(-1e3f64..1e3), prop::array::uniform2(-2.0f64..2.0)), 0..12),
    ) {
        let world: Vec<_> = pts.iter().map(|(p, _)| Vector3::from(*p)).collect();
        let image: Vec<_> = pts.iter().map(|(_, x)| Vector2::from(*x)).collect();
        if let Ok(sol) = solve_oi(&world, &image, Init::Auto, &OiConfig::default()) {
            prop_assert!(sol.pose.r_cw.matrix().iter().chain(sol.pose.t_cw.iter()).all(|v| v.is_finite()));
            prop_assert!((sol.pose.r_cw.matrix().determinant() - 1.0).abs() < 1e-9);
            for p in &world {
                prop_assert!(sol.pose.transform(p).z > 0.0);
            }
        }
    }
}

#[test]
fn tracking_start_converges_in_few_iterations() {
    let camera = Camera::ueye_ui_2220re();
    let mut rng = Rng::new(11);
    let scene = facade_scene(&mut rng, &camera, 42, 0.0, 0.0);
    let image = normalised(&camera, &scene.pixels);
    let cold = solve_oi(&scene.points_w, &image, Init::Auto, &OiConfig::default()).unwrap();
    let warm = solve_oi(
        &scene.points_w,
        &image,
        Init::Pose(scene.truth),
        &OiConfig::default(),
    )
    .unwrap();
    let (angle, centre) = pose_errors(&warm.pose, &scene.truth);
    assert!(angle < 1e-7 && centre < 1e-6, "{angle}° {centre} m");
    assert!(
        warm.iterations <= 2,
        "{} iterations from the true pose",
        warm.iterations
    );
    assert!(cold.iterations >= warm.iterations);
}

#[test]
fn degenerate_inputs_are_typed_errors() {
    let cfg = OiConfig::default();
    let line: Vec<_> = (0..6)
        .map(|i| Vector3::new(f64::from(i), 2.0 * f64::from(i), 1.0))
        .collect();
    let img: Vec<_> = (0..6)
        .map(|i| Vector2::new(0.01 * f64::from(i), 0.0))
        .collect();
    assert_eq!(
        solve_oi(&line, &img, Init::Auto, &cfg),
        Err(PoseError::Collinear)
    );
    assert_eq!(
        solve_oi(&line[..3], &img[..3], Init::Auto, &cfg),
        Err(PoseError::TooFewPoints { needed: 4, got: 3 })
    );
    assert_eq!(
        solve_oi(&line, &img[..5], Init::Auto, &cfg),
        Err(PoseError::LengthMismatch)
    );
    let mut nan = img.clone();
    nan[2].x = f64::NAN;
    assert_eq!(
        solve_oi(&line, &nan, Init::Auto, &cfg),
        Err(PoseError::NonFinite)
    );
    let same = [Vector3::zeros(); 4];
    assert_eq!(
        solve_oi(&same, &img[..4], Init::Auto, &cfg),
        Err(PoseError::Collinear)
    );
    let p = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
    ];
    let r = [Vector3::z(); 3];
    assert_eq!(p3p(&p, &r), Err(PoseError::DuplicatePoints));
    let q = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0),
    ];
    assert_eq!(p3p(&q, &r), Err(PoseError::Collinear));
    assert_eq!(
        p3p(
            &[Vector3::x(), Vector3::y(), Vector3::z()],
            &[Vector3::zeros(), Vector3::z(), Vector3::z()]
        ),
        Err(PoseError::NonFinite)
    );
    let bad = OiConfig::default().with_max_iterations(0);
    assert_eq!(
        solve_oi(&line, &img, Init::Auto, &bad),
        Err(PoseError::InvalidConfig)
    );
}
