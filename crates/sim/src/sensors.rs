//! The sensors, written in their real wire formats through the drivers' encoders: the
//! MTi as 100 Hz Xbus MTData2, the GPS as 1 Hz NMEA 0183 (GGA, GSA, GST, RMC) like the
//! Trimble ProXT. Frames and conventions (SPEC §2, §4): R_CW = R_CI R_IG R_GW; G is
//! x magnetic north, y west, z up; W → ENU by the azimuth of W's x axis.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use relais_geodesy::{Ellipsoid, Enu, Geodetic, LocalFrame};
use relais_mti::{
    CalendarTime, CoordinateFrame, DataId, Message, MtData2Writer, Precision, Quantity, UtcTime,
};
use serde::{Deserialize, Serialize};

use crate::events::{Event, EventKind};
use crate::rng::{GaussMarkov, Rng};
use crate::scene::Scene;
use crate::trajectory::Trajectory;

/// The geometry linking the sensors (truth), W metres and degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extrinsics {
    /// R_CI (IMU case → camera) as a quaternion (w, x, y, z).
    pub r_ci: [f64; 4],
    /// Translation IMU → camera, camera frame, m (not used by the rotation chain).
    pub t_ci: [f64; 3],
    /// GPS antenna in the camera frame, m.
    pub gps_lever_arm_c: [f64; 3],
    /// Geodetic origin of W: latitude, longitude (degrees), ellipsoidal height (m).
    pub origin: [f64; 3],
    /// Azimuth of W's x axis, degrees clockwise from geographic north.
    pub w_azimuth_deg: f64,
    /// Magnetic declination, degrees east.
    pub declination_deg: f64,
    /// Geoid separation (ellipsoid − MSL), m.
    pub geoid_separation_m: f64,
}

impl Extrinsics {
    /// The default tablet: the IMU on the back, x forward, y left, z up, turned 2° off.
    pub fn default_tablet() -> Self {
        let nominal = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0,
        ));
        let off = Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8)),
            2.0_f64.to_radians(),
        );
        let q = UnitQuaternion::from_rotation_matrix(&(off * nominal));
        Extrinsics {
            r_ci: [q.w, q.i, q.j, q.k],
            t_ci: [0.05, -0.08, 0.0],
            gps_lever_arm_c: [0.0, -0.12, 0.03],
            origin: [48.626_0, 2.433_0, 75.0],
            w_azimuth_deg: 110.0,
            declination_deg: 1.2,
            geoid_separation_m: 45.0,
        }
    }

    /// R_CI.
    pub fn r_ci(&self) -> Rotation3<f64> {
        quat(self.r_ci).to_rotation_matrix()
    }

    /// R_EW: W → local ENU at the origin.
    pub fn r_ew(&self) -> Rotation3<f64> {
        // W's x axis has azimuth α: in ENU (sin α, cos α, 0); z is up.
        let a = self.w_azimuth_deg.to_radians();
        Rotation3::from_axis_angle(&Vector3::z_axis(), core::f64::consts::FRAC_PI_2 - a)
    }

    /// R_GW: W → the IMU's global frame (magnetic north, west, up); a rotation about z.
    pub fn r_gw(&self) -> Rotation3<f64> {
        // G's x (magnetic north) has azimuth δ: R_EG is a rotation about z by 90° − δ.
        let r_eg = Rotation3::from_axis_angle(
            &Vector3::z_axis(),
            core::f64::consts::FRAC_PI_2 - self.declination_deg.to_radians(),
        );
        r_eg.inverse() * self.r_ew()
    }

    /// The local frame of the origin.
    ///
    /// # Errors
    /// [`relais_geodesy::Error`] for an invalid origin.
    pub fn local_frame(&self) -> Result<LocalFrame, relais_geodesy::Error> {
        let o = Geodetic::from_degrees(self.origin[0], self.origin[1], self.origin[2])?;
        LocalFrame::new(Ellipsoid::WGS84, o)
    }

    /// Geodetic coordinates of a W point.
    ///
    /// # Errors
    /// [`relais_geodesy::Error`] for an invalid origin or point.
    pub fn to_geodetic(&self, p_w: &Vector3<f64>) -> Result<Geodetic, relais_geodesy::Error> {
        let e = self.r_ew() * p_w;
        self.local_frame()?.to_geodetic(&Enu {
            east: e.x,
            north: e.y,
            up: e.z,
        })
    }
}

/// A unit quaternion from (w, x, y, z).
pub fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// IMU error model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// Constant heading error, degrees.
    pub heading_bias_deg: f64,
    /// Heading random drift: σ degrees, correlation time s.
    pub heading_drift: [f64; 2],
    /// Extra heading error from the building's steel, degrees at 10 m, decaying with
    /// distance over 8 m.
    pub magnetic_disturbance_deg: f64,
    /// Tilt noise σ, degrees.
    pub tilt_noise_deg: f64,
    /// Gyro noise σ (rad/s) and bias (rad/s).
    pub gyro: [f64; 2],
    /// Accelerometer noise σ, m/s².
    pub accel_noise: f64,
    /// Sample time of the first sample, 10 kHz ticks (the IMU's own clock).
    pub first_tick: u32,
    /// Constant tilt error of the orientation output: roll and pitch about G's x and y,
    /// degrees (a misaligned case, an accelerometer offset).
    #[serde(default)]
    pub tilt_bias_deg: [f64; 2],
    /// Slow tilt error, each axis a Gauss–Markov process: σ degrees, correlation time s
    /// (σ 0: none).
    #[serde(default = "default_tilt_drift")]
    pub tilt_drift: [f64; 2],
    /// The orientation output lags the motion through a first-order filter of this time
    /// constant, s (an AHRS that trusts its gyro little; 0: none).
    #[serde(default)]
    pub ahrs_lag_s: f64,
    /// Places where steel or cables turn the magnetometer: heading errors around points.
    #[serde(default)]
    pub magnetic_patches: Vec<MagneticPatch>,
    /// Steps of the gyro bias. The AHRS integrates each as an orientation error that its
    /// corrections pull back with the time constants of `ahrs_correction_s`.
    #[serde(default)]
    pub gyro_bias_steps: Vec<GyroBiasStep>,
    /// Time constants with which the AHRS corrects a gyro error: tilt (by gravity) and
    /// heading (by the magnetometer), s.
    #[serde(default = "default_ahrs_correction")]
    pub ahrs_correction_s: [f64; 2],
}

fn default_tilt_drift() -> [f64; 2] {
    [0.0, 30.0]
}

fn default_ahrs_correction() -> [f64; 2] {
    [10.0, 30.0]
}

/// A magnetic disturbance: a heading error of `heading_deg` at `centre` (W x, y, m),
/// falling off as a Gaussian of σ `radius_m` with the horizontal distance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagneticPatch {
    /// Centre, W x, y, m.
    pub centre: [f64; 2],
    /// σ of the fall-off, m.
    pub radius_m: f64,
    /// Heading error at the centre, degrees.
    pub heading_deg: f64,
}

/// From `t` on, the gyro bias grows by `rad_s` (sensor frame, rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroBiasStep {
    /// Time of the step, s.
    pub t: f64,
    /// The bias change, rad/s, sensor frame.
    pub rad_s: [f64; 3],
}

impl ImuConfig {
    /// Checks the values a hand-written file could get wrong.
    ///
    /// # Errors
    /// A message naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.tilt_bias_deg) || self.tilt_bias_deg.iter().any(|a| a.abs() > 45.0) {
            return Err("imu.tilt_bias_deg: each within ±45°".into());
        }
        if !(self.tilt_drift[0] >= 0.0 && self.tilt_drift[0] <= 45.0 && self.tilt_drift[1] > 0.0) {
            return Err("imu.tilt_drift: [σ in [0, 45]°, τ > 0 s]".into());
        }
        if !(self.ahrs_lag_s >= 0.0 && self.ahrs_lag_s <= 10.0) {
            return Err("imu.ahrs_lag_s must be in [0, 10] s".into());
        }
        if !(self
            .ahrs_correction_s
            .iter()
            .all(|t| *t > 0.0 && t.is_finite()))
        {
            return Err("imu.ahrs_correction_s: two positive time constants, s".into());
        }
        for (k, p) in self.magnetic_patches.iter().enumerate() {
            if !(finite(&p.centre) && p.radius_m > 0.0 && p.heading_deg.abs() <= 180.0) {
                return Err(format!(
                    "imu.magnetic_patches[{k}]: a finite centre, radius_m > 0, |heading_deg| ≤ 180"
                ));
            }
        }
        for (k, b) in self.gyro_bias_steps.iter().enumerate() {
            if !(b.t.is_finite() && finite(&b.rad_s) && b.rad_s.iter().all(|w| w.abs() <= 1.0)) {
                return Err(format!(
                    "imu.gyro_bias_steps[{k}]: a finite t and |rad_s| ≤ 1 per axis"
                ));
            }
        }
        Ok(())
    }

    /// The heading error of the magnetic patches at `p` (W), degrees.
    fn patch_heading_deg(&self, p: &Vector3<f64>) -> f64 {
        self.magnetic_patches
            .iter()
            .map(|m| {
                let d2 = (p.x - m.centre[0]).powi(2) + (p.y - m.centre[1]).powi(2);
                m.heading_deg * (-0.5 * d2 / (m.radius_m * m.radius_m)).exp()
            })
            .sum()
    }

    /// Whether any error beyond the thesis's heading model is configured.
    fn has_extra_errors(&self) -> bool {
        self.tilt_bias_deg != [0.0, 0.0]
            || self.tilt_drift[0] > 0.0
            || !self.magnetic_patches.is_empty()
            || !self.gyro_bias_steps.is_empty()
    }
}

impl Default for ImuConfig {
    fn default() -> Self {
        ImuConfig {
            rate_hz: 100.0,
            heading_bias_deg: 1.5,
            heading_drift: [1.0, 30.0],
            magnetic_disturbance_deg: 4.0,
            tilt_noise_deg: 0.15,
            gyro: [0.005, 0.004],
            accel_noise: 0.03,
            first_tick: 1_234_500,
            tilt_bias_deg: [0.0, 0.0],
            tilt_drift: default_tilt_drift(),
            ahrs_lag_s: 0.0,
            magnetic_patches: Vec::new(),
            gyro_bias_steps: Vec::new(),
            ahrs_correction_s: default_ahrs_correction(),
        }
    }
}

/// GPS error model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    /// Horizontal error σ per axis far from the building, m, and its correlation time, s.
    pub horizontal: [f64; 2],
    /// Multipath: σ multiplied by 1 + this × exp(−(d − 15 m) / 10 m) near the façade.
    pub multipath_gain: f64,
    /// Vertical error σ, m.
    pub vertical_sigma: f64,
    /// UTC time of t = 0: hour, minute, second.
    pub utc_start: [u32; 3],
    /// Date (year, month, day).
    pub date: [u32; 3],
    /// Delay between a fix's time and its arrival, s.
    pub latency_s: f64,
    /// A recorded error trace replacing the Gauss–Markov model: a CSV file of `t, dE, dN,
    /// dU` (s from the start; east, north, up metres), interpolated linearly and held at
    /// its ends. A relative path is relative to the configuration file. Jumps and outages
    /// still apply; multipath does not (the trace has its own).
    #[serde(default)]
    pub trace: Option<String>,
    /// The GST σ the receiver reports, as a multiple of the σ of the error model (below 1:
    /// an optimistic receiver, as most are).
    #[serde(default = "one")]
    pub gst_factor: f64,
    /// σ of the ground velocity's error (speed and course over ground in RMC, from the
    /// receiver's Doppler), per horizontal axis, m/s (default 0.1). White: a Doppler
    /// velocity is a carrier-phase rate, which multipath disturbs far less than the
    /// position.
    #[serde(default = "velocity_sigma")]
    pub velocity_sigma_m_s: f64,
}

fn one() -> f64 {
    1.0
}

fn velocity_sigma() -> f64 {
    0.1
}

/// A GPS error trace: times (s) and errors (east, north, up, m), in time order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GpsTrace {
    samples: Vec<(f64, [f64; 3])>,
}

/// Most samples a trace file may hold.
pub const MAX_TRACE_SAMPLES: usize = 10_000_000;

impl GpsTrace {
    /// Parses `t, dE, dN, dU` lines (a header line, blank lines and `#` comments skipped).
    ///
    /// # Errors
    /// A message naming the line: not four numbers, a time not after the previous one, an
    /// error beyond 10 km, no sample.
    pub fn parse(text: &str) -> Result<GpsTrace, String> {
        let mut samples: Vec<(f64, [f64; 3])> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let v: Result<Vec<f64>, _> = line.split(',').map(|x| x.trim().parse::<f64>()).collect();
            let Ok(v) = v else {
                if samples.is_empty() && n == 0 {
                    continue; // a header
                }
                return Err(format!("line {}: not numbers: {line:?}", n + 1));
            };
            if v.len() != 4 || !v.iter().all(|x| x.is_finite()) {
                return Err(format!("line {}: expected t, dE, dN, dU", n + 1));
            }
            if v[1..].iter().any(|x| x.abs() > 1e4) {
                return Err(format!("line {}: an error beyond 10 km", n + 1));
            }
            if samples.last().is_some_and(|(t, _)| v[0] <= *t) {
                return Err(format!(
                    "line {}: time {} is not after the previous",
                    n + 1,
                    v[0]
                ));
            }
            if samples.len() == MAX_TRACE_SAMPLES {
                return Err(format!("more than {MAX_TRACE_SAMPLES} samples"));
            }
            samples.push((v[0], [v[1], v[2], v[3]]));
        }
        if samples.is_empty() {
            return Err("no sample".into());
        }
        Ok(GpsTrace { samples })
    }

    /// The error at `t` (east, north, up, m).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let i = self.samples.partition_point(|(s, _)| *s <= t);
        match (
            i.checked_sub(1).map(|j| self.samples[j]),
            self.samples.get(i),
        ) {
            (Some((t0, a)), Some(&(t1, b))) => {
                let s = (t - t0) / (t1 - t0);
                [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * s)
            }
            (Some((_, a)), None) => a,
            (None, Some(&(_, b))) => b,
            (None, None) => [0.0; 3],
        }
    }
}

impl Default for GpsConfig {
    fn default() -> Self {
        GpsConfig {
            horizontal: [1.0, 25.0],
            multipath_gain: 1.0,
            vertical_sigma: 2.0,
            utc_start: [10, 0, 0],
            date: [2010, 5, 21],
            latency_s: 0.2,
            trace: None,
            gst_factor: 1.0,
            velocity_sigma_m_s: 0.1,
        }
    }
}

/// The values of one simulated IMU sample, as written (before Float32 rounding).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedImu {
    /// Time, s.
    pub t: f64,
    /// SampleTimeFine, 10 kHz ticks.
    pub tick: u32,
    /// Device quaternion q_GS (w, x, y, z), with the simulated heading and tilt errors.
    pub q_gs: [f64; 4],
    /// True R_IG (without errors).
    pub r_ig_true: Rotation3<f64>,
    /// Acceleration, rate of turn, magnetic field (sensor frame).
    pub acc: Vector3<f64>,
    /// Rate of turn, rad/s.
    pub gyr: Vector3<f64>,
    /// Magnetic field, a.u.
    pub mag: Vector3<f64>,
}

/// The orientation errors beyond the thesis's heading model: tilt bias and drift,
/// magnetic patches, the AHRS's response to gyro bias steps.
struct ExtraErrors<'a> {
    imu: &'a ImuConfig,
    rng: Rng,
    roll: GaussMarkov,
    pitch: GaussMarkov,
    /// Orientation error integrated from the bias steps, G, rad.
    transient: Vector3<f64>,
}

impl<'a> ExtraErrors<'a> {
    fn new(imu: &'a ImuConfig, seed: u64) -> Self {
        let mut rng = Rng::new(seed, 11);
        let [sigma, tau] = imu.tilt_drift;
        let roll = GaussMarkov::new(tau, sigma, &mut rng);
        let pitch = GaussMarkov::new(tau, sigma, &mut rng);
        ExtraErrors {
            imu,
            rng,
            roll,
            pitch,
            transient: Vector3::zeros(),
        }
    }

    /// The bias of the steps before `t`, sensor frame, rad/s.
    fn bias_steps(&self, t: f64) -> Vector3<f64> {
        self.imu
            .gyro_bias_steps
            .iter()
            .filter(|b| b.t <= t)
            .map(|b| Vector3::from(b.rad_s))
            .sum()
    }

    /// The error rotation (in G) at `t` for a device at `p` whose true R_IG is `truth`.
    fn step(
        &mut self,
        t: f64,
        dt: f64,
        p: &Vector3<f64>,
        truth: &Rotation3<f64>,
    ) -> Rotation3<f64> {
        let i = self.imu;
        let roll = i.tilt_bias_deg[0] + self.roll.step(dt, 1.0, &mut self.rng);
        let pitch = i.tilt_bias_deg[1] + self.pitch.step(dt, 1.0, &mut self.rng);
        // The AHRS integrates the extra bias (rotated into G) and pulls the error back.
        let b_g = truth.inverse() * self.bias_steps(t);
        let [tau_tilt, tau_heading] = i.ahrs_correction_s;
        let e = &mut self.transient;
        e.x += (b_g.x - e.x / tau_tilt) * dt;
        e.y += (b_g.y - e.y / tau_tilt) * dt;
        e.z += (b_g.z - e.z / tau_heading) * dt;
        Rotation3::from_axis_angle(&Vector3::z_axis(), i.patch_heading_deg(p).to_radians())
            * Rotation3::from_scaled_axis(*e)
            * Rotation3::from_scaled_axis(Vector3::new(roll.to_radians(), pitch.to_radians(), 0.0))
    }
}

/// Writes the MTi stream: one MTData2 frame per sample (PacketCounter, SampleTimeFine,
/// UtcTime, Quaternion in G, Acceleration, RateOfTurn, MagneticField, StatusWord), none
/// during an [`EventKind::ImuOutage`]. Returns the bytes and the values written.
#[allow(clippy::too_many_arguments)]
pub fn imu_stream(
    trajectory: &Trajectory,
    scene: &Scene,
    ext: &Extrinsics,
    imu: &ImuConfig,
    gps: &GpsConfig,
    events: &[Event],
    duration_s: f64,
    seed: u64,
) -> (Vec<u8>, Vec<SimulatedImu>) {
    let mut rng = Rng::new(seed, 10);
    let mut extra = imu.has_extra_errors().then(|| ExtraErrors::new(imu, seed));
    let mut lagged: Option<Rotation3<f64>> = None;
    let mut values = Vec::new();
    let mut drift = GaussMarkov::new(imu.heading_drift[1], imu.heading_drift[0], &mut rng);
    let r_ci = ext.r_ci();
    let r_gw = ext.r_gw();
    let dt = 1.0 / imu.rate_hz;
    let n = (duration_s * imu.rate_hz).round() as usize + 1;
    let g = Vector3::new(0.0, 0.0, 9.81);
    let dip = 64.0_f64.to_radians();
    let m_g = Vector3::new(dip.cos(), 0.0, -dip.sin());
    let r_ig = |t: f64| r_ci.inverse() * trajectory.pose(t).r_cw * r_gw.inverse();
    let bias = Vector3::new(imu.gyro[1], -0.6 * imu.gyro[1], 0.4 * imu.gyro[1]);
    let mut out = Vec::with_capacity(n * 100);
    for k in 0..n {
        let t = k as f64 * dt;
        let truth = r_ig(t);
        let d = scene.distance_to_building(&trajectory.position(t));
        let heading = imu.heading_bias_deg
            + drift.step(dt, 1.0, &mut rng)
            + imu.magnetic_disturbance_deg * (-(d - 10.0).max(0.0) / 8.0).exp();
        let tilt = imu.tilt_noise_deg.to_radians();
        let err_g = Rotation3::from_axis_angle(&Vector3::z_axis(), heading.to_radians())
            * Rotation3::from_scaled_axis(Vector3::new(
                tilt * rng.normal(),
                tilt * rng.normal(),
                0.0,
            ));
        // The device believes G is turned by err_g.
        let mut measured = truth * err_g;
        if let Some(x) = extra.as_mut() {
            measured *= x.step(t, dt, &trajectory.position(t), &truth);
        }
        if imu.ahrs_lag_s > 0.0 {
            let a = dt / (imu.ahrs_lag_s + dt);
            let out = match lagged {
                Some(prev) => prev.try_slerp(&measured, a, 1e-12).unwrap_or(measured),
                None => measured,
            };
            lagged = Some(out);
            measured = out;
        }
        let r_gs = UnitQuaternion::from_rotation_matrix(&measured.inverse());
        // ω in the sensor frame: R_GI(t)ᵀ R_GI(t + dt) = R_IG(t) R_IG(t + dt)ᵀ = exp([ω] dt).
        let steps = extra
            .as_ref()
            .map_or_else(Vector3::zeros, |x| x.bias_steps(t));
        let omega = (truth * r_ig(t + dt).inverse()).scaled_axis() / dt
            + bias
            + steps
            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * imu.gyro[0];
        let p = |s: f64| trajectory.position(s);
        let acc_w = (p(t + dt) - 2.0 * p(t) + p(t - dt)) / (dt * dt);
        let acc_g = r_gw * acc_w;
        let acc = truth * (g + acc_g)
            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * imu.accel_noise;
        let mag = truth * m_g + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.005;
        let mut payload = [0u8; 160];
        let mut w = MtData2Writer::new(&mut payload);
        let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
        let tick = imu
            .first_tick
            .wrapping_add((k as u64 * 10_000 / imu.rate_hz as u64) as u32);
        let utc = utc_at(gps, t);
        let ok = w
            .unsigned(id(Quantity::PacketCounter), (k as u64) & 0xFFFF)
            .is_ok()
            && w.unsigned(id(Quantity::SampleTimeFine), u64::from(tick))
                .is_ok()
            && w.utc_time(&utc).is_ok()
            && w.reals(id(Quantity::Quaternion), &[r_gs.w, r_gs.i, r_gs.j, r_gs.k])
                .is_ok()
            && w.reals(id(Quantity::Acceleration), acc.as_slice()).is_ok()
            && w.reals(id(Quantity::RateOfTurn), omega.as_slice()).is_ok()
            && w.reals(id(Quantity::MagneticField), mag.as_slice()).is_ok()
            && w.unsigned(id(Quantity::StatusWord), 0b11).is_ok();
        // Every value is finite and within Float32 range by construction.
        debug_assert!(ok);
        let len = w.len();
        let mut frame = [0u8; 200];
        let silent = events
            .iter()
            .any(|e| e.active(t) && matches!(e.kind, EventKind::ImuOutage));
        if silent {
            continue;
        }
        if let Ok(m) = Message::MtData2(&payload[..len]).encode(relais_mti::BID_MASTER, &mut frame)
        {
            out.extend_from_slice(&frame[..m]);
        }
        values.push(SimulatedImu {
            t,
            tick,
            q_gs: [r_gs.w, r_gs.i, r_gs.j, r_gs.k],
            r_ig_true: truth,
            acc,
            gyr: omega,
            mag,
        });
    }
    (out, values)
}

fn utc_at(gps: &GpsConfig, t: f64) -> UtcTime {
    let [h, m, s] = gps.utc_start;
    let total = f64::from(h * 3600 + m * 60 + s) + t;
    let whole = total.floor();
    let secs = whole as u32;
    UtcTime {
        nanos: ((total - whole) * 1e9).round().min(999_999_999.0) as u32,
        calendar: CalendarTime {
            year: gps.date[0] as u16,
            month: gps.date[1] as u8,
            day: gps.date[2] as u8,
            hour: (secs / 3600 % 24) as u8,
            minute: (secs / 60 % 60) as u8,
            second: (secs % 60) as u8,
        },
        flags: 0b111,
    }
}

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}\r\n")
}

fn nmea_angle(deg: f64, degree_digits: usize) -> String {
    let a = deg.abs();
    let d = a.floor();
    let minutes = (a - d) * 60.0;
    format!("{:0w$}{:09.6}", d as u32, minutes, w = degree_digits)
}

/// One simulated fix: the true antenna position, its error and what was reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulatedFix {
    /// Time of the fix, s.
    pub t: f64,
    /// True antenna position, W.
    pub truth_w: [f64; 3],
    /// Reported position, W (NaN during outages).
    pub reported_w: [f64; 3],
    /// Horizontal σ reported in GST, m.
    pub sigma_m: f64,
}

/// Writes the GPS stream (1 Hz): GGA, GSA, GST, RMC per epoch; during an outage GGA has
/// quality 0 and empty positions. The error is `trace`'s when there is one, else the
/// Gauss–Markov model's. Returns the text and the fixes' ground truth.
///
/// # Errors
/// [`relais_geodesy::Error`] for an invalid origin.
#[allow(clippy::too_many_arguments)]
pub fn gps_stream(
    trajectory: &Trajectory,
    scene: &Scene,
    ext: &Extrinsics,
    gps: &GpsConfig,
    trace: Option<&GpsTrace>,
    events: &[Event],
    duration_s: f64,
    seed: u64,
) -> Result<(String, Vec<SimulatedFix>), relais_geodesy::Error> {
    let mut rng = Rng::new(seed, 20);
    // The velocity's noise has its own stream: the position errors do not depend on it.
    let mut velocity_rng = Rng::new(seed, 21);
    let (sigma, tau) = (gps.horizontal[0], gps.horizontal[1]);
    let mut ex = GaussMarkov::new(tau, sigma, &mut rng);
    let mut ey = GaussMarkov::new(tau, sigma, &mut rng);
    let mut ez = GaussMarkov::new(tau, gps.vertical_sigma, &mut rng);
    let mut text = String::new();
    let mut fixes = Vec::new();
    let lever = Vector3::from(ext.gps_lever_arm_c);
    let [y, mo, d] = gps.date;
    let mut t = 0.0;
    while t <= duration_s + 1e-9 {
        let pose = trajectory.pose(t);
        let antenna = pose.camera_centre() + pose.r_cw.inverse() * lever;
        let dist = scene.distance_to_building(&antenna);
        let scale = 1.0 + gps.multipath_gain * (-(dist - 15.0) / 10.0).exp().min(3.0);
        let mut err = Vector3::new(
            ex.step(1.0, scale, &mut rng),
            ey.step(1.0, scale, &mut rng),
            ez.step(1.0, 1.0, &mut rng),
        );
        if let Some(tr) = trace {
            // East, north, up → W.
            err = ext.r_ew().inverse() * Vector3::from(tr.at(t));
        }
        let mut outage = false;
        for e in events.iter().filter(|e| e.active(t)) {
            match e.kind {
                EventKind::GpsJump { offset_m } => {
                    err += Vector3::new(offset_m[0], offset_m[1], 0.0)
                }
                EventKind::GpsOutage => outage = true,
                _ => {}
            }
        }
        let reported = antenna + err;
        // The antenna's ground velocity (central difference over 0.1 s), in true east,
        // north, with the receiver's error.
        let antenna_at = |t: f64| {
            let p = trajectory.pose(t);
            p.camera_centre() + p.r_cw.inverse() * lever
        };
        let v_w = (antenna_at(t + 0.05) - antenna_at((t - 0.05).max(0.0)))
            / (t + 0.05 - (t - 0.05).max(0.0));
        let v_enu = ext.r_ew() * v_w;
        let sv = gps.velocity_sigma_m_s;
        let (ve, vn) = (
            v_enu.x + sv * velocity_rng.normal(),
            v_enu.y + sv * velocity_rng.normal(),
        );
        let knots = ve.hypot(vn) / (1852.0 / 3600.0);
        let course = ve.atan2(vn).to_degrees().rem_euclid(360.0);
        let utc = utc_at(gps, t);
        let c = &utc.calendar;
        let hms = format!("{:02}{:02}{:02}.00", c.hour, c.minute, c.second);
        let sigma_h = sigma * if trace.is_some() { 1.0 } else { scale } * gps.gst_factor;
        let date = format!("{:02}{:02}{:02}", d, mo, y % 100);
        if outage {
            text += &sentence(&format!("GPGGA,{hms},,,,,0,00,99.9,,M,,M,,"));
            text += &sentence("GPGSA,A,1,,,,,,,,,,,,,99.9,99.9,99.9");
            text += &sentence(&format!("GPRMC,{hms},V,,,,,,,{date},,,N"));
            fixes.push(SimulatedFix {
                t,
                truth_w: antenna.into(),
                reported_w: [f64::NAN; 3],
                sigma_m: f64::NAN,
            });
        } else {
            let geo = ext.to_geodetic(&reported)?;
            let (lat, lon) = (geo.latitude_deg(), geo.longitude_deg());
            let ns = if lat >= 0.0 { "N" } else { "S" };
            let ew = if lon >= 0.0 { "E" } else { "W" };
            let latf = nmea_angle(lat, 2);
            let lonf = nmea_angle(lon, 3);
            let msl = geo.height - ext.geoid_separation_m;
            let hdop = (0.9 + 0.3 * (scale - 1.0)).min(9.9);
            text += &sentence(&format!(
                "GPGGA,{hms},{latf},{ns},{lonf},{ew},2,09,{hdop:.1},{msl:.3},M,{:.3},M,3.0,0000",
                ext.geoid_separation_m
            ));
            text += &sentence(&format!(
                "GPGSA,A,3,02,04,05,09,12,17,24,25,29,,,,{:.1},{hdop:.1},{:.1}",
                hdop * 1.6,
                hdop * 1.3
            ));
            text += &sentence(&format!(
                "GPGST,{hms},{:.3},{:.3},{:.3},0.0,{sigma_h:.3},{sigma_h:.3},{:.3}",
                sigma_h * 1.4,
                sigma_h,
                sigma_h,
                gps.vertical_sigma * gps.gst_factor
            ));
            text += &sentence(&format!(
                "GPRMC,{hms},A,{latf},{ns},{lonf},{ew},{knots:.3},{course:.2},{date},,,D"
            ));
            fixes.push(SimulatedFix {
                t,
                truth_w: antenna.into(),
                reported_w: reported.into(),
                sigma_m: sigma_h,
            });
        }
        t += 1.0;
    }
    Ok((text, fixes))
}
