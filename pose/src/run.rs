//! Running an estimator over image files with a calibration file, and the report `poses.json`.
//!
//! `{"images": [{"file", "found", "cam_from_target": {"R", "t"}, "ms", "warnings"}]}` (`docs/pose.md`): one entry
//! per image in the order given, `cam_from_target` (`docs/conventions.md`: rows of `R`, `t` in metres) only when
//! found, `ms` the estimate's time without the image's decoding. The report is written through a temporary
//! file and a rename ([`rigcal::fsutil::write_atomic`]).

use std::path::{Path, PathBuf};

use rigcal::calibfile::CalibrationFile;
use rigcal::camera::Camera;
use rigcal::imageio::{collect_image_files, load_grey};
use rigcal::transform::RigidFile;
use serde::{Deserialize, Serialize};

use crate::error::{PoseError, Result};
use crate::target::{load_target, Target};
use crate::two_circles::{estimate, TwoCirclesOptions};

/// One image's entry of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImagePose {
    /// The image file, as given or found in a folder.
    pub file: String,
    /// Whether the target was found.
    pub found: bool,
    /// The target's pose, when found.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cam_from_target: Option<RigidFile>,
    /// Time of the estimate, milliseconds (without decoding the image).
    pub ms: f64,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

/// The report, `poses.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseReport {
    /// One entry per image.
    pub images: Vec<ImagePose>,
}

/// What to run: a calibration file and one of its cameras, a target file, images (files or folders).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseJob {
    /// The calibration file (`rigcal calibrate`'s).
    pub calib: PathBuf,
    /// The camera's name in it; `None` for a file with one camera.
    pub camera: Option<String>,
    /// The target file.
    pub target: PathBuf,
    /// Image files or folders of them.
    pub images: Vec<PathBuf>,
}

/// The camera of a calibration file: the one named, or the only one; a non-central model is refused (the
/// estimators intersect rays through one centre).
pub fn load_camera(calib: &Path, name: Option<&str>) -> Result<(Camera, String)> {
    let file = CalibrationFile::load(calib)?;
    let name = match name {
        Some(n) => n.to_string(),
        None if file.cameras.len() == 1 => file.cameras[0].name.clone(),
        None => {
            let names: Vec<&str> = file.cameras.iter().map(|c| c.name.as_str()).collect();
            return Err(PoseError::CameraChoice {
                path: calib.to_path_buf(),
                message: format!("{} cameras ({}): say which with --camera", names.len(), names.join(", ")),
            });
        }
    };
    let camera = file.camera(&name)?;
    if !camera.is_central() {
        return Err(PoseError::NonCentral { path: calib.to_path_buf(), camera: name });
    }
    Ok((camera, name))
}

/// Runs the job's target's estimator on every image; `kind` is the estimator asked for (`coded-target`,
/// `two-circles`, `led-ring`), which the target file's `type` must be. Errors: the calibration or target file (or a target of
/// another type), an image that cannot be read, an image whose size is not the camera's (naming both files). A
/// target not seen is no error.
pub fn run(job: &PoseJob, kind: &str) -> Result<PoseReport> {
    let (camera, name) = load_camera(&job.calib, job.camera.as_deref())?;
    let target = load_target(&job.target)?;
    let file_kind = target.kind();
    if file_kind != kind {
        return Err(PoseError::Target {
            path: job.target.clone(),
            message: format!("a {file_kind} target, but the {kind} estimator was asked for"),
        });
    }
    let files = collect_image_files(&job.images)?;
    let mut images = Vec::with_capacity(files.len());
    for file in files {
        let img = load_grey(&file)?;
        if img.width != camera.width as usize || img.height != camera.height as usize {
            return Err(PoseError::ImageSize {
                image: file,
                width: img.width,
                height: img.height,
                calib: job.calib.clone(),
                camera: name,
                calib_width: camera.width,
                calib_height: camera.height,
            });
        }
        let (found, pose, ms, warnings) = match &target {
            Target::TwoCircles(t) => {
                let e = estimate(&camera, &img, t, &TwoCirclesOptions::default());
                (e.found, e.cam_from_target, e.ms, e.warnings)
            }
            Target::LedRing(t) => {
                // The paper's colour scores when the file has colour, the grey image for both otherwise.
                let planes = rigcal::imageio::load_rgb_planes(&file)?;
                let opts = crate::led_ring::LedRingOptions::default();
                let e = if crate::led_ring::is_grey(&planes) {
                    crate::led_ring::estimate(&camera, &img, None, t, &opts)
                } else {
                    let (cyan, red) = crate::led_ring::colour_scores(&planes);
                    crate::led_ring::estimate(&camera, &cyan, Some(&red), t, &opts)
                };
                (e.found, e.cam_from_target, e.ms, e.warnings)
            }
            Target::CodedTarget(t) => {
                let opts = crate::coded_target::CodedTargetOptions::default();
                let e = crate::coded_target::estimate(&camera, &img, t, &opts);
                (e.found, e.cam_from_target, e.ms, e.warnings)
            }
        };
        let entry = ImagePose {
            file: file.display().to_string(),
            found,
            cam_from_target: pose.as_ref().map(RigidFile::from),
            ms,
            warnings,
        };
        images.push(entry);
    }
    Ok(PoseReport { images })
}

/// Writes the report (`poses.json`, `lines.json`) as JSON through a temporary file and a rename.
pub fn write_report<T: Serialize>(path: &Path, report: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(report)?;
    text.push('\n');
    rigcal::fsutil::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// One image's entry of `lines.json` (`rigcal pose cable`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageLine {
    /// The image file.
    pub file: String,
    /// Whether the cable was found.
    pub found: bool,
    /// Its centre line on the floor, camera frame (`crate::cable`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_in_cam: Option<crate::cable::Line3>,
    /// The paper's theta: the line's angle from the camera's x axis, radians.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_rad: Option<f64>,
    /// The line's perpendicular offset from the camera's nadir, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intercept_m: Option<f64>,
    /// Time of the estimate, milliseconds (without decoding the image).
    pub ms: f64,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

/// The report of `rigcal pose cable`, `lines.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineReport {
    /// One entry per image.
    pub images: Vec<ImageLine>,
}

/// Seed 000's cable tracking over image files: the camera of `calib` (or the one named), the floor `height`
/// metres below it. Errors as [`run`] (the calibration file, an unreadable image, an image of another size).
pub fn run_cable(calib: &Path, camera: Option<&str>, height: f64, images: &[PathBuf]) -> Result<LineReport> {
    let (cam, name) = load_camera(calib, camera)?;
    if !(height.is_finite() && height > 0.0) {
        return Err(PoseError::Target {
            path: calib.to_path_buf(),
            message: format!("--height {height}: not a positive length (metres)"),
        });
    }
    let files = collect_image_files(images)?;
    let mut out = Vec::with_capacity(files.len());
    for file in files {
        let img = load_grey(&file)?;
        if img.width != cam.width as usize || img.height != cam.height as usize {
            return Err(PoseError::ImageSize {
                image: file,
                width: img.width,
                height: img.height,
                calib: calib.to_path_buf(),
                camera: name,
                calib_width: cam.width,
                calib_height: cam.height,
            });
        }
        let e = crate::cable::estimate(&cam, &img, height, &crate::cable::CableOptions::default());
        out.push(ImageLine {
            file: file.display().to_string(),
            found: e.found,
            line_in_cam: e.line_in_cam,
            angle_rad: e.angle_rad,
            intercept_m: e.intercept_m,
            ms: e.ms,
            warnings: e.warnings,
        });
    }
    Ok(LineReport { images: out })
}
