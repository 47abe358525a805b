//! The Gaussian weights of the translation model's level-0 window, and the gradients and
//! structure tensor they weigh.

use crate::window::{LANES, MAX_WINDOW};
use relais_image::lanes::lanes;
use wide::f32x8;

/// Standard deviation of the Gaussian weights of the translation model's level-0 window,
/// in half windows (13 px for 21 × 21). The pixels far from the point move least like it
/// under rotation, scale or perspective, so they have less say in where it went. A
/// window the image edge cuts, and the photometric and affine models, keep uniform
/// weights. Measured in docs/benchmarks.md, "klt windows and steps".
pub(crate) const WINDOW_SIGMA: f32 = 1.3;

/// The weights of an `n`-pixel window (`n` clamped to 1..=[`MAX_WINDOW`]) into `weights`,
/// row stride `n.next_multiple_of(LANES)`, zero in the padding: g(u) g(v),
/// g(u) = exp(−u² / 2σ²), u the column's offset from the centre, σ = [`WINDOW_SIGMA`]
/// half windows.
pub(crate) fn gaussian_weights(n: usize, weights: &mut [f32]) {
    let n = n.clamp(1, MAX_WINDOW);
    let ws = n.next_multiple_of(LANES);
    let half = (n / 2) as f32;
    let sigma = WINDOW_SIGMA * half.max(1.0);
    let mut g = [0.0f32; MAX_WINDOW];
    for (i, v) in g.iter_mut().enumerate().take(n) {
        let u = i as f32 - half;
        *v = libm::expf(-0.5 * u * u / (sigma * sigma));
    }
    weights.fill(0.0);
    for (row, gy) in weights.chunks_exact_mut(ws).zip(&g[..n]) {
        for (w, gx) in row.iter_mut().zip(&g[..n]) {
            *w = gy * gx;
        }
    }
}

/// Whether level 0 weighs its `n`-pixel window, whose columns and rows inside the image
/// are `valid`: with the translation model, when the image holds all of it.
pub(crate) fn weighs(generic: bool, valid: &[core::ops::Range<usize>; 2], n: usize) -> bool {
    !generic && *valid == [0..n, 0..n]
}

/// `wgx`, `wgy` = `weights` times `gx`, `gy` over the first `m` elements (whole lanes,
/// and no further than the shortest slice); returns the weighted structure tensor
/// [Σ w gx², Σ w gx gy, Σ w gy²].
pub(crate) fn weigh(
    weights: &[f32],
    [gx, gy]: [&[f32]; 2],
    [wgx, wgy]: [&mut [f32]; 2],
    m: usize,
) -> [f32; 3] {
    let (mut xx, mut xy, mut yy) = (f32x8::ZERO, f32x8::ZERO, f32x8::ZERO);
    let outputs = wgx.chunks_exact_mut(LANES).zip(wgy.chunks_exact_mut(LANES));
    let inputs = lanes(weights).zip(lanes(gx)).zip(lanes(gy));
    for ((ox, oy), ((w, x), y)) in outputs.zip(inputs).take(m / LANES) {
        let (wx, wy) = (w * x, w * y);
        ox.copy_from_slice(&wx.to_array());
        oy.copy_from_slice(&wy.to_array());
        xx = wx.mul_add(x, xx);
        xy = wx.mul_add(y, xy);
        yy = wy.mul_add(y, yy);
    }
    [xx.reduce_add(), xy.reduce_add(), yy.reduce_add()]
}

#[cfg(test)]
mod tests {
    use super::{gaussian_weights, weigh, WINDOW_SIGMA};
    use crate::window::{LANES, MAX_WINDOW, WIN};

    #[test]
    fn window_weights_are_a_centred_gaussian_of_window_sigma_half_windows() {
        for n in [3usize, 15, 21, MAX_WINDOW] {
            let mut weights = [0.0f32; WIN];
            gaussian_weights(n, &mut weights);
            let (ws, half) = (n.next_multiple_of(LANES), (n / 2) as f32);
            let sigma = WINDOW_SIGMA * half;
            for jy in 0..n {
                for ix in 0..ws {
                    let w = weights[jy * ws + ix];
                    if ix >= n {
                        assert_eq!(w, 0.0, "padding column {ix} of {n}");
                        continue;
                    }
                    let (u, v) = (ix as f32 - half, jy as f32 - half);
                    let want = (-(u * u + v * v) / (2.0 * sigma * sigma)).exp();
                    assert!((w - want).abs() < 1e-6, "{n}: ({ix}, {jy}) {w} vs {want}");
                }
            }
            assert_eq!(weights[(n / 2) * ws + n / 2], 1.0);
        }
    }

    #[test]
    fn weighing_scales_the_gradients_and_sums_the_weighted_tensor() {
        let m = 3 * 2 * LANES;
        let w: Vec<f32> = (0..m).map(|i| 0.1 + (i % 7) as f32 * 0.1).collect();
        let gx: Vec<f32> = (0..m).map(|i| (i as f32 * 0.37).sin() * 20.0).collect();
        let gy: Vec<f32> = (0..m).map(|i| (i as f32 * 0.61).cos() * 15.0).collect();
        let (mut wgx, mut wgy) = (vec![0.0; m], vec![0.0; m]);
        let t = weigh(&w, [&gx, &gy], [&mut wgx, &mut wgy], m);
        let mut want = [0.0f64; 3];
        for i in 0..m {
            assert_eq!(wgx[i], w[i] * gx[i]);
            assert_eq!(wgy[i], w[i] * gy[i]);
            let (x, y, k) = (f64::from(gx[i]), f64::from(gy[i]), f64::from(w[i]));
            want[0] += k * x * x;
            want[1] += k * x * y;
            want[2] += k * y * y;
        }
        for (got, want) in t.iter().zip(want) {
            assert!(
                (f64::from(*got) - want).abs() < 1e-4 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }
}
