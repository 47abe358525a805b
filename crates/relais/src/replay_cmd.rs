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
    /// The assistance error model (thesis §5.2.2; docs/gp.md compares them): `fitted` a
    /// GP whose hyper-parameters are fitted online (the default), `fixed` the same GP
    /// with its starting hyper-parameters, `matern` a fitted Matérn 5/2 kernel, `eq58`
    /// the thesis's eq. 5.8 (autocovariance of the inputs), `output-autocov` its variant
    /// over the outputs, `mean` the window's mean error, `off` no correction.
    #[arg(long, value_enum, default_value_t = GpArg::Fitted)]
    gp: GpArg,
    /// Without localisation from the image alone (the thesis's pipeline: vision comes back
    /// only through the assistance-guided re-initialisation).
    #[arg(long)]
    no_locator: bool,
    /// What the pose is estimated from while tracking: `points` (tracked corners, the
    /// thesis's), `edges` (the model's wireframe edges, thesis App. B) or `hybrid` (both
    /// in one estimation). Initialisation and re-initialisation use the points in every
    /// mode.
    #[arg(long, default_value = "points", value_parser = ["points", "edges", "hybrid"])]
    vision: String,
}

/// `--fallback`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FallbackArg {
    /// The thesis's assistance pose.
    Thesis,
    /// The coast filter.
    Coast,
}

/// `--gp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum GpArg {
    /// GP, hyper-parameters fitted online.
    Fitted,
    /// GP, hyper-parameters as configured.
    Fixed,
    /// GP with a Matérn 5/2 kernel, fitted online.
    Matern,
    /// The thesis's eq. 5.8.
    #[value(name = "eq58")]
    Eq58,
    /// Eq. 5.8's variant over the outputs.
    OutputAutocov,
    /// The window's mean error.
    Mean,
    /// No correction.
    Off,
}

impl GpArg {
    /// The error model's settings.
    pub(crate) fn settings(self) -> relais_supply_fsm::ErrorSettings {
        use relais_gp_predict::{CovarianceModel, KernelKind};
        use relais_supply_fsm::ErrorModel;
        let mut s = relais_supply_fsm::ErrorSettings::default();
        match self {
            GpArg::Fitted => {}
            GpArg::Fixed => s.fit = None,
            GpArg::Matern => {
                s.position_kernel.kind = KernelKind::Matern52;
                s.rotation_kernel.kind = KernelKind::Matern52;
            }
            GpArg::Eq58 => s.covariance = CovarianceModel::InputAutocovariance,
            GpArg::OutputAutocov => s.covariance = CovarianceModel::OutputAutocovariance,
            GpArg::Mean => s.model = ErrorModel::WindowMean,
            GpArg::Off => s.model = ErrorModel::Off,
        }
        s
    }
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
            vision: args.vision.parse()?,
            ..ReplayOptions::default()
        };
        options.fsm.errors = args.gp.settings();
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
