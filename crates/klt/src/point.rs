//! One point through the pyramid: Bouguet's coarse-to-fine Lucas–Kanade, per level
//! Gauss–Newton on the sum of squared differences between the template window in the
//! previous image and the moved window in the next one, then the final step on level 0.

use crate::affine::{generic_step, sample_window, window_reach, State};
use crate::config::{KltConfig, Motion, Status, Track};
use crate::gradient::{gradients, Derivative};
use crate::interpolate::CUBIC_SCRATCH;
use crate::interpolate::{resample, sample_grid, window_interpolation, Interpolation};
use crate::level0::{Level0Patch, MARGIN};
use crate::residual::{
    bilinear_residual, dot2, residual_after_step, subtract_from_template, template_row, window_sums,
};
use crate::scratch::{KltScratch, TemplateBuffers, WorkBuffers, NEXT0};
use crate::solve::solve2;
use crate::weights::{weigh, weighs};
use crate::window::{corner_pixel, in_both, span, within, LANES, PAD_F};
use crate::Pyramid;
use core::ops::Range;
use relais_image::ImageView;

/// Update size, pixels of the level, below which the top level (and, with the affine or
/// photometric model, every level above 0) stops: its estimate is doubled and refined on
/// the level below, so more digits there are wasted work. Measured in
/// docs/benchmarks.md, "klt windows and steps".
pub(crate) const COARSE_EPSILON: f32 = 0.05;

/// Update size, pixels of the level, below which the translation model's levels between
/// the top level and level 0 stop (the top level, which finds the motion, keeps
/// [`COARSE_EPSILON`]). Measured in docs/benchmarks.md, "klt windows and steps".
pub(crate) const INTERMEDIATE_EPSILON: f32 = 0.2;

/// Update size, pixels, below which the translation model's bilinear iterations on level
/// 0 stop: the cardinal-spline step after them measures the position, and the bilinear
/// windows' own bias is about 0.02 px, so iterating them further buys nothing. Measured
/// in docs/benchmarks.md, "klt windows and steps".
pub(crate) const SEED_EPSILON: f32 = 0.1;

/// Widest window, pixels, of the translation model's levels between the top level and
/// level 0: the widest odd side whose rows fill two 8-lane vectors (21 needs three).
/// Those levels refine an estimate the level above already brought within their reach;
/// the top level, which finds the motion, and level 0, which measures it, keep
/// [`KltConfig::window`]. Measured in docs/benchmarks.md, "klt windows and steps".
pub(crate) const INTERMEDIATE_WINDOW: usize = 15;

/// One point's search through the pyramid, from the top level down (Bouguet): per
/// level a template window around the point in the previous image, Gauss–Newton
/// iterations that move (and, with the affine model, deform) the window in the next one
/// until the update is small, the estimate doubled for the level below; on level 0 a
/// final comparison gives the residual (and, for the translation model, a last step on
/// cardinal-spline windows gives the position).
///
/// The translation model puts its level-0 window on the pixel grid, centred on the pixel
/// nearest the point (a translation moves every pixel alike, so the template is read in
/// place, not interpolated), differentiates it by the five-point derivative, iterates on
/// bilinear moved windows and ends with the spline step. Its coarser levels
/// differentiate by Scharr; those between the top level and level 0 use windows of at
/// most [`INTERMEDIATE_WINDOW`] read in place too, centred on their own pixel nearest the
/// point, while the top level, which finds the motion, centres its window on the point
/// itself. The affine and photometric models centre every window on the point,
/// differentiate by Scharr and sample level 0 bicubically (Catmull–Rom) throughout.
/// docs/benchmarks.md ("klt windows and steps") has the measurements behind each choice.
pub(crate) struct PointSearch<'a, 'p> {
    prev: &'a Pyramid<'p>,
    next: &'a Pyramid<'p>,
    config: &'a KltConfig,
    /// The point, level-0 pixels of the previous image.
    p: [f32; 2],
    /// The search's top level.
    top: usize,
    /// The affine or photometric model (deformed windows, Scharr, Catmull–Rom).
    generic: bool,
}

/// One level's template window and what its iterations read.
struct LevelWindow<'t> {
    level: usize,
    /// Window side, its row stride (whole lanes), their product and half the side.
    n: usize,
    ws: usize,
    m: usize,
    half: f32,
    /// The level's size, pixels.
    size: (usize, usize),
    /// Level-0 pixels per pixel of the level.
    scale: f32,
    /// The template window's centre, padded pixels of the level.
    c: [f32; 2],
    /// The window's columns and rows inside the level.
    valid: [Range<usize>; 2],
    /// The template patch (the window with its one-pixel ring).
    template: ImageView<'t, f32>,
    /// The structure tensor [Σgx², Σgxgy, Σgy²] the steps solve with (weighted when
    /// `weighted`).
    tensor: [f32; 3],
    /// Level 0 of the translation model weighs its window (weights.rs) when the image
    /// holds all of it: the Gauss–Newton sums use the weighted gradients and tensor (the
    /// eigenvalue test and the final residual the plain ones). A window the image edge
    /// cuts keeps uniform weights: weighting towards the edge put the most weight where
    /// the moved window meets what came into view.
    weighted: bool,
}

/// What a level's template window came to.
enum Setup<'t> {
    Ready(LevelWindow<'t>),
    /// Too flat (or one-dimensional) at this resolution.
    Flat,
    /// The window cannot be read: the point is lost out of the image.
    Lost,
}

/// A point not found, with the last estimate.
fn lost(status: Status, at: [f32; 2]) -> Track {
    Track {
        x: at[0],
        y: at[1],
        status,
        error: None,
    }
}

impl<'a, 'p> PointSearch<'a, 'p> {
    /// The search of `p` (level-0 pixels of `prev`'s image) into `next`'s, from level
    /// `top` (at most the pyramids' top level).
    pub(crate) fn new(
        prev: &'a Pyramid<'p>,
        next: &'a Pyramid<'p>,
        config: &'a KltConfig,
        p: [f32; 2],
        top: usize,
    ) -> Self {
        PointSearch {
            prev,
            next,
            config,
            p,
            top: top.min(prev.levels() - 1),
            generic: config.photometric || config.motion == Motion::Affine,
        }
    }

    /// The point's track, the search started at `guess` (level-0 pixels of the next
    /// image).
    pub(crate) fn run(&self, guess: [f32; 2], sc: &mut KltScratch) -> Track {
        let (w, h) = self.prev.size();
        let p = self.p;
        if !within(p[0], p[1], w, h, 0.0) {
            return lost(Status::OutOfImage, p);
        }
        // The copies of level 0 are the last point's, or of other images.
        sc.template.prev0.clear();
        sc.next0.clear();
        let scale_top = (1u32 << self.top) as f32;
        let mut s = State {
            d: [(guess[0] - p[0]) / scale_top, (guess[1] - p[1]) / scale_top],
            a: [0.0; 4],
            gain: 1.0,
            bias: 0.0,
        };
        for level in (1..=self.top).rev() {
            match self.level_window(level, &mut sc.template, &mut sc.work) {
                Setup::Lost => return lost(Status::OutOfImage, p),
                // Too flat at this resolution: the estimate goes down unchanged.
                Setup::Flat => {}
                Setup::Ready(lv) => {
                    if let Err(track) = self.iterate(&lv, &mut s, &mut sc.next0, &mut sc.work) {
                        return track;
                    }
                }
            }
            s.d = [2.0 * s.d[0], 2.0 * s.d[1]];
        }
        let lv = match self.level_window(0, &mut sc.template, &mut sc.work) {
            Setup::Lost => return lost(Status::OutOfImage, p),
            Setup::Flat => return lost(Status::LowTexture, [p[0] + s.d[0], p[1] + s.d[1]]),
            Setup::Ready(lv) => lv,
        };
        if let Err(track) = self.iterate(&lv, &mut s, &mut sc.next0, &mut sc.work) {
            return track;
        }
        self.finish(&lv, &s, &mut sc.next0, &mut sc.work)
    }

    /// Level `level`'s template window: where it is read, its gradients into `work`, the
    /// eigenvalue test and, on level 0 of the translation model, the window weights.
    fn level_window<'t>(
        &self,
        level: usize,
        tb: &'t mut TemplateBuffers,
        work: &mut WorkBuffers,
    ) -> Setup<'t>
    where
        'a: 't,
    {
        let generic = self.generic;
        let n = self.config.window;
        // Narrower between the top level and level 0 with the translation model.
        let n = if !generic && level > 0 && level < self.top {
            n.min(INTERMEDIATE_WINDOW)
        } else {
            n
        };
        let ws = n.next_multiple_of(LANES);
        let half = (n / 2) as f32;
        let size = self.next.level_size(level);
        let scale = (1u32 << level) as f32;
        let mut c = [self.p[0] / scale + PAD_F, self.p[1] / scale + PAD_F];
        // The translation model reads its template in place, centred on the level's
        // pixel nearest the point, on every level but the top one.
        let on_grid = !generic && (level == 0 || level < self.top);
        if on_grid {
            c = [libm::roundf(c[0]), libm::roundf(c[1])];
        }
        let Some((tv, gv, filter)) = self.template_patch(level, c, n, on_grid, tb, &mut work.cubic)
        else {
            return Setup::Lost;
        };
        // Window columns and rows inside the level: x within [0, lw − 1], and on level 0
        // within [1, lw − 2] (the edge pixel's derivative reads the repeated border,
        // which biases the final estimate; on the coarse levels that pixel's say helps
        // the reach more than its bias hurts).
        let edge = if level == 0 { 1.0 } else { 0.0 };
        let valid = [
            span(c[0] - PAD_F - half, size.0, edge, n),
            span(c[1] - PAD_F - half, size.1, edge, n),
        ];
        let tensor = gradients(&gv, n, valid.clone(), &mut work.gx, &mut work.gy, filter);
        if !self.textured(tensor, &valid) {
            return Setup::Flat;
        }
        let m = n * ws;
        let weighted = level == 0 && weighs(generic, &valid, n);
        let tensor = if weighted {
            let (gx, gy) = (&work.gx, &work.gy);
            weigh(&work.weights, [gx, gy], [&mut work.wgx, &mut work.wgy], m)
        } else {
            tensor
        };
        Setup::Ready(LevelWindow {
            level,
            n,
            ws,
            m,
            half,
            size,
            scale,
            c,
            valid,
            template: tv,
            tensor,
            weighted,
        })
    }

    /// The template patch of a window of side `n` centred at `c` (padded pixels of
    /// `level`) and the view its gradients are read from, with their filter: on level 0
    /// of the translation model the five-point derivative in place from the copy of
    /// level 0 (its ring of two), else Scharr on the patch. `None` when the pixels cannot
    /// be read (outside what a level or a copy of level 0 holds).
    fn template_patch<'t>(
        &self,
        level: usize,
        c: [f32; 2],
        n: usize,
        on_grid: bool,
        tb: &'t mut TemplateBuffers,
        cubic: &mut [f32; CUBIC_SCRATCH],
    ) -> Option<(ImageView<'t, f32>, ImageView<'t, f32>, Derivative)>
    where
        'a: 't,
    {
        let generic = self.generic;
        let half = (n / 2) as f32;
        let patch = (n.next_multiple_of(LANES) + 2, n + 2);
        // Top-left of the template patch (with its ring).
        let origin = |c: f32| c - half - 1.0;
        // Padded levels: level pixel (x, y) is at (x + PAD, y + PAD) − `oi` in `li`, the
        // previous image's level; on level 0, a copy of the template's pixels with the
        // ring its derivative reads and the bicubic taps (`oi` its top-left).
        let TemplateBuffers { t, prev0 } = tb;
        let (li, oi) = if level > 0 {
            (self.prev.padded(level)?, [0.0; 2])
        } else {
            // On the grid: the five-point derivative's ring around the patch; off it, the
            // bicubic taps (−1..=2).
            let corner = [origin(c[0]), origin(c[1])].map(|v| libm::floorf(v) as isize - 1);
            let size = if on_grid {
                [patch.0 + 2, patch.1 + 2]
            } else {
                [patch.0 + 3, patch.1 + 3]
            };
            prev0.cover(&self.prev.source(), corner, size, 0)?
        };
        let (x0, y0) = (origin(c[0]) - oi[0], origin(c[1]) - oi[1]);
        let in_place = (on_grid && x0 >= 0.0 && y0 >= 0.0)
            .then(|| li.sub_view(x0 as usize, y0 as usize, patch.0, patch.1).ok())
            .flatten();
        let tv = match in_place {
            Some(view) => view,
            None => {
                let t = &mut t[..patch.0 * patch.1];
                let how = window_interpolation(generic && level == 0);
                resample(how, &li, x0, y0, patch.0, patch.1, t, cubic);
                ImageView::new(&t[..], patch.0, patch.1, patch.0).ok()?
            }
        };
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
        Some(match wide {
            Some(wide) => (tv, wide, Derivative::FivePoint),
            None => (tv, tv, Derivative::Scharr),
        })
    }

    /// Whether the smallest eigenvalue of the mean structure tensor over the `valid`
    /// pixels reaches [`KltConfig::min_eigenvalue`] (and the tensor is not singular):
    /// tr/2 − √disc ≥ t·area, tested squared (m ≥ 0 and m² ≥ disc) without a square root
    /// (docs/benchmarks.md, "klt windows and steps": libm's stalls AVX builds).
    fn textured(&self, [sxx, sxy, syy]: [f32; 3], valid: &[Range<usize>; 2]) -> bool {
        let area = (valid[0].len() * valid[1].len()).max(1) as f32;
        let margin = 0.5 * (sxx + syy) - self.config.min_eigenvalue * area;
        let disc = 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy;
        let det = sxx * syy - sxy * sxy;
        margin >= 0.0 && margin * margin >= disc && det > f32::EPSILON
    }

    /// The update size below which the level's iterations stop: a coarse level only
    /// seeds the next one ([`COARSE_EPSILON`], [`INTERMEDIATE_EPSILON`]), and the
    /// translation model's level 0 seeds its spline step ([`SEED_EPSILON`]).
    fn epsilon(&self, level: usize) -> f32 {
        let eps = self.config.epsilon;
        if level == 0 {
            if self.generic {
                eps
            } else {
                eps.max(SEED_EPSILON)
            }
        } else if !self.generic && level < self.top {
            eps.max(INTERMEDIATE_EPSILON)
        } else {
            eps.max(COARSE_EPSILON)
        }
    }

    /// The level's Gauss–Newton iterations, moving `s`; `Err` with the lost track when
    /// the window leaves the image.
    fn iterate(
        &self,
        lv: &LevelWindow<'_>,
        s: &mut State,
        next0: &mut Level0Patch<NEXT0>,
        work: &mut WorkBuffers,
    ) -> Result<(), Track> {
        let (n, half, scale) = (lv.n, lv.half, lv.scale);
        let eps = self.epsilon(lv.level);
        let mut prev_step = [0.0f32; 2];
        // The next image's level; on level 0, copies of the moved windows (below).
        let padded_next = self.next.padded(lv.level);
        for it in 0..self.config.max_iterations {
            let q = [lv.c[0] + s.d[0], lv.c[1] + s.d[1]];
            let (qx, qy) = (q[0] - PAD_F, q[1] - PAD_F);
            // A window centre more than half a window outside the image is lost, on
            // every level (docs/benchmarks.md, "klt windows and steps").
            if !within(qx, qy, lv.size.0, lv.size.1, half) {
                return Err(lost(Status::OutOfImage, [qx * scale, qy * scale]));
            }
            // Padded level pixel (x, y) is at (x + PAD, y + PAD) − `oj` in `lj`: on level
            // 0, a copy of the pixels the moved window reads, with MARGIN to spare for
            // the next iterations.
            let reach = if self.generic {
                window_reach(q, s, n)
            } else {
                Some((
                    corner_pixel([q[0] - half, q[1] - half], 0),
                    [lv.ws + 1, n + 1],
                ))
            };
            let next_view = match (padded_next, reach) {
                (Some(view), _) => Some((view, [0.0; 2])),
                (None, Some((corner, size))) => {
                    next0.cover(&self.next.source(), corner, size, MARGIN)
                }
                (None, None) => None,
            };
            let Some((lj, oj)) = next_view else {
                if self.generic {
                    break;
                }
                return Err(lost(Status::OutOfImage, [qx * scale, qy * scale]));
            };
            let step = if self.generic {
                let at = [q[0] - oj[0], q[1] - oj[1]];
                let WorkBuffers {
                    gx, gy, j, cubic, ..
                } = work;
                sample_window(lv.level, &lj, at, s, n, j, cubic);
                match generic_step(s, self.config, n, &lv.template, gx, gy, j) {
                    Some(step) => step,
                    None => break,
                }
            } else {
                let corner = [q[0] - half - oj[0], q[1] - half - oj[1]];
                let Some([dx, dy]) = translation_step(lv, &lj, corner, q, work) else {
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
        Ok(())
    }

    /// Level 0's final comparison from the iterations' state: the mean absolute residual
    /// over the window's pixels inside the image and, for the translation model, the
    /// spline step's position.
    fn finish(
        &self,
        lv: &LevelWindow<'_>,
        s: &State,
        next0: &mut Level0Patch<NEXT0>,
        work: &mut WorkBuffers,
    ) -> Track {
        let (w, h) = self.prev.size();
        let p = self.p;
        let at = [p[0] + s.d[0], p[1] + s.d[1]];
        if !(within(at[0], at[1], w, h, 0.0)) {
            return lost(Status::OutOfImage, at);
        }
        let (n, half, ws) = (lv.n, lv.half, lv.ws);
        // The level-0 window's centre in the next image (padded pixels), and a copy of the
        // pixels its final window reads (`oj` its top-left): the bicubic taps of the
        // deformed window, or the spline's around the translated one.
        let q = [lv.c[0] + s.d[0], lv.c[1] + s.d[1]];
        let reach = if self.generic {
            window_reach(q, s, n)
        } else {
            Some((corner_pixel([q[0] - half, q[1] - half], 2), [ws + 5, n + 5]))
        };
        let copy =
            reach.and_then(|(corner, size)| next0.cover(&self.next.source(), corner, size, 0));
        let Some((lj, oj)) = copy else {
            // Only a deformation too large for the copy (the translation's always fits).
            return lost(Status::LargeResidual, at);
        };
        let q = [q[0] - oj[0], q[1] - oj[1]];
        // The residual is a mean over the window's pixels inside the image (never empty
        // here: level 0 passed the eigenvalue test).
        let valid_area = (lv.valid[0].len() * lv.valid[1].len()).max(1) as f32;
        let (at, error) = if self.generic {
            let WorkBuffers { j, cubic, .. } = work;
            (at, generic_residual(lv, &lj, q, s, j, cubic) / valid_area)
        } else {
            let corner = [q[0] + oj[0] - half - PAD_F, q[1] + oj[1] - half - PAD_F];
            let (step, sum) = spline_step(lv, &lj, q, corner, (w, h), work);
            ([at[0] + step[0], at[1] + step[1]], sum / valid_area)
        };
        if !(within(at[0], at[1], w, h, 0.0)) {
            return lost(Status::OutOfImage, at);
        }
        let status = if error <= self.config.max_residual {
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
}

/// One translation step of level `lv` with the moved window's top-left at `corner`
/// (pixels of `lj`) and its centre at `q` (padded pixels): bilinear moved window, the
/// (weighted) Gauss–Newton sums, the 2 × 2 solve; `None` when the tensor is singular.
/// On level 0 only pixels inside the image in both windows have a say: where the moved
/// window hangs over the edge its repeated border pulls the estimate along the edge.
fn translation_step(
    lv: &LevelWindow<'_>,
    lj: &ImageView<'_, f32>,
    [x0, y0]: [f32; 2],
    q: [f32; 2],
    work: &mut WorkBuffers,
) -> Option<[f32; 2]> {
    let (n, ws, m, half) = (lv.n, lv.ws, lv.m, lv.half);
    let both = if lv.level == 0 {
        let corner = [q[0] - half - PAD_F, q[1] - half - PAD_F];
        in_both(&lv.valid, corner, lv.size, 0.0, n)
    } else {
        lv.valid.clone()
    };
    let WorkBuffers {
        gx,
        gy,
        j,
        wgx,
        wgy,
        ..
    } = work;
    let (wx, wy) = if lv.weighted {
        (&wgx[..], &wgy[..])
    } else {
        (&gx[..], &gy[..])
    };
    let tv = &lv.template;
    let (b, t) = if both == lv.valid {
        let fused = bilinear_residual(lj, x0, y0, ws, n, tv, wx, wy);
        let b = fused.unwrap_or_else(|| {
            sample_grid(lj, x0, y0, ws, n, j);
            subtract_from_template(tv, n, ws, j);
            dot2(&wx[..m], &wy[..m], &j[..m])
        });
        (b, lv.tensor)
    } else {
        sample_grid(lj, x0, y0, ws, n, j);
        subtract_from_template(tv, n, ws, j);
        window_sums([wx, wy], [&gx[..], &gy[..]], &j[..], ws, &both)
    };
    solve2(t, b)
}

/// Σ |J − (gain T + bias)| over level 0's valid window pixels, J the deformed window
/// sampled at centre `q` (pixels of `lj`).
fn generic_residual(
    lv: &LevelWindow<'_>,
    lj: &ImageView<'_, f32>,
    q: [f32; 2],
    s: &State,
    j: &mut [f32],
    cubic: &mut [f32; CUBIC_SCRATCH],
) -> f32 {
    let (n, ws) = (lv.n, lv.ws);
    sample_window(0, lj, q, s, n, j, cubic);
    let mut sum = 0.0f32;
    for jy in lv.valid[1].clone() {
        let row = jy * ws + lv.valid[0].start..jy * ws + lv.valid[0].end;
        let t = template_row(&lv.template, jy, n)
            .get(lv.valid[0].clone())
            .unwrap_or(&[]);
        for (jk, tk) in j[row].iter().zip(t) {
            sum += libm::fabsf(jk - (s.gain * tk + s.bias));
        }
    }
    sum
}

/// The translation model's last step: one Gauss–Newton step with the moved window
/// (centre `q`, pixels of `lj`; top-left `corner`, level-0 pixels) interpolated by the
/// cardinal cubic spline, which removes the bilinear iterations' bias; steps of a pixel
/// or more are refused. Returns the step and Σ |T − J| after it (docs/benchmarks.md,
/// "klt windows and steps").
fn spline_step(
    lv: &LevelWindow<'_>,
    lj: &ImageView<'_, f32>,
    q: [f32; 2],
    corner: [f32; 2],
    image: (usize, usize),
    work: &mut WorkBuffers,
) -> ([f32; 2], f32) {
    let (n, ws, m, half) = (lv.n, lv.ws, lv.m, lv.half);
    let WorkBuffers {
        gx,
        gy,
        j,
        cubic,
        wgx,
        wgy,
        ..
    } = work;
    resample(
        Interpolation::Spline,
        lj,
        q[0] - half,
        q[1] - half,
        ws,
        n,
        j,
        cubic,
    );
    subtract_from_template(&lv.template, n, ws, j);
    // As in the iterations, pixels outside the image in either window are left out
    // (the spline's taps reach further: the moved window's edge pixel too).
    let both = in_both(&lv.valid, corner, image, 1.0, n);
    let (wx, wy) = if lv.weighted {
        (&wgx[..], &wgy[..])
    } else {
        (&gx[..], &gy[..])
    };
    let (b, t) = if both == lv.valid {
        (dot2(&wx[..m], &wy[..m], &j[..m]), lv.tensor)
    } else {
        window_sums([wx, wy], [&gx[..], &gy[..]], &j[..], ws, &both)
    };
    let [dx, dy] = solve2(t, b)
        .filter(|[x, y]| x * x + y * y < 1.0)
        .unwrap_or([0.0; 2]);
    // j holds T − J before the step; after it, T − J ≈ (T − J) − ∇T·δ.
    let sum = residual_after_step(&j[..], &gx[..], &gy[..], ws, &lv.valid, [dx, dy]);
    ([dx, dy], sum)
}
