//! The JSON report of a calibration (`rigcal calibrate --report`; fields documented in `docs/calibrate.md`).
//!
//! Stable names that scripts rely on: `rms_px`, `cameras[].name`, `cameras[].model`, `cameras[].params` (a map
//! from the registry's parameter names to values), `views[].file`, `views[].used`, `views[].rms_px`.

use serde::{Deserialize, Serialize};

use super::figures::ReportFigures;
use super::uncertainty::{ProjectionCovariance, UncertaintyMap};
use super::Calibration;
use crate::camera::ParamMap;
use crate::transform::RigidFile;

/// The whole report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// RMS reprojection error over the used corners of the used views, pixels.
    pub rms_px: f64,
    /// Estimated standard deviation of a corner coordinate, pixels (from the residuals and degrees of freedom).
    pub sigma_px: f64,
    /// Views used in the final solve.
    pub views_used: usize,
    /// Views given.
    pub views_total: usize,
    /// The calibrated cameras (one for a mono calibration).
    pub cameras: Vec<ReportCamera>,
    /// One entry per input view, in input order.
    pub views: Vec<ReportView>,
    /// Outlier views and corners.
    pub outliers: ReportOutliers,
    /// Solver figures.
    pub solver: ReportSolver,
    /// Things worth knowing that did not stop the calibration.
    pub warnings: Vec<String>,
    /// With several models (`rigcal calibrate --model a,b,...`): every model fitted to the same views, in the
    /// order given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub models: Vec<ModelFitReport>,
    /// With several models: the best-fitting one (lowest `sigma_px`), whose calibration the rest of the report
    /// and the calibration file hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_model: Option<String>,
    /// The data of the HTML report's image-plane figures ([`super::figures`]): residual field, coverage,
    /// distortion magnitude, the views' outlines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figures: Option<ReportFigures>,
    /// Every used view ranked by its influence on the result, most influential first (`docs/calibrate.md`,
    /// "Culprits"); absent when not computed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub culprits: Vec<ReportCulprit>,
}

/// One view's influence on a calibration (`CalibReport::culprits`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportCulprit {
    /// The view's file.
    pub file: String,
    /// How far the projection moves when the view is left out: the mean difference between the calibration
    /// without it and the calibration with it over the area the used views' boards cover, after the rotation
    /// between their frames, pixels (null when the calibration without it failed).
    pub influence_px: Option<f64>,
    /// The largest difference over the covered area, pixels.
    pub influence_max_px: Option<f64>,
    /// The mean difference over the whole image (extrapolation included), pixels.
    pub influence_image_px: Option<f64>,
    /// The view's RMS in the calibration, pixels.
    pub rms_px: Option<f64>,
    /// The view's held-out RMS: its corners under the calibration without it, its pose refitted, pixels.
    pub held_out_rms_px: Option<f64>,
    /// Its rank by influence, 1 the most influential.
    pub influence_rank: usize,
    /// Its rank by held-out RMS, 1 the largest.
    pub residual_rank: usize,
    /// Why the influence is missing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// One model of a comparison (`CalibReport::models`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelFitReport {
    /// Registry name.
    pub model: String,
    /// RMS reprojection error over its used corners, pixels (`None` when it failed).
    pub rms_px: Option<f64>,
    /// Estimated corner noise from its residuals and degrees of freedom, pixels: the figure the models are
    /// compared by, as it charges each model for its parameters.
    pub sigma_px: Option<f64>,
    /// Views it used.
    pub views_used: usize,
    /// Its number of intrinsic parameters.
    pub params: usize,
    /// Its warnings (a field of view past the model's domain, ...).
    pub warnings: Vec<String>,
    /// Why it failed, if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One camera.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportCamera {
    /// `cam0`, ...
    pub name: String,
    /// Registry name of the model.
    pub model: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Parameters by registry name, in registry order.
    pub params: ParamMap,
    /// Standard deviations by name (0 for fixed parameters).
    pub std: ParamMap,
    /// Parameters held fixed or tied.
    pub fixed: Vec<String>,
    /// Covariance of the parameters, registry order (rows).
    pub covariance: Vec<Vec<f64>>,
    /// The closed-form start (Zhang), when it was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_form: Option<ParamMap>,
    /// The projection uncertainty over the image (`calib::uncertainty`): at the boards' median distance, then at
    /// infinity. Empty when the solve's system was singular.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub uncertainty: Vec<UncertaintyMap>,
}

/// Columns and rows of the report's uncertainty grids.
pub const UNCERTAINTY_GRID: (usize, usize) = (16, 12);

/// The uncertainty maps of a calibration: at the median distance of its used views' boards (their origins), and
/// at infinity.
pub fn uncertainty_maps(cal: &Calibration) -> Vec<UncertaintyMap> {
    let distances: Vec<f64> = cal
        .views
        .iter()
        .filter(|v| v.used)
        .filter_map(|v| v.cam_from_board.map(|p| p.translation.vector.norm()))
        .collect();
    camera_uncertainty_maps(cal.projection.as_ref(), &cal.camera, &distances)
}

/// The uncertainty maps of a camera: at the median of `distances` (its boards' origins; none: skipped), and at
/// infinity; none without a covariance.
pub fn camera_uncertainty_maps(
    pc: Option<&ProjectionCovariance>,
    camera: &crate::camera::Camera,
    distances: &[f64],
) -> Vec<UncertaintyMap> {
    let Some(pc) = pc else { return Vec::new() };
    let (cols, rows) = UNCERTAINTY_GRID;
    crate::stats::median(distances).into_iter().map(Some).chain([None]).map(|d| pc.map(camera, d, cols, rows)).collect()
}

/// One view.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportView {
    /// The image or corner file.
    pub file: String,
    /// Whether it took part in the final solve.
    pub used: bool,
    /// Whether it was flagged as an outlier.
    pub outlier: bool,
    /// Why it was not used or was flagged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// RMS reprojection error over its corners, pixels (null when it has no pose).
    pub rms_px: Option<f64>,
    /// Largest corner error, pixels.
    pub max_px: Option<f64>,
    /// Number of corners.
    pub corners: usize,
    /// The board pose in the camera.
    pub cam_from_board: Option<RigidFile>,
    /// Standard deviations of the pose: rotation about the camera's x y z (radians), translation x y z (board units).
    pub pose_std: Option<[f64; 6]>,
    /// Per corner, projected minus measured `[du, dv]` pixels (null where the corner does not project).
    pub residuals: Vec<Option<[f64; 2]>>,
    /// Indices of outlier corners.
    pub outlier_corners: Vec<usize>,
    /// Indices of corners left out of the solve.
    pub dropped_corners: Vec<usize>,
}

/// Outliers, gathered.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ReportOutliers {
    /// Files of outlier views.
    pub views: Vec<String>,
    /// Outlier corners.
    pub corners: Vec<ReportCorner>,
}

/// One outlier corner.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportCorner {
    /// The view's file.
    pub view: String,
    /// Corner index in the view.
    pub corner: usize,
    /// Its error, pixels (null when it does not project).
    pub error_px: Option<f64>,
}

/// Solver figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReportSolver {
    /// Iterations of the last solve.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// What stopped it.
    pub reason: String,
    /// RMS at the start (closed form and linear distortion), pixels.
    pub initial_rms_px: f64,
    /// Solve rounds.
    pub rounds: usize,
    /// Milliseconds.
    pub ms: f64,
    /// The loss.
    pub loss: String,
}

impl ReportView {
    /// The entry of an input that gave no view (an image where no board was found): unused, with `note`.
    pub fn not_used(file: &str, note: &str) -> Self {
        ReportView {
            file: file.to_string(),
            used: false,
            outlier: false,
            note: Some(note.to_string()),
            rms_px: None,
            max_px: None,
            corners: 0,
            cam_from_board: None,
            pose_std: None,
            residuals: Vec::new(),
            outlier_corners: Vec::new(),
            dropped_corners: Vec::new(),
        }
    }
}

impl CalibReport {
    /// The report of a calibration, its camera named `name`.
    pub fn new(cal: &Calibration, name: &str) -> Self {
        let cam = &cal.camera;
        let names = cam.model.param_names();
        let map = |v: &[f64]| ParamMap(names.iter().zip(v).map(|(n, x)| (n.to_string(), *x)).collect());
        let closed_form = cal.zhang.as_ref().map(|z| {
            ParamMap(
                [("fx", z.fx), ("fy", z.fy), ("cx", z.cx), ("cy", z.cy), ("skew", z.skew), ("condition", z.condition)]
                    .iter()
                    .map(|(n, v)| (n.to_string(), *v))
                    .collect(),
            )
        });
        let mut outliers = ReportOutliers::default();
        let views = cal
            .views
            .iter()
            .map(|v| {
                if v.outlier {
                    outliers.views.push(v.name.clone());
                }
                for &k in &v.outlier_corners {
                    let e = v.residuals.get(k).copied().flatten().map(|r| r[0].hypot(r[1]));
                    outliers.corners.push(ReportCorner { view: v.name.clone(), corner: k, error_px: e });
                }
                ReportView {
                    file: v.name.clone(),
                    used: v.used,
                    outlier: v.outlier,
                    note: v.note.clone(),
                    rms_px: v.rms_px,
                    max_px: v.residuals.iter().flatten().map(|r| r[0].hypot(r[1])).reduce(f64::max),
                    corners: v.residuals.len(),
                    cam_from_board: v.cam_from_board.as_ref().map(RigidFile::from),
                    pose_std: v.pose_std,
                    residuals: v.residuals.clone(),
                    outlier_corners: v.outlier_corners.clone(),
                    dropped_corners: v.dropped_corners.clone(),
                }
            })
            .collect();
        let n = names.len();
        CalibReport {
            rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
            rms_px: cal.rms_px,
            sigma_px: cal.sigma_px,
            views_used: cal.views_used(),
            views_total: cal.views.len(),
            cameras: vec![ReportCamera {
                name: name.to_string(),
                model: cam.model.name().to_string(),
                width: cam.width,
                height: cam.height,
                params: map(&cam.params),
                std: map(&cal.std),
                fixed: names.iter().zip(&cal.held).filter(|(_, &h)| h).map(|(n, _)| n.to_string()).collect(),
                covariance: (0..n).map(|i| (0..n).map(|j| cal.covariance[(i, j)]).collect()).collect(),
                closed_form,
                uncertainty: uncertainty_maps(cal),
            }],
            views,
            outliers,
            solver: ReportSolver {
                iterations: cal.solver.iterations,
                converged: cal.solver.converged,
                reason: cal.solver.reason.clone(),
                initial_rms_px: cal.solver.initial_rms_px,
                rounds: cal.solver.rounds,
                ms: cal.solver.ms,
                loss: cal.loss.name(),
            },
            warnings: cal.warnings.clone(),
            models: Vec::new(),
            best_model: None,
            figures: None,
            culprits: Vec::new(),
        }
    }
}
