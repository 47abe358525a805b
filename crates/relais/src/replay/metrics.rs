//! Errors against the truth, per frame and aggregated into the quality bars.

use nalgebra::Vector3;
use relais_camera_model::Camera;
use relais_localizer::FrameRecord;
use relais_pose_oi::{rotation_angle, Pose};
use relais_sim::ScenarioFiles;
use relais_supply_fsm::{Source, State};

/// Errors of one frame (NaN where there is no pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMetrics {
    /// Registration error of the output pose: model points projected with it vs with the
    /// truth, mean over the points visible in the true view, px.
    pub registration_px: f64,
    /// Camera-centre error of the output pose, m.
    pub position_m: f64,
    /// Orientation error of the output pose, degrees.
    pub orientation_deg: f64,
    /// Registration error of the assistance pose, px.
    pub assistance_px: f64,
    /// Position error of the assistance pose, m.
    pub assistance_m: f64,
    /// Registration error of the Kalman-filter baseline, px.
    pub ekf_px: f64,
    /// Position error of the baseline, m.
    pub ekf_m: f64,
    /// Normalised estimation error squared of the output's camera centre against its
    /// reported covariance (χ², 3 degrees of freedom, when the covariance is honest).
    pub nees: f64,
}

fn registration(
    camera: &Camera,
    points: &[Vector3<f64>],
    truth: &Pose,
    pose: Option<&Pose>,
) -> f64 {
    let Some(pose) = pose else {
        return f64::NAN;
    };
    let (mut sum, mut n) = (0.0, 0);
    for p in points {
        let Ok(a) = camera.project(&truth.transform(p)) else {
            continue;
        };
        if !camera.contains(&a) {
            continue;
        }
        let q = pose.transform(p);
        let err = match camera.project(&q) {
            Ok(b) if q.z > 0.0 => (a - b).norm().min(1000.0),
            _ => 1000.0,
        };
        sum += err;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / f64::from(n)
    }
}

fn position(truth: &Pose, pose: Option<&Pose>) -> f64 {
    pose.map_or(f64::NAN, |p| {
        (p.camera_centre() - truth.camera_centre()).norm()
    })
}

impl FrameMetrics {
    /// The errors of `rec` against `truth`.
    pub fn new(camera: &Camera, points: &[Vector3<f64>], truth: &Pose, rec: &FrameRecord) -> Self {
        let out = rec.output.pose.as_ref();
        FrameMetrics {
            registration_px: registration(camera, points, truth, out),
            position_m: position(truth, out),
            orientation_deg: out.map_or(f64::NAN, |p| {
                rotation_angle(&p.r_cw, &truth.r_cw).to_degrees()
            }),
            assistance_px: registration(camera, points, truth, rec.output.assistance.as_ref()),
            assistance_m: position(truth, rec.output.assistance.as_ref()),
            ekf_px: registration(camera, points, truth, rec.ekf_pose.as_ref()),
            ekf_m: position(truth, rec.ekf_pose.as_ref()),
            nees: match (out, rec.uncertainty) {
                (Some(p), Some(u)) => u
                    .nees(&(p.camera_centre() - truth.camera_centre()))
                    .unwrap_or(f64::NAN),
                _ => f64::NAN,
            },
        }
    }
}

/// Mean, 95th percentile and maximum of the finite values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Samples.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values` (non-finite ones skipped).
    pub fn of(values: impl Iterator<Item = f64>) -> Stats {
        let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Stats {
                n: 0,
                mean: f64::NAN,
                p95: f64::NAN,
                max: f64::NAN,
            };
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        Stats {
            n,
            mean: v.iter().sum::<f64>() / n as f64,
            p95: v[((n as f64 * 0.95) as usize).min(n - 1)],
            max: v[n - 1],
        }
    }
}

/// A vision pose further than this from the truth (registration error, px) is a false
/// acceptance.
pub(crate) const FALSE_ACCEPTANCE_PX: f64 = 5.0;

/// The normalised estimation error squared of the camera centre over a set of frames
/// (χ² with 3 degrees of freedom per frame when the reported covariance is honest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nees {
    /// Frames with a pose and a covariance.
    pub n: usize,
    /// Mean NEES (3 when honest).
    pub mean: f64,
    /// Two-sided 95 % bounds of the mean of n independent χ²₃ values.
    pub bounds: (f64, f64),
    /// Independent frames the n are worth: n / τ, τ the integrated autocorrelation time
    /// of the NEES series in time order (Geyer's initial positive sequence). Successive
    /// frames share their errors (the same tracked points, the same filter state).
    pub effective_n: f64,
    /// Two-sided 95 % bounds of the mean of `effective_n` independent χ²₃ values: the
    /// test of the run's mean NEES.
    pub effective_bounds: (f64, f64),
    /// Share of frames with NEES within χ²₃'s 95 % quantile (7.81; 0.95 when honest).
    pub within_95: f64,
}

/// The integrated autocorrelation time of `v` (≥ 1): 1 + 2 Σ ρ(k), summed by Geyer's
/// initial positive sequence (pairs ρ(2m) + ρ(2m+1) while positive).
fn autocorrelation_time(v: &[f64]) -> f64 {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let gamma = |k: usize| -> f64 {
        (0..n - k)
            .map(|i| (v[i] - mean) * (v[i + k] - mean))
            .sum::<f64>()
            / n as f64
    };
    let g0 = gamma(0);
    if !(g0 > 0.0) {
        return 1.0;
    }
    let mut sum = 0.0;
    let mut m = 0;
    while 2 * m + 1 < n {
        let pair = gamma(2 * m) + gamma(2 * m + 1);
        if pair <= 0.0 {
            break;
        }
        sum += pair;
        m += 1;
    }
    ((2.0 * sum - g0) / g0).max(1.0)
}

/// The 95 % bounds of the mean of `n` independent χ²₃ values.
fn mean_bounds(n: f64) -> (f64, f64) {
    let k = 3.0 * n;
    (chi2_quantile(k, -1.96) / n, chi2_quantile(k, 1.96) / n)
}

/// The `p` quantile of χ² with `k` degrees of freedom (Wilson–Hilferty; within 1 % for
/// k ≥ 3 at the 2.5 % and 97.5 % points).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

impl Nees {
    /// The NEES statistics of `values` (non-finite ones skipped).
    pub fn of(values: impl Iterator<Item = f64>) -> Nees {
        let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Nees {
                n,
                mean: f64::NAN,
                bounds: (f64::NAN, f64::NAN),
                effective_n: f64::NAN,
                effective_bounds: (f64::NAN, f64::NAN),
                within_95: f64::NAN,
            };
        }
        let effective_n = (n as f64 / autocorrelation_time(&v)).max(1.0);
        Nees {
            n,
            mean: v.iter().sum::<f64>() / n as f64,
            bounds: mean_bounds(n as f64),
            effective_n,
            effective_bounds: mean_bounds(effective_n),
            within_95: v.iter().filter(|x| **x <= 7.815).count() as f64 / n as f64,
        }
    }
}

/// Recovery after one vision-affecting event.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovery {
    /// Event name.
    pub event: String,
    /// Start and end, s.
    pub span: (f64, f64),
    /// Whether vision was lost during it.
    pub lost: bool,
    /// Time from the event's end to the return of vision, s (negative: before the end;
    /// `None`: never).
    pub back_after_s: Option<f64>,
}

/// The aggregates of a replay (the quality bars of issue 9).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Frames replayed.
    pub frames: usize,
    /// First frame with a pose.
    pub first_pose: Option<usize>,
    /// Share of frames from the first pose on that have a pose from vision or the
    /// assistance (a held pose is not an available one).
    pub availability: f64,
    /// Frames by source: vision, assistance, hold.
    pub by_source: [usize; 3],
    /// Registration error of vision poses, px.
    pub vision_px: Stats,
    /// Position error of vision poses, m.
    pub vision_m: Stats,
    /// Registration error of the output while assistance is shown, px.
    pub assistance_px: Stats,
    /// Position error of the output while assistance is shown, m.
    pub assistance_m: Stats,
    /// Registration error of the baseline over all frames with a pose, px.
    pub ekf_px: Stats,
    /// Position error of the baseline, m.
    pub ekf_m: Stats,
    /// Registration error of the output over all frames, px.
    pub output_px: Stats,
    /// Vision frames accepted with a registration error above 5 px
    /// (corrupted poses).
    pub false_acceptances: usize,
    /// Consistency of the reported uncertainty: vision frames, assistance frames.
    pub nees: [Nees; 2],
    /// KLT + RANSAC + OI per frame in the vision state, ms.
    pub track_ms: Stats,
    /// Re-initialisation attempts, ms.
    pub reinit_ms: Stats,
    /// Per-event recovery.
    pub recoveries: Vec<Recovery>,
    /// Transitions: (t, from, to, name, reason).
    pub transitions: Vec<(f64, State, State, &'static str, Option<&'static str>)>,
}

impl Summary {
    /// Aggregates a replay.
    pub fn new(
        files: &ScenarioFiles,
        records: &[FrameRecord],
        metrics: &[FrameMetrics],
    ) -> Summary {
        let first_pose = records.iter().position(|r| r.output.pose.is_some());
        let with_pose = first_pose.map_or(0, |f| {
            records[f..]
                .iter()
                .filter(|r| r.output.pose.is_some() && r.output.source != Source::Hold)
                .count()
        });
        let availability =
            first_pose.map_or(0.0, |f| with_pose as f64 / (records.len() - f) as f64);
        let source = |s: Source| records.iter().filter(|r| r.output.source == s).count();
        let pick = |s: Source, f: fn(&FrameMetrics) -> f64| {
            Stats::of(
                records
                    .iter()
                    .zip(metrics)
                    .filter(|(r, _)| r.output.source == s)
                    .map(|(_, m)| f(m)),
            )
        };
        let fps = files.scenario.fps;
        let recoveries = files
            .scenario
            .events
            .iter()
            .filter(|e| e.affects_vision())
            .map(|e| {
                let (k0, k1) = (
                    (e.start * fps).ceil() as usize,
                    (e.end * fps).ceil() as usize,
                );
                let span = records.get(k0..k1.min(records.len())).unwrap_or(&[]);
                let lost = span.iter().any(|r| r.output.source != Source::Vision);
                let back = if lost {
                    records
                        .iter()
                        .enumerate()
                        .skip(k0)
                        .skip_while(|(_, r)| r.output.source == Source::Vision)
                        .find(|(_, r)| r.output.source == Source::Vision)
                        .map(|(k, _)| k as f64 / fps - e.end)
                } else {
                    Some(0.0)
                };
                Recovery {
                    event: format!("{:?}", e.kind)
                        .split([' ', '{'])
                        .next()
                        .unwrap_or("")
                        .to_string(),
                    span: (e.start, e.end),
                    lost,
                    back_after_s: back,
                }
            })
            .collect();
        Summary {
            frames: records.len(),
            first_pose,
            availability,
            by_source: [
                source(Source::Vision),
                source(Source::Assistance),
                source(Source::Hold),
            ],
            vision_px: pick(Source::Vision, |m| m.registration_px),
            vision_m: pick(Source::Vision, |m| m.position_m),
            assistance_px: pick(Source::Assistance, |m| m.registration_px),
            assistance_m: pick(Source::Assistance, |m| m.position_m),
            ekf_px: Stats::of(metrics.iter().map(|m| m.ekf_px)),
            ekf_m: Stats::of(metrics.iter().map(|m| m.ekf_m)),
            output_px: Stats::of(metrics.iter().map(|m| m.registration_px)),
            nees: [Source::Vision, Source::Assistance].map(|s| {
                Nees::of(
                    records
                        .iter()
                        .zip(metrics)
                        .filter(|(r, _)| r.output.source == s)
                        .map(|(_, m)| m.nees),
                )
            }),
            false_acceptances: records
                .iter()
                .zip(metrics)
                .filter(|(r, m)| {
                    r.output.source == Source::Vision && m.registration_px > FALSE_ACCEPTANCE_PX
                })
                .count(),
            track_ms: Stats::of(
                records
                    .iter()
                    .filter(|r| r.timings.track_ms > 0.0)
                    .map(|r| r.timings.track_ms + r.timings.accept_ms),
            ),
            reinit_ms: Stats::of(
                records
                    .iter()
                    .filter(|r| r.reinit_attempted)
                    .map(|r| r.timings.reinit_ms),
            ),
            recoveries,
            transitions: records
                .iter()
                .flat_map(|r| r.transitions())
                .map(|t| {
                    (
                        t.t,
                        t.from,
                        t.to,
                        t.transition.name(),
                        t.rejection.map(|r| r.name()),
                    )
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// χ²₃ draws from a fixed generator: the sum of three squared normals (Box–Muller).
    fn chi2_3(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut u = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                (0..3)
                    .map(|_| {
                        let z = (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos();
                        z * z
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn independent_frames_count_as_themselves_and_repeated_ones_do_not() {
        let iid = Nees::of(chi2_3(600, 7).into_iter());
        assert!(iid.effective_n > 400.0, "{iid:?}");
        assert!(iid.mean > iid.effective_bounds.0 && iid.mean < iid.effective_bounds.1);
        // Twelve draws, each held for 50 frames (one tracking segment's error each).
        let held: Vec<f64> = chi2_3(12, 11).into_iter().flat_map(|v| [v; 50]).collect();
        let seg = Nees::of(held.into_iter());
        assert!(seg.effective_n > 3.0 && seg.effective_n < 40.0, "{seg:?}");
        assert!(
            seg.effective_bounds.1 - seg.effective_bounds.0 > 3.0 * (seg.bounds.1 - seg.bounds.0)
        );
    }

    #[test]
    fn the_bounds_of_the_mean_match_chi2_tables() {
        // χ²(30) 2.5 % and 97.5 % points are 16.79 and 46.98.
        let (lo, hi) = mean_bounds(10.0);
        assert!(
            (lo * 10.0 - 16.79).abs() < 0.2 && (hi * 10.0 - 46.98).abs() < 0.3,
            "{lo} {hi}"
        );
        assert!(Nees::of(std::iter::empty()).mean.is_nan());
    }
}
