//! Model points from posed views (`relais model build`): SURF features of every view,
//! matched pair by pair along the epipolar lines the known poses give, chained into
//! tracks, triangulated, and kept only where every view agrees.
//!
//! Assumptions: the poses are accurate to about a pixel of epipolar error (laser- or
//! bundle-registered views, or a calibrated rig) and the views share a camera; a point's
//! look differs little between the views that see it (wide baselines lose matches, they
//! do not make wrong ones: the ratio test runs among the epipolar candidates only, so a
//! row of identical windows along an epipolar line is refused, not guessed).

use nalgebra::{Matrix3, Vector2, Vector3};
use relais_camera_model::Camera;
use relais_features::ImageView;
use relais_pose_oi::Pose;
use std::fmt;

use crate::surf_features::{distance2, view_features, Feature, FeatureConfig, NearestTwo};
use crate::triangulate::{triangulate, Ray, TriangulationCheck};

/// A view with its known pose.
#[derive(Debug, Clone, Copy)]
pub struct PosedView<'a> {
    /// The image (the camera's size).
    pub image: ImageView<'a, u8>,
    /// Its pose, world → camera.
    pub pose: Pose,
}

/// Settings of [`build_from_views`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildConfig {
    /// Features of each view.
    pub features: FeatureConfig,
    /// Lowe's ratio among the epipolar candidates (default 0.8).
    pub ratio: f32,
    /// Largest distance of a match to the epipolar line, pixels (default 2.5).
    pub epipolar_px: f64,
    /// The triangulated point's checks (reprojection in every view, ray angle).
    pub check: TriangulationCheck,
    /// Refine each match to sub-pixel by affine Lucas–Kanade before triangulating
    /// (default on).
    pub refine: bool,
}

impl Default for BuildConfig {
    fn default() -> Self {
        BuildConfig {
            features: FeatureConfig::default(),
            ratio: 0.8,
            epipolar_px: 2.5,
            check: TriangulationCheck::default(),
            refine: true,
        }
    }
}

/// A view's feature that a model point was triangulated from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index of the view.
    pub view: usize,
    /// The feature.
    pub feature: Feature,
}

/// A triangulated model point.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltPoint {
    /// Position, W m.
    pub p_w: Vector3<f64>,
    /// The views' features it was seen as (at least two views).
    pub observations: Vec<Observation>,
}

/// Why a model could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BuildError {
    /// Fewer than two views.
    TooFewViews,
    /// A view's image is not the camera's size.
    ImageSize {
        /// The view.
        view: usize,
    },
    /// The detector refused a view's image.
    Features {
        /// The view.
        view: usize,
    },
    /// One view and no face to put its features on.
    NoFaces,
    /// An invalid setting.
    InvalidConfig,
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::TooFewViews => write!(f, "two posed views at least are needed"),
            BuildError::ImageSize { view } => {
                write!(f, "view {view}: the image is not the camera's size")
            }
            BuildError::Features { view } => {
                write!(f, "view {view}: no features could be detected")
            }
            BuildError::NoFaces => write!(f, "one view needs the model's planar faces"),
            BuildError::InvalidConfig => write!(f, "invalid model-building settings"),
        }
    }
}

impl std::error::Error for BuildError {}

/// One view's features with their undistorted normalised coordinates.
struct Described {
    pose: Pose,
    features: Vec<Feature>,
    normalised: Vec<Option<Vector2<f64>>>,
}

/// Model points triangulated from two or more posed views of one camera.
///
/// # Errors
/// [`BuildError`] for fewer than two views, an image of the wrong size or invalid settings.
pub fn build_from_views(
    camera: &Camera,
    views: &[PosedView<'_>],
    config: &BuildConfig,
) -> Result<Vec<BuiltPoint>, BuildError> {
    if views.len() < 2 {
        return Err(BuildError::TooFewViews);
    }
    let valid = config.ratio > 0.0
        && config.ratio <= 1.0
        && config.epipolar_px > 0.0
        && config.check.max_reprojection_px > 0.0
        && config.check.min_ray_angle_deg >= 0.0;
    if !valid {
        return Err(BuildError::InvalidConfig);
    }
    let mut described = Vec::with_capacity(views.len());
    for (i, v) in views.iter().enumerate() {
        if v.image.width() != camera.width() as usize
            || v.image.height() != camera.height() as usize
        {
            return Err(BuildError::ImageSize { view: i });
        }
        let features = view_features(&v.image, &config.features)
            .map_err(|_| BuildError::Features { view: i })?;
        let normalised = features
            .iter()
            .map(|f| {
                camera
                    .undistort(&Vector2::new(f64::from(f.px[0]), f64::from(f.px[1])))
                    .ok()
            })
            .collect();
        described.push(Described {
            pose: v.pose,
            features,
            normalised,
        });
    }
    let mut tracks = Tracks::new(described.iter().map(|d| d.features.len()));
    let focal = 0.5 * (camera.intrinsics().fx + camera.intrinsics().fy);
    for a in 0..described.len() {
        for b in a + 1..described.len() {
            for (i, j) in match_pair(&described[a], &described[b], focal, config) {
                tracks.join((a, i), (b, j));
            }
        }
    }
    let groups = tracks.groups();
    let refined = if config.refine {
        refine_positions(camera, views, &described, &groups)
    } else {
        groups.iter().map(|g| vec![None; g.len()]).collect()
    };
    Ok(groups
        .iter()
        .zip(&refined)
        .filter_map(|(members, refined)| {
            point_of(camera, &described, members, refined, &config.check)
        })
        .collect())
}

/// Most pyramid levels of the refinement: the SURF match already puts the point within a
/// few pixels.
const REFINE_LEVELS: usize = 2;
/// Largest move of a refined position from the SURF keypoint, pixels: beyond it the
/// tracker followed something else and the keypoint is kept.
const REFINE_MAX_MOVE_PX: f32 = 2.0;

/// Sub-pixel positions of each track's features in its other views: the first member's
/// pixel followed into each other view by affine, gain/bias Lucas–Kanade started at the
/// SURF match (blob centres move with scale and foreshortening; the tracked pixel is the
/// image of the same surface point). `None` where the tracker did not confirm the match.
fn refine_positions(
    camera: &Camera,
    views: &[PosedView<'_>],
    described: &[Described],
    groups: &[Vec<(usize, usize)>],
) -> Vec<Vec<Option<Vector2<f64>>>> {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut out: Vec<Vec<Option<Vector2<f64>>>> =
        groups.iter().map(|g| vec![None; g.len()]).collect();
    let Ok(len) = relais_klt::PyramidBuffer::<Vec<f32>>::buffer_len(w, h, REFINE_LEVELS) else {
        return out;
    };
    let mut pyramids: Vec<relais_klt::PyramidBuffer<Vec<f32>>> = Vec::with_capacity(views.len());
    for v in views {
        let mut p = relais_klt::PyramidBuffer::new(vec![0.0; len]);
        if p.build(&v.image, REFINE_LEVELS).is_err() {
            return out;
        }
        pyramids.push(p);
    }
    let mut config = relais_klt::KltConfig::default();
    config.motion = relais_klt::Motion::Affine;
    config.photometric = true;
    config.consensus_retry = false;
    config.fb_threshold = Some(0.5);
    for a in 0..views.len() {
        for b in 0..views.len() {
            if a == b {
                continue;
            }
            // (group, member) of the features in view b of tracks whose first member is in a.
            let mut slots = Vec::new();
            let mut points = Vec::new();
            let mut hints = Vec::new();
            for (g, members) in groups.iter().enumerate() {
                if members[0].0 != a {
                    continue;
                }
                for (m, &(view, i)) in members.iter().enumerate().skip(1) {
                    if view == b {
                        slots.push((g, m));
                        points.push(described[a].features[members[0].1].px);
                        hints.push(described[b].features[i].px);
                    }
                }
            }
            let (Some(pa), Some(pb)) = (pyramids[a].pyramid(), pyramids[b].pyramid()) else {
                continue;
            };
            let mut tracked = vec![relais_klt::Track::default(); points.len()];
            if points.is_empty()
                || relais_klt::track(&pa, &pb, &points, Some(&hints), &config, &mut tracked)
                    .is_err()
            {
                continue;
            }
            for ((g, m), (t, hint)) in slots.into_iter().zip(tracked.iter().zip(&hints)) {
                let moved = (t.x - hint[0]).hypot(t.y - hint[1]);
                if t.status == relais_klt::Status::Tracked && moved <= REFINE_MAX_MOVE_PX {
                    out[g][m] = camera
                        .undistort(&Vector2::new(f64::from(t.x), f64::from(t.y)))
                        .ok();
                }
            }
        }
    }
    out
}

/// A planar face of the model: a polygon, W m (three vertices at least, in one plane).
pub type Face = [Vector3<f64>];

/// Largest angle between a face's normal and the ray that meets it, degrees: beyond it
/// the feature lies on a surface seen so obliquely that its depth is unreliable.
const MAX_INCIDENCE_DEG: f64 = 75.0;

/// Model points from one posed view and the model's planar faces (thesis §2.6): each
/// feature's ray meets the nearest face in front of the camera; the point is kept where
/// that face is seen at less than 75° of incidence. Assumes the faces are the surfaces the
/// features lie on (a wall's windows and ornaments within a few centimetres of its plane).
///
/// # Errors
/// [`BuildError`] for an image of the wrong size, no face, or invalid settings.
pub fn build_from_faces(
    camera: &Camera,
    view: &PosedView<'_>,
    faces: &[Vec<Vector3<f64>>],
    config: &BuildConfig,
) -> Result<Vec<BuiltPoint>, BuildError> {
    if faces.is_empty() {
        return Err(BuildError::NoFaces);
    }
    if view.image.width() != camera.width() as usize
        || view.image.height() != camera.height() as usize
    {
        return Err(BuildError::ImageSize { view: 0 });
    }
    let features = view_features(&view.image, &config.features)
        .map_err(|_| BuildError::Features { view: 0 })?;
    let centre = view.pose.camera_centre();
    let r_wc = view.pose.r_cw.inverse();
    Ok(features
        .iter()
        .filter_map(|f| {
            let n = camera
                .undistort(&Vector2::new(f64::from(f.px[0]), f64::from(f.px[1])))
                .ok()?;
            let dir = (r_wc * Vector3::new(n.x, n.y, 1.0)).normalize();
            let (p_w, _) = nearest_face_hit(&centre, &dir, faces)?;
            Some(BuiltPoint {
                p_w,
                observations: vec![Observation {
                    view: 0,
                    feature: *f,
                }],
            })
        })
        .collect())
}

/// The nearest point where the ray from `origin` along `dir` (unit) meets a face, if that
/// face is met at less than [`MAX_INCIDENCE_DEG`].
fn nearest_face_hit(
    origin: &Vector3<f64>,
    dir: &Vector3<f64>,
    faces: &[Vec<Vector3<f64>>],
) -> Option<(Vector3<f64>, usize)> {
    let mut best: Option<(f64, Vector3<f64>, f64, usize)> = None;
    for (index, face) in faces.iter().enumerate() {
        if face.len() < 3 {
            continue;
        }
        // Newell's normal: robust for any planar polygon.
        let mut normal = Vector3::zeros();
        for (i, a) in face.iter().enumerate() {
            let b = face[(i + 1) % face.len()];
            normal += a.cross(&b);
        }
        let Some(normal) = normal.try_normalize(1e-12) else {
            continue;
        };
        let denom = normal.dot(dir);
        if denom.abs() < 1e-9 {
            continue;
        }
        let t = normal.dot(&(face[0] - origin)) / denom;
        if !(t > 0.0) || best.is_some_and(|b| t >= b.0) {
            continue;
        }
        let hit = origin + dir * t;
        if inside_polygon(face, &normal, &hit) {
            best = Some((t, hit, denom.abs(), index));
        }
    }
    let (_, hit, cos, index) = best?;
    (cos >= MAX_INCIDENCE_DEG.to_radians().cos()).then_some((hit, index))
}

/// Where the rays of `pixels` in a view of `camera` at `pose` meet the nearest of `faces`
/// (W m, and the face's index), as [`build_from_faces`] places its points; `None` for a
/// pixel whose ray meets no face, or one seen at more than 75° of incidence.
pub fn points_on_faces(
    camera: &Camera,
    pose: &Pose,
    pixels: &[Vector2<f64>],
    faces: &[Vec<Vector3<f64>>],
) -> Vec<Option<(Vector3<f64>, usize)>> {
    let centre = pose.camera_centre();
    let r_wc = pose.r_cw.inverse();
    pixels
        .iter()
        .map(|px| {
            let n = camera.undistort(px).ok()?;
            let dir = (r_wc * Vector3::new(n.x, n.y, 1.0)).normalize();
            nearest_face_hit(&centre, &dir, faces)
        })
        .collect()
}

/// Whether `p` (on the polygon's plane) lies inside it: the winding of `p` around the
/// polygon's vertices projected along `normal`.
fn inside_polygon(face: &[Vector3<f64>], normal: &Vector3<f64>, p: &Vector3<f64>) -> bool {
    let mut angle = 0.0;
    for (i, a) in face.iter().enumerate() {
        let (u, v) = (a - p, face[(i + 1) % face.len()] - p);
        angle += u.cross(&v).dot(normal).atan2(u.dot(&v));
    }
    angle.abs() > core::f64::consts::PI
}

/// The essential matrix E with x_bᵀ E x_a = 0 for normalised coordinates of views a, b.
fn essential(a: &Pose, b: &Pose) -> Matrix3<f64> {
    let r_ab = b.r_cw * a.r_cw.inverse();
    let t_ab = b.t_cw - r_ab * a.t_cw;
    t_ab.cross_matrix() * r_ab.matrix()
}

/// Distance of `x` (normalised) to the epipolar line `l`, in normalised units.
fn line_distance(l: &Vector3<f64>, x: &Vector2<f64>) -> f64 {
    (l.x * x.x + l.y * x.y + l.z).abs() / l.x.hypot(l.y)
}

/// For each feature of `a`, the nearest and second-nearest descriptors among the features
/// of `b` near its epipolar line: `(j, best², second²)`.
fn nearest_on_lines(
    a: &Described,
    b: &Described,
    e: &Matrix3<f64>,
    tolerance: f64,
) -> Vec<Option<NearestTwo>> {
    a.features
        .iter()
        .zip(&a.normalised)
        .map(|(fa, xa)| {
            let xa = (*xa)?;
            let l = e * Vector3::new(xa.x, xa.y, 1.0);
            if !(l.x.hypot(l.y) > 0.0) {
                return None;
            }
            let mut near = NearestTwo::default();
            for (j, (fb, xb)) in b.features.iter().zip(&b.normalised).enumerate() {
                if fb.dark_blob != fa.dark_blob {
                    continue;
                }
                let Some(xb) = xb else { continue };
                if line_distance(&l, xb) > tolerance {
                    continue;
                }
                near.offer(j, distance2(&fa.descriptor, &fb.descriptor));
            }
            Some(near)
        })
        .collect()
}

/// Mutual nearest neighbours of views a and b along the epipolar lines, passing the ratio
/// test both ways.
fn match_pair(
    a: &Described,
    b: &Described,
    focal: f64,
    config: &BuildConfig,
) -> Vec<(usize, usize)> {
    let tolerance = config.epipolar_px / focal;
    let e_ab = essential(&a.pose, &b.pose);
    let forward = nearest_on_lines(a, b, &e_ab, tolerance);
    let backward = nearest_on_lines(b, a, &e_ab.transpose(), tolerance);
    forward
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let (j, _) = m.as_ref()?.passing(config.ratio)?;
            let (back, _) = backward.get(j)?.as_ref()?.passing(config.ratio)?;
            (back == i).then_some((i, j))
        })
        .collect()
}

/// The point of a track, if its views agree; `None` when a view holds two of its features
/// (an ambiguous chain) or the triangulation fails its checks.
fn point_of(
    camera: &Camera,
    described: &[Described],
    members: &[(usize, usize)],
    refined: &[Option<Vector2<f64>>],
    check: &TriangulationCheck,
) -> Option<BuiltPoint> {
    let mut views: Vec<usize> = members.iter().map(|m| m.0).collect();
    views.sort_unstable();
    if views.windows(2).any(|w| w[0] == w[1]) {
        return None;
    }
    let rays: Vec<Ray> = members
        .iter()
        .zip(refined)
        .map(|(&(v, i), r)| {
            Some(Ray {
                pose: described[v].pose,
                normalised: r.or(described[v].normalised[i])?,
            })
        })
        .collect::<Option<_>>()?;
    let p_w = triangulate(&rays)?;
    if !check.accepts(camera, &rays, &p_w) {
        return None;
    }
    let observations = members
        .iter()
        .map(|&(view, i)| Observation {
            view,
            feature: described[view].features[i],
        })
        .collect();
    Some(BuiltPoint { p_w, observations })
}

/// Features of all views joined into tracks (union–find over (view, feature)).
struct Tracks {
    offsets: Vec<usize>,
    parent: Vec<usize>,
}

impl Tracks {
    fn new(lengths: impl Iterator<Item = usize>) -> Tracks {
        let mut offsets = vec![0];
        for n in lengths {
            offsets.push(offsets.last().copied().unwrap_or(0) + n);
        }
        let total = offsets.last().copied().unwrap_or(0);
        Tracks {
            offsets,
            parent: (0..total).collect(),
        }
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn join(&mut self, a: (usize, usize), b: (usize, usize)) {
        let (ra, rb) = (
            self.root(self.offsets[a.0] + a.1),
            self.root(self.offsets[b.0] + b.1),
        );
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb);
        }
    }

    /// Groups of two members or more, each as (view, feature) pairs, in order of their
    /// first member.
    fn groups(&mut self) -> Vec<Vec<(usize, usize)>> {
        let total = self.parent.len();
        let mut by_root: std::collections::BTreeMap<usize, Vec<(usize, usize)>> =
            std::collections::BTreeMap::new();
        for node in 0..total {
            let r = self.root(node);
            let view = self.offsets.partition_point(|&o| o <= node) - 1;
            by_root
                .entry(r)
                .or_default()
                .push((view, node - self.offsets[view]));
        }
        by_root.into_values().filter(|g| g.len() >= 2).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_chain_matches_and_keep_their_views() {
        let mut t = Tracks::new([3, 2, 4].into_iter());
        t.join((0, 1), (1, 0));
        t.join((1, 0), (2, 3));
        t.join((0, 2), (2, 0));
        let groups = t.groups();
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0], vec![(0, 1), (1, 0), (2, 3)]);
        assert_eq!(groups[1], vec![(0, 2), (2, 0)]);
    }

    #[test]
    fn the_epipolar_line_holds_the_other_view_of_a_point() {
        use nalgebra::Rotation3;
        let a = Pose::new(Rotation3::identity(), Vector3::zeros());
        let b = Pose::new(
            Rotation3::from_euler_angles(0.05, -0.2, 0.01),
            Vector3::new(-1.0, 0.1, 0.2),
        );
        let x_w = Vector3::new(0.4, -0.3, 6.0);
        let (ca, cb) = (a.transform(&x_w), b.transform(&x_w));
        let xa = Vector2::new(ca.x / ca.z, ca.y / ca.z);
        let xb = Vector2::new(cb.x / cb.z, cb.y / cb.z);
        let l = essential(&a, &b) * Vector3::new(xa.x, xa.y, 1.0);
        assert!(line_distance(&l, &xb) < 1e-12);
        assert!(line_distance(&l, &(xb + Vector2::new(0.0, 0.01))) > 1e-3);
    }

    #[test]
    fn a_ray_meets_the_nearest_face_in_front_and_not_a_grazing_one() {
        let square = |x: f64| {
            vec![
                Vector3::new(x, -1.0, -1.0),
                Vector3::new(x, 1.0, -1.0),
                Vector3::new(x, 1.0, 1.0),
                Vector3::new(x, -1.0, 1.0),
            ]
        };
        let faces = vec![square(5.0), square(3.0), square(-2.0)];
        let origin = Vector3::zeros();
        let (hit, face) = nearest_face_hit(&origin, &Vector3::x(), &faces).unwrap();
        assert!((hit - Vector3::new(3.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(face, 1);
        // Outside every polygon.
        assert!(nearest_face_hit(
            &origin,
            &Vector3::new(1.0, 0.9, 0.0).normalize(),
            &faces[1..2]
        )
        .is_none());
        // 80° of incidence: refused.
        let grazing = Vector3::new(80f64.to_radians().cos(), 0.0, 80f64.to_radians().sin());
        let far = vec![vec![
            Vector3::new(1.0, -1.0, -100.0),
            Vector3::new(1.0, 1.0, -100.0),
            Vector3::new(1.0, 1.0, 100.0),
            Vector3::new(1.0, -1.0, 100.0),
        ]];
        assert!(nearest_face_hit(&origin, &grazing, &far).is_none());
        let steep = Vector3::new(60f64.to_radians().cos(), 0.0, 60f64.to_radians().sin());
        assert!(nearest_face_hit(&origin, &steep, &far).is_some());
    }

    #[test]
    fn one_view_is_refused() {
        let camera = Camera::ueye_ui_2220re();
        let pixels = vec![0u8; 768 * 576];
        let view = PosedView {
            image: ImageView::new(&pixels, 768, 576, 768).unwrap(),
            pose: Pose::new(nalgebra::Rotation3::identity(), Vector3::zeros()),
        };
        assert_eq!(
            build_from_views(&camera, &[view], &BuildConfig::default()),
            Err(BuildError::TooFewViews)
        );
        let small = vec![0u8; 100 * 100];
        let wrong = PosedView {
            image: ImageView::new(&small, 100, 100, 100).unwrap(),
            ..view
        };
        assert_eq!(
            build_from_views(&camera, &[view, wrong], &BuildConfig::default()),
            Err(BuildError::ImageSize { view: 1 })
        );
    }
}
