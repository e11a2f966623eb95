//! The calibration pipeline as a library: what the `rigcal` commands do between parsing their flags and printing.
//!
//! - [`inputs`]: image inputs (folders, files, `*` patterns), frame ids of a rig's images, output folders.
//! - [`detections`]: the lenient reader of detection JSON files (`rigcal detect --json`, `bench/opencv_detect.py`).
//! - [`mono`]: one camera from images, a detection JSON or corner files ([`mono::MonoPlan`] -> [`mono::run`]),
//!   with its report and calibration file ([`mono::MonoOutcome::write`]).
//! - [`rig`]: a rig of cameras from folders of images ([`rig::RigPlan`] -> [`rig::run`]), every pair rectified
//!   with its epipolar errors, the rig report ([`rig::RigReport`]) and the rig calibration file.
//! - [`files`]: calibration files made from calibrations (the file format itself is [`crate::calibfile`]).
//! - [`rectify`]: rectified images of a pair of a calibration file's cameras ([`rectify::RectifyPlan`]).
//! - [`project`]: projection and unprojection of listed points and pixels (`rigcal project`, `rigcal unproject`).
//! - [`convert`]: calibration files to and from other tools' formats (`rigcal convert`; OCamCalib so far).
//! - [`culprits`]: the views of a calibration ranked by influence (leave-one-out) and by residual.
//! - [`validate`]: a calibration judged on held-out images, the cameras fixed (`rigcal validate`).
//! - [`diff`]: the projection difference of two calibrations of one camera (`rigcal diff`).
//! - [`view`]: a virtual view through a camera, its tiled map measured against the exact and the dense maps, images
//!   seen through it (`rigcal view`).
//! - [`synth`]: inputs of the renderer (transform lists, the default camera of a model and size).
//! - [`handeye`]: hand-eye extrinsics from images, robot poses ([`robot_poses`]) and a calibration file
//!   ([`handeye::HandEyePlan`] -> [`handeye::run`]), the report and the file with the named transforms.
//!
//! Every function returns the library's typed [`crate::Error`]; outputs are written atomically, the report
//! before the calibration file, so that an error leaves no partial output.
//!
//! ```no_run
//! # fn main() -> rigcal::Result<()> {
//! use rigcal::board::Board;
//! use rigcal::camera::ModelKind;
//! use rigcal::detect::DetectOptions;
//! use rigcal::pipeline::mono::{self, MonoPlan, MonoSource};
//! let board = Board::new("9x6".parse()?, 0.03)?;
//! let source = MonoSource::Images { inputs: vec!["calib_sets/default".into()], board, detect: DetectOptions::precise() };
//! let outcome = mono::run(&MonoPlan::new(source, ModelKind::PinholeRadtan5))?;
//! outcome.write("camera.yaml".as_ref(), Some("report.json".as_ref()))?;
//! println!("RMS {:.4} px", outcome.calibration.rms_px);
//! # Ok(())
//! # }
//! ```

pub mod convert;
pub mod culprits;
pub mod detections;
pub mod diff;
pub mod files;
pub mod handeye;
pub mod inputs;
pub mod mono;
pub mod project;
pub mod rectify;
pub mod refit;
pub mod rig;
pub mod robot_poses;
pub mod synth;
pub mod validate;
pub mod view;

use std::path::Path;

use serde::Serialize;

use crate::calibfile::CalibrationFile;
use crate::error::{Error, Result};

/// Writes a JSON report (when `report` is given) and then the calibration file, each atomically: the file is
/// only written once its report is, and a failed check of the file leaves neither.
pub fn write_outputs<R: Serialize>(file: &CalibrationFile, out: &Path, report: Option<(&Path, &R)>) -> Result<()> {
    file.validate().map_err(|e| match e {
        Error::CalibFile { path: None, source } => source.in_file(out),
        other => other,
    })?;
    if let Some((path, report)) = report {
        write_json(path, report)?;
    }
    file.save(out)
}

/// The camera `name` of a calibration file read from `path`, or the file's only camera when no name is given;
/// errors name the file.
pub fn file_camera(file: &CalibrationFile, path: &Path, name: Option<&str>) -> Result<(String, crate::camera::Camera)> {
    let name = match name {
        Some(n) => n.to_string(),
        None => match file.cameras.as_slice() {
            [only] => only.name.clone(),
            cams => {
                return Err(Error::InvalidArgument(format!(
                    "{}: {} cameras ({}); name one with --camera",
                    path.display(),
                    cams.len(),
                    cams.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
                )))
            }
        },
    };
    let camera = file.camera(&name).map_err(|e| match e {
        Error::CalibFile { path: None, source } => source.in_file(path),
        other => other,
    })?;
    Ok((name, camera))
}

/// Writes a JSON report, atomically, streamed to the file (never held whole in memory).
pub fn write_json<R: Serialize>(path: &Path, report: &R) -> Result<()> {
    crate::fsutil::write_atomic_with(path, |w| serde_json::to_writer_pretty(w, report).map_err(std::io::Error::other))
}
