/// Largest minimal sample supported (samples live in a fixed array on the stack).
pub const MAX_SAMPLE_SIZE: usize = 16;

/// A minimal solver and its residual: what [`crate::ransac`] needs to know of a model.
///
/// The estimator owns (or borrows) its data and refers to data by index `0..len()`, so
/// correspondences kept in separate slices (3D points, pixels) need no copying.
///
/// ```
/// use relais_ransac::Estimator;
/// /// The mean of 1-D data: a one-point "solver".
/// struct Mean<'a>(&'a [f64]);
/// impl Estimator for Mean<'_> {
///     type Model = f64;
///     type Models = Option<f64>;
///     const SAMPLE_SIZE: usize = 1;
///     fn len(&self) -> usize { self.0.len() }
///     fn fit(&self, sample: &[usize]) -> Option<f64> { Some(self.0[sample[0]]) }
///     fn residual(&self, m: &f64, i: usize) -> f64 { (self.0[i] - m).abs() }
/// }
/// ```
pub trait Estimator {
    /// The model type (a line, a pose, a homography…).
    type Model: Clone;
    /// What one minimal sample yields: zero or more models in a fixed-capacity container
    /// (`Option<M>`, `heapless::Vec<M, 4>` for P3P…).
    type Models: IntoIterator<Item = Self::Model>;
    /// Size of a minimal sample, 1..=[`MAX_SAMPLE_SIZE`].
    const SAMPLE_SIZE: usize;

    /// Number of data.
    fn len(&self) -> usize;

    /// Whether there are no data.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether a sample (distinct indices) is degenerate and must not be fitted
    /// (collinear points for a plane, coincident points for a line…).
    fn is_degenerate(&self, _sample: &[usize]) -> bool {
        false
    }

    /// All models through a minimal sample (none for a sample the solver cannot fit).
    fn fit(&self, sample: &[usize]) -> Self::Models;

    /// Error of datum `index` under `model`, in the unit of
    /// [`crate::Config::threshold`] (pixels, metres…); non-negative. NaN counts as an
    /// outlier.
    fn residual(&self, model: &Self::Model, index: usize) -> f64;

    /// Non-minimal refit on the data whose `inliers` entry is true (local optimisation);
    /// `None` if the estimator has none or the fit fails. `model` is the current estimate,
    /// a starting point for iterative refits.
    fn refit(&self, _model: &Self::Model, _inliers: &[bool]) -> Option<Self::Model> {
        None
    }
}
