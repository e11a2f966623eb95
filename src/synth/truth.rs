//! The ground-truth file `ground_truth.json` written beside the rendered images, and atomic file writing.
//!
//! ```text
//! {"rigcal_version": "0.1.0",
//!  "board": {"cols", "rows", "square", "margin_squares", "dark", "light", "background"},
//!  "render": {"subsamples", "blur_px", "noise_grey", "gradient", "bit_depth", "format", "seed", "max_tilt_deg"},
//!  "cameras": [{"name", "model", "width", "height", "params": {name: value, ...}, "param_order": [...],
//!               "cam_from_rig": {"R", "t"}}],
//!  "views": [{"index", "rig_from_board": {"R", "t"},
//!             "images": [{"camera", "file", "corners": [[u, v] or null, ...], "all_corners_visible"}]}]}
//! ```
//! `file` is relative to the folder of the ground-truth file, with `/` separators. Corners are the true
//! projections of the inner corners in board order; `null` marks a corner that does not project.

use std::path::Path;

pub use crate::fsutil::write_atomic;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::board::Board;
/// Moved to the camera module; kept here until the merge.
use crate::camera::ParamMap;
use crate::camera::{Camera, ModelKind};
use crate::error::{Error, Result};
use crate::transform::RigidFile;

/// The name of the ground-truth file in an output folder.
pub const TRUTH_FILE: &str = "ground_truth.json";

/// The whole ground-truth file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Version of rigcal that wrote the file.
    pub rigcal_version: String,
    /// The board and its look.
    pub board: TruthBoard,
    /// The render settings.
    pub render: TruthRender,
    /// The cameras, camera 0 first.
    pub cameras: Vec<TruthCamera>,
    /// The views, in order.
    pub views: Vec<TruthView>,
}

/// The board section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthBoard {
    /// Inner corners along a row.
    pub cols: u32,
    /// Inner corners along a column.
    pub rows: u32,
    /// Square side, metres.
    pub square: f64,
    /// White margin around the pattern, in squares.
    pub margin_squares: f64,
    /// Dark square intensity (0..255 scale).
    pub dark: f64,
    /// Light square and margin intensity.
    pub light: f64,
    /// Intensity outside the board.
    pub background: f64,
}

/// The render section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthRender {
    /// Sub-pixels per pixel side.
    pub subsamples: u32,
    /// Gaussian blur sigma, pixels.
    pub blur_px: f64,
    /// Noise sigma, grey levels on the 0..255 scale.
    pub noise_grey: f64,
    /// Illumination gradient strength (factor from 1 - g to 1 + g).
    pub gradient: f64,
    /// Bits per sample of the images.
    pub bit_depth: u8,
    /// `png` or `jpeg`.
    pub format: String,
    /// JPEG quality, for JPEG output only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jpeg_quality: Option<u8>,
    /// The seed of poses, gradient directions and noise.
    pub seed: u64,
    /// Largest board tilt of the pose generator, degrees; for explicitly given poses, the largest tilt among
    /// them (relative to camera 0).
    pub max_tilt_deg: f64,
}

/// One camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthCamera {
    /// `cam0`, `cam1`, ...
    pub name: String,
    /// The model's registry name.
    pub model: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Parameters by name, in registry order.
    pub params: ParamMap,
    /// The parameter names in registry order.
    pub param_order: Vec<String>,
    /// The camera's pose in the rig (identity for camera 0).
    pub cam_from_rig: RigidFile,
    /// The flat port it rendered through (`rigcal synth --housing flat`), as a calibration file's
    /// `cameras[].housing`; absent in air.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing: Option<crate::camera::housing::HousingEntry>,
}

/// One view: a board pose and its image in every camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthView {
    /// The view's index (0, 1, ...).
    pub index: usize,
    /// The board's pose in the rig frame.
    pub rig_from_board: RigidFile,
    /// One image per camera, in camera order.
    pub images: Vec<TruthImage>,
}

/// One image of a view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthImage {
    /// The camera's name.
    pub camera: String,
    /// The file, relative to the ground-truth file's folder.
    pub file: String,
    /// True corner projections in board order, `None` (null) where a corner does not project.
    pub corners: Vec<Option<[f64; 2]>>,
    /// Whether every corner projects inside the image.
    pub all_corners_visible: bool,
}

impl TruthCamera {
    /// The file form of a camera.
    pub fn from_camera(name: &str, camera: &Camera, cam_from_rig: &Isometry3<f64>) -> Self {
        let names = camera.model.param_names();
        TruthCamera {
            name: name.to_string(),
            model: camera.model.name().to_string(),
            width: camera.width,
            height: camera.height,
            params: ParamMap(names.iter().zip(&camera.params).map(|(n, v)| (n.to_string(), *v)).collect()),
            param_order: names.iter().map(|n| n.to_string()).collect(),
            cam_from_rig: RigidFile::from(cam_from_rig),
            housing: None,
        }
    }

    /// The camera (model, parameters in registry order, size).
    pub fn camera(&self) -> Result<Camera> {
        let model = ModelKind::from_name(&self.model)?;
        let params = model
            .param_names()
            .iter()
            .map(|n| {
                self.params.get(n).ok_or_else(|| {
                    Error::InvalidArgument(format!(
                        "camera {}: parameter {n} of model {} is missing",
                        self.name, self.model
                    ))
                })
            })
            .collect::<Result<Vec<f64>>>()?;
        Camera::new(model, params, self.width, self.height)
    }
}

impl GroundTruth {
    /// The board.
    pub fn board(&self) -> Board {
        Board { cols: self.board.cols, rows: self.board.rows, square: self.board.square }
    }

    /// `cam_from_board` of view `view` in camera `camera` (indices into `views` and `cameras`).
    pub fn cam_from_board(&self, view: usize, camera: usize) -> Option<Isometry3<f64>> {
        let v = self.views.get(view)?;
        let c = self.cameras.get(camera)?;
        Some(c.cam_from_rig.to_isometry() * v.rig_from_board.to_isometry())
    }

    /// Checks the file's internal consistency: known models with all their parameters, one image per camera and
    /// view naming an existing camera, one corner entry per inner corner. Returns the reason.
    fn validate(&self) -> std::result::Result<(), String> {
        if self.board.cols < 2 || self.board.rows < 2 || self.board.square.is_nan() || self.board.square <= 0.0 {
            return Err(format!(
                "board {}x{} with square {} is not usable",
                self.board.cols, self.board.rows, self.board.square
            ));
        }
        if self.cameras.is_empty() {
            return Err("no cameras".into());
        }
        for c in &self.cameras {
            c.camera().map_err(|e| format!("camera {}: {e}", c.name))?;
        }
        let corners = (self.board.cols * self.board.rows) as usize;
        for v in &self.views {
            if v.images.len() != self.cameras.len() {
                return Err(format!(
                    "view {} has {} images for {} cameras",
                    v.index,
                    v.images.len(),
                    self.cameras.len()
                ));
            }
            for im in &v.images {
                if !self.cameras.iter().any(|c| c.name == im.camera) {
                    return Err(format!("view {}: image {} names unknown camera '{}'", v.index, im.file, im.camera));
                }
                if im.corners.len() != corners {
                    return Err(format!(
                        "view {}: image {} has {} corners, the board has {corners}",
                        v.index,
                        im.file,
                        im.corners.len()
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Reads and checks a ground-truth file; errors name the file.
pub fn load_truth(path: &Path) -> Result<GroundTruth> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let truth: GroundTruth = serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        reason: format!("not a rigcal ground-truth file: {e}"),
    })?;
    truth.validate().map_err(|reason| Error::Parse { path: path.to_path_buf(), reason })?;
    Ok(truth)
}
