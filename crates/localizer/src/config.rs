//! What the localizer is given: camera, calibration, model, settings.

use nalgebra::{Rotation3, Vector3};
use relais_features::surf::Descriptor;
use relais_geodesy::GridToLocal;

/// The sensors' calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// R_CI: IMU → camera.
    pub r_ci: Rotation3<f64>,
    /// Initial R_GW angle about z, degrees (refined online).
    pub r_gw_deg: f64,
    /// Lambert-93 → W.
    pub lambert_to_w: GridToLocal,
    /// Camera height above the ground of W, m.
    pub eye_height_m: f64,
    /// t = SampleTimeFine / 10⁴ − offset, s.
    pub imu_clock_offset_s: f64,
    /// GPS latency, s.
    pub gps_latency_s: f64,
    /// UTC seconds of the day at t = 0.
    pub utc_start_s: f64,
}

impl Calibration {
    /// The calibration of sensors that are not there, or share the camera's frames:
    /// R_CI identity, R_GW 0°, Lambert-93 → W the identity, a 1.6 m eye height, no clock
    /// offset, latency or UTC start.
    pub fn identity() -> Calibration {
        Calibration {
            r_ci: Rotation3::identity(),
            r_gw_deg: 0.0,
            lambert_to_w: GridToLocal {
                origin: [0.0; 2],
                angle_deg: 0.0,
                t: [0.0; 2],
            },
            eye_height_m: 1.6,
            imu_clock_offset_s: 0.0,
            gps_latency_s: 0.0,
            utc_start_s: 0.0,
        }
    }
}

/// A model point: its position, its façade (a plane of the model), and its reference
/// SURF descriptor (upright, at [`Settings::descriptor_scale`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelPoint {
    /// Position, W m.
    pub p_w: Vector3<f64>,
    /// Plane index (points of one plane share a homography at re-initialisation).
    pub plane: usize,
    /// Reference descriptor, if the point was visible in the reference view.
    pub descriptor: Option<Descriptor>,
}

/// Pipeline settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Search radius around each projected model point at initialisation, px.
    pub init_zone_px: f32,
    /// Harris corners considered per zone.
    pub init_corners: usize,
    /// SURF scale of the descriptors taken at corners (the model's reference scale).
    pub descriptor_scale: f32,
    /// Largest descriptor distance accepted at initialisation.
    pub max_descriptor_distance: f32,
    /// Minimum trace(P_pre P⁻¹) for the initial pose (3.95 ≈ 12°, thesis eq. 2.5).
    pub init_min_trace: f64,
    /// RANSAC inlier threshold on the reprojection error, px.
    pub ransac_threshold_px: f64,
    /// Smallest pixel σ a vision pose's covariance is computed with, px (default 0.1):
    /// the accuracy assumed of a tracked corner against its model point, whatever the
    /// residuals of one frame say (they do not see errors a point keeps from frame to
    /// frame, such as its corner's offset from the model point).
    pub pose_sigma_floor_px: f64,
    /// Without an assistance pose (no GPS fix, or no IMU) the coast's pose is shown while
    /// the accelerometer measures the motion and its horizontal σ (larger axis) is at most
    /// this, m (default 1.0: about 60 px at 15 m with a 1000 px focal length); beyond, the
    /// last pose is held and said to be.
    pub coast_max_sigma_m: f64,
    /// KLT forward–backward threshold, px.
    pub klt_fb_px: f32,
    /// Use the gain/bias photometric model in KLT.
    pub klt_photometric: bool,
    /// Predict each point's displacement from the IMU rotation between frames.
    pub klt_imu_hints: bool,
    /// Re-acquire model points lost by KLT near their projection by a valid pose.
    pub reacquire: bool,
    /// Zone radius around a point in the reference view at re-initialisation, px.
    pub reinit_reference_zone_px: f32,
    /// Zone radius around a point projected with the assistance pose, px (default 75).
    /// Narrower than the assistance's error, the zones hold the neighbouring façade bay's
    /// look-alike corners and not the point's own: with 50 px, on the default walk of
    /// scenario seed 5 (assistance 74 px off after the total occlusion) the
    /// re-initialisation locked onto the next bay, 3.75 m off, and 202 corrupted vision
    /// poses were accepted (on the 1.7× faster walk seeds 1, 2 and 4: 346, 135 and 27).
    /// With 75 px only the faster walk of seed 2 still did (123), and since
    /// [`Settings::reinit_min_support`]'s checks none of seeds 1–6 and 2010 does on either
    /// walk, with 75 or 50 px.
    pub reinit_zone_px: f32,
    /// Zone radius of a second try in the same frame when the zones of
    /// [`Settings::reinit_zone_px`] give no pose, px (default 40; `None`, or a radius not
    /// below `reinit_zone_px`: no second try).
    /// Seen from another direction than the reference view, a wide zone's look-alike window
    /// corners make the descriptor matches ambiguous: on scenario seed 2 walked 5× faster,
    /// after the abrupt motion the camera looked at the façade 7–19° away from the
    /// reference view's direction (and up to 1.25× as far), and every try in 75 px zones
    /// failed for 8.5 s (4–6 homography inliers, no candidate), also with the assistance
    /// only 5–12 px off; 40 px zones found the pose 0.7 s after the event (1.0 s since the
    /// SURF descriptor takes the signed square roots of its sums).
    pub reinit_narrow_zone_px: Option<f32>,
    /// Share of the model points in view that a re-initialised pose must find at their
    /// projection ([`Vision::model_support`](crate::Vision::model_support): a Harris
    /// corner within 2 px whose descriptor is within `max_descriptor_distance` of the
    /// point's), default 0.75; below it the pose is dropped and the next frame tries
    /// again. Before this check the pose's shifts by the model's own spacing are
    /// tried ([`Vision::best_lattice_shift`](crate::Vision::best_lattice_shift)), and one
    /// that more points bear out replaces it. Measured with corners alone, before the
    /// descriptor condition: right re-initialisations on scenario seeds 1–6 and 2010 found
    /// all the points in view after the total occlusion and 78–100 % during the partial
    /// one; the pose that locked onto the next bay after the total occlusion of seed 2's
    /// faster walk found 67 %. Right matches lie 0.15–0.39 from the model's descriptors,
    /// a window frame's T-junctions (where a pose half a window off puts the crosses)
    /// 1.0–1.2 (both from the re-initialisations of two replays).
    pub reinit_min_support: f64,
    /// No re-initialisation attempt while the IMU turns faster than this, °/s: the frame
    /// is motion-blurred and fresh detections on it are biased.
    pub reinit_max_rate_deg_s: f64,
    /// Lowe ratio of the re-initialisation's descriptor matches (mutual nearest
    /// neighbours between the reference view's zones and the frame's), default 0.8.
    pub reinit_match_ratio: f32,
    /// Fewest matches, and homography inliers, a façade plane needs before its
    /// homography carries the reference view's points into the frame (default 8: a
    /// homography has 8 degrees of freedom).
    pub reinit_min_plane_matches: usize,
    /// Inlier threshold of the re-initialisation's homographies, px (default 3).
    pub reinit_homography_px: f64,
    /// RANSAC iterations of each of those homographies (default 500).
    pub reinit_homography_iterations: usize,
    /// Largest distance between a point carried by a homography and the frame's corner
    /// it is snapped to, px (default 3).
    pub reinit_snap_px: f64,
    /// With a locator ([`VisionModel`](crate::VisionModel)), a tracked pose resting on
    /// fewer points than this (default 20) is replaced by the frame's located pose when
    /// one is found: a pose from a few points is poorly determined (its error grows as
    /// the points thin out and crowd), and tracked points are only lost, never gained
    /// back far from their projection. Not used without a locator.
    pub relocate_below_points: usize,
    /// Seed of the RANSAC generators.
    pub seed: u64,
    /// The output pose when vision is not valid (default: [`Fallback::Coast`]).
    pub fallback: Fallback,
}

/// What the localizer shows while vision is not valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fallback {
    /// The thesis's supplementation: the assistance pose (GPS + IMU + GP) as it is.
    Thesis,
    /// The last vision pose carried by the IMU's rotation, its position by a filter that
    /// hands over from the vision velocity to the GPS corrected by its learned error
    /// ([`crate::coast`]); the re-initialisation starts from it too.
    Coast(crate::coast::CoastConfig),
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            init_zone_px: 40.0,
            init_corners: 8,
            descriptor_scale: 1.6,
            max_descriptor_distance: 0.5,
            init_min_trace: 3.95,
            ransac_threshold_px: 2.0,
            pose_sigma_floor_px: 0.1,
            coast_max_sigma_m: 1.0,
            klt_fb_px: 1.0,
            klt_photometric: true,
            klt_imu_hints: true,
            reacquire: true,
            reinit_reference_zone_px: 26.0,
            reinit_zone_px: 75.0,
            reinit_narrow_zone_px: Some(40.0),
            reinit_min_support: 0.75,
            reinit_max_rate_deg_s: 20.0,
            reinit_match_ratio: 0.8,
            reinit_min_plane_matches: 8,
            reinit_homography_px: 3.0,
            reinit_homography_iterations: 500,
            reinit_snap_px: 3.0,
            relocate_below_points: 20,
            fallback: Fallback::Coast(crate::coast::CoastConfig::default()),
            seed: 0x5EED,
        }
    }
}
