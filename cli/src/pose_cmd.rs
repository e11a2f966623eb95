//! `rigcal pose`: the pose of a target in each image through a calibrated camera (crate `rigcal-pose`,
//! `docs/pose.md`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rigcal_pose::run::{run, write_report, PoseJob};

/// The target's pose in each image: `rigcal pose two-circles --calib camera.yaml --target two-circles.yaml
/// images/ --report poses.json` (or `led-ring` with a `type: led-ring` target file).
#[derive(Parser, Debug)]
pub struct Args {
    #[command(subcommand)]
    target: TargetCommand,
}

#[derive(Subcommand, Debug)]
enum TargetCommand {
    /// Seed 000's two coplanar circles of different radii (target file `type: two-circles`).
    TwoCircles(Common),
    /// Seed 003's LED ring and tail LED (target file `type: led-ring`; colour images: cyan ring, red tail).
    LedRing(Common),
}

/// What every estimator takes.
#[derive(Parser, Debug)]
#[command(
    after_help = "Writes poses.json: {\"images\": [{\"file\", \"found\", \"cam_from_target\": {\"R\", \"t\"}, \"ms\", \"warnings\"}]}, \
one entry per image (cam_from_target only when found: rows of R, t in metres; ms the estimate's time without \
decoding the image), and prints one line per image. A target not seen (none, several, edge-on, cut by the border) \
is found: false with a warning; an LED ring without its tail LED is found without yaw, with a warning. Errors \
(exit status 2): an unreadable calibration, target or image file, an image whose size is not the camera's, a \
target file with a negative length or of another type. docs/pose.md has the details."
)]
struct Common {
    /// The calibration file (`rigcal calibrate`'s).
    #[arg(long)]
    calib: PathBuf,
    /// The camera's name in it (needed when it has several).
    #[arg(long)]
    camera: Option<String>,
    /// The target file (YAML, lengths in metres; examples in `fixtures/targets/`).
    #[arg(long)]
    target: PathBuf,
    /// Image files or folders of them.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Where to write the report (JSON).
    #[arg(long)]
    report: PathBuf,
}

/// `rigcal pose`.
pub fn run_pose(args: Args) -> Result<ExitCode> {
    let (c, kind) = match args.target {
        TargetCommand::TwoCircles(c) => (c, "two-circles"),
        TargetCommand::LedRing(c) => (c, "led-ring"),
    };
    let job = PoseJob { calib: c.calib, camera: c.camera, target: c.target, images: c.images };
    let report = run(&job, kind)?;
    write_report(&c.report, &report).with_context(|| format!("writing {}", c.report.display()))?;
    let found = report.images.iter().filter(|i| i.found).count();
    for img in &report.images {
        match &img.cam_from_target {
            Some(p) => {
                out!("{}: found, t = [{:.4}, {:.4}, {:.4}] m, {:.1} ms", img.file, p.t[0], p.t[1], p.t[2], img.ms)
            }
            None => out!("{}: not found ({})", img.file, img.warnings.join("; ")),
        }
    }
    out!("{found} of {} images: target found; report {}", report.images.len(), c.report.display());
    Ok(ExitCode::SUCCESS)
}
