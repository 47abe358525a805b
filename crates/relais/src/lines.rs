//! Input and output shared by the decoding commands.

use std::io::{Read, Write};

/// Longest `--timeout` accepted, s (a million seconds, eleven and a half days: past it a
/// deadline would overflow the clock on some systems, and no serial read waits that long).
pub(crate) const MAX_TIMEOUT_S: f64 = 1e6;

/// `--timeout` as a duration: a positive number of seconds up to [`MAX_TIMEOUT_S`].
///
/// # Errors
/// A message naming the option.
pub(crate) fn timeout_arg(seconds: f64) -> Result<std::time::Duration, String> {
    if seconds > 0.0 && seconds <= MAX_TIMEOUT_S {
        Ok(std::time::Duration::from_secs_f64(seconds))
    } else {
        Err(format!(
            "--timeout {seconds}: a number of seconds above 0 and at most {MAX_TIMEOUT_S:e} is required"
        ))
    }
}

/// The bytes of `file`, or of standard input for `-`.
pub(crate) fn read_input(file: &str) -> std::io::Result<Vec<u8>> {
    if file == "-" {
        let mut bytes = Vec::new();
        std::io::stdin().read_to_end(&mut bytes)?;
        Ok(bytes)
    } else {
        std::fs::read(file)
    }
}

/// Writes `v` and a newline to `out`: `Ok(false)` when the reader has gone away (a closed
/// pipe, as with `| head`), which is not an error: the reader has what it wanted, and
/// nothing more should be written.
///
/// # Errors
/// Any other write error (a full disk, a closed terminal).
pub fn write_line(out: &mut impl Write, v: impl std::fmt::Display) -> std::io::Result<bool> {
    quiet_on_closed_pipe(writeln!(out, "{v}"))
}

/// `Ok(false)` for a broken pipe, `Ok(true)` for success, other errors unchanged.
fn quiet_on_closed_pipe(r: std::io::Result<()>) -> std::io::Result<bool> {
    match r {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(e),
    }
}

/// Prints one value per line on standard output, stopping quietly when the reader goes
/// away ([`write_line`]).
///
/// # Errors
/// Any other write error.
pub fn print_lines<T: std::fmt::Display>(values: &[T]) -> std::io::Result<()> {
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    for v in values {
        if !write_line(&mut stdout, v)? {
            return Ok(());
        }
    }
    quiet_on_closed_pipe(stdout.flush()).map(|_| ())
}

/// Prints `v` on a line of standard output for the command named `command` (as in
/// "relais track"): success, also when the reader has gone away; a failure with a message
/// on any other write error.
pub fn print_result(command: &str, v: impl std::fmt::Display) -> std::process::ExitCode {
    report_write(command, print_lines(&[v]))
}

/// Success for `Ok`; the message "`command`: cannot write the output: …" and failure for
/// a write error.
pub fn report_write(command: &str, r: std::io::Result<()>) -> std::process::ExitCode {
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{command}: {}", cannot_write(e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The message of a failed write to standard output.
pub fn cannot_write(e: std::io::Error) -> String {
    format!("cannot write the output: {e}")
}
