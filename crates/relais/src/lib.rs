//! The library side of the `relais` command-line tool: the JSON commands as functions
//! (text in, JSON value or message out), so they can be tested and fuzzed without a
//! process. The binary (`src/main.rs`) adds the argument parsing and the files.

pub mod align;
pub mod calib;
pub mod files;
pub mod gp;
mod lines;
pub mod model;
pub mod mti;
pub mod nmea;
pub mod pose_solve;
pub mod recording;
pub mod replay;
pub mod streams;

pub use lines::{cannot_write, print_lines, print_result, report_write, write_line};
