//! Importers and exporters of other tools' calibration files (`docs/formats.md`): one file per format, each
//! converting between the format's text and rigcal's types ([`Camera`], poses `cam_from_rig` as in
//! `docs/conventions.md`). A format holds the camera models it holds exactly; [`Format::exact_model`] says which
//! rigcal model a camera is written as, and a camera of another model must be fitted first (`pipeline::convert`
//! does it with [`crate::camera::fit_model`] and reports the residual): a writer refuses a model it cannot hold
//! exactly ([`FormatError::NotRepresentable`]), so no file silently projects differently.
//!
//! Every reader checks the file's size before reading it ([`MAX_FILE_BYTES`]), and its YAML parser's budgets
//! (serde-saphyr's defaults: aliases, events, nesting) bound a file's memory; errors are [`Error::Format`] naming
//! the file, the format and the field or line.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::calibfile::{CalibrationFile, CameraEntry, Provenance, RectificationEntry};
use crate::camera::{Camera, ModelKind};
use crate::error::{Error, FormatError, Result};

pub mod colmap;
pub mod colmap_rig;
pub mod kalibr;
pub mod mrcal;
pub mod ocamcalib;
pub mod opencv;
mod pyliteral;
pub mod ros;
mod tree;

/// Largest file of another format accepted, bytes (checked before reading).
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Rotation matrices in files are rounded: one farther than this from a rotation (`|R^T R - I|`, max entry) is
/// refused.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// A format of [`read`] and [`write`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenCV FileStorage YAML (`%YAML:1.0`, `!!opencv-matrix`).
    Opencv,
    /// OpenCV FileStorage XML (`<opencv_storage>`).
    OpencvXml,
    /// ROS `sensor_msgs/CameraInfo` YAML (`camera_calibration_parsers`).
    Ros,
    /// Kalibr's camchain YAML.
    Kalibr,
    /// mrcal's `.cameramodel`.
    Mrcal,
    /// COLMAP's `cameras.txt`.
    Colmap,
    /// COLMAP's rig configuration, `rig_config.json` (intrinsics and the poses between a rig's cameras).
    ColmapRig,
    /// OCamCalib's `calib_results.txt`.
    Ocamcalib,
}

/// Every format, in the order of the documentation.
pub const FORMATS: [Format; 8] = [
    Format::Opencv,
    Format::OpencvXml,
    Format::Ros,
    Format::Kalibr,
    Format::Mrcal,
    Format::Colmap,
    Format::ColmapRig,
    Format::Ocamcalib,
];

impl Format {
    /// Its name on the command line and in errors.
    pub fn name(self) -> &'static str {
        match self {
            Format::Opencv => "opencv",
            Format::OpencvXml => "opencv-xml",
            Format::Ros => "ros",
            Format::Kalibr => "kalibr",
            Format::Mrcal => "mrcal",
            Format::Colmap => "colmap",
            Format::ColmapRig => "colmap-rig",
            Format::Ocamcalib => "ocamcalib",
        }
    }

    /// Parses a format name.
    pub fn from_name(name: &str) -> Result<Self> {
        FORMATS.iter().copied().find(|f| f.name() == name).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "unknown format '{name}' (supported: {})",
                FORMATS.iter().map(|f| f.name()).collect::<Vec<_>>().join(", ")
            ))
        })
    }

    /// The most cameras one file holds.
    pub fn max_cameras(self) -> usize {
        match self {
            Format::Opencv | Format::OpencvXml => 2,
            Format::Ros | Format::Mrcal | Format::Ocamcalib => 1,
            Format::Kalibr | Format::Colmap | Format::ColmapRig => usize::MAX,
        }
    }

    /// The model a camera of `model` is written as when the format holds it exactly (the same model, or one that
    /// projects identically: `pinhole-k1k2` as OpenCV's four coefficients with `p1 = p2 = 0`); `None` when the
    /// camera must be fitted to [`Format::fit_target`] first.
    pub fn exact_model(self, model: ModelKind) -> Option<ModelKind> {
        let n = model.name();
        let ok = match self {
            Format::Opencv | Format::OpencvXml => opencv::holds(n),
            Format::Ros => ros::holds(n),
            Format::Kalibr => kalibr::holds(n),
            Format::Mrcal => mrcal::holds(n),
            Format::Colmap | Format::ColmapRig => colmap::holds(n),
            Format::Ocamcalib => n == "scaramuzza",
        };
        ok.then_some(model)
    }

    /// The model a camera of `model` is fitted to when [`Format::exact_model`] is `None`: a wide-angle model where
    /// the format has one and the camera images beyond 90 degrees, else the richest pinhole.
    pub fn fit_target(self, wide: bool) -> ModelKind {
        let name = match (self, wide) {
            (Format::Ocamcalib, _) => "scaramuzza",
            (Format::Opencv | Format::OpencvXml | Format::Ros | Format::Colmap | Format::ColmapRig, true) => {
                "kannala-brandt"
            }
            (Format::Kalibr, true) => "double-sphere",
            (
                Format::Opencv | Format::OpencvXml | Format::Ros | Format::Colmap | Format::ColmapRig | Format::Mrcal,
                _,
            ) => "pinhole-rational8",
            (Format::Kalibr, false) => "pinhole-radtan4",
        };
        // Every name above is a registry row (the tests convert through each).
        ModelKind::from_name(name).unwrap_or(ModelKind::PinholeRational8)
    }
}

/// A camera of a file: its name, the camera, and its pose in the rig when the file has one.
#[derive(Clone, Debug, PartialEq)]
pub struct FormatCamera {
    /// The name (from the file, or given).
    pub name: String,
    /// The camera.
    pub camera: Camera,
    /// `cam_from_rig` (the rig frame is the first camera's unless the format says otherwise).
    pub cam_from_rig: Option<Isometry3<f64>>,
}

/// What a reader found: the cameras, and things worth knowing (fields read but not kept).
#[derive(Clone, Debug, Default)]
pub struct Imported {
    /// The cameras, in the file's order.
    pub cameras: Vec<FormatCamera>,
    /// Notes for the user.
    pub notes: Vec<String>,
}

impl Imported {
    /// A rigcal calibration file of these cameras.
    pub fn calibration_file(&self) -> CalibrationFile {
        let entries =
            self.cameras.iter().map(|c| CameraEntry::new(&c.name, &c.camera, None, c.cam_from_rig.as_ref())).collect();
        CalibrationFile::new(entries, Provenance::now(None, 0, 0, 0.0))
    }
}

/// Reads a file of `format`; `name` names a file's only camera where the format has no names (`None`: `cam0`).
/// (ROS files name their camera: `camera_name` is used when `name` is `None`.)
pub fn read(format: Format, path: &Path, name: Option<&str>) -> Result<Imported> {
    read_sized(format, path, name, None)
}

/// [`read`], with the image size of the cameras for a format whose files hold none (COLMAP's rig configuration;
/// refused for the others, whose files hold their own).
pub fn read_sized(format: Format, path: &Path, name: Option<&str>, size: Option<(u32, u32)>) -> Result<Imported> {
    if size.is_some() && format != Format::ColmapRig {
        return Err(Error::InvalidArgument(format!(
            "{}: a {} file holds its image size; an image size is given only for colmap-rig",
            path.display(),
            format.name()
        )));
    }
    let given = name;
    let name = name.unwrap_or("cam0");
    let text = read_text(path, format.name())?;
    let parsed = match format {
        Format::Opencv => opencv::parse_yaml(&text, name),
        Format::OpencvXml => opencv::parse_xml(&text, name),
        Format::Ros => ros::parse(&text, given),
        Format::Kalibr => kalibr::parse(&text),
        Format::Mrcal => mrcal::parse(&text, name),
        Format::Colmap => colmap::parse(&text, name),
        Format::ColmapRig => colmap_rig::parse(&text, size),
        Format::Ocamcalib => ocamcalib::parse(&text, name),
    };
    parsed.map_err(|e| e.in_file(path, format.name()))
}

/// The text of a file of `format` holding `cameras` (each of a model [`Format::exact_model`] allows; at most
/// [`Format::max_cameras`]), with the rectification of the pair where the format has a place for it.
pub fn write_text(
    format: Format,
    cameras: &[FormatCamera],
    rectification: Option<&RectificationEntry>,
) -> std::result::Result<String, FormatError> {
    if cameras.is_empty() || cameras.len() > format.max_cameras() {
        return Err(FormatError::NotRepresentable(format!(
            "{} camera(s) given; a {} file holds 1{}",
            cameras.len(),
            format.name(),
            match format.max_cameras() {
                1 => String::new(),
                usize::MAX => " or more".into(),
                n => format!(" to {n}"),
            }
        )));
    }
    if let Some(c) = cameras.iter().find(|c| format.exact_model(c.camera.model).is_none()) {
        return Err(FormatError::NotRepresentable(format!(
            "camera {}: a {} file cannot hold model {} exactly (fit it first)",
            c.name,
            format.name(),
            c.camera.model
        )));
    }
    match format {
        Format::Opencv => opencv::yaml_text(cameras, rectification),
        Format::OpencvXml => opencv::xml_text(cameras, rectification),
        Format::Ros => ros::text(&cameras[0], rectification),
        Format::Kalibr => kalibr::text(cameras),
        Format::Mrcal => mrcal::text(&cameras[0]),
        Format::Colmap => colmap::text(cameras),
        Format::ColmapRig => colmap_rig::text(cameras),
        Format::Ocamcalib => ocamcalib::text(&cameras[0].camera),
    }
}

/// Reads a text file of at most [`MAX_FILE_BYTES`] (checked before reading, and again while reading, for a file
/// that grows); errors name the file and the format.
pub fn read_text(path: &Path, format: &'static str) -> Result<String> {
    let bytes = crate::fsutil::read_bounded(path, MAX_FILE_BYTES)?
        .map_err(|bytes| FormatError::TooLarge { bytes, limit: MAX_FILE_BYTES }.in_file(path, format))?;
    String::from_utf8(bytes).map_err(|e| {
        FormatError::Syntax(format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to())).in_file(path, format)
    })
}

/// Parses YAML text into `T` with serde-saphyr's default budgets (aliases, events, depth): a syntax error or a
/// breached budget is [`FormatError::Syntax`] with the parser's line and column.
pub(crate) fn from_yaml<T: serde::de::DeserializeOwned>(text: &str) -> std::result::Result<T, FormatError> {
    serde_saphyr::from_str(text).map_err(|e| FormatError::Syntax(e.to_string()))
}

/// Checks that every number is finite.
pub(crate) fn finite(place: &str, v: &[f64]) -> std::result::Result<(), FormatError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => {
            Err(FormatError::BadValue { place: format!("{place}[{i}]"), reason: format!("{} is not finite", v[i]) })
        }
        None => Ok(()),
    }
}

/// Checks a list's length.
pub(crate) fn sized(place: &str, v: &[f64], n: usize) -> std::result::Result<(), FormatError> {
    if v.len() != n {
        return Err(FormatError::WrongSize {
            place: place.into(),
            expected: format!("{n} numbers"),
            found: v.len().to_string(),
        });
    }
    finite(place, v)
}

/// A rotation and translation as a pose; the rotation must be one within [`ROTATION_TOLERANCE`].
pub(crate) fn pose(
    place: &str,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
) -> std::result::Result<Isometry3<f64>, FormatError> {
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    // Written so that a NaN is refused.
    let ok = err <= ROTATION_TOLERANCE && r.determinant() > 0.0;
    if !ok {
        return Err(FormatError::BadValue {
            place: place.into(),
            reason: format!("not a rotation (|R^T R - I| = {err:.2e}, det {:.6})", r.determinant()),
        });
    }
    let rot = Rotation3::from_matrix_eps(r, 1e-12, 50, Rotation3::identity());
    Ok(Isometry3::from_parts(Translation3::from(*t), UnitQuaternion::from_rotation_matrix(&rot)))
}

/// A camera from a model name and parameters; a refusal of the model ([`Camera::new`]) names the place.
pub(crate) fn camera(
    place: &str,
    model: &str,
    params: Vec<f64>,
    width: u32,
    height: u32,
) -> std::result::Result<Camera, FormatError> {
    let kind = ModelKind::from_name(model)
        .map_err(|e| FormatError::BadValue { place: place.into(), reason: e.to_string() })?;
    if width == 0 || height == 0 {
        return Err(FormatError::BadValue {
            place: place.into(),
            reason: format!("image size {width}x{height} has no pixels"),
        });
    }
    Camera::new(kind, params, width, height)
        .map_err(|e| FormatError::BadValue { place: place.into(), reason: e.to_string() })
}

/// An image size from two numbers that must be positive integers.
pub(crate) fn image_size(place: &str, w: f64, h: f64) -> std::result::Result<(u32, u32), FormatError> {
    let ok = |v: f64| v >= 1.0 && v.fract() == 0.0 && v <= u32::MAX as f64;
    if ok(w) && ok(h) {
        Ok((w as u32, h as u32))
    } else {
        Err(FormatError::BadValue {
            place: place.into(),
            reason: format!("image size {w}x{h} is not two positive integers"),
        })
    }
}

/// `v` as the shortest text that reads back to the same `f64` (Rust's `{:?}` for floats), `-0` as `0`, with a
/// decimal point before any exponent and the exponent signed (`1.0e-5`): YAML 1.1 readers (PyYAML, so ROS's
/// `camera_calibration_parsers`) read `1e-5` as a string.
pub(crate) fn num(v: f64) -> String {
    let s = format!("{:?}", v + 0.0);
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') { m.to_string() } else { format!("{m}.0") };
            let e = if e.starts_with('-') { e.to_string() } else { format!("+{e}") };
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// The rotation and translation of a pose, rows of R.
pub(crate) fn rt(iso: &Isometry3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (iso.rotation.to_rotation_matrix().into_inner(), iso.translation.vector)
}

#[cfg(test)]
mod tests;
