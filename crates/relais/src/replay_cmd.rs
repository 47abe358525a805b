//! `relais replay [DIR] [--out OUT] [--duration S]`.

use clap::Args;
use relais::replay::{default_scenario, load, run, write_outputs, ReplayOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `relais replay`.
#[derive(Debug, Args)]
pub(crate) struct ReplayArgs {
    /// Scenario directory (`relais sim generate`); the embedded default scenario when
    /// absent.
    dir: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "replay-out")]
    out: PathBuf,
    /// Replay only the first S seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The output pose while vision is not valid: `coast` (the last vision pose carried
    /// by the IMU's rotation and a filter handing over to the GPS) or `thesis` (the
    /// assistance pose, GPS + IMU + GP).
    #[arg(long, value_enum, default_value_t = FallbackArg::Coast)]
    fallback: FallbackArg,
    /// Without localisation from the image alone (the thesis's pipeline: vision comes back
    /// only through the assistance-guided re-initialisation).
    #[arg(long)]
    no_locator: bool,
}

/// `--fallback`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FallbackArg {
    /// The thesis's assistance pose.
    Thesis,
    /// The coast filter.
    Coast,
}

pub(crate) fn run_cmd(args: &ReplayArgs) -> ExitCode {
    let result = (|| -> Result<(), String> {
        if let Some(d) = args.duration {
            if !(d > 0.0 && d.is_finite()) {
                return Err("--duration must be a positive number of seconds".into());
            }
        }
        relais::files::writable_dir(&args.out)?;
        let files = match &args.dir {
            Some(dir) => load(dir)?,
            None => default_scenario()?,
        };
        let mut options = ReplayOptions {
            duration_s: args.duration,
            progress: true,
            locator: !args.no_locator,
            ..ReplayOptions::default()
        };
        if args.fallback == FallbackArg::Thesis {
            options.settings.fallback = relais_localizer::Fallback::Thesis;
        }
        let start = std::time::Instant::now();
        let replay = run(files, &options)?;
        write_outputs(&replay, &args.out)?;
        let s = &replay.summary;
        let assistance = if s.assistance_px.n == 0 {
            "none".to_string()
        } else {
            format!(
                "{:.1} px ({:.2} m)",
                s.assistance_px.mean, s.assistance_m.mean
            )
        };
        eprintln!(
            "relais replay: {} frames in {:.1} s; availability {:.1} %; registration error: vision {:.2} px, assistance {assistance}; {} transitions; report in {}",
            s.frames,
            start.elapsed().as_secs_f64(),
            100.0 * s.availability,
            s.vision_px.mean,
            s.transitions.len(),
            args.out.join("report.md").display()
        );
        Ok(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("relais replay: {e}");
            ExitCode::FAILURE
        }
    }
}
