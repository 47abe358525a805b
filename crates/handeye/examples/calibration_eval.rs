//! IMU ↔ camera calibration under the MTi noise the thesis measured (Table 4.2,
//! configuration 1: 1.64° / 1.35° / 5.43° about X / Y / Z) and 0.5° of vision noise:
//! the thesis's method, gravity alignment, Park and Tsai (the same data as an AX = XB
//! problem), each against the geodesic least-squares optimum; then the online R_GW update.
//! `cargo run --release -p relais-handeye --example calibration_eval` prints the tables
//! of docs/calibration.md.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Rotation3, Vector3};
use relais_handeye::so3::{distance_deg, exp, log};
use relais_handeye::{
    hand_eye, imu_camera_gravity, imu_camera_thesis, HandEyeMethod, OnlineRgw, OrientationPair,
    Rigid,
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

/// The geodesic least-squares optimum over (R_CI, θ_GW): Gauss–Newton with numeric
/// Jacobians from a starting estimate.
fn geodesic_optimum(
    pairs: &[OrientationPair],
    start: Rotation3<f64>,
    theta0: f64,
) -> Rotation3<f64> {
    let residuals = |r: &Rotation3<f64>, t: f64| -> Vec<f64> {
        pairs
            .iter()
            .flat_map(|p| {
                let e = log(&(p.r_cw.inverse() * (r * p.r_ig * rz(t))));
                [e.x, e.y, e.z]
            })
            .collect()
    };
    let (mut r, mut t) = (start, theta0);
    for _ in 0..20 {
        let f0 = residuals(&r, t);
        let h = 1e-7;
        let mut jac = vec![[0.0; 4]; f0.len()];
        for k in 0..4 {
            let (rk, tk) = if k < 3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                (exp(&d) * r, t)
            } else {
                (r, t + h)
            };
            let fk = residuals(&rk, tk);
            for (row, (a, b)) in jac.iter_mut().zip(fk.iter().zip(&f0)) {
                row[k] = (a - b) / h;
            }
        }
        let mut jtj = nalgebra::Matrix4::<f64>::zeros();
        let mut jtf = nalgebra::Vector4::<f64>::zeros();
        for (row, f) in jac.iter().zip(&f0) {
            let j = nalgebra::Vector4::from(*row);
            jtj += j * j.transpose();
            jtf += j * *f;
        }
        let Some(step) = jtj.try_inverse().map(|m| -(m * jtf)) else {
            break;
        };
        r = exp(&Vector3::new(step[0], step[1], step[2])) * r;
        t += step[3];
        if step.norm() < 1e-12 {
            break;
        }
    }
    r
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
        "geodesic optimum",
    ];
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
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
        let gravity = imu_camera_gravity(&pairs).unwrap();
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
        let daniilidis =
            hand_eye(&g, &c, HandEyeMethod::Daniilidis).map(|x| x.cam2gripper.r.inverse());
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
        let optimum = geodesic_optimum(&pairs, thesis.r_ci, thesis.theta_gw_deg.to_radians());
        for (k, r) in [
            Ok(thesis.r_ci),
            Ok(gravity.r_ci),
            park,
            tsai,
            horaud,
            andreff,
            daniilidis,
            shah,
            Ok(optimum),
        ]
        .into_iter()
        .enumerate()
        {
            if let Ok(r) = r {
                errors[k].push(distance_deg(&r, &r_ci));
            }
        }
        // Online R_GW: a heading that drifts by up to ±8° near the building.
        let mut online = OnlineRgw::new(&thesis);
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
                    r_cw: noise(&mut rng, 0.5, 0.5, 0.5) * truth,
                    r_ig: observed,
                })
                .unwrap();
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (mean, v[v.len() / 2], v[v.len() * 9 / 10])
    };
    let optimum_mean = stats(&mut errors[8].clone()).0;
    println!("| method | mean R_CI error | median | 90th percentile | mean / optimum's |");
    println!("|---|---:|---:|---:|---:|");
    for (name, e) in names.iter().zip(errors.iter_mut()) {
        let (mean, median, p90) = stats(e);
        println!(
            "| {name} | {mean:.3}° | {median:.3}° | {p90:.3}° | {:.2} |",
            mean / optimum_mean
        );
    }
    let (b, bm, _) = stats(&mut online_before);
    let (a, am, _) = stats(&mut online_after);
    println!();
    println!("| R_GW | mean orientation error | median |");
    println!("|---|---:|---:|");
    println!("| fixed at calibration | {b:.2}° | {bm:.2}° |");
    println!("| updated at every valid vision frame (used for the next) | {a:.2}° | {am:.2}° |");
}
