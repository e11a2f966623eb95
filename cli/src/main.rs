//! `rigcal`: camera calibration from folders of checkerboard images. Thin: parse, build a checked plan, call the
//! library, print.

/// `println!` that ignores a closed stdout (`rigcal models | head -1` must not panic): every command prints
/// through it.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod args;
mod calibrate_cmd;
mod convert_cmd;
mod detect_cmd;
mod diff_cmd;
mod handeye_cmd;
mod pose_cmd;
mod project_cmd;
mod rectify_cmd;
mod refit_cmd;
mod rig_cmd;
mod synth_cmd;
mod validate_cmd;
mod view_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Camera calibration from folders of checkerboard images.
#[derive(Parser, Debug)]
#[command(name = "rigcal", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Calibrate a camera from board images (or given corners): writes a calibration file and a report.
    Calibrate(calibrate_cmd::Args),
    /// Find checkerboard corners in images (files or folders).
    Detect(detect_cmd::Args),
    /// Calibrate a rig of cameras (NAME=FOLDER each, camera 0 first): intrinsics and every cam_from_rig.
    Rig(rig_cmd::RigArgs),
    /// Calibrate a stereo pair (LEFT RIGHT folders or quoted patterns): the two-camera form of `rig`.
    Stereo(rig_cmd::StereoArgs),
    /// Write stereo-rectified images of a pair of a rig file's cameras (cam0=PATH cam1=PATH).
    Rectify(rectify_cmd::Args),
    /// Hand-eye extrinsics (eye-in-hand or eye-to-hand) from board images, robot poses and a calibration file.
    Handeye(handeye_cmd::Args),
    /// Render synthetic checkerboard views with exact ground truth.
    Synth(synth_cmd::Args),
    /// Project points `x y z` (camera frame, metres; one a line) of a file or stdin to pixels `u v`.
    Project(project_cmd::ProjectArgs),
    /// Unproject pixels `u v` (one a line) of a file or stdin to unit ray directions `x y z`.
    Unproject(project_cmd::UnprojectArgs),
    /// A virtual view (perspective, cylindrical, equirectangular) through a camera: seed 000's tiled map, images.
    View(view_cmd::Args),
    /// Convert calibration files to and from other tools' formats (opencv, opencv-xml, ros, kalibr, mrcal, colmap, ocamcalib).
    Convert(convert_cmd::Args),
    /// Validate a calibration on held-out images: camera fixed, board poses fitted, residuals and a verdict.
    Validate(validate_cmd::Args),
    /// Refit an in-air calibration for water from a few in-water views (a central refit, or a flat or dome port).
    RefitWater(refit_cmd::Args),
    /// The projection difference of two calibrations of one camera, after the rotation between their frames.
    Diff(diff_cmd::Args),
    /// The pose of a target (seed 001's coded target, seed 000's two circles and cable, seed 003's LED ring, seed 002's pipe) in each image through a calibrated camera or rig.
    Pose(pose_cmd::Args),
    /// List the camera models and their parameters.
    Models,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Calibrate(a) => calibrate_cmd::run(a),
        Command::Detect(a) => detect_cmd::run(a),
        Command::Synth(a) => synth_cmd::run(a),
        Command::Rectify(a) => rectify_cmd::run(a),
        Command::Handeye(a) => handeye_cmd::run(a),
        Command::Rig(a) => rig_cmd::run_rig(a),
        Command::Stereo(a) => rig_cmd::run_stereo(a),
        Command::Project(a) => project_cmd::run_project(a),
        Command::Unproject(a) => project_cmd::run_unproject(a),
        Command::View(a) => view_cmd::run(a),
        Command::Convert(a) => convert_cmd::run(a),
        Command::Validate(a) => validate_cmd::run(a),
        Command::RefitWater(a) => refit_cmd::run(a),
        Command::Diff(a) => diff_cmd::run(a),
        Command::Pose(a) => pose_cmd::run_pose(a),
        Command::Models => {
            for m in rigcal::camera::MODELS {
                out!("{:<20} {:<55} {}", m.name, m.params.join(" "), m.description);
            }
            Ok(ExitCode::SUCCESS)
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // A library error's message holds its cause's: print a cause only when it says more.
            let mut shown = e.to_string();
            eprintln!("error: {shown}");
            for cause in e.chain().skip(1) {
                let text = cause.to_string();
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                }
                shown = text;
            }
            ExitCode::from(2)
        }
    }
}
