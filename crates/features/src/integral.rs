use crate::{ImageError, ImageView};

/// Summed-area table of an 8-bit image (Viola & Jones 2001; SURF's box filters), in a
/// caller buffer of (width + 1) × (height + 1) `u32` with a zero first row and column, so
/// any box sum is four lookups. Sums fit in u32 up to 16.8 Mpixel images.
#[derive(Debug)]
pub struct IntegralImage<'a> {
    table: &'a [u32],
    width: usize,
    height: usize,
}

/// Largest pixel count whose 8-bit sum fits in u32.
const MAX_PIXELS: usize = (u32::MAX / 255) as usize;

impl<'a> IntegralImage<'a> {
    /// Buffer length (u32 elements) for a `width × height` image.
    /// Saturates at `usize::MAX` for impossible sizes (no buffer is that long).
    pub fn buffer_len(width: usize, height: usize) -> usize {
        width
            .saturating_add(1)
            .saturating_mul(height.saturating_add(1))
    }

    /// Computes the table of `image` into `buffer`.
    ///
    /// # Errors
    /// [`ImageError::BufferTooSmall`], [`ImageError::TooLarge`] above 16.8 Mpixel.
    pub fn compute(image: &ImageView<'_, u8>, buffer: &'a mut [u32]) -> Result<Self, ImageError> {
        let (w, h) = (image.width(), image.height());
        if w.checked_mul(h).is_none_or(|n| n > MAX_PIXELS) {
            return Err(ImageError::TooLarge);
        }
        let needed = Self::buffer_len(w, h);
        if buffer.len() < needed {
            return Err(ImageError::BufferTooSmall {
                needed,
                got: buffer.len(),
            });
        }
        let stride = w + 1;
        buffer[..stride].fill(0);
        for y in 0..h {
            let row = image.row(y).ok_or(ImageError::OutsideImage)?;
            let (above, rest) = buffer[y * stride..].split_at_mut(stride);
            let current = &mut rest[..stride];
            current[0] = 0;
            let mut running = 0u32;
            for x in 0..w {
                running += u32::from(row[x]);
                current[x + 1] = above[x + 1] + running;
            }
        }
        Ok(IntegralImage {
            table: buffer,
            width: w,
            height: h,
        })
    }

    /// Image width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The table, row stride `width + 1` (entry (x, y) is the sum of the pixels above and
    /// left of pixel (x, y)).
    pub fn table(&self) -> &[u32] {
        self.table
    }

    /// Sum of the pixels with x0 ≤ x < x1, y0 ≤ y < y1, the box clipped to the image
    /// (zero for an empty box).
    pub fn box_sum(&self, x0: isize, y0: isize, x1: isize, y1: isize) -> i64 {
        let cx = |v: isize| v.clamp(0, self.width as isize) as usize;
        let cy = |v: isize| v.clamp(0, self.height as isize) as usize;
        let (x0, x1, y0, y1) = (cx(x0), cx(x1), cy(y0), cy(y1));
        if x1 <= x0 || y1 <= y0 {
            return 0;
        }
        let s = self.width + 1;
        let t = |x: usize, y: usize| i64::from(self.table[y * s + x]);
        t(x1, y1) - t(x0, y1) - t(x1, y0) + t(x0, y0)
    }
}
