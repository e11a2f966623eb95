//! `rigcal handeye`: hand-eye extrinsics from board images, robot poses and a calibration file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, ValueEnum};
use rigcal::board::{Board, BoardSize};
use rigcal::calib::handeye::poses::PoseNoise;
use rigcal::calib::handeye::{ClosedForm, Method, Setup};
use rigcal::detect::DetectOptions;
use rigcal::pipeline::handeye::{self, HandEyePlan, HandEyeSource, MountSource};

/// Where the camera and the board are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SetupArg {
    /// The camera on the gripper, the board fixed: gripper_from_cam and base_from_board.
    EyeInHand,
    /// The camera fixed, the board on the gripper: base_from_cam and gripper_from_board.
    EyeToHand,
    /// The camera fixed, the board on the last link with a known gripper_from_board (--mount, or the calibration
    /// file's gripper_from_board or joint6_from_board): base_from_cam, fused over the views.
    KnownMount,
}

/// How the transforms are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// A start (the certified solution with the `certified` feature, else the best closed form), then maximum
    /// likelihood on the poses and, with corners, on every corner.
    Ml,
    /// The certified (convex SDP) solution alone (needs the `certified` feature).
    Certified,
    /// Tsai and Lenz's closed form alone.
    Tsai,
    /// Park and Martin's closed form alone.
    Park,
    /// Daniilidis's dual-quaternion closed form alone.
    Daniilidis,
    /// Andreff's linear closed form alone.
    Andreff,
    /// Shah's AX = ZB closed form alone.
    Shah,
}

/// Hand-eye calibration: `rigcal handeye --setup eye-in-hand --robot-poses poses.txt IMAGES --calib camera.yaml
/// --board 24x17 --square 0.015 -o handeye.yaml --report handeye.json`.
///
/// The views are images of the board (with --calib, --board, --square), given cam_from_board poses
/// (--target-poses, CSV frame_id,tx,ty,tz,qx,qy,qz,qw) or given corners (--corners, CSV frame_id,corner_id,u,v,
/// with --calib, --board, --square). Robot poses (base_from_gripper, metres) are a row-major 4x4 per line matched
/// by order, or CSV / YAML matched by frame name (docs/handeye.md). The output is the calibration file (or a file
/// of transforms alone) with the transforms added. Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// Image files or folders of images.
    #[arg(required_unless_present_any = ["target_poses", "corners"], conflicts_with_all = ["target_poses", "corners"])]
    images: Vec<PathBuf>,
    /// eye-in-hand (camera on the gripper), eye-to-hand (camera fixed, board on the gripper) or known-mount.
    #[arg(long, value_enum)]
    setup: SetupArg,
    /// The robot poses: base_from_gripper per view (4x4 rows, CSV or YAML; docs/handeye.md).
    #[arg(long)]
    robot_poses: PathBuf,
    /// Given board poses instead of images: cam_from_board per frame, CSV frame_id,tx,ty,tz,qx,qy,qz,qw.
    #[arg(long, conflicts_with = "corners")]
    target_poses: Option<PathBuf>,
    /// Given corners instead of images: CSV frame_id,corner_id,u,v (needs --calib, --board, --square).
    #[arg(long)]
    corners: Option<PathBuf>,
    /// The calibration file with the camera (from `rigcal calibrate`); optional with --target-poses.
    #[arg(long)]
    calib: Option<PathBuf>,
    /// The camera's name in the file (default: its first camera).
    #[arg(long)]
    camera: Option<String>,
    /// Board size in inner corners, COLSxROWS (images, corners).
    #[arg(long, value_parser = crate::args::parse_board)]
    board: Option<BoardSize>,
    /// Square side in metres (images, corners).
    #[arg(long)]
    square: Option<f64>,
    /// known-mount: a file with one pose, gripper_from_board (default: the calibration file's gripper_from_board
    /// or joint6_from_board).
    #[arg(long)]
    mount: Option<PathBuf>,
    /// ml (the default), certified, tsai, park, daniilidis, andreff or shah.
    #[arg(long, value_enum, default_value = "ml")]
    method: MethodArg,
    /// Estimate the camera's parameters jointly with the hand-eye transforms (corners and images only).
    #[arg(long)]
    intrinsics: bool,
    /// A noise model of the robot's poses for the corner fit, DEG,MM per axis (for example 0.03,0.4): each view's
    /// robot pose becomes an unknown held near the measured one.
    #[arg(long, value_parser = parse_noise)]
    robot_noise: Option<PoseNoise>,
    /// The poses file holds gripper_from_base (the inverse of base_from_gripper).
    #[arg(long)]
    invert_poses: bool,
    /// Output calibration file (YAML, written atomically).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write the JSON report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the HTML report here: one self-contained page (the transforms, per-view RMS through the chain
    /// and pose residuals, the residual vectors, the cameras and boards in the base frame from above).
    #[arg(long)]
    html: Option<PathBuf>,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// `DEG,MM`: a robot-pose noise model.
fn parse_noise(s: &str) -> std::result::Result<PoseNoise, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("'{s}': expected DEG,MM (two positive numbers, for example 0.03,0.4)");
    let [d, m] = parts.as_slice() else { return Err(bad()) };
    let (d, m): (f64, f64) = (d.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
    if !(d > 0.0 && m > 0.0 && d.is_finite() && m.is_finite()) {
        return Err(bad());
    }
    Ok(PoseNoise { rotation_rad: d.to_radians(), translation_m: m / 1e3 })
}

/// `rigcal handeye`.
pub fn run(args: Args) -> Result<ExitCode> {
    crate::args::start_threads(args.threads)?;
    rigcal::pipeline::inputs::check_output_folders(
        std::iter::once(args.out.as_path()).chain(args.report.as_deref()).chain(args.html.as_deref()),
    )?;
    let board = match (args.board, args.square) {
        (Some(b), Some(s)) => Some(Board::new(b, s)?),
        (None, None) => None,
        _ => anyhow::bail!("--board and --square go together"),
    };
    if args.mount.is_some() && args.setup != SetupArg::KnownMount {
        anyhow::bail!("--mount is for --setup known-mount");
    }
    let source = match (&args.target_poses, &args.corners) {
        (Some(p), _) => HandEyeSource::TargetPoses(p.clone()),
        (None, Some(c)) => HandEyeSource::Corners(c.clone()),
        (None, None) => HandEyeSource::Images {
            images: args.images.clone(),
            detect: crate::args::refine_options(DetectOptions::precise(), args.refine_radius)?,
        },
    };
    let plan = HandEyePlan {
        setup: match args.setup {
            SetupArg::EyeInHand => Setup::EyeInHand,
            SetupArg::EyeToHand | SetupArg::KnownMount => Setup::EyeToHand,
        },
        mount: (args.setup == SetupArg::KnownMount)
            .then(|| args.mount.clone().map_or(MountSource::Calibration, MountSource::File)),
        robot_poses: args.robot_poses.clone(),
        source,
        calibration: args.calib.clone(),
        camera: args.camera.clone(),
        board,
        method: match args.method {
            MethodArg::Ml => Method::Ml,
            MethodArg::Certified => Method::Certified,
            MethodArg::Tsai => Method::Closed(ClosedForm::Tsai),
            MethodArg::Park => Method::Closed(ClosedForm::Park),
            MethodArg::Daniilidis => Method::Closed(ClosedForm::Daniilidis),
            MethodArg::Andreff => Method::Closed(ClosedForm::Andreff),
            MethodArg::Shah => Method::Closed(ClosedForm::Shah),
        },
        invert_poses: args.invert_poses,
        intrinsics: args.intrinsics,
        robot_noise: args.robot_noise,
    };
    let images = if args.target_poses.is_none() && args.corners.is_none() {
        rigcal::imageio::collect_image_files(&args.images).map_or(0, |f| f.len())
    } else {
        0
    };
    let bar = crate::args::image_bar(images, false);
    let outcome = handeye::run_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let outcome = outcome?;
    if let Some(h) = &args.html {
        outcome.write_html(h)?;
    }
    outcome.write(&args.out, args.report.as_deref())?;
    let r = &outcome.report;
    let (x_name, x) = match (&r.gripper_from_cam, &r.base_from_cam) {
        (Some(x), _) => ("gripper_from_cam", x),
        (None, Some(x)) => ("base_from_cam", x),
        (None, None) => anyhow::bail!("the hand-eye report holds no camera transform"),
    };
    let used = r.views.iter().filter(|v| v.used).count();
    let chain = r.rms_px.map(|v| format!(", corner RMS through the chain {v:.3} px")).unwrap_or_default();
    out!(
        "hand-eye {} ({}, from {}) with {used}/{} views: {x_name} t = [{:.5}, {:.5}, {:.5}] m{chain}",
        r.setup,
        r.method,
        r.start,
        r.views.len(),
        x.t[0],
        x.t[1],
        x.t[2],
    );
    out!(
        "  board pose noise {:.3} deg, {:.2} mm; certificate: {}",
        r.pose_noise.rotation_deg,
        r.pose_noise.translation_mm,
        match (&r.certificate.tight, &r.certificate.note) {
            (Some(true), _) => "tight".to_string(),
            (Some(false), _) => "NOT tight".to_string(),
            (None, Some(n)) => n.clone(),
            (None, None) => "none".to_string(),
        }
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
    if let Some(m) = &r.mount_check {
        if let (Some(a), Some(t)) = (m.rotation_deg, m.translation_mm) {
            out!("  the mount against a free estimate: {a:.3} deg, {t:.2} mm");
        }
    }
    for w in &r.warnings {
        out!("warning: {w}");
    }
    match &args.report {
        Some(p) => out!("wrote {} and {}", args.out.display(), p.display()),
        None => out!("wrote {}", args.out.display()),
    }
    if let Some(h) = &args.html {
        out!("wrote {}", h.display());
    }
    Ok(ExitCode::SUCCESS)
}
