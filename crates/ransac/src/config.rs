use crate::Error;

/// How a model's support is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Scoring {
    /// Classic RANSAC (Fischler & Bolles 1981): the number of inliers.
    Ransac,
    /// MSAC (Torr & Zisserman 2000): Σ min(r², t²), which also rewards tighter inliers.
    Msac,
}

/// RANSAC settings. Build with [`Config::new`] and the `with_*` setters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Config {
    /// Inlier threshold on the residual (the estimator's unit: pixels, metres…).
    pub threshold: f64,
    /// Probability of having drawn at least one all-inlier sample when the adaptive
    /// iteration count stops the search (default 0.99).
    pub confidence: f64,
    /// Iteration cap (default 1000).
    pub max_iterations: usize,
    /// Iterations always run, even when the adaptive count is lower (default 1).
    pub min_iterations: usize,
    /// Scoring (default MSAC).
    pub scoring: Scoring,
    /// Refit on the inliers of every new best model and keep the refit when it scores
    /// better (LO-RANSAC, Chum et al. 2003), if the estimator has a refit (default on).
    pub local_optimisation: bool,
}

impl Config {
    /// Defaults with the given inlier threshold.
    #[must_use]
    pub fn new(threshold: f64) -> Self {
        Config {
            threshold,
            confidence: 0.99,
            max_iterations: 1000,
            min_iterations: 1,
            scoring: Scoring::Msac,
            local_optimisation: true,
        }
    }

    /// Sets the confidence level, in (0, 1).
    #[must_use]
    pub fn with_confidence(mut self, confidence: f64) -> Self {
        self.confidence = confidence;
        self
    }

    /// Sets the iteration cap.
    #[must_use]
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Sets the minimum number of iterations.
    #[must_use]
    pub fn with_min_iterations(mut self, min_iterations: usize) -> Self {
        self.min_iterations = min_iterations;
        self
    }

    /// Sets the scoring.
    #[must_use]
    pub fn with_scoring(mut self, scoring: Scoring) -> Self {
        self.scoring = scoring;
        self
    }

    /// Turns local optimisation on or off.
    #[must_use]
    pub fn with_local_optimisation(mut self, on: bool) -> Self {
        self.local_optimisation = on;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`].
    pub fn validate(&self) -> Result<(), Error> {
        let ok = self.threshold.is_finite()
            && self.threshold > 0.0
            && self.confidence > 0.0
            && self.confidence < 1.0
            && self.max_iterations > 0
            && self.min_iterations <= self.max_iterations;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidConfig)
        }
    }
}
