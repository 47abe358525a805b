//! Gaussian image pyramids (Burt & Adelson's 5-tap [1 4 6 4 1]/16 kernel, ×2 decimation,
//! the edge reflected without repeating it) built into one caller-owned f32 buffer.

use crate::KltError;
use relais_features::ImageView;

/// Most pyramid levels a [`Pyramid`] holds.
pub const MAX_LEVELS: usize = 8;

#[derive(Debug, Clone, Copy, Default)]
struct Level {
    offset: usize,
    width: usize,
    height: usize,
}

/// An image and its successively halved copies, level 0 the full resolution. Level ℓ
/// pixel (x, y) has its centre at level-0 pixel (2^ℓ x, 2^ℓ y); grey levels keep the
/// input's scale (0–255 for u8 input).
///
/// Build the next frame's pyramid into a second buffer and swap: tracking needs the
/// previous and the current one, and neither is rebuilt.
#[derive(Debug, Clone, Copy)]
pub struct Pyramid<'a> {
    data: &'a [f32],
    levels: [Level; MAX_LEVELS],
    count: usize,
}

/// Level sizes of a `width × height` image: each level ⌈half⌉ the one below.
fn layout(
    width: usize,
    height: usize,
    levels: usize,
) -> Result<([Level; MAX_LEVELS], usize), KltError> {
    if levels == 0 || levels > MAX_LEVELS {
        return Err(KltError::InvalidLevels { levels });
    }
    if width == 0 || height == 0 {
        return Err(KltError::Image(relais_features::ImageError::Empty));
    }
    let mut out = [Level::default(); MAX_LEVELS];
    let (mut w, mut h, mut offset) = (width, height, 0usize);
    for level in out.iter_mut().take(levels) {
        *level = Level {
            offset,
            width: w,
            height: h,
        };
        offset = w
            .checked_mul(h)
            .and_then(|n| offset.checked_add(n))
            .ok_or(KltError::Image(relais_features::ImageError::TooLarge))?;
        w = w.div_ceil(2);
        h = h.div_ceil(2);
    }
    // One row of the level-0 width for the vertical pass of the decimation.
    let total = offset
        .checked_add(width)
        .ok_or(KltError::Image(relais_features::ImageError::TooLarge))?;
    Ok((out, total))
}

/// Index `i` reflected into 0..n without repeating the edge (…, 2, 1, 0, 1, 2, …).
fn reflect(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let mut j = i.rem_euclid(period);
    if j >= n as isize {
        j = period - j;
    }
    j as usize
}

impl<'a> Pyramid<'a> {
    /// The f32 elements a pyramid of `levels` levels over a `width × height` image needs
    /// (about 4/3 of the image plus one row).
    ///
    /// # Errors
    /// [`KltError::InvalidLevels`], or an [`KltError::Image`] error for an empty or
    /// impossibly large image.
    pub fn buffer_len(width: usize, height: usize, levels: usize) -> Result<usize, KltError> {
        layout(width, height, levels).map(|(_, n)| n)
    }

    /// Builds the pyramid of `image` (u8 grey levels, or f32 for rendered or high dynamic
    /// range input) into `buffer`.
    ///
    /// ```
    /// use relais_features::ImageView;
    /// use relais_klt::Pyramid;
    /// let img = vec![128u8; 64 * 48];
    /// let view = ImageView::new(&img, 64, 48, 64)?;
    /// let mut buf = vec![0.0; Pyramid::buffer_len(64, 48, 3)?];
    /// let pyr = Pyramid::build(&view, 3, &mut buf)?;
    /// assert_eq!(pyr.level(2).map(|l| (l.width(), l.height())), Some((16, 12)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`KltError::InvalidLevels`], [`KltError::BufferTooSmall`].
    pub fn build<T: Copy + Into<f32>>(
        image: &ImageView<'_, T>,
        levels: usize,
        buffer: &'a mut [f32],
    ) -> Result<Pyramid<'a>, KltError> {
        let (w, h) = (image.width(), image.height());
        let (lv, total) = layout(w, h, levels)?;
        if buffer.len() < total {
            return Err(KltError::BufferTooSmall {
                needed: total,
                got: buffer.len(),
            });
        }
        for y in 0..h {
            let dst = &mut buffer[y * w..(y + 1) * w];
            if let Some(src) = image.row(y) {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = (*s).into();
                }
            }
        }
        let (levels_data, tmp) = buffer
            .split_at_mut(lv[levels - 1].offset + lv[levels - 1].width * lv[levels - 1].height);
        let tmp = &mut tmp[..w];
        for l in 1..levels {
            let (src, dst) = (lv[l - 1], lv[l]);
            let (below, above) = levels_data.split_at_mut(dst.offset);
            let src_data = &below[src.offset..src.offset + src.width * src.height];
            let dst_data = &mut above[..dst.width * dst.height];
            pyr_down(
                src_data,
                src.width,
                src.height,
                dst_data,
                dst.width,
                dst.height,
                &mut tmp[..src.width],
            );
        }
        Ok(Pyramid {
            data: buffer,
            levels: lv,
            count: levels,
        })
    }

    /// Number of levels.
    pub fn levels(&self) -> usize {
        self.count
    }

    /// Level `l` as an image view (grey levels as f32), or `None` above the top.
    pub fn level(&self, l: usize) -> Option<ImageView<'a, f32>> {
        if l >= self.count {
            return None;
        }
        let lv = self.levels[l];
        ImageView::new(
            &self.data[lv.offset..lv.offset + lv.width * lv.height],
            lv.width,
            lv.height,
            lv.width,
        )
        .ok()
    }

    /// (width, height) of level 0.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }
}

/// One decimation step: 5×5 binomial smoothing sampled at the even pixels.
fn pyr_down(
    src: &[f32],
    sw: usize,
    sh: usize,
    dst: &mut [f32],
    dw: usize,
    dh: usize,
    tmp: &mut [f32],
) {
    const K: [f32; 5] = [1.0, 4.0, 6.0, 4.0, 1.0];
    for y in 0..dh {
        // Vertical pass over five source rows, whole rows at a time (vectorised).
        let rows = [-2isize, -1, 0, 1, 2].map(|d| reflect(2 * y as isize + d, sh));
        let r = rows.map(|ry| &src[ry * sw..(ry + 1) * sw]);
        for (x, t) in tmp.iter_mut().enumerate() {
            *t = r[0][x] + r[4][x] + 4.0 * (r[1][x] + r[3][x]) + 6.0 * r[2][x];
        }
        let out = &mut dst[y * dw..(y + 1) * dw];
        // Interior outputs (all five taps inside) without a branch, then the two ends.
        let lo = 1usize.min(dw);
        let hi = if sw >= 5 { (sw - 3) / 2 + 1 } else { lo };
        let hi = hi.clamp(lo, dw);
        for (o, t) in out[lo..hi]
            .iter_mut()
            .zip(tmp[2 * lo - 2..].windows(5).step_by(2))
        {
            *o = (t[0] + t[4] + 4.0 * (t[1] + t[3]) + 6.0 * t[2]) * (1.0 / 256.0);
        }
        for x in (0..lo).chain(hi..dw) {
            let c = 2 * x;
            let mut s = 0.0;
            for (k, d) in K.iter().zip(-2isize..=2) {
                s += k * tmp[reflect(c as isize + d, sw)];
            }
            out[x] = s * (1.0 / 256.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::reflect;

    #[test]
    fn reflection_does_not_repeat_the_edge() {
        let got: [usize; 9] = [-3isize, -2, -1, 0, 1, 4, 5, 6, 7].map(|i| reflect(i, 5));
        assert_eq!(got, [3, 2, 1, 0, 1, 4, 3, 2, 1]);
        assert_eq!(reflect(-1, 1), 0);
        assert_eq!(reflect(2, 2), 0);
    }
}
