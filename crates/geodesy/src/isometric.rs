use crate::Error;
use core::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Iteration cap of [`latitude_from_isometric`]; the fixed point contracts by about e²
/// per step, so 1e-15 rad is reached in under 10 steps on terrestrial ellipsoids.
const MAX_ITERATIONS: usize = 64;

/// Isometric latitude 𝓛(φ, e) = ln(tan(π/4 + φ/2) · ((1 − e sin φ)/(1 + e sin φ))^(e/2))
/// (IGN ALG0001), for a latitude φ in radians and first eccentricity `e`.
///
/// # Errors
/// [`Error::NonFinite`] for NaN or infinite inputs, [`Error::LatitudeOutOfRange`] for
/// |φ| ≥ π/2 (the isometric latitude of a pole is infinite).
pub fn isometric_latitude(latitude: f64, e: f64) -> Result<f64, Error> {
    if !latitude.is_finite() || !e.is_finite() {
        return Err(Error::NonFinite);
    }
    if latitude.abs() >= FRAC_PI_2 {
        return Err(Error::LatitudeOutOfRange {
            latitude_deg: latitude.to_degrees(),
        });
    }
    let l = isometric_latitude_raw(latitude, e);
    if l.is_finite() {
        Ok(l)
    } else {
        Err(Error::LatitudeOutOfRange {
            latitude_deg: latitude.to_degrees(),
        })
    }
}

/// ALG0001 without validation, for callers that checked φ and e.
pub(crate) fn isometric_latitude_raw(latitude: f64, e: f64) -> f64 {
    let es = e * libm::sin(latitude);
    libm::log(libm::tan(FRAC_PI_4 + latitude / 2.0)) + e / 2.0 * libm::log((1.0 - es) / (1.0 + es))
}

/// Latitude φ (radians) from an isometric latitude 𝓛 (IGN ALG0002), iterating
/// φᵢ = 2 atan(((1 + e sin φᵢ₋₁)/(1 − e sin φᵢ₋₁))^(e/2) exp 𝓛) − π/2 from
/// φ₀ = 2 atan(exp 𝓛) − π/2 until two iterates differ by less than `tolerance` (radians;
/// IGN uses 1e-11, values down to 1e-15 are reachable).
///
/// # Errors
/// [`Error::NonFinite`] for NaN or infinite inputs, [`Error::NotConverged`] if the
/// tolerance is not reached (a tolerance ≤ 0 never is).
pub fn latitude_from_isometric(isometric: f64, e: f64, tolerance: f64) -> Result<f64, Error> {
    if !isometric.is_finite() || !e.is_finite() || !tolerance.is_finite() {
        return Err(Error::NonFinite);
    }
    let exp_l = libm::exp(isometric);
    let mut phi = 2.0 * libm::atan(exp_l) - FRAC_PI_2;
    for _ in 0..MAX_ITERATIONS {
        let es = e * libm::sin(phi);
        let next =
            2.0 * libm::atan(libm::pow((1.0 + es) / (1.0 - es), e / 2.0) * exp_l) - FRAC_PI_2;
        if !next.is_finite() {
            return Err(Error::NotConverged);
        }
        let step = (next - phi).abs();
        phi = next;
        if step < tolerance {
            return Ok(phi);
        }
    }
    Err(Error::NotConverged)
}
