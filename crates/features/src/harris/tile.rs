//! The corner response of a small rectangle away from the image edges (a search zone)
//! as a few passes over a whole tile: the tile's rows are stored one after the other and
//! every stage runs as one loop over the flattened planes, each output reading its taps
//! at constant offsets (±1 and ±t along a row, ±stride and ±t·stride across rows).
//! Outputs whose taps wrap into the neighbouring row are computed and never read. The
//! derivative and the products are this module's; the two windows and the measure are the
//! streaming pass's own kernels (`blur_taps`, `vertical_measure`) given the flattened
//! planes as one run. On a 31 × 31 zone this removes the per-row set-up of the streaming
//! pass in `response_rect`, which dominates there; the values are the same, operation for
//! operation.

use super::{blur_taps, gaussian_kernel, vertical_measure, HarrisConfig, VerticalJob};
use crate::zone::Rect;
use crate::ImageView;
use relais_image::lanes::{lane, put, LANES};
use wide::f32x8;

/// f32 planes of one tile: the pixels, then the central differences and the smoothed
/// rows (both later the horizontally windowed products), then the three products (the
/// first later the response).
const PLANES: usize = 6;

/// Largest window radius the tile path takes (σ ≤ 1.6 px); wider windows stream.
const MAX_TILE_RADIUS: usize = 4;

/// The tile of `rect` for window radius `r`: the rect grown by r + 1 (the window, then
/// the 3×3 derivative), as (x0, y0, width, height); `None` when that reaches the image
/// edge, where the streaming pass repeats edge pixels and renormalises the window.
fn tile_of(
    rect: Rect,
    r: usize,
    width: usize,
    height: usize,
) -> Option<(usize, usize, usize, usize)> {
    let m = r + 1;
    let x0 = rect.x0.checked_sub(m)?;
    let y0 = rect.y0.checked_sub(m)?;
    let (x1, y1) = (rect.x1.checked_add(m)?, rect.y1.checked_add(m)?);
    (x1 <= width && y1 <= height).then_some((x0, y0, x1 - x0, y1 - y0))
}

/// Scratch (f32 elements) the tile path needs for an `nx × ny` rect and radius `r`.
pub(super) fn tile_len(nx: usize, ny: usize, r: usize) -> usize {
    (nx + 2 * r + 2)
        .saturating_mul(ny + 2 * r + 2)
        .saturating_mul(PLANES)
}

/// The response of every pixel of `rect` computed in `scratch`, as the offset of the
/// rect's top-left response in `scratch` and the row stride; `None` (nothing computed)
/// when the rect's tile reaches the image edge, the window is wider than the tile path
/// takes, the rect is narrower than one vector, or `scratch` is short. The settings must
/// have been validated (`r` is their radius).
pub(super) fn response_tile(
    image: &ImageView<'_, u8>,
    rect: Rect,
    config: &HarrisConfig,
    r: usize,
    scratch: &mut [f32],
) -> Option<(usize, usize)> {
    let nx = rect.x1 - rect.x0;
    if r > MAX_TILE_RADIUS || nx < LANES {
        return None;
    }
    let (tx, ty, tw, th) = tile_of(rect, r, image.width(), image.height())?;
    let len = tw * th;
    let planes = scratch.get_mut(..PLANES * len)?;
    let (pixels, rest) = planes.split_at_mut(len);
    let (diff, rest) = rest.split_at_mut(len);
    let (smooth, products) = rest.split_at_mut(len);
    for (j, dst) in pixels.chunks_exact_mut(tw).enumerate() {
        let src = image.row(ty + j)?.get(tx..tx + tw)?;
        for (d, s) in dst.iter_mut().zip(src) {
            *d = f32::from(*s);
        }
    }
    let (a, b) = config.gradient.weights();
    derivative_halves(pixels, diff, smooth, a, b);
    gradient_products(diff, smooth, products, tw, a, b);
    // The windowed products go where the pixels and the halves were, the response
    // where the first product was.
    let kernel = gaussian_kernel(config.sigma, r);
    let kernel = &kernel[..=2 * r];
    let (windowed, products) = planes.split_at_mut(3 * len);
    // Along the rows: the streaming pass's taps over the three planes as one run.
    blur_taps(products, windowed, kernel, r, r, 3 * len - r);
    // Across the rows, with the measure: the streaming pass's kernel, given for each
    // window row the flattened run from that row's offset (plane p's part at p · len).
    let (first, end) = ((r + 1) * tw, (th - r - 1) * tw);
    let windowed = &*windowed;
    let rows = |j: usize| windowed.get(first + j * tw - r * tw..).unwrap_or(&[]);
    let job = VerticalJob {
        y: r,
        kernel,
        pw: len,
        n: end - first,
        measure: config.measure,
    };
    let response = &mut products[first..end];
    let done = match r {
        1 => vertical_measure::<1>(&rows, &job, response),
        2 => vertical_measure::<2>(&rows, &job, response),
        3 => vertical_measure::<3>(&rows, &job, response),
        _ => vertical_measure::<4>(&rows, &job, response),
    };
    if !done {
        return None;
    }
    Some((3 * len + (r + 1) * tw + r + 1, tw))
}

/// Calls `f` with the start of every 8-lane chunk covering 0..n (n ≥ 8; the last chunk
/// overlaps the one before when n is not a multiple of 8). An explicit loop whose
/// starts the compiler can bound, so slices of length n need no check per lane.
#[inline(always)]
fn for_chunks(n: usize, mut f: impl FnMut(usize)) {
    let Some(last) = n.checked_sub(LANES) else {
        return;
    };
    let mut o = 0;
    loop {
        f(o);
        if o == last {
            return;
        }
        o = (o + LANES).min(last);
    }
}

/// Per pixel k of the flattened tile, the central difference f(k+1) − f(k−1) and the
/// smoothing a (f(k−1) + f(k+1)) + b f(k) (the 3×3 derivative's separable halves, as
/// `SobelRows` computes them); the first and last elements, which have no neighbour,
/// are zero.
fn derivative_halves(f: &[f32], d: &mut [f32], s: &mut [f32], a: f32, b: f32) {
    let n = f.len();
    for p in [0, n - 1] {
        d[p] = 0.0;
        s[p] = 0.0;
    }
    let m = n - 2;
    let (l, c, q) = (&f[..m], &f[1..m + 1], &f[2..]);
    let (d, s) = (&mut d[1..m + 1], &mut s[1..m + 1]);
    let (av, bv) = (f32x8::splat(a), f32x8::splat(b));
    for_chunks(m, |i| {
        let (l, c, q) = (lane(l, i), lane(c, i), lane(q, i));
        put(d, i, q - l);
        put(s, i, av * (l + q) + bv * c);
    });
}

/// The gradient products Ix², Iy², IxIy (three planes of `d.len()` in `out`) of every
/// pixel with a row above and below, Ix = a (d↑ + d↓) + b d, Iy = s↓ − s↑; the first
/// and last rows are zero.
fn gradient_products(d: &[f32], s: &[f32], out: &mut [f32], stride: usize, a: f32, b: f32) {
    let n = d.len();
    let (xx, rest) = out.split_at_mut(n);
    let (yy, xy) = rest.split_at_mut(n);
    for plane in [&mut *xx, &mut *yy, &mut *xy] {
        plane[..stride].fill(0.0);
        plane[n - stride..].fill(0.0);
    }
    let m = n - 2 * stride;
    let (d0, d1, d2) = (&d[..m], &d[stride..stride + m], &d[2 * stride..]);
    let (s0, s2) = (&s[..m], &s[2 * stride..]);
    let (xx, yy, xy) = (
        &mut xx[stride..stride + m],
        &mut yy[stride..stride + m],
        &mut xy[stride..stride + m],
    );
    let (av, bv) = (f32x8::splat(a), f32x8::splat(b));
    for_chunks(m, |i| {
        let gx = av * (lane(d0, i) + lane(d2, i)) + bv * lane(d1, i);
        let gy = lane(s2, i) - lane(s0, i);
        put(xx, i, gx * gx);
        put(yy, i, gy * gy);
        put(xy, i, gx * gy);
    });
}

#[cfg(test)]
mod tests {
    use super::{response_tile, tile_len, MAX_TILE_RADIUS};
    use crate::harris::{response_rect, CornerMeasure, Gradient, HarrisConfig};
    use crate::zone::Rect;
    use crate::{ImageView, Zone};
    use proptest::prelude::*;
    use relais_test_support::texture;

    const W: usize = 96;
    const H: usize = 80;

    proptest! {
        /// The tile path computes the streaming pass's values bit for bit, and takes
        /// every rect it can: away from the edges, windows up to radius 4, rects at
        /// least eight wide, scratch long enough.
        #[test]
        fn the_tile_path_gives_the_streaming_values_wherever_it_applies(
            seed in 0u64..1000,
            (left, right) in (0usize..W / 2, 0usize..W / 2),
            (top, bottom) in (0usize..H / 2, 0usize..H / 2),
            sigma in prop::sample::select(vec![0.3f32, 0.7, 1.0, 1.2, 1.6, 2.0]),
            shi_tomasi in any::<bool>(),
            scharr in any::<bool>(),
            short in any::<bool>(),
        ) {
            let img = texture(W, H, seed);
            let view = ImageView::new(&img, W, H, W).unwrap();
            let rect = Rect { x0: left, y0: top, x1: W - right, y1: H - bottom };
            let (nx, ny) = (rect.x1 - rect.x0, rect.y1 - rect.y0);
            let mut config = HarrisConfig { sigma, ..HarrisConfig::default() };
            if shi_tomasi {
                config.measure = CornerMeasure::ShiTomasi;
            }
            if scharr {
                config.gradient = Gradient::Scharr;
            }
            let r = config.radius().unwrap();
            let need = tile_len(nx, ny, r);
            let mut scratch = vec![f32::NAN; if short { need - 1 } else { need }];
            let got = response_tile(&view, rect, &config, r, &mut scratch);
            let m = r + 1;
            let applies = !short
                && r <= MAX_TILE_RADIUS
                && nx >= 8
                && left >= m
                && top >= m
                && right >= m
                && bottom >= m;
            prop_assert_eq!(got.is_some(), applies);
            if let Some((offset, stride)) = got {
                let mut work = vec![0.0; HarrisConfig::scratch_len(nx, ny)];
                let mut want = vec![0.0; nx * ny];
                response_rect(&view, rect, &config, &mut work, &mut want, nx).unwrap();
                for y in 0..ny {
                    for x in 0..nx {
                        let t = scratch[offset + y * stride + x];
                        let s = want[y * nx + x];
                        prop_assert_eq!(t.to_bits(), s.to_bits(), "({}, {})", x, y);
                    }
                }
            }
        }
    }

    proptest! {
        /// `zone_scratch_len` covers the tile of every zone of that radius, and the
        /// streaming pass's needs (its response and working rows).
        #[test]
        fn the_zone_scratch_length_covers_every_zone_of_its_radius(
            radius in 0.5f32..40.0,
            (x, y) in (100.0f32..101.0, 100.0f32..101.0),
            sigma in prop::sample::select(vec![0.3f32, 1.0, 1.6]),
        ) {
            let config = HarrisConfig { sigma, ..HarrisConfig::default() };
            let r = config.radius().unwrap();
            let rect = Zone::new(x, y, radius).unwrap().rect(400, 400, 1).unwrap();
            let (nx, ny) = (rect.x1 - rect.x0, rect.y1 - rect.y0);
            let have = config.zone_scratch_len(radius);
            prop_assert!(tile_len(nx, ny, r) <= have);
            prop_assert!(HarrisConfig::scratch_len(nx, ny) + nx * ny <= have);
        }
    }
}
