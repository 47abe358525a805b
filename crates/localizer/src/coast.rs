//! The output pose through a gap in vision: the last vision pose carried forward.
//!
//! Orientation: the last vision R_CW turned by the IMU's rotation since then,
//! R_CW(t) = R_CI ΔR_I R_CIᵀ R_CW(t₀), ΔR_I = R_IG(t) R_IG(t₀)ᵀ, with ΔR_I from the gyro's
//! rate of turn (bias learned while vision is valid) when the stream has it, else from
//! the AHRS's orientations: the IMU's heading bias and a misestimated R_GW cancel, and
//! with the gyro its magnetic disturbances too; what remains is the gyro's drift since
//! t₀ (the AHRS's, without rates).
//!
//! Position: a Kalman filter on W x, y with velocity, the GPS error and the
//! accelerometer's bias as states, [x, y, vx, vy, gx, gy, b_I (3)]. Vision positions pin
//! x, y (and so learn the GPS error g from the fixes while vision is valid); a fix
//! measures x + g, at its own time (z = x − vx δ + g for a fix δ seconds old).
//!
//! Between two filter times the motion is the accelerometer's when the IMU stream has
//! one and R_CI is known ([`Coast::imu`]): a = [R_WI f_I − R_WI(t₀) b_I]_xy, with f_I
//! the specific force (sensor frame, m/s²), R_WI carried from the last vision pose (at
//! t₀, R_WC R_CI) by the gyro, and b_I the bias learned against vision. b_I mostly holds
//! the gravity that a misestimated R_CI leaks into the horizontal: while vision sets
//! R_WI that leak is fixed in the sensor frame (the device's tilt changes little, whatever
//! its heading); once the gyro carries R_WI it is fixed in W at its value at t₀, hence
//! R_WI(t₀). Without those
//! samples (an IMU outage, no accelerometer), the motion is white acceleration on a
//! constant velocity, its density learned while vision is valid.
//!
//! Through a gap the filter coasts on that motion while the GPS, corrected by the
//! learned error, takes over as the uncertainty of the coast grows past that of the
//! error's drift: a hand-over, not a switch. A fix whose innovation is beyond the gate (a
//! multipath jump) is refused.
//!
//! Assumptions, and what happens when they fail:
//! - The user walks: accelerations of a few tenths of m/s² ([`CoastConfig::accel_noise`]).
//!   A run or a car: the coast's σ is too small, and the GPS takes over later than it
//!   should (the gate then refuses fixes until the σ catches up).
//! - The GPS error drifts by about [`CoastConfig::gps_drift`] m/√s (a Gauss–Markov error
//!   of a metre or two with a correlation time of tens of seconds). A faster drift is
//!   followed late, a slower one early; either way the fixes still bound the error.
//! - W's z axis is vertical (the model is levelled), so gravity has no horizontal part in
//!   W. A model tilted by ε leaks g sin ε into the horizontal in W; b_I takes it only while
//!   the heading stays as it was when it was learned.
//! - The accelerometer's bias (with the R_CI leak) drifts by less than
//!   [`CoastConfig::accel_bias_walk`] m/s²/√s.
//! - The AHRS's relative rotation over a gap of seconds is good to a degree or so; a
//!   gyro whose bias jumps during the gap turns the carried orientation with it.

use nalgebra::{Matrix2, Rotation3, SMatrix, SVector, Vector2, Vector3};
use relais_pose_oi::Pose;

use crate::coast_calibration::{CoastCalibration, HORIZONS_S};

/// Settings of the coast filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoastConfig {
    /// White-acceleration noise density of the walk before it is learned, m/s^(3/2) (default 0.3).
    pub accel_noise: f64,
    /// Random-walk density of the GPS error, m/√s (default 0.3).
    pub gps_drift: f64,
    /// σ of a vision position, m (default 0.05).
    pub vision_sigma_m: f64,
    /// σ of the part of a fix's error that is new at each fix, m: the larger of this and
    /// [`CoastConfig::gps_white_share`] of the receiver's σ (default 0.5).
    pub gps_white_sigma_m: f64,
    /// Share of the receiver's σ taken as new at each fix (default 0.3).
    pub gps_white_share: f64,
    /// Innovation gate, σ (default 4).
    pub gate_sigma: f64,
    /// Largest speed, m/s (default 2.5): a fix that drags the velocity beyond it (a jump
    /// the gate let through as the coast's σ grew) is bounded to it.
    pub max_speed_m_s: f64,
    /// White-noise density of the accelerometer-driven motion, m/s^(3/2) (default 0.05):
    /// the accelerometer's noise and what the carried orientation gets wrong.
    pub imu_accel_noise: f64,
    /// σ of the accelerometer's bias before it is learned, per axis, m/s² (default 0.3:
    /// a 1.7° error of R_CI's tilt).
    pub accel_bias_sigma: f64,
    /// Random-walk density of the accelerometer's bias, m/s²/√s (default 0.005).
    pub accel_bias_walk: f64,
    /// σ of the receiver's ground velocity (speed and course over ground, from Doppler),
    /// per axis, m/s (default 0.2: consumer receivers quote 0.05–0.1 in the open, more
    /// in a street's multipath).
    pub gps_velocity_sigma_m_s: f64,
    /// Longest interval between two IMU samples integrated as one step, s (default 0.05);
    /// a longer one is a gap in the stream, crossed by the constant-velocity motion.
    pub imu_max_gap_s: f64,
}

impl Default for CoastConfig {
    fn default() -> Self {
        CoastConfig {
            accel_noise: 0.3,
            gps_drift: 0.3,
            vision_sigma_m: 0.05,
            gps_white_sigma_m: 0.5,
            gps_white_share: 0.3,
            gate_sigma: 4.0,
            max_speed_m_s: 2.5,
            imu_accel_noise: 0.05,
            accel_bias_sigma: 0.3,
            accel_bias_walk: 0.005,
            gps_velocity_sigma_m_s: 0.2,
            imu_max_gap_s: 0.05,
        }
    }
}

/// The coast filter and the last vision pose.
#[derive(Debug, Clone)]
pub struct Coast {
    config: CoastConfig,
    x: State,
    p: Covariance,
    t: Option<f64>,
    /// R_CI when the IMU is calibrated to the camera (the accelerometer is used then).
    r_ci: Option<Rotation3<f64>>,
    /// R_WI carried by the gyro from the last vision pose, its time, and R_WI at that
    /// vision pose.
    r_wi: Option<(f64, Rotation3<f64>, Rotation3<f64>)>,
    /// The last vision pose, its time, and the IMU orientation then.
    anchor: Option<(f64, Pose, Option<Rotation3<f64>>)>,
    /// Whether the GPS error has been learned from a fix while vision was valid.
    bias_known: bool,
    /// Noise densities learned while vision is valid: acceleration², GPS drift² (per s).
    q_accel: f64,
    q_drift: f64,
    /// The filter's (t, position, velocity) of the last two seconds of vision, and the
    /// last GPS error (t, error) the densities are learned from; when the filter started.
    snapshots: std::collections::VecDeque<(f64, Vector2<f64>, Vector2<f64>)>,
    started: Option<f64>,
    /// The last time the motion was measured (a vision pose or an accelerometer step).
    motion_seen: f64,
    last_gps_error: Option<(f64, Vector2<f64>)>,
    /// Copies of the filter run as in a gap from a vision pose (coast_calibration.rs),
    /// and what they taught.
    shadows: Vec<Shadow>,
    calibration: CoastCalibration,
    /// The last vision pose's x, y covariance, and the filter's just after it (m²): the
    /// filter counts successive vision poses as independent, which they are not (the
    /// same tracked points), so its own covariance there is smaller than any one pose's.
    anchor_covariance: Matrix2<f64>,
    anchor_filter: Matrix2<f64>,
}

/// A copy of the coast filter run without vision from a vision pose.
#[derive(Debug, Clone)]
struct Shadow {
    filter: Coast,
    /// Index into [`HORIZONS_S`].
    horizon: usize,
    /// When it started, and the camera's height then (m).
    started: f64,
    height: f64,
}

/// A shadow that ends later than its horizon by more than this (vision was lost at its
/// horizon), s, is not counted.
const SHADOW_LATE_S: f64 = 0.25;

/// Weight of a new observation in the learned noise densities.
const LEARN_RATE: f64 = 0.1;
/// The coast horizon the acceleration density is learned at, s (a typical gap).
const COAST_HORIZON_S: f64 = 2.0;

/// Number of states: x, y, vx, vy, gx, gy, b_I.
const N: usize = 9;
type State = SVector<f64, N>;
type Covariance = SMatrix<f64, N, N>;
type H = SMatrix<f64, 2, N>;

/// The rows of H that read the position (x, y) and, for a fix, the GPS error.
fn position_rows(delta: f64, gps: bool) -> H {
    let mut h = H::zeros();
    for i in 0..2 {
        h[(i, i)] = 1.0;
        h[(i, i + 2)] = -delta;
        if gps {
            h[(i, i + 4)] = 1.0;
        }
    }
    h
}

impl Coast {
    /// An empty filter (started by the first vision pose).
    pub fn new(config: CoastConfig) -> Coast {
        Coast {
            config,
            x: State::zeros(),
            p: Covariance::identity(),
            t: None,
            r_ci: None,
            r_wi: None,
            anchor: None,
            bias_known: false,
            q_accel: config.accel_noise.powi(2),
            q_drift: config.gps_drift.powi(2),
            snapshots: std::collections::VecDeque::with_capacity(8),
            started: None,
            motion_seen: f64::NEG_INFINITY,
            last_gps_error: None,
            shadows: Vec::with_capacity(HORIZONS_S.len()),
            calibration: CoastCalibration::default(),
            anchor_covariance: Matrix2::zeros(),
            anchor_filter: Matrix2::zeros(),
        }
    }

    /// What the shadow filters learned of the reported covariance (coast_calibration.rs).
    pub fn calibration(&self) -> &CoastCalibration {
        &self.calibration
    }

    /// The reported covariance of the camera centre at `t` from the filter's x, y
    /// covariance `xy` (m²) and the last vision pose's height variance `height` (m²):
    /// x, y that of the last vision pose plus what the filter's grew since, times the
    /// factor learned at the gap's age; the height's variance grown by the learned height
    /// change.
    pub fn reported_covariance(
        &self,
        t: f64,
        xy: &Matrix2<f64>,
        height: f64,
    ) -> nalgebra::Matrix3<f64> {
        let age = self.anchor.map_or(0.0, |(t0, _, _)| t - t0);
        let (factor, dz2) = self.calibration.at(age);
        // The shadows calibrate the accelerometer-driven motion only: the constant
        // velocity's density is learned against vision already (at a 2 s horizon).
        let factor = if self.inertial(t) { factor } else { 1.0 };
        let grown = self.anchor_covariance + self.growth(xy) * factor;
        let mut c = nalgebra::Matrix3::zeros();
        c.fixed_view_mut::<2, 2>(0, 0).copy_from(&grown);
        c[(2, 2)] = height + dz2;
        c
    }

    /// What the x, y covariance `xy` grew since the last vision pose (positive
    /// semi-definite part).
    fn growth(&self, xy: &Matrix2<f64>) -> Matrix2<f64> {
        let d = xy - self.anchor_filter;
        let e = (d + d.transpose()).scale(0.5).symmetric_eigen();
        let l = e.eigenvalues.map(|v| v.max(0.0));
        e.eigenvectors * Matrix2::from_diagonal(&l) * e.eigenvectors.transpose()
    }

    /// Ends the shadows whose horizon is reached at the vision pose (`t`, camera centre
    /// `c`, x, y covariance `r`), moves the others to `t`, and starts those missing.
    fn run_shadows(&mut self, t: f64, c: &Vector3<f64>, r: &Matrix2<f64>) {
        let mut i = 0;
        while i < self.shadows.len() {
            let s = &mut self.shadows[i];
            s.filter.predict(t);
            if t - s.started < HORIZONS_S[s.horizon] {
                i += 1;
                continue;
            }
            // The error against what the covariance grew (the anchor's own error is
            // mostly shared with the pose it is compared with: the same tracked points).
            let e = Vector2::new(s.filter.x[0] - c.x, s.filter.x[1] - c.y);
            let xy = s.filter.p.fixed_view::<2, 2>(0, 0).into_owned();
            let cov = s.filter.growth(&xy) + r;
            // A shadow that a gap kept from its horizon's vision pose is not counted.
            let on_time = t - s.started <= HORIZONS_S[s.horizon] + SHADOW_LATE_S;
            let inertial = s.filter.inertial(t);
            if let (true, true, Some(ci)) = (on_time, inertial, cov.try_inverse()) {
                let nees = (e.transpose() * ci * e)[(0, 0)];
                let dz = c.z - s.height;
                self.calibration.add(s.horizon, nees, dz);
            }
            self.shadows.swap_remove(i);
        }
        // A gap's coast is calibrated from shadows that ran on the accelerometer
        // throughout, with the GPS error known.
        if !self.bias_known || !self.inertial(t) {
            return;
        }
        for horizon in 0..HORIZONS_S.len() {
            if self.shadows.iter().any(|s| s.horizon == horizon) {
                continue;
            }
            let filter = self.clone_without_shadows();
            self.shadows.push(Shadow {
                filter,
                horizon,
                started: t,
                height: c.z,
            });
        }
    }

    /// A copy of the filter without its shadows.
    fn clone_without_shadows(&mut self) -> Coast {
        let shadows = std::mem::take(&mut self.shadows);
        let copy = self.clone();
        self.shadows = shadows;
        copy
    }

    /// The acceleration and GPS-drift densities in use (learned while vision is valid,
    /// starting from the configuration's), m/s^(3/2) and m/√s.
    pub fn noise(&self) -> (f64, f64) {
        (self.q_accel.sqrt(), self.q_drift.sqrt())
    }

    /// The accelerometer's bias learned against vision (sensor frame, m/s²; with the
    /// gravity a misestimated R_CI leaks), and its σ per axis.
    pub fn accel_bias(&self) -> (Vector3<f64>, Vector3<f64>) {
        let b = Vector3::new(self.x[6], self.x[7], self.x[8]);
        let s = Vector3::new(self.p[(6, 6)], self.p[(7, 7)], self.p[(8, 8)]).map(f64::sqrt);
        (b, s)
    }

    /// Folds an observed density² into `q`, within [lo², hi²].
    fn learn(q: &mut f64, observed: f64, lo: f64, hi: f64) {
        if observed.is_finite() {
            *q = ((1.0 - LEARN_RATE) * *q + LEARN_RATE * observed).clamp(lo * lo, hi * hi);
        }
    }

    /// The IMU-to-camera rotation R_CI once it is known (`None`: the accelerometer is not
    /// used).
    pub fn set_imu_camera(&mut self, r_ci: Option<Rotation3<f64>>) {
        if r_ci.is_none() {
            self.r_wi = None;
        }
        self.r_ci = r_ci;
        for s in &mut self.shadows {
            s.filter.set_imu_camera(r_ci);
        }
    }

    /// The process noise of `dt` seconds of white acceleration of density² `q` on x, v,
    /// and of the GPS error's and the bias's random walks.
    fn process_noise(&self, dt: f64, q: f64) -> Covariance {
        let mut qm = Covariance::zeros();
        for i in 0..2 {
            qm[(i, i)] = q * dt.powi(3) / 3.0;
            qm[(i, i + 2)] = q * dt * dt / 2.0;
            qm[(i + 2, i)] = q * dt * dt / 2.0;
            qm[(i + 2, i + 2)] = q * dt;
            qm[(i + 4, i + 4)] = self.q_drift * dt;
        }
        for i in 6..N {
            qm[(i, i)] = self.config.accel_bias_walk.powi(2) * dt;
        }
        qm
    }

    /// The state and covariance at `t` by constant velocity from the filter's time;
    /// `None` before the filter started or for `t` not after its time.
    fn propagated(&self, t: f64) -> Option<(State, Covariance)> {
        let dt = t - self.t?;
        if !(dt > 0.0) {
            return None;
        }
        let mut f = Covariance::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        // The density is learned at a COAST_HORIZON_S horizon; a walk's acceleration is
        // smooth (nearly constant over seconds), so the error of a constant velocity grows
        // as a T²/2, i.e. a white density growing as T: q(T) = q(T₀) T / T₀.
        let horizon = (t - self.motion_seen) / COAST_HORIZON_S;
        let qm = self.process_noise(dt, self.q_accel * horizon.max(1.0));
        Some((f * self.x, f * self.p * f.transpose() + qm))
    }

    /// Constant velocity from the filter's time to `t`.
    fn predict(&mut self, t: f64) {
        if let Some((x, p)) = self.propagated(t) {
            self.x = x;
            self.p = p;
            self.t = Some(t);
        }
    }

    /// One IMU sample at `t`: the rate of turn ω (sensor frame, rad/s, bias removed) and
    /// the specific force f (sensor frame, m/s²), each the mean over the interval ending
    /// at `t`. Moves the filter to `t` with the accelerometer's motion when R_CI is known
    /// and the orientation has been carried from a vision pose without a gap; otherwise
    /// it waits for the next vision pose.
    pub fn imu(&mut self, t: f64, omega: &Vector3<f64>, force: &Vector3<f64>) {
        for s in &mut self.shadows {
            s.filter.imu(t, omega, force);
        }
        let (Some(t0), Some((tr, r_wi, r_wi0))) = (self.t, self.r_wi) else {
            return;
        };
        if !omega.iter().chain(force.iter()).all(|v| v.is_finite()) {
            return;
        }
        let dt = t - tr;
        if !(dt > 0.0) {
            return;
        }
        if dt > self.config.imu_max_gap_s {
            self.r_wi = None;
            return;
        }
        // R_WI(t) = R_WI(t − dt) exp([ω] dt).
        let r_wi = r_wi * Rotation3::from_scaled_axis(omega * dt);
        self.r_wi = Some((t, r_wi, r_wi0));
        let step = t - t0;
        if !(step > 0.0) {
            return;
        }
        // The filter may be a little behind the stream (a vision update came between two
        // samples): the step runs from the filter's time.
        // The bias is applied with R_WI at the last vision pose: what it mostly holds is
        // the gravity a misestimated R_CI leaks, which is fixed in the sensor frame while
        // vision sets R_WI = R_WC R_CI, but fixed in W once the gyro carries R_WI (the
        // error of R_WI is then the one it had at that pose). A sensor's own bias would
        // turn with the device; over a gap of seconds it is the smaller part.
        let m = r_wi.matrix().fixed_rows::<2>(0).into_owned();
        let m0 = r_wi0.matrix().fixed_rows::<2>(0).into_owned();
        let b = Vector3::new(self.x[6], self.x[7], self.x[8]);
        let a = m * force - m0 * b;
        let mut f = Covariance::identity();
        for i in 0..2 {
            f[(i, i + 2)] = step;
            for j in 0..3 {
                f[(i, 6 + j)] = -0.5 * step * step * m0[(i, j)];
                f[(i + 2, 6 + j)] = -step * m0[(i, j)];
            }
        }
        let qm = self.process_noise(step, self.config.imu_accel_noise.powi(2));
        let v = Vector2::new(self.x[2], self.x[3]);
        let pos = Vector2::new(self.x[0], self.x[1]) + v * step + a * (0.5 * step * step);
        let vel = v + a * step;
        self.x[0] = pos.x;
        self.x[1] = pos.y;
        self.x[2] = vel.x;
        self.x[3] = vel.y;
        self.p = f * self.p * f.transpose() + qm;
        self.t = Some(t);
        self.motion_seen = t;
    }

    /// A measurement `z` = H x + noise of covariance `r`, refused beyond the gate when
    /// `gate`; `bound_speed`: the velocity is then bounded to the walking speed (a GPS
    /// fix in a gap, never vision, which measures the motion it is given).
    fn update(
        &mut self,
        h: &H,
        z: Vector2<f64>,
        r: Matrix2<f64>,
        gate: bool,
        bound_speed: bool,
    ) -> bool {
        let y = z - h * self.x;
        let s = h * self.p * h.transpose() + r;
        let Some(si) = s.try_inverse() else {
            return false;
        };
        if gate && !((y.transpose() * si * y)[(0, 0)] <= self.config.gate_sigma.powi(2)) {
            return false;
        }
        let k = self.p * h.transpose() * si;
        self.x += k * y;
        // Joseph form: stays symmetric positive through many updates.
        let ikh = Covariance::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        let speed = self.x[2].hypot(self.x[3]);
        if bound_speed && speed > self.config.max_speed_m_s {
            let s = self.config.max_speed_m_s / speed;
            self.x[2] *= s;
            self.x[3] *= s;
        }
        true
    }

    /// A valid vision pose at `t`, with the IMU orientation R_IG then; its position's σ
    /// is [`CoastConfig::vision_sigma_m`].
    pub fn vision(&mut self, t: f64, pose: &Pose, r_ig: Option<Rotation3<f64>>) {
        self.vision_measured(t, pose, r_ig, None);
    }

    /// [`Coast::vision`] with the covariance of the pose's camera centre x, y (W, m²)
    /// when it is known.
    pub fn vision_measured(
        &mut self,
        t: f64,
        pose: &Pose,
        r_ig: Option<Rotation3<f64>>,
        covariance: Option<Matrix2<f64>>,
    ) {
        let c = pose.camera_centre();
        if !c.iter().all(|v| v.is_finite()) {
            return;
        }
        let s2 = self.config.vision_sigma_m.powi(2);
        let r = covariance
            .filter(|m| m.iter().all(|v| v.is_finite()) && m[(0, 0)] > 0.0 && m[(1, 1)] > 0.0)
            .unwrap_or_else(|| Matrix2::identity() * s2);
        if self.t.is_none() {
            self.x = State::zeros();
            self.x[0] = c.x;
            self.x[1] = c.y;
            let b2 = self.config.accel_bias_sigma.powi(2);
            self.p = Covariance::from_diagonal(&State::from_column_slice(&[
                s2, s2, 1.0, 1.0, 25.0, 25.0, b2, b2, b2,
            ]));
            self.t = Some(t);
            self.started = Some(t);
        } else {
            self.predict(t);
            let h = position_rows(0.0, false);
            // Vision is the reference: never gated here (the supervisor validated it).
            self.update(&h, c.xy(), r, false, false);
            // The walk's acceleration, at the horizon of a gap: where a coast started
            // COAST_HORIZON_S ago would be now against where vision is; for white
            // acceleration of density² q, per axis E|e|² / 2 = q T³ / 3. Snapshots every
            // half second, none from the filter's first second (its velocity is not
            // known yet).
            let p = Vector2::new(self.x[0], self.x[1]);
            let v = Vector2::new(self.x[2], self.x[3]);
            let started = self.started.unwrap_or(t);
            if t - started >= 1.0 && self.snapshots.back().is_none_or(|(ts, _, _)| t - ts >= 0.5) {
                if self.snapshots.len() == self.snapshots.capacity().max(8) {
                    self.snapshots.pop_front();
                }
                self.snapshots.push_back((t, p, v));
            }
            while self
                .snapshots
                .front()
                .is_some_and(|(ts, _, _)| t - ts > COAST_HORIZON_S + 0.25)
            {
                self.snapshots.pop_front();
            }
            if let Some(&(t0, p0, v0)) = self.snapshots.front() {
                let horizon = t - t0;
                if horizon >= COAST_HORIZON_S - 0.25 {
                    let e = p - (p0 + v0 * horizon);
                    let obs = 3.0 * e.norm_squared() / (2.0 * horizon.powi(3));
                    Self::learn(&mut self.q_accel, obs, 0.02, 3.0);
                    self.snapshots.pop_front();
                }
            }
        }
        self.anchor = Some((t, *pose, r_ig));
        self.motion_seen = t;
        // R_WI = R_WC R_CI.
        self.r_wi = self.r_ci.map(|r_ci| {
            let r_wi = pose.r_cw.inverse() * r_ci;
            (t, r_wi, r_wi)
        });
        self.anchor_covariance = r;
        self.anchor_filter = self.p.fixed_view::<2, 2>(0, 0).into_owned();
        self.run_shadows(t, &c, &r);
    }

    /// A GPS fix of time `t_fix` (W x, y; receiver covariance if any), used at `now`.
    /// Returns whether it passed the gate.
    pub fn gps(
        &mut self,
        now: f64,
        t_fix: f64,
        xy: Vector2<f64>,
        cov: Option<Matrix2<f64>>,
        vision_valid: bool,
    ) -> bool {
        if self.t.is_none() || !xy.iter().all(|v| v.is_finite()) {
            return false;
        }
        for s in &mut self.shadows {
            s.filter.gps(now, t_fix, xy, cov, false);
        }
        self.predict(now);
        let delta = (self.t.unwrap_or(now) - t_fix).max(0.0);
        let h = position_rows(delta, true);
        let receiver = cov.map_or(0.0, |c| c[(0, 0)].max(c[(1, 1)]).max(0.0).sqrt());
        let sigma = self
            .config
            .gps_white_sigma_m
            .max(self.config.gps_white_share * receiver);
        if vision_valid {
            // The GPS error's change between fixes while vision pins the position.
            let pos = Vector2::new(self.x[0] - delta * self.x[2], self.x[1] - delta * self.x[3]);
            let e = xy - pos;
            if let Some((t0, e0)) = self.last_gps_error {
                let dt = t_fix - t0;
                if dt > 0.5 && dt <= 3.0 {
                    let obs = (e - e0).norm_squared() / (2.0 * dt);
                    Self::learn(&mut self.q_drift, obs, 0.05, 5.0);
                }
            }
            self.last_gps_error = Some((t_fix, e));
        } else {
            self.last_gps_error = None;
        }
        // The first fix seen with vision valid sets the error: ungated.
        let gate = self.bias_known;
        let r = Matrix2::identity() * sigma * sigma;
        let ok = self.update(&h, xy, r, gate, !vision_valid);
        if ok && vision_valid {
            self.bias_known = true;
        }
        ok
    }

    /// A GPS fix's ground velocity `v` (W x, y, m/s) of time `t_fix`, used at `now`;
    /// gated like a fix. The velocity of a walk changes little over a fix's latency: it
    /// is taken as the velocity now. Returns whether it passed the gate.
    pub fn gps_velocity(&mut self, now: f64, v: Vector2<f64>) -> bool {
        if self.t.is_none() || !v.iter().all(|x| x.is_finite()) {
            return false;
        }
        for s in &mut self.shadows {
            s.filter.gps_velocity(now, v);
        }
        self.predict(now);
        let mut h = H::zeros();
        h[(0, 2)] = 1.0;
        h[(1, 3)] = 1.0;
        let r = Matrix2::identity() * self.config.gps_velocity_sigma_m_s.powi(2);
        self.update(&h, v, r, true, false)
    }

    /// The last vision pose: its time, the pose, and the IMU orientation R_IG then.
    pub fn anchor(&self) -> Option<(f64, Pose, Option<Rotation3<f64>>)> {
        self.anchor
    }

    /// Whether the motion up to `t` since the last vision pose was measured by the
    /// accelerometer without a gap (R_CI known, samples up to `t`).
    pub fn inertial(&self, t: f64) -> bool {
        self.r_wi
            .is_some_and(|(tr, _, _)| t - tr <= self.config.imu_max_gap_s)
    }

    /// The camera centre's x, y predicted at `t` (W, m) and its covariance (m²), the
    /// filter left as it is; `None` before the first vision pose.
    pub fn predicted(&self, t: f64) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.anchor?;
        let (x, p) = self.propagated(t).unwrap_or((self.x, self.p));
        let cov = p.fixed_view::<2, 2>(0, 0).into_owned();
        Some((Vector2::new(x[0], x[1]), cov))
    }

    /// The carried pose at `t` (`None` before the first vision pose): the last vision
    /// pose turned by `turn`, the camera's rotation since it (R_CW(t) R_CW(t₀)ᵀ; `None`:
    /// held); and the covariance of its camera centre's x, y (W, m²).
    pub fn pose(&mut self, t: f64, turn: Option<Rotation3<f64>>) -> Option<(Pose, Matrix2<f64>)> {
        let (_, anchor, _) = self.anchor?;
        self.predict(t);
        let r_cw = turn.map_or(anchor.r_cw, |turn| turn * anchor.r_cw);
        let c = nalgebra::Vector3::new(self.x[0], self.x[1], anchor.camera_centre().z);
        let cov = self.p.fixed_view::<2, 2>(0, 0).into_owned();
        Some((Pose::new(r_cw, -(r_cw * c)), cov))
    }
}
