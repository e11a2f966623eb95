//! `rigcal convert`: calibration files to and from the formats users already have. Today: OCamCalib's
//! `calib_results.txt` (the Scaramuzza model; issue 9). A camera of another model is converted by fitting the
//! target model to it over the field of view its image sees ([`crate::camera::fit_model`]), and the fit's
//! residual is reported: a converted file never projects differently without saying by how much.

use std::path::{Path, PathBuf};

use crate::calibfile::{CalibrationFile, CameraEntry, Provenance};
use crate::camera::scaramuzza::{ocamcalib_text, read_ocamcalib};
use crate::camera::{fit_model, Camera, ModelKind};
use crate::error::{Error, Result};
use crate::fsutil::write_atomic;

/// A file format of [`convert`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OCamCalib's `calib_results.txt` (one Scaramuzza camera).
    Ocamcalib,
}

impl Format {
    /// Parses a format name (`ocamcalib`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "ocamcalib" => Ok(Format::Ocamcalib),
            other => Err(Error::InvalidArgument(format!("unknown format '{other}' (supported: ocamcalib)"))),
        }
    }
}

/// What to convert.
#[derive(Clone, Debug)]
pub enum ConvertPlan {
    /// A rigcal calibration file's camera to another format.
    To {
        /// The rigcal file.
        input: PathBuf,
        /// The camera (`None`: the file's only one).
        camera: Option<String>,
        /// The target format.
        format: Format,
        /// The output file.
        output: PathBuf,
    },
    /// A file of another format to a rigcal calibration file.
    From {
        /// The file.
        input: PathBuf,
        /// Its format.
        format: Format,
        /// The camera's name in the rigcal file.
        camera: String,
        /// The rigcal file to write.
        output: PathBuf,
    },
}

/// What [`convert`] did.
#[derive(Clone, Debug)]
pub struct Converted {
    /// The camera written.
    pub camera: Camera,
    /// For a camera refitted to the target's model: its model, and the fit's RMS and largest pixel difference
    /// over the rays of the image, with the widest of those rays (degrees from the axis).
    pub refit: Option<Refit>,
    /// Things worth knowing.
    pub notes: Vec<String>,
}

/// A camera refitted to another model.
#[derive(Clone, Debug)]
pub struct Refit {
    /// The source model.
    pub from: &'static str,
    /// RMS pixel difference over the samples.
    pub rms_px: f64,
    /// Largest pixel difference over the samples.
    pub max_px: f64,
    /// The half-angle fitted over, degrees.
    pub fov_half_deg: f64,
}

/// The widest angle from the axis of the rays through the image's edge (its corners and the middles of its sides),
/// degrees; at most 180.
fn widest_ray_deg(cam: &Camera) -> f64 {
    let (x1, y1) = (cam.width as f64 - 0.5, cam.height as f64 - 0.5);
    let (xm, ym) = (x1 / 2.0 - 0.25, y1 / 2.0 - 0.25);
    [(-0.5, -0.5), (x1, -0.5), (-0.5, y1), (x1, y1), (xm, -0.5), (xm, y1), (-0.5, ym), (x1, ym)]
        .iter()
        .filter_map(|&(x, y)| cam.unproject(&nalgebra::Vector2::new(x, y)))
        .map(|r| (r.direction.z / r.direction.norm()).clamp(-1.0, 1.0).acos().to_degrees())
        .fold(0.0, f64::max)
}

/// Runs the plan; every file is written atomically.
pub fn convert(plan: &ConvertPlan) -> Result<Converted> {
    match plan {
        ConvertPlan::To { input, camera, format: Format::Ocamcalib, output } => {
            let (name, cam) = super::view::load_camera(input, camera.as_deref())?;
            let target = ModelKind::from_name("scaramuzza")?;
            let (cam, refit) = if cam.model == target {
                (cam, None)
            } else {
                // The widest ray the image sees, a little inside: the edge of a lens's domain is no place to fit.
                let fov = widest_ray_deg(&cam).min(179.0);
                let fit = fit_model(&cam, target, fov).map_err(|e| {
                    Error::InvalidArgument(format!(
                        "{}: camera {name} ({}) cannot be fitted with OCamCalib's model: {e}",
                        input.display(),
                        cam.model.name()
                    ))
                })?;
                let refit = Refit { from: cam.model.name(), rms_px: fit.rms_px, max_px: fit.max_px, fov_half_deg: fov };
                (fit.camera, Some(refit))
            };
            let text = ocamcalib_text(&cam).map_err(|e| match e {
                Error::InvalidArgument(m) => Error::InvalidArgument(format!("{}: {m}", output.display())),
                other => other,
            })?;
            write_atomic(output, text.as_bytes())?;
            Ok(Converted { camera: cam, refit, notes: Vec::new() })
        }
        ConvertPlan::From { input, format: Format::Ocamcalib, camera, output } => {
            let file = read_ocamcalib(input)?;
            let mut notes = Vec::new();
            if file.axis_rotation != 0.0 {
                notes.push(format!(
                    "{}: OCamCalib's affine d is not zero: rigcal's camera frame is OCamCalib's turned by {:.4} \
                     degrees about the optical axis",
                    input.display(),
                    file.axis_rotation.to_degrees()
                ));
            }
            let entry = CameraEntry::new(camera, &file.camera, None, None);
            let out = CalibrationFile::new(vec![entry], Provenance::now(None, 0, 0, 0.0));
            write_calibration(&out, output)?;
            Ok(Converted { camera: file.camera, refit: None, notes })
        }
    }
}

fn write_calibration(file: &CalibrationFile, path: &Path) -> Result<()> {
    super::write_outputs::<()>(file, path, None)
}
