//! Input and output shared by the decoding commands.

use std::io::{Read, Write};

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

/// Prints one value per line on standard output; a closed pipe (`| head`) ends the
/// output quietly.
pub(crate) fn print_lines<T: std::fmt::Display>(values: &[T]) {
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    for v in values {
        if writeln!(stdout, "{v}").is_err() {
            return;
        }
    }
    let _ = stdout.flush();
}
