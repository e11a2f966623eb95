//! Helpers shared by the CLI tests: run the built `rigcal` binary and read what it printed.

use std::process::{Command, Output};

/// Runs `rigcal` with `args`.
pub fn rigcal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigcal")).args(args).output().expect("run rigcal")
}

/// Its standard output and standard error, together.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}
