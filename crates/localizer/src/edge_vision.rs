//! Vision from the model's edges (thesis App. B, `relais-edges`): the pose that puts the
//! image's edges on the wireframe's projected segments, alone or with the tracked points
//! in one estimation.
//!
//! [`VisionMode::Edges`]: while tracking, the pose is the edge tracker's from the last
//! pose turned by the IMU (coarse to fine over two levels). The points are still tracked
//! beside it: the re-initialisation and the locator start from them.
//! [`VisionMode::Hybrid`]: the edges' pose as above (or, when the edges alone find none,
//! the points' pose: KLT + RANSAC + OI) starts one more round that estimates the pose
//! from the sites and the points' RANSAC inliers together, each kind in units of its own
//! robust scale. With at least
//! [`relais_edges::HYBRID_MIN_POINTS`] points the edges need not support the pose (an
//! occluder over them leaves the points); with fewer the result is the edges' own test.
//!
//! The points check the edges: where the points have a pose of their own, the RMS
//! difference of the points' inliers projected by the two poses is followed. It starts
//! at the points' model error (their 3D positions back-projected from one view may be a
//! few pixels off where the edges are right: 2.6 px on ViSP's cube) and changes slowly
//! while both follow the same object; a jump of more than [`MAX_DISAGREEMENT_PX`] above
//! its running level, or a first value above [`MAX_INITIAL_DISAGREEMENT_PX`], means one
//! of them slipped (the edges of a façade's repeated bays lock one bay over as well as
//! on the right one, with the same support), and the edge or hybrid pose is refused
//! (edges: no pose; hybrid: the points' pose). Assumed: the two do not slip the same way
//! at the same time, and a slip is sudden (a slow drift of either is followed, not
//! caught; the supervisor's GPS and IMU checks remain).
//!
//! Initialisation and re-initialisation are the points' in every mode: edges follow a
//! pose, they do not find one.

use nalgebra::Vector3;
use relais_camera_model::Camera;
use relais_edges::{EdgePose, EdgePoseError, EdgeTracker, ImageView, PointMatch, Wireframe};
pub use relais_edges::{TrackerConfig, WireframeError};
use relais_pose_oi::Pose;

/// Largest rise of the RMS difference of the points' projections between an edge pose
/// and the points' own above its running level, px.
pub const MAX_DISAGREEMENT_PX: f64 = 3.0;
/// Largest first difference after a (re-)initialisation, px (a false acceptance is 5 px
/// off).
pub const MAX_INITIAL_DISAGREEMENT_PX: f64 = 5.0;
/// Weight of a new difference in its running level.
const DISAGREEMENT_RATE: f64 = 0.1;

/// Largest number of sites searched a frame.
pub const EDGE_SITES: usize = 2048;
/// Largest number of segments, faces and face vertices of the wireframe.
pub const EDGE_SEGMENTS: usize = 1024;
/// See [`EDGE_SEGMENTS`].
pub const EDGE_FACES: usize = 256;
/// See [`EDGE_SEGMENTS`].
pub const EDGE_VERTICES: usize = 2048;

type Wire = Wireframe<EDGE_SEGMENTS, EDGE_FACES, EDGE_VERTICES>;

/// What vision estimates the pose from while tracking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VisionMode {
    /// Tracked points (KLT, RANSAC + OI): the thesis's.
    #[default]
    Points,
    /// The model's edges (moving edges, robust point-to-line pose).
    Edges,
    /// Edges and tracked points in one estimation.
    Hybrid,
}

impl core::str::FromStr for VisionMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "points" => Ok(VisionMode::Points),
            "edges" => Ok(VisionMode::Edges),
            "hybrid" => Ok(VisionMode::Hybrid),
            other => Err(format!(
                "unknown vision mode {other:?} (points, edges or hybrid)"
            )),
        }
    }
}

/// Why the wireframe cannot be tracked.
#[derive(Debug, Clone, PartialEq)]
pub enum EdgeVisionError {
    /// The model has no wireframe segments.
    NoSegments,
    /// The wireframe does not fit the tracker, or a face is degenerate.
    Wireframe(WireframeError),
}

impl core::fmt::Display for EdgeVisionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EdgeVisionError::NoSegments => {
                write!(f, "the model has no wireframe segments to track edges on")
            }
            EdgeVisionError::Wireframe(e) => write!(f, "the model's wireframe: {e}"),
        }
    }
}

impl std::error::Error for EdgeVisionError {}

/// The edge tracker on the model's wireframe, with its buffers (allocated once).
#[derive(Debug, Clone)]
pub struct EdgeVision {
    mode: VisionMode,
    camera: Camera,
    wire: Box<Wire>,
    tracker: Box<EdgeTracker<EDGE_SITES, EDGE_SEGMENTS>>,
    half: Vec<u8>,
    points: Vec<PointMatch>,
    /// The running level of the edges' disagreement with the points, px.
    disagreement: Option<f64>,
}

/// Segment end points within this of each other are one wireframe vertex, m.
const MERGE_TOLERANCE_M: f64 = 1e-6;

impl EdgeVision {
    /// Edge vision in `mode` (not [`VisionMode::Points`]) on the wireframe `segments`
    /// (W, m) with the planar `faces` that hide them (polygons, W, m; none: every
    /// segment is taken as visible).
    ///
    /// # Errors
    /// [`EdgeVisionError`].
    pub fn new(
        mode: VisionMode,
        camera: Camera,
        segments: &[[[f64; 3]; 2]],
        faces: &[Vec<[f64; 3]>],
        config: TrackerConfig,
    ) -> Result<EdgeVision, EdgeVisionError> {
        if segments.is_empty() {
            return Err(EdgeVisionError::NoSegments);
        }
        let wire =
            Wire::from_segments(segments, faces.iter().map(Vec::as_slice), MERGE_TOLERANCE_M)
                .map_err(EdgeVisionError::Wireframe)?;
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        Ok(EdgeVision {
            mode,
            camera,
            wire: Box::new(wire),
            tracker: Box::new(EdgeTracker::new(config)),
            half: vec![0; (w / 2) * (h / 2)],
            points: Vec::with_capacity(EDGE_SITES / 2),
            disagreement: None,
        })
    }

    /// The RMS over `points` (model points, W m) of the distance between their
    /// projections by `a` and by `b`, px; `None` without a point both project.
    pub fn disagreement_px(
        &self,
        a: &Pose,
        b: &Pose,
        points: impl Iterator<Item = Vector3<f64>>,
    ) -> Option<f64> {
        let (mut sum, mut n) = (0.0, 0usize);
        for p in points {
            if let (Ok(pa), Ok(pb)) = (
                self.camera.project(&a.transform(&p)),
                self.camera.project(&b.transform(&p)),
            ) {
                sum += (pa - pb).norm_squared();
                n += 1;
            }
        }
        (n > 0).then(|| (sum / n as f64).sqrt())
    }

    /// The mode.
    pub fn mode(&self) -> VisionMode {
        self.mode
    }

    /// The share of the searched sites the last pose fits.
    pub fn support(&self) -> f64 {
        self.tracker.support()
    }

    /// Forgets the edges' contrasts and their disagreement with the points (vision was
    /// lost).
    pub fn reset(&mut self) {
        self.tracker.reset();
        self.disagreement = None;
    }

    /// Whether the edge pose `edge` is refused against the points' own pose `own`, their
    /// inliers `points` (W, m) projected by both ([`EdgeVision::disagreement_px`],
    /// [`EdgeVision::agrees`]); a refusal forgets the contrasts and the running level.
    pub fn refuses(
        &mut self,
        edge: &Pose,
        own: &Pose,
        points: impl Iterator<Item = Vector3<f64>>,
    ) -> bool {
        let refused = self
            .disagreement_px(edge, own, points)
            .is_some_and(|d| !self.agrees(d));
        if refused {
            self.reset();
        }
        refused
    }

    /// Whether an edge pose whose disagreement with the points' pose is `d` px (see
    /// [`EdgeVision::disagreement_px`]) is kept; its running level learns it when it is.
    pub fn agrees(&mut self, d: f64) -> bool {
        let ok = match self.disagreement {
            None => d <= MAX_INITIAL_DISAGREEMENT_PX,
            Some(level) => d <= level + MAX_DISAGREEMENT_PX,
        };
        if ok {
            self.disagreement = Some(
                self.disagreement
                    .map_or(d, |l| l + DISAGREEMENT_RATE * (d - l)),
            );
        }
        ok
    }

    /// The pose of `image` (grey, the camera's size) from `prior` (the last pose, or the
    /// IMU's prediction). In the hybrid, the edges' pose from `prior` (or, when the edges
    /// alone find none, `points_pose`: the points' own) is refined with `points` (model
    /// point W m, pixel) in the same estimation.
    ///
    /// # Errors
    /// [`EdgePoseError`]; `TooFewSites` also for an image of another size.
    pub fn track(
        &mut self,
        image: &[u8],
        prior: &Pose,
        points_pose: Option<&Pose>,
        points: impl Iterator<Item = (Vector3<f64>, [f32; 2])>,
    ) -> Result<EdgePose, EdgePoseError> {
        let (w, h) = (self.camera.width() as usize, self.camera.height() as usize);
        let view = ImageView::new(image, w, h, w).map_err(|_| EdgePoseError::TooFewSites)?;
        let edges =
            self.tracker
                .track_pyramid(&view, &self.camera, &self.wire, prior, &mut self.half);
        if self.mode != VisionMode::Hybrid {
            return edges;
        }
        let start = match (&edges, points_pose) {
            (Ok(e), _) => e.pose,
            (Err(_), Some(p)) => *p,
            (Err(e), None) => return Err(*e),
        };
        self.points.clear();
        self.points
            .extend(points.take(EDGE_SITES / 4).map(|(p, px)| PointMatch {
                model: [p.x, p.y, p.z],
                found: [f64::from(px[0]), f64::from(px[1])],
            }));
        self.tracker
            .track_hybrid(&view, &self.camera, &self.wire, &start, &self.points, None)
    }
}
