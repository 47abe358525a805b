//! `relais`: the command-line tool of the relais workspace.

mod align_cmd;
mod features;
mod geo;
mod model_cmd;
mod pose;
mod replay_cmd;
mod run_cmd;
mod sim;
mod track;

use clap::{Parser, Subcommand};
use relais::{calib, gp, mti, nmea};
use std::process::ExitCode;

/// relais: camera pose from natural features, with GPS and IMU taking over when vision fails.
#[derive(Debug, Parser)]
#[command(name = "relais", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Convert WGS84 coordinates to Lambert-93, Lambert II étendu, ECEF or local ENU (and back).
    Geo(geo::GeoArgs),
    /// Keypoints (Harris, SURF) and robust image-to-image homographies.
    #[command(subcommand)]
    Features(features::FeaturesCommand),
    /// Models of real buildings from posed views (triangulated, or on the wireframe's faces).
    #[command(subcommand)]
    Model(model_cmd::ModelCommand),
    /// The pose of an image from scratch against a model (or near a prior pose); never a
    /// pose without conclusive support: "no pose: <why>" instead.
    Locate(model_cmd::LocateArgs),
    /// Camera pose from 2D/3D matches (Orthogonal Iteration, P3P + MSAC with outliers).
    #[command(subcommand)]
    Pose(pose::PoseCommand),
    /// Track points from image A to image B (pyramidal Lucas–Kanade): one JSON array of
    /// {"x", "y", "status": tracked|out_of_image|low_texture|large_residual|fb_mismatch, "error"}.
    Track(track::TrackArgs),
    /// Gaussian-process regression (the assistance-error predictor) on JSON samples.
    #[command(subcommand)]
    Gp(gp::GpCommand),
    /// Sensor calibrations: hand-eye, IMU ↔ camera rotation, GPS ↔ camera registration.
    #[command(subcommand)]
    Calib(calib::CalibCommand),
    /// NMEA 0183 logs and streams: sentences or fixes as JSON lines.
    #[command(subcommand)]
    Nmea(nmea::NmeaCommand),
    /// Xsens MTi (Xbus) captures and streams: frames as JSON lines.
    #[command(subcommand)]
    Mti(mti::MtiCommand),
    /// The synthetic outdoor scenario: generate a directory, render a frame.
    #[command(subcommand)]
    Sim(sim::SimCommand),
    /// The main job: the supplementation system on a scenario (the embedded default
    /// without DIR); writes trajectories, events, timings and report.md to --out.
    Replay(replay_cmd::ReplayArgs),
    /// The whole system on a recording (real frames, camera, model, first pose, optional
    /// MTi and GPS captures, calibration and truth); writes what `replay` writes to --out.
    Run(run_cmd::RunArgs),
    /// The semi-automatic initialisation: a local page (127.0.0.1) to align the model's
    /// wireframe on a frame by dragging or clicking, refine it, and save DIR/init.json.
    Align(align_cmd::AlignArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Geo(args) => geo::run(&args),
        Command::Pose(command) => pose::run(&command),
        Command::Model(command) => model_cmd::run_model(&command),
        Command::Locate(args) => model_cmd::run_locate(&args),
        Command::Features(command) => features::run(&command),
        Command::Track(args) => track::run(&args),
        Command::Gp(command) => gp::run(&command),
        Command::Calib(command) => calib::run(&command),
        Command::Nmea(command) => nmea::run(&command),
        Command::Mti(command) => mti::run(&command),
        Command::Sim(command) => sim::run(&command),
        Command::Replay(args) => replay_cmd::run_cmd(&args),
        Command::Run(args) => run_cmd::run_cmd(&args),
        Command::Align(args) => align_cmd::run(&args),
    }
}
