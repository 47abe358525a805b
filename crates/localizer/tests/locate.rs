//! Model building and single-image localisation on rendered views of the simulated
//! building: the pose found from scratch, and "no pose" (never a wrong one) for an image
//! the model does not hold, a model whose points were moved, and bad input.

use nalgebra::Vector3;
use relais_features::ImageView;
use relais_localizer::locate::{
    rotation_between_deg, LocateConfig, LocateError, LocateModel, Locator, ModelFeature, Prior,
};
use relais_localizer::model_build::{build_from_views, BuildConfig, PosedView};
use relais_pose_oi::Pose;
use relais_sim::{Scenario, World};

const W: usize = 768;
const H: usize = 576;

fn world() -> World {
    World::new(Scenario::default_with(2010, 60.0).unwrap()).unwrap()
}

fn frame(w: &mut World, k: usize) -> Vec<u8> {
    let mut img = vec![0u8; W * H];
    w.render(k, &mut img);
    img
}

fn view(img: &[u8]) -> ImageView<'_, u8> {
    ImageView::new(img, W, H, W).unwrap()
}

/// A model built from frames `a` and `b` at their true poses.
fn model(w: &mut World, a: usize, b: usize) -> LocateModel {
    let (ia, ib) = (frame(w, a), frame(w, b));
    let views = [
        PosedView {
            image: view(&ia),
            pose: w.pose(a),
        },
        PosedView {
            image: view(&ib),
            pose: w.pose(b),
        },
    ];
    let built = build_from_views(w.camera(), &views, &BuildConfig::default()).unwrap();
    assert!(built.len() > 100, "{} points", built.len());
    // Every point lies on the building (façades at y = 0 or x = const): close to a
    // model point of the scene's wireframe plane, within the triangulation's error.
    let mut m = LocateModel::default();
    for (i, p) in built.iter().enumerate() {
        m.points.push(p.p_w);
        for o in &p.observations {
            m.features.push(ModelFeature {
                point: i,
                descriptor: o.feature.descriptor,
                dark_blob: o.feature.dark_blob,
            });
        }
    }
    m
}

fn errors(a: &Pose, b: &Pose) -> (f64, f64) {
    (
        rotation_between_deg(a, b),
        (a.camera_centre() - b.camera_centre()).norm(),
    )
}

#[test]
fn a_rendered_view_is_located_from_scratch_and_near_a_prior() {
    let mut w = world();
    let m = model(&mut w, 0, 30);
    let locator = Locator::new(*w.camera(), m, LocateConfig::default()).unwrap();
    for k in [15, 50] {
        let img = frame(&mut w, k);
        let truth = w.pose(k);
        let found = locator.locate(&view(&img), None).unwrap();
        let (rot, pos) = errors(&found.pose, &truth);
        assert!(rot < 0.3 && pos < 0.15, "frame {k}: {rot}° {pos} m");
        assert!(found.inliers.len() >= 15 && found.rms_px < 2.0);
        // With a prior 0.5 m and 2° off, the same pose.
        let off = Pose::new(
            nalgebra::Rotation3::from_euler_angles(0.0, 0.02, 0.02) * truth.r_cw,
            truth.t_cw + Vector3::new(0.3, 0.0, 0.4),
        );
        let prior = Prior {
            pose: off,
            sigma_m: 0.5,
            sigma_deg: 2.0,
        };
        let near = locator.locate(&view(&img), Some(&prior)).unwrap();
        let (rot, pos) = errors(&near.pose, &truth);
        assert!(
            rot < 0.3 && pos < 0.15,
            "frame {k} with prior: {rot}° {pos} m"
        );
        // A prior far from the truth with a small σ: refused, not followed.
        let wrong = Prior {
            pose: Pose::new(truth.r_cw, truth.t_cw + Vector3::new(3.0, 0.0, 0.0)),
            sigma_m: 0.2,
            sigma_deg: 1.0,
        };
        assert!(matches!(
            locator.locate(&view(&img), Some(&wrong)),
            Err(LocateError::NoPose(_))
        ));
    }
}

#[test]
fn no_pose_for_an_image_the_model_does_not_hold_or_a_corrupted_model() {
    let mut w = world();
    let m = model(&mut w, 0, 30);
    let camera = *w.camera();
    // The same image turned upside down: the same texture, no consistent pose.
    let mut img = frame(&mut w, 15);
    img.reverse();
    let locator = Locator::new(camera, m.clone(), LocateConfig::default()).unwrap();
    assert!(matches!(
        locator.locate(&view(&img), None),
        Err(LocateError::NoPose(_))
    ));
    // Pure noise.
    let mut state = 12345u64;
    let noise: Vec<u8> = (0..W * H)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect();
    assert!(matches!(
        locator.locate(&view(&noise), None),
        Err(LocateError::NoPose(_))
    ));
    // The model's points shuffled: descriptors now name the wrong 3D points.
    let mut shuffled = m.clone();
    let n = shuffled.points.len();
    shuffled.points.rotate_left(n / 3);
    let locator = Locator::new(camera, shuffled, LocateConfig::default()).unwrap();
    let img = frame(&mut w, 15);
    match locator.locate(&view(&img), None) {
        Err(LocateError::NoPose(_)) => {}
        Ok(found) => {
            let (rot, pos) = errors(&found.pose, &w.pose(15));
            panic!("a pose from a shuffled model: {rot}° {pos} m off");
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn bad_input_is_refused_by_name() {
    let w = world();
    let camera = *w.camera();
    assert!(matches!(
        Locator::new(camera, LocateModel::default(), LocateConfig::default()),
        Err(LocateError::EmptyModel)
    ));
    let d = relais_features::surf::Descriptor([0.1; 64]);
    let bad = LocateModel {
        points: vec![Vector3::new(f64::NAN, 0.0, 0.0)],
        features: vec![ModelFeature {
            point: 0,
            descriptor: d,
            dark_blob: false,
        }],
    };
    assert!(matches!(
        Locator::new(camera, bad, LocateConfig::default()),
        Err(LocateError::InvalidModel { index: 0 })
    ));
    let dangling = LocateModel {
        points: vec![Vector3::zeros()],
        features: vec![ModelFeature {
            point: 3,
            descriptor: d,
            dark_blob: false,
        }],
    };
    assert!(matches!(
        Locator::new(camera, dangling.clone(), LocateConfig::default()),
        Err(LocateError::InvalidModel { index: 0 })
    ));
    let ok = LocateModel {
        points: vec![Vector3::zeros()],
        features: vec![ModelFeature {
            point: 0,
            descriptor: d,
            dark_blob: false,
        }],
    };
    for config in [
        LocateConfig {
            ratio: 1.5,
            ..LocateConfig::default()
        },
        LocateConfig {
            ransac_px: f64::NAN,
            ..LocateConfig::default()
        },
        LocateConfig {
            min_inliers: 2,
            ..LocateConfig::default()
        },
    ] {
        assert!(matches!(
            Locator::new(camera, ok.clone(), config),
            Err(LocateError::InvalidConfig)
        ));
    }
    let locator = Locator::new(camera, ok, LocateConfig::default()).unwrap();
    let small = vec![0u8; 100 * 100];
    assert!(matches!(
        locator.locate(&ImageView::new(&small, 100, 100, 100).unwrap(), None),
        Err(LocateError::ImageSize { .. })
    ));
    let img = vec![0u8; W * H];
    let prior = Prior {
        pose: w.pose(0),
        sigma_m: -1.0,
        sigma_deg: 1.0,
    };
    assert!(matches!(
        locator.locate(&view(&img), Some(&prior)),
        Err(LocateError::InvalidPrior)
    ));
}

/// With no MTi and no GPS there is no assistance pose to re-initialise from: a localizer
/// with a locator finds the pose from the image alone. Through the default script's total
/// occlusion (19–23 s), vision comes back within a second of its end, and no vision pose
/// is far from the truth.
#[test]
fn vision_comes_back_after_a_total_occlusion_without_sensors() {
    use relais_localizer::{
        Calibration, ImuTrack, Localizer, LocalizerError, ModelPoint, Relocation, Settings,
        VisionModel,
    };
    use relais_supply_fsm::{Source, SupervisorConfig};
    let mut w = world();
    let m = model(&mut w, 130, 260);
    let points: Vec<ModelPoint> = m
        .points
        .iter()
        .map(|p| ModelPoint {
            p_w: *p,
            plane: 0,
            descriptor: None,
        })
        .collect();
    let locator = Locator::new(*w.camera(), m, LocateConfig::default()).unwrap();
    let new = |points: Vec<ModelPoint>, locator: Option<Locator>| {
        Localizer::new(
            *w.camera(),
            Calibration::identity(),
            VisionModel {
                points,
                locator,
                shared_points: true,
            },
            ImuTrack::default(),
            Vec::new(),
            Settings::default(),
            SupervisorConfig::default(),
        )
    };
    // Without descriptors and without a locator there is nothing to start from.
    assert!(matches!(
        new(points.clone(), None),
        Err(LocalizerError::EmptyModel)
    ));
    assert!(matches!(
        new(points[1..].to_vec(), Some(locator.clone())),
        Err(LocalizerError::LocatorMismatch { .. })
    ));
    let mut localizer = new(points, Some(locator)).unwrap();
    let (first, last) = (170, 260);
    let start = w.pose(first);
    let (mut back, mut located, mut worst) = (None, 0, (0.0f64, 0.0f64));
    for k in first..last {
        let img = frame(&mut w, k);
        let t = k as f64 / 10.0;
        let rec = localizer.process(t, &img, (k == first).then_some(&start));
        located += usize::from(matches!(rec.relocation, Some(Relocation::Located { .. })));
        if rec.output.source == Source::Vision {
            let (rot, pos) = errors(&rec.output.pose.unwrap(), &w.pose(k));
            worst = (worst.0.max(rot), worst.1.max(pos));
            if t >= 23.0 && back.is_none() {
                back = Some(t);
            }
        }
        if (19.5..23.0).contains(&t) {
            assert_ne!(
                rec.output.source,
                Source::Vision,
                "t = {t}: vision in the occlusion"
            );
        }
    }
    eprintln!("vision back at {back:?}, {located} frames located, worst {worst:?}");
    assert!(back.is_some_and(|t| t <= 24.0), "vision back at {back:?}");
    assert!(located >= 2, "{located} frames located");
    assert!(
        worst.0 < 1.0 && worst.1 < 0.3,
        "worst vision pose {worst:?}"
    );
}
