//! `rigcal refit-water`: an in-air calibration refitted for water from a few in-water views.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::args::HousingKind;
use anyhow::Result;
use clap::Parser;
use rigcal::board::{Board, BoardSize};
use rigcal::detect::DetectOptions;
use rigcal::pipeline::inputs::check_output_folders;
use rigcal::pipeline::mono::MonoSource;
use rigcal::pipeline::refit::{self, RefitHousing, RefitPlan};

/// Refit an in-air calibration for water from a few in-water views:
/// `rigcal refit-water --air air.yaml WATER_IMAGES... --board 8x6 --square 0.03 -o water.yaml --report refit.json`.
///
/// `--housing none` (the default, seed 002's way) keeps the camera central: fx fy k1 (where the model has
/// them; `--free` names others) are re-estimated from the in-water views starting at their air values, every
/// other parameter is held at its air value. The report says which parameters moved, by how much and by how
/// many standard deviations. `--housing flat` keeps every in-air intrinsic and estimates the port's normal and
/// distance (`--free` may add intrinsics), `--housing dome` the dome's centre (the camera's offset from it); the file's camera then carries `housing: {type: flat, ...}` and its
/// rays start on the port. For a rig, give the cameras as NAME=DIR with `--air rig_air.yaml` and `--housing
/// flat|dome`: the ports and the rig are estimated, every camera's intrinsics held at the air file's (as `rigcal
/// rig --housing H --air`). Judge the refit with `rigcal validate water.yaml OTHER_WATER_IMAGES`. See
/// docs/underwater.md. Exit status 2 on an error (nothing is written then).
#[derive(Parser, Debug)]
pub struct Args {
    /// The in-air calibration file.
    #[arg(long)]
    air: PathBuf,
    /// In-water image files, folders (not recursive) or quoted patterns with `*`; for a rig, NAME=DIR per camera.
    #[arg(required_unless_present = "detections")]
    inputs: Vec<String>,
    /// The in-water corners from a detection JSON (`rigcal detect --precise --json`) instead of images.
    #[arg(long, conflicts_with = "inputs")]
    detections: Option<PathBuf>,
    /// Board size in inner corners, COLSxROWS.
    #[arg(long, value_parser = crate::args::parse_board)]
    board: BoardSize,
    /// Square side in metres.
    #[arg(long)]
    square: f64,
    /// The camera of the air file (default: its first).
    #[arg(long)]
    camera: Option<String>,
    /// The housing model.
    #[arg(long, value_enum, default_value = "none")]
    housing: crate::args::HousingKind,
    /// The port (with --housing flat or dome).
    #[command(flatten)]
    port: crate::args::PortArgs,
    /// The parameters to re-estimate, comma-separated (default: fx,fy,k1 where the model has them; with
    /// --housing flat: port_nx,port_ny,port_distance).
    #[arg(long, value_delimiter = ',')]
    free: Option<Vec<String>>,
    /// With --housing flat or dome: also re-estimate every intrinsic the air file gives a standard deviation for,
    /// each held near its air value by a Gaussian prior of that standard deviation times FACTOR (default 1).
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    prior_air: Option<f64>,
    /// Output calibration file (YAML, written atomically).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write the JSON report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the HTML report here: the parameters' changes, then the in-water calibration's figures (as
    /// `rigcal calibrate --html`), one self-contained page.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12, as calibrate).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// `rigcal refit-water`.
pub fn run(args: Args) -> Result<ExitCode> {
    // A rig: every input NAME=DIR (a name without a path separator, not a file or folder that exists).
    let rig_form = |i: &String| {
        i.split_once('=').is_some_and(|(name, _)| !name.is_empty() && !name.contains('/'))
            && !std::path::Path::new(i).exists()
    };
    if !args.inputs.is_empty() && args.inputs.iter().all(rig_form) {
        return run_rig(args);
    }
    crate::args::start_threads(args.threads)?;
    check_output_folders(
        std::iter::once(args.out.as_path()).chain(args.report.as_deref()).chain(args.html.as_deref()),
    )?;
    let housing = match args.housing {
        HousingKind::None => RefitHousing::None,
        HousingKind::Flat => RefitHousing::Flat(args.port.port()?),
        HousingKind::Dome => RefitHousing::Dome(args.port.dome()?),
    };
    let board = Board::new(args.board, args.square)?;
    let source = match &args.detections {
        Some(path) => MonoSource::Detections { path: path.clone(), board },
        None => {
            let inputs = rigcal::pipeline::inputs::expand_inputs(&args.inputs)?;
            let detect = crate::args::refine_options(DetectOptions::precise(), args.refine_radius)?;
            MonoSource::Images { inputs, board, detect }
        }
    };
    let plan = RefitPlan {
        air: Some(args.air.clone()),
        model: rigcal::camera::ModelKind::PinholeRadtan5,
        camera: args.camera.clone(),
        source,
        housing,
        free: args.free.clone(),
        prior_air: args.prior_air,
        html: args.html.is_some(),
    };
    let bar = crate::args::image_bar(crate::args::count_images(&args.inputs), false);
    let outcome = refit::run_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let outcome = outcome?;
    if let Some(h) = &args.html {
        outcome.write_html(h)?;
    }
    outcome.write(&args.out, args.report.as_deref())?;
    print_report(&outcome.report, &args.out, args.report.as_deref());
    if let Some(h) = &args.html {
        out!("wrote {}", h.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints a refit's (or a flat-port calibration's) summary: the RMS, the parameters that moved, the port, the
/// warnings and the files written.
pub fn print_report(r: &refit::RefitReport, out: &std::path::Path, report_path: Option<&std::path::Path>) {
    let air = r.air_rms_px.map(|a| format!(" (the air calibration as it is: {a:.4} px)")).unwrap_or_default();
    let what = if r.air.is_some() { "refitted" } else { "calibrated" };
    let how = match r.housing.as_str() {
        "flat" => "behind a flat port",
        "dome" => "behind a dome port",
        _ => "for water",
    };
    out!(
        "{what} {} ({}) {how} from {}/{} views: RMS {:.4} px{air}",
        r.camera,
        r.model,
        r.views_used,
        r.views_total,
        r.rms_px
    );
    for p in r.params.iter().filter(|p| p.free) {
        let sig = p.change_sigmas.map(|s| format!(", {s:+.1} sigma")).unwrap_or_default();
        let sd = p.water_std.map(|s| format!(" +- {s:.6}")).unwrap_or_default();
        out!("  {}: {:.6} -> {:.6}{sd} ({:+.6}{sig})", p.name, p.air, p.water, p.change);
    }
    for w in &r.warnings {
        out!("warning: {w}");
    }
    match &r.port {
        Some(rigcal::camera::housing::HousingEntry::Flat { normal, distance, thickness, .. }) => out!(
            "  port: normal ({:.5}, {:.5}, {:.5}), distance {:.2} mm, glass {:.2} mm",
            normal[0],
            normal[1],
            normal[2],
            distance * 1e3,
            thickness * 1e3
        ),
        Some(rigcal::camera::housing::HousingEntry::Dome { centre, radius, thickness, .. }) => out!(
            "  dome: centre ({:.2}, {:.2}, {:.2}) mm, radius {:.2} mm, glass {:.2} mm",
            centre[0] * 1e3,
            centre[1] * 1e3,
            centre[2] * 1e3,
            radius * 1e3,
            thickness * 1e3
        ),
        None => {}
    }
    match &report_path {
        Some(p) => out!("wrote {} and {}", out.display(), p.display()),
        None => out!("wrote {}", out.display()),
    }
}

/// `rigcal refit-water --air rig_air.yaml cam0=DIR cam1=DIR --housing flat|dome`: the rig's refit from air
/// (`rigcal rig --housing H --air rig_air.yaml`).
fn run_rig(args: Args) -> Result<ExitCode> {
    if args.housing == HousingKind::None {
        anyhow::bail!(
            "a rig's refit from air is built for --housing flat or dome (the ports estimated, the intrinsics held)"
        );
    }
    let unsupported = [
        ("--free", args.free.is_some()),
        ("--prior-air", args.prior_air.is_some()),
        ("--camera", args.camera.is_some()),
        ("--html", args.html.is_some()),
    ];
    if let Some((flag, _)) = unsupported.iter().find(|(_, given)| *given) {
        anyhow::bail!("{flag} is not built for a rig's refit (cameras given as NAME=DIR)");
    }
    crate::rig_cmd::run_refit(crate::rig_cmd::RigRefit {
        cameras: args.inputs,
        board: args.board,
        square: args.square,
        housing: args.housing,
        port: args.port,
        air: args.air,
        out: args.out,
        report: args.report,
        refine_radius: args.refine_radius,
        threads: args.threads,
    })
}
