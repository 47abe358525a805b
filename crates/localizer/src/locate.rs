//! The pose of one image from scratch (`relais locate`): the image's SURF features matched
//! to the model's reference features, P3P + MSAC + OI, a guided second pass at the
//! projections of the first pose, and a pose given only when its support is conclusive.
//!
//! "Conclusive" is five tests, each a failure a wrong pose shows and a right one does not:
//! - enough inliers ([`LocateConfig::min_inliers`]): a random consensus of a dozen matches
//!   within a few pixels is all but impossible, a structured one (a repeated bay) is not,
//!   hence the next test;
//! - no runner-up: the matches left once the pose's inliers are removed must not hold a
//!   second, different pose with a comparable share ([`LocateConfig::max_runner_up`]): a
//!   façade of identical windows gives two poses a bay apart, and then the answer is none;
//! - spread: the inliers must cover a part of the image ([`LocateConfig::min_spread`]),
//!   not one patch whose look-alike may be anywhere and whose pose is ill-conditioned;
//! - accuracy: the inliers' reprojection RMS within [`LocateConfig::max_rms_px`];
//! - with a prior: the pose within three of the prior's σ (plus a degree / 10 cm).
//!
//! Assumptions: the model's features were taken from views whose scale and viewpoint
//! differ from the image's by less than SURF tolerates (about 2× in scale, 30–40° out of
//! plane); beyond that the answer is "no pose", not a wrong one.

use nalgebra::{Vector2, Vector3};
use relais_camera_model::Camera;
use relais_features::surf::Descriptor;
use relais_features::ImageView;
use relais_pose_oi::{solve_robust, Pose, RobustConfig, RobustSolution};
use relais_ransac::SplitMix64;
use std::fmt;

use crate::surf_features::{
    distance2, distance2_below, view_features, Feature, FeatureConfig, NearestTwo,
};

/// A reference feature of a model point (from one view it was seen in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFeature {
    /// Index of the model point.
    pub point: usize,
    /// SURF descriptor (the detector's orientation convention, see [`FeatureConfig`]).
    pub descriptor: Descriptor,
    /// Sign of the Laplacian.
    pub dark_blob: bool,
}

/// What an image is located against: model points (W, metres) and their features.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LocateModel {
    /// Model points, W m.
    pub points: Vec<Vector3<f64>>,
    /// Reference features, each naming its point.
    pub features: Vec<ModelFeature>,
}

/// A pose known beforehand with its uncertainty (the assistance pose, a previous frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// The pose, world → camera.
    pub pose: Pose,
    /// σ of the camera position, metres.
    pub sigma_m: f64,
    /// σ of the orientation, degrees.
    pub sigma_deg: f64,
}

/// Settings of [`Locator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocateConfig {
    /// Features of the image (default: [`FeatureConfig::default`] with at most 1200, the
    /// strongest; the time of description and matching grows with the count,
    /// docs/benchmarks.md).
    pub features: FeatureConfig,
    /// Lowe's ratio between the nearest and the second-nearest model point (default 0.8).
    pub ratio: f32,
    /// RANSAC inlier threshold, pixels (default 4).
    pub ransac_px: f64,
    /// RANSAC confidence (default 0.999).
    pub confidence: f64,
    /// RANSAC iteration cap (default 5000).
    pub max_iterations: usize,
    /// Search radius of the guided pass around each model point's projection, pixels
    /// (default 6; 0 turns the pass off).
    pub guided_px: f64,
    /// Inliers a pose needs after the guided pass (default 15).
    pub min_inliers: usize,
    /// Inliers the first pass (descriptor matches alone) needs (default 12).
    pub min_first_inliers: usize,
    /// Share of the first pass's inliers the final pose must still explain (default 0.8).
    pub min_evidence_kept: f64,
    /// Smallest share of the model points the pose puts in the image that must be inliers
    /// (default 0.12). A pose resting on a handful of the points it predicts visible is
    /// more likely a mix of right and wrong matches than a right pose; the default is the
    /// one measured case, not a derived bound (docs/benchmarks.md).
    pub min_support_share: f64,
    /// Largest ratio of a different runner-up pose's inliers to the pose's (default 0.4).
    pub max_runner_up: f64,
    /// Smallest extent of the inliers, as the square root of their bounding box's share
    /// of the image area (default 0.15: a box of 15 % × 15 % of the image).
    pub min_spread: f64,
    /// Largest reprojection RMS over the inliers, pixels (default 3, three quarters of the
    /// default RANSAC threshold: a loose check, the residuals of inliers accepted at 4 px
    /// stay below it unless they crowd the threshold).
    pub max_rms_px: f64,
    /// Seed of the RANSAC samples.
    pub seed: u64,
}

impl Default for LocateConfig {
    fn default() -> Self {
        LocateConfig {
            features: FeatureConfig {
                max_features: 1200,
                ..FeatureConfig::default()
            },
            ratio: 0.8,
            ransac_px: 4.0,
            confidence: 0.999,
            max_iterations: 5000,
            guided_px: 6.0,
            min_inliers: 15,
            min_first_inliers: 12,
            min_evidence_kept: 0.8,
            min_support_share: 0.12,
            max_runner_up: 0.4,
            min_spread: 0.15,
            max_rms_px: 3.0,
            seed: 0x10CA7E,
        }
    }
}

/// A located image.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// The pose, world → camera.
    pub pose: Pose,
    /// The inliers: model point and pixel.
    pub inliers: Vec<(usize, Vector2<f64>)>,
    /// Descriptor matches the first pass found.
    pub matches: usize,
    /// Inliers of the best different pose among the descriptor matches the pose does not
    /// explain (compare with the first pass's inliers, not [`Located::inliers`]).
    pub runner_up: usize,
    /// Inliers of the first pass, among the descriptor matches alone.
    pub first_inliers: usize,
    /// Square root of the inliers' bounding-box share of the image.
    pub spread: f64,
    /// Reprojection RMS over the inliers, pixels.
    pub rms_px: f64,
    /// RANSAC iterations of the first pass.
    pub iterations: usize,
}

/// Why no pose was given.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum NoPose {
    /// Too few descriptor matches to try.
    TooFewMatches {
        /// Matches found.
        matches: usize,
        /// Needed.
        needed: usize,
    },
    /// No pose gathered enough inliers.
    TooFewInliers {
        /// The best pose's inliers.
        inliers: usize,
        /// Needed.
        needed: usize,
    },
    /// A second, different pose has comparable support (a repeated structure).
    Ambiguous {
        /// The best pose's inliers.
        inliers: usize,
        /// The runner-up's.
        runner_up: usize,
    },
    /// The guided pass's pose no longer explains the descriptor matches it grew from.
    Drifted {
        /// First-pass inliers the final pose explains.
        kept: usize,
        /// First-pass inliers.
        evidence: usize,
    },
    /// The inliers lie in too small a part of the image.
    Clustered {
        /// Their spread.
        spread: f64,
        /// Needed.
        needed: f64,
    },
    /// The pose's inliers are too small a share of the model points it puts in view.
    WeakSupport {
        /// Inliers.
        inliers: usize,
        /// Model points in view.
        visible: usize,
    },
    /// The inliers' reprojection error is too large.
    Inaccurate {
        /// RMS, pixels.
        rms_px: f64,
    },
    /// The located pose did not find the tracker's own points again (a locator over
    /// other points than the tracker's, [`crate::VisionModel::shared_points`]).
    NotConfirmed {
        /// Tracker points confirmed around their projections.
        confirmed: usize,
    },
    /// The pose is outside the prior's bounds.
    OutsidePrior {
        /// Position difference, metres.
        position_m: f64,
        /// Orientation difference, degrees.
        rotation_deg: f64,
    },
}

impl fmt::Display for NoPose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoPose::TooFewMatches { matches, needed } => {
                write!(f, "{matches} descriptor matches with the model, {needed} needed")
            }
            NoPose::TooFewInliers { inliers, needed } => {
                write!(f, "the best pose has {inliers} inliers, {needed} needed")
            }
            NoPose::Ambiguous { inliers, runner_up } => write!(
                f,
                "ambiguous: a different pose has {runner_up} inliers against the best's {inliers} \
                 (a repeated structure?)"
            ),
            NoPose::Drifted { kept, evidence } => write!(
                f,
                "the refined pose explains {kept} of the {evidence} descriptor matches it grew from"
            ),
            NoPose::Clustered { spread, needed } => write!(
                f,
                "the inliers cover too little of the image (spread {spread:.3}, {needed:.3} needed)"
            ),
            NoPose::WeakSupport { inliers, visible } => write!(
                f,
                "weak support: {inliers} inliers among the {visible} model points the pose puts in view"
            ),
            NoPose::NotConfirmed { confirmed } => write!(
                f,
                "the located pose confirms only {confirmed} of the tracked model's points"
            ),
            NoPose::Inaccurate { rms_px } => {
                write!(f, "the inliers' reprojection RMS is {rms_px:.2} px")
            }
            NoPose::OutsidePrior {
                position_m,
                rotation_deg,
            } => write!(
                f,
                "the pose is {position_m:.2} m and {rotation_deg:.1}° from the prior, beyond its bounds"
            ),
        }
    }
}

/// Why [`Locator::locate`] gave no pose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum LocateError {
    /// The image is not the camera's size.
    ImageSize {
        /// Its width and height.
        got: [usize; 2],
        /// The camera's.
        expected: [u32; 2],
    },
    /// The model has no point with a reference feature.
    EmptyModel,
    /// A feature names a point the model does not have, or a point is not finite.
    InvalidModel {
        /// The feature or point.
        index: usize,
    },
    /// An invalid setting.
    InvalidConfig,
    /// A prior σ that is negative or not finite, or a non-finite prior pose.
    InvalidPrior,
    /// The image could be read but holds no conclusive pose.
    NoPose(NoPose),
}

impl fmt::Display for LocateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LocateError::ImageSize { got, expected } => write!(
                f,
                "the image is {} × {}, the camera {} × {}",
                got[0], got[1], expected[0], expected[1]
            ),
            LocateError::EmptyModel => write!(f, "the model has no point with a reference feature"),
            LocateError::InvalidModel { index } => {
                write!(f, "model entry {index} is not finite or names no point")
            }
            LocateError::InvalidConfig => write!(f, "invalid localisation settings"),
            LocateError::InvalidPrior => write!(f, "the prior's pose or σ is not valid"),
            LocateError::NoPose(why) => write!(f, "no pose: {why}"),
        }
    }
}

impl std::error::Error for LocateError {}

/// Inliers as (model point, pixel, SURF scale of the image feature).
type Inliers = Vec<(usize, Vector2<f64>, f32)>;

/// σ of a feature's position per unit of SURF scale, pixels ([`Locator::refine_weighted`];
/// only the ratios between features matter to the estimate, and Huber's bound below).
const SIGMA_PER_SCALE: f64 = 0.5;
/// Huber's bound on a normalised residual.
const HUBER: f64 = 2.0;
/// Gauss–Newton steps of the weighted refinement.
const REFINE_ITERATIONS: usize = 5;

/// Guided passes at most.
const GUIDED_ROUNDS: usize = 3;

/// A 2D/3D correspondence candidate: query feature, model point, squared distance.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    feature: usize,
    point: usize,
    distance2: f32,
}

/// Single-image localisation against one model.
#[derive(Debug, Clone)]
pub struct Locator {
    camera: Camera,
    model: LocateModel,
    config: LocateConfig,
    /// The model's features split by the sign of their Laplacian (bright blobs, dark
    /// blobs), as (point, descriptor): features of different signs never match.
    by_sign: [Vec<(usize, Descriptor)>; 2],
}

impl Locator {
    /// A locator for `camera` and `model`.
    ///
    /// # Errors
    /// [`LocateError::EmptyModel`], [`LocateError::InvalidModel`],
    /// [`LocateError::InvalidConfig`].
    pub fn new(
        camera: Camera,
        model: LocateModel,
        config: LocateConfig,
    ) -> Result<Locator, LocateError> {
        if model.features.is_empty() {
            return Err(LocateError::EmptyModel);
        }
        if let Some(i) = model
            .points
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(LocateError::InvalidModel { index: i });
        }
        if let Some(i) = model.features.iter().position(|f| {
            f.point >= model.points.len() || !f.descriptor.0.iter().all(|v| v.is_finite())
        }) {
            return Err(LocateError::InvalidModel { index: i });
        }
        let c = &config;
        let valid = c.ratio > 0.0
            && c.ratio <= 1.0
            && c.ransac_px > 0.0
            && c.confidence > 0.0
            && c.confidence < 1.0
            && c.max_iterations > 0
            && c.guided_px >= 0.0
            && c.min_inliers >= 6
            && c.min_first_inliers >= 6
            && (0.0..=1.0).contains(&c.min_evidence_kept)
            && (0.0..=1.0).contains(&c.max_runner_up)
            && (0.0..=1.0).contains(&c.min_support_share)
            && (0.0..=1.0).contains(&c.min_spread)
            && c.max_rms_px > 0.0;
        if !valid {
            return Err(LocateError::InvalidConfig);
        }
        let mut by_sign: [Vec<(usize, Descriptor)>; 2] = [Vec::new(), Vec::new()];
        for f in &model.features {
            by_sign[usize::from(f.dark_blob)].push((f.point, f.descriptor));
        }
        Ok(Locator {
            camera,
            model,
            config,
            by_sign,
        })
    }

    /// The settings.
    pub fn config(&self) -> &LocateConfig {
        &self.config
    }

    /// The model located against.
    pub fn model(&self) -> &LocateModel {
        &self.model
    }

    /// The pose of `image`, from scratch or, with `prior`, among the model points the prior
    /// predicts near each feature.
    ///
    /// # Errors
    /// [`LocateError::NoPose`] with the reason when the support is not conclusive; the
    /// other variants for bad input.
    pub fn locate(
        &self,
        image: &ImageView<'_, u8>,
        prior: Option<&Prior>,
    ) -> Result<Located, LocateError> {
        let expected = [self.camera.width(), self.camera.height()];
        if image.width() != expected[0] as usize || image.height() != expected[1] as usize {
            return Err(LocateError::ImageSize {
                got: [image.width(), image.height()],
                expected,
            });
        }
        if let Some(p) = prior {
            let ok = p.sigma_m >= 0.0
                && p.sigma_deg >= 0.0
                && p.sigma_m.is_finite()
                && p.sigma_deg.is_finite()
                && p.pose
                    .t_cw
                    .iter()
                    .chain(p.pose.r_cw.matrix().iter())
                    .all(|v| v.is_finite());
            if !ok {
                return Err(LocateError::InvalidPrior);
            }
        }
        let features = view_features(image, &self.config.features).unwrap_or_default();
        let no_pose = LocateError::NoPose;
        let candidates = self.match_features(&features, prior);
        let needed = self.config.min_inliers;
        if candidates.len() < needed {
            return Err(no_pose(NoPose::TooFewMatches {
                matches: candidates.len(),
                needed,
            }));
        }
        let mut rng = SplitMix64::new(self.config.seed);
        let Some((first, mask)) = self.ransac(&features, &candidates, &mut rng) else {
            return Err(no_pose(NoPose::TooFewInliers { inliers: 0, needed }));
        };
        if first.inlier_count < self.config.min_first_inliers {
            return Err(no_pose(NoPose::TooFewInliers {
                inliers: first.inlier_count,
                needed: self.config.min_first_inliers,
            }));
        }
        let evidence: Vec<Candidate> = candidates
            .iter()
            .zip(&mask)
            .filter(|(_, m)| **m)
            .map(|(c, _)| *c)
            .collect();
        let mut solution = first;
        let mut inliers = inlier_pairs(&features, &candidates, &mask);
        // The guided pass, repeated from its own pose while it gains inliers.
        for _ in 0..GUIDED_ROUNDS {
            match self.guided(&features, &solution.pose, &mut rng) {
                Some(g) if g.0.inlier_count > solution.inlier_count => (solution, inliers) = g,
                _ => break,
            }
        }
        // The pose must still explain the descriptor evidence it grew from: a guided pass
        // that slid into another basin leaves the first inliers behind.
        let kept = self.explained(&features, &evidence, &solution.pose, self.config.ransac_px);
        if (kept as f64) < self.config.min_evidence_kept * evidence.len() as f64 {
            return Err(no_pose(NoPose::Drifted {
                kept,
                evidence: evidence.len(),
            }));
        }
        let solution = self.refine_weighted(solution, &inliers);
        self.judge(
            &features,
            &candidates,
            (&first, solution),
            inliers,
            prior,
            &mut rng,
        )
    }

    /// One-to-one matches of the image's features with model points: Lowe's ratio between
    /// the nearest and second-nearest point (a point's several reference features count as
    /// one), then for each point the nearest feature only.
    fn match_features(&self, features: &[Feature], prior: Option<&Prior>) -> Vec<Candidate> {
        let allowed = prior.map(|p| self.prior_window(p));
        let ratio2 = self.config.ratio * self.config.ratio;
        let mut best_for_point: Vec<Option<Candidate>> = vec![None; self.model.points.len()];
        for (q, f) in features.iter().enumerate() {
            let (mut best, mut best_d, mut second) = (usize::MAX, f32::INFINITY, f32::INFINITY);
            for (point, descriptor) in &self.by_sign[usize::from(f.dark_blob)] {
                let point = *point;
                if let Some((proj, radius)) = &allowed {
                    let Some(p) = proj[point] else { continue };
                    let d = (p - Vector2::new(f64::from(f.px[0]), f64::from(f.px[1]))).norm();
                    if d > *radius {
                        continue;
                    }
                }
                // Only distances below the second-nearest matter.
                let Some(d) = distance2_below(&f.descriptor, descriptor, second) else {
                    continue;
                };
                if d < best_d {
                    if point != best {
                        second = best_d;
                    }
                    best_d = d;
                    best = point;
                } else if d < second && point != best {
                    second = d;
                }
            }
            if best == usize::MAX || !(best_d < ratio2 * second) {
                continue;
            }
            let slot = &mut best_for_point[best];
            if slot.is_none_or(|c| best_d < c.distance2) {
                *slot = Some(Candidate {
                    feature: q,
                    point: best,
                    distance2: best_d,
                });
            }
        }
        best_for_point.into_iter().flatten().collect()
    }

    /// The model points' projections by the prior and the search radius around them.
    fn prior_window(&self, prior: &Prior) -> (Vec<Option<Vector2<f64>>>, f64) {
        let k = self.camera.intrinsics();
        let focal = 0.5 * (k.fx + k.fy);
        let proj: Vec<Option<Vector2<f64>>> = self
            .model
            .points
            .iter()
            .map(|p| {
                let c = prior.pose.transform(p);
                (c.z > 0.0).then(|| self.camera.project(&c).ok()).flatten()
            })
            .collect();
        // Depth of the nearest model point in front: the translation's worst case.
        let depth = self
            .model
            .points
            .iter()
            .map(|p| prior.pose.transform(p).z)
            .filter(|z| *z > 0.0)
            .fold(f64::INFINITY, f64::min)
            .max(1e-3);
        let radius = 3.0 * focal * (prior.sigma_deg.to_radians() + prior.sigma_m / depth) + 10.0;
        (proj, radius)
    }

    /// P3P + MSAC + OI on the candidates; the solution and its inlier mask.
    fn ransac(
        &self,
        features: &[Feature],
        candidates: &[Candidate],
        rng: &mut SplitMix64,
    ) -> Option<(RobustSolution, Vec<bool>)> {
        self.ransac_capped(features, candidates, self.config.max_iterations, rng)
    }

    fn ransac_capped(
        &self,
        features: &[Feature],
        candidates: &[Candidate],
        max_iterations: usize,
        rng: &mut SplitMix64,
    ) -> Option<(RobustSolution, Vec<bool>)> {
        if candidates.len() < 4 {
            return None;
        }
        let points: Vec<Vector3<f64>> = candidates
            .iter()
            .map(|c| self.model.points[c.point])
            .collect();
        let pixels: Vec<Vector2<f64>> = candidates
            .iter()
            .map(|c| pixel(&features[c.feature]))
            .collect();
        let mut scratch = vec![Vector2::zeros(); points.len()];
        let mut mask = vec![false; points.len()];
        let mut config = RobustConfig::default()
            .with_threshold_px(self.config.ransac_px)
            .with_max_iterations(max_iterations.max(1));
        config.confidence = self.config.confidence;
        let solution = solve_robust(
            &self.camera,
            &points,
            &pixels,
            &config,
            rng,
            &mut scratch,
            &mut mask,
        )
        .ok()
        .flatten()?;
        Some((solution, mask))
    }

    /// The guided pass: each model point projected by `pose` takes the image feature
    /// nearest in descriptor among those within [`LocateConfig::guided_px`] (ratio test
    /// among them), then the pose is solved again.
    fn guided(
        &self,
        features: &[Feature],
        pose: &Pose,
        rng: &mut SplitMix64,
    ) -> Option<(RobustSolution, Inliers)> {
        let radius = self.config.guided_px;
        if !(radius > 0.0) {
            return None;
        }
        let grid = FeatureGrid::new(features, self.camera.width(), self.camera.height(), radius);
        let mut best_for_point: Vec<Option<Candidate>> = vec![None; self.model.points.len()];
        for m in &self.model.features {
            let c = pose.transform(&self.model.points[m.point]);
            if !(c.z > 0.0) {
                continue;
            }
            let Ok(p) = self.camera.project(&c) else {
                continue;
            };
            let mut near = NearestTwo::default();
            for q in grid.near(&p) {
                let f = &features[q];
                if f.dark_blob == m.dark_blob && (pixel(f) - p).norm() <= radius {
                    near.offer(q, distance2(&f.descriptor, &m.descriptor));
                }
            }
            let Some((best, best_d)) = near.passing(self.config.ratio) else {
                continue;
            };
            let slot = &mut best_for_point[m.point];
            if slot.is_none_or(|c| best_d < c.distance2) {
                *slot = Some(Candidate {
                    feature: best,
                    point: m.point,
                    distance2: best_d,
                });
            }
        }
        let candidates = one_feature_one_point(best_for_point.into_iter().flatten().collect());
        let (solution, mask) = self.ransac(features, &candidates, rng)?;
        let inliers = inlier_pairs(features, &candidates, &mask);
        Some((solution, inliers))
    }

    /// The five tests of conclusive support (module documentation).
    #[allow(clippy::too_many_arguments)]
    fn judge(
        &self,
        features: &[Feature],
        candidates: &[Candidate],
        (first, solution): (&RobustSolution, RobustSolution),
        inliers: Inliers,
        prior: Option<&Prior>,
        rng: &mut SplitMix64,
    ) -> Result<Located, LocateError> {
        let no_pose = LocateError::NoPose;
        let needed = self.config.min_inliers;
        if inliers.len() < needed {
            return Err(no_pose(NoPose::TooFewInliers {
                inliers: inliers.len(),
                needed,
            }));
        }
        let pose = solution.pose;
        let visible = self.visible(&pose);
        let share = inliers.len() as f64 / visible.max(1) as f64;
        if share < self.config.min_support_share {
            return Err(no_pose(NoPose::WeakSupport {
                inliers: inliers.len(),
                visible,
            }));
        }
        // Like with like: the runner-up's support among the descriptor matches against the
        // first pass's.
        let runner_up = self.runner_up(features, candidates, &pose, first.inlier_count, rng);
        if runner_up as f64 > self.config.max_runner_up * first.inlier_count as f64 {
            return Err(no_pose(NoPose::Ambiguous {
                inliers: first.inlier_count,
                runner_up,
            }));
        }
        let spread = spread(&inliers, self.camera.width(), self.camera.height());
        if spread < self.config.min_spread {
            return Err(no_pose(NoPose::Clustered {
                spread,
                needed: self.config.min_spread,
            }));
        }
        let rms_px = solution.reprojection.rms_px;
        if !(rms_px <= self.config.max_rms_px) {
            return Err(no_pose(NoPose::Inaccurate { rms_px }));
        }
        if let Some(p) = prior {
            let position_m = (pose.camera_centre() - p.pose.camera_centre()).norm();
            let rotation_deg = rotation_between_deg(&pose, &p.pose);
            if position_m > 3.0 * p.sigma_m + 0.1 || rotation_deg > 3.0 * p.sigma_deg + 1.0 {
                return Err(no_pose(NoPose::OutsidePrior {
                    position_m,
                    rotation_deg,
                }));
            }
        }
        Ok(Located {
            pose,
            inliers: inliers.iter().map(|(i, p, _)| (*i, *p)).collect(),
            matches: candidates.len(),
            runner_up,
            spread,
            rms_px,
            iterations: first.ransac_iterations,
            first_inliers: first.inlier_count,
        })
    }

    /// The pose refined by Gauss–Newton on the inliers' pixel errors, each weighted by the
    /// precision of its feature (σ ∝ the SURF scale: the detector samples octave o every
    /// 2^o pixels and a blob's centre moves with the view more the larger it is), with
    /// Huber's weights against the last outliers. The RMS reported stays unweighted.
    fn refine_weighted(&self, solution: RobustSolution, inliers: &Inliers) -> RobustSolution {
        use nalgebra::{Matrix6, Rotation3, Vector6};
        let sigma = |scale: f32| f64::from(scale).max(1.0) * SIGMA_PER_SCALE;
        let mut pose = solution.pose;
        for _ in 0..REFINE_ITERATIONS {
            let (mut h, mut g) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
            for (i, px, scale) in inliers {
                let c = pose.transform(&self.model.points[*i]);
                let Ok((q, j)) = self.camera.project_with_jacobian(&c) else {
                    continue;
                };
                let s = sigma(*scale);
                let r = (q - px) / s;
                let huber = if r.norm() <= HUBER {
                    1.0
                } else {
                    HUBER / r.norm()
                };
                // Left perturbation: c' = exp(ω) c + δt.
                let mut jac = nalgebra::SMatrix::<f64, 2, 6>::zeros();
                jac.fixed_view_mut::<2, 3>(0, 0)
                    .copy_from(&(-(j * c.cross_matrix()) / s));
                jac.fixed_view_mut::<2, 3>(0, 3).copy_from(&(j / s));
                h += jac.transpose() * jac * huber;
                g += jac.transpose() * r * huber;
            }
            let Some(step) = h.try_inverse().map(|hi| -(hi * g)) else {
                break;
            };
            if !step.iter().all(|v| v.is_finite()) {
                break;
            }
            let w = Rotation3::new(Vector3::new(step[0], step[1], step[2]));
            pose = Pose::new(
                w * pose.r_cw,
                w * pose.t_cw + Vector3::new(step[3], step[4], step[5]),
            );
            if step.norm() < 1e-10 {
                break;
            }
        }
        let sse: f64 = inliers
            .iter()
            .filter_map(|(i, px, _)| {
                let q = self
                    .camera
                    .project(&pose.transform(&self.model.points[*i]))
                    .ok()?;
                Some((q - px).norm_squared())
            })
            .sum();
        let rms = (sse / inliers.len().max(1) as f64).sqrt();
        if !(rms.is_finite() && rms <= 1.5 * solution.reprojection.rms_px) {
            return solution;
        }
        let mut refined = solution;
        refined.pose = pose;
        refined.reprojection.rms_px = rms;
        refined
    }

    /// Model points in front of the camera at `pose` that project inside the image.
    fn visible(&self, pose: &Pose) -> usize {
        self.model
            .points
            .iter()
            .filter(|p| {
                let c = pose.transform(p);
                c.z > 0.0
                    && self
                        .camera
                        .project(&c)
                        .is_ok_and(|q| self.camera.contains(&q))
            })
            .count()
    }

    /// How many of `candidates` reproject within `threshold_px` under `pose`.
    fn explained(
        &self,
        features: &[Feature],
        candidates: &[Candidate],
        pose: &Pose,
        threshold_px: f64,
    ) -> usize {
        candidates
            .iter()
            .filter(|c| {
                let p = pose.transform(&self.model.points[c.point]);
                p.z > 0.0
                    && self
                        .camera
                        .project(&p)
                        .is_ok_and(|q| (q - pixel(&features[c.feature])).norm() <= threshold_px)
            })
            .count()
    }

    /// Inliers of the best pose among the candidates that `pose` does not explain, when
    /// that pose differs from `pose` (by more than 2° or 5 % of the scene's depth); 0
    /// otherwise.
    fn runner_up(
        &self,
        features: &[Feature],
        candidates: &[Candidate],
        pose: &Pose,
        inliers: usize,
        rng: &mut SplitMix64,
    ) -> usize {
        let threshold = 2.0 * self.config.ransac_px;
        let rest: Vec<Candidate> = candidates
            .iter()
            .copied()
            .filter(|c| self.explained(features, core::slice::from_ref(c), pose, threshold) == 0)
            .collect();
        // A competitor worth refusing for has more than `needed` inliers: the samples that
        // find such a consensus with the configured confidence, and no more.
        let needed = (self.config.max_runner_up * inliers as f64).floor() as usize + 1;
        if rest.len() < needed.max(4) {
            return 0;
        }
        let w = needed as f64 / rest.len() as f64;
        let samples = ((1.0 - self.config.confidence).ln() / (1.0 - w * w * w).ln()).ceil();
        let samples = if samples.is_finite() {
            samples as usize
        } else {
            self.config.max_iterations
        };
        let Some((other, _)) = self.ransac_capped(
            features,
            &rest,
            samples.min(self.config.max_iterations),
            rng,
        ) else {
            return 0;
        };
        let depth = self
            .model
            .points
            .iter()
            .map(|p| pose.transform(p).z)
            .filter(|z| *z > 0.0)
            .fold(0.0, f64::max)
            .max(1e-3);
        let moved = (other.pose.camera_centre() - pose.camera_centre()).norm();
        let same = rotation_between_deg(&other.pose, pose) < 2.0 && moved < 0.05 * depth;
        if same {
            0
        } else {
            other.inlier_count
        }
    }
}

/// Keeps, for each image feature, its best model point only.
fn one_feature_one_point(mut c: Vec<Candidate>) -> Vec<Candidate> {
    c.sort_by(|a, b| {
        a.feature
            .cmp(&b.feature)
            .then(a.distance2.total_cmp(&b.distance2))
    });
    c.dedup_by_key(|x| x.feature);
    c
}

fn pixel(f: &Feature) -> Vector2<f64> {
    Vector2::new(f64::from(f.px[0]), f64::from(f.px[1]))
}

fn inlier_pairs(features: &[Feature], candidates: &[Candidate], mask: &[bool]) -> Inliers {
    candidates
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .map(|(c, _)| {
            let f = &features[c.feature];
            (c.point, pixel(f), f.scale)
        })
        .collect()
}

/// Square root of the share of the image the inliers' bounding box covers (between their
/// 5th and 95th percentiles on each axis, so that one stray inlier does not make a spread).
fn spread(inliers: &[(usize, Vector2<f64>, f32)], width: u32, height: u32) -> f64 {
    if inliers.len() < 2 {
        return 0.0;
    }
    let extent = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let lo = v[(v.len() - 1) * 5 / 100];
        let hi = v[(v.len() - 1) * 95 / 100];
        hi - lo
    };
    let ex = extent(inliers.iter().map(|p| p.1.x).collect());
    let ey = extent(inliers.iter().map(|p| p.1.y).collect());
    (ex * ey / (f64::from(width) * f64::from(height)))
        .max(0.0)
        .sqrt()
}

/// The angle of the rotation between two poses' orientations, degrees.
pub fn rotation_between_deg(a: &Pose, b: &Pose) -> f64 {
    // atan2 of the sine and cosine parts: exact near 0°, where acos of the trace is not.
    let m = (a.r_cw.inverse() * b.r_cw).into_inner();
    let cos = 0.5 * (m.trace() - 1.0);
    let sin = 0.5
        * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        )
        .norm();
    sin.atan2(cos).to_degrees()
}

/// Image features bucketed in square cells for radius searches.
struct FeatureGrid {
    cell: f64,
    cols: usize,
    rows: usize,
    buckets: Vec<Vec<usize>>,
}

impl FeatureGrid {
    fn new(features: &[Feature], width: u32, height: u32, radius: f64) -> FeatureGrid {
        let cell = radius.max(1.0);
        let cols = (f64::from(width) / cell).ceil() as usize + 1;
        let rows = (f64::from(height) / cell).ceil() as usize + 1;
        let mut buckets = vec![Vec::new(); cols * rows];
        for (i, f) in features.iter().enumerate() {
            let (c, r) = (
                (f64::from(f.px[0]) / cell) as usize,
                (f64::from(f.px[1]) / cell) as usize,
            );
            if c < cols && r < rows {
                buckets[r * cols + c].push(i);
            }
        }
        FeatureGrid {
            cell,
            cols,
            rows,
            buckets,
        }
    }

    /// Features in the 3 × 3 cells around `p` (a superset of those within one cell size).
    fn near(&self, p: &Vector2<f64>) -> impl Iterator<Item = usize> + '_ {
        let (c, r) = (p.x / self.cell, p.y / self.cell);
        let ok = c.is_finite() && r.is_finite() && c > -1.0 && r > -1.0;
        let (c, r) = if ok {
            (c as isize, r as isize)
        } else {
            (-10, -10)
        };
        (-1..=1).flat_map(move |dr| {
            (-1..=1).flat_map(move |dc| {
                let (cc, rr) = (c + dc, r + dr);
                let inside = ok
                    && cc >= 0
                    && rr >= 0
                    && (cc as usize) < self.cols
                    && (rr as usize) < self.rows;
                let bucket: &[usize] = if inside {
                    &self.buckets[rr as usize * self.cols + cc as usize]
                } else {
                    &[]
                };
                bucket.iter().copied()
            })
        })
    }
}
