//! Rectified images of a pair of a calibration file's cameras (`rigcal rectify`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::calibfile::CalibrationFile;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::imageio::{collect_image_files, load_grey, save_grey_png, GreyImage};
use crate::rectify::{remap_into, stereo_rectify, StereoRectification};

/// A rectification of images to run ([`run`]).
#[derive(Clone, Debug)]
pub struct RectifyPlan {
    /// The rig calibration file.
    pub calibration: PathBuf,
    /// The images: (prefix, file or folder); the prefix is `cam0` or `cam1` (the pair's first or second camera)
    /// or a camera name of the pair.
    pub inputs: Vec<(String, PathBuf)>,
    /// The pair by camera names (default: the file's first rectified pair, else its first two cameras).
    pub pair: Option<[String; 2]>,
    /// Recompute the rectification with this field of view in `[0, 1]` (default: the file's, when it has one).
    pub alpha: Option<f64>,
    /// Grey level of output pixels that see no source pixel.
    pub border: f32,
    /// Output folder; images go to `OUT/CAMERA_NAME/STEM.png`.
    pub out: PathBuf,
}

/// The pair of a file: its camera names, cameras and rectification.
#[derive(Clone, Debug)]
pub struct Pair {
    /// The cameras' names.
    pub names: [String; 2],
    /// The cameras.
    pub cameras: [Camera; 2],
    /// Their rectification.
    pub rectification: StereoRectification,
}

/// The pair `names` of `file` (default: the first rectified pair, else the first two cameras) and its
/// rectification: the file's, or computed from the cameras' `cam_from_rig` when the file has none for the pair
/// or `alpha` is given. `path` names the file in errors.
pub fn pair(file: &CalibrationFile, path: &Path, names: Option<&[String; 2]>, alpha: Option<f64>) -> Result<Pair> {
    let in_file = |e: Error| match e {
        Error::CalibFile { path: None, source } => source.in_file(path),
        other => other,
    };
    let names: [String; 2] = match names {
        Some(n) => n.clone(),
        None => match (file.rectification.first(), file.cameras.get(1)) {
            (Some(r), _) => [r.cam0.clone(), r.cam1.clone()],
            (None, Some(c1)) => [file.cameras[0].name.clone(), c1.name.clone()],
            (None, None) => {
                return Err(Error::InvalidArgument(format!(
                    "{}: one camera only; rectification needs a pair",
                    path.display()
                )))
            }
        },
    };
    let cameras = [file.camera(&names[0]).map_err(in_file)?, file.camera(&names[1]).map_err(in_file)?];
    let stored = file.rectification.iter().find(|r| r.cam0 == names[0] && r.cam1 == names[1]);
    let rectification = match (stored, alpha) {
        (Some(r), None) => r.rectification(),
        (_, alpha) => {
            let cam0_from_rig = file.cam_from_rig(&names[0]).map_err(in_file)?;
            let cam1_from_rig = file.cam_from_rig(&names[1]).map_err(in_file)?;
            let cam1_from_cam0 = cam1_from_rig * cam0_from_rig.inverse();
            stereo_rectify(&cameras[0], &cameras[1], &cam1_from_cam0, alpha.unwrap_or(0.0), None)?
        }
    };
    Ok(Pair { names, cameras, rectification })
}

/// What was rectified for one camera.
#[derive(Clone, Debug)]
pub struct RectifiedCamera {
    /// The camera's name.
    pub name: String,
    /// Images written.
    pub images: usize,
    /// Their folder.
    pub dir: PathBuf,
    /// Time to build the camera's map, milliseconds.
    pub map_ms: f64,
}

/// The result of [`run`].
#[derive(Clone, Debug)]
pub struct RectifyOutcome {
    /// The pair.
    pub pair: Pair,
    /// Per camera with images, in pair order.
    pub cameras: Vec<RectifiedCamera>,
    /// Images written in all.
    pub written: usize,
}

/// Rectifies the plan's images: OUT/NAME/STEM.png (8-bit grey, each written atomically).
pub fn run(plan: &RectifyPlan) -> Result<RectifyOutcome> {
    if let Some(a) = plan.alpha {
        if !(0.0..=1.0).contains(&a) {
            return Err(Error::InvalidArgument(format!("--alpha {a} is not in [0, 1]")));
        }
    }
    let file = CalibrationFile::load(&plan.calibration)?;
    let pair = pair(&file, &plan.calibration, plan.pair.as_ref(), plan.alpha)?;
    let names = &pair.names;
    let mut jobs: [Vec<PathBuf>; 2] = [Vec::new(), Vec::new()];
    for (prefix, path) in &plan.inputs {
        let index = match prefix.as_str() {
            "cam0" if names[1] != "cam0" => 0,
            "cam1" if names[0] != "cam1" => 1,
            p if p == names[0] => 0,
            p if p == names[1] => 1,
            p => {
                return Err(Error::InvalidArgument(format!(
                    "'{p}={}': '{p}' is neither cam0, cam1 nor a camera of the pair ({}, {})",
                    path.display(),
                    names[0],
                    names[1]
                )))
            }
        };
        jobs[index].extend(collect_image_files(std::slice::from_ref(path))?);
    }
    std::fs::create_dir_all(&plan.out).map_err(|e| Error::io(&plan.out, e))?;
    let mut cameras = Vec::new();
    let mut written = 0;
    for (i, files) in jobs.iter().enumerate() {
        if files.is_empty() {
            continue;
        }
        let cam = &pair.cameras[i];
        let started = Instant::now();
        let map = pair.rectification.map(cam, i)?;
        let map_ms = started.elapsed().as_secs_f64() * 1e3;
        let dir = plan.out.join(&names[i]);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        // One output buffer for all of the camera's images.
        let mut out = GreyImage::new(0, 0, 0.0);
        for f in files {
            let img = load_grey(f)?;
            if (img.width, img.height) != (cam.width as usize, cam.height as usize) {
                return Err(Error::Image {
                    path: f.clone(),
                    reason: format!(
                        "image is {}x{} but camera {} is {}x{}",
                        img.width, img.height, names[i], cam.width, cam.height
                    ),
                });
            }
            remap_into(&img, &map, plan.border, &mut out);
            let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
            save_grey_png(&dir.join(format!("{stem}.png")), &out)?;
            written += 1;
        }
        cameras.push(RectifiedCamera { name: names[i].clone(), images: files.len(), dir, map_ms });
    }
    Ok(RectifyOutcome { pair, cameras, written })
}
