//! `rigcal calibrate`: from a folder of board images (or given corners) to a calibration file and a report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use rigcal::board::{Board, BoardSize};
use rigcal::calib::{Calibration, FixedParam};
use rigcal::camera::ModelKind;
use rigcal::detect::DetectOptions;
use rigcal::pipeline::inputs::check_output_folders;
use rigcal::pipeline::mono::{self, parse_fixed, MonoPlan, MonoSource};

/// Calibrate one camera from images of a checkerboard, or from given corners.
///
/// From images: `rigcal calibrate FOLDER --board 9x6 --square 0.030 -o camera.yaml`. From corners measured
/// elsewhere: `rigcal calibrate --corners data1.txt data2.txt ... --model-points Model.txt --size 640x480 -o
/// camera.yaml` (text files of u v pairs, see docs/calibrate.md). Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// The housing: `none` (a camera in air, or a central model that absorbs the water), `flat` or `dome` (a port
    /// modelled explicitly: the intrinsics and a flat port's normal and distance, or a dome's centre, estimated
    /// jointly from in-water views; the report is refit-water's, docs/underwater.md).
    #[arg(long, value_enum, default_value = "none")]
    housing: crate::args::HousingKind,
    /// The port (with --housing flat or dome): the start of a flat port's normal and distance or of a dome's
    /// centre; its thickness, radius and indices.
    #[command(flatten)]
    port: crate::args::PortArgs,
    /// Image files or folders of images (not recursive), or patterns with `*` in the file name (quoted: `'images/left*.jpg'`).
    inputs: Vec<PathBuf>,
    /// Board size in inner corners, COLSxROWS (OpenCV's 9x6 board has 10x7 squares).
    #[arg(long, value_parser = crate::args::parse_board)]
    board: Option<BoardSize>,
    /// Square side in metres (poses and the file's provenance use it; intrinsics do not depend on it).
    #[arg(long)]
    square: Option<f64>,
    /// Camera model (see `rigcal models`); a comma list (`kannala-brandt,mei,eucm`) fits each to the same views,
    /// lists them and keeps the best-fitting one (lowest sigma), named in the report (`best_model`, `models`).
    #[arg(long, default_value = "pinhole-radtan5")]
    model: String,
    /// Output calibration file (YAML, written atomically).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write the JSON report here (per-view and per-corner residuals, outliers, standard deviations).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the HTML report here: one self-contained page of SVG figures (per-view RMS, residual vectors,
    /// residual field, coverage, distortion, projection uncertainty, board poses), readable offline.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Rank the used views by their influence on the result and by their held-out residual (the report's
    /// `culprits`, and the terminal): one more calibration per view, so off by default.
    #[arg(long)]
    culprits: bool,
    /// Use these detections (JSON of `rigcal detect --json`, or bench/opencv_detect.py) instead of detecting.
    #[arg(long, conflicts_with = "corners")]
    detections: Option<PathBuf>,
    /// Corner files, one per view: measured pixels as u v pairs (instead of images).
    #[arg(long, num_args = 1.., requires = "model_points")]
    corners: Vec<PathBuf>,
    /// Board points X Y (any unit, Z = 0) of the corner files, in the same order.
    #[arg(long, requires = "corners")]
    model_points: Option<PathBuf>,
    /// Image size WIDTHxHEIGHT (needed with --corners).
    #[arg(long)]
    size: Option<String>,
    /// Hold parameters fixed: NAME (at its default start: cx, cy at the image centre, skew and distortion at 0)
    /// or NAME=VALUE; repeat or separate by commas (e.g. --fix k3 --fix cx=320,cy=240).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    fix: Vec<String>,
    /// Hold fy/fx at this ratio (1 when given without a value).
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    fix_aspect: Option<f64>,
    /// Hold the principal point at the image centre ((W-1)/2, (H-1)/2).
    #[arg(long)]
    fix_principal_point: bool,
    /// Robust loss: huber:SCALE_PX or cauchy:SCALE_PX (default: plain least squares).
    #[arg(long)]
    loss: Option<String>,
    /// Keep outlier views in the solve (they are still flagged in the report).
    #[arg(long)]
    keep_outlier_views: bool,
    /// Leave outlier corners out of the solve (by default they are only flagged).
    #[arg(long)]
    drop_outlier_corners: bool,
    /// Ground truth of a rendered set (`ground_truth.json` of `rigcal synth`): print the parameter errors, their
    /// ratio to the standard deviations and the mean projection error over the image.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Name of the camera in the file.
    #[arg(long, default_value = "cam0")]
    name: String,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12; `rigcal detect` uses 6).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print only the summary line.
    #[arg(long)]
    quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    crate::args::start_threads(args.threads)?;
    // Output folders must exist before any work (and before either file is written).
    check_output_folders(
        std::iter::once(args.out.as_path()).chain(args.report.as_deref()).chain(args.html.as_deref()),
    )?;
    // `--model a,b,...`: the first is the plan's model, the others are compared with it.
    let kinds = args.model.split(',').map(|m| ModelKind::from_name(m.trim())).collect::<rigcal::Result<Vec<_>>>()?;
    let Some((&model, compare)) = kinds.split_first() else { bail!("--model needs a model name") };
    let loss = args.loss.as_deref().map(crate::args::parse_loss).transpose()?;
    let mut fixed = parse_fixed(&args.fix)?;
    if args.fix_principal_point {
        fixed.retain(|f| f.name != "cx" && f.name != "cy");
        fixed.push(FixedParam::new("cx"));
        fixed.push(FixedParam::new("cy"));
    }
    let size = args.size.as_deref().map(|s| crate::args::parse_size(s, 1)).transpose()?;
    let source = if !args.corners.is_empty() {
        if !args.inputs.is_empty() {
            bail!("give either images or --corners, not both");
        }
        let Some(mp) = &args.model_points else { bail!("--corners needs --model-points") };
        if size.is_none() {
            bail!("--corners needs --size WIDTHxHEIGHT");
        }
        MonoSource::Corners { files: args.corners.clone(), model_points: mp.clone() }
    } else {
        let board_size = args.board.context("--board COLSxROWS is needed with images (or give --corners)")?;
        let square = args.square.context("--square METRES is needed with images")?;
        let board = Board::new(board_size, square)?;
        match &args.detections {
            Some(p) => {
                if !args.inputs.is_empty() {
                    bail!("give either images or --detections, not both");
                }
                MonoSource::Detections { path: p.clone(), board }
            }
            None => {
                if args.inputs.is_empty() {
                    bail!("give image files or folders (or --corners, or --detections)");
                }
                let detect = crate::args::refine_options(DetectOptions::precise(), args.refine_radius)?;
                // A pattern with `*` in its file name (quoted, so the shell left it) is expanded as `rig` and
                // `validate` expand theirs.
                let inputs = rigcal::pipeline::inputs::expand_inputs(&args.inputs)?;
                MonoSource::Images { inputs, board, detect }
            }
        }
    };
    if args.housing != crate::args::HousingKind::None {
        return run_port(&args, source, model);
    }
    let mut plan = MonoPlan::new(source, model);
    plan.size = size;
    plan.fixed = fixed;
    plan.aspect = args.fix_aspect;
    if let Some(l) = loss {
        plan.loss = l;
    }
    plan.drop_outlier_views = !args.keep_outlier_views;
    plan.drop_outlier_corners = args.drop_outlier_corners;
    plan.name = args.name.clone();
    plan.compare = compare.to_vec();
    plan.html = args.html.is_some();
    plan.culprits = args.culprits;
    let images = match &plan.source {
        MonoSource::Images { inputs, .. } => rigcal::imageio::collect_image_files(inputs)?.len(),
        _ => 0,
    };
    let bar = crate::args::image_bar(images, args.quiet);
    let outcome = mono::run_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let outcome = outcome?;
    print_models(&outcome.report);
    // The reports first: a calibration file is only written once its reports are.
    if let Some(h) = &args.html {
        outcome.write_html(h)?;
    }
    outcome.write(&args.out, args.report.as_deref())?;
    print_summary(&outcome, &args.out, args.report.as_deref(), args.quiet);
    if let (Some(h), false) = (&args.html, args.quiet) {
        out!("wrote {}", h.display());
    }
    if let Some(t) = &args.truth {
        print_truth(&outcome.calibration, t)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `--housing flat|dome`: the intrinsics and the port jointly (`rigcal::pipeline::refit` without an air file).
fn run_port(args: &Args, source: MonoSource, model: ModelKind) -> Result<ExitCode> {
    let unsupported = [
        ("a --model list", args.model.contains(',')),
        ("--culprits", args.culprits),
        ("--html", args.html.is_some()),
        ("--fix", !args.fix.is_empty()),
        ("--fix-aspect", args.fix_aspect.is_some()),
        ("--fix-principal-point", args.fix_principal_point),
        ("--loss", args.loss.is_some()),
        ("--keep-outlier-views", args.keep_outlier_views),
        ("--drop-outlier-corners", args.drop_outlier_corners),
        ("--truth", args.truth.is_some()),
    ];
    if let Some((flag, _)) = unsupported.iter().find(|(_, given)| *given) {
        bail!("--housing {:?}: {flag} is not built for a port yet", args.housing);
    }
    if matches!(source, MonoSource::Corners { .. }) {
        bail!("--housing needs images or --detections (corner files have no board to check)");
    }
    let plan = rigcal::pipeline::refit::RefitPlan {
        air: None,
        model,
        camera: Some(args.name.clone()),
        source,
        housing: match args.housing {
            crate::args::HousingKind::Dome => rigcal::pipeline::refit::RefitHousing::Dome(args.port.dome()?),
            _ => rigcal::pipeline::refit::RefitHousing::Flat(args.port.port()?),
        },
        free: None,
        prior_air: None,
        html: false,
    };
    let bar = crate::args::image_bar(crate::args::count_images(&args.inputs), args.quiet);
    let outcome = rigcal::pipeline::refit::run_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let outcome = outcome?;
    outcome.write(&args.out, args.report.as_deref())?;
    crate::refit_cmd::print_report(&outcome.report, &args.out, args.report.as_deref());
    Ok(ExitCode::SUCCESS)
}

/// The model comparison, when several models were given.
fn print_models(report: &rigcal::calib::report::CalibReport) {
    let Some(best) = &report.best_model else { return };
    for m in &report.models {
        match (&m.error, m.rms_px, m.sigma_px) {
            (None, Some(rms), Some(sigma)) => out!(
                "model {:<16} RMS {rms:.4} px, sigma {sigma:.4} px, {} views, {} parameters{}{}",
                m.model,
                m.views_used,
                m.params,
                if &m.model == best { "  <- best" } else { "" },
                m.warnings.iter().map(|w| format!("\n    warning: {w}")).collect::<String>()
            ),
            (e, ..) => out!("model {:<16} failed: {}", m.model, e.as_deref().unwrap_or("no result")),
        }
    }
    out!("best-fitting model: {best} (lowest sigma over the views every model used; written to the file)");
}

fn print_truth(cal: &Calibration, path: &Path) -> Result<()> {
    let truth = rigcal::synth::load_truth(path)?;
    let cam = truth.cameras.first().context("the ground truth has no camera")?.camera()?;
    let c = rigcal::evaluate::calibration::compare(cal, &cam);
    out!(
        "against {}: mean projection error {:.4} px over the image (max {:.4} px, {} pixels)",
        path.display(),
        c.mean_px,
        c.max_px,
        c.pixels
    );
    let items: Vec<String> = c
        .params
        .iter()
        .map(|(n, e, z)| match z {
            Some(z) => format!("{n} {e:+.3e} ({z:+.1} std)"),
            None => format!("{n} {e:+.3e}"),
        })
        .collect();
    out!("  errors: {}", items.join(", "));
    Ok(())
}

/// The culprits: the most influential views and the views that fit the others' calibration worst.
fn print_culprits(culprits: &[rigcal::calib::report::ReportCulprit]) {
    if culprits.is_empty() {
        return;
    }
    let px = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3} px"));
    let most: Vec<String> =
        culprits.iter().take(WORST_VIEWS).map(|c| format!("{} {}", c.file, px(c.influence_px))).collect();
    out!("most influential views (mean projection change over the covered area without each): {}", most.join(", "));
    let mut held: Vec<_> = culprits.iter().collect();
    held.sort_by_key(|c| c.residual_rank);
    let worst: Vec<String> =
        held.iter().take(WORST_VIEWS).map(|c| format!("{} {}", c.file, px(c.held_out_rms_px))).collect();
    out!("worst views held out (RMS under the calibration without each): {}", worst.join(", "));
    for c in culprits.iter().filter(|c| c.note.is_some()) {
        out!("  {}: {}", c.file, c.note.as_deref().unwrap_or(""));
    }
}

/// Number of worst views listed.
const WORST_VIEWS: usize = 3;

fn print_summary(outcome: &mono::MonoOutcome, out: &Path, report: Option<&Path>, quiet: bool) {
    let (cal, missing) = (&outcome.calibration, &outcome.missing);
    let cam = &cal.camera;
    let corners: usize = cal.views.iter().filter(|v| v.used).map(|v| v.residuals.len() - v.dropped_corners.len()).sum();
    out!(
        "calibrated {} {}x{} from {}/{} views ({corners} corners) in {:.1} ms: RMS {:.4} px",
        cam.model.name(),
        cam.width,
        cam.height,
        cal.views_used(),
        cal.views.len() + missing.len(),
        cal.solver.ms,
        cal.rms_px
    );
    if quiet {
        return;
    }
    for ((n, v), s) in cam.model.param_names().iter().zip(&cam.params).zip(&cal.std) {
        let held = if *s == 0.0 { " (fixed)" } else { "" };
        out!("  {n:<5} = {v:>12.6} +- {s:.6}{held}");
    }
    let mut worst: Vec<_> = cal.views.iter().filter(|v| v.used).filter_map(|v| Some((v.rms_px?, &v.name))).collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    let list: Vec<String> = worst.iter().take(WORST_VIEWS).map(|(r, n)| format!("{n} {r:.3} px")).collect();
    out!("worst views: {}", list.join(", "));
    // The report's maps (computed once, with the report).
    for m in outcome.report.cameras.iter().flat_map(|c| &c.uncertainty) {
        let at = m.distance_m.map_or("at infinity".to_string(), |d| format!("at {d:.3} (the boards' median distance)"));
        let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        let corners: Vec<String> = m.corners_px.iter().map(|&c| fmt(c)).collect();
        out!(
            "projection uncertainty (1 sigma) {at}: centre {} px, corners {} px, max {} px",
            fmt(m.centre_px),
            corners.join(" / "),
            fmt(m.max_px)
        );
    }
    print_culprits(&outcome.report.culprits);
    for v in cal.views.iter().filter(|v| !v.used || v.outlier) {
        out!("  {}: {}", v.name, v.note.as_deref().unwrap_or("not used"));
    }
    for (f, n) in missing {
        out!("  {f}: {n}");
    }
    let flagged: usize = cal.views.iter().map(|v| v.outlier_corners.len()).sum();
    if flagged > 0 {
        out!("{flagged} outlier corner(s) flagged (see the report)");
    }
    for w in &cal.warnings {
        out!("warning: {w}");
    }
    match report {
        Some(r) => out!("wrote {} and {}", out.display(), r.display()),
        None => out!("wrote {}", out.display()),
    }
}
