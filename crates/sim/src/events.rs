//! Scripted failure events of thesis §5.4.3 and what they do to a frame.

use nalgebra::{Rotation3, Vector3};
use relais_pose_oi::Pose;
use serde::{Deserialize, Serialize};

use crate::render::{Effects, Occluder};

/// What happens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum EventKind {
    /// A passer-by (a rectangle `width_px` wide) crosses the image from left to right.
    PartialOcclusion {
        /// Width, px.
        width_px: f64,
    },
    /// Something covers the whole façade (the image except a `margin_px` border).
    TotalOcclusion {
        /// Uncovered border, px.
        margin_px: f64,
    },
    /// Brightness drop: gain and gamma, reached after a 0.5 s ramp.
    Brightness {
        /// Gain at the bottom of the drop.
        gain: f64,
        /// Gamma at the bottom of the drop.
        gamma: f64,
    },
    /// A fast swing of the tablet (yaw, degrees, there and back) with motion blur.
    AbruptMotion {
        /// Peak yaw offset, degrees.
        yaw_deg: f64,
    },
    /// A hand near the lens: an ellipse covering the lower right of the image.
    Hand {
        /// Fraction of the image width the ellipse spans.
        size: f64,
    },
    /// The GPS position jumps by (east, north) metres (multipath on a façade).
    GpsJump {
        /// Jump, W metres (x, y).
        offset_m: [f64; 2],
    },
    /// No GPS fix.
    GpsOutage,
    /// No MTi data (the cable, the driver): the stream has a gap.
    ImuOutage,
    /// The image turns away from the truth at a constant rate about the vertical through
    /// the camera (degrees per second from `start`), the IMU and GPS following the truth:
    /// what a tracker sliding along a façade shows the pose solver.
    VisionDrift {
        /// Yaw rate of the seen view against the true one, degrees per second.
        deg_per_s: f64,
    },
    /// The image is seen from the true camera centre shifted by (x, y) W metres, the IMU
    /// and GPS following the truth: a vision lock on the neighbouring bay.
    VisionShift {
        /// Shift of the seen view, W metres.
        offset_m: [f64; 2],
    },
    /// The user aligns the wireframe again at `start` (with the scenario's `init` error):
    /// thesis transitions (5)/(6) to initialisation. `end` is not used.
    UserReinit,
}

/// An event with its interval, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
    /// What.
    pub kind: EventKind,
}

impl Event {
    /// Whether `t` is inside the event.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }

    /// The events of the default scenario (60 s).
    pub fn default_script() -> Vec<Event> {
        let e = |start, end, kind| Event { start, end, kind };
        vec![
            e(9.0, 13.0, EventKind::PartialOcclusion { width_px: 300.0 }),
            e(19.0, 23.0, EventKind::TotalOcclusion { margin_px: 0.0 }),
            e(
                25.0,
                28.0,
                EventKind::GpsJump {
                    offset_m: [3.5, -2.0],
                },
            ),
            e(
                29.0,
                33.0,
                EventKind::Brightness {
                    gain: 0.4,
                    gamma: 1.5,
                },
            ),
            e(39.0, 40.2, EventKind::AbruptMotion { yaw_deg: 28.0 }),
            e(43.0, 46.0, EventKind::GpsOutage),
            e(48.0, 51.0, EventKind::Hand { size: 0.55 }),
        ]
    }

    /// Whether the event makes the image unusable for vision for most of its span
    /// (used by reports to shade the expected assistance periods).
    pub fn affects_vision(&self) -> bool {
        !matches!(
            self.kind,
            EventKind::GpsJump { .. }
                | EventKind::GpsOutage
                | EventKind::ImuOutage
                | EventKind::UserReinit
        )
    }
}

/// The pose the image of time `t` is rendered from: the true `pose` turned and shifted
/// by the active [`EventKind::VisionDrift`] and [`EventKind::VisionShift`] events.
pub(crate) fn seen_pose(events: &[Event], t: f64, pose: &Pose) -> Pose {
    let mut r_cw = pose.r_cw;
    let mut c = pose.camera_centre();
    for e in events.iter().filter(|e| e.active(t)) {
        match e.kind {
            EventKind::VisionDrift { deg_per_s } => {
                let yaw = (deg_per_s * (t - e.start)).to_radians();
                // R_WC' = Rz(yaw) R_WC.
                r_cw *= Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw);
            }
            EventKind::VisionShift { offset_m } => {
                c += Vector3::new(offset_m[0], offset_m[1], 0.0);
            }
            _ => {}
        }
    }
    Pose::new(r_cw, -(r_cw * c))
}

/// The effects of `events` on the frame at `t` for an image `width` × `height`.
pub fn effects_at(events: &[Event], t: f64, width: f64, height: f64) -> Effects {
    let mut fx = Effects::default();
    for e in events.iter().filter(|e| e.active(t)) {
        let s = (t - e.start) / (e.end - e.start);
        match e.kind {
            EventKind::PartialOcclusion { width_px } => {
                let x0 = -width_px + s * (width + width_px);
                fx.occluders.push(Occluder::Rect {
                    x0,
                    y0: 0.0,
                    x1: x0 + width_px,
                    y1: height,
                });
            }
            EventKind::TotalOcclusion { margin_px } => fx.occluders.push(Occluder::Rect {
                x0: margin_px,
                y0: margin_px,
                x1: width - margin_px,
                y1: height - margin_px,
            }),
            EventKind::Brightness { gain, gamma } => {
                let ramp = ((t - e.start) / 0.5).min((e.end - t) / 0.5).clamp(0.0, 1.0);
                fx.gain = 1.0 + (gain - 1.0) * ramp;
                fx.gamma = 1.0 + (gamma - 1.0) * ramp;
            }
            EventKind::Hand { size } => fx.occluders.push(Occluder::Ellipse {
                cx: width * 0.85,
                cy: height * 0.85,
                rx: width * size * 0.5,
                ry: height * size * 0.6,
            }),
            EventKind::AbruptMotion { .. }
            | EventKind::GpsJump { .. }
            | EventKind::GpsOutage
            | EventKind::ImuOutage
            | EventKind::VisionDrift { .. }
            | EventKind::VisionShift { .. }
            | EventKind::UserReinit => {}
        }
    }
    fx
}
