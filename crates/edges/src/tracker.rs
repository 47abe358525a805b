//! The edge tracker: moving edges and the robust pose, frame after frame, each
//! segment's edge contrast carried from one frame to the next.

use crate::moving_edge::{find_sites, sample, MovingEdgeConfig, Site};
use crate::pose::{
    estimate_pose, estimate_pose_hybrid, EdgePose, EdgePoseConfig, EdgePoseError, PointMatch,
};
use crate::wireframe::Wireframe;
use heapless::Vec;
use relais_camera_model::{Camera, Intrinsics};
use relais_features::ImageView;
use relais_pose_oi::Pose;

/// Settings of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TrackerConfig {
    /// The moving-edge search.
    pub edges: MovingEdgeConfig,
    /// The robust pose.
    pub pose: EdgePoseConfig,
    /// Rounds of sites + pose per frame (default 1).
    pub rounds: usize,
    /// Smallest share of the sites searched for that the pose must fit (its inliers),
    /// else no pose: [`EdgePoseError::Unsupported`] (default 0.35). Assumes most of the
    /// model's visible edges show in the image; an occluder over two thirds of them
    /// loses the pose rather than risk a wrong one (docs/edges.md).
    pub min_support: f64,
}

/// The half-resolution level of a pyramid: `image` averaged over 2 × 2 blocks into
/// `buffer` (at least (w / 2) (h / 2) bytes), and the camera that sees it.
///
/// # Errors
/// [`EdgePoseError::TooFewSites`] when the buffer is short or the image too small.
pub fn half_level<'b>(
    image: &ImageView<'_, u8>,
    camera: &Camera,
    buffer: &'b mut [u8],
) -> Result<(ImageView<'b, u8>, Camera), EdgePoseError> {
    let (w, h) = (image.width() / 2, image.height() / 2);
    if w < 8 || h < 8 || buffer.len() < w * h {
        return Err(EdgePoseError::TooFewSites);
    }
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                s += sample(image, (2 * x + dx) as f64, (2 * y + dy) as f64).unwrap_or(0.0);
            }
            buffer[y * w + x] = (s / 4.0 + 0.5) as u8;
        }
    }
    // Pixel centres at integer coordinates: x' = (x + 0.5) / 2 − 0.5.
    let k = camera.intrinsics();
    let half = Intrinsics::new(
        k.fx / 2.0,
        k.fy / 2.0,
        (k.cx + 0.5) / 2.0 - 0.5,
        (k.cy + 0.5) / 2.0 - 0.5,
        k.skew / 2.0,
    )
    .map_err(|_| EdgePoseError::Degenerate)?;
    let cam = Camera::new(half, *camera.distortion(), w as u32, h as u32)
        .map_err(|_| EdgePoseError::Degenerate)?;
    let view = ImageView::new(&buffer[..w * h], w, h, w).map_err(|_| EdgePoseError::TooFewSites)?;
    Ok((view, cam))
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            edges: MovingEdgeConfig::default(),
            pose: EdgePoseConfig::default(),
            rounds: 1,
            min_support: 0.35,
        }
    }
}

/// Tracked points from which the hybrid holds a pose without the edges' support.
pub const HYBRID_MIN_POINTS: usize = 8;

/// Tracks a wireframe of up to `S` segments by its edges with up to `N` sites a frame.
/// Its state is each segment's edge step (signed grey levels) in the last frame.
#[derive(Debug, Clone)]
pub struct EdgeTracker<const N: usize = 1024, const S: usize = 1024> {
    config: TrackerConfig,
    contrast: Vec<f32, S>,
    sites: Vec<Site, N>,
    support: f64,
}

impl<const N: usize, const S: usize> EdgeTracker<N, S> {
    /// A tracker that knows no contrast yet.
    pub fn new(config: TrackerConfig) -> Self {
        EdgeTracker {
            config,
            contrast: Vec::new(),
            sites: Vec::new(),
            support: 0.0,
        }
    }

    /// Forgets the contrasts (a new sequence, or after a re-initialisation).
    pub fn reset(&mut self) {
        self.contrast.clear();
    }

    /// The share of the sites searched for that the last round's pose fits.
    pub fn support(&self) -> f64 {
        self.support
    }

    /// The sites of the last round.
    pub fn sites(&self) -> &[Site] {
        &self.sites
    }

    /// The pose of `image` from `prior` (the last pose, or a prediction), and the
    /// contrasts it found for the next frame. `rounds` overrides the configured number of
    /// rounds (the first frame of a sequence may want more).
    ///
    /// # Errors
    /// [`EdgePoseError`]: no pose (the contrasts are forgotten).
    pub fn track<const F: usize, const V: usize>(
        &mut self,
        image: &ImageView<'_, u8>,
        camera: &Camera,
        wire: &Wireframe<S, F, V>,
        prior: &Pose,
        rounds: Option<usize>,
    ) -> Result<EdgePose, EdgePoseError> {
        self.track_hybrid(image, camera, wire, prior, &[], rounds)
    }

    /// [`EdgeTracker::track`] with tracked points in the same estimation
    /// ([`estimate_pose_hybrid`]; of the points, as many as the N residuals leave room
    /// for after the sites). With at least [`HYBRID_MIN_POINTS`] points the edges'
    /// support is not required (an occluder over the edges leaves the points to hold the
    /// pose); their contrasts are learned only when it is met.
    ///
    /// # Errors
    /// As [`EdgeTracker::track`].
    pub fn track_hybrid<const F: usize, const V: usize>(
        &mut self,
        image: &ImageView<'_, u8>,
        camera: &Camera,
        wire: &Wireframe<S, F, V>,
        prior: &Pose,
        points: &[PointMatch],
        rounds: Option<usize>,
    ) -> Result<EdgePose, EdgePoseError> {
        let mut pose = *prior;
        let mut result = Err(EdgePoseError::TooFewSites);
        for _ in 0..rounds.unwrap_or(self.config.rounds).max(1) {
            let searched = find_sites(
                image,
                camera,
                &pose,
                wire,
                &self.config.edges,
                &self.contrast,
                &mut self.sites,
            );
            // The estimation holds N residuals: the sites first, then as many points
            // as fit.
            let room = N.saturating_sub(self.sites.len()) / 2;
            let estimated = estimate_pose_hybrid::<N, S, F, V>(
                camera,
                wire,
                &self.sites,
                &points[..points.len().min(room)],
                &pose,
                &self.config.pose,
            );
            match estimated {
                Ok(p) => {
                    pose = p.pose;
                    self.support = if self.sites.is_empty() {
                        0.0
                    } else {
                        p.inliers as f64 / searched.max(1) as f64
                    };
                    result = Ok(p);
                }
                Err(e) => {
                    self.reset();
                    return Err(e);
                }
            }
        }
        let supported = self.support >= self.config.min_support;
        if result.is_ok() && !supported && points.len() < HYBRID_MIN_POINTS {
            self.reset();
            return Err(EdgePoseError::Unsupported);
        }
        if supported {
            self.learn_contrast(wire.segments.len());
        } else {
            self.reset();
        }
        result
    }

    /// [`EdgeTracker::track`] from coarse to fine: one round on the half-resolution
    /// image (built in `buffer`, (w / 2) (h / 2) bytes: motions twice the search range are
    /// followed), then the configured rounds at full resolution from its pose. When the
    /// coarse level gives no pose, the full resolution starts from `prior`.
    ///
    /// # Errors
    /// As [`EdgeTracker::track`].
    pub fn track_pyramid<const F: usize, const V: usize>(
        &mut self,
        image: &ImageView<'_, u8>,
        camera: &Camera,
        wire: &Wireframe<S, F, V>,
        prior: &Pose,
        buffer: &mut [u8],
    ) -> Result<EdgePose, EdgePoseError> {
        let mut start = *prior;
        if let Ok((coarse, cam)) = half_level(image, camera, buffer) {
            let edges = self.config.edges;
            let mut half = edges;
            half.sample_step_px = (edges.sample_step_px / 2.0).max(2.0);
            half.margin_px = (edges.margin_px / 2.0).max(2.0);
            find_sites(&coarse, &cam, &start, wire, &half, &[], &mut self.sites);
            if let Ok(p) =
                estimate_pose::<N, S, F, V>(&cam, wire, &self.sites, &start, &self.config.pose)
            {
                start = p.pose;
            }
        }
        self.track(image, camera, wire, &start, None)
    }

    /// Each segment's mean step over its sites of the last round (0: none found).
    fn learn_contrast(&mut self, segments: usize) {
        self.contrast.clear();
        for _ in 0..segments.min(S) {
            let _ = self.contrast.push(0.0);
        }
        let mut count: Vec<u16, S> = Vec::new();
        for _ in 0..self.contrast.len() {
            let _ = count.push(0);
        }
        for s in &self.sites {
            let k = usize::from(s.segment);
            if let (Some(c), Some(n)) = (self.contrast.get_mut(k), count.get_mut(k)) {
                *c += s.contrast;
                *n = n.saturating_add(1);
            }
        }
        for (c, n) in self.contrast.iter_mut().zip(&count) {
            if *n > 0 {
                *c /= f32::from(*n);
            }
        }
    }
}
