//! The building: textured façades at different angles (so model points are not
//! coplanar), a ground plane, 3D model points at the window crosses, and a wireframe.
//! World frame W: X along the main façade, Y into the building, Z up; metres.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::rng::Rng;
use crate::texture::{self, Texture, Window};

/// A vertical rectangular façade.
#[derive(Debug, Clone)]
pub struct Facade {
    /// Bottom-left corner (seen from outside), W.
    pub origin: Vector3<f64>,
    /// Unit horizontal direction along the façade, W.
    pub u_axis: Vector3<f64>,
    /// Outward unit normal, W (towards the street).
    pub normal: Vector3<f64>,
    /// Width, m.
    pub width: f64,
    /// Height, m.
    pub height: f64,
    /// The texture (u right, v down from the top-left corner).
    pub texture: Texture,
    /// Its windows.
    pub windows: Vec<Window>,
}

impl Facade {
    /// The W point at texture coordinates (u, v), metres from the top-left corner.
    pub fn point(&self, u: f64, v: f64) -> Vector3<f64> {
        self.origin + self.u_axis * u + Vector3::z() * (self.height - v)
    }

    /// Texture coordinates of a W point on the façade's plane.
    pub fn uv(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let d = p - self.origin;
        Vector2::new(d.dot(&self.u_axis), self.height - d.z)
    }
}

/// A 3D point of the model (a window cross) with the façade it lies on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelPoint {
    /// Position in W, m.
    pub p_w: [f64; 3],
    /// Index of its façade.
    pub facade: usize,
}

/// The whole scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The façades.
    pub facades: Vec<Facade>,
    /// The ground texture (plane Z = 0), repeated.
    pub ground: Texture,
    /// Model points.
    pub points: Vec<ModelPoint>,
    /// Wireframe segments in W (façade outlines and window frames).
    pub wireframe: Vec<[[f64; 3]; 2]>,
}

/// Façade footprints: (start x, start y, end x, end y, height), W metres.
const LAYOUT: [(f64, f64, f64, f64, f64); 3] = [
    (0.0, 0.0, 24.0, 0.0, 12.0),
    (24.0, 0.0, 31.0, -6.0, 12.0),
    (-7.0, -5.0, 0.0, 0.0, 9.0),
];

/// Texel size of the façades, m.
const TEXEL_M: f64 = 0.02;

fn windows_for(width: f64, height: f64, rng: &mut Rng) -> Vec<Window> {
    let (ww, wh) = (1.2, 1.6);
    let cols = ((width - 1.6) / 2.9).floor().max(1.0) as usize;
    let margin = (width - cols as f64 * 2.9) / 2.0 + (2.9 - ww) / 2.0;
    let rows = ((height - 1.0) / 2.8).floor().max(1.0) as usize;
    let mut out = Vec::new();
    // On the 2 cm texel grid, so the pane edges (and the cross) fall between texels.
    let snap = |x: f64| (x / TEXEL_M).round() * TEXEL_M;
    // Real façades are not perfect lattices: bays and floors vary by up to ±0.35 m and
    // ±0.2 m, so a pose shifted by one window does not put every window on a window.
    let col_jitter: Vec<f64> = (0..cols).map(|_| rng.range(-0.35, 0.35)).collect();
    let row_jitter: Vec<f64> = (0..rows).map(|_| rng.range(-0.2, 0.2)).collect();
    for (r, dv) in row_jitter.iter().enumerate() {
        for (c, du) in col_jitter.iter().enumerate() {
            out.push(Window {
                u: snap(margin + c as f64 * 2.9 + du),
                v: snap(0.9 + r as f64 * 2.8 + dv),
                width: ww,
                height: wh,
                dark: rng.range(25.0, 70.0) as f32,
                light: rng.range(120.0, 185.0) as f32,
            });
        }
    }
    out
}

impl Scene {
    /// The default building for `seed`: three façades (24 × 12 m facing the street, a
    /// wing turned 40° towards it, a lower wing on the left), 2 cm texels.
    pub fn building(seed: u64) -> Scene {
        let mut rng = Rng::new(seed, 2);
        let mut facades = Vec::new();
        for (k, &(x0, y0, x1, y1, height)) in LAYOUT.iter().enumerate() {
            let d = Vector3::new(x1 - x0, y1 - y0, 0.0);
            let width = d.norm();
            let u_axis = d / width;
            let normal = Vector3::new(u_axis.y, -u_axis.x, 0.0);
            let windows = windows_for(width, height, &mut rng);
            let texture = texture::facade(
                width,
                height,
                0.02,
                &windows,
                seed.wrapping_add(k as u64 * 7919),
            );
            facades.push(Facade {
                origin: Vector3::new(x0, y0, 0.0),
                u_axis,
                normal,
                width,
                height,
                texture,
                windows,
            });
        }
        let mut points = Vec::new();
        let mut wireframe = Vec::new();
        for (k, f) in facades.iter().enumerate() {
            for win in &f.windows {
                let (u, v) = win.cross();
                points.push(ModelPoint {
                    p_w: f.point(u, v).into(),
                    facade: k,
                });
                let corners = [
                    f.point(win.u, win.v),
                    f.point(win.u + win.width, win.v),
                    f.point(win.u + win.width, win.v + win.height),
                    f.point(win.u, win.v + win.height),
                ];
                for i in 0..4 {
                    wireframe.push([corners[i].into(), corners[(i + 1) % 4].into()]);
                }
            }
            let outline = [
                f.point(0.0, f.height),
                f.point(f.width, f.height),
                f.point(f.width, 0.0),
                f.point(0.0, 0.0),
            ];
            for i in 0..4 {
                wireframe.push([outline[i].into(), outline[(i + 1) % 4].into()]);
            }
        }
        Scene {
            facades,
            ground: texture::ground(8.0, 0.04, seed ^ 0x5EED),
            points,
            wireframe,
        }
    }

    /// The façade point nearest to `p` horizontally: distance (m) from `p` to the
    /// building's outline (for multipath and magnetic disturbance).
    pub fn distance_to_building(&self, p: &Vector3<f64>) -> f64 {
        self.facades
            .iter()
            .map(|f| {
                let d = p - f.origin;
                let along = d.dot(&f.u_axis).clamp(0.0, f.width);
                let q = f.origin + f.u_axis * along;
                Vector2::new(p.x - q.x, p.y - q.y).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }
}
