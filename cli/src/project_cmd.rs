//! `rigcal project` and `rigcal unproject`: points to pixels and pixels to rays through a calibration file's
//! camera, one per line, for scripts.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use rigcal::pipeline::project::{self, ProjectPlan};

/// Project points: `rigcal project camera.yaml --camera cam0 --points points.txt`.
///
/// Reads one point `x y z` a line (camera frame, metres; numbers separated by blanks or commas; blank lines and
/// `#` comments skipped) and prints one line per point: `u v` (full precision: the shortest text that reads back
/// to the same number), or `invalid` where the point is outside the model's domain (behind a pinhole, ...). A bad
/// line is an error naming the file and the line, and nothing is printed. Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct ProjectArgs {
    /// The calibration file.
    calibration: PathBuf,
    /// The camera's name in the file.
    #[arg(long)]
    camera: String,
    /// The points, one `x y z` a line; `-` reads standard input.
    #[arg(long)]
    points: PathBuf,
}

/// Unproject pixels: `rigcal unproject camera.yaml --camera cam0 --pixels pixels.txt`.
///
/// Reads one pixel `u v` a line (the centre of the top-left pixel is 0 0; blank lines and `#` comments skipped)
/// and prints one line per pixel: the unit ray direction `x y z` in the camera frame (full precision), or
/// `invalid` where the model has no ray. A non-central camera model is refused. A bad line is an error naming the
/// file and the line, and nothing is printed. Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct UnprojectArgs {
    /// The calibration file.
    calibration: PathBuf,
    /// The camera's name in the file.
    #[arg(long)]
    camera: String,
    /// The pixels, one `u v` a line; `-` reads standard input.
    #[arg(long)]
    pixels: PathBuf,
}

/// Prints `text` at once (a closed stdout is not an error, as with `out!`).
fn print_all(text: &str) {
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(text.as_bytes());
    let _ = stdout.flush();
}

/// `rigcal project`.
pub fn run_project(args: ProjectArgs) -> Result<ExitCode> {
    let plan = ProjectPlan { calibration: args.calibration, camera: args.camera, input: args.points };
    let mut text = String::new();
    for px in project::project(&plan)? {
        match px {
            Some(p) => text += &format!("{} {}\n", p.x, p.y),
            None => text += "invalid\n",
        }
    }
    print_all(&text);
    Ok(ExitCode::SUCCESS)
}

/// `rigcal unproject`.
pub fn run_unproject(args: UnprojectArgs) -> Result<ExitCode> {
    let plan = ProjectPlan { calibration: args.calibration, camera: args.camera, input: args.pixels };
    let mut text = String::new();
    for ray in project::unproject(&plan)? {
        match ray {
            Some(d) => text += &format!("{} {} {}\n", d.x, d.y, d.z),
            None => text += "invalid\n",
        }
    }
    print_all(&text);
    Ok(ExitCode::SUCCESS)
}
