//! `relais align DIR`: the local page that aligns the model on a frame and saves init.json.

use clap::Args;
use relais::align::{self, Session, StartPose};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `relais align`.
#[derive(Debug, Args)]
#[command(
    after_help = "The page (http://127.0.0.1:P/) shows the frame with the model's \
wireframe at the current pose. Drag to turn the model, shift-drag (or the right button) to \
move it, the wheel to bring it nearer or farther; or click a model vertex, then where it \
is in the image: from four clicks on, the pose is solved and redrawn with each click's \
residual. \"refine\" matches the model from the aligned pose; \"save\" writes DIR/init.json \
(the first frame's pose `relais run` starts from). The server listens on 127.0.0.1 only. \
The HTTP API is in the relais crate's `align` module documentation."
)]
pub(crate) struct AlignArgs {
    /// Recording folder: camera.json, model.json or model.cao, frames.csv, optional init.json.
    dir: PathBuf,
    /// The frame to align on (a path, or a file name under DIR/frames); default the first
    /// of frames.csv.
    #[arg(long, value_name = "FILE")]
    frame: Option<PathBuf>,
    /// Port on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 8080)]
    port: u16,
}

pub(crate) fn run(args: &AlignArgs) -> ExitCode {
    let session = match Session::open(&args.dir, args.frame.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("relais align: {e}");
            return ExitCode::from(2);
        }
    };
    if let StartPose::Front(_, why) = &session.start {
        eprintln!("relais align: {why}");
    }
    let (server, addr) = match align::bind(args.port) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("relais align: {e}");
            return ExitCode::from(2);
        }
    };
    println!("listening on http://{addr}/");
    eprintln!(
        "relais align: {} on {} ({} vertices, {} edges); Ctrl-C to stop",
        args.dir.display(),
        session.frame_path.display(),
        session.vertices.len(),
        session.edges.len()
    );
    align::serve(&server, &session);
    ExitCode::SUCCESS
}
