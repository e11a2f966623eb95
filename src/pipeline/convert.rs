//! `rigcal convert`: calibration files to and from the formats users already have (`docs/formats.md`; the
//! readers and writers are [`crate::formats`]). A camera of a model the target format does not hold exactly is
//! converted by fitting the format's nearest model to it over the field of view its image sees
//! ([`crate::camera::fit_model`]), and the fit's residual is reported: a converted file never projects
//! differently without saying by how much.

use std::path::PathBuf;

use nalgebra::Isometry3;

use crate::calibfile::CalibrationFile;
use crate::camera::{fit_model, Camera, ModelKind};
use crate::error::{Error, Result};
use crate::formats::{self, FormatCamera};
use crate::fsutil::write_atomic;

pub use crate::formats::Format;

/// What to convert.
#[derive(Clone, Debug)]
pub enum ConvertPlan {
    /// A rigcal calibration file's camera (or cameras) to another format.
    To {
        /// The rigcal file.
        input: PathBuf,
        /// The camera (`None`: every camera of the file, when the format holds that many).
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
        /// The camera's name in the rigcal file, for a format whose files hold one unnamed camera (`None`: the
        /// file's name where it has one, else `cam0`).
        camera: Option<String>,
        /// The cameras' image size, for a format whose files hold none (`colmap-rig`).
        size: Option<(u32, u32)>,
        /// The rigcal file to write.
        output: PathBuf,
    },
}

/// What [`convert`] did.
#[derive(Clone, Debug)]
pub struct Converted {
    /// The cameras written, by name.
    pub cameras: Vec<(String, Camera)>,
    /// The first camera written (kept for callers of one camera).
    pub camera: Camera,
    /// For cameras refitted to a model of the target format: the fit's figures, one per refitted camera.
    pub refits: Vec<Refit>,
    /// The first refit (kept for callers of one camera).
    pub refit: Option<Refit>,
    /// Things worth knowing.
    pub notes: Vec<String>,
}

/// A camera refitted to another model.
#[derive(Clone, Debug)]
pub struct Refit {
    /// The camera's name.
    pub camera: String,
    /// The source model.
    pub from: &'static str,
    /// The model fitted.
    pub to: &'static str,
    /// RMS pixel difference over the samples.
    pub rms_px: f64,
    /// Largest pixel difference over the samples.
    pub max_px: f64,
    /// The half-angle fitted over, degrees.
    pub fov_half_deg: f64,
}

/// A refit whose largest pixel difference exceeds this gets a note saying the format cannot describe the lens well.
pub const POOR_FIT_PX: f64 = 1.0;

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

/// The camera as `format` holds it: itself when the format holds its model exactly, else the format's nearest
/// model fitted over the rays its image sees (the widest a little inside: the edge of a lens's domain is no place
/// to fit; below 90 degrees for a pinhole target), with the fit's figures.
fn as_format(
    format: Format,
    name: &str,
    cam: &Camera,
    input: &std::path::Path,
    notes: &mut Vec<String>,
) -> Result<(Camera, Option<Refit>)> {
    if format.exact_model(cam.model).is_some() {
        return Ok((cam.clone(), None));
    }
    let widest = widest_ray_deg(cam);
    let target = format.fit_target(widest >= 89.0);
    let fov = if target.name().starts_with("pinhole") { widest.min(85.0) } else { widest.min(179.0) };
    if widest > fov + 0.05 {
        notes.push(format!(
            "camera {name}: its image sees rays {widest:.1} degrees from the axis; the {target} fitted for {} covers \
             {fov:.1} degrees (rays beyond are not imaged alike)",
            format.name()
        ));
    }
    let fit = fit_model(cam, target, fov).map_err(|e| {
        Error::InvalidArgument(format!(
            "{}: camera {name} ({}) cannot be fitted with {}'s model {target}: {e}",
            input.display(),
            cam.model.name(),
            format.name()
        ))
    })?;
    if fit.max_px > POOR_FIT_PX {
        notes.push(format!(
            "camera {name}: the {target} fitted for {} differs from the {} camera by up to {:.2} px (RMS {:.2} px) \
             over {fov:.1} degrees: this format cannot describe this lens well",
            format.name(),
            cam.model.name(),
            fit.max_px,
            fit.rms_px
        ));
    }
    let refit = Refit {
        camera: name.to_string(),
        from: cam.model.name(),
        to: target.name(),
        rms_px: fit.rms_px,
        max_px: fit.max_px,
        fov_half_deg: fov,
    };
    Ok((fit.camera, Some(refit)))
}

/// Runs the plan; every file is written atomically.
pub fn convert(plan: &ConvertPlan) -> Result<Converted> {
    match plan {
        ConvertPlan::To { input, camera, format, output } => {
            let file = CalibrationFile::load(input)?;
            let names: Vec<String> = match camera {
                Some(n) => {
                    file.entry(n).map_err(|e| in_file(e, input))?;
                    vec![n.clone()]
                }
                None => file.cameras.iter().map(|c| c.name.clone()).collect(),
            };
            if names.len() > format.max_cameras() {
                return Err(Error::InvalidArgument(format!(
                    "{}: {} cameras ({}); a {} file holds {}: name one with --camera",
                    input.display(),
                    names.len(),
                    names.join(", "),
                    format.name(),
                    if format.max_cameras() == 1 {
                        "one".to_string()
                    } else {
                        format!("up to {}", format.max_cameras())
                    }
                )));
            }
            let mut cams = Vec::new();
            let mut refits = Vec::new();
            let mut notes = Vec::new();
            for n in &names {
                let cam = file.camera(n).map_err(|e| in_file(e, input))?;
                let (cam, refit) = as_format(*format, n, &cam, input, &mut notes)?;
                let widest = widest_ray_deg(&cam);
                let folds = matches!(
                    format,
                    Format::Opencv | Format::OpencvXml | Format::Ros | Format::Colmap | Format::ColmapRig
                );
                if folds && cam.model == ModelKind::KannalaBrandt && widest >= 90.0 {
                    notes.push(format!(
                        "camera {n}: its image sees rays {widest:.1} degrees from the axis; the file holds the \
                         fisheye model exactly, but OpenCV's cv::fisheye::projectPoints (and COLMAP's \
                         OPENCV_FISHEYE) take the angle as atan(r / z), so points at or beyond 90 degrees project \
                         folded; maps built from pixels (undistortion) are not affected"
                    ));
                }
                refits.extend(refit);
                if let Some(h) = &file.entry(n)?.housing {
                    let kind = match h {
                        crate::camera::housing::HousingEntry::Flat { .. } => "flat",
                        crate::camera::housing::HousingEntry::Dome { .. } => "dome",
                    };
                    notes.push(format!(
                        "camera {n} looks through a {kind} port (its file's housing): the {} file holds the \
                         camera as calibrated in air, without the port, so it does not project points in water",
                        format.name()
                    ));
                }
                let pose = file.entry(n)?.cam_from_rig.as_ref().map(|p| p.to_isometry());
                cams.push(FormatCamera { name: n.clone(), camera: cam, cam_from_rig: pose });
            }
            if matches!(format, Format::Opencv | Format::OpencvXml | Format::Kalibr | Format::ColmapRig)
                && cams.len() > 1
            {
                if let Some(p) = cams[0].cam_from_rig.filter(|p| !is_identity(p)) {
                    notes.push(format!(
                        "{}'s cam_from_rig is not the identity ({:.3e} m, {:.3e} rad): a {} file keeps only the \
                         poses between the cameras, and reads back with {} as the rig frame",
                        cams[0].name,
                        p.translation.vector.norm(),
                        p.rotation.angle(),
                        format.name(),
                        cams[0].name
                    ));
                }
            }
            let keeps_poses = match format {
                Format::Kalibr | Format::Mrcal | Format::ColmapRig => true,
                Format::Opencv | Format::OpencvXml => cams.len() == 2,
                Format::Ros | Format::Colmap | Format::Ocamcalib => false,
            };
            let posed: Vec<&str> = cams
                .iter()
                .filter(|c| c.cam_from_rig.is_some_and(|p| !is_identity(&p)))
                .map(|c| c.name.as_str())
                .collect();
            if !keeps_poses && !posed.is_empty() {
                notes.push(format!(
                    "a {} file of {} camera(s) holds no pose: cam_from_rig of {} not written",
                    format.name(),
                    cams.len(),
                    posed.join(", ")
                ));
            }
            let rect = match cams.as_slice() {
                [a, b] => file.rectification.iter().find(|r| r.cam0 == a.name && r.cam1 == b.name),
                [a] => file.rectification.iter().find(|r| r.cam0 == a.name || r.cam1 == a.name),
                _ => None,
            };
            let text = formats::write_text(*format, &cams, rect).map_err(|e| e.in_file(output, format.name()))?;
            write_atomic(output, text.as_bytes())?;
            let cameras: Vec<(String, Camera)> = cams.into_iter().map(|c| (c.name, c.camera)).collect();
            Ok(Converted { camera: cameras[0].1.clone(), cameras, refit: refits.first().cloned(), refits, notes })
        }
        ConvertPlan::From { input, format, camera, size, output } => {
            let imported = formats::read_sized(*format, input, camera.as_deref(), *size)?;
            if camera.is_some() && imported.cameras.len() > 1 {
                return Err(Error::InvalidArgument(format!(
                    "{}: --camera names the camera of a one-camera file; this one has {}",
                    input.display(),
                    imported.cameras.len()
                )));
            }
            let out = imported.calibration_file();
            super::write_outputs::<()>(&out, output, None)?;
            let cameras: Vec<(String, Camera)> =
                imported.cameras.iter().map(|c| (c.name.clone(), c.camera.clone())).collect();
            Ok(Converted {
                camera: cameras[0].1.clone(),
                cameras,
                refit: None,
                refits: Vec::new(),
                notes: imported.notes.iter().map(|n| format!("{}: {n}", input.display())).collect(),
            })
        }
    }
}

fn is_identity(p: &Isometry3<f64>) -> bool {
    p.translation.vector.norm() < 1e-12 && p.rotation.angle() < 1e-12
}

/// A calibration file's error, naming the file.
fn in_file(e: Error, path: &std::path::Path) -> Error {
    match e {
        Error::CalibFile { path: None, source } => source.in_file(path),
        other => other,
    }
}
