//! `rigcal handeye`: hand-eye extrinsics from images of a board, the robot's poses and a calibration file.
//!
//! The images (sorted by file name) and the robot poses (one per image, in the same order: a row-major 4x4
//! `base_from_gripper` per line, [`super::robot_poses`]) must be as many. Each image's board pose is fitted with
//! the file's camera fixed; images without a board are left out with their pose. The closed form
//! ([`crate::calib::handeye::closed_form`]) starts the maximum-likelihood refinement on the corners
//! ([`crate::calib::handeye::refine`]) unless `method` is the closed form alone. The output file is the input
//! calibration file with two named transforms added (or replaced): eye-in-hand `CAM_from_gripper` and
//! `base_from_board`, eye-to-hand `CAM_from_base` and `gripper_from_board` (`CAM` the camera's name).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::rig::ReportPose;
use crate::board::Board;
use crate::calib::handeye::{closed_form, refine, HandEyeView, Setup};
use crate::calib::observation;
use crate::calib::{calibrate, views_from_detections, CalibOptions, FixedParam};
use crate::calibfile::{CalibrationFile, TransformEntry, TransformStd};
use crate::detect::{detect_files, DetectOptions};
use crate::error::{Error, Result};
use crate::transform::Transform;

/// A chain RMS above this (pixels) and [`MISFIT_FACTOR`] times the median RMS with free board poses gives a
/// warning that the poses may not match the images.
pub const MISFIT_PX: f64 = 5.0;
/// See [`MISFIT_PX`].
pub const MISFIT_FACTOR: f64 = 20.0;

/// How the transforms are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Park and Martin's closed form, then maximum likelihood on every corner (the default).
    Ml,
    /// Park and Martin's closed form alone.
    Park,
}

impl Method {
    /// Its name in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ml => "ml",
            Method::Park => "park",
        }
    }
}

/// A hand-eye calibration to run.
#[derive(Clone, Debug)]
pub struct HandEyePlan {
    /// Where the camera and the board are.
    pub setup: Setup,
    /// The robot poses file.
    pub robot_poses: PathBuf,
    /// Image files or folders.
    pub images: Vec<PathBuf>,
    /// The calibration file with the camera.
    pub calibration: PathBuf,
    /// The camera's name in it (default: its first camera).
    pub camera: Option<String>,
    /// The board.
    pub board: Board,
    /// Detector settings.
    pub detect: DetectOptions,
    /// The estimate.
    pub method: Method,
    /// The poses file holds `gripper_from_base` (the inverse of what it should hold).
    pub invert_poses: bool,
}

/// One image in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeReportView {
    /// The image.
    pub file: String,
    /// Whether its board was found and it took part.
    pub used: bool,
    /// RMS of its corners through the hand-eye chain (with the board and the transforms fixed), pixels.
    pub rms_px: Option<f64>,
    /// RMS of its corners with its own board pose (the camera's calibration alone), pixels.
    pub own_pose_rms_px: Option<f64>,
}

/// The standard deviations of a transform.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeStd {
    /// Rotation about the camera's axes, radians.
    pub rotation_rad: [f64; 3],
    /// Translation, metres.
    pub translation_m: [f64; 3],
}

/// The report (`handeye.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HandEyeReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// `eye-in-hand` or `eye-to-hand`.
    pub setup: String,
    /// `ml` or `park`.
    pub method: String,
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
    /// Standard deviations of `cam_from_gripper` (eye-in-hand) or `cam_from_base` (eye-to-hand), from the
    /// corners (null for the closed form alone).
    pub std: Option<HandEyeStd>,
    /// The closed form's camera transform (`gripper_from_cam` or `base_from_cam`).
    pub closed_form: ReportPose,
    /// The certified solution's certificate: not computed by this version (no SDP solver yet).
    pub certificate: Option<String>,
    /// RMS of every corner through the hand-eye chain, pixels.
    pub rms_px: f64,
    /// Per image.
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
}

impl HandEyeOutcome {
    /// Writes the report (when given) and then the file, each atomically.
    pub fn write(&self, out: &std::path::Path, report: Option<&std::path::Path>) -> Result<()> {
        super::write_outputs(&self.file, out, report.map(|p| (p, &self.report)))
    }
}

/// RMS of a list of optional residuals, pixels.
fn rms(res: &[Option<nalgebra::Vector2<f64>>]) -> Option<f64> {
    let v: Vec<f64> = res.iter().flatten().map(|r| r.norm_squared()).collect();
    (!v.is_empty() && v.len() == res.len()).then(|| (v.iter().sum::<f64>() / v.len() as f64).sqrt())
}

/// Runs a hand-eye calibration (see the module documentation).
pub fn run(plan: &HandEyePlan) -> Result<HandEyeOutcome> {
    let mut file = CalibrationFile::load(&plan.calibration)?;
    let name = plan.camera.clone().unwrap_or_else(|| file.cameras.first().map(|c| c.name.clone()).unwrap_or_default());
    let camera = file.camera(&name)?;
    let mut robot = super::robot_poses::read_matrix_rows(&plan.robot_poses)?;
    if plan.invert_poses {
        robot = robot.iter().map(Transform::inverse).collect();
    }
    let report = detect_files(&plan.images, plan.board.size(), &plan.detect, &|_| {})?;
    if report.images.len() != robot.len() {
        return Err(Error::InvalidArgument(format!(
            "{}: {} robot poses for {} images (one pose per image, in the images' order)",
            plan.robot_poses.display(),
            robot.len(),
            report.images.len()
        )));
    }
    let detected = views_from_detections(&report, &plan.board)?;
    if (detected.width, detected.height) != (camera.width, camera.height) {
        return Err(Error::InvalidArgument(format!(
            "the images are {}x{} but camera {name} of {} is {}x{}",
            detected.width,
            detected.height,
            plan.calibration.display(),
            camera.width,
            camera.height
        )));
    }
    // Each view's board pose with the camera fixed.
    let mut opts = CalibOptions::new(camera.model, camera.width, camera.height);
    opts.initial = Some(camera.params.clone());
    opts.fixed = camera.model.param_names().iter().map(|n| FixedParam::at(n, camera.param(n).unwrap_or(0.0))).collect();
    opts.drop_outlier_views = false;
    let posed = calibrate(&detected.views, &opts)?;
    let index_of = |f: &str| report.images.iter().position(|i| i.file == f);
    let mut grippers = Vec::new();
    let mut boards = Vec::new();
    let mut used = Vec::new();
    for (v, r) in detected.views.iter().zip(&posed.views) {
        let (Some(k), Some(pose)) = (index_of(&v.name), r.cam_from_board.as_ref()) else { continue };
        grippers.push(robot[k]);
        boards.push(Transform::from_isometry(pose));
        used.push((v, r.rms_px));
    }
    let (cx, cz) = closed_form(plan.setup, crate::calib::handeye::ClosedForm::Park, &grippers, &boards)?;
    let views: Vec<HandEyeView> = used
        .iter()
        .zip(&grippers)
        .map(|((v, _), g)| HandEyeView { base_from_gripper: *g, object: &v.object, image: &v.image })
        .collect();
    let mut warnings = Vec::new();
    let (x, z, std) = match plan.method {
        Method::Park => (cx, cz, None),
        Method::Ml => {
            let r = refine(plan.setup, &camera, &views, &cx, &cz, crate::calib::DEFAULT_MAX_ITERATIONS)?;
            if !r.converged {
                warnings.push("the hand-eye refinement did not converge".to_string());
            }
            let s = r.x_inverse_std;
            (r.x, r.z, Some(HandEyeStd { rotation_rad: [s[0], s[1], s[2]], translation_m: [s[3], s[4], s[5]] }))
        }
    };
    // Residuals through the chain: cam_from_board = inverse(X) inverse(M) Z.
    let mut all = Vec::new();
    let mut report_views: Vec<HandEyeReportView> = Vec::new();
    for (((v, own), g), hv) in used.iter().zip(&grippers).zip(&views) {
        let cam_from_board = x.inverse().compose(&plan.setup.motion(g).inverse()).compose(&z);
        let res = observation::residuals(camera.model.model(), &camera.params, &cam_from_board, hv.object, hv.image);
        all.extend(res.iter().cloned());
        report_views.push(HandEyeReportView {
            file: v.name.clone(),
            used: true,
            rms_px: rms(&res),
            own_pose_rms_px: *own,
        });
    }
    for (file, _) in &detected.missing {
        report_views.push(HandEyeReportView { file: file.clone(), used: false, rms_px: None, own_pose_rms_px: None });
    }
    let rms_px = rms(&all).unwrap_or(f64::NAN);
    let own: Vec<f64> = used.iter().filter_map(|(_, r)| *r).collect();
    if let Some(m) = crate::stats::median(&own) {
        // Robot poses carry errors (about a pixel at the board on kuka_2, against 0.08 px with free board poses);
        // poses in the wrong order or direction give tens of pixels.
        if rms_px > MISFIT_PX && rms_px > MISFIT_FACTOR * m {
            warnings.push(format!(
                "the corners fit the hand-eye chain with {rms_px:.2} px RMS against {m:.2} px with free board poses: \
                 check that the poses match the images in order and are base_from_gripper (--invert-poses)"
            ));
        }
    }
    let (x_to, z_to) = match plan.setup {
        Setup::EyeInHand => ("gripper", "base"),
        Setup::EyeToHand => ("base", "gripper"),
    };
    // The file: inverse(X) as CAM_from_(gripper|base), with its standard deviations, and Z.
    let entry_std = std.as_ref().map(|s| TransformStd { rotation_rad: s.rotation_rad, translation_m: s.translation_m });
    let new_entries = [
        TransformEntry::new(&name, x_to, &x.inverse().to_isometry(), entry_std),
        TransformEntry::new(z_to, "board", &z.to_isometry(), None),
    ];
    for e in new_entries {
        file.transforms.retain(|t| !((t.to == e.to && t.from == e.from) || (t.to == e.from && t.from == e.to)));
        file.transforms.push(e);
    }
    let pose = |t: &Transform| Some(ReportPose::from(&t.to_isometry()));
    let eye_in_hand = plan.setup == Setup::EyeInHand;
    let report = HandEyeReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        setup: if eye_in_hand { "eye-in-hand" } else { "eye-to-hand" }.to_string(),
        method: plan.method.name().to_string(),
        camera: name,
        gripper_from_cam: if eye_in_hand { pose(&x) } else { None },
        base_from_cam: if eye_in_hand { None } else { pose(&x) },
        base_from_board: if eye_in_hand { pose(&z) } else { None },
        gripper_from_board: if eye_in_hand { None } else { pose(&z) },
        std,
        closed_form: ReportPose::from(&cx.to_isometry()),
        certificate: None,
        rms_px,
        views: report_views,
        warnings,
    };
    Ok(HandEyeOutcome { report, file })
}
