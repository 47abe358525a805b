//! `relais replay [DIR] [--out OUT]`: the whole supplementation system on a scenario —
//! frames rendered from the scene, sensors from their byte streams, the localizer and the
//! Kalman-filter baseline — then trajectories, events, timings and a report.

mod metrics;
mod report;

use std::path::Path;

use nalgebra::Vector3;
use relais_features::surf::Descriptor;
use relais_localizer::{
    gps_fixes, Calibration, FrameRecord, ImuTrack, Localizer, ModelPoint, Settings,
};
use relais_pose_oi::Pose;
use relais_sim::{ScenarioBytes, ScenarioFiles, World};
use relais_supply_fsm::SupervisorConfig;

pub use metrics::{FrameMetrics, Summary};
pub use report::write_outputs;
pub(crate) use report::{
    draw_line, event_row, f as cell, plot, pose_cells, timings_row, top_view, tum, write_rgb_png,
    Series, EVENTS_HEADER, TIMINGS_HEADER,
};

/// The default scenario, embedded (fixtures/scenario/default).
pub fn default_scenario() -> Result<ScenarioFiles, String> {
    macro_rules! file {
        ($name:literal) => {
            include_bytes!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../fixtures/scenario/default/",
                $name
            ))
        };
    }
    ScenarioFiles::parse(&ScenarioBytes {
        scenario: file!("scenario.json"),
        model: file!("model.json"),
        truth: file!("truth.csv"),
        gps_truth: file!("gps_truth.csv"),
        imu: file!("imu.mtb"),
        gps: file!("gps.nmea"),
    })
    .map_err(|e| e.to_string())
}

/// Loads a scenario directory.
///
/// # Errors
/// A message naming the file at fault.
pub fn load(dir: &Path) -> Result<ScenarioFiles, String> {
    ScenarioFiles::load(dir).map_err(|e| e.to_string())
}

/// Replay options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplayOptions {
    /// Replay only the first this many seconds.
    pub duration_s: Option<f64>,
    /// Pipeline settings.
    pub settings: Settings,
    /// Supervisor settings.
    pub fsm: SupervisorConfig,
    /// Print a progress bar on stderr.
    pub progress: bool,
}

/// Everything a replay produced.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The scenario.
    pub files: ScenarioFiles,
    /// Per frame: the localizer's record.
    pub records: Vec<FrameRecord>,
    /// Per frame: the errors against the truth.
    pub metrics: Vec<FrameMetrics>,
    /// Aggregates (the quality bars).
    pub summary: Summary,
    /// Milliseconds spent rendering the frames (not part of the pipeline).
    pub render_ms: f64,
}

fn calibration(files: &ScenarioFiles) -> Calibration {
    let c = &files.scenario.calibration;
    Calibration {
        r_ci: relais_sim::quat(c.r_ci).to_rotation_matrix(),
        r_gw_deg: c.r_gw_deg,
        lambert_to_w: c.lambert_to_w,
        eye_height_m: c.eye_height_m,
        imu_clock_offset_s: c.imu_clock_offset_s,
        gps_latency_s: c.gps_latency_s,
        utc_start_s: c.utc_start_s,
    }
}

fn model(files: &ScenarioFiles) -> Vec<ModelPoint> {
    files
        .model
        .points
        .iter()
        .map(|p| ModelPoint {
            p_w: Vector3::from(p.point.p_w),
            plane: p.point.facade,
            descriptor: <[f32; 64]>::try_from(p.descriptor.as_slice())
                .ok()
                .map(Descriptor),
        })
        .collect()
}

/// Runs the localizer over the scenario.
///
/// # Errors
/// A message when the scenario or the settings are unusable.
pub fn run(files: ScenarioFiles, options: &ReplayOptions) -> Result<Replay, String> {
    let s = &files.scenario;
    let camera = s.camera.camera().map_err(|e| e.to_string())?;
    let cal = calibration(&files);
    let imu = ImuTrack::from_bytes(&files.imu, cal.imu_clock_offset_s);
    let gps = gps_fixes(
        &files.gps,
        &cal.lambert_to_w,
        cal.utc_start_s,
        cal.gps_latency_s,
    );
    let mut localizer = Localizer::new(
        camera,
        cal,
        model(&files),
        imu,
        gps,
        options.settings,
        options.fsm,
    )
    .map_err(|e| e.to_string())?;
    let mut world = World::new(s.clone()).map_err(|e| e.to_string())?;
    let n = match options.duration_s {
        Some(d) => ((d * s.fps).floor() as usize).min(s.frame_count()),
        None => s.frame_count(),
    };
    if n == 0 {
        return Err(format!(
            "no frame to replay: {} s at {} fps holds none",
            options.duration_s.unwrap_or(s.duration_s),
            s.fps
        ));
    }
    let [w, h] = s.camera.size;
    let mut image = vec![0u8; w as usize * h as usize];
    let mut records = Vec::with_capacity(n);
    let mut render_ms = 0.0;
    let points: Vec<Vector3<f64>> = files
        .model
        .points
        .iter()
        .map(|p| Vector3::from(p.point.p_w))
        .collect();
    let mut metrics = Vec::with_capacity(n);
    for k in 0..n {
        let t = s.frame_time(k);
        let start = std::time::Instant::now();
        world.render(k, &mut image);
        render_ms += start.elapsed().as_secs_f64() * 1e3;
        let truth: Pose = files.truth[k];
        // The scripted user keeps the wireframe aligned while the system initialises.
        let alignment = s.init.apply(&truth);
        let rec = localizer.process(t, &image, Some(&alignment));
        metrics.push(FrameMetrics::new(&camera, &points, &truth, &rec));
        records.push(rec);
        if options.progress && (k % 10 == 9 || k + 1 == n) {
            let done = (k + 1) * 40 / n;
            eprint!(
                "\r[{}{}] {}/{} frames",
                "#".repeat(done),
                " ".repeat(40 - done),
                k + 1,
                n
            );
        }
    }
    if options.progress {
        eprintln!();
    }
    let summary = Summary::new(&files, &records, &metrics);
    Ok(Replay {
        files,
        records,
        metrics,
        summary,
        render_ms,
    })
}
