use crate::sample::draw;
use crate::{required_iterations, Config, Error, Estimator, Scoring, MAX_SAMPLE_SIZE};
use rand_core::RngCore;

/// Refits tried per new best model during local optimisation.
const LOCAL_OPTIMISATION_STEPS: usize = 4;

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StopReason {
    /// The adaptive iteration count for the requested confidence was reached.
    Confidence,
    /// [`Config::max_iterations`] samples were drawn first.
    MaxIterations,
}

/// The consensus found by [`ransac`].
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate<M> {
    /// The best model (after local optimisation, if it improved the score).
    pub model: M,
    /// Number of inliers of `model` (entries set in the mask).
    pub inlier_count: usize,
    /// MSAC cost of `model`: Σ min(r², t²) over all data.
    pub cost: f64,
    /// Samples drawn, degenerate ones included.
    pub iterations: usize,
    /// Samples rejected as degenerate, or which the solver could not fit.
    pub degenerate_samples: usize,
    /// Whether local optimisation replaced a minimal-sample model.
    pub locally_optimised: bool,
    /// Why the search stopped.
    pub stop: StopReason,
}

#[derive(Clone, Copy, PartialEq)]
struct Score {
    inliers: usize,
    cost: f64,
}

impl Score {
    const WORST: Score = Score {
        inliers: 0,
        cost: f64::INFINITY,
    };

    fn better_than(&self, other: &Score, scoring: Scoring) -> bool {
        match scoring {
            Scoring::Msac => self.cost < other.cost,
            Scoring::Ransac => {
                self.inliers > other.inliers
                    || (self.inliers == other.inliers && self.cost < other.cost)
            }
        }
    }
}

struct Scorer<'a, E> {
    estimator: &'a E,
    n: usize,
    threshold: f64,
    scoring: Scoring,
}

impl<E: Estimator> Scorer<'_, E> {
    /// Score of `model`; with MSAC, gives up (returning the worst score) as soon as the
    /// cost exceeds `bound`.
    fn score(&self, model: &E::Model, bound: &Score) -> Score {
        let t2 = self.threshold * self.threshold;
        let mut s = Score {
            inliers: 0,
            cost: 0.0,
        };
        for i in 0..self.n {
            let r = self.estimator.residual(model, i);
            if r.is_finite() && r <= self.threshold {
                s.inliers += 1;
                s.cost += r * r;
            } else {
                s.cost += t2;
            }
            if self.scoring == Scoring::Msac && s.cost >= bound.cost {
                return Score::WORST;
            }
        }
        s
    }

    fn write_mask(&self, model: &E::Model, mask: &mut [bool]) {
        for (i, m) in mask.iter_mut().enumerate().take(self.n) {
            let r = self.estimator.residual(model, i);
            *m = r.is_finite() && r <= self.threshold;
        }
    }
}

/// Robust estimation by RANSAC or MSAC with an adaptive number of iterations.
///
/// Draws minimal samples with `rng` (results are deterministic for a seeded generator),
/// skips degenerate samples, scores every model the solver returns, optionally refits the
/// best models on their inliers, and stops once the sample count for
/// [`Config::confidence`] at the best inlier ratio is reached, or at
/// [`Config::max_iterations`]. The inlier mask of the returned model is written to
/// `inliers[..estimator.len()]`. No allocation.
///
/// ```
/// use relais_ransac::{ransac, Config, LineEstimator, SplitMix64};
/// // Points on y = 2x + 1, and two outliers.
/// let mut pts: Vec<[f64; 2]> = (0..20).map(|i| [i as f64, 2.0 * i as f64 + 1.0]).collect();
/// pts.push([3.0, -40.0]);
/// pts.push([10.0, 100.0]);
/// let mut mask = vec![false; pts.len()];
/// let fit = ransac(&LineEstimator::new(&pts), &Config::new(0.01), &mut SplitMix64::new(7), &mut mask)?
///     .expect("a consensus exists");
/// assert_eq!(fit.inlier_count, 20);
/// assert!(!mask[20] && !mask[21]);
/// # Ok::<(), relais_ransac::Error>(())
/// ```
///
/// # Errors
/// [`Error`] for an invalid configuration, a sample size outside 1..=16, fewer data than a
/// sample, or a mask shorter than the data. `Ok(None)` when no model gathers at least a
/// minimal sample's worth of inliers.
pub fn ransac<E: Estimator, R: RngCore>(
    estimator: &E,
    config: &Config,
    rng: &mut R,
    inliers: &mut [bool],
) -> Result<Option<Estimate<E::Model>>, Error> {
    config.validate()?;
    let k = E::SAMPLE_SIZE;
    if k == 0 || k > MAX_SAMPLE_SIZE {
        return Err(Error::UnsupportedSampleSize { sample_size: k });
    }
    let n = estimator.len();
    if n < k {
        return Err(Error::TooFewData { needed: k, got: n });
    }
    if inliers.len() < n {
        return Err(Error::MaskTooShort {
            needed: n,
            got: inliers.len(),
        });
    }
    let scorer = Scorer {
        estimator,
        n,
        threshold: config.threshold,
        scoring: config.scoring,
    };

    let mut best: Option<(E::Model, Score, bool)> = None;
    let mut sample = [0usize; MAX_SAMPLE_SIZE];
    let mut iterations = 0;
    let mut degenerate_samples = 0;
    let mut required = config.max_iterations;
    while iterations
        < config
            .max_iterations
            .min(required.max(config.min_iterations))
    {
        iterations += 1;
        let len = draw(rng, n, k, &mut sample);
        let sample = &sample[..len];
        if estimator.is_degenerate(sample) {
            degenerate_samples += 1;
            continue;
        }
        let mut fitted = false;
        for model in estimator.fit(sample) {
            fitted = true;
            let bound = best.as_ref().map_or(Score::WORST, |b| b.1);
            let score = scorer.score(&model, &bound);
            if !score.better_than(&bound, config.scoring) {
                continue;
            }
            let (model, score, refined) = if config.local_optimisation {
                locally_optimise(&scorer, model, score, inliers)
            } else {
                (model, score, false)
            };
            required = required_iterations(score.inliers as f64 / n as f64, k, config.confidence);
            best = Some((model, score, refined));
        }
        if !fitted {
            degenerate_samples += 1;
        }
    }

    let Some((model, score, locally_optimised)) = best else {
        inliers[..n].fill(false);
        return Ok(None);
    };
    scorer.write_mask(&model, inliers);
    if score.inliers < k {
        inliers[..n].fill(false);
        return Ok(None);
    }
    let stop = if iterations >= config.max_iterations && required > iterations {
        StopReason::MaxIterations
    } else {
        StopReason::Confidence
    };
    Ok(Some(Estimate {
        model,
        inlier_count: score.inliers,
        cost: score.cost,
        iterations,
        degenerate_samples,
        locally_optimised,
        stop,
    }))
}

fn locally_optimise<E: Estimator>(
    scorer: &Scorer<'_, E>,
    mut model: E::Model,
    mut score: Score,
    mask: &mut [bool],
) -> (E::Model, Score, bool) {
    let mut refined = false;
    for _ in 0..LOCAL_OPTIMISATION_STEPS {
        scorer.write_mask(&model, mask);
        let Some(candidate) = scorer.estimator.refit(&model, &mask[..scorer.n]) else {
            break;
        };
        let candidate_score = scorer.score(&candidate, &Score::WORST);
        if !candidate_score.better_than(&score, scorer.scoring) {
            break;
        }
        model = candidate;
        score = candidate_score;
        refined = true;
    }
    (model, score, refined)
}
