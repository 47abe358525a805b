//! The building: textured façades at different angles (so model points are not
//! coplanar), a ground plane, 3D model points at the window crosses, and a wireframe.
//! World frame W: X along the main façade, Y into the building, Z up; metres.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::rng::Rng;
pub use crate::texture::Material;
use crate::texture::{self, Texture, Window};

/// A façade of a scenario's own building (`building.facades` in `scenario.json`): a
/// vertical wall from `from` to `to` (W x, y, metres; its outside is on the right of the
/// direction from → to, as seen from above), `height` metres high.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FacadeSpec {
    /// Start of the footprint, W x, y, m.
    pub from: [f64; 2],
    /// End of the footprint, W x, y, m.
    pub to: [f64; 2],
    /// Height, m.
    pub height: f64,
    /// Windows as columns × rows, evenly spread (`null`: as many as fit, 2.9 m bays and
    /// 2.8 m floors; `[0, 0]`: none). Not drawn on a photograph.
    #[serde(default)]
    pub windows: Option<[u32; 2]>,
    /// The wall's look.
    #[serde(default)]
    pub texture: TextureSpec,
}

/// What a façade looks like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(untagged)]
pub enum TextureSpec {
    /// A procedural material.
    Material(Material),
    /// A photograph mapped onto the whole wall (its left edge at `from`, its top at the
    /// wall's top): a PNG, JPEG or PGM file, turned grey. A relative path is relative to
    /// the configuration file (for `sim generate --config`) or to the scenario directory
    /// (for a generated scenario, which holds a copy under `textures/`).
    Photo {
        /// The image file.
        photo: String,
    },
    /// The default: brick.
    #[default]
    #[serde(skip)]
    Default,
}

/// A scenario's own building: its façades (the ground and sky stay).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    /// The walls.
    pub facades: Vec<FacadeSpec>,
}

/// Largest number of façades a building may have.
pub const MAX_FACADES: usize = 32;

/// Largest total wall area of a building, m² (its textures hold a byte per 2 cm texel,
/// and twice that in floats while they are made: 20 000 m² is 50 million texels).
pub const MAX_WALL_AREA_M2: f64 = 20_000.0;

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
    /// Whether the model's points on it are found in the reference frame (a photograph,
    /// a wall without windows) rather than placed at the window crosses.
    pub detect_points: bool,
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

/// Origin, unit direction and length of the footprint from `a` to `b`.
fn footprint(a: [f64; 2], b: [f64; 2]) -> (Vector3<f64>, Vector3<f64>, f64) {
    let d = Vector3::new(b[0] - a[0], b[1] - a[1], 0.0);
    let width = d.norm();
    (
        Vector3::new(a[0], a[1], 0.0),
        d / width.max(f64::MIN_POSITIVE),
        width,
    )
}

fn wall(
    origin: Vector3<f64>,
    u_axis: Vector3<f64>,
    width: f64,
    height: f64,
    texture: Texture,
    windows: Vec<Window>,
    detect_points: bool,
) -> Facade {
    Facade {
        origin,
        u_axis,
        normal: Vector3::new(u_axis.y, -u_axis.x, 0.0),
        width,
        height,
        texture,
        windows,
        detect_points,
    }
}

fn windows_for(width: f64, height: f64, rng: &mut Rng) -> Vec<Window> {
    let cols = ((width - 1.6) / 2.9).floor().max(1.0) as usize;
    let rows = ((height - 1.0) / 2.8).floor().max(1.0) as usize;
    windows_grid(width, height, cols, rows, rng)
}

/// `cols` × `rows` windows on a `width` × `height` m wall: 2.9 m bays and 2.8 m floors,
/// narrowed to fit.
fn windows_grid(width: f64, height: f64, cols: usize, rows: usize, rng: &mut Rng) -> Vec<Window> {
    if cols == 0 || rows == 0 {
        return Vec::new();
    }
    let bay = (width / cols as f64).min(2.9);
    let floor = ((height - 0.9) / rows as f64).min(2.8);
    let (ww, wh) = ((bay * 0.42).min(1.2), (floor * 0.58).min(1.6));
    let margin = (width - cols as f64 * bay) / 2.0 + (bay - ww) / 2.0;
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
                u: snap(margin + c as f64 * bay + du * (bay / 2.9)),
                v: snap(0.9 + r as f64 * floor + dv * (floor / 2.8)),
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
        let walls = LAYOUT
            .iter()
            .enumerate()
            .map(|(k, &(x0, y0, x1, y1, height))| {
                let (origin, u_axis, width) = footprint([x0, y0], [x1, y1]);
                let windows = windows_for(width, height, &mut rng);
                let texture = texture::facade(
                    width,
                    height,
                    TEXEL_M,
                    &windows,
                    seed.wrapping_add(k as u64 * 7919),
                );
                wall(origin, u_axis, width, height, texture, windows, false)
            })
            .collect();
        Scene::with_facades(walls, seed)
    }

    /// The scene of a scenario's own `building` for `seed`. Photographs are read from
    /// their paths as given (see [`TextureSpec::Photo`]).
    ///
    /// # Errors
    /// A message naming the façade: a degenerate footprint, a height out of (0, 200] m, a
    /// wall longer than 500 m, more than [`MAX_FACADES`] walls, or a photograph that
    /// cannot be read.
    pub fn from_building(building: &Building, seed: u64) -> Result<Scene, String> {
        if building.facades.is_empty() || building.facades.len() > MAX_FACADES {
            return Err(format!(
                "building.facades: between 1 and {MAX_FACADES} façades, not {}",
                building.facades.len()
            ));
        }
        let area: f64 = building
            .facades
            .iter()
            .map(|f| footprint(f.from, f.to).2 * f.height)
            .sum();
        if !(area <= MAX_WALL_AREA_M2) {
            return Err(format!(
                "building.facades: {area:.0} m² of walls, at most {MAX_WALL_AREA_M2:.0} m²"
            ));
        }
        let mut rng = Rng::new(seed, 2);
        let mut walls = Vec::new();
        for (k, spec) in building.facades.iter().enumerate() {
            let at = format!("building.facades[{k}]");
            let (origin, u_axis, width) = footprint(spec.from, spec.to);
            if !(0.5..=500.0).contains(&width) {
                return Err(format!(
                    "{at}: from → to must be 0.5 to 500 m long, not {width:.3} m"
                ));
            }
            if !(spec.height > 0.0 && spec.height <= 200.0) {
                return Err(format!("{at}.height must be in (0, 200] m"));
            }
            let height = spec.height;
            let windows = match spec.windows {
                None => windows_for(width, height, &mut rng),
                Some([c, r]) if c <= 64 && r <= 64 => {
                    windows_grid(width, height, c as usize, r as usize, &mut rng)
                }
                Some(_) => return Err(format!("{at}.windows: at most 64 × 64")),
            };
            let tex_seed = seed.wrapping_add(k as u64 * 7919);
            let (texture, windows) = match &spec.texture {
                TextureSpec::Photo { photo } => (
                    texture::photo(std::path::Path::new(photo), width, height)
                        .map_err(|e| format!("{at}.texture.photo: {e}"))?,
                    Vec::new(),
                ),
                TextureSpec::Material(m) => (
                    texture::material(*m, width, height, TEXEL_M, &windows, tex_seed),
                    windows,
                ),
                TextureSpec::Default => (
                    texture::facade(width, height, TEXEL_M, &windows, tex_seed),
                    windows,
                ),
            };
            let detect = windows.is_empty();
            walls.push(wall(
                origin, u_axis, width, height, texture, windows, detect,
            ));
        }
        Ok(Scene::with_facades(walls, seed))
    }

    /// The scene of `facades`: model points at their window crosses, the wireframe of
    /// their outlines and windows, the ground.
    fn with_facades(facades: Vec<Facade>, seed: u64) -> Scene {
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

    /// The nearest façade the ray from `c` along `d` (W) meets in front of it: the
    /// distance along `d` (in units of |d|) and the façade's index.
    pub fn hit(&self, c: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (k, f) in self.facades.iter().enumerate() {
            let offset = f.normal.dot(&(f.origin - c));
            let cos = f.normal.dot(d);
            if cos > -1e-6 || offset > 0.0 {
                continue;
            }
            let t = offset / cos;
            if !(t > 0.0 && best.is_none_or(|(b, _)| t < b)) {
                continue;
            }
            let uv = f.uv(&(c + d * t));
            if uv.x >= 0.0 && uv.x <= f.width && uv.y >= 0.0 && uv.y <= f.height {
                best = Some((t, k));
            }
        }
        best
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
