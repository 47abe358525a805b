//! The window's warp carried from level to level (displacement, affine deformation, gain
//! and bias) and the affine / photometric model's sampling and Gauss–Newton step.

use crate::config::{KltConfig, Motion};
use crate::interpolate::{
    bilinear_clamped, cubic_clamped, resample, window_interpolation, CUBIC_SCRATCH,
};
use crate::residual::template_row;
use crate::solve::solve_spd;
use crate::window::{corner_pixel, LANES};
use relais_image::ImageView;

/// The tracker's state carried from level to level: displacement (pixels of the current
/// level), affine deformation, gain and bias.
#[derive(Debug, Clone, Copy)]
pub(crate) struct State {
    pub(crate) d: [f32; 2],
    pub(crate) a: [f32; 4],
    pub(crate) gain: f32,
    pub(crate) bias: f32,
}

/// The level-0 pixels [`sample_window`] reads at centre `q` (padded pixels) under the
/// state's deformation, bicubic taps included: the top-left pixel and the size of their
/// bounding rectangle, `None` for a deformation that spreads the window over more than
/// four times its side (far beyond what a copy holds: [`Level0Patch::cover`] refuses
/// what does not fit).
pub(crate) fn window_reach(q: [f32; 2], s: &State, n: usize) -> Option<([isize; 2], [usize; 2])> {
    let half = (n / 2) as f32;
    // The last column sampled is the padded row's (the translated window's resampling
    // fills whole rows).
    let last = (n.next_multiple_of(LANES) - 1) as f32 - half;
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for (u, v) in [(-half, -half), (last, -half), (-half, last), (last, last)] {
        let x = q[0] + (1.0 + s.a[0]) * u + s.a[1] * v;
        let y = q[1] + s.a[2] * u + (1.0 + s.a[3]) * v;
        for (k, t) in [x, y].into_iter().enumerate() {
            lo[k] = lo[k].min(t);
            hi[k] = hi[k].max(t);
        }
    }
    let limit = 4.0 * n as f32;
    let fits = (0..2).all(|k| lo[k].is_finite() && hi[k].is_finite() && hi[k] - lo[k] < limit);
    if !fits {
        return None;
    }
    let first = corner_pixel(lo, 1);
    let size: [usize; 2] =
        core::array::from_fn(|k| (libm::floorf(hi[k]) as isize + 3 - first[k]) as usize);
    Some((first, size))
}

/// The next window at centre `q` (pixels of level `level`) under the state's deformation,
/// row stride `n.next_multiple_of(LANES)`.
pub(crate) fn sample_window(
    level: usize,
    img: &ImageView<'_, f32>,
    q: [f32; 2],
    s: &State,
    n: usize,
    out: &mut [f32],
    scratch: &mut [f32; CUBIC_SCRATCH],
) {
    let half = (n / 2) as f32;
    let ws = n.next_multiple_of(LANES);
    if s.a == [0.0; 4] {
        resample(
            window_interpolation(level == 0),
            img,
            q[0] - half,
            q[1] - half,
            ws,
            n,
            out,
            scratch,
        );
        return;
    }
    for jy in 0..n {
        let v = jy as f32 - half;
        for ix in 0..n {
            let u = ix as f32 - half;
            let x = q[0] + (1.0 + s.a[0]) * u + s.a[1] * v;
            let y = q[1] + s.a[2] * u + (1.0 + s.a[3]) * v;
            out[jy * ws + ix] = if level == 0 {
                cubic_clamped(img, x, y)
            } else {
                bilinear_clamped(img, x, y)
            };
        }
    }
}

/// One Gauss–Newton step of the affine and/or photometric model, applied to the state;
/// returns the displacement update, or `None` when the normal equations are singular.
#[allow(clippy::too_many_arguments)]
pub(crate) fn generic_step(
    s: &mut State,
    config: &KltConfig,
    n: usize,
    template: &ImageView<'_, f32>,
    gx: &[f32],
    gy: &[f32],
    j: &[f32],
) -> Option<[f32; 2]> {
    // Parameters: dx, dy, [a11, a12, a21, a22], [gain, bias].
    let affine = config.motion == Motion::Affine;
    let m = 2 + if affine { 4 } else { 0 } + if config.photometric { 2 } else { 0 };
    let mut hm = [[0.0f64; 8]; 8];
    let mut g = [0.0f64; 8];
    let half = (n / 2) as f32;
    let ws = n.next_multiple_of(LANES);
    for k in (0..n * ws).filter(|k| k % ws < n) {
        let tk = template_row(template, k / ws, n)
            .get(k % ws)
            .copied()
            .unwrap_or(0.0);
        let r = f64::from(j[k] - (s.gain * tk + s.bias));
        let (ax, ay) = (s.gain * gx[k], s.gain * gy[k]);
        let mut jac = [0.0f64; 8];
        jac[0] = f64::from(ax);
        jac[1] = f64::from(ay);
        let mut i = 2;
        if affine {
            let (u, v) = ((k % ws) as f32 - half, (k / ws) as f32 - half);
            jac[2] = f64::from(ax * u);
            jac[3] = f64::from(ax * v);
            jac[4] = f64::from(ay * u);
            jac[5] = f64::from(ay * v);
            i = 6;
        }
        if config.photometric {
            jac[i] = -f64::from(tk);
            jac[i + 1] = -1.0;
        }
        for a in 0..m {
            g[a] += jac[a] * r;
            for b in 0..=a {
                hm[a][b] += jac[a] * jac[b];
            }
        }
    }
    let delta = solve_spd(&mut hm, &mut g, m)?;
    let mut s2 = *s;
    s2.d[0] -= delta[0] as f32;
    s2.d[1] -= delta[1] as f32;
    let mut i = 2;
    if affine {
        for (a, d) in s2.a.iter_mut().zip(&delta[2..6]) {
            *a -= *d as f32;
        }
        i = 6;
    }
    if config.photometric {
        s2.gain -= delta[i] as f32;
        s2.bias -= delta[i + 1] as f32;
    }
    let finite = s2.d.iter().chain(&s2.a).all(|v| v.is_finite())
        && s2.gain.is_finite()
        && s2.bias.is_finite()
        && s2.gain > 0.0;
    if !finite {
        return None;
    }
    let step = [s2.d[0] - s.d[0], s2.d[1] - s.d[1]];
    *s = s2;
    Some(step)
}
