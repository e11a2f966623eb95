//! `rigcal pose`: the pose of a target in each image through a calibrated camera (crate `rigcal-pose`,
//! `docs/pose.md`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rigcal_pose::run::{run, run_cable as cable_lines, run_pipe as pipe_poses, write_report, PipeJob, PoseJob};

/// The target's pose in each image: `rigcal pose two-circles --calib camera.yaml --target two-circles.yaml
/// images/ --report poses.json` (or `coded-target`, `led-ring` with a target file of that type).
#[derive(Parser, Debug)]
pub struct Args {
    #[command(subcommand)]
    target: TargetCommand,
}

#[derive(Subcommand, Debug)]
enum TargetCommand {
    /// Seed 001's coded concentric target: a black disc, a concentric white disc and white code dots (target
    /// file `type: coded-target`).
    CodedTarget(Common),
    /// Seed 000's two coplanar circles of different radii (target file `type: two-circles`).
    TwoCircles(Common),
    /// Seed 003's LED ring and tail LED (target file `type: led-ring`; colour images: cyan ring, red tail).
    LedRing(Common),
    /// Seed 000's cable on the floor, the camera looking straight down from a known height (no target file).
    Cable(CableArgs),
    /// Seed 002's pipe: a yellow cylinder of known radius and length seen by a calibrated stereo rig (or one
    /// camera), with optional tracking over a sequence.
    Pipe(PipeArgs),
}

/// `rigcal pose pipe`.
#[derive(Parser, Debug)]
#[command(
    after_help = "Writes poses.json: {\"down_in_cam\", \"down_from\", \"images\": [{\"file\", \"right_file\", \"found\", \"cam_from_pipe\": {\"R\", \"t\"}, \"base_from_pipe\", \"axis_only\", \"tracked\", \"accepted\", \"ms\", \"warnings\"}]}, one entry per left image. The pipe frame: origin at the cylinder's centre, y along its axis (towards the camera's right, or away from it), z gravity across the axis, x = y cross z. cam_from_pipe is in the left camera's frame (the file's first camera); base_from_pipe when the file has a base frame. axis_only: no end was seen, the position along the axis is the visible part's middle (or, tracking, the tracker's). With --frames-per-second the images form a sequence: edge trackers (alpha-beta) and the pose tracker (gates 1 m and 30 degrees) run, tracked says the pose is the tracker's and accepted that it took the frame's measurement; --odometry gives the vehicle's motion for the prediction (else a constant velocity). Errors (exit status 2): an unreadable calibration file or image, right images with a one-camera file, folders of different counts, an image or mask of another size, a radius, length or frame rate that is not positive. docs/pose.md has the details."
)]
struct PipeArgs {
    /// The calibration file: a rig file from `rigcal stereo` or `rigcal rig` (its first camera is the left one,
    /// its second the right one) or a one-camera file.
    #[arg(long)]
    calib: PathBuf,
    /// The pipe's radius, metres.
    #[arg(long, allow_hyphen_values = true)]
    radius: f64,
    /// The pipe's length, metres.
    #[arg(long, allow_hyphen_values = true)]
    length: f64,
    /// Left images: files or a folder.
    left: PathBuf,
    /// Right images: files or a folder, paired with the left ones in order (omit for one camera).
    right: Option<PathBuf>,
    /// The sequence's frame rate: turns the trackers on.
    #[arg(long, allow_hyphen_values = true)]
    frames_per_second: Option<f64>,
    /// A folder of masks MASK_DIR/<camera name>/<image file name>: non-zero pixels are hidden (the arm).
    #[arg(long, value_name = "MASK_DIR")]
    mask: Option<PathBuf>,
    /// Gravity X,Y,Z in the left camera's frame (default: the file's base frame's -z, else the camera's +y).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    down: Option<Vec<f64>>,
    /// The pipe's hue range MIN,MAX after grey-world restoration, degrees (default 15,75: yellow; MIN > MAX
    /// wraps through 0, e.g. 340,20 for red).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    hue: Option<Vec<f64>>,
    /// The vehicle's odometry for the trackers' prediction: a JSON list of one world_from_cam {"R", "t"} (the
    /// left camera) per frame (without it the trackers predict a constant velocity).
    #[arg(long)]
    odometry: Option<PathBuf>,
    /// Where to write the report (JSON).
    #[arg(long)]
    report: PathBuf,
}

/// `rigcal pose cable`.
#[derive(Parser, Debug)]
#[command(
    after_help = "Writes lines.json: {\"images\": [{\"file\", \"found\", \"line_in_cam\": {\"point\", \"direction\"}, \"angle_rad\", \"intercept_m\", \"ms\", \"warnings\"}]}: the cable's centre line on the floor plane z = HEIGHT of the camera frame (point: its point nearest the camera's nadir), the paper's angle theta from the camera's x axis and the perpendicular offset from the nadir. A cable not seen is found: false with a warning. docs/pose.md has the details."
)]
struct CableArgs {
    /// The calibration file (`rigcal calibrate`'s).
    #[arg(long)]
    calib: PathBuf,
    /// The camera's name in it (needed when it has several).
    #[arg(long)]
    camera: Option<String>,
    /// The floor's distance below the camera along its optical axis, metres (from the sonar).
    #[arg(long, allow_hyphen_values = true)]
    height: f64,
    /// Image files or folders of them.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Where to write the report (JSON).
    #[arg(long)]
    report: PathBuf,
}

/// What every estimator takes.
#[derive(Parser, Debug)]
#[command(
    after_help = "Writes poses.json: {\"images\": [{\"file\", \"found\", \"cam_from_target\": {\"R\", \"t\"}, \"ms\", \"warnings\"}]}, \
one entry per image (cam_from_target only when found: rows of R, t in metres; ms the estimate's time without \
decoding the image), and prints one line per image. A target not seen (none, several, edge-on, cut by the border, \
a coded target of another code) is found: false with a warning; an LED ring without its tail LED is found without yaw, with a warning. Errors \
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
        TargetCommand::CodedTarget(c) => (c, "coded-target"),
        TargetCommand::TwoCircles(c) => (c, "two-circles"),
        TargetCommand::LedRing(c) => (c, "led-ring"),
        TargetCommand::Cable(c) => return run_cable(c),
        TargetCommand::Pipe(c) => return run_pipe(c),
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

/// `rigcal pose cable`.
fn run_cable(c: CableArgs) -> Result<ExitCode> {
    let report = cable_lines(&c.calib, c.camera.as_deref(), c.height, &c.images)?;
    write_report(&c.report, &report).with_context(|| format!("writing {}", c.report.display()))?;
    for img in &report.images {
        match (img.angle_rad, img.intercept_m) {
            (Some(a), Some(b)) => {
                out!("{}: cable at {:.2} deg, offset {:.4} m, {:.1} ms", img.file, a.to_degrees(), b, img.ms)
            }
            _ => out!("{}: not found ({})", img.file, img.warnings.join("; ")),
        }
    }
    let found = report.images.iter().filter(|i| i.found).count();
    out!("{found} of {} images: cable found; report {}", report.images.len(), c.report.display());
    Ok(ExitCode::SUCCESS)
}

/// `rigcal pose pipe`.
fn run_pipe(c: PipeArgs) -> Result<ExitCode> {
    let down = match c.down.as_deref() {
        None => None,
        Some([x, y, z]) => Some([*x, *y, *z]),
        Some(d) => anyhow::bail!("--down takes three numbers X,Y,Z, not {}", d.len()),
    };
    let hue = match c.hue.as_deref() {
        None => None,
        Some([lo, hi]) => Some([*lo, *hi]),
        Some(h) => anyhow::bail!("--hue takes two numbers MIN,MAX, not {}", h.len()),
    };
    let job = PipeJob {
        calib: c.calib,
        radius: c.radius,
        length: c.length,
        left: vec![c.left],
        right: c.right.map(|r| vec![r]),
        fps: c.frames_per_second,
        mask_dir: c.mask,
        down,
        odometry: c.odometry,
        hue,
    };
    let report = pipe_poses(&job)?;
    write_report(&c.report, &report).with_context(|| format!("writing {}", c.report.display()))?;
    for img in &report.images {
        match &img.cam_from_pipe {
            Some(p) => out!(
                "{}: {}{}, t = [{:.4}, {:.4}, {:.4}] m, {:.1} ms",
                img.file,
                if img.found { "found" } else { "predicted" },
                if img.axis_only { " (axis only)" } else { "" },
                p.t[0],
                p.t[1],
                p.t[2],
                img.ms
            ),
            None => out!("{}: not found ({})", img.file, img.warnings.join("; ")),
        }
    }
    let found = report.images.iter().filter(|i| i.found).count();
    out!("{found} of {} frames: pipe found; report {}", report.images.len(), c.report.display());
    Ok(ExitCode::SUCCESS)
}
