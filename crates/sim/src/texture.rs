//! Procedural textures with a mip chain, sampled trilinearly by footprint so distant
//! façades do not alias.

use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// A procedural façade material.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    /// Staggered brick courses with light quoins.
    Brick,
    /// Ashlar: courses of dressed stone blocks of irregular lengths and heights.
    Stone,
    /// Smooth render with faint mottling: little texture between the windows.
    Plaster,
}

/// How coordinates outside the texture are treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// Clamp to the border texel.
    Clamp,
    /// Repeat (tiling ground).
    Repeat,
}

/// One mip level, row-major grey values (8-bit: a quarter of the memory of f32, so the
/// renderer's texel fetches stay in cache).
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    texels: Vec<u8>,
}

fn to_u8(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// A grey texture covering `width · texel_m` × `height · texel_m` metres.
#[derive(Debug, Clone)]
pub struct Texture {
    levels: Vec<Level>,
    /// Size of a level-0 texel, metres.
    pub texel_m: f64,
    wrap: Wrap,
}

impl Texture {
    /// A texture from level-0 texels; builds the mip chain by 2×2 averaging.
    pub fn new(width: usize, height: usize, texels: Vec<f32>, texel_m: f64, wrap: Wrap) -> Self {
        let mut levels = vec![Level {
            width,
            height,
            texels: texels.iter().map(|v| to_u8(*v)).collect(),
        }];
        let mut exact = texels;
        let mut exact_width = width;
        while let Some(last) = levels.last() {
            if last.width < 4 || last.height < 4 {
                break;
            }
            let (w, h) = (last.width / 2, last.height / 2);
            // Averages of the unrounded level above.
            let mut t = vec![0.0f32; w * h];
            for y in 0..h {
                for x in 0..w {
                    let at = |dx: usize, dy: usize| exact[(2 * y + dy) * exact_width + 2 * x + dx];
                    t[y * w + x] = 0.25 * (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1));
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                texels: t.iter().map(|v| to_u8(*v)).collect(),
            });
            exact = t;
            exact_width = w;
        }
        Texture {
            levels,
            texel_m,
            wrap,
        }
    }

    /// Width of level 0, metres.
    pub fn width_m(&self) -> f64 {
        self.levels[0].width as f64 * self.texel_m
    }

    /// Height of level 0, metres.
    pub fn height_m(&self) -> f64 {
        self.levels[0].height as f64 * self.texel_m
    }

    fn bilinear(&self, level: usize, u: f64, v: f64) -> f32 {
        let l = &self.levels[level];
        let inv = 1.0 / ((1usize << level) as f64 * self.texel_m);
        // Fast floor for x > −2²⁰ (no libcall on baseline x86-64).
        let x = u * inv - 0.5 + 1_048_576.0;
        let y = v * inv - 0.5 + 1_048_576.0;
        let (xt, yt) = (x as i64, y as i64);
        let (fx, fy) = ((x - xt as f64) as f32, (y - yt as f64) as f32);
        let (xi, yi) = (xt - 1_048_576, yt - 1_048_576);
        let (w, h) = (l.width as i64, l.height as i64);
        let (x0, x1, y0, y1) = match self.wrap {
            Wrap::Clamp => (
                xi.clamp(0, w - 1),
                (xi + 1).clamp(0, w - 1),
                yi.clamp(0, h - 1),
                (yi + 1).clamp(0, h - 1),
            ),
            Wrap::Repeat => {
                let (x0, y0) = (xi.rem_euclid(w), yi.rem_euclid(h));
                (
                    x0,
                    if x0 + 1 == w { 0 } else { x0 + 1 },
                    y0,
                    if y0 + 1 == h { 0 } else { y0 + 1 },
                )
            }
        };
        let t = &l.texels;
        let (r0, r1) = ((y0 * w) as usize, (y1 * w) as usize);
        let (x0, x1) = (x0 as usize, x1 as usize);
        let px = |i: usize| f32::from(t[i]);
        let a = px(r0 + x0) + (px(r0 + x1) - px(r0 + x0)) * fx;
        let b = px(r1 + x0) + (px(r1 + x1) - px(r1 + x0)) * fx;
        a + (b - a) * fy
    }

    /// The value at (`u`, `v`) metres from the texture's origin for a pixel footprint of
    /// `footprint_m` metres: trilinear between the two mip levels around it.
    pub fn sample(&self, u: f64, v: f64, footprint_m: f64) -> f32 {
        let lod = fast_log2((footprint_m / self.texel_m).max(1.0) as f32) as f64;
        let max = (self.levels.len() - 1) as f64;
        let lod = lod.min(max);
        let l0 = lod.floor() as usize;
        let f = (lod - l0 as f64) as f32;
        let a = self.bilinear(l0, u, v);
        if f < 1e-3 || l0 + 1 >= self.levels.len() {
            return a;
        }
        a * (1.0 - f) + self.bilinear(l0 + 1, u, v) * f
    }
}

/// log₂ of a positive normal f32 to ~0.005 (exponent + a quadratic in the mantissa):
/// enough to choose a mip level, and deterministic.
fn fast_log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let m = f32::from_bits((bits & 0x007F_FFFF) | 0x3F80_0000);
    e as f32 + (m - 1.0) * (1.346_57 - 0.346_57 * m)
}

/// Smooth value noise in [0, 1) on a lattice of period 1, seeded.
pub(crate) fn value_noise(x: f64, y: f64, seed: u64) -> f64 {
    let hash = |i: i64, j: i64| -> f64 {
        let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ seed.wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 31;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 29;
        (h >> 11) as f64 / (1u64 << 53) as f64
    };
    let (x0, y0) = (x.floor(), y.floor());
    let (i, j) = (x0 as i64, y0 as i64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (fx, fy) = (s(x - x0), s(y - y0));
    let a = hash(i, j) * (1.0 - fx) + hash(i + 1, j) * fx;
    let b = hash(i, j + 1) * (1.0 - fx) + hash(i + 1, j + 1) * fx;
    a * (1.0 - fy) + b * fy
}

/// Fractal noise: `octaves` of value noise from period `base_m` metres down, in [0, 1).
pub(crate) fn fractal_noise(x: f64, y: f64, base_m: f64, octaves: u32, seed: u64) -> f64 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0, 1.0, 0.0, 1.0 / base_m);
    for o in 0..octaves {
        sum += amp * value_noise(x * f, y * f, seed.wrapping_add(u64::from(o)));
        norm += amp;
        amp *= 0.5;
        f *= 2.0;
    }
    sum / norm
}

/// A window on a façade: its rectangle (metres, u right, v down from the top-left) and
/// the brightness of its two pairs of diagonal panes.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    /// Left edge, m.
    pub u: f64,
    /// Top edge, m.
    pub v: f64,
    /// Width, m.
    pub width: f64,
    /// Height, m.
    pub height: f64,
    /// Top-left / bottom-right panes.
    pub dark: f32,
    /// Top-right / bottom-left panes.
    pub light: f32,
}

impl Window {
    /// Frame width, m.
    pub const FRAME_M: f64 = 0.12;

    /// The point where the four panes meet (a saddle of the image, found exactly by
    /// Harris by symmetry), metres.
    pub fn cross(&self) -> (f64, f64) {
        (self.u + 0.5 * self.width, self.v + 0.5 * self.height)
    }
}

/// A façade texture: brick courses, quoins at both vertical edges, noise, and windows.
pub(crate) fn facade(
    width_m: f64,
    height_m: f64,
    texel_m: f64,
    windows: &[Window],
    seed: u64,
) -> Texture {
    let w = (width_m / texel_m).round() as usize;
    let h = (height_m / texel_m).round() as usize;
    let mut rng = Rng::new(seed, 1);
    let tone = rng.range(120.0, 160.0);
    let mut t = vec![0.0f32; w * h];
    for y in 0..h {
        let v = (y as f64 + 0.5) * texel_m;
        for x in 0..w {
            let u = (x as f64 + 0.5) * texel_m;
            // Bricks 0.5 × 0.25 m, staggered courses, 1.5 cm mortar.
            let course = (v / 0.25).floor();
            let shift = if course as i64 % 2 == 0 { 0.0 } else { 0.25 };
            let col = ((u + shift) / 0.5).floor();
            let in_mortar = (v % 0.25) < 0.015 || ((u + shift) % 0.5) < 0.015;
            let brick = value_noise(col * 1.7, course * 2.3, seed ^ 0xB1) - 0.5;
            let grain = fractal_noise(u, v, 0.4, 4, seed ^ 0x6A) - 0.5;
            let mut g = if in_mortar {
                tone + 45.0
            } else {
                tone + 50.0 * brick + 30.0 * grain
            };
            // Quoins: 0.6 m blocks alternating light/dark at the vertical edges.
            let edge = u.min(width_m - u);
            if edge < 0.6 {
                let block = (v / 0.4).floor() as i64;
                if block % 2 == 0 || edge < 0.3 {
                    g = 200.0 + 15.0 * grain;
                }
            }
            t[y * w + x] = g as f32;
        }
    }
    for win in windows {
        paint_window(&mut t, w, h, texel_m, win, seed);
    }
    Texture::new(w, h, t, texel_m, Wrap::Clamp)
}

/// A façade of `material` with its windows (brick is [`facade`]).
pub(crate) fn material(
    material: Material,
    width_m: f64,
    height_m: f64,
    texel_m: f64,
    windows: &[Window],
    seed: u64,
) -> Texture {
    let shade: fn(f64, f64, f64, u64) -> f64 = match material {
        Material::Brick => return facade(width_m, height_m, texel_m, windows, seed),
        Material::Stone => stone,
        Material::Plaster => plaster,
    };
    let w = (width_m / texel_m).round() as usize;
    let h = (height_m / texel_m).round() as usize;
    let tone = Rng::new(seed, 1).range(135.0, 175.0);
    let mut t = vec![0.0f32; w * h];
    for y in 0..h {
        let v = (y as f64 + 0.5) * texel_m;
        for x in 0..w {
            let u = (x as f64 + 0.5) * texel_m;
            t[y * w + x] = shade(u, v, tone, seed) as f32;
        }
    }
    for win in windows {
        paint_window(&mut t, w, h, texel_m, win, seed);
    }
    Texture::new(w, h, t, texel_m, Wrap::Clamp)
}

/// Ashlar at (u, v) m: courses 0.35–0.6 m high (by value noise per course), blocks
/// 0.6–1.3 m long, 1 cm joints, a tone per block and a fine grain.
fn stone(u: f64, v: f64, tone: f64, seed: u64) -> f64 {
    // Course boundaries: cumulative heights from a hash per course, found by stepping.
    let course_h = |i: f64| 0.35 + 0.25 * value_noise(i * 3.1, 0.5, seed ^ 0x57);
    let (mut top, mut i) = (0.0, 0.0);
    while top + course_h(i) <= v && i < 1e4 {
        top += course_h(i);
        i += 1.0;
    }
    let dv = v - top;
    let block_l = |j: f64| 0.6 + 0.7 * value_noise(j * 2.7, i * 1.9, seed ^ 0xA5);
    let shift = value_noise(i * 5.3, 0.0, seed ^ 0x3C) * 0.6;
    let (mut left, mut j) = (-shift, 0.0);
    while left + block_l(j) <= u && j < 1e4 {
        left += block_l(j);
        j += 1.0;
    }
    let du = u - left;
    let grain = fractal_noise(u, v, 0.25, 4, seed ^ 0x6A) - 0.5;
    if dv < 0.01 || du < 0.01 {
        return tone - 55.0 + 10.0 * grain;
    }
    let block = value_noise(j * 1.3 + 0.5, i * 2.1 + 0.5, seed ^ 0xB2) - 0.5;
    tone + 45.0 * block + 28.0 * grain
}

/// Render at (u, v) m: a broad mottling and a faint grain, no joints.
fn plaster(u: f64, v: f64, tone: f64, seed: u64) -> f64 {
    let broad = fractal_noise(u, v, 3.0, 3, seed ^ 0x1F) - 0.5;
    let grain = fractal_noise(u, v, 0.1, 2, seed ^ 0x2E) - 0.5;
    tone + 25.0 + 22.0 * broad + 6.0 * grain
}

/// Largest photograph file, bytes.
const MAX_PHOTO_BYTES: u64 = 256 << 20;

/// Largest side of a photograph texture, texels.
const MAX_PHOTO_SIDE: usize = 8192;

/// A photograph stretched over a `width_m` × `height_m` wall, resampled bilinearly to a
/// texel of 2 cm or the photograph's own pixel size on the wall, whichever is larger.
pub(crate) fn photo(
    path: &std::path::Path,
    width_m: f64,
    height_m: f64,
) -> Result<Texture, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if !meta.is_file() || meta.len() > MAX_PHOTO_BYTES {
        return Err(format!(
            "{}: not a regular file of at most {} MiB",
            path.display(),
            MAX_PHOTO_BYTES >> 20
        ));
    }
    let img = relais_features::io::read_image_8bit(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let (pw, ph) = (img.width, img.height);
    if pw < 2 || ph < 2 {
        return Err(format!("{}: {pw} x {ph} is too small", path.display()));
    }
    let texel_m = (width_m / pw as f64).max(height_m / ph as f64).max(0.02);
    let w = ((width_m / texel_m).round() as usize).clamp(2, MAX_PHOTO_SIDE);
    let h = ((height_m / texel_m).round() as usize).clamp(2, MAX_PHOTO_SIDE);
    let texel_m = width_m / w as f64;
    let at = |x: usize, y: usize| f64::from(img.pixels[y.min(ph - 1) * pw + x.min(pw - 1)]);
    let mut t = vec![0.0f32; w * h];
    for y in 0..h {
        let sy = ((y as f64 + 0.5) * ph as f64 / h as f64 - 0.5).max(0.0);
        let (y0, fy) = (sy.floor() as usize, sy.fract());
        for x in 0..w {
            let sx = ((x as f64 + 0.5) * pw as f64 / w as f64 - 0.5).max(0.0);
            let (x0, fx) = (sx.floor() as usize, sx.fract());
            let a = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
            let b = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
            t[y * w + x] = (a * (1.0 - fy) + b * fy) as f32;
        }
    }
    // Square texels: the photograph is stretched to the wall's aspect, and the rounding
    // of `h` (under a texel) is absorbed by the clamp at the bottom edge.
    Ok(Texture::new(w, h, t, texel_m, Wrap::Clamp))
}

fn paint_window(t: &mut [f32], w: usize, h: usize, texel_m: f64, win: &Window, seed: u64) {
    let f = Window::FRAME_M;
    let x0 = ((win.u - f) / texel_m).floor().max(0.0) as usize;
    let x1 = (((win.u + win.width + f) / texel_m).ceil() as usize).min(w);
    let y0 = ((win.v - f) / texel_m).floor().max(0.0) as usize;
    let y1 = (((win.v + win.height + f + 0.15) / texel_m).ceil() as usize).min(h);
    let (cu, cv) = win.cross();
    for y in y0..y1 {
        let v = (y as f64 + 0.5) * texel_m;
        for x in x0..x1 {
            let u = (x as f64 + 0.5) * texel_m;
            let inside =
                u >= win.u && u < win.u + win.width && v >= win.v && v < win.v + win.height;
            let sill = v >= win.v + win.height + f && u >= win.u - f && u < win.u + win.width + f;
            let g = if inside {
                let diagonal = (u < cu) == (v < cv);
                let shade = fractal_noise(u, v, 0.3, 2, seed ^ 0x77) as f32 * 12.0;
                if diagonal {
                    win.dark + shade
                } else {
                    win.light + shade
                }
            } else if sill {
                225.0
            } else {
                235.0
            };
            t[y * w + x] = g;
        }
    }
}

/// Ground: asphalt noise with paving joints every 2 m, a tile of `size_m` repeated.
pub(crate) fn ground(size_m: f64, texel_m: f64, seed: u64) -> Texture {
    let n = (size_m / texel_m).round() as usize;
    let mut t = vec![0.0f32; n * n];
    for y in 0..n {
        let v = (y as f64 + 0.5) * texel_m;
        for x in 0..n {
            let u = (x as f64 + 0.5) * texel_m;
            let joint = (u % 2.0) < 0.04 || (v % 2.0) < 0.04;
            let g = 90.0 + 60.0 * (fractal_noise(u, v, 1.5, 5, seed ^ 0x9D) - 0.5);
            t[y * n + x] = if joint { 60.0 } else { g as f32 };
        }
    }
    Texture::new(n, n, t, texel_m, Wrap::Repeat)
}
