//! Sensor time alignment: the MTi stream as orientations interpolated to frame times, the
//! GPS stream as fixes in W available after their latency.

use nalgebra::{Matrix2, Rotation3, UnitQuaternion, Vector2, Vector3};
use relais_geodesy::{Geodetic, GridToLocal, LambertProjection};
use relais_mti::{Decoder, ImuSample, Message};
use relais_nmea::{decode, FixAssembler, Framed, Framer};

/// One sample of the MTi's inertial sensors (sensor frame I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialSample {
    /// Time (scenario clock), s.
    pub t: f64,
    /// Rate of turn, rad/s.
    pub omega: Vector3<f64>,
    /// Specific force (acceleration minus gravity, so +g up at rest), m/s².
    pub force: Vector3<f64>,
}

/// The IMU orientations of a stream, by time.
#[derive(Debug, Clone, Default)]
pub struct ImuTrack {
    samples: Vec<(f64, UnitQuaternion<f64>)>,
    /// Rate of turn (sensor frame, rad/s) by time, from the frames that carry it.
    rates: Vec<(f64, Vector3<f64>)>,
    /// Rate of turn (rad/s) and specific force (m/s²), sensor frame, by time, from the
    /// frames that carry both.
    inertial: Vec<InertialSample>,
    /// Frames that were not valid measurements.
    pub rejected: usize,
}

impl ImuTrack {
    /// Decodes an Xbus byte stream; times are SampleTimeFine / 10⁴ − `clock_offset_s`.
    pub fn from_bytes(bytes: &[u8], clock_offset_s: f64) -> ImuTrack {
        let mut track = ImuTrack::default();
        let mut d = Decoder::new();
        let mut push = |f: relais_mti::Frame<'_>| {
            let Ok(Message::MtData2(p)) = Message::decode(&f) else {
                return;
            };
            let Ok(s) = ImuSample::from_mtdata2(p) else {
                track.rejected += 1;
                return;
            };
            let Some(t) = s.time_s().map(|t| t - clock_offset_s) else {
                track.rejected += 1;
                return;
            };
            let finite = |w: &Vector3<f64>| w.iter().all(|v| v.is_finite());
            if let Some(w) = s.rate_of_turn.filter(finite) {
                track.rates.push((t, w));
                if let Some(f) = s.acceleration.filter(finite) {
                    track.inertial.push(InertialSample {
                        t,
                        omega: w,
                        force: f,
                    });
                }
            }
            match s.orientation {
                Some(o) => track.samples.push((t, o.r_ig)),
                None => track.rejected += 1,
            }
        };
        d.feed(bytes, &mut push);
        d.finish(&mut push);
        track.samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        track.rates.sort_by(|a, b| a.0.total_cmp(&b.0));
        track.inertial.sort_by(|a, b| a.t.total_cmp(&b.t));
        track
    }

    /// The inertial samples of time in (`t0`, `t1`], by time.
    pub fn inertial_between(&self, t0: f64, t1: f64) -> &[InertialSample] {
        let i0 = self.inertial.partition_point(|s| s.t <= t0);
        let i1 = self.inertial.partition_point(|s| s.t <= t1).max(i0);
        &self.inertial[i0..i1]
    }

    /// The rotation the gyro measured from `t0` to `t1`, as R_IG(t1) R_IG(t0)ᵀ (the MTi's
    /// rate of turn ω in the sensor frame, R_IG(t + dt) = exp(−[ω − bias] dt) R_IG(t)),
    /// integrated sample by sample; `None` without rate samples over the span or across a
    /// gap longer than `max_gap_s`.
    pub fn gyro_rotation(
        &self,
        t0: f64,
        t1: f64,
        bias: &Vector3<f64>,
        max_gap_s: f64,
    ) -> Option<Rotation3<f64>> {
        if !(t1 >= t0) {
            return None;
        }
        let i0 = self.rates.partition_point(|(t, _)| *t <= t0);
        let first = self.rates.get(i0)?;
        if i0 == 0 || first.0 - t0 > max_gap_s {
            return None;
        }
        let mut r = Rotation3::identity();
        let mut t = t0;
        // Each rate holds from its sample to the next (the MTi's rate is the mean over
        // the sample period ending at its time).
        for (ts, w) in &self.rates[i0..] {
            let end = ts.min(t1);
            let dt = end - t;
            if dt > max_gap_s {
                return None;
            }
            if dt > 0.0 {
                r = Rotation3::from_scaled_axis(-(w - bias) * dt) * r;
            }
            t = end;
            if *ts >= t1 {
                return Some(r);
            }
        }
        None
    }

    /// The mean rate of turn over [`t0`, `t1`] (sensor frame, rad/s).
    pub fn mean_rate(&self, t0: f64, t1: f64) -> Option<Vector3<f64>> {
        let i0 = self.rates.partition_point(|(t, _)| *t <= t0);
        let i1 = self.rates.partition_point(|(t, _)| *t <= t1);
        let n = i1.checked_sub(i0).filter(|n| *n > 0)?;
        Some(
            self.rates[i0..i1]
                .iter()
                .map(|(_, w)| w)
                .sum::<Vector3<f64>>()
                / n as f64,
        )
    }

    /// The IMU clock offset of a stream whose frames carry both SampleTimeFine and
    /// UtcTime: the median over the frames of SampleTimeFine / 10⁴ − (UTC seconds of the
    /// day − `utc_start_s`), so that [`ImuTrack::from_bytes`] puts the samples on the
    /// scenario clock. `None` when no frame carries both.
    ///
    /// Assumes the MTi's UTC comes from a GNSS-disciplined clock (the MTi-G, or UTC set by
    /// the host): a free-running UTC gives its own offset, not the truth.
    pub fn clock_offset_from_utc(bytes: &[u8], utc_start_s: f64) -> Option<f64> {
        let mut offsets = Vec::new();
        let mut d = Decoder::new();
        let mut push = |f: relais_mti::Frame<'_>| {
            let Ok(Message::MtData2(p)) = Message::decode(&f) else {
                return;
            };
            if let Ok(s) = ImuSample::from_mtdata2(p) {
                if let (Some(tf), Some(u)) = (s.sample_time_fine, s.utc) {
                    let o = f64::from(tf) / 1e4 - (u.seconds_of_day() - utc_start_s);
                    if o.is_finite() {
                        offsets.push(o);
                    }
                }
            }
        };
        d.feed(bytes, &mut push);
        d.finish(&mut push);
        if offsets.is_empty() {
            return None;
        }
        offsets.sort_by(f64::total_cmp);
        Some(offsets[offsets.len() / 2])
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// The orientation samples' times (scenario clock, s), in order.
    pub fn times(&self) -> impl Iterator<Item = f64> + '_ {
        self.samples.iter().map(|(t, _)| *t)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// R_IG at `t`, interpolated (slerp) between the samples around it; `None` outside the
    /// stream or across a gap longer than `max_gap_s`.
    pub fn at(&self, t: f64, max_gap_s: f64) -> Option<Rotation3<f64>> {
        let i = self.samples.partition_point(|(ts, _)| *ts <= t);
        if i == 0 || i == self.samples.len() {
            return None;
        }
        let (t0, q0) = self.samples[i - 1];
        let (t1, q1) = self.samples[i];
        if t1 - t0 > max_gap_s {
            return None;
        }
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let q = q0.try_slerp(&q1, s, 1e-9).unwrap_or(q0);
        Some(q.to_rotation_matrix())
    }
}

/// A fix mapped into W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldFix {
    /// Time of the fix (scenario clock), s.
    pub t: f64,
    /// When it is available (t + latency), s.
    pub available: f64,
    /// Position, W x, y, m.
    pub xy: Vector2<f64>,
    /// Receiver covariance in W, m².
    pub covariance: Option<Matrix2<f64>>,
    /// Ground velocity (the receiver's speed and course over ground), W x, y, m/s, in the
    /// axes of `xy`.
    pub velocity: Option<Vector2<f64>>,
}

/// Decodes an NMEA stream into fixes in W: UTC seconds − `utc_start_s` give the time,
/// lat/lon → Lambert-93 → W through `registration`. Fixes without a position are skipped.
pub fn gps_fixes(
    bytes: &[u8],
    registration: &GridToLocal,
    utc_start_s: f64,
    latency_s: f64,
) -> Vec<WorldFix> {
    let proj = LambertProjection::lambert93();
    let mut framer = Framer::<160>::new();
    let mut asm = FixAssembler::new();
    let mut fixes = Vec::new();
    let mut convert = |f: relais_nmea::GpsFix| {
        let (Some(t), Some(lat), Some(lon)) = (f.time_s, f.lat, f.lon) else {
            return;
        };
        let Ok(g) = Geodetic::from_degrees(lat, lon, 0.0) else {
            return;
        };
        let Ok((l, _)) = proj.from_wgs84(&g) else {
            return;
        };
        // Lambert-93 (x east, y north) to W; the grid-north convergence is in the angle.
        let xy = Vector2::from(registration.apply(l.x, l.y));
        let covariance = f.covariance_ne.map(|c| {
            // NMEA gives (north, east); Lambert is (east, north).
            let w = registration.rotate_covariance([[c[1][1], c[1][0]], [c[0][1], c[0][0]]]);
            Matrix2::new(w[0][0], w[0][1], w[1][0], w[1][1])
        });
        let velocity = ground_velocity(&proj, &g, &l, f.speed_m_s, f.course_deg)
            .map(|v| Vector2::from(registration.rotate(v)));
        let t = t - utc_start_s;
        fixes.push(WorldFix {
            t,
            available: t + latency_s,
            xy,
            covariance,
            velocity,
        });
    };
    for &b in bytes {
        if let Some(Framed::Sentence(line)) = framer.push(b) {
            if let Ok(d) = decode(line) {
                if let Some(f) = asm.push(&d) {
                    convert(f);
                }
            }
        }
    }
    if let Some(f) = asm.finish() {
        convert(f);
    }
    fixes
}

/// The ground velocity in Lambert-93 grid axes (east, north), m/s, from the speed and
/// the course over ground (degrees from true north) at `g` (grid point `l`). True north
/// is turned from grid north by the meridian convergence, found here by projecting a
/// point 1 m further north. A speed without a course is a receiver at rest only when it
/// is (near) zero.
fn ground_velocity(
    proj: &LambertProjection,
    g: &Geodetic,
    l: &relais_geodesy::Projected,
    speed: Option<f64>,
    course_deg: Option<f64>,
) -> Option<[f64; 2]> {
    let speed = speed.filter(|s| s.is_finite() && *s >= 0.0)?;
    let Some(course) = course_deg.filter(|c| c.is_finite()) else {
        return (speed < 0.05).then_some([0.0, 0.0]);
    };
    // 1 m of latitude, in degrees (a metre is 1/111 km of arc to 1 %).
    let north =
        Geodetic::from_degrees(g.latitude_deg() + 1.0 / 111_000.0, g.longitude_deg(), 0.0).ok()?;
    let (n, _) = proj.from_wgs84(&north).ok()?;
    let (dx, dy) = (n.x - l.x, n.y - l.y);
    let len = dx.hypot(dy);
    if !(len > 0.0) {
        return None;
    }
    // Unit true north and true east in grid axes.
    let (un, ue) = ([dx / len, dy / len], [dy / len, -dx / len]);
    let c = course.to_radians();
    let (ve, vn) = (speed * c.sin(), speed * c.cos());
    Some([ve * ue[0] + vn * un[0], ve * ue[1] + vn * un[1]])
}

/// The NMEA lines of a log that were not usable sentences: rejected by the framer (bad
/// checksum, overlong, unterminated) or by the decoder.
pub fn nmea_rejected(bytes: &[u8]) -> usize {
    let mut framer = Framer::<160>::new();
    let mut rejected = 0;
    for &b in bytes {
        match framer.push(b) {
            Some(Framed::Sentence(line)) if decode(line).is_err() => rejected += 1,
            Some(Framed::Rejected(_)) => rejected += 1,
            _ => {}
        }
    }
    rejected
}
