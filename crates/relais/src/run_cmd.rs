//! `relais run DIR --out OUT`: the whole system on a recording.

use clap::Args;
use relais::recording;
use relais_localizer::Settings;
use relais_supply_fsm::SupervisorConfig;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `relais run`.
#[derive(Debug, Args)]
#[command(
    after_help = "DIR holds frames/ (PNG or JPEG) with frames.csv (`file,t`, seconds), camera.json, \
model.json or model.cao, init.json (the first frame's pose) and optionally imu.mtb, gps.nmea, \
calibration.json and truth.tum; docs/recording.md describes each. Writes trajectory.csv, \
estimate.tum, events.csv, timings.csv, report.md and frames with the wireframe to --out."
)]
pub(crate) struct RunArgs {
    /// The recording folder.
    dir: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "run-out")]
    out: PathBuf,
    /// The user asks for a new initialisation at T seconds (thesis transitions (5)/(6))
    /// with their alignment of that frame in ALIGNMENT.json (init.json's format, relative
    /// to DIR unless absolute); may be repeated.
    #[arg(long, value_name = "T=ALIGNMENT.json")]
    user_reinit: Vec<String>,
    /// What the pose is estimated from while tracking: `points` (tracked corners, the
    /// thesis's), `edges` (the model's wireframe edges, thesis App. B) or `hybrid` (both
    /// in one estimation). Initialisation and re-initialisation use the points in every
    /// mode.
    #[arg(long, default_value = "points", value_parser = ["points", "edges", "hybrid"])]
    vision: String,
}

/// The `--user-reinit` requests: times and alignments, in time order.
fn user_requests(
    args: &RunArgs,
    camera: &relais_camera_model::Camera,
) -> Result<Vec<(f64, relais_pose_oi::Pose)>, String> {
    let mut out = Vec::new();
    for a in &args.user_reinit {
        let (t, file) = a
            .split_once('=')
            .ok_or_else(|| format!("--user-reinit {a:?}: expected T=ALIGNMENT.json"))?;
        let t: f64 = t
            .trim()
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| format!("--user-reinit {a:?}: {t:?} is not a time in seconds"))?;
        let path = args.dir.join(file);
        let pose = relais::files::read_init(&path, camera).map_err(|e| e.to_string())?;
        out.push((t, pose));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

pub(crate) fn run_cmd(args: &RunArgs) -> ExitCode {
    let result = (|| -> Result<(), String> {
        // The output folder must be writable before the work starts.
        relais::files::writable_dir(&args.out)?;
        let rec = recording::load(&args.dir)?;
        let requests = user_requests(args, &rec.camera)?;
        let start = std::time::Instant::now();
        let run = recording::run_with_requests(
            &rec,
            Settings::default(),
            SupervisorConfig::default(),
            &requests,
            args.vision.parse()?,
        )?;
        recording::write_outputs(&rec, &run, &args.out)?;
        let vision = run
            .records
            .iter()
            .filter(|r| r.output.source == relais_supply_fsm::Source::Vision)
            .count();
        eprintln!(
            "relais run: {} frames in {:.1} s, vision on {vision}; report in {}",
            run.records.len(),
            start.elapsed().as_secs_f64(),
            args.out.join("report.md").display()
        );
        Ok(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("relais run: {e}");
            ExitCode::from(2)
        }
    }
}
