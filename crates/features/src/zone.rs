use crate::ImageError;

/// A square search zone: the pixels within `radius` (Chebyshev distance) of a centre, such
/// as the zone around a projected model point (SPEC §3) or a predicted point (§5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    /// Centre x, pixels.
    pub x: f32,
    /// Centre y, pixels.
    pub y: f32,
    /// Half side, pixels.
    pub radius: f32,
}

/// A pixel rectangle x0 ≤ x < x1, y0 ≤ y < y1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Zone {
    /// A zone, validated.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for a NaN centre or a radius not positive.
    pub fn new(x: f32, y: f32, radius: f32) -> Result<Self, ImageError> {
        if !(x.is_finite() && y.is_finite() && radius.is_finite() && radius > 0.0) {
            return Err(ImageError::InvalidParameter);
        }
        Ok(Zone { x, y, radius })
    }

    /// Whether a point is in the zone.
    pub fn contains(&self, x: f32, y: f32) -> bool {
        (x - self.x).abs() <= self.radius && (y - self.y).abs() <= self.radius
    }

    /// The zone's pixels clipped to a `width × height` image, grown by `margin`.
    pub(crate) fn rect(
        &self,
        width: usize,
        height: usize,
        margin: usize,
    ) -> Result<Rect, ImageError> {
        Zone::new(self.x, self.y, self.radius)?;
        // Saturating: a finite centre may still be far outside any image.
        let margin = margin as isize;
        let lo = |c: f32| (libm::floorf(c - self.radius) as isize).saturating_sub(margin);
        let hi = |c: f32| (libm::floorf(c + self.radius) as isize).saturating_add(1 + margin);
        let clip = |v: isize, max: usize| v.clamp(0, max as isize) as usize;
        let r = Rect {
            x0: clip(lo(self.x), width),
            y0: clip(lo(self.y), height),
            x1: clip(hi(self.x), width),
            y1: clip(hi(self.y), height),
        };
        if r.x1 <= r.x0 || r.y1 <= r.y0 {
            return Err(ImageError::OutsideImage);
        }
        Ok(r)
    }
}

impl Rect {
    pub(crate) fn full(width: usize, height: usize) -> Self {
        Rect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }
}
