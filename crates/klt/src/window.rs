//! The window geometry the pyramid, the copies of level 0 and the tracker share: the
//! largest window, its rows padded to whole vector lanes, the levels' border, and which
//! of a window's pixels lie inside an image.

pub(crate) use relais_image::lanes::LANES;

/// Largest window side.
pub const MAX_WINDOW: usize = 31;

/// Row stride of the window buffers for the widest window.
pub(crate) const MAX_STRIDE: usize = MAX_WINDOW.next_multiple_of(LANES);

pub(crate) const PATCH: usize = GRID_ROWS * GRID_COLS;

pub(crate) const WIN: usize = MAX_WINDOW * MAX_STRIDE;

/// Widest grid sampled: a template row of the widest window, padded to whole lanes,
/// with its one-pixel ring.
pub(crate) const GRID_COLS: usize = MAX_WINDOW.next_multiple_of(LANES) + 2;

pub(crate) const GRID_ROWS: usize = MAX_WINDOW + 2;

/// Border stored around every level above 0 (the edge repeated), so windows that reach
/// past the image edge are read like interior ones: half the largest window (its rows
/// padded to whole lanes on the right) plus the ring of the template and the reach of
/// the bicubic taps. Level 0 has no stored border: the tracker copies the windows it
/// reads from it ([`crate::Source::copy_rect`]) in the same coordinates, pixel (x, y) at
/// (x + PAD, y + PAD).
pub(crate) const PAD: usize = MAX_WINDOW.next_multiple_of(LANES) - MAX_WINDOW / 2 + 4;

pub(crate) const PAD_F: f32 = PAD as f32;

/// Whether (x, y) lies in the `w × h` image grown by `margin` pixels.
pub(crate) fn within(x: f32, y: f32, w: usize, h: usize, margin: f32) -> bool {
    x >= -margin && y >= -margin && x <= w as f32 - 1.0 + margin && y <= h as f32 - 1.0 + margin
}

/// Window columns (or rows) 0..n whose pixel lies in [edge, len − 1 − edge] of a level
/// `len` pixels wide, the window's first pixel at level coordinate `first`.
pub(crate) fn span(first: f32, len: usize, edge: f32, n: usize) -> core::ops::Range<usize> {
    let lo = libm::ceilf(edge - first).clamp(0.0, n as f32) as usize;
    let last = len as f32 - 1.0 - edge;
    let hi = (libm::floorf(last - first) + 1.0).clamp(lo as f32, n as f32);
    lo..hi as usize
}

/// The intersection of two ranges (empty at `a.start` when they do not meet).
pub(crate) fn meet(
    a: &core::ops::Range<usize>,
    b: &core::ops::Range<usize>,
) -> core::ops::Range<usize> {
    let lo = a.start.max(b.start);
    lo..a.end.min(b.end).max(lo)
}

/// The template's columns and rows `valid` that are also inside the image in the moved
/// window, whose first pixel is at level coordinates `corner` (`edge` pixels of the
/// level's border left out as in [`span`]).
pub(crate) fn in_both(
    valid: &[core::ops::Range<usize>; 2],
    corner: [f32; 2],
    (lw, lh): (usize, usize),
    edge: f32,
    n: usize,
) -> [core::ops::Range<usize>; 2] {
    let moved = [span(corner[0], lw, edge, n), span(corner[1], lh, edge, n)];
    [meet(&valid[0], &moved[0]), meet(&valid[1], &moved[1])]
}

/// The padded pixel `reach` columns and rows before the one holding the real position
/// `corner` (a window's top-left): where a kernel reaching `reach` pixels back starts.
pub(crate) fn corner_pixel(corner: [f32; 2], reach: isize) -> [isize; 2] {
    corner.map(|v| libm::floorf(v) as isize - reach)
}
