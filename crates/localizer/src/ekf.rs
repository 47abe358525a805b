//! The baseline the thesis argued against: a loosely coupled Kalman filter fusing GPS
//! fixes and vision positions on a constant-velocity model (x, y, vx, vy in W), with the
//! orientation from the IMU (R_CI R_IG R_GW) replaced by vision's when vision's position
//! passes the filter's gate. Linear, so the EKF is a plain Kalman filter here.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};

/// Filter settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfConfig {
    /// Acceleration noise density, m/s² (white-noise acceleration model).
    pub accel_noise: f64,
    /// σ of a vision position, m.
    pub vision_sigma_m: f64,
    /// σ of a GPS fix without a receiver covariance, m.
    pub gps_sigma_m: f64,
    /// Innovation gate, σ.
    pub gate_sigma: f64,
}

impl Default for EkfConfig {
    fn default() -> Self {
        EkfConfig {
            accel_noise: 0.8,
            vision_sigma_m: 0.1,
            gps_sigma_m: 2.0,
            gate_sigma: 4.0,
        }
    }
}

/// The filter.
#[derive(Debug, Clone)]
pub struct Ekf {
    config: EkfConfig,
    x: Vector4<f64>,
    p: Matrix4<f64>,
    t: Option<f64>,
}

impl Ekf {
    /// An empty filter (initialised by its first measurement).
    pub fn new(config: EkfConfig) -> Ekf {
        Ekf {
            config,
            x: Vector4::zeros(),
            p: Matrix4::identity() * 1e6,
            t: None,
        }
    }

    /// Whether a measurement has initialised it.
    pub fn initialised(&self) -> bool {
        self.t.is_some()
    }

    /// Position, W x, y.
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x[0], self.x[1])
    }

    /// Propagates to `t`.
    pub fn predict(&mut self, t: f64) {
        let Some(t0) = self.t else {
            return;
        };
        let dt = t - t0;
        if !(dt > 0.0) {
            return;
        }
        let mut f = Matrix4::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        let q = self.config.accel_noise * self.config.accel_noise;
        let (d2, d3) = (dt * dt / 2.0, dt * dt * dt / 3.0);
        let mut qm = Matrix4::zeros();
        for i in 0..2 {
            qm[(i, i)] = d3 * q;
            qm[(i, i + 2)] = d2 * q;
            qm[(i + 2, i)] = d2 * q;
            qm[(i + 2, i + 2)] = dt * q;
        }
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + qm;
        self.t = Some(t);
    }

    /// A position measurement with covariance `r` at `t`; returns whether it passed the
    /// gate (the first one initialises the filter).
    pub fn update(&mut self, t: f64, z: Vector2<f64>, r: Matrix2<f64>) -> bool {
        if !z.iter().all(|v| v.is_finite()) || !r.iter().all(|v| v.is_finite()) {
            return false;
        }
        if self.t.is_none() {
            self.x = Vector4::new(z.x, z.y, 0.0, 0.0);
            self.p = Matrix4::from_diagonal(&Vector4::new(r[(0, 0)], r[(1, 1)], 1.0, 1.0));
            self.t = Some(t);
            return true;
        }
        self.predict(t);
        let h = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let y = z - h * self.x;
        let s = h * self.p * h.transpose() + r;
        let Some(si) = s.try_inverse() else {
            return false;
        };
        let m = (y.transpose() * si * y)[(0, 0)];
        if !(m <= self.config.gate_sigma * self.config.gate_sigma) {
            return false;
        }
        let k = self.p * h.transpose() * si;
        self.x += k * y;
        self.p = (Matrix4::identity() - k * h) * self.p;
        true
    }

    /// A vision position.
    pub fn update_vision(&mut self, t: f64, z: Vector2<f64>) -> bool {
        let s = self.config.vision_sigma_m;
        self.update(t, z, Matrix2::identity() * s * s)
    }

    /// A GPS fix (receiver covariance if any).
    pub fn update_gps(&mut self, t: f64, z: Vector2<f64>, cov: Option<Matrix2<f64>>) -> bool {
        let s = self.config.gps_sigma_m;
        self.update(t, z, cov.unwrap_or(Matrix2::identity() * s * s))
    }
}
