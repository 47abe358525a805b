//! One point through the pyramid: Bouguet's coarse-to-fine Lucas–Kanade, per level
//! Gauss–Newton on the sum of squared differences between the template window in the
//! previous image and the moved window in the next one, then the final step on level 0.

use crate::affine::{generic_step, sample_window, window_reach, State};
use crate::config::{KltConfig, Motion, Status, Track};
use crate::gradient::{gradients, Derivative};
use crate::interpolate::{resample, sample_grid, window_interpolation, Interpolation};
use crate::level0::MARGIN;
use crate::residual::{
    bilinear_residual, dot2, residual_after_step, subtract_from_template, template_row, window_sums,
};
use crate::scratch::KltScratch;
use crate::solve::solve2;
use crate::weights::{weigh, weighs};
use crate::window::{corner_pixel, in_both, span, within, LANES, PAD_F};
use crate::Pyramid;
use relais_image::ImageView;

/// Update size, pixels of the level, below which the top level (and, with the affine or
/// photometric model, every level above 0) stops: its estimate is doubled and refined on
/// the level below, so more digits there are wasted work. (0.2 on every level above 0 of
/// the translation model was 5–9 % faster with docs/klt.md's cells unchanged, but on
/// sparse texture the first search then lost or mistracked several times more points:
/// see `first_search_on_sparse_texture` in tests/retry.rs. On the levels between the top
/// one and level 0 alone it does not: [`INTERMEDIATE_EPSILON`].)
pub(crate) const COARSE_EPSILON: f32 = 0.05;

/// Update size, pixels of the level, below which the translation model's levels between
/// the top level and level 0 stop (the top level, which finds the motion, keeps
/// [`COARSE_EPSILON`]). Against 0.05: docs/klt.md's geometric sums 2.3255 / 4.4116 →
/// 2.3264 / 4.4130 px, the same cell behind; the first search on sparse texture 106 / 44
/// → 104 / 44 points lost / tracked off; tracking 100 and 500 points 4 % faster
/// (`klt_time --split`). 0.1 gained 1.5 %; 0.3 and 0.5 no more than 0.2, with sums
/// 2.3275 / 4.4127 and 2.3274 / 4.4179 px and 47 and 51 points tracked off.
pub(crate) const INTERMEDIATE_EPSILON: f32 = 0.2;

/// Update size, pixels, below which the translation model's bilinear iterations on level
/// 0 stop: the cardinal-spline step after them measures the position (see `track_point`),
/// and the bilinear windows' own bias is about 0.02 px, so iterating them further buys
/// nothing. Against stopping at [`KltConfig::epsilon`]'s 0.01: docs/klt.md's geometric
/// cells' sums of the medians and 90th percentiles 2.3241 / 4.4152 → 2.3244 / 4.4142 px
/// (`fixtures/klt/worse_cells.py`, the same cell behind), pyramids + 500 points 2.94 →
/// 2.78 ms (`klt_time` minima). 0.2 and 0.3 were no faster and a little less accurate
/// (2.3308 / 4.4240 and 2.3336 / 4.4235 px); stopping after one bilinear iteration was
/// less accurate (2.3402 / 4.4504 px) and tracked fewer points (a second cell behind, in
/// the share tracked).
pub(crate) const SEED_EPSILON: f32 = 0.1;

/// Widest window, pixels, of the translation model's levels between the top level and
/// level 0: the widest odd side whose rows fill two 8-lane vectors (21 needs three).
/// Those levels refine an estimate the level above already brought within their reach;
/// the top level, which finds the motion, and level 0, which measures it, keep
/// [`KltConfig::window`]. Measured against 21 throughout (with uniform window weights,
/// before [`WINDOW_SIGMA`]): docs/klt.md's geometric cells
/// 2.043 / 3.932 → 2.043 / 3.926 px (sums of the medians and 90th percentiles), every
/// point still tracked; the first search on sparse texture (`first_search_on_sparse_texture`
/// in tests/retry.rs) 106 → 110 points lost, 51 → 44 of them tracked off; on 45–70 px
/// translations of four images, the points within 1 px the same but for coffee at 60 px
/// (100 → 99.8 %) and texture-1 at 70 px (33.1 → 30.6 %); pyramids + tracking 8 % faster
/// at 100 points, 13 % at 500.
pub(crate) const INTERMEDIATE_WINDOW: usize = 15;

pub(crate) fn track_point(
    prev: &Pyramid<'_>,
    next: &Pyramid<'_>,
    p: [f32; 2],
    guess: [f32; 2],
    top: usize,
    config: &KltConfig,
    sc: &mut KltScratch,
) -> Track {
    let (w, h) = prev.size();
    let lost = |status, at: [f32; 2]| Track {
        x: at[0],
        y: at[1],
        status,
        error: None,
    };
    if !within(p[0], p[1], w, h, 0.0) {
        return lost(Status::OutOfImage, p);
    }
    let top = top.min(prev.levels() - 1);
    // The copies of level 0 are the last point's, or of other images.
    sc.prev0.clear();
    sc.next0.clear();
    let scale_top = (1u32 << top) as f32;
    let mut s = State {
        d: [(guess[0] - p[0]) / scale_top, (guess[1] - p[1]) / scale_top],
        a: [0.0; 4],
        gain: 1.0,
        bias: 0.0,
    };
    let n = config.window;
    let ws = n.next_multiple_of(LANES);
    let m = n * ws;
    let half = (n / 2) as f32;
    // The translation model puts the level-0 window on the pixel grid (centred on the
    // pixel nearest the point: a translation is the same for every pixel of the patch,
    // so the template is read in place, not interpolated), differentiates it by the
    // five-point derivative (`Derivative`), iterates with bilinear moved windows and ends
    // with a cardinal-spline step (below). The coarser levels differentiate by Scharr;
    // those between the top level and level 0 use windows of at most
    // INTERMEDIATE_WINDOW and read them in place too, centred on their own pixel nearest
    // the point, while the top level, which finds the motion, centres its window on the
    // point itself. (On-grid windows on every level lost or mistracked more points of
    // sparse texture in the first search, 165 / 76 of 3640 against 110 / 46 off-grid,
    // beyond the bounds of `first_search_on_sparse_texture` in tests/retry.rs; on the
    // intermediate levels only, 106 / 44, with docs/klt.md's geometric sums 2.3244 /
    // 4.4142 → 2.3255 / 4.4116 px and 100 and 500 points' tracking 6 % faster, `klt_time
    // --split`. Central differences on the coarse levels, measured with on-grid windows
    // on all of them, lost more points as well.) The affine and photometric
    // models centre every window on the point, differentiate by Scharr and sample level
    // 0 bicubically (Catmull–Rom) throughout: the spline there raised the replay's vision
    // registration error from 0.061 to 0.068 px (mean).
    let generic = config.photometric || config.motion == Motion::Affine;
    let mut tensor = [0.0f32; 3];
    let mut c = [0.0f32; 2];
    // The current level's window columns and rows inside the image.
    let mut valid = [0..0, 0..0];
    // The current level's template patch, in the pyramid or in `sc.t`.
    let mut template: Option<ImageView<'_, f32>> = None;
    for level in (0..=top).rev() {
        // This level's window (level 0's is the configured one, which the code after the
        // loop uses): narrower between the top level and level 0 with the translation
        // model.
        let n = if !generic && level > 0 && level < top {
            n.min(INTERMEDIATE_WINDOW)
        } else {
            n
        };
        let ws = n.next_multiple_of(LANES);
        let m = n * ws;
        let half = (n / 2) as f32;
        let patch = (ws + 2, n + 2);
        let (lw, lh) = next.level_size(level);
        let scale = (1u32 << level) as f32;
        c = [p[0] / scale + PAD_F, p[1] / scale + PAD_F];
        // Top-left of the template patch (with its ring).
        let origin = |c: f32| c - half - 1.0;
        // The translation model reads its template in place, centred on the level's
        // pixel nearest the point, on every level but the top one (see above).
        let on_grid = !generic && (level == 0 || level < top);
        if on_grid {
            c = [libm::roundf(c[0]), libm::roundf(c[1])];
        }
        // Padded levels: level pixel (x, y) is at (x + PAD, y + PAD) − `oi` in `li`, the
        // previous image's level; on level 0, a copy of the template's pixels with the
        // ring its derivative reads and the bicubic taps (`oi` its top-left).
        let (li, oi) = if level > 0 {
            match prev.padded(level) {
                Some(view) => (view, [0.0; 2]),
                None => return lost(Status::OutOfImage, p),
            }
        } else {
            // On the grid: the five-point derivative's ring around the patch; off it, the
            // bicubic taps (−1..=2).
            let corner = [origin(c[0]), origin(c[1])].map(|v| libm::floorf(v) as isize - 1);
            let size = if on_grid {
                [patch.0 + 2, patch.1 + 2]
            } else {
                [patch.0 + 3, patch.1 + 3]
            };
            match sc.prev0.cover(&prev.source(), corner, size, 0) {
                Some(copy) => copy,
                None => return lost(Status::OutOfImage, p),
            }
        };
        let in_place = if !on_grid {
            None
        } else {
            let (x0, y0) = (origin(c[0]) - oi[0], origin(c[1]) - oi[1]);
            (x0 >= 0.0 && y0 >= 0.0)
                .then(|| li.sub_view(x0 as usize, y0 as usize, patch.0, patch.1).ok())
                .flatten()
        };
        let tv = match in_place {
            Some(view) => view,
            None => {
                let (x0, y0) = (origin(c[0]) - oi[0], origin(c[1]) - oi[1]);
                let t = &mut sc.t[..patch.0 * patch.1];
                let how = window_interpolation(generic && level == 0);
                resample(how, &li, x0, y0, patch.0, patch.1, t, &mut sc.cubic);
                match ImageView::new(&sc.t[..patch.0 * patch.1], patch.0, patch.1, patch.0) {
                    Ok(view) => view,
                    Err(_) => return lost(Status::OutOfImage, p),
                }
            }
        };
        // Window columns and rows inside the level: x within [0, lw − 1], and on level 0
        // within [1, lw − 2] (the edge pixel's derivative reads the repeated border,
        // which biases the final estimate; on the coarse levels that pixel's say helps
        // the reach more than its bias hurts, measured on 30 px motions).
        let edge = if level == 0 { 1.0 } else { 0.0 };
        valid = [
            span(c[0] - PAD_F - half, lw, edge, n),
            span(c[1] - PAD_F - half, lh, edge, n),
        ];
        // The translation model's level 0 reads its five-point derivative in place from
        // the copy, with a ring of two (the template keeps a ring of one).
        let more = Derivative::FivePoint.ring() - 1;
        let (x0, y0) = (
            origin(c[0]) - more as f32 - oi[0],
            origin(c[1]) - more as f32 - oi[1],
        );
        let (ww, wh) = (patch.0 + 2 * more, patch.1 + 2 * more);
        let wide = (!generic && level == 0 && x0 >= 0.0 && y0 >= 0.0)
            .then(|| li.sub_view(x0 as usize, y0 as usize, ww, wh).ok())
            .flatten();
        let (filter, gv) = match wide {
            Some(wide) => (Derivative::FivePoint, wide),
            None => (Derivative::Scharr, tv),
        };
        tensor = gradients(&gv, n, valid.clone(), &mut sc.gx, &mut sc.gy, filter);
        template = Some(tv);
        let [sxx, sxy, syy] = tensor;
        let area = (valid[0].len() * valid[1].len()).max(1) as f32;
        // Smallest eigenvalue of the mean tensor at least the threshold t:
        // tr/2 − √disc ≥ t·area, tested squared (m ≥ 0 and m² ≥ disc). libm's square root
        // is a legacy-SSE `sqrtss` in inline assembly, which stalls code built for AVX
        // (`-C target-cpu=x86-64-v3`: pyramids + 500 points 3.08 → 2.73 ms without it,
        // `klt_time` minima; baseline x86-64 builds the same).
        let margin = 0.5 * (sxx + syy) - config.min_eigenvalue * area;
        let disc = 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy;
        let textured = margin >= 0.0 && margin * margin >= disc;
        let det = sxx * syy - sxy * sxy;
        if !textured || !(det > f32::EPSILON) {
            if level == 0 {
                return lost(Status::LowTexture, [p[0] + s.d[0], p[1] + s.d[1]]);
            }
            // Too flat at this resolution: carry the estimate down unchanged.
            s.d = [2.0 * s.d[0], 2.0 * s.d[1]];
            continue;
        }
        // The translation model's level 0 weighs its window (WINDOW_SIGMA) when the
        // image holds all of it: the Gauss–Newton sums use the weighted gradients and
        // tensor from here on (the eigenvalue test above and the final residual use the
        // plain ones). A window the image edge cuts keeps uniform weights: its point is
        // near the edge, and weighting towards it put the most weight where the moved
        // window meets what came into view
        // (`points_moving_into_view_from_the_edge_are_followed`: worst 0.229 px uniform,
        // 0.270 weighted).
        let weighted = level == 0 && weighs(generic, &valid, n);
        if weighted {
            tensor = weigh(&sc.weights, [&sc.gx, &sc.gy], [&mut sc.wgx, &mut sc.wgy], m);
        }
        let mut prev_step = [0.0f32; 2];
        // A coarse level only seeds the next one: the top level stops at COARSE_EPSILON,
        // the translation model's levels between it and level 0 at
        // INTERMEDIATE_EPSILON; that model's level 0 seeds its spline step: SEED_EPSILON.
        let eps = if level == 0 {
            if generic {
                config.epsilon
            } else {
                config.epsilon.max(SEED_EPSILON)
            }
        } else if !generic && level < top {
            config.epsilon.max(INTERMEDIATE_EPSILON)
        } else {
            config.epsilon.max(COARSE_EPSILON)
        };
        // The next image's level; on level 0, copies of the moved windows (below).
        let padded_next = next.padded(level);
        for it in 0..config.max_iterations {
            let q = [c[0] + s.d[0], c[1] + s.d[1]];
            let (qx, qy) = (q[0] - PAD_F, q[1] - PAD_F);
            // A window centre more than half a window outside the image is lost, on
            // every level. (Handing a coarse level's starting estimate down instead, as
            // OpenCV does, kept a few more points of docs/klt.md's 30 px motions but
            // raised the replay's vision position error from 0.029 to 0.043 m in the
            // mean, 0.047 to 0.113 m at the 95th percentile: the points it keeps are
            // tracked a little off and pass the forward-backward check.)
            if !within(qx, qy, lw, lh, half) {
                return lost(Status::OutOfImage, [qx * scale, qy * scale]);
            }
            // Padded level pixel (x, y) is at (x + PAD, y + PAD) − `oj` in `lj`: on level
            // 0, a copy of the pixels the moved window reads, with MARGIN to spare for
            // the next iterations.
            let reach = if generic {
                window_reach(q, &s, n)
            } else {
                Some((corner_pixel([q[0] - half, q[1] - half], 0), [ws + 1, n + 1]))
            };
            let next_view = match (padded_next, reach) {
                (Some(view), _) => Some((view, [0.0; 2])),
                (None, Some((corner, size))) => {
                    sc.next0.cover(&next.source(), corner, size, MARGIN)
                }
                (None, None) => None,
            };
            let Some((lj, oj)) = next_view else {
                if generic {
                    break;
                }
                return lost(Status::OutOfImage, [qx * scale, qy * scale]);
            };
            let step = if generic {
                let at = [q[0] - oj[0], q[1] - oj[1]];
                sample_window(level, &lj, at, &s, n, &mut sc.j, &mut sc.cubic);
                match generic_step(&mut s, config, n, &tv, &sc.gx, &sc.gy, &sc.j) {
                    Some(step) => step,
                    None => break,
                }
            } else {
                let (x0, y0) = (q[0] - half - oj[0], q[1] - half - oj[1]);
                // On level 0 only pixels inside the image in both windows have a say:
                // where the moved window hangs over the edge, its repeated border pulls
                // the estimate along the edge. (On the coarse levels the same cut cost
                // reach at 30 px: camera 98.9 → 96.6 % tracked.)
                let both = if level == 0 {
                    let corner = [q[0] - half - PAD_F, q[1] - half - PAD_F];
                    in_both(&valid, corner, (lw, lh), 0.0, n)
                } else {
                    valid.clone()
                };
                let (wx, wy) = if weighted {
                    (&sc.wgx[..], &sc.wgy[..])
                } else {
                    (&sc.gx[..], &sc.gy[..])
                };
                let (b, t) = if both == valid {
                    let fused = bilinear_residual(&lj, x0, y0, ws, n, &tv, wx, wy);
                    let b = fused.unwrap_or_else(|| {
                        sample_grid(&lj, x0, y0, ws, n, &mut sc.j);
                        subtract_from_template(&tv, n, ws, &mut sc.j);
                        dot2(&wx[..m], &wy[..m], &sc.j[..m])
                    });
                    (b, tensor)
                } else {
                    sample_grid(&lj, x0, y0, ws, n, &mut sc.j);
                    subtract_from_template(&tv, n, ws, &mut sc.j);
                    window_sums([wx, wy], [&sc.gx, &sc.gy], &sc.j, ws, &both)
                };
                let Some([dx, dy]) = solve2(t, b) else {
                    break;
                };
                s.d[0] += dx;
                s.d[1] += dy;
                [dx, dy]
            };
            if step[0] * step[0] + step[1] * step[1] < eps * eps {
                break;
            }
            // Oscillation between two positions: settle in the middle.
            if it > 0
                && libm::fabsf(step[0] + prev_step[0]) < eps
                && libm::fabsf(step[1] + prev_step[1]) < eps
            {
                s.d[0] -= 0.5 * step[0];
                s.d[1] -= 0.5 * step[1];
                break;
            }
            prev_step = step;
        }
        if level > 0 {
            s.d = [2.0 * s.d[0], 2.0 * s.d[1]];
        }
    }
    let mut at = [p[0] + s.d[0], p[1] + s.d[1]];
    if !(within(at[0], at[1], w, h, 0.0)) {
        return lost(Status::OutOfImage, at);
    }
    let Some(tv) = template else {
        return lost(Status::OutOfImage, p);
    };
    // The level-0 window's centre in the next image (padded pixels), and a copy of the
    // pixels its final window reads (`oj` its top-left): the bicubic taps of the
    // deformed window, or the spline's around the translated one.
    let q = [c[0] + s.d[0], c[1] + s.d[1]];
    let reach = if generic {
        window_reach(q, &s, n)
    } else {
        Some((corner_pixel([q[0] - half, q[1] - half], 2), [ws + 5, n + 5]))
    };
    let copy = reach.and_then(|(corner, size)| sc.next0.cover(&next.source(), corner, size, 0));
    let Some((lj, oj)) = copy else {
        // Only a deformation too large for the copy (the translation's always fits).
        return lost(Status::LargeResidual, at);
    };
    let q = [q[0] - oj[0], q[1] - oj[1]];
    // The residual is a mean over the window's pixels inside the image (never empty here:
    // level 0 passed the eigenvalue test).
    let valid_area = (valid[0].len() * valid[1].len()).max(1) as f32;
    let error = if generic {
        // Final comparison with the level-0 template.
        sample_window(0, &lj, q, &s, n, &mut sc.j, &mut sc.cubic);
        let mut sum = 0.0f32;
        for jy in valid[1].clone() {
            let row = jy * ws + valid[0].start..jy * ws + valid[0].end;
            let t = template_row(&tv, jy, n)
                .get(valid[0].clone())
                .unwrap_or(&[]);
            for (jk, tk) in sc.j[row].iter().zip(t) {
                sum += libm::fabsf(jk - (s.gain * tk + s.bias));
            }
        }
        sum / valid_area
    } else {
        // A Gauss–Newton step with the moved window interpolated by the cardinal cubic
        // spline removes the bias of the bilinear iterations (and Catmull–Rom's, which
        // the step used before: docs/klt.md's translation medians fell by about a third
        // on the photographs). One step: a second one when the first moved by more than
        // 0.01 or 0.03 px left the geometric cells' sums of medians and 90th percentiles
        // at 2.049 / 3.931 and 2.042 / 3.934 px, against 2.042 / 3.929 with one (measured
        // with coarse-level settings since reverted; see INTERMEDIATE_WINDOW for now).
        resample(
            Interpolation::Spline,
            &lj,
            q[0] - half,
            q[1] - half,
            ws,
            n,
            &mut sc.j,
            &mut sc.cubic,
        );
        subtract_from_template(&tv, n, ws, &mut sc.j);
        // As in the iterations, pixels outside the image in either window are left out
        // (the spline's taps reach further: the moved window's edge pixel too).
        let corner = [q[0] + oj[0] - half - PAD_F, q[1] + oj[1] - half - PAD_F];
        let both = in_both(&valid, corner, (w, h), 1.0, n);
        // Level 0's valid columns and rows (the loop ends there, or returned lost).
        let (wx, wy) = if weighs(generic, &valid, n) {
            (&sc.wgx[..], &sc.wgy[..])
        } else {
            (&sc.gx[..], &sc.gy[..])
        };
        let (b, t) = if both == valid {
            (dot2(&wx[..m], &wy[..m], &sc.j[..m]), tensor)
        } else {
            window_sums([wx, wy], [&sc.gx, &sc.gy], &sc.j, ws, &both)
        };
        let [dx, dy] = solve2(t, b)
            .filter(|[x, y]| x * x + y * y < 1.0)
            .unwrap_or([0.0; 2]);
        (at[0], at[1]) = (at[0] + dx, at[1] + dy);
        // j holds T − J before the step; after it, T − J ≈ (T − J) − ∇T·δ.
        residual_after_step(&sc.j, &sc.gx, &sc.gy, ws, &valid, [dx, dy]) / valid_area
    };
    if !(within(at[0], at[1], w, h, 0.0)) {
        return lost(Status::OutOfImage, at);
    }
    let status = if error <= config.max_residual {
        Status::Tracked
    } else {
        Status::LargeResidual
    };
    Track {
        x: at[0],
        y: at[1],
        status,
        error: Some(error),
    }
}
