//! What a Gaussian process predicts for one query.

use crate::GpError;

/// A prediction for one query: per output, the mean and standard deviations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction<const M: usize> {
    /// Predictive mean (prior mean included).
    pub mean: [f64; M],
    /// Standard deviation of a new observation (observation noise included).
    pub std: [f64; M],
    /// Standard deviation of the latent function (no observation noise).
    pub std_latent: [f64; M],
}

/// The prediction, or [`GpError::Overflow`] when any part of it is not finite.
pub(crate) fn finite<const M: usize>(p: Prediction<M>) -> Result<Prediction<M>, GpError> {
    if p.mean
        .iter()
        .chain(&p.std)
        .chain(&p.std_latent)
        .all(|v| v.is_finite())
    {
        Ok(p)
    } else {
        Err(GpError::Overflow)
    }
}
