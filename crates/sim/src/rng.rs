//! Seeded random numbers: uniform and Gaussian draws on SplitMix64.

use rand_core::RngCore;
use relais_ransac::SplitMix64;

/// A deterministic generator for one stream of the scenario (textures, IMU noise, GPS
/// noise each get their own, so changing one does not shift the others).
#[derive(Debug, Clone)]
pub struct Rng {
    inner: SplitMix64,
    spare: Option<f64>,
}

impl Rng {
    /// The generator of stream `stream` for `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        Rng {
            inner: SplitMix64::new(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03)),
            spare: None,
        }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.inner.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Approximately standard normal and cheap: the sum of four 16-bit uniforms
    /// (Irwin–Hall), centred and scaled to unit variance (tails cut at ±3.46). For image
    /// noise, where a draw per pixel must cost a few nanoseconds.
    pub fn fast_normal(&mut self) -> f64 {
        let u = self.inner.next_u64();
        let sum: u64 = (0..4).map(|k| (u >> (16 * k)) & 0xFFFF).sum();
        (sum as f64 / 65_536.0 - 2.0) * 3.0_f64.sqrt()
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * core::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// A first-order Gauss–Markov process: correlation time `tau` s, stationary σ `sigma`.
#[derive(Debug, Clone, Copy)]
pub struct GaussMarkov {
    /// Current value.
    pub value: f64,
    tau: f64,
    sigma: f64,
}

impl GaussMarkov {
    /// A process started at a draw from its stationary distribution.
    pub fn new(tau: f64, sigma: f64, rng: &mut Rng) -> Self {
        GaussMarkov {
            value: sigma * rng.normal(),
            tau,
            sigma,
        }
    }

    /// Advances by `dt` seconds with σ scaled by `scale`.
    pub fn step(&mut self, dt: f64, scale: f64, rng: &mut Rng) -> f64 {
        let a = (-dt / self.tau).exp();
        let s = self.sigma * scale;
        self.value = a * self.value + s * (1.0 - a * a).sqrt() * rng.normal();
        self.value
    }
}
