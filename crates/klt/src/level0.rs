//! Windows of level 0 copied out of the source image: a pyramid stores no copy of its
//! level 0 (the image itself), so the tracker copies the pixels its level-0 windows read,
//! as f32 with the edge repeated beyond the image, in the padded coordinates of the
//! levels above.

use crate::pyramid::Source;
use crate::window::PAD;
use relais_image::ImageView;

/// Pixels copied beyond a moved window's bilinear reach on every side: the final
/// cardinal-spline step's taps reach that much further, so it and the later iterations
/// read the first iteration's copy unless the window moved across a pixel boundary
/// (docs/benchmarks.md, "klt windows and steps").
pub(crate) const MARGIN: usize = 2;

/// A rectangle of level 0 of at most `N` pixels copied as f32 ([`Source::copy_rect`]),
/// its top-left pixel at padded coordinates (x, y): level-0 pixel (u, v) is at
/// (u + PAD, v + PAD), as on the levels above.
pub(crate) struct Level0Patch<const N: usize> {
    buf: [f32; N],
    x: isize,
    y: isize,
    w: usize,
    h: usize,
}

impl<const N: usize> Level0Patch<N> {
    /// An empty patch.
    pub(crate) const fn new() -> Self {
        Level0Patch {
            buf: [0.0; N],
            x: 0,
            y: 0,
            w: 0,
            h: 0,
        }
    }

    /// Forgets the copy (the next [`Level0Patch::cover`] copies again): for another point,
    /// or another image.
    pub(crate) fn clear(&mut self) {
        (self.w, self.h) = (0, 0);
    }

    /// The patch as a view and its top-left's padded coordinates, made to cover the
    /// `w × h` rectangle whose top-left pixel is at padded `corner` first: when the copy
    /// does not, the rectangle is copied from `source` with `margin` pixels around it
    /// (fewer where the patch is too small, and none that would start it below padded
    /// coordinate 0). `None` when the rectangle is larger than the patch.
    pub(crate) fn cover(
        &mut self,
        source: &Source<'_>,
        corner: [isize; 2],
        [w, h]: [usize; 2],
        margin: usize,
    ) -> Option<(ImageView<'_, f32>, [f32; 2])> {
        let [x, y] = corner;
        let (wi, hi) = (w as isize, h as isize);
        let covered = self.w > 0
            && x >= self.x
            && y >= self.y
            && x.saturating_add(wi) <= self.x + self.w as isize
            && y.saturating_add(hi) <= self.y + self.h as isize;
        if !covered {
            self.clear();
            // The widest margin up to `margin` that fits.
            let grown = |v: usize, m: usize| v.checked_add(2 * m);
            let fits = |m: usize| {
                let area = grown(w, m)
                    .zip(grown(h, m))
                    .and_then(|(a, b)| a.checked_mul(b));
                area.is_some_and(|a| a <= N)
            };
            let m = (0..=margin).rev().find(|&m| fits(m))?;
            // No margin below padded 0 unless the rectangle starts there: a window's
            // coordinates in the copy, (x, y) − its top-left, are then exact.
            let before = |v: isize| (m as isize).min(v.max(0));
            let (bx, by) = (before(x), before(y));
            let (cw, ch) = (w + m + bx as usize, h + m + by as usize);
            let (px, py) = (x - bx, y - by);
            let pad = PAD as isize;
            let at = [px.checked_sub(pad)?, py.checked_sub(pad)?];
            if !source.copy_rect(at, [cw, ch], &mut self.buf) {
                return None;
            }
            (self.x, self.y, self.w, self.h) = (px, py, cw, ch);
        }
        let view = ImageView::new(self.buf.get(..self.w * self.h)?, self.w, self.h, self.w).ok()?;
        Some((view, [self.x as f32, self.y as f32]))
    }
}

#[cfg(test)]
mod tests {
    use super::{Level0Patch, MARGIN};
    use crate::pyramid::Source;
    use crate::window::PAD;
    use relais_image::ImageView;

    #[test]
    fn a_patch_reads_like_the_padded_image_and_copies_again_only_when_it_must() {
        let (w, h) = (40usize, 30usize);
        let img: Vec<u8> = (0..w * h).map(|i| (i * 13 % 256) as u8).collect();
        let view = ImageView::new(&img, w, h, w).unwrap();
        let source = Source::U8(view);
        let pad = PAD as isize;
        const SIDE: usize = 30;
        let mut patch = Level0Patch::<{ SIDE * SIDE }>::new();
        let check = |v: &ImageView<'_, f32>, o: [f32; 2]| {
            for r in 0..v.height() {
                for c in 0..v.width() {
                    let (x, y) = (
                        o[0] as isize + c as isize - pad,
                        o[1] as isize + r as isize - pad,
                    );
                    assert_eq!(v.get(c, r), Some(f32::from(view.get_clamped(x, y))));
                }
            }
        };
        // Across the top-left corner of the image, with the margin around it.
        let (v, o) = patch
            .cover(&source, [pad - 4, pad - 3], [10, 9], MARGIN)
            .unwrap();
        assert_eq!((v.width(), v.height()), (10 + 2 * MARGIN, 9 + 2 * MARGIN));
        assert_eq!(
            o,
            [
                (pad - 4 - MARGIN as isize) as f32,
                (pad - 3 - MARGIN as isize) as f32
            ]
        );
        check(&v, o);
        // A rectangle inside the copy reuses it; one beyond it copies again.
        let (_, o2) = patch
            .cover(&source, [pad - 2, pad - 1], [10, 9], 0)
            .unwrap();
        assert_eq!(o2, o);
        let (v, o3) = patch
            .cover(&source, [pad + 20, pad + 15], [10, 9], 0)
            .unwrap();
        assert_eq!(o3, [(pad + 20) as f32, (pad + 15) as f32]);
        check(&v, o3);
        // Near padded 0 the margin stops there (and is not added before a rectangle that
        // starts below it).
        patch.clear();
        let (v, o) = patch.cover(&source, [1, -2], [4, 4], MARGIN).unwrap();
        assert_eq!(o, [0.0, -2.0]);
        assert_eq!((v.width(), v.height()), (5 + MARGIN, 4 + MARGIN));
        check(&v, o);
        // Too large for the patch; the margin shrinks to fit.
        assert!(patch
            .cover(&source, [pad, pad], [SIDE + 1, SIDE], 0)
            .is_none());
        assert!(patch
            .cover(&source, [pad, pad], [SIDE * SIDE + 1, 1], 0)
            .is_none());
        let (v, _) = patch
            .cover(&source, [pad, pad], [SIDE - 2, SIDE - 2], MARGIN)
            .unwrap();
        assert_eq!(v.width(), SIDE);
        // Cleared, it copies again from the other image.
        let other: Vec<u8> = img.iter().map(|v| v.wrapping_add(1)).collect();
        let other_view = ImageView::new(&other, w, h, w).unwrap();
        patch.clear();
        let (v, _) = patch
            .cover(&Source::U8(other_view), [pad, pad], [4, 4], 0)
            .unwrap();
        assert_eq!(v.get(0, 0), Some(f32::from(other[0])));
    }
}
