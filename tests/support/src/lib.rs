//! Scene and noise generators shared by tests, benchmarks and evaluations (STYLE.md rule 8).
//!
//! World frame W: Z up, metres. The building's main façade is the plane y = 0, facing −y;
//! a wing façade turns back from its right end at 60°. Windows are recessed 0.3 m,
//! balconies stand 1 m out.

pub mod fake_mti;

use nalgebra::{Rotation3, Unit, Vector2, Vector3};
use rand_core::RngCore;
use relais_camera_model::Camera;
use relais_pose_oi::Pose;
use relais_ransac::SplitMix64;

/// A seeded random source with the distributions the tests need.
pub struct Rng(SplitMix64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::new(seed))
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// Gaussian with mean 0 and standard deviation `sigma` (Box–Muller).
    pub fn gaussian(&mut self, sigma: f64) -> f64 {
        let u1 = self.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The underlying generator (for APIs that take a `RngCore`).
    pub fn core(&mut self) -> &mut SplitMix64 {
        &mut self.0
    }
}

/// A random point on the building: main façade (30 m × 15 m) or wing (15 m), with relief.
pub fn building_point(rng: &mut Rng) -> Vector3<f64> {
    let relief = match rng.uniform(0.0, 1.0) {
        r if r < 0.3 => -0.3,
        r if r < 0.45 => 1.0,
        _ => 0.0,
    };
    let h = rng.uniform(0.0, 15.0);
    if rng.uniform(0.0, 1.0) < 0.75 {
        Vector3::new(rng.uniform(-15.0, 15.0), -relief, h)
    } else {
        // Wing: from (15, 0) going back at 60° from the main façade.
        let s = rng.uniform(0.0, 15.0);
        let (sin, cos) = 60f64.to_radians().sin_cos();
        let outward = Vector3::new(sin, -cos, 0.0);
        Vector3::new(15.0 + s * cos, s * sin, h) + outward * relief
    }
}

/// A hand-held camera 20–50 m from the façade at eye height, looking at the building.
pub fn camera_pose(rng: &mut Rng) -> Pose {
    let distance = rng.uniform(20.0, 50.0);
    let centre = Vector3::new(
        rng.uniform(-15.0, 20.0),
        -distance,
        1.6 + rng.uniform(-0.2, 0.2),
    );
    let target = Vector3::new(rng.uniform(-8.0, 12.0), 0.0, rng.uniform(3.0, 9.0));
    let forward = (target - centre).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        right.transpose(),
        down.transpose(),
        forward.transpose(),
    ]));
    let roll =
        Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::z()), rng.uniform(-0.1, 0.1));
    let r_cw = roll * r;
    Pose::new(r_cw, -(r_cw * centre))
}

/// A pose problem with known truth.
pub struct Scene {
    /// The true pose.
    pub truth: Pose,
    /// World points, metres.
    pub points_w: Vec<Vector3<f64>>,
    /// Observed pixels (noise and outliers included).
    pub pixels: Vec<Vector2<f64>>,
    /// Which observations are outliers.
    pub outlier: Vec<bool>,
}

/// `n` building points visible in `camera` from a random pose, pixels with Gaussian noise
/// of `noise_px` and a fraction `outlier_ratio` replaced by uniform pixels.
pub fn facade_scene(
    rng: &mut Rng,
    camera: &Camera,
    n: usize,
    noise_px: f64,
    outlier_ratio: f64,
) -> Scene {
    loop {
        let truth = camera_pose(rng);
        let mut points_w = Vec::with_capacity(n);
        let mut pixels = Vec::with_capacity(n);
        let mut attempts = 0;
        while points_w.len() < n && attempts < 50 * n {
            attempts += 1;
            let p = building_point(rng);
            let Ok(px) = camera.project(&truth.transform(&p)) else {
                continue;
            };
            if camera.contains(&px) {
                points_w.push(p);
                pixels.push(px + Vector2::new(rng.gaussian(noise_px), rng.gaussian(noise_px)));
            }
        }
        if points_w.len() < n {
            continue;
        }
        let n_out = (n as f64 * outlier_ratio).round() as usize;
        let mut outlier = vec![false; n];
        for i in 0..n_out {
            let w = f64::from(camera.width());
            let h = f64::from(camera.height());
            pixels[i] = Vector2::new(rng.uniform(0.0, w), rng.uniform(0.0, h));
            outlier[i] = true;
        }
        return Scene {
            truth,
            points_w,
            pixels,
            outlier,
        };
    }
}

/// Normalised, undistorted image points of a scene's pixels.
pub fn normalised(camera: &Camera, pixels: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    pixels
        .iter()
        .map(|p| {
            camera
                .undistort(p)
                .unwrap_or(Vector2::new(f64::NAN, f64::NAN))
        })
        .collect()
}

/// Rotation error (degrees) and camera-centre error (metres) of `pose` against `truth`.
pub fn pose_errors(pose: &Pose, truth: &Pose) -> (f64, f64) {
    let angle = relais_pose_oi::rotation_angle(&pose.r_cw, &truth.r_cw).to_degrees();
    (angle, (pose.camera_centre() - truth.camera_centre()).norm())
}

/// A procedural 8-bit texture: random bright and dark Gaussian blobs of several sizes on
/// a mid-grey background, with corners from random rectangles — blobs for SURF, corners
/// for Harris. Deterministic for a seed.
pub fn texture(width: usize, height: usize, seed: u64) -> Vec<u8> {
    let mut rng = Rng::new(seed);
    let mut img = vec![128.0f32; width * height];
    let area = (width * height) as f64;
    let rects = (area / 1200.0) as usize + 4;
    for _ in 0..rects {
        let (x0, y0) = (
            rng.uniform(0.0, width as f64) as usize,
            rng.uniform(0.0, height as f64) as usize,
        );
        let (rw, rh) = (
            rng.uniform(4.0, 40.0) as usize,
            rng.uniform(4.0, 40.0) as usize,
        );
        let v = rng.uniform(-60.0, 60.0) as f32;
        for y in y0..(y0 + rh).min(height) {
            for x in x0..(x0 + rw).min(width) {
                img[y * width + x] += v;
            }
        }
    }
    let blobs = (area / 500.0) as usize + 8;
    for _ in 0..blobs {
        let (cx, cy) = (
            rng.uniform(0.0, width as f64),
            rng.uniform(0.0, height as f64),
        );
        let sigma = rng.uniform(1.5, 10.0);
        let amp = rng.uniform(-90.0, 90.0);
        let r = (3.0 * sigma) as isize;
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (cx as isize + dx, cy as isize + dy);
                if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                    continue;
                }
                let d2 = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
                img[y as usize * width + x as usize] +=
                    (amp * (-d2 / (2.0 * sigma * sigma)).exp()) as f32;
            }
        }
    }
    img.iter()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// `image` warped by the homography `h` (mapping source pixels to destination pixels),
/// bilinear, 128 outside the source.
pub fn warp(image: &[u8], width: usize, height: usize, h: &nalgebra::Matrix3<f64>) -> Vec<u8> {
    let inv = h.try_inverse().expect("invertible homography");
    let mut out = vec![128u8; width * height];
    for y in 0..height {
        for x in 0..width {
            let p = inv * nalgebra::Vector3::new(x as f64, y as f64, 1.0);
            let (sx, sy) = (p.x / p.z, p.y / p.z);
            if sx < 0.0 || sy < 0.0 || sx > (width - 1) as f64 || sy > (height - 1) as f64 {
                continue;
            }
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
            let (fx, fy) = (sx - x0 as f64, sy - y0 as f64);
            let at = |x: usize, y: usize| f64::from(image[y * width + x]);
            let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
            let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
            out[y * width + x] = (top * (1.0 - fy) + bottom * fy).round() as u8;
        }
    }
    out
}

/// Runs the program `bin` with `args` and `input` on standard input; returns the exit
/// code, standard output and standard error. A program that exits on a usage error
/// before reading its input closes the pipe: that is not a failure of the test.
pub fn run_with_stdin(bin: &str, args: &[&str], input: &[u8]) -> (Option<i32>, String, String) {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run the program");
    if let Err(e) = child.stdin.take().expect("stdin").write_all(input) {
        assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe, "{e}");
    }
    let out = child.wait_with_output().expect("wait");
    (
        out.status.code(),
        String::from_utf8(out.stdout).expect("utf-8"),
        String::from_utf8(out.stderr).expect("utf-8"),
    )
}
