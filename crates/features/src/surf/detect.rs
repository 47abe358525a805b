//! The Fast-Hessian detector (Bay et al. §3.2–3.3): determinant-of-Hessian responses on
//! a scale space of box filters, 3×3×3 non-maximum suppression, threshold and quadratic
//! interpolation of position and scale.

use super::hessian::{responses, Kernel};
use super::{filter_size, orientation, Keypoint, SurfConfig, MAX_LAYERS};
use crate::strongest::{insert_strongest, push_strongest, sort_strongest};
use crate::zone::Rect;
use crate::{ImageError, IntegralImage, Zone};
use heapless::Vec;
use nalgebra::{Matrix3, Vector3};

/// Detects keypoints over the whole image: at most `N`, the strongest kept. `buffer` needs
/// [`SurfConfig::buffer_len`] elements. Orientations are computed unless `upright`.
///
/// # Errors
/// [`ImageError::InvalidParameter`], [`ImageError::BufferTooSmall`].
pub fn detect<const N: usize>(
    ii: &IntegralImage<'_>,
    config: &SurfConfig,
    buffer: &mut [f32],
) -> Result<Vec<Keypoint, N>, ImageError> {
    config.validate()?;
    let mut out = Vec::new();
    detect_rect(
        ii,
        config,
        Rect::full(ii.width(), ii.height()),
        buffer,
        &mut out,
    )?;
    sort_strongest(&mut out, |k| k.response);
    Ok(out)
}

/// Detects keypoints only in `zones` (re-initialisation, SPEC §5: zones predicted from
/// the assistance pose); a keypoint in several zones is reported once.
///
/// # Errors
/// As [`detect`], and [`ImageError::OutsideImage`] for a zone outside the image.
pub fn detect_in_zones<const N: usize>(
    ii: &IntegralImage<'_>,
    config: &SurfConfig,
    zones: &[Zone],
    buffer: &mut [f32],
) -> Result<Vec<Keypoint, N>, ImageError> {
    config.validate()?;
    let mut out: Vec<Keypoint, N> = Vec::new();
    for zone in zones {
        let rect = zone.rect(ii.width(), ii.height(), 0)?;
        let mut found: Vec<Keypoint, N> = Vec::new();
        detect_rect(ii, config, rect, buffer, &mut found)?;
        sort_strongest(&mut found, |k| k.response);
        for k in found {
            let dup = out.iter().any(|o| {
                (o.x - k.x).abs() < 0.5
                    && (o.y - k.y).abs() < 0.5
                    && (o.scale - k.scale).abs() < 0.1 * k.scale
            });
            if !dup && zone.contains(k.x, k.y) {
                insert_strongest(&mut out, k, |k| k.response);
            }
        }
    }
    Ok(out)
}

/// Fills this octave's layers 0 and 1 (grid `now` = (k0x, k0y, nx, ny), spacing 2^o)
/// from the previous octave's layers 1 and 3 (grid `before`, half the spacing), which
/// hold the same filter sizes at every other sample; returns how many layers it filled
/// (0 when the grids do not nest or the planes would overlap, as on tiny images).
fn reuse_layers(
    buffer: &mut [f32],
    before: (usize, usize, usize, usize),
    now: (usize, usize, usize, usize),
) -> usize {
    let ((bx, by, bnx, bny), (kx0, ky0, nx, ny)) = (before, now);
    let (old_plane, plane) = (bnx * bny, nx * ny);
    // Sample k of this grid is sample 2 (k0 + k) − b0 of the previous one.
    let fits = 2 * kx0 >= bx
        && 2 * ky0 >= by
        && 2 * (kx0 + nx - 1) - bx < bnx
        && 2 * (ky0 + ny - 1) - by < bny
        // New layer 0 must not overwrite old layer 1 before it is read, nor new layer 1
        // old layer 3.
        && plane <= old_plane
        && 2 * plane <= 3 * old_plane
        && buffer.len() >= 4 * old_plane;
    if !fits {
        return 0;
    }
    for (dst_layer, src_layer) in [(0usize, 1usize), (1, 3)] {
        for ky in 0..ny {
            let src_row = src_layer * old_plane + (2 * (ky0 + ky) - by) * bnx;
            let dst_row = dst_layer * plane + ky * nx;
            for kx in 0..nx {
                buffer[dst_row + kx] = buffer[src_row + 2 * (kx0 + kx) - bx];
            }
        }
    }
    2
}

fn detect_rect<const N: usize>(
    ii: &IntegralImage<'_>,
    config: &SurfConfig,
    rect: Rect,
    buffer: &mut [f32],
    out: &mut Vec<Keypoint, N>,
) -> Result<(), ImageError> {
    let (w, h) = (ii.width() as isize, ii.height() as isize);
    // The previous octave's grid (k0x, k0y, nx, ny): its layers 1 and 3 have this octave's
    // filter sizes 0 and 1 at half the spacing, so they are subsampled, not recomputed.
    let mut previous: Option<(usize, usize, usize, usize)> = None;
    for octave in 0..config.octaves {
        let step = config.initial_step << octave;
        let layers = config.layers;
        let all_sizes: [usize; MAX_LAYERS] = core::array::from_fn(|i| filter_size(octave, i));
        let sizes = &all_sizes[..layers];
        let largest_half = (sizes[layers - 1] as isize - 1) / 2;
        if 2 * largest_half + 1 > w.min(h) {
            break;
        }
        // Sample grid covering the rect, one sample of margin for the neighbourhoods.
        let k0x = (rect.x0 / step).saturating_sub(1);
        let k0y = (rect.y0 / step).saturating_sub(1);
        let k1x = (rect.x1.div_ceil(step) + 1).min(ii.width().div_ceil(step));
        let k1y = (rect.y1.div_ceil(step) + 1).min(ii.height().div_ceil(step));
        if k1x <= k0x + 2 || k1y <= k0y + 2 {
            continue;
        }
        let (nx, ny) = (k1x - k0x, k1y - k0y);
        let plane = nx * ny;
        if buffer.len() < layers * plane {
            return Err(ImageError::BufferTooSmall {
                needed: layers * plane,
                got: buffer.len(),
            });
        }
        let reused = match previous {
            Some(grid) => reuse_layers(buffer, grid, (k0x, k0y, nx, ny)),
            None => 0,
        };
        previous = Some((k0x, k0y, nx, ny));
        let grid = Grid {
            k0x,
            k0y,
            nx,
            ny,
            step,
        };
        fill_layers(ii, &mut buffer[..layers * plane], grid, sizes, reused);
        maxima(
            ii,
            config,
            &buffer[..layers * plane],
            grid,
            sizes,
            rect,
            out,
        );
    }
    Ok(())
}

/// A sample grid of one octave: its first sample (k0x, k0y) and size in samples, the
/// sample spacing in pixels.
#[derive(Debug, Clone, Copy)]
struct Grid {
    k0x: usize,
    k0y: usize,
    nx: usize,
    ny: usize,
    step: usize,
}

/// The box-filter Hessian responses of the octave's layers (filter sides `sizes`) on the
/// grid into `buffer` (one `nx × ny` plane per layer), from layer `reused` on (the
/// layers before are the previous octave's, subsampled); zero where a filter does not
/// fit in the image.
fn fill_layers(
    ii: &IntegralImage<'_>,
    buffer: &mut [f32],
    grid: Grid,
    sizes: &[usize],
    reused: usize,
) {
    let Grid {
        k0x,
        k0y,
        nx,
        ny,
        step,
    } = grid;
    let (w, h) = (ii.width() as isize, ii.height() as isize);
    let plane = nx * ny;
    let table = ii.table();
    let table_stride = ii.width() + 1;
    for (i, &size) in sizes.iter().enumerate().skip(reused) {
        let half = (size as isize - 1) / 2;
        let kernel = Kernel::new(size, table_stride);
        let layer = &mut buffer[i * plane..(i + 1) * plane];
        for ky in 0..ny {
            let y = ((k0y + ky) * step) as isize;
            let row = &mut layer[ky * nx..(ky + 1) * nx];
            if y < half || y + half >= h {
                row.fill(0.0);
                continue;
            }
            // Samples whose filter fits: half ≤ x ≤ w − half − 1.
            let first = (half as usize).div_ceil(step).saturating_sub(k0x).min(nx);
            let last = ((w - half - 1) as usize / step + 1)
                .saturating_sub(k0x)
                .min(nx);
            row[..first].fill(0.0);
            if last > first {
                row[last..].fill(0.0);
                let x0 = (k0x + first) * step;
                kernel.row(
                    table,
                    y as usize * table_stride + x0,
                    step,
                    &mut row[first..last],
                );
            } else {
                row.fill(0.0);
            }
        }
    }
}

/// The local maxima of the layers above `config.threshold` (3 × 3 × 3 neighbourhoods),
/// refined by quadratic interpolation in (x, y, scale), those inside `rect` pushed into
/// `out` (the strongest kept).
fn maxima<const N: usize>(
    ii: &IntegralImage<'_>,
    config: &SurfConfig,
    buffer: &[f32],
    grid: Grid,
    sizes: &[usize],
    rect: Rect,
    out: &mut Vec<Keypoint, N>,
) {
    let Grid {
        k0x,
        k0y,
        nx,
        ny,
        step,
    } = grid;
    let layers = sizes.len();
    let plane = nx * ny;
    let at = |i: usize, kx: usize, ky: usize| buffer[i * plane + ky * nx + kx];
    for i in 1..layers - 1 {
        for ky in 1..ny - 1 {
            for kx in 1..nx - 1 {
                let v = at(i, kx, ky);
                if !(v > config.threshold) {
                    continue;
                }
                let mut is_max = true;
                'n: for di in 0..3 {
                    for dy in 0..3 {
                        for dx in 0..3 {
                            if (di, dy, dx) != (1, 1, 1)
                                && !(at(i + di - 1, kx + dx - 1, ky + dy - 1) < v)
                            {
                                is_max = false;
                                break 'n;
                            }
                        }
                    }
                }
                if !is_max {
                    continue;
                }
                // Quadratic interpolation in (x, y, interval).
                let d = |di: isize, dx: isize, dy: isize| {
                    at(
                        (i as isize + di) as usize,
                        (kx as isize + dx) as usize,
                        (ky as isize + dy) as usize,
                    )
                };
                let g = Vector3::new(
                    (d(0, 1, 0) - d(0, -1, 0)) / 2.0,
                    (d(0, 0, 1) - d(0, 0, -1)) / 2.0,
                    (d(1, 0, 0) - d(-1, 0, 0)) / 2.0,
                );
                let hxx = d(0, 1, 0) - 2.0 * v + d(0, -1, 0);
                let hyy = d(0, 0, 1) - 2.0 * v + d(0, 0, -1);
                let hss = d(1, 0, 0) - 2.0 * v + d(-1, 0, 0);
                let hxy = (d(0, 1, 1) - d(0, -1, 1) - d(0, 1, -1) + d(0, -1, -1)) / 4.0;
                let hxs = (d(1, 1, 0) - d(1, -1, 0) - d(-1, 1, 0) + d(-1, -1, 0)) / 4.0;
                let hys = (d(1, 0, 1) - d(1, 0, -1) - d(-1, 0, 1) + d(-1, 0, -1)) / 4.0;
                let hm = Matrix3::new(hxx, hxy, hxs, hxy, hyy, hys, hxs, hys, hss);
                let Some(inv) = hm.try_inverse() else {
                    continue;
                };
                let o = -(inv * g);
                if !(o.iter().all(|c| c.abs() <= 1.0)) {
                    continue;
                }
                let x = ((k0x + kx) as f32 + o.x) * step as f32;
                let y = ((k0y + ky) as f32 + o.y) * step as f32;
                let (xs, ys) = (x as usize, y as usize);
                let inside =
                    x >= rect.x0 as f32 && y >= rect.y0 as f32 && xs < rect.x1 && ys < rect.y1;
                if !inside {
                    continue;
                }
                let size = sizes[i] as f32 + o.z * (sizes[i + 1] - sizes[i]) as f32;
                let scale = 1.2 * size / 9.0;
                let (dxx, dyy, _) = responses(
                    ii,
                    ((k0x + kx) * step) as isize,
                    ((k0y + ky) * step) as isize,
                    sizes[i],
                );
                let mut k = Keypoint {
                    x,
                    y,
                    scale,
                    angle: 0.0,
                    response: v,
                    dark_blob: dxx + dyy > 0.0,
                };
                if !config.upright {
                    k.angle = orientation(ii, k.x, k.y, k.scale);
                }
                push_strongest(out, k, |k| k.response);
            }
        }
    }
}
