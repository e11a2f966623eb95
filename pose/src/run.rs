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

/// What `rigcal pose pipe` runs: a rig file (or a one-camera file), the pipe's size, the left (and right)
/// images, the trackers' frame rate, the masks and gravity.
#[derive(Clone, Debug, PartialEq)]
pub struct PipeJob {
    /// The calibration file: its first camera is the left one (the rig frame), its second the right one.
    pub calib: PathBuf,
    /// The pipe's radius, metres.
    pub radius: f64,
    /// Its length, metres.
    pub length: f64,
    /// Left image files or folders of them.
    pub left: Vec<PathBuf>,
    /// Right image files or folders (paired with the left ones in order); `None`: one camera.
    pub right: Option<Vec<PathBuf>>,
    /// Frames per second of a sequence: turns the trackers on.
    pub fps: Option<f64>,
    /// A folder of masks, `MASK_DIR/<camera name>/<image file name>`: non-zero pixels are hidden (the arm).
    pub mask_dir: Option<PathBuf>,
    /// Gravity in the left camera's frame; `None`: the file's `base` frame's `-z` when it has one, else the
    /// camera's `+y`.
    pub down: Option<[f64; 3]>,
    /// The vehicle's odometry: a JSON file of one `world_from_cam` (the left camera, `{"R", "t"}`) per frame,
    /// the trackers' prediction (else a constant velocity).
    pub odometry: Option<PathBuf>,
    /// The pipe's hue range after grey-world restoration, degrees (`None`: yellow, 15 to 75).
    pub hue: Option<[f64; 2]>,
}

/// One stereo frame's entry of the pipe report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipePose {
    /// The left image.
    pub file: String,
    /// The right image, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right_file: Option<String>,
    /// Whether the pipe was measured in this frame.
    pub found: bool,
    /// The pipe's pose in the left camera's frame (the tracker's when tracking).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cam_from_pipe: Option<RigidFile>,
    /// The same in the file's `base` frame, when it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_from_pipe: Option<RigidFile>,
    /// Whether the frame's measurement gave the axis only (no end seen).
    pub axis_only: bool,
    /// Whether the pose comes from the tracker.
    pub tracked: bool,
    /// Whether the tracker took the frame's measurement.
    pub accepted: bool,
    /// Time of the frame's estimate, milliseconds (without decoding the images).
    pub ms: f64,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

/// The pipe report, `poses.json` of `rigcal pose pipe`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipeReport {
    /// Gravity used, in the left camera's frame.
    pub down_in_cam: [f64; 3],
    /// Where it came from: `--down`, `base` (the file's base frame) or `camera +y`.
    pub down_from: String,
    /// One entry per frame.
    pub images: Vec<PipePose>,
}

fn bad_value(path: &Path, message: String) -> PoseError {
    PoseError::Target { path: path.to_path_buf(), message }
}

/// The hidden pixels of an image from its mask file, when the mask folder has one.
fn load_mask(dir: Option<&Path>, camera: &str, image: &Path, w: usize, h: usize) -> Result<Option<Vec<bool>>> {
    let Some(dir) = dir else { return Ok(None) };
    let Some(name) = image.file_name() else { return Ok(None) };
    let path = dir.join(camera).join(name);
    if !path.exists() {
        return Ok(None);
    }
    let m = load_grey(&path)?;
    if m.width != w || m.height != h {
        return Err(bad_value(&path, format!("a {}x{} mask for a {w}x{h} image", m.width, m.height)));
    }
    Ok(Some(m.data.iter().map(|&v| v > 0.5).collect()))
}

/// Seed 002's pipe over image files (`docs/pose.md`). Errors: the calibration file (unreadable, a non-central
/// camera, right images without a second camera), a radius or length that is not a positive length, left and
/// right folders of different counts, an unreadable image or mask, an image or mask of another size.
pub fn run_pipe(job: &PipeJob) -> Result<PipeReport> {
    use crate::pipe::{PipeOptions, RigCamera};
    use crate::pipe_track::{PipeEstimator, TrackOptions};
    use nalgebra::{Isometry3, Vector3};
    for (what, v) in [("--radius", job.radius), ("--length", job.length)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad_value(&job.calib, format!("{what} {v}: not a positive length (metres)")));
        }
    }
    if let Some(f) = job.fps {
        if !(f.is_finite() && f > 0.0) {
            return Err(bad_value(&job.calib, format!("--frames-per-second {f}: not a positive rate")));
        }
    }
    let file = CalibrationFile::load(&job.calib)?;
    let ncam = if job.right.is_some() { 2 } else { 1 };
    if file.cameras.len() < ncam {
        return Err(PoseError::CameraChoice {
            path: job.calib.clone(),
            message: format!(
                "one camera ({}), but right images were given: a stereo pipe needs a rig file with a second camera",
                file.cameras[0].name
            ),
        });
    }
    let mut rig = vec![];
    let mut names = vec![];
    let left_from_rig = file.cameras[0].cam_from_rig.as_ref().map(|r| r.to_isometry());
    for entry in file.cameras.iter().take(ncam) {
        let camera = entry.camera()?;
        if !camera.is_central() {
            return Err(PoseError::NonCentral { path: job.calib.clone(), camera: entry.name.clone() });
        }
        let cam_from_rig = entry.cam_from_rig.as_ref().map(|r| r.to_isometry());
        let cam_from_left = match (cam_from_rig, left_from_rig) {
            (Some(c), Some(l)) => c * l.inverse(),
            _ => Isometry3::identity(),
        };
        rig.push(RigCamera { camera, cam_from_rig: cam_from_left });
        names.push(entry.name.clone());
    }
    let base_from_left = file.transform("base", &names[0]).ok();
    let (down, down_from) = match (job.down, base_from_left) {
        (Some(d), _) => {
            let v = Vector3::from(d);
            if !(v.iter().all(|x| x.is_finite()) && v.norm() > 0.0) {
                return Err(bad_value(&job.calib, format!("--down {d:?}: not a direction")));
            }
            (v.normalize(), "--down")
        }
        (None, Some(b)) => (b.rotation.inverse() * -Vector3::z(), "base"),
        (None, None) => (Vector3::y(), "camera +y"),
    };
    let lefts = collect_image_files(&job.left)?;
    let rights = match &job.right {
        Some(r) => {
            let r = collect_image_files(r)?;
            if r.len() != lefts.len() {
                return Err(bad_value(
                    &job.calib,
                    format!("{} left images but {} right ones: they are paired in order", lefts.len(), r.len()),
                ));
            }
            Some(r)
        }
        None => None,
    };
    let odometry: Option<Vec<Isometry3<f64>>> = match &job.odometry {
        None => None,
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| bad_value(path, format!("cannot read the odometry: {e}")))?;
            let poses: Vec<RigidFile> = serde_json::from_str(&text)
                .map_err(|e| bad_value(path, format!("not a JSON list of {{\"R\", \"t\"}} poses: {e}")))?;
            if poses.len() != lefts.len() {
                return Err(bad_value(path, format!("{} poses for {} frames", poses.len(), lefts.len())));
            }
            Some(poses.iter().map(|p| p.to_isometry()).collect())
        }
    };
    if odometry.is_some() && job.fps.is_none() {
        return Err(bad_value(&job.calib, "--odometry needs --frames-per-second (it feeds the trackers)".into()));
    }
    let mut opts = PipeOptions::default();
    if let Some([lo, hi]) = job.hue {
        if !((0.0..=360.0).contains(&lo) && (0.0..=360.0).contains(&hi) && lo != hi) {
            return Err(bad_value(&job.calib, format!("--hue {lo},{hi}: two different hues in 0..360 degrees")));
        }
        opts.hue_deg = (lo, hi);
    }
    let track = job.fps.map(TrackOptions::seed002);
    let mut est = PipeEstimator::new(rig, job.radius, job.length, down, opts, track);
    let mut images = Vec::with_capacity(lefts.len());
    for (k, left) in lefts.iter().enumerate() {
        let mut files = vec![left.clone()];
        if let Some(r) = &rights {
            files.push(r[k].clone());
        }
        let mut planes = vec![];
        let mut masks = vec![];
        for (i, f) in files.iter().enumerate() {
            let p = rigcal::imageio::load_rgb_planes(f)?;
            let cam = &est.rig()[i].camera;
            if p[0].width != cam.width as usize || p[0].height != cam.height as usize {
                return Err(PoseError::ImageSize {
                    image: f.clone(),
                    width: p[0].width,
                    height: p[0].height,
                    calib: job.calib.clone(),
                    camera: names[i].clone(),
                    calib_width: cam.width,
                    calib_height: cam.height,
                });
            }
            masks.push(load_mask(job.mask_dir.as_deref(), &names[i], f, p[0].width, p[0].height)?);
            planes.push(p);
        }
        let refs: Vec<&[rigcal::imageio::GreyImage; 3]> = planes.iter().collect();
        let hidden: Vec<Option<&[bool]>> = masks.iter().map(|m| m.as_deref()).collect();
        let motion = match (&odometry, k) {
            (Some(o), k) if k > 0 => Some(o[k].inverse() * o[k - 1]),
            _ => None,
        };
        let f = est.frame(&refs, &hidden, motion.as_ref());
        images.push(PipePose {
            file: left.display().to_string(),
            right_file: rights.as_ref().map(|r| r[k].display().to_string()),
            found: f.found,
            cam_from_pipe: f.cam_from_pipe.as_ref().map(RigidFile::from),
            base_from_pipe: f.cam_from_pipe.as_ref().and_then(|p| base_from_left.map(|b| RigidFile::from(&(b * p)))),
            axis_only: f.axis_only,
            tracked: f.tracked,
            accepted: f.accepted,
            ms: f.ms,
            warnings: f.warnings,
        });
    }
    Ok(PipeReport { down_in_cam: [down.x, down.y, down.z], down_from: down_from.to_string(), images })
}
