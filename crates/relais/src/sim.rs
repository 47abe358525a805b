//! `relais sim generate DIR [--seed N --duration S --periods A,B]` and `relais sim render DIR --frame K OUT.png`.

use clap::{Args, Subcommand};
use relais_sim::{generate, Scenario, ScenarioFiles, World};
use std::path::PathBuf;
use std::process::ExitCode;

/// `relais sim` subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum SimCommand {
    /// Write a scenario directory (scenario.json, truth.csv, imu.mtb, gps.nmea,
    /// gps_truth.csv, model.json, frames/).
    Generate(GenerateArgs),
    /// Render one frame of a scenario as PNG.
    Render(RenderArgs),
    /// Write a scenario as a recording for `relais run`: frames rendered to PNG with
    /// frames.csv, camera.json, model.json, init.json, imu.mtb, gps.nmea,
    /// calibration.json and truth.tum.
    Export(ExportArgs),
}

/// Arguments of `relais sim export`.
#[derive(Debug, Args)]
pub(crate) struct ExportArgs {
    /// Scenario directory (`relais sim generate`), or `default` for the embedded one.
    scenario: PathBuf,
    /// Recording folder to write.
    out: PathBuf,
    /// Export only the first S seconds.
    #[arg(long)]
    duration: Option<f64>,
}

/// Arguments of `relais sim generate`.
#[derive(Debug, Args)]
pub(crate) struct GenerateArgs {
    /// Output directory.
    dir: PathBuf,
    /// Seed of textures, trajectory phases and sensor noise.
    #[arg(long, default_value_t = 2010)]
    seed: u64,
    /// Duration, s.
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Periods of the walk's two oscillations, s (across and along the street; shorter is
    /// faster): default 80,47; the system tests' faster walk is 44,31.
    #[arg(long, value_delimiter = ',', value_name = "ACROSS,ALONG")]
    periods: Option<Vec<f64>>,
    /// A JSON file of any subset of scenario.json's keys, over the scenario the other
    /// options make: objects merge key by key, other values (arrays included) replace;
    /// an unknown key or a bad value is refused by name (docs/scenario.md).
    #[arg(long, value_name = "FILE.json")]
    config: Option<PathBuf>,
}

/// Arguments of `relais sim render`.
#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    /// Scenario directory.
    dir: PathBuf,
    /// Frame index.
    #[arg(long)]
    frame: usize,
    /// Output PNG.
    out: PathBuf,
}

fn run_inner(command: &SimCommand) -> Result<(), String> {
    match command {
        SimCommand::Generate(a) => {
            let mut s = Scenario::default_with(a.seed, a.duration).map_err(|e| e.to_string())?;
            if let Some(p) = &a.periods {
                match p.as_slice() {
                    &[x, y] if x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0 => {
                        s.trajectory.periods = [x, y];
                    }
                    _ => return Err(format!("--periods needs two positive seconds, got {p:?}")),
                }
            }
            if let Some(path) = &a.config {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                s = relais_sim::scenario_from_config(&s, &text)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                // Photographs and traces named relative to the configuration file.
                let base = path.parent().unwrap_or(std::path::Path::new("."));
                s.resolve_paths(base);
            }
            let w = generate(&s, &a.dir).map_err(|e| e.to_string())?;
            // The model's points: the window crosses and those found on the reference frame.
            let points = std::fs::read(a.dir.join("model.json"))
                .ok()
                .and_then(|b| serde_json::from_slice::<relais_sim::Model>(&b).ok())
                .map_or(w.scene.points.len(), |m| m.points.len());
            eprintln!(
                "relais sim generate: {} frames, {points} model points, written to {}",
                w.scenario.frame_count(),
                a.dir.display()
            );
            Ok(())
        }
        SimCommand::Export(a) => {
            if let Some(d) = a.duration {
                if !(d > 0.0 && d.is_finite()) {
                    return Err("--duration must be a positive number of seconds".into());
                }
            }
            let files = if a.scenario.as_os_str() == "default" {
                relais::replay::default_scenario()?
            } else {
                ScenarioFiles::load(&a.scenario).map_err(|e| e.to_string())?
            };
            let n = relais::recording::export(&files, &a.out, a.duration)?;
            eprintln!(
                "relais sim export: {n} frames written to {}",
                a.out.display()
            );
            Ok(())
        }
        SimCommand::Render(a) => {
            let files = ScenarioFiles::load(&a.dir).map_err(|e| e.to_string())?;
            let n = files.scenario.frame_count();
            if a.frame >= n {
                return Err(format!(
                    "frame {} out of range (the scenario has {n})",
                    a.frame
                ));
            }
            let mut world = World::new(files.scenario).map_err(|e| e.to_string())?;
            let [w, h] = world.scenario.camera.size;
            let (w, h) = (w as usize, h as usize);
            let mut img = vec![0u8; w * h];
            world.render(a.frame, &mut img);
            let view = relais_features::ImageView::new(&img, w, h, w).map_err(|e| e.to_string())?;
            relais_features::io::write_image(&a.out, &view).map_err(|e| e.to_string())
        }
    }
}

/// Runs `relais sim`.
pub(crate) fn run(command: &SimCommand) -> ExitCode {
    match run_inner(command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("relais sim: {e}");
            ExitCode::FAILURE
        }
    }
}
