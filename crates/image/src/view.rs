use crate::ImageError;

/// Checks that a buffer of `len` elements holds a `width × height` image with `stride`.
#[inline]
fn check(len: usize, width: usize, height: usize, stride: usize) -> Result<(), ImageError> {
    let needed = required(width, height, stride)?;
    if len < needed {
        return Err(ImageError::BufferTooSmall { needed, got: len });
    }
    Ok(())
}

/// Elements a `width × height` image with `stride` needs: (height − 1) · stride + width.
#[inline]
fn required(width: usize, height: usize, stride: usize) -> Result<usize, ImageError> {
    if width == 0 || height == 0 {
        return Err(ImageError::Empty);
    }
    if stride < width {
        return Err(ImageError::StrideTooSmall { stride, width });
    }
    (height - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(width))
        .ok_or(ImageError::TooLarge)
}

/// A borrowed, row-major image: pixel (x, y) is `data[y * stride + x]`, x to the right,
/// y down, (0, 0) the top-left pixel whose centre is at (0, 0).
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a, T> {
    data: &'a [T],
    width: usize,
    height: usize,
    stride: usize,
}

impl<'a, T: Copy> ImageView<'a, T> {
    /// A view over `data`.
    ///
    /// # Errors
    /// [`ImageError::Empty`], [`ImageError::StrideTooSmall`], [`ImageError::BufferTooSmall`].
    pub fn new(
        data: &'a [T],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, ImageError> {
        check(data.len(), width, height, stride)?;
        Ok(ImageView {
            data,
            width,
            height,
            stride,
        })
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Elements between the starts of two rows.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Pixel (x, y), `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<T> {
        if x < self.width && y < self.height {
            self.data.get(y * self.stride + x).copied()
        } else {
            None
        }
    }

    /// Pixel (x, y) clamped to the image (replicated border).
    pub fn get_clamped(&self, x: isize, y: isize) -> T {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.stride + x]
    }

    /// Row `y` (`width` elements); `None` outside.
    pub fn row(&self, y: usize) -> Option<&'a [T]> {
        if y < self.height {
            self.data.get(y * self.stride..y * self.stride + self.width)
        } else {
            None
        }
    }

    /// The `w × h` window with top-left pixel (x, y), sharing the buffer.
    ///
    /// # Errors
    /// [`ImageError::OutsideImage`] unless the window is non-empty and inside the image.
    pub fn sub_view(
        &self,
        x: usize,
        y: usize,
        w: usize,
        h: usize,
    ) -> Result<ImageView<'a, T>, ImageError> {
        let inside = w > 0
            && h > 0
            && x.checked_add(w).is_some_and(|e| e <= self.width)
            && y.checked_add(h).is_some_and(|e| e <= self.height);
        if !inside {
            return Err(ImageError::OutsideImage);
        }
        ImageView::new(&self.data[y * self.stride + x..], w, h, self.stride)
    }
}

impl<T: Copy + Into<f32>> ImageView<'_, T> {
    /// Bilinear interpolation at (x, y) (pixel centres at integers); `None` unless the
    /// four neighbours are inside the image and (x, y) is finite.
    pub fn bilinear(&self, x: f32, y: f32) -> Option<f32> {
        if !(x >= 0.0 && y >= 0.0 && x < self.width as f32 && y < self.height as f32) {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        // On the last row / column the right or lower neighbour has zero weight.
        let x1 = if fx > 0.0 { x0 + 1 } else { x0 };
        let y1 = if fy > 0.0 { y0 + 1 } else { y0 };
        let p00: f32 = self.get(x0, y0)?.into();
        let p10: f32 = self.get(x1, y0)?.into();
        let p01: f32 = self.get(x0, y1)?.into();
        let p11: f32 = self.get(x1, y1)?.into();
        let top = p00 + fx * (p10 - p00);
        let bottom = p01 + fx * (p11 - p01);
        Some(top + fy * (bottom - top))
    }
}

/// A mutable borrowed image, laid out as [`ImageView`].
#[derive(Debug)]
pub struct ImageViewMut<'a, T> {
    data: &'a mut [T],
    width: usize,
    height: usize,
    stride: usize,
}

impl<'a, T: Copy> ImageViewMut<'a, T> {
    /// A mutable view over `data`.
    ///
    /// # Errors
    /// As [`ImageView::new`].
    pub fn new(
        data: &'a mut [T],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, ImageError> {
        check(data.len(), width, height, stride)?;
        Ok(ImageViewMut {
            data,
            width,
            height,
            stride,
        })
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Sets pixel (x, y); returns false outside the image.
    pub fn set(&mut self, x: usize, y: usize, value: T) -> bool {
        if x < self.width && y < self.height {
            self.data[y * self.stride + x] = value;
            true
        } else {
            false
        }
    }

    /// Mutable row `y`.
    pub fn row_mut(&mut self, y: usize) -> Option<&mut [T]> {
        if y < self.height {
            self.data
                .get_mut(y * self.stride..y * self.stride + self.width)
        } else {
            None
        }
    }

    /// A read-only view of the same pixels.
    pub fn as_view(&self) -> ImageView<'_, T> {
        ImageView {
            data: self.data,
            width: self.width,
            height: self.height,
            stride: self.stride,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{ImageError, ImageView, ImageViewMut};
    use proptest::prelude::*;

    proptest! {
        /// Every access agrees with the layout: pixel (x, y) is data[y · stride + x], a
        /// sub-view reads its parent's pixels, and clamped reads repeat the edge.
        #[test]
        fn access_follows_the_row_major_layout(
            w in 1usize..12, h in 1usize..10, extra in 0usize..5,
            sx in 0usize..12, sy in 0usize..10, sw in 1usize..12, sh in 1usize..10,
            cx in -20isize..30, cy in -20isize..30,
        ) {
            let stride = w + extra;
            let data: Vec<u16> = (0..(h - 1) * stride + w).map(|i| i as u16).collect();
            let img = ImageView::new(&data, w, h, stride).unwrap();
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(img.get(x, y), Some(data[y * stride + x]));
                }
                prop_assert_eq!(img.row(y).map(<[u16]>::len), Some(w));
            }
            prop_assert_eq!(img.get(w, 0), None);
            prop_assert_eq!(img.get(0, h), None);
            let clamped = img.get_clamped(cx, cy);
            let (x, y) = (cx.clamp(0, w as isize - 1) as usize, cy.clamp(0, h as isize - 1) as usize);
            prop_assert_eq!(clamped, data[y * stride + x]);
            match img.sub_view(sx, sy, sw, sh) {
                Ok(sub) => {
                    prop_assert!(sx + sw <= w && sy + sh <= h);
                    for y in 0..sh {
                        for x in 0..sw {
                            prop_assert_eq!(sub.get(x, y), img.get(sx + x, sy + y));
                        }
                    }
                }
                Err(e) => {
                    prop_assert_eq!(e, ImageError::OutsideImage);
                    prop_assert!(sx + sw > w || sy + sh > h);
                }
            }
        }
    }

    #[test]
    fn short_buffers_and_strides_are_refused_and_writes_land_in_place() {
        let mut data = [0u8; 11];
        assert_eq!(
            ImageView::new(&data, 4, 3, 4).unwrap_err(),
            ImageError::BufferTooSmall {
                needed: 12,
                got: 11
            }
        );
        assert_eq!(
            ImageView::new(&data, 4, 2, 3).unwrap_err(),
            ImageError::StrideTooSmall {
                stride: 3,
                width: 4
            }
        );
        assert_eq!(
            ImageView::new(&data, 0, 2, 3).unwrap_err(),
            ImageError::Empty
        );
        let mut img = ImageViewMut::new(&mut data, 3, 2, 5).unwrap();
        assert!(img.set(2, 1, 9));
        assert!(!img.set(3, 0, 9));
        assert_eq!(img.as_view().get(2, 1), Some(9));
        assert_eq!(data[7], 9);
    }
}
