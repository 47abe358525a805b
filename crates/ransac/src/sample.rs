use crate::MAX_SAMPLE_SIZE;
use rand_core::RngCore;

/// Uniform integer in `0..bound` (`bound > 0`) by Lemire's multiply-and-reject method.
pub(crate) fn below<R: RngCore>(rng: &mut R, bound: u64) -> u64 {
    let threshold = bound.wrapping_neg() % bound;
    loop {
        let product = u128::from(rng.next_u64()) * u128::from(bound);
        if (product as u64) >= threshold {
            return (product >> 64) as u64;
        }
    }
}

/// `k` distinct indices from `0..n` (k ≤ n, k ≤ MAX_SAMPLE_SIZE) by Floyd's algorithm:
/// exactly k draws, uniform over k-subsets.
pub(crate) fn draw<R: RngCore>(
    rng: &mut R,
    n: usize,
    k: usize,
    out: &mut [usize; MAX_SAMPLE_SIZE],
) -> usize {
    let mut len = 0;
    for j in (n - k)..n {
        let t = below(rng, j as u64 + 1) as usize;
        let pick = if out[..len].contains(&t) { j } else { t };
        out[len] = pick;
        len += 1;
    }
    len
}
