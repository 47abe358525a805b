//! Perspective rendering of the scene through the camera model (distortion included):
//! per-pixel rays from the undistorted image plane, nearest façade or ground hit,
//! trilinear texture sampling by footprint, sky above. Photometric changes, occluders,
//! motion blur and sensor noise are applied per frame.

use nalgebra::{Rotation3, Vector3};
use relais_camera_model::Camera;
use relais_pose_oi::Pose;

use crate::rng::Rng;
use crate::scene::Scene;
use crate::texture::fractal_noise;

/// Something in front of the lens, in pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Occluder {
    /// An axis-aligned rectangle (a passer-by, a sheet covering the façade).
    Rect {
        /// Left, px.
        x0: f64,
        /// Top, px.
        y0: f64,
        /// Right, px.
        x1: f64,
        /// Bottom, px.
        y1: f64,
    },
    /// An ellipse (a hand near the lens).
    Ellipse {
        /// Centre x, px.
        cx: f64,
        /// Centre y, px.
        cy: f64,
        /// Semi-axis x, px.
        rx: f64,
        /// Semi-axis y, px.
        ry: f64,
    },
}

impl Occluder {
    fn covers(&self, x: f64, y: f64) -> bool {
        match *self {
            Occluder::Rect { x0, y0, x1, y1 } => x >= x0 && x < x1 && y >= y0 && y < y1,
            Occluder::Ellipse { cx, cy, rx, ry } => {
                let (dx, dy) = ((x - cx) / rx, (y - cy) / ry);
                dx * dx + dy * dy <= 1.0
            }
        }
    }
}

/// Per-frame image effects.
#[derive(Debug, Clone, PartialEq)]
pub struct Effects {
    /// Multiplicative gain on the radiance (brightness drop < 1).
    pub gain: f64,
    /// Gamma applied after the gain: I′ = 255 (I / 255)^γ.
    pub gamma: f64,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma: f64,
    /// Occluders, drawn over the scene with their own texture.
    pub occluders: Vec<Occluder>,
    /// Poses to average for motion blur (empty: none).
    pub blur_poses: Vec<Pose>,
    /// Seed of the noise for this frame.
    pub noise_seed: u64,
}

impl Default for Effects {
    fn default() -> Self {
        Effects {
            gain: 1.0,
            gamma: 1.0,
            noise_sigma: 2.0,
            occluders: Vec::new(),
            blur_poses: Vec::new(),
            noise_seed: 0,
        }
    }
}

/// A renderer for one camera: the rays of every pixel, computed once.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    /// Unit ray per pixel in the camera frame (from the undistorted image plane),
    /// row-major; NaN outside the distortion model's domain.
    rays: Vec<[f64; 3]>,
    radiance: Vec<f32>,
    /// The occluders' own texture, per pixel.
    occluder_texture: Vec<f32>,
}

impl Renderer {
    /// The renderer of `camera`.
    pub fn new(camera: Camera) -> Self {
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let mut rays = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let px = nalgebra::Vector2::new(x as f64, y as f64);
                rays.push(match camera.undistort(&px) {
                    Ok(n) => {
                        let r = Vector3::new(n.x, n.y, 1.0).normalize();
                        [r.x, r.y, r.z]
                    }
                    Err(_) => [f64::NAN; 3],
                });
            }
        }
        let mut occluder_texture = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                occluder_texture.push(
                    (70.0 + 90.0 * fractal_noise(x as f64, y as f64, 40.0, 4, 0x0CC1)) as f32,
                );
            }
        }
        Renderer {
            camera,
            rays,
            radiance: vec![0.0; w * h],
            occluder_texture,
        }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Image width, px.
    pub fn width(&self) -> usize {
        self.camera.width() as usize
    }

    /// Image height, px.
    pub fn height(&self) -> usize {
        self.camera.height() as usize
    }

    fn radiance_into(&mut self, scene: &Scene, pose: &Pose, weight: f32) {
        let r_wc: Rotation3<f64> = pose.r_cw.inverse();
        let c = pose.camera_centre();
        let focal = self.camera.intrinsics().fx;
        let facades: Vec<_> = scene
            .facades
            .iter()
            .map(|f| (f, f.normal.dot(&(f.origin - c))))
            .collect();
        for (i, ray) in self.rays.iter().enumerate() {
            if !ray[0].is_finite() {
                self.radiance[i] += weight * 20.0;
                continue;
            }
            let d = r_wc * Vector3::new(ray[0], ray[1], ray[2]);
            let mut best = f64::INFINITY;
            let mut value = 0.0f32;
            for (f, offset) in &facades {
                let cos = f.normal.dot(&d);
                if cos > -1e-6 || *offset > 0.0 {
                    continue;
                }
                let t = offset / cos;
                if !(t > 0.0 && t < best) {
                    continue;
                }
                let p = c + d * t;
                let uv = f.uv(&p);
                if uv.x < 0.0 || uv.x > f.width || uv.y < 0.0 || uv.y > f.height {
                    continue;
                }
                best = t;
                let footprint = t / (focal * (-cos).sqrt());
                value = f.texture.sample(uv.x, uv.y, footprint);
            }
            if best.is_infinite() {
                if d.z < -1e-6 && c.z > 0.0 {
                    let t = -c.z / d.z;
                    if t < 400.0 {
                        let p = c + d * t;
                        let footprint = t / (focal * (-d.z).sqrt());
                        value = scene.ground.sample(p.x, p.y, footprint);
                    } else {
                        value = 110.0;
                    }
                } else {
                    // Sky: brighter towards the zenith.
                    value = (190.0 + 50.0 * d.z.clamp(0.0, 1.0)) as f32;
                }
            }
            self.radiance[i] += weight * value;
        }
    }

    /// Renders the scene seen from `pose` (R_CW, t_CW) with `effects` into `out`
    /// (row-major grey, width × height).
    ///
    /// # Panics
    /// Never for a valid pose; `out` shorter than the image is filled only partly.
    pub fn render(&mut self, scene: &Scene, pose: &Pose, effects: &Effects, out: &mut [u8]) {
        self.radiance.fill(0.0);
        if effects.blur_poses.is_empty() {
            self.radiance_into(scene, pose, 1.0);
        } else {
            let w = 1.0 / effects.blur_poses.len() as f32;
            for p in &effects.blur_poses {
                self.radiance_into(scene, p, w);
            }
        }
        let (w, h) = (self.width(), self.height());
        let mut rng = Rng::new(effects.noise_seed, 0xF00D);
        let inv_gamma = effects.gamma;
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let (fx, fy) = (x as f64, y as f64);
                let mut v = f64::from(self.radiance[i]);
                if effects.occluders.iter().any(|o| o.covers(fx, fy)) {
                    v = f64::from(self.occluder_texture[i]);
                }
                v *= effects.gain;
                if inv_gamma != 1.0 {
                    v = 255.0 * (v.max(0.0) / 255.0).powf(inv_gamma);
                }
                if effects.noise_sigma > 0.0 {
                    v += effects.noise_sigma * rng.fast_normal();
                }
                if let Some(o) = out.get_mut(i) {
                    *o = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}
