//! `rigcal handeye`: hand-eye extrinsics from the robot's poses and, per view, the board: images of it with a
//! calibration file, given `cam_from_board` poses, or given corners with a calibration file.
//!
//! Robot poses are matched to the views by frame name (CSV and YAML pose files) or by order (the 4x4 matrix
//! file: line k is the k-th image in file-name order), [`super::robot_poses`]. Each view's board pose is fitted
//! with the file's camera fixed (images, corners) or given (target poses). Then
//! [`crate::calib::handeye::estimate()`]: the closed forms, the certified start (with the `certified` feature),
//! maximum likelihood on the poses and, with corners, on the corners. The output file is the input calibration
//! file (or, with target poses and no calibration file, a file of transforms only) with the transforms added or
//! replaced: eye-in-hand `CAM_from_gripper` and `base_from_board`, eye-to-hand and known-mount `CAM_from_base`
//! and `gripper_from_board` (`CAM` the camera's name).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::rig::ReportPose;
use super::robot_poses::{self, StampedPose};
use crate::board::Board;
use crate::calib::handeye::estimate::{CertificateSummary, CERTIFIED_AVAILABLE};
use crate::calib::handeye::{estimate, EstimateInput, HandEyeView, Method, Setup};
use crate::calib::{calibrate, observation, views_from_detections, CalibOptions, CalibView, FixedParam};
use crate::calibfile::{CalibrationFile, Provenance, TransformEntry, TransformStd};
use crate::camera::Camera;
use crate::detect::{detect_files, DetectOptions};
use crate::error::{Error, Result};
use crate::transform::Transform;

/// A chain RMS above this (pixels) and [`MISFIT_FACTOR`] times the median RMS with free board poses gives a
/// warning that the poses may not match the images.
pub const MISFIT_PX: f64 = 5.0;
/// See [`MISFIT_PX`].
pub const MISFIT_FACTOR: f64 = 20.0;

/// Where each view's board comes from.
#[derive(Clone, Debug)]
pub enum HandEyeSource {
    /// Images of the board (needs the calibration file and the board).
    Images {
        /// Image files or folders.
        images: Vec<PathBuf>,
        /// Detector settings.
        detect: DetectOptions,
    },
    /// `cam_from_board` per frame, CSV `frame_id,tx,ty,tz,qx,qy,qz,qw`.
    TargetPoses(PathBuf),
    /// Corners per frame, CSV `frame_id,corner_id,u,v` (needs the calibration file and the board).
    Corners(PathBuf),
}

/// Where the known mount (`gripper_from_board`) comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MountSource {
    /// A pose file holding one pose (any of the robot-pose formats).
    File(PathBuf),
    /// The calibration file's frames: `gripper_from_board` or `joint6_from_board`.
    Calibration,
}

/// A hand-eye calibration to run.
#[derive(Clone, Debug)]
pub struct HandEyePlan {
    /// Where the camera and the board are (eye-to-hand for the known mount).
    pub setup: Setup,
    /// The known-mount chain: the board's pose on the gripper is given.
    pub mount: Option<MountSource>,
    /// The robot poses file.
    pub robot_poses: PathBuf,
    /// The views.
    pub source: HandEyeSource,
    /// The calibration file with the camera (optional with target poses only).
    pub calibration: Option<PathBuf>,
    /// The camera's name in it (default: its first camera; `cam0` without a file).
    pub camera: Option<String>,
    /// The board (images and corners).
    pub board: Option<Board>,
    /// The estimate.
    pub method: Method,
    /// The poses file holds `gripper_from_base` (the inverse of what it should hold).
    pub invert_poses: bool,
    /// Estimate the camera's parameters jointly (corners only).
    pub intrinsics: bool,
    /// A noise model of the robot's poses for the corner fit (per axis).
    pub robot_noise: Option<crate::calib::handeye::poses::PoseNoise>,
}

/// A view's pose residual: how far its measured board pose is from the chain's.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoseResidualReport {
    /// Rotation, degrees.
    pub rotation_deg: f64,
    /// Translation, millimetres.
    pub translation_mm: f64,
    /// Among the views that disagree with the others (three times the median or more).
    pub worst: bool,
}

/// One view in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeReportView {
    /// The image, or the frame name.
    pub file: String,
    /// The frame name the robot pose was matched by.
    pub frame: String,
    /// Whether its board was found and it took part.
    pub used: bool,
    /// RMS of its corners through the hand-eye chain (with the board and the transforms fixed), pixels.
    pub rms_px: Option<f64>,
    /// RMS of its corners with its own board pose (the camera's calibration alone), pixels.
    pub own_pose_rms_px: Option<f64>,
    /// Its pose residual.
    pub pose_residual: Option<PoseResidualReport>,
    /// Per corner, projected through the hand-eye chain minus measured `[du, dv]` pixels (null where a corner does
    /// not project; empty without corners).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub residuals: Vec<Option<[f64; 2]>>,
}

/// The standard deviations of a transform.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeStd {
    /// Rotation about the transform's output axes, radians.
    pub rotation_rad: [f64; 3],
    /// Translation, metres.
    pub translation_m: [f64; 3],
}

impl HandEyeStd {
    fn from6(s: &[f64; 6]) -> Self {
        HandEyeStd { rotation_rad: [s[0], s[1], s[2]], translation_m: [s[3], s[4], s[5]] }
    }
}

/// The certified solve's certificate in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CertificateReport {
    /// Whether the certified solve ran.
    pub computed: bool,
    /// Whether the relaxation was tight: the start is the global optimum of its cost.
    pub tight: Option<bool>,
    /// Second over first eigenvalue of the relaxation's solution.
    pub eigenvalue_ratio: Option<f64>,
    /// Relative gap between the rounded solution's cost and the relaxation's bound.
    pub duality_gap: Option<f64>,
    /// The SDP solver's status.
    pub solver_status: Option<String>,
    /// Why it was not computed.
    pub note: Option<String>,
}

impl CertificateReport {
    fn new(c: Option<&CertificateSummary>, method: Method, known_mount: bool) -> Self {
        match c {
            Some(c) => CertificateReport {
                computed: true,
                tight: Some(c.tight),
                eigenvalue_ratio: Some(c.eigenvalue_ratio),
                duality_gap: Some(c.duality_gap),
                solver_status: Some(c.solver_status.clone()),
                note: None,
            },
            None => {
                let note = if known_mount {
                    "not computed: the known-mount chain has no rotation problem to relax"
                } else if !CERTIFIED_AVAILABLE {
                    "not computed: rigcal was built without the `certified` feature (the start is the best closed form)"
                } else if method != Method::Ml {
                    "not computed: a closed form was asked for"
                } else {
                    "not computed: the certified solve failed (see the warnings)"
                };
                CertificateReport {
                    computed: false,
                    tight: None,
                    eigenvalue_ratio: None,
                    duality_gap: None,
                    solver_status: None,
                    note: Some(note.to_string()),
                }
            }
        }
    }
}

/// The estimated noise of the board poses (the pose fit's weights).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoseNoiseReport {
    /// Per axis, degrees.
    pub rotation_deg: f64,
    /// Per axis, millimetres.
    pub translation_mm: f64,
}

/// The known mount against the data.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MountCheck {
    /// The given `gripper_from_board`.
    pub given: ReportPose,
    /// `gripper_from_board` estimated freely (eye-to-hand) from the same data, when the motions determine it.
    pub estimated: Option<ReportPose>,
    /// Rotation between the two, degrees.
    pub rotation_deg: Option<f64>,
    /// Translation between the two, millimetres.
    pub translation_mm: Option<f64>,
    /// Why there is no free estimate.
    pub note: Option<String>,
}

/// The report (`handeye.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// `eye-in-hand`, `eye-to-hand` or `known-mount`.
    pub setup: String,
    /// `ml`, `certified`, `tsai`, `park`, `daniilidis`, `andreff` or `shah`.
    pub method: String,
    /// What the final solve started from (`certified`, a closed form's name, or `mount`).
    pub start: String,
    /// `images`, `target-poses` or `corners`.
    pub input: String,
    /// The camera's name.
    pub camera: String,
    /// Eye-in-hand: the camera's pose on the gripper.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gripper_from_cam: Option<ReportPose>,
    /// Eye-to-hand: the camera's pose in the base.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_from_cam: Option<ReportPose>,
    /// Eye-in-hand: the board's pose in the base.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_from_board: Option<ReportPose>,
    /// Eye-to-hand: the board's pose on the gripper.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gripper_from_board: Option<ReportPose>,
    /// Standard deviations of `cam_from_gripper` (eye-in-hand) or `cam_from_base` (eye-to-hand), rotation about
    /// the camera's axes (null for a closed form or the certified solution alone).
    pub std: Option<HandEyeStd>,
    /// Standard deviations of `base_from_board` or `gripper_from_board` (zero when given; null as `std`).
    pub board_std: Option<HandEyeStd>,
    /// Every closed form's camera transform (`gripper_from_cam` or `base_from_cam`), null where it failed.
    pub closed_forms: std::collections::BTreeMap<String, Option<ReportPose>>,
    /// The certified solve's certificate.
    pub certificate: CertificateReport,
    /// The noise of the board poses estimated by the pose fit.
    pub pose_noise: PoseNoiseReport,
    /// The robot-pose noise model of the corner fit, when one was given.
    pub robot_noise: Option<PoseNoiseReport>,
    /// RMS of every corner through the hand-eye chain, pixels (null without corners).
    pub rms_px: Option<f64>,
    /// The known mount against the data (known-mount only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mount_check: Option<MountCheck>,
    /// Per view.
    pub views: Vec<HandEyeReportView>,
    /// Things worth knowing.
    pub warnings: Vec<String>,
}

/// What [`run`] gives.
#[derive(Clone, Debug)]
pub struct HandEyeOutcome {
    /// The report.
    pub report: HandEyeReport,
    /// The calibration file with the transforms.
    pub file: CalibrationFile,
    /// The geometry of the HTML report's plan view, in the robot's base frame.
    pub scene: HandEyeScene,
}

/// The cameras and boards of a hand-eye calibration in the robot's base frame (the HTML report's plan view).
#[derive(Clone, Debug, Default)]
pub struct HandEyeScene {
    /// The camera's image size (`None` without a camera).
    pub image_size: Option<(u32, u32)>,
    /// `base_from_cam` per used view (eye-in-hand: the gripper's pose times `gripper_from_cam`), or the one fixed
    /// camera (eye-to-hand).
    pub cameras: Vec<(String, nalgebra::Isometry3<f64>)>,
    /// The board's points in the base frame: the one fixed board (eye-in-hand), or per used view (eye-to-hand).
    pub boards: Vec<(String, Vec<nalgebra::Vector3<f64>>)>,
    /// Every corner's measured position and residual through the chain, pixels.
    pub residuals: Vec<([f64; 2], [f64; 2])>,
}

impl HandEyeOutcome {
    /// Writes the report (when given) and then the file, each atomically.
    pub fn write(&self, out: &std::path::Path, report: Option<&std::path::Path>) -> Result<()> {
        super::write_outputs(&self.file, out, report.map(|p| (p, &self.report)))
    }

    /// Writes the HTML report ([`Self::html_page`]) atomically.
    pub fn write_html(&self, path: &std::path::Path) -> Result<()> {
        crate::fsutil::write_atomic(path, self.html_page().as_bytes())
    }

    /// The HTML report (`rigcal handeye --html`): the transforms and their uncertainty, each view's RMS through the
    /// hand-eye chain and its pose residual, the corners' residual vectors through the chain, and the cameras and
    /// boards in the robot's base frame seen from above.
    pub fn html_page(&self) -> String {
        use crate::plot::{
            plan_view, residual_vectors, rms_bars, value_bars, Bar, Page, BAR_FLAGGED, BAR_GOOD, BAR_UNUSED,
        };
        let r = &self.report;
        let mut page = Page::new(&format!("rigcal handeye: {} ({}, {})", r.camera, r.setup, r.method));
        let pose_text = |p: &ReportPose| {
            let t = p.t;
            let rot = crate::transform::nearest_rotation(&nalgebra::Matrix3::from_fn(|i, j| p.r[i][j]))
                .map_or(f64::NAN, |m| crate::transform::rotation_log(&m).norm().to_degrees());
            format!("t = [{:.4}, {:.4}, {:.4}] m, rotation {rot:.3} deg", t[0], t[1], t[2])
        };
        let mut rows = vec![
            ("setup".to_string(), format!("{} from {} (start: {})", r.setup, r.input, r.start)),
            ("method".to_string(), r.method.clone()),
        ];
        for (name, p) in [
            ("gripper_from_cam", &r.gripper_from_cam),
            ("base_from_cam", &r.base_from_cam),
            ("base_from_board", &r.base_from_board),
            ("gripper_from_board", &r.gripper_from_board),
        ] {
            if let Some(p) = p {
                rows.push((name.to_string(), pose_text(p)));
            }
        }
        if let Some(s) = &r.std {
            let deg = s.rotation_rad.map(|v| v.to_degrees());
            let mm = s.translation_m.map(|v| 1e3 * v);
            rows.push((
                "std of the camera transform".to_string(),
                format!(
                    "rotation [{:.4}, {:.4}, {:.4}] deg, translation [{:.3}, {:.3}, {:.3}] mm",
                    deg[0], deg[1], deg[2], mm[0], mm[1], mm[2]
                ),
            ));
        }
        rows.push((
            "certificate".to_string(),
            match (r.certificate.tight, &r.certificate.note) {
                (Some(t), _) => {
                    format!("tight: {t}, duality gap {:.2e}", r.certificate.duality_gap.unwrap_or(f64::NAN))
                }
                (None, Some(n)) => n.clone(),
                (None, None) => "-".to_string(),
            },
        ));
        rows.push((
            "board-pose noise".to_string(),
            format!("{:.4} deg, {:.3} mm per axis", r.pose_noise.rotation_deg, r.pose_noise.translation_mm),
        ));
        if let Some(rms) = r.rms_px {
            rows.push(("RMS through the chain".to_string(), format!("{rms:.4} px over every used corner")));
        }
        page.heading("Summary");
        page.table(&rows);
        page.warnings(&r.warnings);
        page.heading("Per view");
        let bar = |v: &HandEyeReportView, value: Option<f64>| Bar {
            label: v.file.clone(),
            value,
            colour: match (&v.pose_residual, v.used) {
                (Some(p), true) if p.worst => BAR_FLAGGED,
                (_, true) => BAR_GOOD,
                _ => BAR_UNUSED,
            },
        };
        if r.views.iter().any(|v| v.rms_px.is_some()) {
            let bars: Vec<Bar> = r.views.iter().map(|v| bar(v, v.rms_px)).collect();
            page.figure(
                rms_bars("chain-rms", "Per-view RMS through the hand-eye chain", "view", &bars),
                "Each view's corners projected through the robot pose and the estimated transforms, with no board pose of its own (orange: among the views whose pose disagrees with the others; grey: not used).",
            );
        }
        let rot: Vec<Bar> = r.views.iter().map(|v| bar(v, v.pose_residual.as_ref().map(|p| p.rotation_deg))).collect();
        page.figure(
            value_bars("pose-rotation", "Pose residual: rotation", "view", "rotation", "deg", &rot),
            "How far each view's measured board pose turns from the chain's (orange: three times the median or more).",
        );
        let tr: Vec<Bar> = r.views.iter().map(|v| bar(v, v.pose_residual.as_ref().map(|p| p.translation_mm))).collect();
        page.figure(
            value_bars("pose-translation", "Pose residual: translation", "view", "translation", "mm", &tr),
            "How far each view's measured board pose lies from the chain's.",
        );
        if let (Some(size), false) = (self.scene.image_size, self.scene.residuals.is_empty()) {
            page.heading("Residuals through the chain");
            let (svg, gain) =
                residual_vectors("chain-residuals", "Residual vectors through the chain", size, &self.scene.residuals);
            page.figure(
                svg,
                &format!(
                    "Projected through the chain minus measured position of every used corner, magnified {gain}x."
                ),
            );
        }
        page.heading("Cameras and boards in the base frame");
        page.figure(
            plan_view("base", "Cameras and boards seen from above", ([0, 1], ["x (base, m)", "y (base, m)"]), &self.scene.cameras, &self.scene.boards),
            "The robot's base frame seen along its z axis: the camera at each view (eye-in-hand) or the fixed camera (eye-to-hand), wedges along their optical axes, and the board (eye-in-hand) or the board at each view (eye-to-hand).",
        );
        page.finish()
    }
}

/// RMS of a list of optional residuals, pixels.
fn rms(res: &[Option<nalgebra::Vector2<f64>>]) -> Option<f64> {
    let v: Vec<f64> = res.iter().flatten().map(|r| r.norm_squared()).collect();
    (!v.is_empty() && v.len() == res.len()).then(|| (v.iter().sum::<f64>() / v.len() as f64).sqrt())
}

/// The views the estimate sees, in frame order.
struct Views {
    /// Every frame given (images in file order, or the frames of the corner or pose file), with its file name.
    frames: Vec<(String, String)>,
    /// Per frame: its board pose and, with corners, the view and its RMS with its own pose.
    posed: Vec<Option<PosedView>>,
}

struct PosedView {
    cam_from_board: Transform,
    corners: Option<(CalibView, Option<f64>)>,
}

fn need<'a, T>(v: &'a Option<T>, what: &str, source: &str) -> Result<&'a T> {
    v.as_ref().ok_or_else(|| Error::InvalidArgument(format!("{source} needs {what}")))
}

/// A view's board pose and its corners' RMS with it, pixels.
type OwnPose = (Transform, Option<f64>);

/// Each view's board pose with the camera fixed.
fn pose_views(camera: &Camera, views: &[CalibView]) -> Result<Vec<Option<OwnPose>>> {
    let mut opts = CalibOptions::new(camera.model, camera.width, camera.height);
    opts.initial = Some(camera.params.clone());
    opts.fixed = camera.model.param_names().iter().map(|n| FixedParam::at(n, camera.param(n).unwrap_or(0.0))).collect();
    opts.drop_outlier_views = false;
    let posed = calibrate(views, &opts)?;
    Ok(posed.views.iter().map(|r| r.cam_from_board.as_ref().map(|p| (Transform::from_isometry(p), r.rms_px))).collect())
}

fn load_views(plan: &HandEyePlan, camera: Option<&(String, Camera)>, on_image: super::mono::OnImage) -> Result<Views> {
    match &plan.source {
        HandEyeSource::Images { images, detect } => {
            let (_, camera) = need(&camera, "a calibration file (--calib)", "images")?;
            let board = need(&plan.board, "the board (--board, --square)", "images")?;
            let report = detect_files(images, board.size(), detect, on_image)?;
            let detected = views_from_detections(&report, board)?;
            if !detected.views.is_empty() && (detected.width, detected.height) != (camera.width, camera.height) {
                return Err(Error::InvalidArgument(format!(
                    "the images are {}x{} but the camera is {}x{}",
                    detected.width, detected.height, camera.width, camera.height
                )));
            }
            let poses = pose_views(camera, &detected.views)?;
            let mut posed: Vec<Option<PosedView>> = report.images.iter().map(|_| None).collect();
            for (v, p) in detected.views.into_iter().zip(poses) {
                let (Some(k), Some((pose, own))) = (report.images.iter().position(|i| i.file == v.name), p) else {
                    continue;
                };
                posed[k] = Some(PosedView { cam_from_board: pose, corners: Some((v, own)) });
            }
            let frames = report
                .images
                .iter()
                .map(|i| {
                    let stem = std::path::Path::new(&i.file).file_stem().and_then(|s| s.to_str()).unwrap_or(&i.file);
                    (stem.to_string(), i.file.clone())
                })
                .collect();
            Ok(Views { frames, posed })
        }
        HandEyeSource::TargetPoses(path) => {
            let poses = robot_poses::read_target_poses(path)?;
            let frames = poses.iter().map(|p| p.frame.clone().unwrap_or_default()).map(|f| (f.clone(), f)).collect();
            let posed = poses.iter().map(|p| Some(PosedView { cam_from_board: p.pose, corners: None })).collect();
            Ok(Views { frames, posed })
        }
        HandEyeSource::Corners(path) => {
            let (_, camera) = need(&camera, "a calibration file (--calib)", "corners")?;
            let board = need(&plan.board, "the board (--board, --square)", "corners")?;
            let object = board.corners();
            let mut views = Vec::new();
            for fc in robot_poses::read_corners(path)? {
                let mut pts = Vec::new();
                for id in &fc.ids {
                    pts.push(*object.get(*id).ok_or_else(|| Error::Parse {
                        path: path.clone(),
                        reason: format!(
                            "frame {}: corner id {id} is not on a {} board ({} corners)",
                            fc.frame,
                            board.size(),
                            object.len()
                        ),
                    })?);
                }
                views.push(CalibView { name: fc.frame.clone(), object: pts, image: fc.pixels.clone() });
            }
            let poses = pose_views(camera, &views)?;
            let frames = views.iter().map(|v| (v.name.clone(), v.name.clone())).collect();
            let posed = views
                .into_iter()
                .zip(poses)
                .map(|(v, p)| p.map(|(pose, own)| PosedView { cam_from_board: pose, corners: Some((v, own)) }))
                .collect();
            Ok(Views { frames, posed })
        }
    }
}

/// The known mount, `gripper_from_board`.
fn load_mount(source: &MountSource, file: Option<&CalibrationFile>, calib: Option<&PathBuf>) -> Result<Transform> {
    match source {
        MountSource::File(path) => {
            let poses: Vec<StampedPose> = robot_poses::read_poses(path)?;
            match poses.as_slice() {
                [one] => Ok(one.pose),
                _ => Err(Error::Parse {
                    path: path.clone(),
                    reason: format!("a mount file holds one pose (gripper_from_board), this one {}", poses.len()),
                }),
            }
        }
        MountSource::Calibration => {
            let file = file.ok_or_else(|| {
                Error::InvalidArgument("the known mount needs --mount FILE or a calibration file with it".into())
            })?;
            let found = file.transform("gripper", "board").or_else(|_| file.transform("joint6", "board"));
            found.map(|iso| Transform::from_isometry(&iso)).map_err(|e| {
                Error::InvalidArgument(format!(
                    "{}: no gripper_from_board or joint6_from_board for the known mount ({e}); give --mount FILE",
                    calib.map(|p| p.display().to_string()).unwrap_or_default()
                ))
            })
        }
    }
}

fn transforms_only_file(views: usize) -> CalibrationFile {
    CalibrationFile::new(Vec::new(), Provenance::now(None, views, views, f64::NAN))
}

/// Runs a hand-eye calibration (see the module documentation).
pub fn run(plan: &HandEyePlan) -> Result<HandEyeOutcome> {
    run_with(plan, &|_| {})
}

/// [`run`], calling `on_image` after each image detected (`rigcal handeye`'s progress bar).
pub fn run_with(plan: &HandEyePlan, on_image: super::mono::OnImage) -> Result<HandEyeOutcome> {
    let loaded = match &plan.calibration {
        Some(p) => Some(CalibrationFile::load(p)?),
        None => None,
    };
    let camera = match &loaded {
        Some(file) => {
            let name =
                plan.camera.clone().unwrap_or_else(|| file.cameras.first().map(|c| c.name.clone()).unwrap_or_default());
            let cam = file.camera(&name)?;
            Some((name, cam))
        }
        None => None,
    };
    let camera_name = camera.as_ref().map(|c| c.0.clone()).or_else(|| plan.camera.clone()).unwrap_or("cam0".into());
    let known_mount = plan.mount.is_some();
    if known_mount && plan.setup != Setup::EyeToHand {
        return Err(Error::InvalidArgument("the known-mount chain has the camera fixed (eye-to-hand)".into()));
    }
    let mount = match &plan.mount {
        Some(m) => Some(load_mount(m, loaded.as_ref(), plan.calibration.as_ref())?),
        None => None,
    };
    let stamped = robot_poses::read_poses(&plan.robot_poses)?;
    let views = load_views(plan, camera.as_ref(), on_image)?;
    let frame_names: Vec<String> = views.frames.iter().map(|f| f.0.clone()).collect();
    let mut robot = robot_poses::match_to_frames(&frame_names, &stamped, "robot poses", &plan.robot_poses)?;
    if plan.invert_poses {
        robot = robot.iter().map(Transform::inverse).collect();
    }
    // The views that take part.
    let used: Vec<usize> = (0..views.frames.len()).filter(|&k| views.posed[k].is_some()).collect();
    let pv = |k: usize| views.posed[k].as_ref();
    let cams: Vec<Transform> = used.iter().filter_map(|&k| pv(k)).map(|p| p.cam_from_board).collect();
    let grippers: Vec<Transform> = used.iter().map(|&k| robot[k]).collect();
    let with_corners = used.iter().all(|&k| pv(k).is_some_and(|p| p.corners.is_some())) && !used.is_empty();
    let he_views: Vec<HandEyeView> = if with_corners {
        used.iter()
            .filter_map(|&k| pv(k).and_then(|p| p.corners.as_ref()))
            .zip(&grippers)
            .map(|((v, _), g)| HandEyeView { base_from_gripper: *g, object: &v.object, image: &v.image })
            .collect()
    } else {
        Vec::new()
    };
    let corners = match (&camera, with_corners) {
        (Some((_, cam)), true) => Some((cam, he_views)),
        _ => None,
    };
    let input = EstimateInput {
        setup: plan.setup,
        base_from_gripper: grippers.clone(),
        cam_from_board: cams.clone(),
        corners,
        mount,
        method: plan.method,
        intrinsics: plan.intrinsics,
        robot_noise: plan.robot_noise,
    };
    if plan.intrinsics && input.corners.is_none() {
        return Err(Error::InvalidArgument("the intrinsics can be estimated jointly only from corners".into()));
    }
    if plan.robot_noise.is_some() && input.corners.is_none() {
        return Err(Error::InvalidArgument(
            "a robot-pose noise model is for the corner fit (images or --corners); with poses alone the pose fit \
             already weighs every view's inconsistency"
                .into(),
        ));
    }
    let est = estimate(&input)?;
    let (x, z) = (est.x, est.z);
    let out_camera = est.corner_fit.as_ref().map(|f| f.camera.clone()).or_else(|| camera.as_ref().map(|c| c.1.clone()));
    let mut warnings = est.warnings.clone();
    // Residuals through the chain, per view.
    let worst = &est.worst_views;
    let mut all = Vec::new();
    let mut report_views = Vec::new();
    let mut used_pos = 0;
    let mut scene = HandEyeScene { image_size: out_camera.as_ref().map(|c| (c.width, c.height)), ..Default::default() };
    for (k, (frame, file)) in views.frames.iter().enumerate() {
        let Some(p) = pv(k) else {
            report_views.push(HandEyeReportView {
                file: file.clone(),
                frame: frame.clone(),
                used: false,
                rms_px: None,
                own_pose_rms_px: None,
                pose_residual: None,
                residuals: Vec::new(),
            });
            continue;
        };
        let r = est.pose_fit.residuals[used_pos];
        let (mut chain_rms, mut own, mut corner_res) = (None, None, Vec::new());
        if let (Some((v, o)), Some(cam)) = (&p.corners, &out_camera) {
            let cam_from_board = x.inverse().compose(&plan.setup.motion(&robot[k]).inverse()).compose(&z);
            let res = observation::residuals(cam.model.model(), &cam.params, &cam_from_board, &v.object, &v.image);
            all.extend(res.iter().cloned());
            chain_rms = rms(&res);
            own = *o;
            scene.residuals.extend(v.image.iter().zip(&res).filter_map(|(q, r)| r.map(|r| ([q.x, q.y], [r.x, r.y]))));
            corner_res = res.iter().map(|r| r.map(|r| [r.x, r.y])).collect();
        }
        // The plan view, in the base frame: robot[k] is base_from_gripper.
        let points =
            p.corners.as_ref().map(|(v, _)| v.object.clone()).or_else(|| plan.board.as_ref().map(Board::corners));
        match plan.setup {
            Setup::EyeInHand => {
                scene.cameras.push((file.clone(), robot[k].compose(&x).to_isometry()));
                if scene.boards.is_empty() {
                    if let Some(pts) = &points {
                        scene.boards.push(("board".to_string(), pts.iter().map(|o| z.apply(o)).collect()));
                    }
                }
            }
            Setup::EyeToHand => {
                if scene.cameras.is_empty() {
                    scene.cameras.push(("camera".to_string(), x.to_isometry()));
                }
                if let Some(pts) = &points {
                    let base_from_board = robot[k].compose(&z);
                    scene.boards.push((file.clone(), pts.iter().map(|o| base_from_board.apply(o)).collect()));
                }
            }
        }
        report_views.push(HandEyeReportView {
            file: file.clone(),
            frame: frame.clone(),
            used: true,
            rms_px: chain_rms,
            own_pose_rms_px: own,
            pose_residual: Some(PoseResidualReport {
                rotation_deg: r.rotation_rad.to_degrees(),
                translation_mm: 1e3 * r.translation_m,
                worst: worst.contains(&used_pos),
            }),
            residuals: corner_res,
        });
        used_pos += 1;
    }
    let rms_px = rms(&all);
    let own: Vec<f64> = report_views.iter().filter_map(|v| v.own_pose_rms_px).collect();
    if let (Some(m), Some(r)) = (crate::stats::median(&own), rms_px) {
        // Robot poses carry errors (about a pixel at the board on kuka_2, against 0.08 px with free board poses);
        // poses in the wrong order or direction give tens of pixels.
        if r > MISFIT_PX && r > MISFIT_FACTOR * m {
            warnings.push(format!(
                "the corners fit the hand-eye chain with {r:.2} px RMS against {m:.2} px with free board poses: \
                 check that the poses match the images in order and are base_from_gripper (--invert-poses)"
            ));
        }
    }
    // The known mount against a free estimate from the same data.
    let mount_check = mount.map(|given| {
        let free = EstimateInput { mount: None, corners: None, method: Method::Ml, ..input.clone() };
        match estimate(&free) {
            Ok(e) => {
                let d = given.inverse().compose(&e.z);
                MountCheck {
                    given: ReportPose::from(&given.to_isometry()),
                    estimated: Some(ReportPose::from(&e.z.to_isometry())),
                    rotation_deg: Some(crate::transform::rotation_log(&d.rot).norm().to_degrees()),
                    translation_mm: Some(1e3 * (e.z.t - given.t).norm()),
                    note: None,
                }
            }
            Err(e) => MountCheck {
                given: ReportPose::from(&given.to_isometry()),
                estimated: None,
                rotation_deg: None,
                translation_mm: None,
                note: Some(format!("no free estimate: {e}")),
            },
        }
    });
    let (x_to, z_to) = match plan.setup {
        Setup::EyeInHand => ("gripper", "base"),
        Setup::EyeToHand => ("base", "gripper"),
    };
    // The file: inverse(X) as CAM_from_(gripper|base), with its standard deviations, and Z.
    let mut file = loaded.unwrap_or_else(|| transforms_only_file(used.len()));
    if let (Some(fit), true) = (&est.corner_fit, plan.intrinsics) {
        if let Some(entry) = file.cameras.iter_mut().find(|c| c.name == camera_name) {
            *entry = crate::calibfile::CameraEntry::new(&camera_name, &fit.camera, None, None);
        }
    }
    let std = est.x_inverse_std.as_ref().map(HandEyeStd::from6);
    let board_std = est.z_std.as_ref().map(HandEyeStd::from6);
    let entry_std = std.as_ref().map(|s| TransformStd { rotation_rad: s.rotation_rad, translation_m: s.translation_m });
    let z_entry_std = if known_mount {
        None
    } else {
        board_std.as_ref().map(|s| TransformStd { rotation_rad: s.rotation_rad, translation_m: s.translation_m })
    };
    let mut new_entries = vec![TransformEntry::new(&camera_name, x_to, &x.inverse().to_isometry(), entry_std)];
    if !(known_mount && plan.mount == Some(MountSource::Calibration)) {
        new_entries.push(TransformEntry::new(z_to, "board", &z.to_isometry(), z_entry_std));
    }
    for e in new_entries {
        file.transforms.retain(|t| !((t.to == e.to && t.from == e.from) || (t.to == e.from && t.from == e.to)));
        file.transforms.push(e);
    }
    let pose = |t: &Transform| Some(ReportPose::from(&t.to_isometry()));
    let eye_in_hand = plan.setup == Setup::EyeInHand;
    let report = HandEyeReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        setup: match (plan.setup, known_mount) {
            (_, true) => "known-mount",
            (Setup::EyeInHand, _) => "eye-in-hand",
            (Setup::EyeToHand, _) => "eye-to-hand",
        }
        .to_string(),
        method: plan.method.name().to_string(),
        start: est.start.clone(),
        input: match plan.source {
            HandEyeSource::Images { .. } => "images",
            HandEyeSource::TargetPoses(_) => "target-poses",
            HandEyeSource::Corners(_) => "corners",
        }
        .to_string(),
        camera: camera_name,
        gripper_from_cam: if eye_in_hand { pose(&x) } else { None },
        base_from_cam: if eye_in_hand { None } else { pose(&x) },
        base_from_board: if eye_in_hand { pose(&z) } else { None },
        gripper_from_board: if eye_in_hand { None } else { pose(&z) },
        std,
        board_std,
        closed_forms: est
            .closed_forms
            .iter()
            .map(|(m, r)| (m.name().to_string(), r.as_ref().ok().and_then(&pose)))
            .collect(),
        certificate: CertificateReport::new(est.certificate.as_ref(), plan.method, known_mount),
        pose_noise: PoseNoiseReport {
            rotation_deg: est.pose_fit.noise.rotation_rad.to_degrees(),
            translation_mm: 1e3 * est.pose_fit.noise.translation_m,
        },
        robot_noise: plan.robot_noise.map(|n| PoseNoiseReport {
            rotation_deg: n.rotation_rad.to_degrees(),
            translation_mm: 1e3 * n.translation_m,
        }),
        rms_px,
        mount_check,
        views: report_views,
        warnings,
    };
    Ok(HandEyeOutcome { report, file, scene })
}
