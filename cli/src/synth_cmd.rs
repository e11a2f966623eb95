//! `rigcal synth`, and the comparison of detections with a rendered set's ground truth.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use rigcal::board::{Board, BoardSize};
use rigcal::camera::{Camera, ModelKind};
use rigcal::detect::DetectionReport;
use rigcal::pipeline::synth::{default_params, read_transforms};
use rigcal::synth::{self, OutputFormat, RigCamera, SynthPlan, ViewSpec};

/// Render synthetic checkerboard views with exact ground truth.
///
/// Writes view_000.png ... (or cam0/, cam1/ ... for a rig) and ground_truth.json into the output folder.
/// Defaults are the project's default set (calib_sets/default): pinhole-radtan5 640x480, 9x6 board of 30 mm
/// squares, 12 views tilted up to 50 degrees, blur 0.7 px, noise 2 grey levels, seed 1.
#[derive(Parser, Debug)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(short, long)]
    out: PathBuf,
    /// Number of views.
    #[arg(long, default_value_t = 12)]
    views: usize,
    /// Image size WIDTHxHEIGHT. Without --params the default camera is scaled to it.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Board size in inner corners, COLSxROWS.
    #[arg(long, default_value = "9x6", value_parser = crate::args::parse_board)]
    board: BoardSize,
    /// Square side in metres.
    #[arg(long, default_value_t = 0.03)]
    square: f64,
    /// Camera model (see `rigcal models`).
    #[arg(long, default_value = "pinhole-radtan5")]
    model: String,
    /// Camera parameters in the model's order, comma-separated. Default: the default camera scaled to --size (for
    /// kannala-brandt: the fisheye of the ros-fisheye-8x6 data set, scaled).
    #[arg(long, allow_hyphen_values = true)]
    params: Option<String>,
    /// Gaussian blur sigma, pixels.
    #[arg(long, default_value_t = 0.7)]
    blur: f64,
    /// Gaussian noise sigma, grey levels (0..255 scale).
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Illumination gradient g in [0, 1): brightness ramps from 1-g to 1+g across the image.
    #[arg(long, default_value_t = 0.0)]
    gradient: f64,
    /// Largest board tilt, degrees.
    #[arg(long, default_value_t = 50.0)]
    max_tilt: f64,
    /// Sub-pixels per pixel side for the exact area filtering (1-16).
    #[arg(long, default_value_t = 4)]
    subsamples: u32,
    /// Seed of poses, gradient and noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Image format: png or jpeg.
    #[arg(long, default_value = "png")]
    format: String,
    /// JPEG quality (1-100).
    #[arg(long, default_value_t = 95)]
    quality: u8,
    /// Bits per sample for PNG: 8 or 16.
    #[arg(long, default_value_t = 8)]
    bit_depth: u8,
    /// Board poses instead of generated ones: a JSON file holding a list of rig_from_board transforms
    /// `[{"R": [[..],[..],[..]], "t": [x, y, z]}, ...]` (metres), one view each; --views is then ignored.
    #[arg(long)]
    poses: Option<PathBuf>,
    /// Rig extrinsics instead of a row of cameras: a JSON file holding a list of cam_from_rig transforms, one per
    /// camera, camera 0 the identity; every camera uses --model and --params.
    #[arg(long, conflicts_with_all = ["cameras", "baseline", "toe_in"])]
    rig: Option<PathBuf>,
    /// Number of cameras: more than one renders a rig of cameras in a row along x.
    #[arg(long, default_value_t = 1)]
    cameras: usize,
    /// Distance between neighbouring rig cameras, metres.
    #[arg(long, default_value_t = 0.1)]
    baseline: f64,
    /// Toe-in of the rig cameras towards the middle, degrees.
    #[arg(long, default_value_t = 3.0)]
    toe_in: f64,
    /// Render through a housing: `flat` (a flat port, the --port-* and --n-* flags) or `dome` (a dome port, the
    /// --dome-* and --n-* flags): every sub-sample's ray is traced through its two surfaces by Snell's law, the
    /// true corners are the exact housed projection; or `none` (in air).
    #[arg(long, value_enum, default_value = "none")]
    housing: crate::args::HousingKind,
    /// The port (with --housing flat or dome).
    #[command(flatten)]
    port: crate::args::PortArgs,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Builds the checked plan from the flags.
fn plan(args: &Args) -> Result<SynthPlan> {
    let mut plan = SynthPlan::default_mono();
    let (w, h) = crate::args::parse_size(&args.size, 16)?;
    let model = ModelKind::from_name(&args.model)?;
    let params = match &args.params {
        Some(p) => p
            .split(',')
            .map(|v| v.trim().parse::<f64>().with_context(|| format!("--params: '{v}' is not a number")))
            .collect::<Result<Vec<_>>>()?,
        None => default_params(model, w, h),
    };
    let camera = Camera::new(model, params, w, h)?;
    let rig = match &args.rig {
        Some(path) => read_transforms(path)?,
        None => synth::simple_rig(args.cameras, args.baseline, args.toe_in)?,
    };
    plan.cameras = rig.into_iter().map(|cam_from_rig| RigCamera { camera: camera.clone(), cam_from_rig }).collect();
    plan.board = Board::new(args.board, args.square)?;
    let mut options = match &plan.views {
        ViewSpec::Generated { options, .. } => *options,
        ViewSpec::Explicit(_) => Default::default(),
    };
    options.max_tilt_deg = args.max_tilt;
    plan.views = match &args.poses {
        Some(path) => ViewSpec::Explicit(read_transforms(path)?),
        None => ViewSpec::Generated { count: args.views, options },
    };
    plan.port = match args.housing {
        crate::args::HousingKind::None => None,
        crate::args::HousingKind::Flat => Some(rigcal::camera::housing::Port::Flat(args.port.port()?)),
        crate::args::HousingKind::Dome => Some(rigcal::camera::housing::Port::Dome(args.port.dome()?)),
    };
    plan.blur = args.blur;
    plan.noise = args.noise;
    plan.gradient = args.gradient;
    plan.subsamples = args.subsamples;
    plan.seed = args.seed;
    plan.bit_depth = args.bit_depth;
    plan.format = match args.format.as_str() {
        "png" => OutputFormat::Png,
        "jpeg" | "jpg" => OutputFormat::Jpeg { quality: args.quality },
        other => bail!("invalid --format '{other}': png or jpeg"),
    };
    plan.check()?;
    Ok(plan)
}

pub fn run(args: Args) -> Result<ExitCode> {
    let plan = plan(&args)?;
    let total = plan.view_count() * plan.cameras.len();
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images rendered, {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = |done: usize, _total: usize| bar.set_position(done as u64);
    let summary = synth::render_set_with_progress(&plan, &args.out, &progress)?;
    bar.finish_and_clear();
    out!(
        "rendered {} views x {} camera(s) into {} ({} images show every corner); ground truth in {}",
        summary.views,
        summary.cameras,
        summary.out_dir.display(),
        summary.images_all_corners_visible,
        summary.truth_file.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Prints the corner errors of detections against a rendered set's ground truth (`rigcal detect --truth`).
pub fn print_truth_errors(report: &DetectionReport, truth_path: &Path) -> Result<()> {
    let truth = synth::load_truth(truth_path)?;
    let stats = rigcal::evaluate::compare_with_truth(report, &truth, truth_path)?;
    out!(
        "against {}: {} of {} images with a full board matched, {} corners: median {:.4} px, mean {:.4}, 95th percentile {:.4}, max {:.4}",
        truth_path.display(),
        stats.images_matched,
        stats.images_with_board,
        stats.corners,
        stats.median,
        stats.mean,
        stats.p95,
        stats.max
    );
    if stats.misordered > 0 {
        out!("{} image(s) had their corners in a different order than the ground truth", stats.misordered);
    }
    Ok(())
}
