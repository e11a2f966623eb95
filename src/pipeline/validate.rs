//! `rigcal validate`: a calibration judged on images it never saw. The cameras (and a rig's `cam_from_rig`) are
//! held at the file's values; only each frame's board pose is fitted ([`crate::calib::fixed`]), and the corners'
//! residuals are the held-out errors. The verdict says whether the images fit the calibration (see
//! [`RATIO_LIMIT`], `docs/validate.md`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::board::Board;
use crate::calib::figures::{camera_figures, FigureView, ReportFigures};
use crate::calib::fixed::{fit_board_poses_housed, FixedView};
use crate::calib::rig::FrameMatch;
use crate::calib::{CalibView, Loss};
use crate::calibfile::CalibrationFile;
use crate::camera::housing::HousedCamera;
use crate::camera::Camera;
use crate::detect::DetectOptions;
use crate::error::{Error, Result};
use crate::stats;
use crate::transform::{RigidFile, Transform};

/// The images do not fit the calibration when their held-out RMS exceeds this many times the calibration's RMS.
/// Measured (`docs/validate.md`), sets split into calibration and held-out halves: 0.97 to 1.12 times on 13 splits
/// of 7 real sets, 0.98 to 1.16 on renders; the other camera of the OpenCV stereo pair gives 2.05 and 2.39 times, a
/// render with a 1 % longer focal length 4.5 times.
pub const RATIO_LIMIT: f64 = 1.3;
/// A single view does not fit when its held-out RMS exceeds this many times the calibration's RMS: single views
/// of good calibrations range from 0.37 to 1.81 times on the same splits (a view's RMS varies more than a set's).
pub const VIEW_RATIO_LIMIT: f64 = 2.5;
/// Below this many posed views the verdict comes with a warning: it rests on too few views to be steady.
pub const MIN_VERDICT_VIEWS: usize = 3;

/// One camera to validate: its name in the file (`None`: the file's only camera) and its images.
#[derive(Clone, Debug)]
pub struct ValidateCamera {
    /// Camera name in the file.
    pub name: Option<String>,
    /// Image files, folders (not recursive) or patterns with `*` in the file name.
    pub inputs: Vec<String>,
    /// One camera: its corners from a detection JSON (`rigcal detect --json`, `bench/opencv_detect.py`) instead
    /// of images (then `inputs` is empty).
    pub detections: Option<PathBuf>,
}

/// A validation to run ([`run`]).
#[derive(Clone, Debug)]
pub struct ValidatePlan {
    /// The calibration file.
    pub calibration: PathBuf,
    /// The cameras and their images: one for a mono validation, two or more for a rig (frames matched across
    /// cameras by `frame_match`, one board pose per frame).
    pub cameras: Vec<ValidateCamera>,
    /// The board.
    pub board: Board,
    /// Detector settings.
    pub detect: DetectOptions,
    /// How a rig's images are matched into frames.
    pub frame_match: FrameMatch,
    /// Build the HTML report (`rigcal validate --html`; [`ValidateReport::html`]).
    pub html: bool,
}

/// The verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The held-out RMS is within the rule's bounds.
    Consistent,
    /// The images do not fit the calibration (another camera, a changed focus, a moved lens).
    Inconsistent,
    /// The file records no RMS of its own, so there is nothing to compare with (the RMS is still reported).
    Unknown,
}

/// One camera of the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ValidateCameraReport {
    /// Its name in the file.
    pub name: String,
    /// Its model.
    pub model: String,
    /// Images given.
    pub views_total: usize,
    /// Views posed.
    pub n_views: usize,
    /// Corners of the posed views.
    pub n_corners: usize,
    /// Held-out RMS over its corners, pixels.
    pub rms_px: Option<f64>,
    /// `rms_px` over the calibration's RMS.
    pub ratio: Option<f64>,
    /// Rigs: the held-out RMS of its views each with its own board pose (its intrinsics alone, without the
    /// rig's `cam_from_rig`), pixels; null for one camera.
    pub alone_rms_px: Option<f64>,
    /// `alone_rms_px` over the calibration's RMS.
    pub alone_ratio: Option<f64>,
    /// The figures' data of its posed views (`calib::figures`: the held-out residual field, the coverage of the
    /// image by these views, the distortion of the file's model, the views' outlines).
    pub figures: ReportFigures,
}

/// One image of the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ValidateView {
    /// The image.
    pub file: String,
    /// The camera that took it.
    pub camera: String,
    /// Its frame id (rigs; the view's index for a mono camera).
    pub frame: String,
    /// Whether the whole board was found.
    pub found: bool,
    /// Held-out RMS over its corners, pixels (null without a pose).
    pub rms_px: Option<f64>,
    /// Largest corner error, pixels.
    pub max_px: Option<f64>,
    /// Number of corners.
    pub corners: usize,
    /// The fitted board pose in this camera.
    pub cam_from_board: Option<RigidFile>,
    /// Per corner, projected minus measured `[du, dv]` pixels (null where the corner does not project).
    pub residuals: Vec<Option<[f64; 2]>>,
    /// Why it has no residuals, or that it does not fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The report of `rigcal validate` (`docs/validate.md`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ValidateReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// The calibration file validated.
    pub calibration: String,
    /// Whether the images fit the calibration.
    pub verdict: Verdict,
    /// The rule behind the verdict, in words.
    pub verdict_rule: String,
    /// Held-out RMS over every corner of the posed views, pixels (null when no view was posed).
    pub rms_px: Option<f64>,
    /// Median and largest corner error, pixels.
    pub median_px: Option<f64>,
    /// Largest corner error, pixels.
    pub max_px: Option<f64>,
    /// The calibration's own RMS (`provenance.rms_px` of the file), when it records one.
    pub calibration_rms_px: Option<f64>,
    /// `rms_px / calibration_rms_px`.
    pub ratio: Option<f64>,
    /// Images given.
    pub views_total: usize,
    /// Views posed (boards found and fitted).
    pub n_views: usize,
    /// Corners of the posed views.
    pub n_corners: usize,
    /// Per camera.
    pub cameras: Vec<ValidateCameraReport>,
    /// Every image given, in input order per camera.
    pub views: Vec<ValidateView>,
    /// Things worth knowing (the verdict when inconsistent, views that do not fit, a solve that did not converge).
    pub warnings: Vec<String>,
    /// The HTML report, when the plan asked for it (not part of the JSON).
    #[serde(skip)]
    pub html: Option<String>,
}

/// RMS, median and largest of corner errors.
fn summary(errors: &[f64]) -> (Option<f64>, Option<f64>, Option<f64>) {
    if errors.is_empty() {
        return (None, None, None);
    }
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (Some(rms), stats::median(errors), errors.iter().copied().reduce(f64::max))
}

/// A camera of the file with its views and its images without a board.
struct CameraViews {
    name: String,
    camera: Camera,
    /// The camera with its housing, if the file gives one (the poses are fitted through it).
    housed: HousedCamera,
    cam_from_rig: Transform,
    /// (frame id, view).
    views: Vec<(String, CalibView)>,
    missing: Vec<(String, String)>,
}

fn load_camera(
    plan: &ValidatePlan,
    file: &CalibrationFile,
    cam: &ValidateCamera,
    rig: bool,
    on_image: super::mono::OnImage,
) -> Result<CameraViews> {
    let (name, camera) = super::file_camera(file, &plan.calibration, cam.name.as_deref())?;
    let in_file = |e: Error| match e {
        Error::CalibFile { path: None, source } => source.in_file(&plan.calibration),
        other => other,
    };
    let cam_from_rig =
        if rig { Transform::from_isometry(&file.cam_from_rig(&name).map_err(in_file)?) } else { Transform::identity() };
    let (views, missing, size) = if rig {
        let rig_plan = super::rig::RigPlan {
            cameras: Vec::new(),
            board: plan.board,
            frame_match: plan.frame_match,
            detect: plan.detect.clone(),
            loss: Loss::Squared,
            alpha: 0.0,
            culprits: false,
            port: None,
            air: None,
        };
        let [input] = cam.inputs.as_slice() else {
            return Err(Error::InvalidArgument(format!("rig camera {name}: give one folder or pattern (NAME=DIR)")));
        };
        let input = input.clone();
        let one = super::rig::RigCameraPlan { name: name.clone(), input, model: camera.model };
        let (inp, counts) = super::rig::camera_input_with(&rig_plan, &one, on_image)?;
        let size = (inp.options.width, inp.options.height);
        let missing = counts.boards_not_found.into_iter().map(|f| (f, "board not found".to_string())).collect();
        (inp.views.into_iter().map(|v| (v.frame, v.view)).collect(), missing, size)
    } else {
        let source = match &cam.detections {
            Some(path) => super::mono::MonoSource::Detections { path: path.clone(), board: plan.board },
            None => super::mono::MonoSource::Images {
                inputs: super::inputs::expand_inputs(&cam.inputs)?,
                board: plan.board,
                detect: plan.detect.clone(),
            },
        };
        let (views, missing, size, _) =
            super::mono::load_views_with(&super::mono::MonoPlan::new(source, camera.model), on_image)?;
        (views.into_iter().enumerate().map(|(k, v)| (k.to_string(), v)).collect(), missing, size)
    };
    if size != (camera.width, camera.height) {
        return Err(Error::InvalidArgument(format!(
            "camera {name}: the images are {}x{} but {} calibrates it at {}x{}",
            size.0,
            size.1,
            plan.calibration.display(),
            camera.width,
            camera.height
        )));
    }
    let housed = file.housed_camera(&name).map_err(in_file)?;
    Ok(CameraViews { name, camera, housed, cam_from_rig, views, missing })
}

/// A rig camera's held-out RMS with every view posed on its own (its intrinsics alone), pixels.
fn alone_rms(cv: &CameraViews) -> Result<Option<f64>> {
    let views: Vec<FixedView> =
        cv.views.iter().enumerate().map(|(f, (_, v))| FixedView { camera: 0, frame: f, view: v }).collect();
    let fit = fit_board_poses_housed(
        std::slice::from_ref(&cv.housed),
        &[Transform::identity()],
        &views,
        views.len(),
        Loss::Squared,
    )?;
    let e: Vec<f64> = fit.residuals.iter().flatten().flatten().map(|r| r.norm()).collect();
    Ok(summary(&e).0)
}

/// Validates a calibration file on images as the plan says.
pub fn run(plan: &ValidatePlan) -> Result<ValidateReport> {
    run_with(plan, &|_| {})
}

/// [`run`], calling `on_image` after each image detected (`rigcal validate`'s progress bar).
pub fn run_with(plan: &ValidatePlan, on_image: super::mono::OnImage) -> Result<ValidateReport> {
    if plan.cameras.is_empty() || plan.cameras.iter().any(|c| c.inputs.is_empty() == c.detections.is_none()) {
        return Err(Error::InvalidArgument(
            "give the images of every camera to validate (or, for one camera, a detection JSON instead)".into(),
        ));
    }
    let rig = plan.cameras.len() > 1;
    if rig && plan.cameras.iter().any(|c| c.detections.is_some()) {
        return Err(Error::InvalidArgument("a rig is validated from images (NAME=DIR), not a detection JSON".into()));
    }
    if rig && plan.cameras.iter().any(|c| c.name.is_none()) {
        return Err(Error::InvalidArgument("a rig's cameras are given as NAME=DIR".into()));
    }
    let file = CalibrationFile::load(&plan.calibration)?;
    let cams: Vec<CameraViews> =
        plan.cameras.iter().map(|c| load_camera(plan, &file, c, rig, on_image)).collect::<Result<_>>()?;
    // Frames: ids over every camera, in order of first appearance.
    let mut frame_ids: BTreeMap<String, usize> = BTreeMap::new();
    let mut fixed = Vec::new();
    for (c, cv) in cams.iter().enumerate() {
        for (id, v) in &cv.views {
            let n = frame_ids.len();
            let frame = *frame_ids.entry(id.clone()).or_insert(n);
            fixed.push(FixedView { camera: c, frame, view: v });
        }
    }
    let cameras: Vec<HousedCamera> = cams.iter().map(|c| c.housed.clone()).collect();
    let cam_from_rig: Vec<Transform> = cams.iter().map(|c| c.cam_from_rig).collect();
    let fit = fit_board_poses_housed(&cameras, &cam_from_rig, &fixed, frame_ids.len(), Loss::Squared)?;

    let cal_rms = Some(file.provenance.rms_px).filter(|r| r.is_finite() && *r > 0.0 && file.provenance.views_used > 0);
    let mut warnings = Vec::new();
    if !fit.converged {
        warnings.push("the board-pose fit did not converge: the residuals may be overstated".into());
    }
    let mut views = Vec::new();
    let mut camera_reports = Vec::new();
    let mut all_errors = Vec::new();
    let mut k = 0;
    let mut bad_views = Vec::new();
    // Per camera, its image size and every posed corner's (measured position, residual), for the HTML report.
    let mut arrows: Vec<CameraArrows> = Vec::new();
    for cv in &cams {
        let mut segs = Vec::new();
        let alone = if rig { alone_rms(cv)? } else { None };
        let mut errors = Vec::new();
        let mut posed = 0;
        let mut figure_views = Vec::new();
        for (id, v) in &cv.views {
            let res: &[Option<Vector2<f64>>] = &fit.residuals[k];
            let frame = fixed[k].frame;
            k += 1;
            let e: Vec<f64> = res.iter().flatten().map(|r| r.norm()).collect();
            let (rms, _, max) = summary(&e);
            let pose = fit.rig_from_board[frame].map(|p| cv.cam_from_rig.compose(&p));
            let mut note = None;
            if res.is_empty() {
                note = Some("no board pose fits the corners".to_string());
            } else if e.len() < res.len() {
                note = Some(format!("{} corner(s) do not project", res.len() - e.len()));
            }
            if let (Some(r), Some(c)) = (rms, cal_rms) {
                if r > VIEW_RATIO_LIMIT * c {
                    note = Some(format!("does not fit: RMS {r:.3} px is {:.1}x the calibration's {c:.3} px", r / c));
                    bad_views.push(v.name.clone());
                }
            }
            if !res.is_empty() {
                posed += 1;
                figure_views.push(FigureView {
                    file: &v.name,
                    image: &v.image,
                    residuals: res.iter().map(|r| r.map(|r| [r.x, r.y])).collect(),
                });
            }
            errors.extend_from_slice(&e);
            if plan.html {
                segs.extend(v.image.iter().zip(res).filter_map(|(p, r)| r.map(|r| ([p.x, p.y], [r.x, r.y]))));
            }
            views.push(ValidateView {
                file: v.name.clone(),
                camera: cv.name.clone(),
                frame: id.clone(),
                found: true,
                rms_px: rms,
                max_px: max,
                corners: v.image.len(),
                cam_from_board: pose.map(|p| RigidFile::from(&p.to_isometry())),
                residuals: res.iter().map(|r| r.map(|r| [r.x, r.y])).collect(),
                note,
            });
        }
        for (f, why) in &cv.missing {
            views.push(ValidateView {
                file: f.clone(),
                camera: cv.name.clone(),
                frame: String::new(),
                found: false,
                rms_px: None,
                max_px: None,
                corners: 0,
                cam_from_board: None,
                residuals: Vec::new(),
                note: Some(why.clone()),
            });
        }
        camera_reports.push(ValidateCameraReport {
            name: cv.name.clone(),
            model: cv.camera.model.name().to_string(),
            views_total: cv.views.len() + cv.missing.len(),
            n_views: posed,
            n_corners: errors.len(),
            rms_px: summary(&errors).0,
            ratio: summary(&errors).0.zip(cal_rms).map(|(r, c)| r / c),
            alone_rms_px: alone,
            alone_ratio: alone.zip(cal_rms).map(|(r, c)| r / c),
            figures: camera_figures(&cv.camera, figure_views),
        });
        all_errors.extend(errors);
        arrows.push(((cv.camera.width, cv.camera.height), segs));
    }
    let (rms, median, max) = summary(&all_errors);
    let ratio = rms.zip(cal_rms).map(|(r, c)| r / c);
    // A rig's camera whose lens changed: its views with their own poses (its intrinsics alone) do not fit; when
    // every camera fits alone but not together, the rig's geometry (cam_from_rig) is what changed.
    let bad_cameras: Vec<&ValidateCameraReport> =
        camera_reports.iter().filter(|c| c.alone_ratio.is_some_and(|q| q > RATIO_LIMIT)).collect();
    let verdict = match (rms, cal_rms) {
        (Some(r), Some(c)) if r > RATIO_LIMIT * c || !bad_cameras.is_empty() => Verdict::Inconsistent,
        (Some(_), Some(_)) => Verdict::Consistent,
        _ => Verdict::Unknown,
    };
    for c in &bad_cameras {
        warnings.push(format!(
            "camera {}'s images do not fit its intrinsics: with its own board poses its held-out RMS is {:.3} px, \
             {:.1}x the calibration's",
            c.name,
            c.alone_rms_px.unwrap_or(f64::NAN),
            c.alone_ratio.unwrap_or(f64::NAN)
        ));
    }
    if rig && bad_cameras.is_empty() && ratio.is_some_and(|q| q > RATIO_LIMIT) {
        warnings.push(
            "every camera's images fit its intrinsics with their own board poses, but not with one board pose per \
             frame: the rig's cam_from_rig does not fit (a camera moved in the rig, or frames matched wrongly)"
                .into(),
        );
    }
    if ratio.is_some_and(|q| q > RATIO_LIMIT) {
        warnings.insert(
            0,
            format!(
                "the images do not fit this calibration: held-out RMS {:.3} px is {:.1}x the calibration's {:.3} px \
                 (another camera, a changed focus or zoom, a moved lens?)",
                rms.unwrap_or(f64::NAN),
                ratio.unwrap_or(f64::NAN),
                cal_rms.unwrap_or(f64::NAN)
            ),
        );
    } else if !bad_views.is_empty() {
        warnings.push(format!("{} view(s) do not fit the calibration: {}", bad_views.len(), bad_views.join(", ")));
    }
    let n_views: usize = camera_reports.iter().map(|c| c.n_views).sum();
    if n_views < MIN_VERDICT_VIEWS && verdict != Verdict::Unknown {
        warnings.push(format!(
            "only {n_views} view(s) posed: a verdict on fewer than {MIN_VERDICT_VIEWS} views is unsteady (single views \
             of good calibrations range up to 1.8 times its RMS)"
        ));
    }
    if cal_rms.is_none() {
        warnings.push(format!("{} records no RMS of its own: no verdict", plan.calibration.display()));
    }
    let mut report = ValidateReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        calibration: plan.calibration.display().to_string(),
        verdict,
        verdict_rule: format!(
            "inconsistent when the held-out RMS (over all corners, or of a rig's camera with its own board poses) \
             exceeds {RATIO_LIMIT} times the calibration's RMS; a view does not fit when its RMS exceeds \
             {VIEW_RATIO_LIMIT} times it"
        ),
        rms_px: rms,
        median_px: median,
        max_px: max,
        calibration_rms_px: cal_rms,
        ratio,
        views_total: views.len(),
        n_views,
        n_corners: all_errors.len(),
        cameras: camera_reports,
        views,
        warnings,
        html: None,
    };
    if plan.html {
        report.html = Some(page(&report, &arrows));
    }
    Ok(report)
}

/// A camera's image size and its posed corners' `(measured position, residual)`.
type CameraArrows = ((u32, u32), Vec<([f64; 2], [f64; 2])>);

/// The HTML report of a validation: the verdict and its figures, per-view held-out RMS (coloured by camera; views
/// that do not fit flagged) and each camera's residual vectors.
fn page(report: &ValidateReport, arrows: &[CameraArrows]) -> String {
    use crate::plot::{camera_maps, residual_vectors, rms_bars, Bar, Page, BAR_FLAGGED, BAR_GOOD, BAR_UNUSED};
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let mut page = Page::new(&format!("rigcal validate: {}", report.calibration));
    page.heading("Verdict");
    let verdict = serde_json::to_value(report.verdict).ok().and_then(|v| v.as_str().map(String::from));
    let mut rows = vec![
        ("verdict".to_string(), verdict.unwrap_or_default()),
        ("rule".to_string(), report.verdict_rule.clone()),
        (
            "held-out RMS".to_string(),
            format!("{} px over {} corners of {} views", fmt(report.rms_px), report.n_corners, report.n_views),
        ),
        ("calibration RMS".to_string(), format!("{} px (ratio {})", fmt(report.calibration_rms_px), fmt(report.ratio))),
        ("median / max".to_string(), format!("{} / {} px", fmt(report.median_px), fmt(report.max_px))),
    ];
    for c in &report.cameras {
        rows.push((
            c.name.clone(),
            format!(
                "{}: {} of {} views, RMS {} px (ratio {})",
                c.model,
                c.n_views,
                c.views_total,
                fmt(c.rms_px),
                fmt(c.ratio)
            ),
        ));
    }
    page.table(&rows);
    page.warnings(&report.warnings);
    page.heading("Per-view held-out RMS");
    let bars: Vec<Bar> = report
        .views
        .iter()
        .map(|v| Bar {
            label: format!("{} ({})", v.file, v.camera),
            value: v.rms_px,
            colour: match (&v.rms_px, &v.note) {
                (Some(_), None) => BAR_GOOD,
                (Some(_), Some(_)) => BAR_FLAGGED,
                (None, _) => BAR_UNUSED,
            },
        })
        .collect();
    page.figure(
        rms_bars("view-rms", "Per-view held-out RMS", "view", &bars),
        "Each view's RMS with the calibration fixed and its board pose fitted: views with a note (one that does not fit, corners that do not project) in orange, boards not found in grey.",
    );
    let named = report.cameras.len() > 1;
    for (c, (size, segs)) in report.cameras.iter().zip(arrows) {
        page.heading(&format!("Residuals: {}", c.name));
        let (svg, gain) =
            residual_vectors(&format!("residuals-{}", c.name), &format!("Residual vectors, {}", c.name), *size, segs);
        page.figure(
            svg,
            &format!("Projected minus measured position of every posed corner of {}, magnified {gain}x.", c.name),
        );
        camera_maps(&mut page, if named { &c.name } else { "" }, &c.figures, &[], *size);
    }
    page.finish()
}

impl ValidateReport {
    /// Writes the report as JSON, atomically.
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        super::write_json(path, self)
    }
}
