//! `rigcal rig` and `rigcal stereo`: calibrate a rig of cameras from folders of board images, frames matched
//! across cameras by file name (or by the number in it).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use nalgebra::Isometry3;
use rigcal::board::{Board, BoardSize};
use rigcal::calib::rig::{self, calibrate_rig, RigCalibration, RigCameraInput, RigOptions, RigView};
use rigcal::calib::CalibOptions;
use rigcal::calibfile::{self, CalibrationFile, CameraEntry, Provenance, ProvenanceBoard, RectificationEntry};
use rigcal::camera::ModelKind;
use rigcal::detect::{detect_files, DetectOptions};
use rigcal::rectify::{stereo_rectify, StereoRectification};
use rigcal::synth::truth::ParamMap;
use rigcal::transform::RigidFile;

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
    /// Field of view of the pairs' stereo rectification written into the file, in [0, 1]: 0 keeps only valid
    /// pixels, 1 keeps every source pixel (docs/rectify.md).
    #[arg(long, default_value_t = 0.0)]
    alpha: f64,
    /// Robust loss of every camera's calibration and of the joint solve: huber:SCALE_PX or cauchy:SCALE_PX
    /// (default: plain least squares).
    #[arg(long)]
    loss: Option<String>,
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

/// `println!` that ignores a closed stdout.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// Whether `name` matches `pattern` (only `*` is special).
fn wildcard(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if parts.len() == 1 {
        return pattern == name;
    }
    if !name.starts_with(first) || !name[first.len()..].ends_with(last) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(i) => rest = &rest[i + p.len()..],
            None => return false,
        }
    }
    true
}

/// The image files of an input: a folder, a file, or a pattern with `*` in its file name.
fn input_files(input: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(input);
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if !name.contains('*') {
        return Ok(vec![path.to_path_buf()]);
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().and_then(|n| n.to_str()).is_some_and(|n| wildcard(name, n)))
        .collect();
    if files.is_empty() {
        bail!("{input}: no file matches");
    }
    files.sort();
    Ok(files)
}

/// The frame id of an image file.
fn frame_id(file: &str, how: FrameMatch) -> Result<String> {
    let how = match how {
        FrameMatch::Name => rig::FrameMatch::Name,
        FrameMatch::Number => rig::FrameMatch::Number,
    };
    Ok(rig::frame_id(file, how)?)
}

/// A camera's views from its images; also the number of images and the list of images without a board.
fn camera_input(
    name: &str,
    input: &str,
    board: &Board,
    model: ModelKind,
    common: &Common,
) -> Result<(RigCameraInput, usize, Vec<String>)> {
    let files = input_files(input)?;
    let det = crate::args::refine_options(DetectOptions::precise(), common.refine_radius)?;
    let report = detect_files(&files, board.size(), &det, &|_| {}).with_context(|| format!("camera {name}"))?;
    let detected =
        rigcal::calib::views_from_detections(&report, board).with_context(|| format!("camera {name} ({input})"))?;
    let missing = detected.missing.into_iter().map(|(file, _)| file).collect();
    let (w, h) = (detected.width, detected.height);
    let mut ids: BTreeMap<String, String> = BTreeMap::new();
    let mut views = Vec::with_capacity(detected.views.len());
    for view in detected.views {
        let id = frame_id(&view.name, common.frame_match)?;
        if let Some(other) = ids.insert(id.clone(), view.name.clone()) {
            bail!("camera {name}: {other} and {} both give the frame id '{id}' (see --match)", view.name);
        }
        views.push(RigView { frame: id, view });
    }
    let mut options = CalibOptions::new(model, w, h);
    if let Some(loss) = common.loss.as_deref() {
        options.loss = crate::args::parse_loss(loss)?;
    }
    let input = RigCameraInput { name: name.to_string(), options, views };
    Ok((input, report.images.len(), missing))
}

/// `{R, t}` in the report.
#[derive(serde::Serialize)]
struct ReportPose {
    #[serde(rename = "R")]
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

impl From<&Isometry3<f64>> for ReportPose {
    fn from(iso: &Isometry3<f64>) -> Self {
        let f = RigidFile::from(iso);
        ReportPose { r: f.r, t: f.t }
    }
}

#[derive(serde::Serialize)]
struct ReportCamera {
    name: String,
    model: String,
    width: u32,
    height: u32,
    params: ParamMap,
    std: ParamMap,
    cam_from_rig: ReportPose,
    /// Rotation about the camera's axes (radians), translation (metres).
    cam_from_rig_std: ReportStd,
    rms_px: f64,
    mono_rms_px: f64,
    frames_used: usize,
    corners_used: usize,
    images: usize,
    boards_not_found: Vec<String>,
    views: Vec<ReportView>,
}

#[derive(serde::Serialize)]
struct ReportStd {
    rotation_rad: [f64; 3],
    translation_m: [f64; 3],
}

#[derive(serde::Serialize)]
struct ReportView {
    file: String,
    frame: String,
    used: bool,
    note: Option<String>,
    mono_rms_px: Option<f64>,
}

#[derive(serde::Serialize)]
struct ReportPair {
    a: String,
    b: String,
    common_frames: usize,
    rms_px: f64,
    baseline_m: f64,
    b_from_a: ReportPose,
    rejected_estimates: usize,
    /// Median of the rectified row differences of corresponding corners, pixels (null when not rectified).
    epipolar_median_px: Option<f64>,
    /// 95th percentile of the same.
    epipolar_p95_px: Option<f64>,
    /// Corners in those figures.
    epipolar_corners: usize,
}

#[derive(serde::Serialize)]
struct ReportInconsistent {
    frame: String,
    camera: String,
    rms_px: f64,
    median_px: f64,
}

#[derive(serde::Serialize)]
struct ReportSolver {
    loss: String,
    iterations: usize,
    converged: bool,
    reason: String,
    initial_rms_px: f64,
    ms: f64,
}

#[derive(serde::Serialize)]
struct RigReport {
    rigcal_version: String,
    rms_px: f64,
    sigma_px: f64,
    cameras: Vec<ReportCamera>,
    pairs: Vec<ReportPair>,
    /// Spanning-tree edges used for the start, camera names.
    tree: Vec<[String; 2]>,
    frames: usize,
    /// Camera views of frames left out of the joint solve (they disagree with the other cameras' views).
    inconsistent_views: Vec<ReportInconsistent>,
    solver: ReportSolver,
    warnings: Vec<String>,
}

fn param_map(names: &[&str], values: &[f64]) -> ParamMap {
    ParamMap(names.iter().zip(values).map(|(n, v)| (n.to_string(), *v)).collect())
}

/// The rectification of every pair with common frames and its epipolar errors (`None` when it cannot be
/// rectified; the reason goes to the warnings).
struct PairRectification {
    rect: Option<StereoRectification>,
    epipolar: Option<(f64, f64)>,
    corners: usize,
}

fn rectify_pairs(cal: &mut RigCalibration, inputs: &[RigCameraInput], alpha: f64) -> Vec<PairRectification> {
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for p in &cal.pairs {
        match rig_pair_epipolar(cal, inputs, p.a, p.b, alpha) {
            Ok((rect, errors)) => {
                out.push(PairRectification { rect: Some(rect), epipolar: median_p95(&errors), corners: errors.len() })
            }
            Err(e) => {
                warnings.push(format!("pair {}-{}: {e}", cal.cameras[p.a].name, cal.cameras[p.b].name));
                out.push(PairRectification { rect: None, epipolar: None, corners: 0 });
            }
        }
    }
    cal.warnings.extend(warnings);
    out
}

fn build_report(
    cal: &RigCalibration,
    inputs: &[RigCameraInput],
    counts: &[(usize, Vec<String>)],
    rects: &[PairRectification],
) -> RigReport {
    let names: Vec<String> = cal.cameras.iter().map(|c| c.name.clone()).collect();
    RigReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        rms_px: cal.rms_px,
        sigma_px: cal.sigma_px,
        cameras: cal
            .cameras
            .iter()
            .zip(inputs)
            .zip(counts)
            .enumerate()
            .map(|(ci, ((c, inp), (images, missing)))| {
                let pn = c.camera.model.param_names();
                let s = &c.cam_from_rig_std;
                ReportCamera {
                    name: c.name.clone(),
                    model: c.camera.model.name().to_string(),
                    width: c.camera.width,
                    height: c.camera.height,
                    params: param_map(pn, &c.camera.params),
                    std: param_map(pn, &c.std),
                    cam_from_rig: (&c.cam_from_rig).into(),
                    cam_from_rig_std: ReportStd { rotation_rad: [s[0], s[1], s[2]], translation_m: [s[3], s[4], s[5]] },
                    rms_px: c.rms_px,
                    mono_rms_px: c.mono.rms_px,
                    frames_used: c.frames_used,
                    corners_used: c.corners_used,
                    images: *images,
                    boards_not_found: missing.clone(),
                    views: inp
                        .views
                        .iter()
                        .zip(&c.mono.views)
                        .map(|(v, r)| {
                            let left_out = cal.inconsistent_views.iter().find(|x| x.camera == ci && x.frame == v.frame);
                            ReportView {
                                file: v.view.name.clone(),
                                frame: v.frame.clone(),
                                used: r.used && left_out.is_none(),
                                note: match left_out {
                                    Some(x) => Some(format!(
                                        "left out of the joint solve: disagrees with the other cameras' views of \
                                         frame {} (RMS {:.3} px)",
                                        x.frame, x.rms_px
                                    )),
                                    None => r.note.clone(),
                                },
                                mono_rms_px: r.rms_px,
                            }
                        })
                        .collect(),
                }
            })
            .collect(),
        pairs: cal
            .pairs
            .iter()
            .zip(rects)
            .map(|(p, r)| ReportPair {
                a: names[p.a].clone(),
                b: names[p.b].clone(),
                common_frames: p.common_frames,
                rms_px: p.rms_px,
                baseline_m: p.b_from_a.translation.vector.norm(),
                b_from_a: (&p.b_from_a).into(),
                rejected_estimates: p.rejected_estimates,
                epipolar_median_px: r.epipolar.map(|e| e.0),
                epipolar_p95_px: r.epipolar.map(|e| e.1),
                epipolar_corners: r.corners,
            })
            .collect(),
        tree: cal.tree.iter().map(|&(a, b)| [names[a].clone(), names[b].clone()]).collect(),
        frames: cal.frames.len(),
        inconsistent_views: cal
            .inconsistent_views
            .iter()
            .map(|v| ReportInconsistent {
                frame: v.frame.clone(),
                camera: names[v.camera].clone(),
                rms_px: v.rms_px,
                median_px: v.median_px,
            })
            .collect(),
        solver: ReportSolver {
            loss: cal.loss.name(),
            iterations: cal.iterations,
            converged: cal.converged,
            reason: cal.reason.clone(),
            initial_rms_px: cal.initial_rms_px,
            ms: cal.ms,
        },
        warnings: cal.warnings.clone(),
    }
}

fn run_cameras(cameras: &[(String, String)], common: &Common) -> Result<ExitCode> {
    if let Some(t) = common.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("cannot start the worker threads")?;
    }
    for p in std::iter::once(&common.out).chain(common.report.as_ref()) {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            bail!("{}: the folder {} does not exist", p.display(), dir.display());
        }
    }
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
    let board = Board::new(common.board, common.square)?;
    let mut inputs = Vec::new();
    let mut counts = Vec::new();
    for (name, input) in cameras {
        let model = models.get(name).copied().unwrap_or(model);
        let (inp, images, missing) = camera_input(name, input, &board, model, common)?;
        inputs.push(inp);
        counts.push((images, missing));
    }
    // Frame names that match nowhere are the usual mistake: say so before the graph error.
    let shared = inputs[1..].iter().any(|c| c.views.iter().any(|v| inputs[0].views.iter().any(|w| w.frame == v.frame)));
    if !shared && common.frame_match == FrameMatch::Name {
        out!(
            "note: no file name of {} recurs in another camera; frames are matched by file name (without \
             extension): for left01.jpg / right01.jpg use --match number",
            inputs[0].name
        );
    }
    if !(0.0..=1.0).contains(&common.alpha) {
        bail!("--alpha {} is not in [0, 1]", common.alpha);
    }
    let mut rig_options = RigOptions::default();
    if let Some(loss) = common.loss.as_deref() {
        rig_options.loss = crate::args::parse_loss(loss)?;
    }
    let mut cal = calibrate_rig(&inputs, &rig_options)?;
    let rects = rectify_pairs(&mut cal, &inputs, common.alpha);
    let file = CalibrationFile {
        rigcal_calibration: calibfile::SCHEMA_VERSION,
        cameras: cal
            .cameras
            .iter()
            .map(|c| CameraEntry::new(&c.name, &c.camera, Some(&c.std), Some(&c.cam_from_rig)))
            .collect(),
        provenance: Provenance {
            rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
            date: calibfile::utc_now(),
            board: Some(ProvenanceBoard::from_board(&board)),
            views_used: cal.cameras.iter().map(|c| c.frames_used).sum(),
            views_total: counts.iter().map(|c| c.0).sum(),
            rms_px: cal.rms_px,
        },
        rectification: cal
            .pairs
            .iter()
            .zip(&rects)
            .filter_map(|(p, r)| {
                r.rect
                    .as_ref()
                    .map(|rect| RectificationEntry::new(&cal.cameras[p.a].name, &cal.cameras[p.b].name, rect))
            })
            .collect(),
    };
    if let Some(path) = &common.report {
        let report = build_report(&cal, &inputs, &counts, &rects);
        let text = serde_json::to_string_pretty(&report)?;
        rigcal::fsutil::write_atomic(path, text.as_bytes())?;
    }
    calibfile::save(&common.out, &file)?;
    print_summary(&cal, &counts, &rects);
    match &common.report {
        Some(r) => out!("wrote {} and {}", common.out.display(), r.display()),
        None => out!("wrote {}", common.out.display()),
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(cal: &RigCalibration, counts: &[(usize, Vec<String>)], rects: &[PairRectification]) {
    out!(
        "calibrated a rig of {} cameras from {} frames in {:.1} ms: RMS {:.4} px ({} iterations, {})",
        cal.cameras.len(),
        cal.frames.len(),
        cal.ms,
        cal.rms_px,
        cal.iterations,
        cal.reason
    );
    for (c, (images, missing)) in cal.cameras.iter().zip(counts) {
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
        if !missing.is_empty() {
            out!("    board not found in {}", missing.join(", "));
        }
    }
    for (p, r) in cal.pairs.iter().zip(rects) {
        let epi = match r.epipolar {
            Some((m, p95)) => format!(", rectified epipolar error median {m:.4} px, p95 {p95:.4} px"),
            None => String::new(),
        };
        out!(
            "  pair {}-{}: {} common frames, RMS {:.4} px, baseline {:.3} mm{epi}",
            cal.cameras[p.a].name,
            cal.cameras[p.b].name,
            p.common_frames,
            p.rms_px,
            1e3 * p.b_from_a.translation.vector.norm()
        );
    }
    for w in &cal.warnings {
        out!("warning: {w}");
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

/// `rigcal stereo`.
pub fn run_stereo(args: StereoArgs) -> Result<ExitCode> {
    run_cameras(&[("left".into(), args.left.clone()), ("right".into(), args.right.clone())], &args.common)
}

// Moved here from rigcal::rectify (which must not import the rig solver) until the pipeline module owns them.

/// The median and 95th percentile (nearest rank) of a list of values; `None` when empty.
fn median_p95(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    let rank = ((P95 * n as f64).ceil() as usize).clamp(1, n);
    Some((median, v[rank - 1]))
}

/// The percentile reported beside the median.
const P95: f64 = 0.95;

/// The rectification of cameras `a` and `b` of a calibrated rig and the epipolar errors (pixels, one per corner)
/// of every frame both cameras saw (all the corners of their views, matched by frame id; `inputs` are the rig's
/// inputs, in the calibration's camera order).
fn rig_pair_epipolar(
    cal: &RigCalibration,
    inputs: &[RigCameraInput],
    a: usize,
    b: usize,
    alpha: f64,
) -> rigcal::Result<(StereoRectification, Vec<f64>)> {
    let (Some(ca), Some(cb), Some(ia), Some(ib)) =
        (cal.cameras.get(a), cal.cameras.get(b), inputs.get(a), inputs.get(b))
    else {
        return Err(rigcal::Error::InvalidArgument(format!("rig has no cameras {a} and {b}")));
    };
    let b_from_a = cb.cam_from_rig * ca.cam_from_rig.inverse();
    let rect = stereo_rectify(&ca.camera, &cb.camera, &b_from_a, alpha, None)?;
    let mut errors = Vec::new();
    for va in &ia.views {
        let Some(vb) = ib.views.iter().find(|v| v.frame == va.frame) else {
            continue;
        };
        for (pa, pb) in va.view.image.iter().zip(&vb.view.image) {
            if let Some(e) = rect.epipolar_error(&ca.camera, &cb.camera, pa, pb) {
                errors.push(e);
            }
        }
    }
    Ok((rect, errors))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_and_frame_ids() {
        assert!(wildcard("left*.jpg", "left01.jpg"));
        assert!(!wildcard("left*.jpg", "right01.jpg"));
        assert!(wildcard("*", "x"));
        assert!(wildcard("a*b*c", "aXbYc"));
        assert!(!wildcard("ab*ba", "aba"));
        assert_eq!(frame_id("images/left07.jpg", FrameMatch::Number).unwrap(), "7");
        assert_eq!(frame_id("right7.png", FrameMatch::Number).unwrap(), "7");
        assert_eq!(frame_id("cam0/0007.png", FrameMatch::Name).unwrap(), "0007");
        assert!(frame_id("left.png", FrameMatch::Number).is_err());
    }
}
