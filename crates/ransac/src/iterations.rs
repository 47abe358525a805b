/// Number of samples needed to draw at least one all-inlier sample of size
/// `sample_size` with probability `confidence`, when a fraction `inlier_ratio` of the data
/// are inliers: N = ⌈log(1 − p) / log(1 − wˢ)⌉ (Fischler & Bolles 1981).
///
/// Returns `usize::MAX` when no finite number suffices (w = 0, or wˢ below f64's
/// resolution) and 1 when every datum is an inlier. Out-of-range inputs are clamped into
/// [0, 1].
///
/// ```
/// // Half the data are inliers, 2-point samples, 99 %: 17 samples.
/// assert_eq!(relais_ransac::required_iterations(0.5, 2, 0.99), 17);
/// ```
pub fn required_iterations(inlier_ratio: f64, sample_size: usize, confidence: f64) -> usize {
    let w = if inlier_ratio.is_nan() {
        0.0
    } else {
        inlier_ratio.clamp(0.0, 1.0)
    };
    let p = if confidence.is_nan() {
        0.0
    } else {
        confidence.clamp(0.0, 1.0)
    };
    let exponent = i32::try_from(sample_size).unwrap_or(i32::MAX);
    let all_inliers = libm::pow(w, f64::from(exponent));
    if all_inliers >= 1.0 || p <= 0.0 {
        return 1;
    }
    let denominator = libm::log1p(-all_inliers);
    if denominator >= 0.0 || p >= 1.0 {
        return usize::MAX;
    }
    let n = libm::ceil(libm::log1p(-p) / denominator);
    if n.is_finite() && n < usize::MAX as f64 {
        (n as usize).max(1)
    } else {
        usize::MAX
    }
}
