//! What a run's sensor streams held, for the reports: absent, ended early, with gaps, or
//! with frames that were not valid measurements.

use relais_localizer::{ImuTrack, WorldFix};

/// A gap between two samples longer than this is reported, s.
const GAP_S: f64 = 1.0;

/// One stream's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamRow {
    /// "MTi" or "GPS".
    pub name: &'static str,
    /// Whether the input had any bytes.
    pub present: bool,
    /// Samples (orientations, fixes) decoded.
    pub samples: usize,
    /// Frames or sentences that were not valid measurements.
    pub rejected: usize,
    /// First and last sample time, s.
    pub span: Option<(f64, f64)>,
    /// Gaps longer than a second: (from, to), s.
    pub gaps: Vec<(f64, f64)>,
}

impl StreamRow {
    fn new(name: &'static str, present: bool, times: &[f64], rejected: usize) -> StreamRow {
        let gaps = times
            .windows(2)
            .filter(|w| w[1] - w[0] > GAP_S)
            .map(|w| (w[0], w[1]))
            .collect();
        StreamRow {
            name,
            present,
            samples: times.len(),
            rejected,
            span: times.first().zip(times.last()).map(|(a, b)| (*a, *b)),
            gaps,
        }
    }

    /// The MTi stream (`bytes` present or not) as decoded into `track`.
    pub fn imu(bytes_present: bool, track: &ImuTrack) -> StreamRow {
        let times: Vec<f64> = track.times().collect();
        StreamRow::new("MTi", bytes_present, &times, track.rejected)
    }

    /// The GPS stream `bytes` as decoded into `fixes`.
    pub fn gps(bytes: &[u8], fixes: &[WorldFix]) -> StreamRow {
        let times: Vec<f64> = fixes.iter().map(|f| f.t).collect();
        StreamRow::new(
            "GPS",
            !bytes.is_empty(),
            &times,
            relais_localizer::nmea_rejected(bytes),
        )
    }

    /// What happened to the stream over a run of `duration_s` seconds, in words.
    pub fn verdict(&self, duration_s: f64) -> String {
        match self.span {
            None if !self.present => "absent".into(),
            None => "no valid sample".into(),
            Some((_, last)) if last < duration_s - GAP_S => format!("ended at {last:.1} s"),
            Some(_) if !self.gaps.is_empty() => "gaps".into(),
            Some(_) => "complete".into(),
        }
    }
}

/// The report's "Sensor streams" section over a run of `duration_s` seconds.
pub fn streams_md(rows: &[StreamRow], duration_s: f64) -> String {
    let mut md = String::from(
        "\n## Sensor streams\n\n| stream | state | samples | rejected (not valid measurements) | first – last (s) | gaps over 1 s |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let span = r
            .span
            .map_or("–".into(), |(a, b)| format!("{a:.1} – {b:.1}"));
        let gaps = if r.gaps.is_empty() {
            "none".to_string()
        } else {
            r.gaps
                .iter()
                .map(|(a, b)| format!("{a:.1}–{b:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        md += &format!(
            "| {} | {} | {} | {} | {span} | {gaps} |\n",
            r.name,
            r.verdict(duration_s),
            r.samples,
            r.rejected
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_is_absent_empty_ended_gapped_or_complete() {
        let times: Vec<f64> = (0..=60).map(f64::from).collect();
        assert_eq!(StreamRow::new("GPS", false, &[], 0).verdict(60.0), "absent");
        assert_eq!(
            StreamRow::new("GPS", true, &[], 7).verdict(60.0),
            "no valid sample"
        );
        assert_eq!(
            StreamRow::new("GPS", true, &times, 0).verdict(60.0),
            "complete"
        );
        assert_eq!(
            StreamRow::new("GPS", true, &times[..31], 0).verdict(60.0),
            "ended at 30.0 s"
        );
        let gapped: Vec<f64> = times
            .iter()
            .copied()
            .filter(|t| !(10.0..20.0).contains(t))
            .collect();
        let row = StreamRow::new("GPS", true, &gapped, 2);
        assert_eq!(row.verdict(60.0), "gaps");
        assert_eq!(row.gaps, [(9.0, 20.0)]);
        let md = streams_md(&[row], 60.0);
        assert!(
            md.contains("| GPS | gaps | 51 | 2 | 0.0 – 60.0 | 9.0–20.0 |"),
            "{md}"
        );
    }
}
