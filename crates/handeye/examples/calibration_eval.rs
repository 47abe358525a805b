//! IMU ↔ camera calibration under the MTi noise the thesis measured (Table 4.2,
//! configuration 1: 1.64° / 1.35° / 5.43° about X / Y / Z) and 0.5° of vision noise:
//! the thesis's method, gravity alignment, Park and Tsai (the same data as an AX = XB
//! problem), each against the geodesic least-squares optimum; then the online R_GW update.
//! `cargo run --release -p relais-handeye --example calibration_eval` prints the tables
//! of docs/calibration.md.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Rotation3, Vector3};
use relais_handeye::so3::distance_deg;
use relais_handeye::{
    hand_eye, imu_camera_gravity, imu_camera_thesis, refine_imu_camera, theta_gw, HandEyeMethod,
    ImuCamera, OnlineRgw, OrientationPair, Rigid,
};
use relais_test_support::Rng;

fn noise(rng: &mut Rng, sx: f64, sy: f64, sz: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(
        rng.gaussian(sx.to_radians()),
        rng.gaussian(sy.to_radians()),
        rng.gaussian(sz.to_radians()),
    )
}

fn rz(t: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), t)
}

/// An R_CI estimate refined to the geodesic optimum over (R_CI, θ_GW), θ started from the
/// circular mean of the per-pair angles.
fn refined(pairs: &[OrientationPair], r_ci: Rotation3<f64>) -> Rotation3<f64> {
    let (mut s, mut c) = (0.0, 0.0);
    for p in pairs {
        let t = theta_gw(p, &r_ci);
        s += t.sin();
        c += t.cos();
    }
    let start = ImuCamera {
        r_ci,
        r_gw: rz(s.atan2(c)),
        theta_gw_deg: s.atan2(c).to_degrees(),
        theta_spread_deg: 0.0,
        residual_deg: 0.0,
    };
    refine_imu_camera(pairs, &start, 20).map_or(r_ci, |r| r.r_ci)
}

/// R_CI by each of the methods of `NAMES` from the same pairs (`None` where one fails).
fn estimates(pairs: &[OrientationPair]) -> [Option<Rotation3<f64>>; 9] {
    let thesis = imu_camera_thesis(pairs).ok().map(|t| t.r_ci);
    let gravity = imu_camera_gravity(pairs).ok().map(|g| g.r_ci);
    // The same observations as AX = XB: gripper = IMU in G, target = world in camera.
    let g: Vec<Rigid> = pairs
        .iter()
        .map(|p| Rigid {
            r: p.r_ig.inverse(),
            t: Vector3::zeros(),
        })
        .collect();
    let c: Vec<Rigid> = pairs
        .iter()
        .map(|p| Rigid {
            r: p.r_cw,
            t: Vector3::zeros(),
        })
        .collect();
    let park = hand_eye(&g, &c, HandEyeMethod::Park).map(|x| x.cam2gripper.r.inverse());
    let tsai = hand_eye(
        &g,
        &c,
        HandEyeMethod::Tsai {
            pair_range_deg: relais_handeye::TSAI_OPENCV_RANGE_DEG,
        },
    )
    .map(|x| x.cam2gripper.r.inverse());
    let horaud = hand_eye(&g, &c, HandEyeMethod::Horaud).map(|x| x.cam2gripper.r.inverse());
    let andreff = hand_eye(&g, &c, HandEyeMethod::Andreff).map(|x| x.cam2gripper.r.inverse());
    let daniilidis = hand_eye(&g, &c, HandEyeMethod::Daniilidis).map(|x| x.cam2gripper.r.inverse());
    let world2cam: Vec<Rigid> = pairs
        .iter()
        .map(|p| Rigid {
            r: p.r_cw,
            t: Vector3::zeros(),
        })
        .collect();
    let base2imu: Vec<Rigid> = pairs
        .iter()
        .map(|p| Rigid {
            r: p.r_ig,
            t: Vector3::zeros(),
        })
        .collect();
    let shah = relais_handeye::robot_world_shah(&world2cam, &base2imu).map(|rw| rw.z.r);
    let axes = hand_eye(&g, &c, HandEyeMethod::AxisAlignment).map(|x| x.cam2gripper.r.inverse());
    [
        thesis,
        gravity,
        park.ok(),
        tsai.ok(),
        horaud.ok(),
        andreff.ok(),
        daniilidis.ok(),
        shah.ok(),
        axes.ok(),
    ]
}

/// One trial of the online R_GW: 30 frames while the MTi's heading drifts by up to ±8°
/// near the building; the orientation errors with R_GW fixed at calibration and
/// updated at every valid vision frame.
fn online_trial(
    rng: &mut Rng,
    thesis: &ImuCamera,
    r_ci: Rotation3<f64>,
    theta: f64,
    online_before: &mut Vec<f64>,
    online_after: &mut Vec<f64>,
) {
    let mut online = OnlineRgw::new(thesis);
    let mut drift = 0.0f64;
    for _ in 0..30 {
        drift = (drift + rng.gaussian(1.0f64.to_radians())).clamp(-0.14, 0.14);
        let r_ig = Rotation3::from_euler_angles(
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-3.1, 3.1),
        );
        let truth = r_ci * r_ig * rz(theta);
        // The MTi's heading error moves the whole G frame: R_IG observed = R_IG R_z(drift).
        let observed = r_ig * rz(drift);
        let fixed = thesis.r_ci * observed * thesis.r_gw;
        online_before.push(distance_deg(&fixed, &truth));
        online_after.push(distance_deg(&online.predict(&observed), &truth));
        online
            .update(&OrientationPair {
                r_cw: noise(rng, 0.5, 0.5, 0.5) * truth,
                r_ig: observed,
            })
            .unwrap();
    }
}

fn main() {
    let mut rng = Rng::new(42);
    let trials = 300;
    let names = [
        "thesis",
        "gravity",
        "Park",
        "Tsai (OpenCV's pair filter)",
        "Horaud",
        "Andreff",
        "Daniilidis",
        "Shah (robot-world, OpenCV's SHAH)",
        "axis alignment (Horn / Davenport)",
    ];
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut refined_errors: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut optimum_errors: Vec<f64> = Vec::new();
    let mut online_before = Vec::new();
    let mut online_after = Vec::new();
    for _ in 0..trials {
        let r_ci = Rotation3::from_euler_angles(
            rng.uniform(-3.1, 3.1),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-3.1, 3.1),
        );
        let theta = rng.uniform(-3.1, 3.1);
        let pairs: Vec<OrientationPair> = (0..12)
            .map(|_| {
                let r_ig = Rotation3::from_euler_angles(
                    rng.uniform(-0.5, 0.5),
                    rng.uniform(-0.5, 0.5),
                    rng.uniform(-3.1, 3.1),
                );
                let r_cw = r_ci * r_ig * rz(theta);
                OrientationPair {
                    r_cw: noise(&mut rng, 0.5, 0.5, 0.5) * r_cw,
                    r_ig: noise(&mut rng, 1.6366, 1.3493, 5.4312) * r_ig,
                }
            })
            .collect();
        let thesis = imu_camera_thesis(&pairs).unwrap();
        let optimum = refined(&pairs, thesis.r_ci);
        optimum_errors.push(distance_deg(&optimum, &r_ci));
        for (k, r) in estimates(&pairs).into_iter().enumerate() {
            if let Some(r) = r {
                errors[k].push(distance_deg(&r, &r_ci));
                refined_errors[k].push(distance_deg(&refined(&pairs, r), &r_ci));
            }
        }
        online_trial(
            &mut rng,
            &thesis,
            r_ci,
            theta,
            &mut online_before,
            &mut online_after,
        );
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (mean, v[v.len() / 2], v[v.len() * 9 / 10])
    };
    let (optimum_mean, optimum_median, optimum_p90) = stats(&mut optimum_errors);
    println!(
        "| method | mean R_CI error | median | 90th percentile | mean / optimum's | refined: mean | refined / optimum's |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for ((name, e), f) in names
        .iter()
        .zip(errors.iter_mut())
        .zip(refined_errors.iter_mut())
    {
        let (mean, median, p90) = stats(e);
        let (fmean, _, _) = stats(f);
        println!(
            "| {name} | {mean:.3}° | {median:.3}° | {p90:.3}° | {:.2} | {fmean:.3}° | {:.2} |",
            mean / optimum_mean,
            fmean / optimum_mean
        );
    }
    println!(
        "| geodesic optimum | {optimum_mean:.3}° | {optimum_median:.3}° | {optimum_p90:.3}° | 1.00 | | |"
    );
    let (b, bm, _) = stats(&mut online_before);
    let (a, am, _) = stats(&mut online_after);
    println!();
    println!("| R_GW | mean orientation error | median |");
    println!("|---|---:|---:|");
    println!("| fixed at calibration | {b:.2}° | {bm:.2}° |");
    println!("| updated at every valid vision frame (used for the next) | {a:.2}° | {am:.2}° |");
}
