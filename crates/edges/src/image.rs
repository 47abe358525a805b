//! A borrowed 8-bit grey image and bilinear sampling.

/// An 8-bit grey image borrowed row by row (`stride` bytes apart), pixel centres at
/// integer coordinates.
#[derive(Debug, Clone, Copy)]
pub struct GreyImage<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
}

/// The image buffer is smaller than its size says, or a size is zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSizeError;

impl core::fmt::Display for ImageSizeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "the image buffer does not hold width × height pixels at its stride"
        )
    }
}

impl core::error::Error for ImageSizeError {}

impl<'a> GreyImage<'a> {
    /// A view of `data`: `height` rows of `width` pixels, `stride` ≥ `width` bytes apart.
    ///
    /// # Errors
    /// [`ImageSizeError`].
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, ImageSizeError> {
        let needed = (height.checked_sub(1).ok_or(ImageSizeError)?)
            .checked_mul(stride)
            .and_then(|v| v.checked_add(width))
            .ok_or(ImageSizeError)?;
        if width == 0 || stride < width || data.len() < needed {
            return Err(ImageSizeError);
        }
        Ok(GreyImage {
            data,
            width,
            height,
            stride,
        })
    }

    /// Width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Whether (x, y) is at least `margin` pixels inside the image.
    pub fn inside(&self, x: f64, y: f64, margin: f64) -> bool {
        x >= margin
            && y >= margin
            && x <= self.width as f64 - 1.0 - margin
            && y <= self.height as f64 - 1.0 - margin
    }

    /// The bilinear intensity at (x, y); `None` outside the image's pixel centres.
    pub fn sample(&self, x: f64, y: f64) -> Option<f32> {
        if !(self.inside(x, y, 0.0)) {
            return None;
        }
        let (x0, y0) = (libm::floor(x), libm::floor(y));
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (i, j) = (x0 as usize, y0 as usize);
        let i1 = (i + 1).min(self.width - 1);
        let j1 = (j + 1).min(self.height - 1);
        let p = |a: usize, b: usize| f32::from(self.data[b * self.stride + a]);
        let top = p(i, j) * (1.0 - fx) + p(i1, j) * fx;
        let bottom = p(i, j1) * (1.0 - fx) + p(i1, j1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}
