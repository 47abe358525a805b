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
}

pub(crate) fn run_cmd(args: &RunArgs) -> ExitCode {
    let result = (|| -> Result<(), String> {
        // The output folder must be writable before the work starts.
        relais::files::writable_dir(&args.out)?;
        let rec = recording::load(&args.dir)?;
        let start = std::time::Instant::now();
        let run = recording::run(&rec, Settings::default(), SupervisorConfig::default())?;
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
