//! Gaussian image pyramids (Burt & Adelson's 5-tap [1 4 6 4 1]/16 kernel, ×2 decimation,
//! edge pixels repeated beyond the border) built into one caller-owned f32 buffer.

use crate::KltError;
use relais_features::ImageView;
use wide::{f32x4, i16x8};

/// Most pyramid levels a [`Pyramid`] holds.
pub const MAX_LEVELS: usize = 8;

/// Border stored around every level (the edge repeated), so windows that reach past
/// the image edge are read like interior ones: half the largest window (its rows padded
/// to whole lanes on the right) plus the ring of the template and the reach of the
/// bicubic taps.
pub(crate) const PAD: usize = crate::track::MAX_WINDOW.next_multiple_of(crate::patch::LANES)
    - crate::track::MAX_WINDOW / 2
    + 4;

#[derive(Debug, Clone, Copy, Default)]
struct Level {
    offset: usize,
    width: usize,
    height: usize,
}

impl Level {
    fn stride(&self) -> usize {
        self.width + 2 * PAD
    }

    fn len(&self) -> usize {
        self.stride() * (self.height + 2 * PAD)
    }
}

/// An image and its successively halved copies, level 0 the full resolution. Level ℓ
/// pixel (x, y) has its centre at level-0 pixel (2^ℓ x, 2^ℓ y); grey levels keep the
/// input's scale (0–255 for u8 input). Each level carries a border that repeats its edge
/// pixels, so windows reaching past the edge are read like interior ones.
///
/// Build the next frame's pyramid into a second buffer and swap: tracking needs the
/// previous and the current one, and neither is rebuilt ([`PyramidBuffer`] keeps a built
/// pyramid readable where a borrowed one cannot be held, in a struct).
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
    let too_large = KltError::Image(relais_features::ImageError::TooLarge);
    if width.checked_add(2 * PAD).is_none() || height.checked_add(2 * PAD).is_none() {
        return Err(too_large);
    }
    let mut out = [Level::default(); MAX_LEVELS];
    let (mut w, mut h, mut offset) = (width, height, 0usize);
    for level in out.iter_mut().take(levels) {
        *level = Level {
            offset,
            width: w,
            height: h,
        };
        offset = (w + 2 * PAD)
            .checked_mul(h + 2 * PAD)
            .and_then(|n| offset.checked_add(n))
            .ok_or(too_large)?;
        w = w.div_ceil(2);
        h = h.div_ceil(2);
    }
    // Two padded rows of level 0 for the decimation (the vertical pass, then its even and
    // odd columns).
    let total = offset.checked_add(2 * (width + 2 * PAD)).ok_or(too_large)?;
    Ok((out, total))
}

/// Fills the border of a padded level from its `w × h` interior by repeating the edge
/// pixels. (A reflected border would hold a mirror image of the texture that moves the
/// opposite way under translation and drag windows near the edge; a repeated one has no
/// gradient across the edge and so no say.)
fn fill_border(data: &mut [f32], w: usize, h: usize) {
    let stride = w + 2 * PAD;
    for y in 0..h {
        let row = &mut data[(y + PAD) * stride..(y + PAD + 1) * stride];
        let (first, last) = (row[PAD], row[PAD + w - 1]);
        row[..PAD].fill(first);
        row[PAD + w..].fill(last);
    }
    for i in 1..=PAD {
        data.copy_within(PAD * stride..(PAD + 1) * stride, (PAD - i) * stride);
        let below = PAD + h - 1;
        data.copy_within(below * stride..(below + 1) * stride, (below + i) * stride);
    }
}

impl<'a> Pyramid<'a> {
    /// The f32 elements a pyramid of `levels` levels over a `width × height` image needs
    /// (about 4/3 of the image with its borders, plus one row).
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
    pub fn build<T: Pixel>(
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
        let top = lv[levels - 1];
        let (levels_data, tmp) = buffer.split_at_mut(top.offset + top.len());
        // Levels 0 and 1 in one pass where the pixel type has one (u8).
        let (base, above) = levels_data.split_at_mut(lv[0].len());
        let first_two = levels > 1 && {
            let at = lv[1].offset - lv[0].len();
            let level1 = &mut above[at..at + lv[1].len()];
            T::first_levels(image, base, level1, lv[1].width, lv[1].height)
        };
        if !first_two {
            let stride = lv[0].stride();
            for y in 0..h {
                let start = (y + PAD) * stride + PAD;
                if let Some(src) = image.row(y) {
                    for (d, s) in base[start..start + w].iter_mut().zip(src) {
                        *d = (*s).into();
                    }
                }
            }
        }
        fill_border(base, w, h);
        for l in 1..levels {
            let (src, dst) = (lv[l - 1], lv[l]);
            if l == 1 && first_two {
                let (_, above) = levels_data.split_at_mut(dst.offset);
                fill_border(&mut above[..dst.len()], dst.width, dst.height);
                continue;
            }
            let (below, above) = levels_data.split_at_mut(dst.offset);
            let src_data = &below[src.offset..src.offset + src.len()];
            let dst_data = &mut above[..dst.len()];
            pyr_down(
                src_data,
                src.width,
                dst_data,
                dst.width,
                dst.height,
                &mut tmp[..2 * src.stride()],
            );
            fill_border(dst_data, dst.width, dst.height);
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
        let lv = *self.levels[..self.count].get(l)?;
        let start = lv.offset + PAD * lv.stride() + PAD;
        ImageView::new(
            self.data.get(start..lv.offset + lv.len())?,
            lv.width,
            lv.height,
            lv.stride(),
        )
        .ok()
    }

    /// Level `l` with its border: pixel (x, y) of the level is (x + PAD, y + PAD) here.
    pub(crate) fn padded(&self, l: usize) -> Option<ImageView<'a, f32>> {
        let lv = *self.levels[..self.count].get(l)?;
        ImageView::new(
            self.data.get(lv.offset..lv.offset + lv.len())?,
            lv.stride(),
            lv.height + 2 * PAD,
            lv.stride(),
        )
        .ok()
    }

    /// (width, height) of level 0.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// (width, height) of level `l`.
    pub(crate) fn level_size(&self, l: usize) -> (usize, usize) {
        let lv = self.levels[l.min(self.count - 1)];
        (lv.width, lv.height)
    }
}

/// A pyramid buffer that keeps what was last built in it, so a struct can hold the
/// previous frame's pyramid and read it again at the next frame without rebuilding it
/// (a [`Pyramid`] borrows its buffer, which a struct cannot hold next to the buffer).
/// `B` is the storage: a `Vec<f32>`, a `&mut [f32]` or a `[f32; N]`.
///
/// ```
/// use relais_features::ImageView;
/// use relais_klt::{track, KltConfig, Pyramid, PyramidBuffer, Track};
/// let (w, h) = (64, 48);
/// let frames: Vec<Vec<u8>> = (0..3)
///     .map(|k| (0..w * h).map(|i| ((i % w + k + i / w) * 5 % 256) as u8).collect())
///     .collect();
/// let len = Pyramid::buffer_len(w, h, 3)?;
/// let (mut prev, mut next) = (PyramidBuffer::new(vec![0.0; len]), PyramidBuffer::new(vec![0.0; len]));
/// prev.build(&ImageView::new(&frames[0], w, h, w)?, 3)?;
/// let mut out = [Track::default(); 1];
/// for frame in &frames[1..] {
///     // Only the new frame's pyramid is built; the previous one is read again.
///     next.build(&ImageView::new(frame, w, h, w)?, 3)?;
///     let (Some(a), Some(b)) = (prev.pyramid(), next.pyramid()) else { unreachable!() };
///     track(&a, &b, &[[30.0, 20.0]], None, &KltConfig::default(), &mut out)?;
///     core::mem::swap(&mut prev, &mut next);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct PyramidBuffer<B> {
    buffer: B,
    /// The layout of the last build, `None` before the first one.
    built: Option<([Level; MAX_LEVELS], usize)>,
}

impl<B: AsRef<[f32]> + AsMut<[f32]>> PyramidBuffer<B> {
    /// An empty buffer ([`Pyramid::buffer_len`] elements for the images it will hold).
    pub fn new(buffer: B) -> Self {
        PyramidBuffer {
            buffer,
            built: None,
        }
    }

    /// Builds the pyramid of `image` into the buffer ([`Pyramid::build`]) and keeps it
    /// for [`PyramidBuffer::pyramid`]; a failed build leaves the buffer empty.
    ///
    /// # Errors
    /// As [`Pyramid::build`].
    pub fn build<T: Pixel>(
        &mut self,
        image: &ImageView<'_, T>,
        levels: usize,
    ) -> Result<Pyramid<'_>, KltError> {
        self.built = None;
        let p = Pyramid::build(image, levels, self.buffer.as_mut())?;
        self.built = Some((p.levels, p.count));
        Ok(p)
    }

    /// The pyramid last built, or `None` before a build (or after a failed one).
    pub fn pyramid(&self) -> Option<Pyramid<'_>> {
        let (levels, count) = self.built?;
        Some(Pyramid {
            data: self.buffer.as_ref(),
            levels,
            count,
        })
    }

    /// Forgets the pyramid (the next [`PyramidBuffer::pyramid`] is `None`).
    pub fn clear(&mut self) {
        self.built = None;
    }

    /// The storage.
    pub fn into_inner(self) -> B {
        self.buffer
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for u8 {}
    impl Sealed for u16 {}
    impl Sealed for f32 {}
}

/// Pixel types a [`Pyramid`] is built from: u8 and u16 grey levels, or f32 (rendered or
/// high dynamic range input).
pub trait Pixel: Copy + Into<f32> + sealed::Sealed {
    /// Writes the interiors of level 0 (the input as f32, into the padded level `base`)
    /// and of level 1 (`dw × dh`, into the padded level `level1`) in one pass over the
    /// input, when the type has a faster way than copying it and decimating the copy;
    /// returns whether it did (never for sizes other than the build's).
    #[doc(hidden)]
    fn first_levels(
        image: &ImageView<'_, Self>,
        base: &mut [f32],
        level1: &mut [f32],
        dw: usize,
        dh: usize,
    ) -> bool {
        let _ = (image, base, level1, dw, dh);
        false
    }
}

impl Pixel for u8 {
    fn first_levels(
        image: &ImageView<'_, u8>,
        base: &mut [f32],
        level1: &mut [f32],
        dw: usize,
        dh: usize,
    ) -> bool {
        // Only the levels `Pyramid::build` lays out: level 1 half the input rounded up,
        // both padded.
        let (sw, sh) = (image.width(), image.height());
        let fits = sw > 0
            && sh > 0
            && dw == sw.div_ceil(2)
            && dh == sh.div_ceil(2)
            && level1.len() >= (dw + 2 * PAD) * (dh + 2 * PAD)
            && base.len() >= (sw + 2 * PAD) * (sh + 2 * PAD);
        if fits {
            pyr_down_u8(image, base, level1, dw, dh);
        }
        fits
    }
}

impl Pixel for u16 {}

impl Pixel for f32 {}

/// Outputs per column chunk of [`pyr_down_u8`].
const CHUNK: usize = 128;

/// The first decimation of a u8 image in 16-bit integers: the vertical taps eight or
/// sixteen lanes per instruction, the horizontal ones four outputs at a time as dot
/// products of adjacent column pairs (`pmaddwd` on x86: output x is
/// (v₂ₓ, v₂ₓ₊₁)·(1, 4) + (v₂ₓ₊₂, v₂ₓ₊₃)·(6, 4) + (v₂ₓ₊₄, v₂ₓ₊₅)·(1, 0)). The vertical
/// sums stay below 2^12 (16 · 255) and the full ones below 2^16, so the result is the f32
/// computation's exactly (the sum / 256). Columns are done in chunks of [`CHUNK`]
/// outputs through a stack row, edge pixels repeated. Each chunk also writes its columns
/// of the two new source rows, as f32, into the interior of level 0 (`base`): the copy is
/// bound by its stores, and interleaved with the decimation's arithmetic two pyramids
/// took 0.358 instead of 0.380 ms (`klt_time --split` minima, 768 × 576).
fn pyr_down_u8(image: &ImageView<'_, u8>, base: &mut [f32], dst: &mut [f32], dw: usize, dh: usize) {
    let (sw, sh) = (image.width(), image.height());
    let ds = dw + 2 * PAD;
    let bs = sw + 2 * PAD;
    // The vertical sums of 2 · CHUNK + 4 source columns, and a vector's slack for the
    // last group of four outputs.
    let mut v = [0i16; 2 * CHUNK + 4 + 8];
    let pair = |w: [i16; 2]| i16x8::new([w[0], w[1], w[0], w[1], w[0], w[1], w[0], w[1]]);
    let (k0, k1, k2) = (pair([1, 4]), pair([6, 4]), pair([1, 0]));
    let scale = f32x4::splat(1.0 / 256.0);
    for y in 0..dh {
        let row = |k: usize| {
            let ry = (2 * y + k).saturating_sub(2).min(sh - 1);
            image.row(ry).unwrap_or(&[])
        };
        let r = [row(0), row(1), row(2), row(3), row(4)];
        if r.iter().any(|r| r.len() < sw) {
            continue;
        }
        let Some(out) = dst.get_mut((y + PAD) * ds + PAD..(y + PAD) * ds + PAD + dw) else {
            continue;
        };
        for x0 in (0..dw).step_by(CHUNK) {
            let cw = CHUNK.min(dw - x0);
            // Source columns 2·x0 − 2 .. 2·(x0 + cw) + 2, of which lo..hi are in the image.
            let count = 2 * cw + 4;
            let first = 2 * x0;
            let (lo, off) = if first >= 2 {
                (first - 2, 0)
            } else {
                (0, 2 - first)
            };
            let hi = (first + count - 2).min(sw).max(lo + 1);
            let n = hi - lo;
            let cols = |k: usize| &r[k][lo..hi];
            let taps = cols(0)
                .iter()
                .zip(cols(1))
                .zip(cols(2))
                .zip(cols(3))
                .zip(cols(4));
            for (t, ((((a, b), c), d), e)) in v[off..off + n].iter_mut().zip(taps) {
                let w = |p: &u8| i16::from(*p);
                *t = w(a) + w(e) + 4 * (w(b) + w(d)) + 6 * w(c);
            }
            // Level 0's source rows 2y and 2y + 1 over this chunk's columns.
            let (a, b) = (first, (first + 2 * cw).min(sw));
            for (k, sy) in [(2usize, 2 * y), (3, 2 * y + 1)] {
                if sy >= sh {
                    continue;
                }
                let at = (sy + PAD) * bs + PAD;
                if let Some(d) = base.get_mut(at + a..at + b) {
                    for (d, s) in d.iter_mut().zip(&r[k][a..b]) {
                        *d = f32::from(*s);
                    }
                }
            }
            let (left, right) = (v[off], v[off + n - 1]);
            v[..off].fill(left);
            v[off + n..count].fill(right);
            // Horizontal taps at every other column: output x reads v[2x..2x + 5], group g
            // (outputs 4g..4g + 4) the pairs from v[8g..].
            let group = |g: usize| {
                let at = |o: usize| i16x8::from_slice_unaligned(&v[8 * g + o..8 * g + o + 8]);
                let sum = at(0).dot(k0) + at(2).dot(k1) + at(4).dot(k2);
                (sum.round_float() * scale).to_array()
            };
            let mut quads = out[x0..x0 + cw].chunks_exact_mut(4);
            let mut g = 0;
            for q in &mut quads {
                q.copy_from_slice(&group(g));
                g += 1;
            }
            let rest = quads.into_remainder();
            let len = rest.len();
            rest.copy_from_slice(&group(g)[..len]);
        }
    }
}

/// One decimation step from a padded level (interior `sw` wide) into the interior of a
/// padded `dw × dh` level: 5×5 binomial smoothing sampled at the even pixels. The source
/// border supplies the reflected taps, so no pixel needs a branch.
fn pyr_down(src: &[f32], sw: usize, dst: &mut [f32], dw: usize, dh: usize, tmp: &mut [f32]) {
    let ss = sw + 2 * PAD;
    let ds = dw + 2 * PAD;
    let (vert, split) = tmp.split_at_mut(ss);
    // Even and odd columns from PAD − 2 on: output x needs even x, x + 1, x + 2 and odd
    // x, x + 1 of these, all contiguous, so the horizontal pass vectorises too.
    let half = (ss - (PAD - 2)) / 2;
    let (even, odd) = split.split_at_mut(half);
    for y in 0..dh {
        // Vertical pass over five padded source rows (vectorised), full padded width.
        let r = [0usize, 1, 2, 3, 4].map(|k| {
            let ry = PAD + 2 * y + k - 2;
            &src[ry * ss..(ry + 1) * ss]
        });
        let rows = r[0].iter().zip(r[1]).zip(r[2]).zip(r[3]).zip(r[4]);
        for (t, ((((a, b), c), d), e)) in vert.iter_mut().zip(rows) {
            *t = a + e + 4.0 * (b + d) + 6.0 * c;
        }
        for ((pair, e), o) in vert[PAD - 2..]
            .chunks_exact(2)
            .zip(even.iter_mut())
            .zip(odd.iter_mut())
        {
            *e = pair[0];
            *o = pair[1];
        }
        let out = &mut dst[(y + PAD) * ds + PAD..(y + PAD) * ds + PAD + dw];
        let (e0, e1, e2) = (&even[..dw], &even[1..dw + 1], &even[2..dw + 2]);
        let (o0, o1) = (&odd[..dw], &odd[1..dw + 1]);
        for (((((v, a), b), c), p), q) in out.iter_mut().zip(e0).zip(e1).zip(e2).zip(o0).zip(o1) {
            *v = (a + c + 4.0 * (p + q) + 6.0 * b) * (1.0 / 256.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Pyramid, PAD};
    use relais_features::ImageView;

    #[test]
    fn the_integer_decimation_of_u8_input_equals_the_f32_one_exactly() {
        // Odd and even sizes, one to three column chunks, 1-pixel-wide images, and an
        // all-255 image (the largest sums).
        let sizes = [
            (7usize, 5usize, false),
            (1, 9, false),
            (8, 1, false),
            (300, 7, false),
        ];
        for (w, h, white) in sizes.into_iter().chain([(517, 12, false), (517, 12, true)]) {
            let pattern = |i: usize| {
                if white {
                    255
                } else {
                    ((i * 37 + i / 3) % 256) as u8
                }
            };
            let img: Vec<u8> = (0..w * h).map(pattern).collect();
            let img_f: Vec<f32> = img.iter().map(|&v| f32::from(v)).collect();
            let n = Pyramid::buffer_len(w, h, 4).unwrap();
            let (mut b8, mut bf) = (vec![0.0; n], vec![0.0; n]);
            let p8 = Pyramid::build(&ImageView::new(&img, w, h, w).unwrap(), 4, &mut b8).unwrap();
            let pf = Pyramid::build(&ImageView::new(&img_f, w, h, w).unwrap(), 4, &mut bf).unwrap();
            for l in 0..4 {
                let (a, b) = (p8.level(l).unwrap(), pf.level(l).unwrap());
                for y in 0..a.height() {
                    assert_eq!(a.row(y), b.row(y), "{w}x{h} level {l} row {y}");
                }
            }
        }
    }

    #[test]
    fn the_integer_decimation_refuses_sizes_the_build_would_not_ask_for() {
        use super::Pixel;
        let img = [7u8; 6 * 4];
        let view = ImageView::new(&img, 6, 4, 6).unwrap();
        let mut dst = vec![0.0f32; (3 + 2 * PAD) * (2 + 2 * PAD)];
        let mut base = vec![0.0f32; (6 + 2 * PAD) * (4 + 2 * PAD)];
        assert!(u8::first_levels(&view, &mut base, &mut dst, 3, 2));
        assert!(!u8::first_levels(&view, &mut base, &mut dst, 9, 2));
        assert!(!u8::first_levels(&view, &mut base, &mut dst, 3, 7));
        assert!(!u8::first_levels(&view, &mut base, &mut dst[..10], 3, 2));
        assert!(!u8::first_levels(&view, &mut base[..10], &mut dst, 3, 2));
    }

    #[test]
    fn a_pyramid_buffer_reads_back_what_it_built_and_nothing_before() {
        use super::PyramidBuffer;
        let (w, h) = (23usize, 17usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 29 % 253) as u8).collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let n = Pyramid::buffer_len(w, h, 3).unwrap();
        let mut direct = vec![0.0; n];
        let want = Pyramid::build(&view, 3, &mut direct).unwrap();
        let mut kept = PyramidBuffer::new(vec![0.0f32; n]);
        assert!(kept.pyramid().is_none());
        kept.build(&view, 3).unwrap();
        let got = kept.pyramid().unwrap();
        assert_eq!((got.levels(), got.size()), (3, (w, h)));
        for l in 0..3 {
            let (a, b) = (got.level(l).unwrap(), want.level(l).unwrap());
            for y in 0..a.height() {
                assert_eq!(a.row(y), b.row(y), "level {l} row {y}");
            }
        }
        // A failed build (too many levels) empties it.
        assert!(kept.build(&view, 99).is_err());
        assert!(kept.pyramid().is_none());
        kept.build(&view, 2).unwrap();
        kept.clear();
        assert!(kept.pyramid().is_none());
        let mut short = PyramidBuffer::new(vec![0.0f32; 10]);
        assert!(short.build(&view, 3).is_err());
        assert_eq!(short.into_inner().len(), 10);
    }

    #[test]
    fn the_border_repeats_the_edge_pixels() {
        let (w, h) = (7usize, 5usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 7 % 251) as u8).collect();
        let mut buf = vec![0.0; Pyramid::buffer_len(w, h, 2).unwrap()];
        let p = Pyramid::build(&ImageView::new(&img, w, h, w).unwrap(), 2, &mut buf).unwrap();
        for l in 0..2 {
            let inner = p.level(l).unwrap();
            let padded = p.padded(l).unwrap();
            let (lw, lh) = (inner.width() as isize, inner.height() as isize);
            let pad = PAD as isize;
            for y in -pad..lh + pad {
                for x in -pad..lw + pad {
                    let want = inner.get_clamped(x, y);
                    let got = padded.get((x + pad) as usize, (y + pad) as usize).unwrap();
                    assert_eq!(got, want, "level {l} ({x}, {y})");
                }
            }
        }
    }
}
