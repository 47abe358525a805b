//! Nearest-neighbour descriptor matching with Lowe's ratio test (Lowe 2004), an optional
//! mutual (cross) check, and a caller filter restricting candidates (to a zone, to equal
//! Laplacian signs…).

use crate::surf::Descriptor;
use crate::ImageError;
use heapless::Vec;

/// A match between query descriptor `query` and train descriptor `train`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Index in the query set.
    pub query: usize,
    /// Index in the train set.
    pub train: usize,
    /// Euclidean descriptor distance.
    pub distance: f32,
}

/// Matching settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MatchConfig {
    /// Lowe's ratio: keep a match when best < ratio × second best (default 0.8; 1 disables).
    pub ratio: f32,
    /// Keep only matches that are also the query's nearest from the train side (default off).
    pub mutual: bool,
    /// Largest accepted distance (default: no limit).
    pub max_distance: f32,
}

impl Default for MatchConfig {
    fn default() -> Self {
        MatchConfig {
            ratio: 0.8,
            mutual: false,
            max_distance: f32::INFINITY,
        }
    }
}

impl MatchConfig {
    /// Sets the ratio.
    #[must_use]
    pub fn with_ratio(mut self, ratio: f32) -> Self {
        self.ratio = ratio;
        self
    }

    /// Turns the mutual check on or off.
    #[must_use]
    pub fn with_mutual(mut self, mutual: bool) -> Self {
        self.mutual = mutual;
        self
    }
}

/// The nearest and second-nearest allowed candidates of `d` in `set`.
fn nearest(
    d: &Descriptor,
    set: &[Descriptor],
    allowed: impl Fn(usize) -> bool,
) -> Option<(usize, f32, f32)> {
    let (mut best, mut best_d, mut second) = (None, f32::INFINITY, f32::INFINITY);
    for (j, t) in set.iter().enumerate() {
        if !allowed(j) {
            continue;
        }
        let dist = d.distance2(t);
        if dist < best_d {
            second = best_d;
            best_d = dist;
            best = Some(j);
        } else if dist < second {
            second = dist;
        }
    }
    best.map(|j| (j, best_d, second))
}

/// Matches every query descriptor to its nearest allowed train descriptor
/// (`allowed(query, train)`), keeping those that pass the ratio test, the distance limit and
/// (optionally) the mutual check; at most `N`, in query order.
///
/// # Errors
/// [`ImageError::InvalidParameter`] for a ratio outside (0, 1] or a NaN distance limit.
pub fn match_descriptors<const N: usize>(
    query: &[Descriptor],
    train: &[Descriptor],
    config: &MatchConfig,
    allowed: impl Fn(usize, usize) -> bool,
) -> Result<Vec<Match, N>, ImageError> {
    if !(config.ratio > 0.0 && config.ratio <= 1.0) || config.max_distance.is_nan() {
        return Err(ImageError::InvalidParameter);
    }
    let ratio2 = config.ratio * config.ratio;
    let mut out = Vec::new();
    for (i, q) in query.iter().enumerate() {
        let Some((j, best, second)) = nearest(q, train, |j| allowed(i, j)) else {
            continue;
        };
        let passes_ratio = config.ratio >= 1.0 || best < ratio2 * second;
        if !passes_ratio || !(libm::sqrtf(best) <= config.max_distance) {
            continue;
        }
        if config.mutual {
            let back = nearest(&train[j], query, |k| allowed(k, j));
            if back.map(|b| b.0) != Some(i) {
                continue;
            }
        }
        if out
            .push(Match {
                query: i,
                train: j,
                distance: libm::sqrtf(best),
            })
            .is_err()
        {
            break;
        }
    }
    Ok(out)
}
