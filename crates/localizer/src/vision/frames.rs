//! The vision subsystem's frames: the previous and the current image with their KLT
//! pyramids, each pyramid built at most once per image.

use relais_features::ImageView;
use relais_klt::{Pyramid, PyramidBuffer, DEFAULT_LEVELS};

/// The previous and the current frame (`width × height` grey images) and their pyramids.
/// [`Frames::begin`] copies the frame being processed in, [`Frames::pyramids`] builds
/// what the KLT step needs, [`Frames::advance`] makes the current frame (and its pyramid,
/// when it was built) the previous one.
#[derive(Debug)]
pub(crate) struct Frames {
    width: usize,
    height: usize,
    previous: Vec<u8>,
    current: Vec<u8>,
    previous_pyramid: PyramidBuffer<Vec<f32>>,
    current_pyramid: PyramidBuffer<Vec<f32>>,
    has_previous: bool,
    has_current: bool,
    /// Whether each pyramid holds its image's levels.
    previous_built: bool,
    current_built: bool,
}

impl Frames {
    /// Buffers for `width × height` frames (allocated here, once).
    pub(crate) fn new(width: usize, height: usize) -> Frames {
        let pyr = PyramidBuffer::<Vec<f32>>::buffer_len(width, height, DEFAULT_LEVELS).unwrap_or(0);
        Frames {
            width,
            height,
            previous: vec![0; width * height],
            current: vec![0; width * height],
            previous_pyramid: PyramidBuffer::new(vec![0.0; pyr]),
            current_pyramid: PyramidBuffer::new(vec![0.0; pyr]),
            has_previous: false,
            has_current: false,
            previous_built: false,
            current_built: false,
        }
    }

    /// The frame being processed; `false` (and no current frame) when `image` is not
    /// `width × height` pixels.
    pub(crate) fn begin(&mut self, image: &[u8]) -> bool {
        self.current_built = false;
        self.has_current = image.len() == self.current.len();
        if self.has_current {
            self.current.copy_from_slice(image);
        }
        self.has_current
    }

    /// Whether there is a previous frame.
    pub(crate) fn has_previous(&self) -> bool {
        self.has_previous
    }

    /// The previous and the current frame's pyramids, each built if it is not yet;
    /// `None` without both frames or when a pyramid cannot be built.
    pub(crate) fn pyramids(&mut self) -> Option<(Pyramid<'_>, Pyramid<'_>)> {
        if !(self.has_previous && self.has_current) {
            return None;
        }
        let (w, h) = (self.width, self.height);
        if !self.previous_built {
            let view = ImageView::new(&self.previous, w, h, w).ok()?;
            self.previous_built = self.previous_pyramid.build(&view, DEFAULT_LEVELS).is_ok();
        }
        if !self.current_built {
            let view = ImageView::new(&self.current, w, h, w).ok()?;
            self.current_built = self.current_pyramid.build(&view, DEFAULT_LEVELS).is_ok();
        }
        Some((
            self.previous_pyramid.pyramid()?,
            self.current_pyramid.pyramid()?,
        ))
    }

    /// The current frame becomes the previous one, with its pyramid when it was built.
    pub(crate) fn advance(&mut self) {
        if !self.has_current {
            return;
        }
        core::mem::swap(&mut self.previous, &mut self.current);
        core::mem::swap(&mut self.previous_pyramid, &mut self.current_pyramid);
        self.previous_built = self.current_built;
        self.current_built = false;
        self.has_previous = true;
        self.has_current = false;
    }
}

impl Frames {
    /// The current frame's pixels moved out (empty when there is none), for a caller
    /// that needs them beside a mutable borrow of its owner; [`Frames::put_current`]
    /// gives them back.
    pub(crate) fn take_current(&mut self) -> Vec<u8> {
        if self.has_current {
            core::mem::take(&mut self.current)
        } else {
            Vec::new()
        }
    }

    /// Gives back what [`Frames::take_current`] took.
    pub(crate) fn put_current(&mut self, frame: Vec<u8>) {
        if self.has_current {
            self.current = frame;
        }
    }
}
