//! `rigcal rig` and `rigcal stereo`: calibrate a rig of cameras from folders of board images, frames matched
//! across cameras by file name (or by the number in it).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use rigcal::board::{Board, BoardSize};
use rigcal::calib::rig;
use rigcal::calib::Loss;
use rigcal::camera::ModelKind;
use rigcal::detect::DetectOptions;
use rigcal::pipeline::{self, inputs::check_output_folders, rig::RigCameraPlan, rig::RigOutcome, rig::RigPlan};

/// How the frames of different cameras are matched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FrameMatch {
    /// The file name without its extension (`cam0/0007.png` and `cam1/0007.png`).
    Name,
    /// The last run of digits in the file name, as a number (`left07.jpg` and `right7.png`).
    Number,
}

/// Options shared by `rig` and `stereo`.
#[derive(Parser, Debug)]
pub struct Common {
    /// Board size in inner corners, COLSxROWS (OpenCV's 9x6 board has 10x7 squares).
    #[arg(long, value_parser = crate::args::parse_board)]
    board: BoardSize,
    /// Square side in metres (the extrinsics are in metres through it).
    #[arg(long)]
    square: f64,
    /// Camera model of every camera (see `rigcal models`).
    #[arg(long, default_value = "pinhole-radtan5")]
    model: String,
    /// A camera's own model, NAME=MODEL (repeat for several cameras): `--camera-model cam2=pinhole-k1k2`.
    #[arg(long = "camera-model", value_name = "NAME=MODEL")]
    camera_model: Vec<String>,
    /// How frames are matched across cameras: `name` (file name without extension, the default) or `number`
    /// (the last number in the file name: left01.jpg matches right01.jpg).
    #[arg(long = "match", value_enum, default_value = "name")]
    frame_match: FrameMatch,
    /// The housing of every camera: `none` (in air), `flat` or `dome` (one port each, modelled explicitly: each
    /// camera's intrinsics and its port's normal and distance, or its dome's centre, estimated jointly with the
    /// rig from in-water views; the pairs are then not rectified). See docs/underwater.md.
    #[arg(long, value_enum, default_value = "none")]
    housing: crate::args::HousingKind,
    /// The port (with --housing flat or dome): the start of a flat port's normal and distance or of a dome's
    /// centre; its thickness, radius and indices.
    #[command(flatten)]
    port: crate::args::PortArgs,
    /// With --housing flat or dome: hold every camera's intrinsics at this in-air rig calibration's (cameras by
    /// name) and estimate only the ports and the rig: a rig's refit from air.
    #[arg(long)]
    air: Option<PathBuf>,
    /// Output calibration file (YAML, written atomically).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write the JSON report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the HTML report here: each camera's per-view RMS and residual vectors, the cameras and boards
    /// seen from above; one self-contained page.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Largest radius of the detector's sub-pixel refinement window, pixels (default 12).
    #[arg(long)]
    refine_radius: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Field of view of the pairs' stereo rectification written into the file, in [0, 1]: 0 keeps only valid
    /// pixels, 1 keeps every source pixel (docs/rectify.md). A pair where alpha does not apply (an image border
    /// does not unproject in front of the rectified cameras, as with fisheyes) is rectified at 120 degrees.
    #[arg(long, default_value_t = 0.0)]
    alpha: f64,
    /// Robust loss of every camera's calibration and of the joint solve: huber:SCALE_PX or cauchy:SCALE_PX
    /// (default: plain least squares).
    #[arg(long)]
    loss: Option<String>,
    /// Rank the frames by their influence on the result and by their held-out residual (the report's `culprits`,
    /// and the terminal): one more rig calibration per frame, so off by default.
    #[arg(long)]
    culprits: bool,
}

/// Calibrate a rig: `rigcal rig cam0=FOLDER cam1=FOLDER ... --board 9x6 --square 0.03 -o rig.yaml`.
///
/// Each camera is NAME=INPUT, camera 0 first (it defines the rig frame); INPUT is a folder of images or a file
/// pattern with `*` in the file name (quoted: 'images/left*.jpg'). Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct RigArgs {
    /// The cameras, NAME=FOLDER (or NAME='folder/pattern*.png'), camera 0 first.
    #[arg(required = true, num_args = 2..)]
    cameras: Vec<String>,
    #[command(flatten)]
    common: Common,
}

/// Calibrate a stereo pair: `rigcal stereo LEFT RIGHT --board 9x6 --square 0.03 -o stereo.yaml` (cameras named
/// `left` and `right`; LEFT defines the rig frame). LEFT and RIGHT are folders or quoted file patterns.
#[derive(Parser, Debug)]
pub struct StereoArgs {
    /// The left camera's folder or file pattern ('images/left*.jpg').
    left: String,
    /// The right camera's folder or file pattern.
    right: String,
    #[command(flatten)]
    common: Common,
}

impl From<FrameMatch> for rig::FrameMatch {
    fn from(m: FrameMatch) -> Self {
        match m {
            FrameMatch::Name => rig::FrameMatch::Name,
            FrameMatch::Number => rig::FrameMatch::Number,
        }
    }
}

/// The checked plan of the flags: every camera with its model.
fn plan(cameras: &[(String, String)], common: &Common) -> Result<RigPlan> {
    let model = ModelKind::from_name(&common.model)?;
    let mut models: BTreeMap<String, ModelKind> = BTreeMap::new();
    for item in &common.camera_model {
        let Some((name, m)) = item.split_once('=') else {
            bail!("--camera-model '{item}': expected NAME=MODEL (for example cam1=pinhole-k1k2)");
        };
        if !cameras.iter().any(|(n, _)| n == name) {
            let names: Vec<&str> = cameras.iter().map(|(n, _)| n.as_str()).collect();
            bail!("--camera-model '{item}': no camera is named '{name}' (the cameras: {})", names.join(", "));
        }
        models.insert(name.to_string(), ModelKind::from_name(m).with_context(|| format!("--camera-model '{item}'"))?);
    }
    let plan = RigPlan {
        cameras: cameras
            .iter()
            .map(|(name, input)| RigCameraPlan {
                name: name.clone(),
                input: input.clone(),
                model: models.get(name).copied().unwrap_or(model),
            })
            .collect(),
        board: Board::new(common.board, common.square)?,
        frame_match: common.frame_match.into(),
        detect: crate::args::refine_options(DetectOptions::precise(), common.refine_radius)?,
        loss: common.loss.as_deref().map(crate::args::parse_loss).transpose()?.unwrap_or(Loss::Squared),
        alpha: common.alpha,
        culprits: common.culprits,
        port: match common.housing {
            crate::args::HousingKind::None => None,
            crate::args::HousingKind::Flat => Some(rigcal::camera::housing::Port::Flat(common.port.port()?)),
            crate::args::HousingKind::Dome => Some(rigcal::camera::housing::Port::Dome(common.port.dome()?)),
        },
        air: common.air.clone(),
    };
    plan.check()?;
    Ok(plan)
}

fn run_cameras(cameras: &[(String, String)], common: &Common) -> Result<ExitCode> {
    crate::args::start_threads(common.threads)?;
    check_output_folders(
        std::iter::once(common.out.as_path()).chain(common.report.as_deref()).chain(common.html.as_deref()),
    )?;
    let plan = plan(cameras, common)?;
    let images: usize = plan.cameras.iter().map(|c| crate::args::count_images(std::slice::from_ref(&c.input))).sum();
    let bar = crate::args::image_bar(images, false);
    let inputs = pipeline::rig::detect_with(&plan, &|_| bar.inc(1));
    bar.finish_and_clear();
    let inputs = inputs?;
    // Frame names that match nowhere are the usual mistake: say so before the graph error.
    for n in &inputs.notices {
        out!("note: {n}");
    }
    let outcome = pipeline::rig::calibrate(&plan, inputs)?;
    if let Some(h) = &common.html {
        outcome.write_html(h)?;
    }
    outcome.write(&common.out, common.report.as_deref())?;
    print_summary(&outcome);
    match &common.report {
        Some(r) => out!("wrote {} and {}", common.out.display(), r.display()),
        None => out!("wrote {}", common.out.display()),
    }
    if let Some(h) = &common.html {
        out!("wrote {}", h.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(outcome: &RigOutcome) {
    let (cal, rects) = (&outcome.calibration, &outcome.pairs);
    out!(
        "calibrated a rig of {} cameras from {} frames in {:.1} ms: RMS {:.4} px ({} iterations, {})",
        cal.cameras.len(),
        cal.frames.len(),
        cal.ms,
        cal.rms_px,
        cal.iterations,
        cal.reason
    );
    for (c, counts) in cal.cameras.iter().zip(&outcome.images) {
        let (images, missing) = (counts.images, &counts.boards_not_found);
        let t = c.cam_from_rig.translation.vector;
        let s = &c.cam_from_rig_std;
        out!(
            "  {}: {} {}x{}, {}/{} images, RMS {:.4} px (alone {:.4}), t = [{:.6}, {:.6}, {:.6}] m +- [{:.1e}, {:.1e}, \
             {:.1e}], rotation {:.4} deg +- [{:.1e}, {:.1e}, {:.1e}] rad",
            c.name,
            c.camera.model.name(),
            c.camera.width,
            c.camera.height,
            c.frames_used,
            images,
            c.rms_px,
            c.mono.rms_px,
            t.x,
            t.y,
            t.z,
            s[3],
            s[4],
            s[5],
            c.cam_from_rig.rotation.angle().to_degrees(),
            s[0],
            s[1],
            s[2]
        );
        let pn = c.camera.model.param_names();
        let items: Vec<String> =
            pn.iter().zip(&c.camera.params).zip(&c.std).map(|((n, v), s)| format!("{n} {v:.4} +- {s:.4}")).collect();
        out!("    {}", items.join(", "));
        let port_std = |name: &str| c.port_std.iter().find(|(n, _)| n == name).map_or(f64::NAN, |(_, s)| *s);
        match &c.port {
            Some(rigcal::camera::housing::Port::Flat(p)) => out!(
                "    flat port: normal ({:.5}, {:.5}, {:.5}), distance {:.2} +- {:.2} mm, glass {:.2} mm",
                p.normal.x,
                p.normal.y,
                p.normal.z,
                p.distance * 1e3,
                port_std("port_distance") * 1e3,
                p.thickness * 1e3
            ),
            Some(rigcal::camera::housing::Port::Dome(d)) => out!(
                "    dome port: centre ({:.2}, {:.2}, {:.2}) mm +- ({:.2}, {:.2}, {:.2}), radius {:.2} mm",
                d.centre.x * 1e3,
                d.centre.y * 1e3,
                d.centre.z * 1e3,
                port_std("dome_cx") * 1e3,
                port_std("dome_cy") * 1e3,
                port_std("dome_cz") * 1e3,
                d.radius * 1e3
            ),
            None => {}
        }
        if !missing.is_empty() {
            out!("    board not found in {}", missing.join(", "));
        }
    }
    for (p, r) in cal.pairs.iter().zip(rects) {
        let mut epi = match r.epipolar {
            Some((m, p95)) => format!(", rectified epipolar error median {m:.4} px, p95 {p95:.4} px"),
            None => String::new(),
        };
        if let Some(rigcal::rectify::Field::FovRad(f)) = r.rect.as_ref().map(|r| r.field) {
            epi.push_str(&format!(
                " (perspective rectification of {:.1} degrees: alpha does not apply, an image border does not \
                 unproject in front)",
                f.to_degrees()
            ));
        }
        out!(
            "  pair {}-{}: {} common frames, RMS {:.4} px, baseline {:.3} mm{epi}",
            cal.cameras[p.a].name,
            cal.cameras[p.b].name,
            p.common_frames,
            p.rms_px,
            1e3 * p.b_from_a.translation.vector.norm()
        );
    }
    print_culprits(&outcome.report.culprits);
    for w in &cal.warnings {
        out!("warning: {w}");
    }
}

/// Number of culprit frames listed.
const CULPRITS: usize = 3;

/// The most influential frames and the frames that fit the rig calibrated without them worst.
fn print_culprits(culprits: &[pipeline::culprits::FrameCulprit]) {
    if culprits.is_empty() {
        return;
    }
    let px = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3} px"));
    let most: Vec<String> = culprits
        .iter()
        .take(CULPRITS)
        .map(|c| {
            let moved =
                c.cam_from_rig_change_m.map_or_else(String::new, |m| format!(", cam_from_rig {:.2} mm", 1e3 * m));
            format!("{} {}{moved}", c.frame, px(c.influence_px))
        })
        .collect();
    out!("most influential frames (projection change over a camera's covered area without each): {}", most.join("; "));
    let mut held: Vec<_> = culprits.iter().collect();
    held.sort_by_key(|c| c.residual_rank);
    let worst: Vec<String> =
        held.iter().take(CULPRITS).map(|c| format!("{} {}", c.frame, px(c.held_out_rms_px))).collect();
    out!("worst frames held out (RMS under the rig calibrated without each): {}", worst.join(", "));
    for c in culprits.iter().filter(|c| c.note.is_some()) {
        out!("  frame {}: {}", c.frame, c.note.as_deref().unwrap_or(""));
    }
}

/// `rigcal rig`.
pub fn run_rig(args: RigArgs) -> Result<ExitCode> {
    let mut cams = Vec::new();
    for c in &args.cameras {
        let Some((name, input)) = c.split_once('=') else {
            bail!("camera '{c}': expected NAME=FOLDER (for example cam0=images/cam0)");
        };
        if name.is_empty() || input.is_empty() {
            bail!("camera '{c}': expected NAME=FOLDER with both parts");
        }
        cams.push((name.to_string(), input.to_string()));
    }
    run_cameras(&cams, &args.common)
}

/// What `rigcal refit-water --air rig_air.yaml cam0=DIR cam1=DIR` passes on: the rig's refit from air.
pub struct RigRefit {
    /// The cameras, NAME=DIR.
    pub cameras: Vec<String>,
    /// The board.
    pub board: BoardSize,
    /// Its square, metres.
    pub square: f64,
    /// `flat` or `dome`.
    pub housing: crate::args::HousingKind,
    /// The port's flags.
    pub port: crate::args::PortArgs,
    /// The in-air rig file.
    pub air: PathBuf,
    /// The output file, the report.
    pub out: PathBuf,
    /// The JSON report.
    pub report: Option<PathBuf>,
    /// The detector's window.
    pub refine_radius: Option<f64>,
    /// Worker threads.
    pub threads: Option<usize>,
}

/// `rigcal refit-water` for a rig: `rigcal rig --housing H --air AIR` with each camera's model from the air file.
pub fn run_refit(r: RigRefit) -> Result<ExitCode> {
    let air = rigcal::calibfile::CalibrationFile::load(&r.air)?;
    let camera_model = air.cameras.iter().map(|c| format!("{}={}", c.name, c.model)).collect();
    let common = Common {
        board: r.board,
        square: r.square,
        model: "pinhole-radtan5".into(),
        camera_model,
        frame_match: FrameMatch::Name,
        housing: r.housing,
        port: r.port,
        air: Some(r.air),
        out: r.out,
        report: r.report,
        html: None,
        refine_radius: r.refine_radius,
        threads: r.threads,
        alpha: 0.0,
        loss: None,
        culprits: false,
    };
    run_rig(RigArgs { cameras: r.cameras, common })
}

/// `rigcal stereo`.
pub fn run_stereo(args: StereoArgs) -> Result<ExitCode> {
    run_cameras(&[("left".into(), args.left.clone()), ("right".into(), args.right.clone())], &args.common)
}
