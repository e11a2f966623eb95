//! Rectified images of a pair of a calibration file's cameras (`rigcal rectify`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::calibfile::CalibrationFile;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::imageio::{
    collect_image_files, load_grey_any, save_grey8_png, save_grey_png, AnyGrey, GreyImage, GreyImage8,
};
use crate::rectify::{
    remap_into, remap_u8_into, stereo_rectify_with, Field, FieldChoice, RectifyOptions, StereoProjection,
    StereoRectification,
};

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
    /// Recompute the rectification with this `alpha` in `[0, 1]` (perspective; default: the file's rectification,
    /// when it has one).
    pub alpha: Option<f64>,
    /// Recompute the rectification with this horizontal field of view, degrees (centred).
    pub fov_deg: Option<f64>,
    /// Recompute the rectification with this projection (default: the file's, else perspective).
    pub projection: Option<StereoProjection>,
    /// Recompute the rectification with this output size (default: camera 0's).
    pub size: Option<(u32, u32)>,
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
    /// Set when the rectification was computed with alpha where it applies and alpha did not (fisheyes): what
    /// was done instead.
    pub notice: Option<String>,
}

/// The pair `names` of `file` (default: the first rectified pair, else the first two cameras) and its
/// rectification: the file's, or computed from the cameras' `cam_from_rig` with `options` when these are given or
/// the file has no rectification of the pair (then with [`RectifyOptions::default_for`] perspective). `path` names
/// the file in errors.
pub fn pair(
    file: &CalibrationFile,
    path: &Path,
    names: Option<&[String; 2]>,
    options: Option<&RectifyOptions>,
) -> Result<Pair> {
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
    let mut notice = None;
    let rectification = match (stored, options) {
        (Some(r), None) => r.rectification().map_err(in_file)?,
        (_, options) => {
            let cam0_from_rig = file.cam_from_rig(&names[0]).map_err(in_file)?;
            let cam1_from_rig = file.cam_from_rig(&names[1]).map_err(in_file)?;
            let cam1_from_cam0 = cam1_from_rig * cam0_from_rig.inverse();
            let default = RectifyOptions::default_for(StereoProjection::Perspective);
            let options = options.unwrap_or(&default);
            let rect = stereo_rectify_with(&cameras[0], &cameras[1], &cam1_from_cam0, options)?;
            if let (FieldChoice::AlphaOrFovDeg { alpha, fov_deg }, Field::FovRad(_)) = (options.field, rect.field) {
                notice = Some(format!(
                    "alpha {alpha} does not apply to {}-{} (an image border does not unproject in front of the \
                     rectified cameras, as with fisheyes): perspective field of view of {fov_deg} degrees (--fov; \
                     or --projection equirectangular)",
                    names[0], names[1]
                ));
            }
            rect
        }
    };
    Ok(Pair { names, cameras, rectification, notice })
}

/// The options of a plan that recomputes the rectification (`None` when it keeps the file's): the plan's
/// projection, else the stored one's (`stored`), else perspective; its alpha or field of view, else the
/// projection's default ([`RectifyOptions::default_for`]).
fn plan_options(plan: &RectifyPlan, stored: Option<StereoProjection>) -> Result<Option<RectifyOptions>> {
    if plan.alpha.is_none() && plan.fov_deg.is_none() && plan.projection.is_none() && plan.size.is_none() {
        return Ok(None);
    }
    let projection = plan.projection.or(stored).unwrap_or_default();
    let mut options = RectifyOptions::default_for(projection);
    options.size = plan.size;
    options.field = match (plan.alpha, plan.fov_deg) {
        (Some(_), Some(_)) => {
            return Err(Error::InvalidArgument("--alpha and --fov: give one (both choose the field of view)".into()))
        }
        (Some(a), None) => FieldChoice::Alpha(a),
        (None, Some(f)) => FieldChoice::FovDeg(f),
        (None, None) => options.field,
    };
    Ok(Some(options))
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
    /// Time spent remapping its images (all of them, without reading and writing), milliseconds.
    pub remap_ms: f64,
    /// Images remapped as 8-bit (8-bit grey files; the others as `f32`).
    pub images_u8: usize,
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

/// Rectifies the plan's images: OUT/NAME/STEM.png (8-bit grey, each written atomically). 8-bit grey files are
/// remapped as `u8` ([`crate::rectify::remap_u8`]: the value the `f32` path would write, faster), the others as
/// `f32`.
pub fn run(plan: &RectifyPlan) -> Result<RectifyOutcome> {
    if let Some(a) = plan.alpha {
        if !(0.0..=1.0).contains(&a) {
            return Err(Error::InvalidArgument(format!("--alpha {a} is not in [0, 1]")));
        }
    }
    let file = CalibrationFile::load(&plan.calibration)?;
    let first = |n: &[String; 2]| file.rectification.iter().find(|r| r.cam0 == n[0] && r.cam1 == n[1]);
    let stored = match &plan.pair {
        Some(n) => first(n),
        None => file.rectification.first(),
    };
    let options = plan_options(plan, stored.map(|r| r.projection))?;
    let pair = pair(&file, &plan.calibration, plan.pair.as_ref(), options.as_ref())?;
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
        // One output buffer of each kind for all of the camera's images.
        let mut out = GreyImage::new(0, 0, 0.0);
        let mut out8 = GreyImage8::new(0, 0, 0);
        let border8 = GreyImage8::from_f32(&GreyImage::new(1, 1, plan.border)).data[0];
        let (mut remap_ms, mut images_u8) = (0.0, 0);
        for f in files {
            let img = load_grey_any(f)?;
            let size = match &img {
                AnyGrey::U8(g) => (g.width, g.height),
                AnyGrey::F32(g) => (g.width, g.height),
            };
            if size != (cam.width as usize, cam.height as usize) {
                return Err(Error::Image {
                    path: f.clone(),
                    reason: format!(
                        "image is {}x{} but camera {} is {}x{}",
                        size.0, size.1, names[i], cam.width, cam.height
                    ),
                });
            }
            let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
            let target = dir.join(format!("{stem}.png"));
            let started = Instant::now();
            match &img {
                AnyGrey::U8(g) => {
                    remap_u8_into(g, &map, border8, &mut out8);
                    remap_ms += started.elapsed().as_secs_f64() * 1e3;
                    images_u8 += 1;
                    save_grey8_png(&target, &out8)?;
                }
                AnyGrey::F32(g) => {
                    remap_into(g, &map, plan.border, &mut out);
                    remap_ms += started.elapsed().as_secs_f64() * 1e3;
                    save_grey_png(&target, &out)?;
                }
            }
            written += 1;
        }
        cameras.push(RectifiedCamera { name: names[i].clone(), images: files.len(), dir, map_ms, remap_ms, images_u8 });
    }
    Ok(RectifyOutcome { pair, cameras, written })
}
