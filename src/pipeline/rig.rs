//! A rig of cameras from folders of board images: the cameras' inputs (frames matched by file name or number),
//! the joint calibration, every pair rectified with its epipolar errors, the rig report and the rig file.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::board::Board;
use crate::calib::figures::{camera_figures, FigureView, ReportFigures};
use crate::calib::rig::{calibrate_rig, FrameMatch, RigCalibration, RigCameraInput, RigOptions, RigView};
use crate::calib::uncertainty::UncertaintyMap;
use crate::calib::{views_from_detections, CalibOptions, Loss};
use crate::calibfile::CalibrationFile;
use crate::camera::housing::{HousedCamera, HousingEntry, Port};
use crate::camera::ModelKind;
use crate::camera::ParamMap;
use crate::detect::{detect_files, DetectOptions};
use crate::error::{Error, Result};
use crate::rectify::{
    stereo_rectify_with, FieldChoice, RectifyOptions, StereoProjection, StereoRectification,
    DEFAULT_PERSPECTIVE_FOV_DEG,
};
use crate::stats;
use crate::transform::RigidFile;

/// One camera of a [`RigPlan`].
#[derive(Clone, Debug)]
pub struct RigCameraPlan {
    /// Its name (in the report and the file).
    pub name: String,
    /// A folder of images, an image file, or a pattern with `*` in the file name ([`super::inputs::input_files`]).
    pub input: String,
    /// Its camera model.
    pub model: ModelKind,
}

/// A rig calibration to run ([`run`]).
#[derive(Clone, Debug)]
pub struct RigPlan {
    /// The cameras, camera 0 first (it defines the rig frame).
    pub cameras: Vec<RigCameraPlan>,
    /// The board (the extrinsics are in its unit, metres).
    pub board: Board,
    /// How frames are matched across cameras.
    pub frame_match: FrameMatch,
    /// Detector settings.
    pub detect: DetectOptions,
    /// Robust loss of every camera's calibration and of the joint solve.
    pub loss: Loss,
    /// Field of view of the pairs' rectifications, in `[0, 1]`.
    pub alpha: f64,
    /// Rank the frames by their influence and held-out residual (the report's `culprits`,
    /// [`super::culprits::rank_rig`]): one more rig calibration per frame.
    pub culprits: bool,
    /// The start of the port every camera looks through, one port each (`rigcal rig --housing flat|dome`;
    /// `calib::rig::RigOptions::ports`); `None`: the cameras are in air.
    pub port: Option<Port>,
    /// With a port: every camera's intrinsics held at this calibration file's (its cameras by name; a rig's refit
    /// from air, `rigcal rig --housing flat --air rig_air.yaml`, `rigcal refit-water --air rig_air.yaml
    /// cam0=DIR ...`).
    pub air: Option<std::path::PathBuf>,
}

impl RigPlan {
    /// Checks what can be checked before any work: two cameras or more, named once each, a loss and an alpha
    /// that can be used.
    pub fn check(&self) -> Result<()> {
        if self.cameras.len() < 2 {
            return Err(Error::InvalidArgument(format!("a rig needs two cameras or more, got {}", self.cameras.len())));
        }
        for (i, c) in self.cameras.iter().enumerate() {
            if c.name.is_empty() || c.input.is_empty() {
                return Err(Error::InvalidArgument(format!("camera {i}: a name and an input are needed")));
            }
            if self.cameras[..i].iter().any(|o| o.name == c.name) {
                return Err(Error::InvalidArgument(format!("two cameras are named '{}'", c.name)));
            }
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(Error::InvalidArgument(format!("--alpha {} is not in [0, 1]", self.alpha)));
        }
        self.loss.check()
    }
}

/// How many images a camera had and those where the board was not found.
#[derive(Clone, Debug)]
pub struct CameraImages {
    /// Images given.
    pub images: usize,
    /// Files of the images without the whole board.
    pub boards_not_found: Vec<String>,
}

/// The cameras' inputs ([`detect`]), before the joint calibration.
#[derive(Clone, Debug)]
pub struct RigInputs {
    /// Views and options of each camera, in the plan's order.
    pub cameras: Vec<RigCameraInput>,
    /// Image counts of each camera.
    pub images: Vec<CameraImages>,
    /// Things worth telling before the calibration (frames that match nowhere, ...).
    pub notices: Vec<String>,
}

/// One camera's views from its images, frames matched as the plan says.
pub fn camera_input(plan: &RigPlan, camera: &RigCameraPlan) -> Result<(RigCameraInput, CameraImages)> {
    camera_input_with(plan, camera, &|_| {})
}

/// [`camera_input`], calling `on_image` after each image detected.
pub fn camera_input_with(
    plan: &RigPlan,
    camera: &RigCameraPlan,
    on_image: super::mono::OnImage,
) -> Result<(RigCameraInput, CameraImages)> {
    let in_camera = |e: Error| Error::RigCamera { camera: camera.name.clone(), source: Box::new(e) };
    let files = super::inputs::input_files(&camera.input).map_err(in_camera)?;
    let report = detect_files(&files, plan.board.size(), &plan.detect, on_image).map_err(in_camera)?;
    let detected = views_from_detections(&report, &plan.board).map_err(in_camera)?;
    let boards_not_found = detected.missing.into_iter().map(|(file, _)| file).collect();
    let views = super::inputs::frame_views(&camera.name, detected.views, plan.frame_match)?;
    let mut options = CalibOptions::new(camera.model, detected.width, detected.height);
    options.loss = plan.loss;
    let input = RigCameraInput { name: camera.name.clone(), options, views };
    Ok((input, CameraImages { images: report.images.len(), boards_not_found }))
}

/// Every camera's inputs, with a notice when frames are matched by name and no file name of camera 0 recurs in
/// another camera (the usual mistake, worth saying before the calibration fails).
pub fn detect(plan: &RigPlan) -> Result<RigInputs> {
    detect_with(plan, &|_| {})
}

/// [`detect`], calling `on_image` after each image detected (`rigcal rig`'s progress bar).
pub fn detect_with(plan: &RigPlan, on_image: super::mono::OnImage) -> Result<RigInputs> {
    plan.check()?;
    let mut cameras = Vec::new();
    let mut images = Vec::new();
    for c in &plan.cameras {
        let (input, counts) = camera_input_with(plan, c, on_image)?;
        cameras.push(input);
        images.push(counts);
    }
    let mut notices = Vec::new();
    let shared =
        cameras[1..].iter().any(|c| c.views.iter().any(|v| cameras[0].views.iter().any(|w| w.frame == v.frame)));
    if !shared && plan.frame_match == FrameMatch::Name {
        notices.push(format!(
            "no file name of {} recurs in another camera; frames are matched by file name (without extension): \
             for left01.jpg / right01.jpg use --match number",
            cameras[0].name
        ));
    }
    Ok(RigInputs { cameras, images, notices })
}

/// The rectification of cameras `a` and `b` of a calibrated rig and the epipolar errors (pixels, one per corner)
/// of every frame both cameras saw (all the corners of their views, matched by frame id; `inputs` are the rig's
/// inputs, in the calibration's camera order).
pub fn pair_epipolar(
    cal: &RigCalibration,
    inputs: &[RigCameraInput],
    a: usize,
    b: usize,
    alpha: f64,
) -> Result<(StereoRectification, Vec<f64>)> {
    let (Some(ca), Some(cb), Some(ia), Some(ib)) =
        (cal.cameras.get(a), cal.cameras.get(b), inputs.get(a), inputs.get(b))
    else {
        return Err(Error::InvalidArgument(format!("rig has no cameras {a} and {b}")));
    };
    let b_from_a = cb.cam_from_rig * ca.cam_from_rig.inverse();
    // Alpha where it applies; for pairs whose image border does not unproject in front (fisheyes), a perspective
    // field of view of DEFAULT_PERSPECTIVE_FOV_DEG.
    let options = RectifyOptions {
        projection: StereoProjection::Perspective,
        field: FieldChoice::AlphaOrFovDeg { alpha, fov_deg: DEFAULT_PERSPECTIVE_FOV_DEG },
        size: None,
    };
    let rect = stereo_rectify_with(&ca.camera, &cb.camera, &b_from_a, &options)?;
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

/// The rectification of a pair of the rig and its epipolar errors.
#[derive(Clone, Debug)]
pub struct PairRectification {
    /// The rectification (`None` when the pair cannot be rectified; the reason is among the warnings).
    pub rect: Option<StereoRectification>,
    /// Median and 95th percentile of the rectified row differences of corresponding corners, pixels.
    pub epipolar: Option<(f64, f64)>,
    /// Corners in those figures.
    pub corners: usize,
}

/// Rectifies every pair of `cal` with common frames (`cal.pairs` order); a pair that cannot be rectified adds a
/// warning to `cal.warnings`.
pub fn rectify_pairs(cal: &mut RigCalibration, inputs: &[RigCameraInput], alpha: f64) -> Vec<PairRectification> {
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for p in &cal.pairs {
        if cal.cameras[p.a].port.is_some() || cal.cameras[p.b].port.is_some() {
            warnings.push(format!(
                "pair {}-{}: not rectified: a camera behind a port is not central (rectify the rays in water instead)",
                cal.cameras[p.a].name, cal.cameras[p.b].name
            ));
            out.push(PairRectification { rect: None, epipolar: None, corners: 0 });
            continue;
        }
        match pair_epipolar(cal, inputs, p.a, p.b, alpha) {
            Ok((rect, errors)) => out.push(PairRectification {
                rect: Some(rect),
                epipolar: stats::median_p95(&errors),
                corners: errors.len(),
            }),
            Err(e) => {
                warnings.push(format!("pair {}-{}: {e}", cal.cameras[p.a].name, cal.cameras[p.b].name));
                out.push(PairRectification { rect: None, epipolar: None, corners: 0 });
            }
        }
    }
    cal.warnings.extend(warnings);
    out
}

/// The result of [`run`].
#[derive(Clone, Debug)]
pub struct RigOutcome {
    /// The calibration (its warnings include the pairs that could not be rectified).
    pub calibration: RigCalibration,
    /// The cameras' inputs.
    pub inputs: Vec<RigCameraInput>,
    /// Image counts of each camera.
    pub images: Vec<CameraImages>,
    /// Each pair's rectification (`calibration.pairs` order).
    pub pairs: Vec<PairRectification>,
    /// Notices of [`detect`].
    pub notices: Vec<String>,
    /// The rig calibration file.
    pub file: CalibrationFile,
    /// The rig report.
    pub report: RigReport,
}

impl RigOutcome {
    /// Writes the report (when `report` is given) and then the calibration file, each atomically.
    pub fn write(&self, out: &std::path::Path, report: Option<&std::path::Path>) -> Result<()> {
        super::write_outputs(&self.file, out, report.map(|p| (p, &self.report)))
    }

    /// Writes the HTML report ([`Self::html_page`]) atomically.
    pub fn write_html(&self, path: &std::path::Path) -> Result<()> {
        crate::fsutil::write_atomic(path, self.html_page().as_bytes())
    }

    /// The HTML report of the rig (`rigcal rig --html`): the summary, each camera's per-view RMS and residual
    /// vectors under the joint calibration, and the cameras and boards seen from above in the rig frame.
    pub fn html_page(&self) -> String {
        use crate::plot::{
            camera_maps, residual_vectors, rms_bars, top_view, Bar, Page, BAR_FLAGGED, BAR_GOOD, BAR_UNUSED,
        };
        let cal = &self.calibration;
        let mut page = Page::new(&format!("rigcal rig: {} cameras, {} frames", cal.cameras.len(), cal.frames.len()));
        let mut rows = vec![
            ("RMS".to_string(), format!("{:.4} px over every camera's used corners", cal.rms_px)),
            ("sigma".to_string(), format!("{:.4} px", cal.sigma_px)),
            ("solver".to_string(), format!("{} iterations, {}, {:.1} ms", cal.iterations, cal.reason, cal.ms)),
        ];
        for c in &self.report.cameras {
            let t = c.cam_from_rig.t;
            rows.push((
                c.name.clone(),
                format!(
                    "{} {}x{}: RMS {:.4} px (alone {:.4}), {} frames, cam_from_rig t = [{:.4}, {:.4}, {:.4}]",
                    c.model, c.width, c.height, c.rms_px, c.mono_rms_px, c.frames_used, t[0], t[1], t[2]
                ),
            ));
        }
        for p in &self.report.pairs {
            rows.push((
                format!("{}-{}", p.a, p.b),
                format!(
                    "{} common frames, baseline {:.2} mm, RMS {:.4} px",
                    p.common_frames,
                    1e3 * p.baseline_m,
                    p.rms_px
                ),
            ));
        }
        page.heading("Summary");
        page.table(&rows);
        page.warnings(&cal.warnings);
        for (ci, ((c, input), rep)) in cal.cameras.iter().zip(&self.inputs).zip(&self.report.cameras).enumerate() {
            let mut bars = Vec::new();
            let mut segs = Vec::new();
            for (v, res, used) in joint_residuals(cal, ci, input) {
                let Some(res) = res else {
                    bars.push(Bar { label: v.view.name.clone(), value: None, colour: BAR_UNUSED });
                    continue;
                };
                let e: Vec<f64> = res.iter().flatten().map(|r| r[0] * r[0] + r[1] * r[1]).collect();
                let rms = (!e.is_empty()).then(|| (e.iter().sum::<f64>() / e.len() as f64).sqrt());
                let colour = if used { BAR_GOOD } else { BAR_FLAGGED };
                bars.push(Bar { label: format!("{} (frame {})", v.view.name, v.frame), value: rms, colour });
                if used {
                    segs.extend(v.view.image.iter().zip(&res).filter_map(|(p, r)| r.map(|r| ([p.x, p.y], r))));
                }
            }
            page.heading(&format!("Camera {}", c.name));
            page.figure(
                rms_bars(&format!("view-rms-{}", c.name), &format!("Per-view RMS, {}", c.name), "view", &bars),
                &format!(
                    "RMS of each of {}'s views under the joint calibration (orange: left out of the joint solve as \
                     inconsistent with the other cameras' views of its frame; grey: its frame was not used).",
                    c.name
                ),
            );
            let size = (c.camera.width, c.camera.height);
            let (svg, gain) = residual_vectors(
                &format!("residuals-{}", c.name),
                &format!("Residual vectors, {}", c.name),
                size,
                &segs,
            );
            page.figure(
                svg,
                &format!("Projected minus measured position of every used corner of {}, magnified {gain}x.", c.name),
            );
            camera_maps(&mut page, &c.name, &rep.figures, &rep.uncertainty, size);
        }
        page.heading("Rig");
        let cameras: Vec<(String, Isometry3<f64>)> =
            cal.cameras.iter().map(|c| (c.name.clone(), c.cam_from_rig.inverse())).collect();
        let board_points =
            self.inputs.first().and_then(|i| i.views.first()).map(|v| v.view.object.clone()).unwrap_or_default();
        let boards: Vec<(String, Vec<nalgebra::Vector3<f64>>)> = cal
            .frames
            .iter()
            .map(|f| {
                (
                    format!("frame {}", f.id),
                    board_points.iter().map(|o| (f.rig_from_board * nalgebra::Point3::from(*o)).coords).collect(),
                )
            })
            .collect();
        page.figure(
            top_view("rig", "Rig cameras and board poses seen from above", &cameras, &boards),
            "The cameras (wedges along their optical axes) and every frame's board in the rig frame (camera 0's), seen from above: x right, z forward, in the board's units.",
        );
        page.finish()
    }
}

/// The joint calibration of detected inputs, the pairs' rectifications, the report and the file.
pub fn calibrate(plan: &RigPlan, inputs: RigInputs) -> Result<RigOutcome> {
    plan.check()?;
    let ports = match plan.port {
        Some(p) => vec![Some(p); plan.cameras.len()],
        None => Vec::new(),
    };
    let mut air_std = Vec::new();
    let held = match &plan.air {
        None => Vec::new(),
        Some(path) => {
            if plan.port.is_none() {
                return Err(Error::InvalidArgument(
                    "a rig's refit from an air calibration is built for a port (--housing flat or dome) only".into(),
                ));
            }
            let file = CalibrationFile::load(path)?;
            plan.cameras
                .iter()
                .map(|c| {
                    let (_, camera) = super::file_camera(&file, path, Some(&c.name))?;
                    air_std.push(file.entry(&c.name).ok().and_then(|e| e.std.clone()));
                    Ok(Some(camera))
                })
                .collect::<Result<Vec<_>>>()?
        }
    };
    let options = RigOptions { loss: plan.loss, ports, held, ..RigOptions::default() };
    let mut cal = calibrate_rig(&inputs.cameras, &options)?;
    // Held intrinsics keep the air file's standard deviations (the joint solve gives them none).
    for (c, std) in cal.cameras.iter_mut().zip(&air_std) {
        if let Some(std) = std {
            for (s, name) in c.std.iter_mut().zip(c.camera.model.param_names()) {
                *s = std.get(name).unwrap_or(f64::NAN);
            }
        }
    }
    let pairs = rectify_pairs(&mut cal, &inputs.cameras, plan.alpha);
    let total = inputs.images.iter().map(|c| c.images).sum();
    let rects: Vec<Option<&StereoRectification>> = pairs.iter().map(|p| p.rect.as_ref()).collect();
    let file = super::files::rig_file(&cal, &plan.board, total, &rects);
    let mut report = RigReport::new(&cal, &inputs.cameras, &inputs.images, &pairs);
    if plan.culprits {
        report.culprits = super::culprits::rank_rig(&inputs.cameras, &cal, &options);
    }
    Ok(RigOutcome {
        calibration: cal,
        inputs: inputs.cameras,
        images: inputs.images,
        pairs,
        notices: inputs.notices,
        file,
        report,
    })
}

/// Calibrates a rig as the plan says: [`detect`], then [`calibrate`].
pub fn run(plan: &RigPlan) -> Result<RigOutcome> {
    calibrate(plan, detect(plan)?)
}

/// `{R, t}` in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportPose {
    /// Rotation, rows.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Translation.
    pub t: [f64; 3],
}

impl From<&Isometry3<f64>> for ReportPose {
    fn from(iso: &Isometry3<f64>) -> Self {
        let f = RigidFile::from(iso);
        ReportPose { r: f.r, t: f.t }
    }
}

/// One camera of the rig report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReportCamera {
    /// Its name.
    pub name: String,
    /// Registry name of its model.
    pub model: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Parameters by name.
    pub params: ParamMap,
    /// Standard deviations by name.
    pub std: ParamMap,
    /// Its pose in the rig.
    pub cam_from_rig: ReportPose,
    /// Rotation about the camera's axes (radians), translation (metres).
    pub cam_from_rig_std: ReportStd,
    /// RMS of its corners in the joint solve, pixels.
    pub rms_px: f64,
    /// RMS of its own calibration, pixels.
    pub mono_rms_px: f64,
    /// Frames in the joint solve.
    pub frames_used: usize,
    /// Corners in the joint solve.
    pub corners_used: usize,
    /// Images given.
    pub images: usize,
    /// Images without the whole board.
    pub boards_not_found: Vec<String>,
    /// Its views.
    pub views: Vec<RigReportView>,
    /// Its figures' data under the joint solve (`calib::figures`: residual field, coverage, distortion, the
    /// used views' outlines), as `report.json`'s `figures` of a mono calibration.
    pub figures: ReportFigures,
    /// Its projection uncertainty in the joint solve (`calib::uncertainty`), as a mono calibration's
    /// `cameras[].uncertainty`: at the median distance of the boards it saw, and at infinity (empty behind a port).
    pub uncertainty: Vec<UncertaintyMap>,
    /// The port it looks through, as in the calibration file's `cameras[].housing` (absent in air).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing: Option<HousingEntry>,
    /// Standard deviations of the port's estimated parameters by name (absent in air).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing_std: Option<ParamMap>,
}

/// Standard deviations of a `cam_from_rig`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportStd {
    /// About the camera's x, y, z axes, radians.
    pub rotation_rad: [f64; 3],
    /// Along x, y, z, metres.
    pub translation_m: [f64; 3],
}

/// One view of a camera.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReportView {
    /// The image.
    pub file: String,
    /// Its frame id.
    pub frame: String,
    /// Whether it took part in the joint solve.
    pub used: bool,
    /// Why not, or why it was flagged.
    pub note: Option<String>,
    /// RMS in the camera's own calibration, pixels.
    pub mono_rms_px: Option<f64>,
}

/// A pair of cameras with common frames.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReportPair {
    /// The first camera's name.
    pub a: String,
    /// The second camera's name.
    pub b: String,
    /// Frames both saw.
    pub common_frames: usize,
    /// RMS of both cameras' corners in those frames, pixels.
    pub rms_px: f64,
    /// Distance between the cameras, metres.
    pub baseline_m: f64,
    /// `cam_b_from_cam_a`.
    pub b_from_a: ReportPose,
    /// Per-frame estimates left out of the initial robust average.
    pub rejected_estimates: usize,
    /// Median of the rectified row differences of corresponding corners, pixels (null when not rectified).
    pub epipolar_median_px: Option<f64>,
    /// 95th percentile of the same.
    pub epipolar_p95_px: Option<f64>,
    /// Corners in those figures.
    pub epipolar_corners: usize,
}

/// A camera view left out of the joint solve.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReportInconsistent {
    /// The frame.
    pub frame: String,
    /// The camera's name.
    pub camera: String,
    /// RMS of its corners when it was left out, pixels.
    pub rms_px: f64,
    /// Median RMS of the views in that solve, pixels.
    pub median_px: f64,
}

/// Figures of the joint solve.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReportSolver {
    /// The loss.
    pub loss: String,
    /// Iterations.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// What stopped it.
    pub reason: String,
    /// RMS at the start, pixels.
    pub initial_rms_px: f64,
    /// Total time, milliseconds.
    pub ms: f64,
}

/// The JSON report of a rig calibration (`rigcal rig --report`; fields documented in `docs/rig.md`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RigReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// RMS over all corners of the joint solve, pixels.
    pub rms_px: f64,
    /// Estimated standard deviation of a corner coordinate, pixels.
    pub sigma_px: f64,
    /// The cameras.
    pub cameras: Vec<RigReportCamera>,
    /// Every pair with common frames.
    pub pairs: Vec<RigReportPair>,
    /// Spanning-tree edges used for the start, camera names.
    pub tree: Vec<[String; 2]>,
    /// Frames in the joint solve.
    pub frames: usize,
    /// Camera views of frames left out of the joint solve (they disagree with the other cameras' views).
    pub inconsistent_views: Vec<RigReportInconsistent>,
    /// Solver figures.
    pub solver: RigReportSolver,
    /// Things worth knowing that did not stop the calibration.
    pub warnings: Vec<String>,
    /// Every frame ranked by its influence on the result, most influential first (`docs/rig.md`); absent when not
    /// computed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub culprits: Vec<super::culprits::FrameCulprit>,
}

fn param_map(names: &[&str], values: &[f64]) -> ParamMap {
    ParamMap(names.iter().zip(values).map(|(n, v)| (n.to_string(), *v)).collect())
}

/// A view of a rig camera under the joint solve: its residuals (`None`: its frame was not solved), and whether it
/// took part (not left out as inconsistent with the other cameras' views of its frame).
type JointView<'a> = (&'a RigView, Option<Vec<Option<[f64; 2]>>>, bool);

/// Each view of camera `ci` under the joint solve.
fn joint_residuals<'a>(cal: &RigCalibration, ci: usize, input: &'a RigCameraInput) -> Vec<JointView<'a>> {
    let c = &cal.cameras[ci];
    let cam_from_rig = crate::transform::Transform::from_isometry(&c.cam_from_rig);
    let left_out = |frame: &str| cal.inconsistent_views.iter().any(|x| x.camera == ci && x.frame == frame);
    // Through its port, if it has one.
    let (model, params) = HousedCamera { camera: c.camera.clone(), port: c.port }
        .solver_model()
        .map_or_else(|_| (c.camera.model.model(), c.camera.params.clone()), |(m, p, _)| (m, p));
    input
        .views
        .iter()
        .map(|v| {
            let frame = cal.frames.iter().find(|f| f.id == v.frame);
            let res = frame.map(|frame| {
                let pose = cam_from_rig.compose(&crate::transform::Transform::from_isometry(&frame.rig_from_board));
                crate::calib::observation::residuals(model, &params, &pose, &v.view.object, &v.view.image)
                    .iter()
                    .map(|r| r.map(|r| [r.x, r.y]))
                    .collect()
            });
            (v, res, !left_out(&v.frame))
        })
        .collect()
}

/// The projection uncertainty maps of camera `ci` in the joint solve: at the median distance of the boards it saw
/// (in its frame), and at infinity.
fn joint_uncertainty(cal: &RigCalibration, ci: usize) -> Vec<UncertaintyMap> {
    let c = &cal.cameras[ci];
    let distances: Vec<f64> = cal
        .frames
        .iter()
        .filter(|f| f.cameras.contains(&ci))
        .map(|f| (c.cam_from_rig * f.rig_from_board).translation.vector.norm())
        .collect();
    crate::calib::report::camera_uncertainty_maps(c.projection.as_ref(), &c.camera, &distances)
}

/// The figures' data of camera `ci` under the joint solve (its views in used frames).
fn joint_figures(cal: &RigCalibration, ci: usize, input: &RigCameraInput) -> ReportFigures {
    let views = joint_residuals(cal, ci, input);
    let used = views.iter().filter(|(_, _, used)| *used).filter_map(|(v, r, _)| {
        r.as_ref().map(|r| FigureView { file: &v.view.name, image: &v.view.image, residuals: r.clone() })
    });
    camera_figures(&cal.cameras[ci].camera, used)
}

impl RigReport {
    /// The report of a rig calibration of `inputs` (calibration order), their image counts and the pairs'
    /// rectifications (`cal.pairs` order).
    pub fn new(
        cal: &RigCalibration,
        inputs: &[RigCameraInput],
        images: &[CameraImages],
        rects: &[PairRectification],
    ) -> Self {
        let names: Vec<String> = cal.cameras.iter().map(|c| c.name.clone()).collect();
        RigReport {
            rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
            rms_px: cal.rms_px,
            sigma_px: cal.sigma_px,
            cameras: cal
                .cameras
                .iter()
                .zip(inputs)
                .zip(images)
                .enumerate()
                .map(|(ci, ((c, inp), counts))| {
                    let pn = c.camera.model.param_names();
                    let s = &c.cam_from_rig_std;
                    RigReportCamera {
                        name: c.name.clone(),
                        model: c.camera.model.name().to_string(),
                        width: c.camera.width,
                        height: c.camera.height,
                        params: param_map(pn, &c.camera.params),
                        std: param_map(pn, &c.std),
                        cam_from_rig: (&c.cam_from_rig).into(),
                        cam_from_rig_std: ReportStd {
                            rotation_rad: [s[0], s[1], s[2]],
                            translation_m: [s[3], s[4], s[5]],
                        },
                        rms_px: c.rms_px,
                        mono_rms_px: c.mono.rms_px,
                        frames_used: c.frames_used,
                        corners_used: c.corners_used,
                        images: counts.images,
                        boards_not_found: counts.boards_not_found.clone(),
                        views: inp
                            .views
                            .iter()
                            .zip(&c.mono.views)
                            .map(|(v, r)| {
                                let left_out =
                                    cal.inconsistent_views.iter().find(|x| x.camera == ci && x.frame == v.frame);
                                RigReportView {
                                    file: v.view.name.clone(),
                                    frame: v.frame.clone(),
                                    used: r.used && left_out.is_none(),
                                    note: match left_out {
                                        Some(x) => Some(format!(
                                            "left out of the joint solve: disagrees with the other cameras' views \
                                             of frame {} (RMS {:.3} px)",
                                            x.frame, x.rms_px
                                        )),
                                        None => r.note.clone(),
                                    },
                                    mono_rms_px: r.rms_px,
                                }
                            })
                            .collect(),
                        figures: joint_figures(cal, ci, inp),
                        uncertainty: joint_uncertainty(cal, ci),
                        housing: c.port.as_ref().map(HousingEntry::of),
                        housing_std: c.port.map(|_| ParamMap(c.port_std.clone())),
                    }
                })
                .collect(),
            pairs: cal
                .pairs
                .iter()
                .zip(rects)
                .map(|(p, r)| RigReportPair {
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
                .map(|v| RigReportInconsistent {
                    frame: v.frame.clone(),
                    camera: names[v.camera].clone(),
                    rms_px: v.rms_px,
                    median_px: v.median_px,
                })
                .collect(),
            solver: RigReportSolver {
                loss: cal.loss.name(),
                iterations: cal.iterations,
                converged: cal.converged,
                reason: cal.reason.clone(),
                initial_rms_px: cal.initial_rms_px,
                ms: cal.ms,
            },
            warnings: cal.warnings.clone(),
            culprits: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_are_checked() {
        let cam = |n: &str| RigCameraPlan { name: n.into(), input: "x".into(), model: ModelKind::PinholeRadtan5 };
        let mut plan = RigPlan {
            cameras: vec![cam("a"), cam("b")],
            board: Board::new("9x6".parse().unwrap(), 0.03).unwrap(),
            frame_match: FrameMatch::Name,
            detect: DetectOptions::precise(),
            loss: Loss::Squared,
            alpha: 0.0,
            culprits: false,
            port: None,
            air: None,
        };
        assert!(plan.check().is_ok());
        plan.alpha = 1.5;
        assert!(plan.check().unwrap_err().to_string().contains("--alpha 1.5"));
        plan.alpha = 0.0;
        plan.cameras[1].name = "a".into();
        assert!(plan.check().is_err());
        plan.cameras.truncate(1);
        assert!(plan.check().is_err());
    }
}
