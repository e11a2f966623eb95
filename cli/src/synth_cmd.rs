//! `rigcal synth` (placeholder until the renderer lands) and ground-truth comparison.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::detect::DetectionReport;

/// Render synthetic checkerboard views with exact ground truth.
#[derive(Parser, Debug)]
pub struct Args {
    /// Output folder.
    #[arg(short, long)]
    out: PathBuf,
}

pub fn run(_args: Args) -> Result<ExitCode> {
    bail!("synth: not wired yet")
}

pub fn print_truth_errors(_report: &DetectionReport, _truth: &Path) -> Result<()> {
    Ok(())
}
