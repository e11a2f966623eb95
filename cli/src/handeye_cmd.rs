//! `rigcal handeye`: hand-eye extrinsics from board images, robot poses and a calibration file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, ValueEnum};
use rigcal::board::{Board, BoardSize};
use rigcal::calib::handeye::Setup;
use rigcal::detect::DetectOptions;
use rigcal::pipeline::handeye::{self, HandEyePlan, Method};

/// Where the camera and the board are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SetupArg {
    /// The camera on the gripper, the board fixed: gripper_from_cam and base_from_board.
    EyeInHand,
    /// The camera fixed, the board on the gripper: base_from_cam and gripper_from_board.
    EyeToHand,
}

/// How the transforms are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Park-Martin's closed form, then maximum likelihood on every corner.
    Ml,
    /// Park-Martin's closed form alone.
    Park,
}

/// Hand-eye calibration: `rigcal handeye --setup eye-in-hand --robot-poses poses.txt IMAGES --calib camera.yaml
/// --board 24x17 --square 0.015 -o handeye.yaml --report handeye.json`.
///
/// The images (sorted by file name) and the robot poses (a row-major 4x4 base_from_gripper per line, metres, in
/// the images' order) must be as many. The output is the calibration file with the transforms added
/// (docs/handeye.md). Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// Image files or folders of images.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// eye-in-hand (camera on the gripper) or eye-to-hand (camera fixed, board on the gripper).
    #[arg(long, value_enum)]
    setup: SetupArg,
    /// The robot poses: a row-major 4x4 base_from_gripper per line, one per image.
    #[arg(long)]
    robot_poses: PathBuf,
    /// The calibration file with the camera (from `rigcal calibrate`).
    #[arg(long)]
    calib: PathBuf,
    /// The camera's name in the file (default: its first camera).
    #[arg(long)]
    camera: Option<String>,
    /// Board size in inner corners, COLSxROWS.
    #[arg(long, value_parser = crate::args::parse_board)]
    board: BoardSize,
    /// Square side in metres.
    #[arg(long)]
    square: f64,
    /// ml (closed form, then maximum likelihood on the corners; the default) or park (closed form alone).
    #[arg(long, value_enum, default_value = "ml")]
    method: MethodArg,
    /// The poses file holds gripper_from_base (the inverse of base_from_gripper).
    #[arg(long)]
    invert_poses: bool,
    /// Output calibration file (YAML, written atomically).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write the JSON report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// `rigcal handeye`.
pub fn run(args: Args) -> Result<ExitCode> {
    crate::args::start_threads(args.threads)?;
    rigcal::pipeline::inputs::check_output_folders(std::iter::once(args.out.as_path()).chain(args.report.as_deref()))?;
    let plan = HandEyePlan {
        setup: match args.setup {
            SetupArg::EyeInHand => Setup::EyeInHand,
            SetupArg::EyeToHand => Setup::EyeToHand,
        },
        robot_poses: args.robot_poses.clone(),
        images: args.images.clone(),
        calibration: args.calib.clone(),
        camera: args.camera.clone(),
        board: Board::new(args.board, args.square)?,
        detect: crate::args::refine_options(DetectOptions::precise(), args.refine_radius)?,
        method: match args.method {
            MethodArg::Ml => Method::Ml,
            MethodArg::Park => Method::Park,
        },
        invert_poses: args.invert_poses,
    };
    let outcome = handeye::run(&plan)?;
    outcome.write(&args.out, args.report.as_deref())?;
    let r = &outcome.report;
    let (x_name, x) = match (&r.gripper_from_cam, &r.base_from_cam) {
        (Some(x), _) => ("gripper_from_cam", x),
        (None, Some(x)) => ("base_from_cam", x),
        (None, None) => anyhow::bail!("the hand-eye report holds no camera transform"),
    };
    let used = r.views.iter().filter(|v| v.used).count();
    out!(
        "hand-eye {} ({}) from {used}/{} images: {x_name} t = [{:.5}, {:.5}, {:.5}] m, corner RMS through the chain \
         {:.3} px",
        r.setup,
        r.method,
        r.views.len(),
        x.t[0],
        x.t[1],
        x.t[2],
        r.rms_px
    );
    if let Some(s) = &r.std {
        out!(
            "  std of cam_from_*: rotation [{:.1e}, {:.1e}, {:.1e}] rad, translation [{:.1e}, {:.1e}, {:.1e}] m",
            s.rotation_rad[0],
            s.rotation_rad[1],
            s.rotation_rad[2],
            s.translation_m[0],
            s.translation_m[1],
            s.translation_m[2]
        );
    }
    for v in r.views.iter().filter(|v| !v.used) {
        out!("  {}: no board", v.file);
    }
    for w in &r.warnings {
        out!("warning: {w}");
    }
    match &args.report {
        Some(p) => out!("wrote {} and {}", args.out.display(), p.display()),
        None => out!("wrote {}", args.out.display()),
    }
    Ok(ExitCode::SUCCESS)
}
