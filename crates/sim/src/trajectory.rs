//! A walking user holding a tablet at eye height in front of the building: smooth path
//! with pauses, head/hand sway, a walking bob, and the scripted abrupt swings of the
//! scenario's events.

use nalgebra::{Rotation3, Vector3};
use relais_pose_oi::Pose;
use serde::{Deserialize, Serialize};

use crate::events::{Event, EventKind};

/// Trajectory parameters (all deterministic; the seed moves the phases).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Centre of the walk, W metres (x, y).
    pub centre: [f64; 2],
    /// Half extents of the walk along x and y, m.
    pub extent: [f64; 2],
    /// Periods of the x and y motions, s.
    pub periods: [f64; 2],
    /// Eye height, m.
    pub eye_height: f64,
    /// Point the user looks at, W, and how far it wanders (x, z), m.
    pub target: [f64; 3],
    /// Wander of the target along x and z, m.
    pub target_wander: [f64; 2],
    /// Pauses: (start, end) s, the user stands still.
    pub pauses: Vec<[f64; 2]>,
    /// Sway amplitude (yaw, pitch, roll), degrees.
    pub sway_deg: [f64; 3],
    /// Phase offset from the seed, rad.
    pub phase: f64,
}

impl TrajectoryConfig {
    /// The default walk in front of the default building.
    pub fn default_walk(seed: u64) -> Self {
        TrajectoryConfig {
            centre: [13.0, -27.0],
            extent: [7.0, 3.0],
            periods: [80.0, 47.0],
            eye_height: 1.6,
            target: [12.5, 0.0, 6.0],
            target_wander: [4.0, 1.0],
            pauses: vec![[14.0, 17.0], [35.0, 38.0]],
            sway_deg: [1.2, 0.8, 1.5],
            phase: (seed % 1000) as f64 * 0.001 * core::f64::consts::TAU,
        }
    }
}

/// The trajectory of a scenario.
#[derive(Debug, Clone)]
pub struct Trajectory {
    config: TrajectoryConfig,
    swings: Vec<(f64, f64, f64)>,
}

/// Duration of the slow-down before and the restart after a pause, s.
const PAUSE_RAMP_S: f64 = 1.0;

fn smooth_bump(t: f64, start: f64, end: f64) -> f64 {
    if t <= start || t >= end {
        return 0.0;
    }
    let s = (t - start) / (end - start);
    (core::f64::consts::PI * s).sin().powi(2)
}

impl Trajectory {
    /// The trajectory of `config` with the abrupt swings of `events`.
    pub fn new(config: TrajectoryConfig, events: &[Event]) -> Self {
        let swings = events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::AbruptMotion { yaw_deg } => Some((e.start, e.end, yaw_deg)),
                _ => None,
            })
            .collect();
        Trajectory { config, swings }
    }

    /// Walking time: real time minus the time spent in pauses, with 1 s smooth
    /// slow-downs and restarts so velocity and acceleration stay continuous.
    fn walk_time(&self, t: f64) -> f64 {
        let r = PAUSE_RAMP_S;
        // ∫₀ˣ smoothstep = x³ − x⁴ / 2.
        let f = |x: f64| x * x * x - 0.5 * x * x * x * x;
        let paused: f64 = self
            .config
            .pauses
            .iter()
            .map(|p| {
                let (a, b) = (p[0], p[1]);
                if t < a - r {
                    0.0
                } else if t < a {
                    r * f((t - a + r) / r)
                } else if t < b {
                    0.5 * r + (t - a)
                } else if t < b + r {
                    0.5 * r + (b - a) + r * (0.5 - f((b + r - t) / r))
                } else {
                    r + (b - a)
                }
            })
            .sum();
        t - paused
    }

    /// Walking speed factor in [0, 1] (0 while paused).
    fn pace(&self, t: f64) -> f64 {
        let r = PAUSE_RAMP_S;
        let s = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        self.config
            .pauses
            .iter()
            .map(|p| 1.0 - s((t - p[0] + r) / r).min(s((p[1] + r - t) / r)))
            .fold(1.0, f64::min)
    }

    /// Camera centre at `t`, W metres.
    pub fn position(&self, t: f64) -> Vector3<f64> {
        let c = &self.config;
        let s = self.walk_time(t);
        let tau = core::f64::consts::TAU;
        let bob = 0.015 * self.pace(t) * (tau * 1.8 * s).sin();
        Vector3::new(
            c.centre[0] + c.extent[0] * (tau * s / c.periods[0] + c.phase).sin(),
            c.centre[1] + c.extent[1] * (tau * s / c.periods[1] + 2.0 * c.phase).sin(),
            c.eye_height + bob,
        )
    }

    /// Camera pose (R_CW, t_CW) at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let c = &self.config;
        let tau = core::f64::consts::TAU;
        let centre = self.position(t);
        let target = Vector3::new(
            c.target[0] + c.target_wander[0] * (tau * t / 53.0 + c.phase).sin(),
            c.target[1],
            c.target[2] + c.target_wander[1] * (tau * t / 31.0).sin(),
        );
        let z = (target - centre).normalize();
        let x = z.cross(&Vector3::z()).normalize();
        let y = z.cross(&x);
        let r_wc = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
        let d = c.sway_deg.map(f64::to_radians);
        let yaw = d[0] * ((0.7 * t + c.phase).sin() + 0.5 * (1.9 * t).sin())
            + self
                .swings
                .iter()
                .map(|&(a, b, deg)| deg.to_radians() * smooth_bump(t, a, b))
                .sum::<f64>();
        let pitch = d[1] * ((0.5 * t).sin() + 0.4 * (2.3 * t + 1.0).sin());
        let roll = d[2] * (0.35 * t + 0.5).sin();
        // Sway in the camera frame: yaw about y (down), pitch about x, roll about z.
        let sway = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        let r_cw = sway.inverse() * r_wc.inverse();
        Pose::new(r_cw, -(r_cw * centre))
    }
}
