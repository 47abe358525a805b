//! How far the coast's reported covariance is from the errors it makes, learned while
//! vision is valid.
//!
//! While vision tracks, shadow copies of the coast filter are started at a vision pose
//! and run on the same IMU samples and GPS fixes as the coast would in a gap, without
//! vision, for each of [`HORIZONS_S`]; at the end of its horizon a shadow's position is
//! compared with vision's (good to millimetres where the coast's error is decimetres). Per
//! horizon the calibration keeps
//! - the mean of NEES / 2 of the shadows' x, y against their covariance (1 when that
//!   covariance is honest): the factor the reported x, y covariance is multiplied by;
//! - the mean squared change of the camera's height, which the coast holds at the last
//!   vision pose's: the variance added to the reported height's.
//!
//! At a gap's age between two horizons the factor is interpolated in log time; before the
//! first and after the last it is the nearest's, and the height's variance grows
//! linearly with the age.
//!
//! Assumptions: a gap's sensors are those the shadows see (an IMU or GPS outage inside a
//! gap is not seen by them, and its frames keep the factor learned without it); the
//! errors of successive shadows are alike (the same walk, the same receiver); each
//! horizon has a few samples before its first gap that long (a shorter run of vision keeps
//! the filter's own covariance, factor 1).
//!
//! Cost: five copies of the 9-state filter run beside it (each IMU sample and fix is
//! applied six times); starting a copy allocates its small snapshot buffer, about one
//! per horizon each horizon.

/// The gap ages the coast's covariance is calibrated at, s.
pub const HORIZONS_S: [f64; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];

/// A horizon's factor starts at the next shorter horizon's (1 for the shortest), which
/// counts as this many shadows: longer horizons have fewer shadows, and the factor
/// changes smoothly with the horizon.
const PRIOR_SAMPLES: f64 = 2.0;
/// Each new shadow discounts the earlier ones by this: the means forget over about
/// 1/this shadows (minutes at each horizon; the gaps to come are not at the phase of the
/// walk the last few shadows saw).
const FORGET: f64 = 0.01;
/// A shadow's NEES / 2 is counted at most this (a fix the gate let through as a jump
/// would otherwise outweigh tens of shadows).
const MAX_RATIO: f64 = 25.0;

/// The learned factors, per horizon of [`HORIZONS_S`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoastCalibration {
    /// Discounted sums of the shadows' NEES / 2, of their squared height changes (m²),
    /// and of their weights.
    ratio_sum: [f64; HORIZONS_S.len()],
    height_sum: [f64; HORIZONS_S.len()],
    weight: [f64; HORIZONS_S.len()],
    /// Shadows that ended, per horizon.
    pub samples: [u32; HORIZONS_S.len()],
}

impl CoastCalibration {
    /// Folds in a shadow of horizon `index` that ended with `nees` (its x, y error
    /// against its covariance, 2 degrees of freedom) and height change `dz`, m.
    pub fn add(&mut self, index: usize, nees: f64, dz: f64) {
        if index >= HORIZONS_S.len() || !nees.is_finite() || !dz.is_finite() || nees < 0.0 {
            return;
        }
        let keep = 1.0 - FORGET;
        self.ratio_sum[index] = keep * self.ratio_sum[index] + (nees / 2.0).min(MAX_RATIO);
        self.height_sum[index] = keep * self.height_sum[index] + dz * dz;
        self.weight[index] = keep * self.weight[index] + 1.0;
        self.samples[index] = self.samples[index].saturating_add(1);
    }

    /// The covariance factor at each horizon (1 when the filter's covariance is honest).
    pub fn factors(&self) -> [f64; HORIZONS_S.len()] {
        let mut f = [1.0; HORIZONS_S.len()];
        let mut prior = 1.0;
        for (k, out) in f.iter_mut().enumerate() {
            *out = (PRIOR_SAMPLES * prior + self.ratio_sum[k]) / (PRIOR_SAMPLES + self.weight[k]);
            prior = *out;
        }
        f
    }

    /// The mean squared height change at each horizon, m² (0 before any shadow; a
    /// horizon without shadows takes the shorter one's, grown with the horizon).
    pub fn height_variances(&self) -> [f64; HORIZONS_S.len()] {
        let mut h = [0.0; HORIZONS_S.len()];
        for k in 0..HORIZONS_S.len() {
            h[k] = if self.weight[k] > 0.0 {
                self.height_sum[k] / self.weight[k]
            } else if k > 0 {
                h[k - 1] * HORIZONS_S[k] / HORIZONS_S[k - 1]
            } else {
                0.0
            };
        }
        h
    }

    /// The covariance factor and the height variance (m²) at a gap's age `age`, s.
    pub fn at(&self, age: f64) -> (f64, f64) {
        let (f, h) = (self.factors(), self.height_variances());
        let last = HORIZONS_S.len() - 1;
        if !(age > HORIZONS_S[0]) {
            let a = if age > 0.0 { age } else { 0.0 };
            return (f[0], h[0] * a / HORIZONS_S[0]);
        }
        if age >= HORIZONS_S[last] {
            return (f[last], h[last] * age / HORIZONS_S[last]);
        }
        let i = HORIZONS_S.iter().rposition(|x| *x <= age).unwrap_or(0);
        let (h0, h1) = (HORIZONS_S[i], HORIZONS_S[i + 1]);
        let s = (age / h0).ln() / (h1 / h0).ln();
        let lerp = |a: f64, b: f64| a + (b - a) * s;
        (lerp(f[i], f[i + 1]), lerp(h[i], h[i + 1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_at_the_filter_own_covariance() {
        let c = CoastCalibration::default();
        assert_eq!(c.at(0.0), (1.0, 0.0));
        assert_eq!(c.at(3.0), (1.0, 0.0));
        assert_eq!(c.at(100.0), (1.0, 0.0));
    }

    #[test]
    fn learns_the_mean_ratio_and_interpolates_in_log_time() {
        let mut c = CoastCalibration::default();
        // A covariance four times too large: NEES / 2 has mean 1/4.
        for k in 0..200 {
            let nees = if k % 2 == 0 { 0.3 } else { 0.7 };
            c.add(1, nees, 0.1);
            c.add(2, nees, 0.2);
        }
        let (f1, h1) = c.at(1.0);
        // The prior (the shorter horizon, 1 here) weighs two of 87 discounted shadows.
        assert!((f1 - 0.25).abs() < 0.03, "{f1}");
        assert!((h1 - 0.01).abs() < 1e-9, "{h1}");
        let (_, h) = c.at(2f64.sqrt());
        assert!((h - 0.025).abs() < 1e-9, "{h}");
        // Longer horizons start from the shorter ones'; beyond the last the height
        // variance grows with the age.
        let (f16, h16) = c.at(16.0);
        assert!((f16 - f1).abs() < 0.02, "{f16}");
        assert!((h16 - 0.04 * 4.0 * 2.0).abs() < 1e-9, "{h16}");
    }

    #[test]
    fn a_jump_does_not_outweigh_the_rest() {
        let mut c = CoastCalibration::default();
        for _ in 0..40 {
            c.add(0, 2.0, 0.0);
        }
        c.add(0, 1e9, 0.0);
        assert!(c.at(0.5).0 < 1.7);
        c.add(0, f64::NAN, 0.0);
        c.add(9, 2.0, 0.0);
        assert_eq!(c.samples[0], 41);
    }
}
