//! `rigcal validate`: a calibration judged on images it never saw (held-out residuals, a verdict).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::board::{Board, BoardSize};
use rigcal::detect::DetectOptions;
use rigcal::pipeline::inputs::check_output_folders;
use rigcal::pipeline::validate::{self, ValidateCamera, ValidatePlan, ValidateReport, Verdict};

/// Validate a calibration on held-out images: the camera (a rig's cameras and their cam_from_rig) fixed, each
/// view's (each frame's) board pose fitted, the corners' residuals reported.
///
/// Mono: `rigcal validate camera.yaml IMAGES... --board 9x6 --square 0.03 [--camera NAME] --report v.json`.
/// Rig: `rigcal validate rig.yaml cam0=DIR cam1=DIR ... --board 9x6 --square 0.03` (one board pose per frame).
/// The verdict is `inconsistent` when the held-out RMS exceeds 1.3 times the file's RMS (another camera, a
/// changed focus); it is printed with a warning on stderr and written in the report, and the exit status is
/// still 0. Exit status 2 on an error (nothing is written then). See docs/validate.md.
#[derive(Parser, Debug)]
pub struct Args {
    /// The calibration file (rigcal YAML).
    calibration: PathBuf,
    /// Image files, folders (not recursive) or quoted patterns; for a rig NAME=DIR per camera.
    #[arg(required_unless_present = "detections")]
    inputs: Vec<String>,
    /// One camera's corners from a detection JSON (`rigcal detect --json`, bench/opencv_detect.py) instead of
    /// images.
    #[arg(long, conflicts_with = "inputs")]
    detections: Option<PathBuf>,
    /// Board size in inner corners, COLSxROWS (OpenCV's 9x6 board has 10x7 squares).
    #[arg(long, value_parser = crate::args::parse_board)]
    board: BoardSize,
    /// Square side in metres (the board poses use it; the residuals do not depend on it).
    #[arg(long)]
    square: f64,
    /// The camera of the file the images are from (needed when the file holds several, without NAME=DIR).
    #[arg(long)]
    camera: Option<String>,
    /// How a rig's frames are matched across cameras: `name` (file name without extension) or `number`.
    #[arg(long = "match", value_enum, default_value = "name")]
    frame_match: crate::rig_cmd::FrameMatch,
    /// Write the JSON report here (per view and per corner residuals, the verdict).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the HTML report here: the verdict, per-view held-out RMS and each camera's residual vectors, one
    /// self-contained page.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12, as calibrate).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print only the summary line.
    #[arg(long)]
    quiet: bool,
}

/// The cameras of the inputs: NAME=DIR items (a rig, or one camera of a file), or plain paths (one camera).
fn cameras(inputs: &[String], camera: Option<&str>) -> Result<Vec<ValidateCamera>> {
    let named: Vec<Option<(&str, &str)>> = inputs.iter().map(|i| i.split_once('=')).collect();
    if named.iter().all(Option::is_none) {
        return Ok(vec![ValidateCamera {
            name: camera.map(str::to_string),
            inputs: inputs.to_vec(),
            detections: None,
        }]);
    }
    if named.iter().any(Option::is_none) || camera.is_some() {
        bail!("give either plain image paths (with --camera NAME) or NAME=DIR for every camera, not both");
    }
    let mut out: Vec<ValidateCamera> = Vec::new();
    for (name, dir) in named.into_iter().flatten() {
        if name.is_empty() || dir.is_empty() {
            bail!("camera '{name}={dir}': expected NAME=DIR with both parts");
        }
        if out.iter().any(|c| c.name.as_deref() == Some(name)) {
            bail!("camera '{name}' is given twice");
        }
        out.push(ValidateCamera { name: Some(name.to_string()), inputs: vec![dir.to_string()], detections: None });
    }
    Ok(out)
}

pub fn run(args: Args) -> Result<ExitCode> {
    crate::args::start_threads(args.threads)?;
    check_output_folders(args.report.as_deref().into_iter().chain(args.html.as_deref()))?;
    let plan = ValidatePlan {
        calibration: args.calibration.clone(),
        cameras: match &args.detections {
            Some(d) => {
                vec![ValidateCamera { name: args.camera.clone(), inputs: Vec::new(), detections: Some(d.clone()) }]
            }
            None => cameras(&args.inputs, args.camera.as_deref())?,
        },
        board: Board::new(args.board, args.square)?,
        detect: crate::args::refine_options(DetectOptions::precise(), args.refine_radius)?,
        frame_match: args.frame_match.into(),
        html: args.html.is_some(),
    };
    let images: usize = plan.cameras.iter().map(|c| crate::args::count_images(&c.inputs)).sum();
    let bar = crate::args::image_bar(images, false);
    let report = validate::run_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let report = report?;
    if let Some(path) = &args.report {
        report.write(path)?;
    }
    if let (Some(path), Some(html)) = (&args.html, &report.html) {
        rigcal::fsutil::write_atomic(path, html.as_bytes())?;
    }
    print_summary(&report, args.quiet);
    for path in args.report.iter().chain(&args.html) {
        out!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Number of worst views listed.
const WORST_VIEWS: usize = 3;

fn print_summary(r: &ValidateReport, quiet: bool) {
    let px = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.4} px"));
    let verdict = match r.verdict {
        Verdict::Consistent => "consistent",
        Verdict::Inconsistent => "INCONSISTENT",
        Verdict::Unknown => "no verdict",
    };
    let against = match (r.calibration_rms_px, r.ratio) {
        (Some(c), Some(q)) => format!(" against the calibration's {c:.4} px ({q:.2}x)"),
        _ => String::new(),
    };
    out!(
        "validated {} on {}/{} views ({} corners): held-out RMS {}{against}: {verdict}",
        r.calibration,
        r.n_views,
        r.views_total,
        r.n_corners,
        px(r.rms_px)
    );
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    if quiet {
        return;
    }
    if r.cameras.len() > 1 {
        for c in &r.cameras {
            out!(
                "  {}: {}/{} views, {} corners, RMS {} (alone, each view its own pose: {})",
                c.name,
                c.n_views,
                c.views_total,
                c.n_corners,
                px(c.rms_px),
                px(c.alone_rms_px)
            );
        }
    }
    let mut worst: Vec<_> = r.views.iter().filter_map(|v| Some((v.rms_px?, v.max_px?, &v.file))).collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    let list: Vec<String> =
        worst.iter().take(WORST_VIEWS).map(|(r, m, n)| format!("{n} {r:.3} px (max {m:.3})")).collect();
    out!("worst views: {}", list.join(", "));
    for v in r.views.iter().filter(|v| !v.found) {
        out!("  {}: {}", v.file, v.note.as_deref().unwrap_or("board not found"));
    }
}
