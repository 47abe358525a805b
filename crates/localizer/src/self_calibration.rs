//! Calibration in the loop: what the localizer was not given, found from its first
//! seconds of valid vision with the thesis's procedures (ch. 4, `relais-handeye`).
//!
//! - R_CI and R_GW: orientation pairs (R_CW from vision, R_IG from the MTi) at the
//!   accepted vision frames; gravity alignment of the verticals (eq. 4.24, solved as
//!   Wahba's problem) then Gauss–Newton on whole rotations. R_GW alone (R_CI given) is the
//!   mean angle of R_IGᵀ R_CIᵀ R_CW over the pairs (eq. 4.25).
//! - Lambert-93 → W: the GPS fixes against the vision camera centres at the fixes' times,
//!   a rigid plane registration (Umeyama in 2-D, no scale: both are metric).
//!
//! Assumptions, and what happens when they fail:
//! - The device tilts in at least two directions while vision is valid (a hand-held
//!   tablet sways by a degree or two): R_CI needs [`SelfCalibrationConfig::min_tilt_spread_deg`]
//!   between the IMU's verticals. A device on a tripod, or a robot driving on flat ground,
//!   never gets there: R_CI stays unknown, reported so, and the IMU is not used.
//! - The path walked while vision is valid spans [`SelfCalibrationConfig::min_path_m`]:
//!   the registration's angle is the GPS error over the path's extent, so a standing user
//!   gets no registration (and no GPS assistance) rather than a wrong one. Its error
//!   shrinks as the path grows: the fit is redone as pairs arrive, up to
//!   [`SelfCalibrationConfig::max_fixes`].
//! - The GPS antenna is near the camera (the lever arm, centimetres, is ignored).
//!
//! Memory: the pairs (at most 1000), the last 64–128 vision positions and the fixes of
//! the last second are kept in vectors that stop growing at those sizes.

use nalgebra::{Rotation3, Vector2, Vector3};
use relais_geodesy::GridToLocal;
use relais_handeye::{
    imu_camera_gravity, refine_imu_camera, register_umeyama_2d, theta_gw, ImuCamera,
    OrientationPair,
};
use relais_pose_oi::Pose;

/// Vision positions kept for pairing with GPS fixes (at 10 fps, 6 s).
const TRACK_KEPT: usize = 64;
/// Most orientation pairs kept while R_CI is not found (at 10 fps, 100 s).
const MAX_PAIRS: usize = 1000;

/// What the localizer must estimate instead of being given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Unknowns {
    /// R_CI (then R_GW is estimated with it).
    pub r_ci: bool,
    /// R_GW.
    pub r_gw: bool,
    /// The Lambert-93 → W registration: the GPS fixes given to the localizer are then in
    /// Lambert-93 (easting, northing) and mapped by the estimate.
    pub lambert_to_w: bool,
}

impl Unknowns {
    /// Whether anything is unknown.
    pub fn any(&self) -> bool {
        self.r_ci || self.r_gw || self.lambert_to_w
    }
}

/// Settings of the calibration in the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfCalibrationConfig {
    /// Orientation pairs before R_CI is estimated (default 30: 3 s of vision at 10 fps).
    pub min_pairs: usize,
    /// Smallest angle between the IMU verticals of the pairs for R_CI, degrees (default
    /// 1.5: the rotation about a single vertical direction is not observable).
    pub min_tilt_spread_deg: f64,
    /// Largest RMS residual of an accepted R_CI / R_GW estimate, degrees (default 1.5).
    pub max_residual_deg: f64,
    /// GPS fixes paired with vision before the registration is estimated (default 10).
    pub min_fixes: usize,
    /// Smallest extent of the vision path over those fixes, m (default 4).
    pub min_path_m: f64,
    /// Fixes after which the registration is frozen (default 60).
    pub max_fixes: usize,
    /// Largest distance in time between a fix and the vision pose it is paired with, s
    /// (default 0.15).
    pub max_pair_dt_s: f64,
}

impl Default for SelfCalibrationConfig {
    fn default() -> Self {
        SelfCalibrationConfig {
            min_pairs: 30,
            min_tilt_spread_deg: 1.5,
            max_residual_deg: 1.5,
            min_fixes: 10,
            min_path_m: 4.0,
            max_fixes: 60,
            max_pair_dt_s: 0.15,
        }
    }
}

/// What the calibration in the loop found, and when (scenario clock, s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Found {
    /// R_CI and R_GW (with the residual over the pairs) and the time.
    pub imu_camera: Option<(f64, ImuCamera)>,
    /// The registration, its RMS residual (m), the fixes it rests on, and the time.
    pub lambert_to_w: Option<(f64, GridToLocal, f64, usize)>,
}

/// The running estimation.
#[derive(Debug, Clone)]
pub(crate) struct SelfCalibration {
    unknowns: Unknowns,
    config: SelfCalibrationConfig,
    given_r_ci: Rotation3<f64>,
    pairs: Vec<OrientationPair>,
    /// Vision camera centres (t, x, y) at accepted frames.
    track: Vec<(f64, Vector2<f64>)>,
    /// GPS fixes in Lambert-93 paired with vision, and the vision position.
    matched: Vec<(Vector2<f64>, Vector2<f64>)>,
    /// Lambert fixes not yet paired (t, easting, northing).
    waiting: Vec<(f64, Vector2<f64>)>,
    pub(crate) found: Found,
    imu_done: bool,
}

impl SelfCalibration {
    pub(crate) fn new(
        unknowns: Unknowns,
        config: SelfCalibrationConfig,
        given_r_ci: Rotation3<f64>,
    ) -> Self {
        SelfCalibration {
            unknowns,
            config,
            given_r_ci,
            pairs: Vec::new(),
            track: Vec::new(),
            matched: Vec::new(),
            waiting: Vec::new(),
            found: Found::default(),
            imu_done: !(unknowns.r_ci || unknowns.r_gw),
        }
    }

    /// The estimated registration, when the registration is estimated and found.
    pub(crate) fn registration(&self) -> Option<GridToLocal> {
        self.found.lambert_to_w.map(|(_, r, _, _)| r)
    }

    /// Whether the registration is estimated here (the fixes are in Lambert-93).
    pub(crate) fn estimates_registration(&self) -> bool {
        self.unknowns.lambert_to_w
    }

    /// A GPS fix (Lambert-93) arrived at `t`.
    pub(crate) fn fix(&mut self, t: f64, lambert: Vector2<f64>) {
        if self.unknowns.lambert_to_w && self.matched.len() < self.config.max_fixes {
            self.waiting.push((t, lambert));
        }
    }

    /// A valid vision pose at `t` with the IMU orientation then; returns a new IMU ↔
    /// camera calibration when one was found in this frame.
    pub(crate) fn vision(
        &mut self,
        t: f64,
        pose: &Pose,
        r_ig: Option<Rotation3<f64>>,
    ) -> Option<ImuCamera> {
        let c = pose.camera_centre();
        // Fixes pair with the last second or so of vision: the track is kept short.
        if self.track.len() >= 2 * TRACK_KEPT {
            self.track.drain(..TRACK_KEPT);
        }
        self.track.push((t, c.xy()));
        self.pair_fixes(t);
        let r_ig = r_ig.filter(|_| !self.imu_done)?;
        // A device that never tilts enough never gives R_CI: the oldest pairs make room.
        if self.pairs.len() >= MAX_PAIRS {
            self.pairs.drain(..MAX_PAIRS / 2);
        }
        self.pairs.push(OrientationPair {
            r_cw: pose.r_cw,
            r_ig,
        });
        let found = self.imu_camera()?;
        self.imu_done = true;
        self.found.imu_camera = Some((t, found));
        Some(found)
    }

    fn imu_camera(&self) -> Option<ImuCamera> {
        let n = self.pairs.len();
        if !self.unknowns.r_ci {
            // R_GW alone: the circular mean of the per-pair angles, from a few pairs.
            if n < 5 {
                return None;
            }
            let (s, c) = self.pairs.iter().fold((0.0, 0.0), |(s, c), p| {
                let th = theta_gw(p, &self.given_r_ci);
                (s + th.sin(), c + th.cos())
            });
            let theta = s.atan2(c);
            let start = ImuCamera {
                r_ci: self.given_r_ci,
                r_gw: Rotation3::from_axis_angle(&Vector3::z_axis(), theta),
                theta_gw_deg: theta.to_degrees(),
                theta_spread_deg: 0.0,
                residual_deg: 0.0,
            };
            return Some(with_residual(&self.pairs, start));
        }
        if n < self.config.min_pairs || self.tilt_spread_deg() < self.config.min_tilt_spread_deg {
            return None;
        }
        let start = imu_camera_gravity(&self.pairs).ok()?;
        let refined = refine_imu_camera(&self.pairs, &start, 30).ok()?;
        let refined = with_residual(&self.pairs, refined);
        (refined.residual_deg <= self.config.max_residual_deg).then_some(refined)
    }

    /// Largest angle between two of the IMU's verticals (third columns of R_IG), degrees.
    fn tilt_spread_deg(&self) -> f64 {
        let verticals: Vec<Vector3<f64>> = self
            .pairs
            .iter()
            .map(|p| p.r_ig.matrix().column(2).into_owned())
            .collect();
        let mean = verticals.iter().sum::<Vector3<f64>>().normalize();
        verticals
            .iter()
            .map(|v| v.dot(&mean).clamp(-1.0, 1.0).acos().to_degrees())
            .fold(0.0, f64::max)
            * 2.0
    }

    /// Pairs each waiting fix with the vision track around its time, and fits the
    /// registration when there are enough.
    fn pair_fixes(&mut self, now: f64) {
        if !self.unknowns.lambert_to_w || self.matched.len() >= self.config.max_fixes {
            return;
        }
        let dt = self.config.max_pair_dt_s;
        let mut fresh = false;
        let mut still = Vec::new();
        for (tf, l) in self.waiting.drain(..) {
            let near = self
                .track
                .iter()
                .rev()
                .take(TRACK_KEPT)
                .min_by(|a, b| (a.0 - tf).abs().total_cmp(&(b.0 - tf).abs()))
                .filter(|(tv, _)| (tv - tf).abs() <= dt);
            match near {
                Some((_, xy)) => {
                    self.matched.push((l, *xy));
                    fresh = true;
                }
                // Not yet seen by vision: kept a second, then given up.
                None if tf > now - 1.0 => still.push((tf, l)),
                None => {}
            }
        }
        self.waiting = still;
        if fresh {
            self.fit_registration(now);
        }
    }

    fn fit_registration(&mut self, now: f64) {
        let n = self.matched.len();
        if n < self.config.min_fixes {
            return;
        }
        let cam: Vec<Vector2<f64>> = self.matched.iter().map(|m| m.1).collect();
        let mean = cam.iter().sum::<Vector2<f64>>() / n as f64;
        let extent = cam.iter().map(|c| (c - mean).norm()).fold(0.0, f64::max) * 2.0;
        if extent < self.config.min_path_m {
            return;
        }
        // Lambert coordinates relative to the first fix (millions of metres otherwise).
        let origin = self.matched[0].0;
        let gps: Vec<Vector2<f64>> = self.matched.iter().map(|m| m.0 - origin).collect();
        let Ok(reg) = register_umeyama_2d(&gps, &cam, false) else {
            return;
        };
        let angle = reg.r[(1, 0)].atan2(reg.r[(0, 0)]);
        let grid = GridToLocal {
            origin: [origin.x, origin.y],
            angle_deg: angle.to_degrees(),
            t: [reg.t.x, reg.t.y],
        };
        self.found.lambert_to_w = Some((now, grid, reg.rms.norm(), n));
    }
}

fn with_residual(pairs: &[OrientationPair], mut c: ImuCamera) -> ImuCamera {
    let sq: f64 = pairs
        .iter()
        .map(|p| {
            let pred = c.r_ci * p.r_ig * c.r_gw;
            let e = (p.r_cw * pred.inverse()).angle().to_degrees();
            e * e
        })
        .sum();
    c.residual_deg = (sq / pairs.len().max(1) as f64).sqrt();
    c
}
