//! The edge tracker: moving edges and the robust pose, frame after frame, each
//! segment's edge contrast carried from one frame to the next.

use crate::image::GreyImage;
use crate::moving_edge::{find_sites, MovingEdgeConfig, Site};
use crate::pose::{estimate_pose, EdgePose, EdgePoseConfig, EdgePoseError};
use crate::wireframe::Wireframe;
use heapless::Vec;
use relais_camera_model::Camera;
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
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            edges: MovingEdgeConfig::default(),
            pose: EdgePoseConfig::default(),
            rounds: 1,
        }
    }
}

/// Tracks a wireframe of up to `S` segments by its edges with up to `N` sites a frame.
/// Its state is each segment's edge step (signed grey levels) in the last frame.
#[derive(Debug, Clone)]
pub struct EdgeTracker<const N: usize = 1024, const S: usize = 1024> {
    config: TrackerConfig,
    contrast: Vec<f32, S>,
    sites: Vec<Site, N>,
}

impl<const N: usize, const S: usize> EdgeTracker<N, S> {
    /// A tracker that knows no contrast yet.
    pub fn new(config: TrackerConfig) -> Self {
        EdgeTracker {
            config,
            contrast: Vec::new(),
            sites: Vec::new(),
        }
    }

    /// Forgets the contrasts (a new sequence, or after a re-initialisation).
    pub fn reset(&mut self) {
        self.contrast.clear();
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
        image: &GreyImage<'_>,
        camera: &Camera,
        wire: &Wireframe<S, F, V>,
        prior: &Pose,
        rounds: Option<usize>,
    ) -> Result<EdgePose, EdgePoseError> {
        let mut pose = *prior;
        let mut result = Err(EdgePoseError::TooFewSites);
        for _ in 0..rounds.unwrap_or(self.config.rounds).max(1) {
            find_sites(
                image,
                camera,
                &pose,
                wire,
                &self.config.edges,
                &self.contrast,
                &mut self.sites,
            );
            match estimate_pose::<N, S, F, V>(camera, wire, &self.sites, &pose, &self.config.pose) {
                Ok(p) => {
                    pose = p.pose;
                    result = Ok(p);
                }
                Err(e) => {
                    self.reset();
                    return Err(e);
                }
            }
        }
        self.learn_contrast(wire.segments.len());
        result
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
                *n += 1;
            }
        }
        for (c, n) in self.contrast.iter_mut().zip(&count) {
            if *n > 0 {
                *c /= f32::from(*n);
            }
        }
    }
}
