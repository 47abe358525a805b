//! Gaussian image pyramids (Burt & Adelson's 5-tap [1 4 6 4 1]/16 kernel, ×2 decimation,
//! edge pixels repeated beyond the border): level 0 is the input image itself, borrowed,
//! and the levels above are built into one caller-owned f32 buffer.

use crate::window::PAD;
use crate::KltError;
use relais_image::ImageView;
use wide::{f32x4, i16x8};

/// Most pyramid levels a [`Pyramid`] holds.
pub const MAX_LEVELS: usize = 8;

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

/// Level 0 of a [`Pyramid`]: the image it was built from, borrowed as it was given.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub enum Source<'a> {
    /// 8-bit grey levels.
    U8(ImageView<'a, u8>),
    /// 16-bit grey levels.
    U16(ImageView<'a, u16>),
    /// f32 grey levels (rendered or high dynamic range input).
    F32(ImageView<'a, f32>),
}

impl Source<'_> {
    /// (width, height), pixels.
    pub fn size(&self) -> (usize, usize) {
        match self {
            Source::U8(v) => (v.width(), v.height()),
            Source::U16(v) => (v.width(), v.height()),
            Source::F32(v) => (v.width(), v.height()),
        }
    }

    /// Copies the `w × h` rectangle (`size`) whose top-left pixel is `corner` = (x, y),
    /// which may reach past the image on any side, into `out` (row stride `w`) as f32, the
    /// edge pixels repeated beyond the image as the levels above repeat theirs in their
    /// borders. Returns false, writing nothing, when `out` is shorter than `w × h`.
    pub(crate) fn copy_rect(&self, corner: [isize; 2], size: [usize; 2], out: &mut [f32]) -> bool {
        match self {
            Source::U8(v) => copy_rect(v, corner, size, out),
            Source::U16(v) => copy_rect(v, corner, size, out),
            Source::F32(v) => copy_rect(v, corner, size, out),
        }
    }
}

/// [`Source::copy_rect`] for one pixel type.
fn copy_rect<T: Copy + Into<f32>>(
    img: &ImageView<'_, T>,
    [x, y]: [isize; 2],
    [w, h]: [usize; 2],
    out: &mut [f32],
) -> bool {
    let Some(out) = w.checked_mul(h).and_then(|n| out.get_mut(..n)) else {
        return false;
    };
    let (iw, ih) = (img.width() as isize, img.height() as isize);
    let wi = w as isize;
    if x >= 0 && y >= 0 && x.saturating_add(wi) <= iw && y.saturating_add(h as isize) <= ih {
        // Inside the image: each row a plain conversion (most windows).
        let (x, y) = (x as usize, y as usize);
        for (r, dst) in out.chunks_exact_mut(w.max(1)).enumerate() {
            if let Some(src) = img.row(y + r).and_then(|s| s.get(x..x + w)) {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = (*s).into();
                }
            }
        }
        return true;
    }
    // Columns left of the image, inside it and right of it.
    let left = x.saturating_neg().clamp(0, wi);
    let right = x.saturating_add(wi).saturating_sub(iw).clamp(0, wi - left);
    let inside = (wi - left - right) as usize;
    let (left, from) = (left as usize, x.max(0) as usize);
    for (r, dst) in out.chunks_exact_mut(w.max(1)).enumerate() {
        let sy = y.saturating_add(r as isize).clamp(0, ih - 1) as usize;
        let Some(src) = img.row(sy) else {
            continue;
        };
        let (Some(&first), Some(&last)) = (src.first(), src.last()) else {
            continue;
        };
        let (head, rest) = dst.split_at_mut(left);
        let (mid, tail) = rest.split_at_mut(inside);
        head.fill(first.into());
        if let Some(s) = src.get(from..from + inside) {
            for (d, s) in mid.iter_mut().zip(s) {
                *d = (*s).into();
            }
        }
        tail.fill(last.into());
    }
    true
}

/// An image and its successively halved copies, level 0 the full resolution (the input
/// image itself, borrowed: [`Pyramid::source`]). Level ℓ pixel (x, y) has its centre at
/// level-0 pixel (2^ℓ x, 2^ℓ y); grey levels keep the input's scale (0–255 for u8
/// input). Each level above 0 carries a border that repeats its edge pixels, so windows
/// reaching past the edge are read like interior ones.
///
/// Build the next frame's pyramid into a second buffer and swap: tracking needs the
/// previous and the current one, and neither is rebuilt ([`PyramidBuffer`] keeps a built
/// pyramid, with a copy of its image, readable where a borrowed one cannot be held, in a
/// struct).
#[derive(Debug, Clone, Copy)]
pub struct Pyramid<'a> {
    source: Source<'a>,
    data: &'a [f32],
    /// The levels' layouts in `data`; level 0's holds its size only.
    levels: [Level; MAX_LEVELS],
    count: usize,
}

/// Level sizes of a `width × height` image, each level ⌈half⌉ the one below, and the
/// offsets of the levels above 0 in the buffer; returns them and the buffer's length.
fn layout(
    width: usize,
    height: usize,
    levels: usize,
) -> Result<([Level; MAX_LEVELS], usize), KltError> {
    if levels == 0 || levels > MAX_LEVELS {
        return Err(KltError::InvalidLevels { levels });
    }
    if width == 0 || height == 0 {
        return Err(KltError::Image(relais_image::ImageError::Empty));
    }
    let too_large = KltError::Image(relais_image::ImageError::TooLarge);
    if width.checked_add(2 * PAD).is_none() || height.checked_add(2 * PAD).is_none() {
        return Err(too_large);
    }
    let mut out = [Level::default(); MAX_LEVELS];
    out[0] = Level {
        offset: 0,
        width,
        height,
    };
    let (mut w, mut h, mut offset) = (width.div_ceil(2), height.div_ceil(2), 0usize);
    for level in out.iter_mut().take(levels).skip(1) {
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
    // The decimations' two rows (the vertical pass, then its even and odd columns),
    // when there is a level above 0.
    let rows = if levels > 1 { 2 * (width + 2 * PAD) } else { 0 };
    let total = offset.checked_add(rows).ok_or(too_large)?;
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

/// Builds the levels above 0 of `image`'s pyramid into `buffer` ([`Pyramid::build`]);
/// returns their layout.
fn build_levels<T: Pixel>(
    image: &ImageView<'_, T>,
    levels: usize,
    buffer: &mut [f32],
) -> Result<[Level; MAX_LEVELS], KltError> {
    let (lv, total) = layout(image.width(), image.height(), levels)?;
    if buffer.len() < total {
        return Err(KltError::BufferTooSmall {
            needed: total,
            got: buffer.len(),
        });
    }
    if levels > 1 {
        let top = lv[levels - 1];
        let (levels_data, tmp) = buffer.split_at_mut(top.offset + top.len());
        let l1 = lv[1];
        let level1 = &mut levels_data[..l1.len()];
        T::decimate(image, level1, l1.width, l1.height, tmp);
        fill_border(level1, l1.width, l1.height);
        for l in 2..levels {
            let (src, dst) = (lv[l - 1], lv[l]);
            let (below, above) = levels_data.split_at_mut(dst.offset);
            let src_data = &below[src.offset..src.offset + src.len()];
            let dst_data = &mut above[..dst.len()];
            let ss = src.stride();
            let row = |y: usize| {
                let at = (y + PAD) * ss + PAD;
                src_data.get(at..at + src.width)
            };
            pyr_down(
                row,
                (src.width, src.height),
                dst_data,
                dst.width,
                dst.height,
                tmp,
            );
            fill_border(dst_data, dst.width, dst.height);
        }
    }
    Ok(lv)
}

impl<'a> Pyramid<'a> {
    /// The f32 elements a pyramid of `levels` levels over a `width × height` image needs:
    /// the levels above 0 with their borders (about a third of the image), plus two rows
    /// (none for a single level, which is the image itself).
    ///
    /// # Errors
    /// [`KltError::InvalidLevels`], or an [`KltError::Image`] error for an empty or
    /// impossibly large image.
    pub fn buffer_len(width: usize, height: usize, levels: usize) -> Result<usize, KltError> {
        layout(width, height, levels).map(|(_, n)| n)
    }

    /// Builds the pyramid of `image` (u8 or u16 grey levels, or f32 for rendered or high
    /// dynamic range input) into `buffer`. Level 0 is `image` itself, not copied: the
    /// pyramid borrows it.
    ///
    /// ```
    /// use relais_image::ImageView;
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
        image: &ImageView<'a, T>,
        levels: usize,
        buffer: &'a mut [f32],
    ) -> Result<Pyramid<'a>, KltError> {
        let lv = build_levels(image, levels, buffer)?;
        Ok(Pyramid {
            source: T::source(*image),
            data: buffer,
            levels: lv,
            count: levels,
        })
    }

    /// Number of levels.
    pub fn levels(&self) -> usize {
        self.count
    }

    /// Level 0: the image the pyramid was built from.
    pub fn source(&self) -> Source<'a> {
        self.source
    }

    /// Level `l` ≥ 1 as an image view (grey levels as f32); `None` for level 0, which is
    /// [`Pyramid::source`], and above the top.
    pub fn level(&self, l: usize) -> Option<ImageView<'a, f32>> {
        let lv = *self.levels[..self.count].get(l).filter(|_| l > 0)?;
        let start = lv.offset + PAD * lv.stride() + PAD;
        ImageView::new(
            self.data.get(start..lv.offset + lv.len())?,
            lv.width,
            lv.height,
            lv.stride(),
        )
        .ok()
    }

    /// Level `l` ≥ 1 with its border: pixel (x, y) of the level is (x + PAD, y + PAD)
    /// here.
    pub(crate) fn padded(&self, l: usize) -> Option<ImageView<'a, f32>> {
        let lv = *self.levels[..self.count].get(l).filter(|_| l > 0)?;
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

/// A pyramid buffer that keeps what was last built in it, with a copy of its image as
/// level 0, so a struct can hold the previous frame's pyramid and read it again at the
/// next frame without rebuilding it (a [`Pyramid`] borrows its buffer and its image,
/// which a struct cannot hold next to them). `B` is the storage, of
/// [`PyramidBuffer::buffer_len`] elements: a `Vec<f32>`, a `&mut [f32]` or a `[f32; N]`.
///
/// ```
/// use relais_image::ImageView;
/// use relais_klt::{track, KltConfig, PyramidBuffer, Track};
/// let (w, h) = (64, 48);
/// let frames: Vec<Vec<u8>> = (0..3)
///     .map(|k| (0..w * h).map(|i| ((i % w + k + i / w) * 5 % 256) as u8).collect())
///     .collect();
/// let len = PyramidBuffer::<Vec<f32>>::buffer_len(w, h, 3)?;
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
    /// The layout and level count of the last build, `None` before the first one.
    built: Option<([Level; MAX_LEVELS], usize)>,
}

impl<B: AsRef<[f32]> + AsMut<[f32]>> PyramidBuffer<B> {
    /// The f32 elements a buffer for pyramids of `levels` levels over `width × height`
    /// images needs: the image's copy as f32 and [`Pyramid::buffer_len`].
    ///
    /// # Errors
    /// As [`Pyramid::buffer_len`].
    pub fn buffer_len(width: usize, height: usize, levels: usize) -> Result<usize, KltError> {
        let too_large = KltError::Image(relais_image::ImageError::TooLarge);
        let image = width.checked_mul(height).ok_or(too_large)?;
        Pyramid::buffer_len(width, height, levels)?
            .checked_add(image)
            .ok_or(too_large)
    }

    /// An empty buffer ([`PyramidBuffer::buffer_len`] elements for the images it will
    /// hold).
    pub fn new(buffer: B) -> Self {
        PyramidBuffer {
            buffer,
            built: None,
        }
    }

    /// Copies `image` into the buffer as f32 (exactly, for u8 and u16 grey levels) and
    /// builds its pyramid there ([`Pyramid::build`]), kept for
    /// [`PyramidBuffer::pyramid`]; a failed build leaves the buffer empty.
    ///
    /// # Errors
    /// As [`Pyramid::build`], with [`KltError::BufferTooSmall`] against
    /// [`PyramidBuffer::buffer_len`].
    pub fn build<T: Pixel>(
        &mut self,
        image: &ImageView<'_, T>,
        levels: usize,
    ) -> Result<Pyramid<'_>, KltError> {
        self.built = None;
        let (w, h) = (image.width(), image.height());
        let needed = Self::buffer_len(w, h, levels)?;
        let buffer = self.buffer.as_mut();
        if buffer.len() < needed {
            return Err(KltError::BufferTooSmall {
                needed,
                got: buffer.len(),
            });
        }
        let (copy, rest) = buffer.split_at_mut(w * h);
        for (dst, y) in copy.chunks_exact_mut(w).zip(0..h) {
            if let Some(src) = image.row(y) {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = (*s).into();
                }
            }
        }
        // The levels from the image itself: u8 input keeps its integer decimation.
        let lv = build_levels(image, levels, rest)?;
        self.built = Some((lv, levels));
        Ok(Pyramid {
            source: Source::F32(ImageView::new(&*copy, w, h, w).map_err(KltError::Image)?),
            data: rest,
            levels: lv,
            count: levels,
        })
    }

    /// The pyramid last built, or `None` before a build (or after a failed one).
    pub fn pyramid(&self) -> Option<Pyramid<'_>> {
        let (levels, count) = self.built?;
        let (w, h) = (levels[0].width, levels[0].height);
        let (copy, data) = self.buffer.as_ref().split_at_checked(w * h)?;
        Some(Pyramid {
            source: Source::F32(ImageView::new(copy, w, h, w).ok()?),
            data,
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
    /// The image as a pyramid's level 0.
    #[doc(hidden)]
    fn source(image: ImageView<'_, Self>) -> Source<'_>;

    /// Writes level 1 (`dw × dh`, ⌈half⌉ the image, into the interior of the padded
    /// level `level1`) from the image; `tmp` holds the two rows of [`pyr_down`].
    #[doc(hidden)]
    fn decimate(
        image: &ImageView<'_, Self>,
        level1: &mut [f32],
        dw: usize,
        dh: usize,
        tmp: &mut [f32],
    ) {
        let size = (image.width(), image.height());
        pyr_down(|y| image.row(y), size, level1, dw, dh, tmp);
    }
}

impl Pixel for u8 {
    fn source(image: ImageView<'_, u8>) -> Source<'_> {
        Source::U8(image)
    }

    fn decimate(
        image: &ImageView<'_, u8>,
        level1: &mut [f32],
        dw: usize,
        dh: usize,
        _tmp: &mut [f32],
    ) {
        pyr_down_u8(image, level1, dw, dh);
    }
}

impl Pixel for u16 {
    fn source(image: ImageView<'_, u16>) -> Source<'_> {
        Source::U16(image)
    }
}

impl Pixel for f32 {
    fn source(image: ImageView<'_, f32>) -> Source<'_> {
        Source::F32(image)
    }
}

/// Outputs per column chunk of [`pyr_down_u8`].
const CHUNK: usize = 128;

/// The first decimation of a u8 image in 16-bit integers: the vertical taps eight or
/// sixteen lanes per instruction, the horizontal ones four outputs at a time as dot
/// products of adjacent column pairs (`pmaddwd` on x86: output x is
/// (v₂ₓ, v₂ₓ₊₁)·(1, 4) + (v₂ₓ₊₂, v₂ₓ₊₃)·(6, 4) + (v₂ₓ₊₄, v₂ₓ₊₅)·(1, 0)). The vertical
/// sums stay below 2^12 (16 · 255) and the full ones below 2^16, so the result is the f32
/// computation's exactly (the sum / 256). Columns are done in chunks of [`CHUNK`]
/// outputs through a stack row, edge pixels repeated. Writes nothing unless `dst` is a
/// padded level of ⌈half⌉ the image.
fn pyr_down_u8(image: &ImageView<'_, u8>, dst: &mut [f32], dw: usize, dh: usize) {
    let (sw, sh) = (image.width(), image.height());
    let ds = dw + 2 * PAD;
    let fits = sw > 0
        && sh > 0
        && dw == sw.div_ceil(2)
        && dh == sh.div_ceil(2)
        && dst.len() >= ds * (dh + 2 * PAD);
    if !fits {
        return;
    }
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

/// One decimation step from an `sw × sh` source whose row y is `row(y)` (at least `sw`
/// pixels) into the interior of a padded `dw × dh` level: 5×5 binomial smoothing sampled
/// at the even pixels, the edge pixels repeated beyond the source. `tmp` holds two rows
/// of `sw + 6` (the vertical pass with three repeated columns on either side, then its
/// even and odd columns); writes nothing when it, `dst` or a row is too short.
fn pyr_down<'s, T: Copy + Into<f32> + 's>(
    row: impl Fn(usize) -> Option<&'s [T]>,
    (sw, sh): (usize, usize),
    dst: &mut [f32],
    dw: usize,
    dh: usize,
    tmp: &mut [f32],
) {
    let ds = dw + 2 * PAD;
    let vw = sw + 6;
    let fits = sw > 0
        && sh > 0
        && dw == sw.div_ceil(2)
        && dst.len() >= ds * (dh + 2 * PAD)
        && tmp.len() >= 2 * vw;
    if !fits {
        return;
    }
    let (vert, split) = tmp.split_at_mut(vw);
    // Vertical sums at source columns −3 .. sw + 3 in vert[0..]; output x needs columns
    // 2x − 2 ..= 2x + 2: even[x..x + 3] and odd[x..x + 2], all contiguous, so the
    // horizontal pass vectorises too.
    let (even, odd) = split[..vw].split_at_mut(vw / 2);
    for y in 0..dh {
        let r = [0usize, 1, 2, 3, 4].map(|k| row((2 * y + k).saturating_sub(2).min(sh - 1)));
        let [Some(r0), Some(r1), Some(r2), Some(r3), Some(r4)] = r else {
            return;
        };
        let rows = r0.iter().zip(r1).zip(r2).zip(r3).zip(r4).take(sw);
        let inner = &mut vert[3..3 + sw];
        for (t, ((((a, b), c), d), e)) in inner.iter_mut().zip(rows) {
            let f = |p: &T| -> f32 { (*p).into() };
            *t = f(a) + f(e) + 4.0 * (f(b) + f(d)) + 6.0 * f(c);
        }
        let (first, last) = (vert[3], vert[2 + sw]);
        vert[..3].fill(first);
        vert[3 + sw..].fill(last);
        for ((pair, e), o) in vert[1..]
            .chunks_exact(2)
            .zip(even.iter_mut())
            .zip(odd.iter_mut())
        {
            *e = pair[0];
            *o = pair[1];
        }
        let Some(out) = dst.get_mut((y + PAD) * ds + PAD..(y + PAD) * ds + PAD + dw) else {
            return;
        };
        let (e0, e1, e2) = (&even[..dw], &even[1..dw + 1], &even[2..dw + 2]);
        let (o0, o1) = (&odd[..dw], &odd[1..dw + 1]);
        for (((((v, a), b), c), p), q) in out.iter_mut().zip(e0).zip(e1).zip(e2).zip(o0).zip(o1) {
            *v = (a + c + 4.0 * (p + q) + 6.0 * b) * (1.0 / 256.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Pyramid, Source};
    use crate::window::PAD;
    use relais_image::ImageView;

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
            let (v8, vf) = (
                ImageView::new(&img, w, h, w).unwrap(),
                ImageView::new(&img_f, w, h, w).unwrap(),
            );
            let p8 = Pyramid::build(&v8, 4, &mut b8).unwrap();
            let pf = Pyramid::build(&vf, 4, &mut bf).unwrap();
            for l in 1..4 {
                let (a, b) = (p8.level(l).unwrap(), pf.level(l).unwrap());
                for y in 0..a.height() {
                    assert_eq!(a.row(y), b.row(y), "{w}x{h} level {l} row {y}");
                }
            }
        }
    }

    #[test]
    fn level_one_is_the_binomial_kernel_at_the_even_pixels_with_the_edge_repeated() {
        // Against the 5 × 5 kernel applied pixel by pixel in f64, on u16 input of odd and
        // even sizes: exactly (every sum of these integers is exact in f32, and the
        // division is by a power of two).
        for (w, h) in [(9usize, 7usize), (12, 10), (1, 5), (6, 1)] {
            let img: Vec<u16> = (0..w * h).map(|i| (i * 613 % 4099) as u16).collect();
            let at = |x: isize, y: isize| {
                let (x, y) = (x.clamp(0, w as isize - 1), y.clamp(0, h as isize - 1));
                f64::from(img[y as usize * w + x as usize])
            };
            let k = [1.0, 4.0, 6.0, 4.0, 1.0];
            let want = |x: usize, y: usize| {
                let mut s = 0.0;
                for (dy, ky) in k.iter().enumerate() {
                    for (dx, kx) in k.iter().enumerate() {
                        s += ky
                            * kx
                            * at(
                                2 * x as isize + dx as isize - 2,
                                2 * y as isize + dy as isize - 2,
                            );
                    }
                }
                s / 256.0
            };
            let n = Pyramid::buffer_len(w, h, 2).unwrap();
            let mut buf = vec![0.0; n];
            let p = Pyramid::build(&ImageView::new(&img, w, h, w).unwrap(), 2, &mut buf).unwrap();
            let l1 = p.level(1).unwrap();
            assert_eq!((l1.width(), l1.height()), (w.div_ceil(2), h.div_ceil(2)));
            for y in 0..l1.height() {
                for x in 0..l1.width() {
                    let got = f64::from(l1.get(x, y).unwrap());
                    assert_eq!(got, want(x, y), "{w}x{h} ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn level_zero_is_the_image_itself_and_has_no_copy_in_the_buffer() {
        let (w, h) = (40usize, 30usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 11 % 256) as u8).collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let n = Pyramid::buffer_len(w, h, 3).unwrap();
        // Levels 1–3 of a VGA image with their borders and two rows: under half the
        // image's pixels (a stored level 0 with its border alone would be 1.16 times them).
        let vga = Pyramid::buffer_len(640, 480, 4).unwrap();
        assert!(vga < 640 * 480 / 2, "{vga} elements for 640 x 480");
        assert_eq!(Pyramid::buffer_len(w, h, 1).unwrap(), 0);
        let mut buf = vec![0.0; n];
        let p = Pyramid::build(&view, 3, &mut buf).unwrap();
        assert!(p.level(0).is_none());
        assert_eq!(p.source().size(), (w, h));
        // The ensure-no-std link check's 32 × 32, two-level pyramids fit its buffers.
        assert!(Pyramid::buffer_len(32, 32, 2).unwrap() <= 4096);
        let Source::U8(source) = p.source() else {
            panic!("u8 input is a u8 source");
        };
        assert_eq!(source.row(7), view.row(7));
        let single = Pyramid::build(&view, 1, &mut []).unwrap();
        assert_eq!((single.levels(), single.size()), (1, (w, h)));
    }

    #[test]
    fn copied_rectangles_repeat_the_edge_beyond_the_image() {
        let (w, h) = (7usize, 5usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 7 % 251) as u8).collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let source = Source::U8(view);
        // Inside, across each edge, over the whole image and beyond it, and wholly
        // outside on either side.
        let rects = [
            (1, 1, 3, 2),
            (-3, -2, 5, 4),
            (4, 3, 6, 5),
            (-2, -2, 12, 10),
            (-9, 1, 3, 2),
            (9, -8, 3, 2),
        ];
        for (x, y, rw, rh) in rects {
            let mut out = vec![f32::NAN; rw * rh];
            assert!(source.copy_rect([x, y], [rw, rh], &mut out));
            for r in 0..rh {
                for c in 0..rw {
                    let want = f32::from(view.get_clamped(x + c as isize, y + r as isize));
                    assert_eq!(out[r * rw + c], want, "rect {x},{y} {rw}x{rh} ({c}, {r})");
                }
            }
        }
        let mut short = [0.0f32; 5];
        assert!(!source.copy_rect([0, 0], [3, 2], &mut short));
        assert_eq!(short, [0.0; 5]);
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
        let kept_len = PyramidBuffer::<Vec<f32>>::buffer_len(w, h, 3).unwrap();
        assert_eq!(kept_len, n + w * h);
        let mut kept = PyramidBuffer::new(vec![0.0f32; kept_len]);
        assert!(kept.pyramid().is_none());
        kept.build(&view, 3).unwrap();
        let got = kept.pyramid().unwrap();
        assert_eq!((got.levels(), got.size()), (3, (w, h)));
        let Source::F32(copy) = got.source() else {
            panic!("the buffer keeps an f32 copy");
        };
        for y in 0..h {
            let row: Vec<f32> = view.row(y).unwrap().iter().map(|&v| f32::from(v)).collect();
            assert_eq!(copy.row(y).unwrap(), &row[..], "level 0 row {y}");
        }
        for l in 1..3 {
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
        let mut short = PyramidBuffer::new(vec![0.0f32; n]);
        assert!(short.build(&view, 3).is_err());
        assert_eq!(short.into_inner().len(), n);
    }

    #[test]
    fn the_border_repeats_the_edge_pixels() {
        let (w, h) = (7usize, 5usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 7 % 251) as u8).collect();
        let mut buf = vec![0.0; Pyramid::buffer_len(w, h, 3).unwrap()];
        let p = Pyramid::build(&ImageView::new(&img, w, h, w).unwrap(), 3, &mut buf).unwrap();
        for l in 1..3 {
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
