//! Rig calibration: several cameras seeing the same board poses ("frames"), matched by a frame id.
//!
//! [`calibrate_rig`] takes one [`RigCameraInput`] per camera (camera 0 first: it defines the rig frame) and:
//! 1. calibrates each camera alone with [`calibrate`] (a camera that cannot be calibrated stops the rig with
//!    [`Error::RigCamera`] naming it);
//! 2. for every pair of cameras that saw the same frames, estimates `cam_j_from_cam_i` from each common frame
//!    (`cam_j_from_board * inverse(cam_i_from_board)`) and averages them robustly: the rotation by the chordal
//!    mean (the mean rotation matrix projected on SO(3)) of the estimates within [`ROTATION_OUTLIER_FACTOR`]
//!    times the median angular distance of the first mean, the translation by the per-axis median of those;
//! 3. builds the co-observation graph (an edge where two cameras share at least one frame); it must be
//!    connected (else [`Error::RigDisconnected`] names the cameras not reached from camera 0); relative poses
//!    are chained over a spanning tree grown from camera 0, best-connected edges (most common frames) first;
//! 4. refines everything jointly by Levenberg-Marquardt: every camera's free intrinsics, every `cam_from_rig`
//!    (camera 0 held at the identity) and every frame's `rig_from_board`. The 6x6 frame blocks are eliminated
//!    by the Schur complement (as in the mono solver), the rest (intrinsics and extrinsics) is solved densely.
//!    A frame seen by only one camera still constrains that camera's intrinsics.
//!
//! The joint solve is a configuration of the observation model ([`super::observation`]): camera `c`'s view of
//! frame `f` has the chain `[Global(cam_c_from_rig), Frame(rig_from_board_f)]` (camera 0's is `[Frame]`: it
//! defines the rig frame), so the residual, its Jacobian, the tolerances and the Levenberg-Marquardt driver are
//! the mono solver's.
//!
//! The joint solve uses the corners and views that each camera's mono calibration used (its outlier views and
//! dropped corners stay out) and [`RigOptions::loss`] (plain least squares by default; Huber or Cauchy weights
//! as in the mono solver). After it, when a camera's view of a frame has an RMS above [`VIEW_OUTLIER_FACTOR`] times
//! the median over all views and [`VIEW_OUTLIER_MIN_PX`], in a frame that another camera saw too, the cameras
//! disagree about that frame (the board moved between exposures, unsynchronised or mislabelled frames). The culprit
//! is the view whose removal leaves the most consistent solve (the lowest mean squared residual; tried for the
//! views above twice the median, worst first, at most [`MAX_CULPRIT_CANDIDATES`]): the largest residuals are not
//! always the culprit's, since a camera with few views bends towards its own bad view. It is left out and the solve
//! rerun, until the solve is consistent; each is reported in [`RigCalibration::inconsistent_views`] and the
//! warnings. A camera's last 3 views or last view of a shared frame are never left out (nor more than one view in
//! [`MAX_INCONSISTENT_FRACTION`]): such a culprit is kept, with a warning.

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{Isometry3, Matrix3, Vector3};

use super::housed;
use super::loss::Loss;
use super::observation::{CameraBlock, Link, Observation, Problem, State};
use super::outliers::{VIEW_OUTLIER_FACTOR, VIEW_OUTLIER_MIN_PX};
use super::params::{FixedParam, ParamLayout};
use super::uncertainty::ProjectionCovariance;
use super::{calibrate, CalibOptions, CalibView, Calibration};
use crate::camera::housing::{HousedCamera, Port};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::transform::{nearest_rotation, Transform};

/// Per-frame relative-rotation estimates farther from the first mean than this many times their median
/// distance (and [`MIN_ROTATION_OUTLIER_RAD`]) are left out of the average.
pub const ROTATION_OUTLIER_FACTOR: f64 = 3.0;
/// The outlier threshold on relative rotations is never below this, radians.
pub const MIN_ROTATION_OUTLIER_RAD: f64 = 1e-3;
/// At most one in this many observations (camera views of frames) may be left out as inconsistent.
pub const MAX_INCONSISTENT_FRACTION: usize = 4;
/// Views tried as the culprit of an inconsistency, worst first (each costs a solve).
pub const MAX_CULPRIT_CANDIDATES: usize = 12;
/// Iteration limit of the solves that try a candidate.
const CULPRIT_ITERATIONS: usize = 30;
/// Views a camera keeps at least when views inconsistent with the other cameras are left out (the mono
/// calibration's minimum).
const MIN_VIEWS_LEFT: usize = 3;
/// Default iteration limit of the joint solve.
pub const DEFAULT_RIG_ITERATIONS: usize = 100;

/// How the views of different cameras are matched into frames ([`frame_id`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameMatch {
    /// The file name without its folder and extension (`cam0/0007.png` and `cam1/0007.png`): the default.
    Name,
    /// The last run of digits in the file name, as a number (`left07.jpg` and `right7.png` are frame `7`).
    Number,
}

/// The frame id of an image file under a matching rule.
pub fn frame_id(file: &str, how: FrameMatch) -> Result<String> {
    let stem = std::path::Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or(file);
    match how {
        FrameMatch::Name => Ok(stem.to_string()),
        FrameMatch::Number => {
            let no_number =
                || Error::InvalidArgument(format!("{file}: frames are matched by number, but the file name has none"));
            let end = stem.rfind(|c: char| c.is_ascii_digit()).ok_or_else(no_number)?;
            let start = stem[..=end].rfind(|c: char| !c.is_ascii_digit()).map_or(0, |i| i + 1);
            let digits = stem[start..=end].trim_start_matches('0');
            Ok(if digits.is_empty() { "0".to_string() } else { digits.to_string() })
        }
    }
}

/// One view of a camera of the rig: the frame it belongs to and its corners.
#[derive(Clone, Debug)]
pub struct RigView {
    /// The frame id: views of different cameras with the same id saw the same board pose.
    pub frame: String,
    /// Board points and measured pixels (as for a mono calibration).
    pub view: CalibView,
}

/// One camera of the rig.
#[derive(Clone, Debug)]
pub struct RigCameraInput {
    /// The camera's name (in errors, reports and the file).
    pub name: String,
    /// Model, image size, fixed parameters... of its own calibration.
    pub options: CalibOptions,
    /// Its views (boards found), each with its frame id; frame ids are unique per camera.
    pub views: Vec<RigView>,
}

/// Options of the rig calibration.
#[derive(Clone, Debug)]
pub struct RigOptions {
    /// Iteration limit of the joint solve.
    pub max_iterations: usize,
    /// Robust loss of the joint solve (the cameras' own calibrations use their `CalibOptions::loss`).
    pub loss: Loss,
    /// Per camera (input order), the start of the port it looks through (`None`: in air); empty: every camera in
    /// air. A camera behind a port is calibrated jointly with its port in the joint solve (`calib::housed`: a flat
    /// port's normal and distance or a dome's centre free, its thickness and indices held), starting from its own
    /// central calibration with the focal lengths divided by the port's magnification.
    pub ports: Vec<Option<Port>>,
    /// Per camera (input order), intrinsics to hold in the joint solve instead of estimating them (the camera
    /// behind a port as calibrated in air: a rig's refit from air); empty, or `None` for a camera: estimated.
    /// Only for a camera behind a port; its model and image size must be the camera's.
    pub held: Vec<Option<Camera>>,
}

impl Default for RigOptions {
    fn default() -> Self {
        RigOptions { max_iterations: DEFAULT_RIG_ITERATIONS, loss: Loss::Squared, ports: Vec::new(), held: Vec::new() }
    }
}

/// The outcome for one camera.
#[derive(Clone, Debug)]
pub struct RigCameraResult {
    /// Its name.
    pub name: String,
    /// The jointly refined camera.
    pub camera: Camera,
    /// Standard deviations of its parameters (model order; 0 for held ones).
    pub std: Vec<f64>,
    /// Takes rig points into this camera (the identity for camera 0).
    pub cam_from_rig: Isometry3<f64>,
    /// Standard deviations of `cam_from_rig`: rotation about the camera's axes (radians), then translation
    /// (metres); zeros for camera 0.
    pub cam_from_rig_std: [f64; 6],
    /// RMS reprojection error of its corners in the joint solve, pixels.
    pub rms_px: f64,
    /// Frames (views) of this camera in the joint solve.
    pub frames_used: usize,
    /// Corners of this camera in the joint solve.
    pub corners_used: usize,
    /// Its own calibration (step 1).
    pub mono: Calibration,
    /// What the projection uncertainty of this camera in the joint solve needs (`calib::uncertainty`; the frames
    /// it saw carry the point); `None` when a frame's blocks are missing, and for a camera behind a port (not built).
    pub projection: Option<ProjectionCovariance>,
    /// The port it looks through, as estimated (`None`: in air).
    pub port: Option<Port>,
    /// Standard deviations of the port's estimated parameters, by name (`camera::flat_port`, `camera::dome_port`).
    pub port_std: Vec<(String, f64)>,
}

/// Figures of a pair of cameras that share frames.
#[derive(Clone, Debug)]
pub struct RigPair {
    /// Index of the first camera.
    pub a: usize,
    /// Index of the second camera.
    pub b: usize,
    /// Frames seen by both.
    pub common_frames: usize,
    /// RMS of both cameras' corners in those frames after the joint solve, pixels.
    pub rms_px: f64,
    /// `cam_b_from_cam_a` after the joint solve.
    pub b_from_a: Isometry3<f64>,
    /// Per-frame estimates left out of the initial robust average.
    pub rejected_estimates: usize,
}

/// One frame (board pose) of the rig.
#[derive(Clone, Debug)]
pub struct RigFrame {
    /// Its id.
    pub id: String,
    /// The board pose in the rig frame.
    pub rig_from_board: Isometry3<f64>,
    /// The cameras that saw it (indices).
    pub cameras: Vec<usize>,
}

/// A camera's view of a frame that the joint solve left out: it disagrees with the other cameras' views of the
/// same frame (the board moved between their exposures, unsynchronised or mislabelled frames).
#[derive(Clone, Debug)]
pub struct RigInconsistentView {
    /// The frame's id.
    pub frame: String,
    /// The camera (index).
    pub camera: usize,
    /// RMS of its corners when it was left out, pixels.
    pub rms_px: f64,
    /// Median RMS of the views in that solve, pixels.
    pub median_px: f64,
}

/// A rig calibration.
#[derive(Clone, Debug)]
pub struct RigCalibration {
    /// The cameras, in input order.
    pub cameras: Vec<RigCameraResult>,
    /// Every pair of cameras with common frames.
    pub pairs: Vec<RigPair>,
    /// The frames in the joint solve.
    pub frames: Vec<RigFrame>,
    /// The spanning tree's edges `(parent, child)` used to chain the starting poses.
    pub tree: Vec<(usize, usize)>,
    /// RMS over all corners of the joint solve, pixels.
    pub rms_px: f64,
    /// RMS of the same corners at the start of the joint solve, pixels.
    pub initial_rms_px: f64,
    /// Estimated standard deviation of a corner coordinate, pixels.
    pub sigma_px: f64,
    /// Iterations of the joint solve.
    pub iterations: usize,
    /// Whether it met a convergence test.
    pub converged: bool,
    /// The test that stopped it.
    pub reason: String,
    /// Total time, milliseconds.
    pub ms: f64,
    /// The robust loss of the joint solve.
    pub loss: Loss,
    /// Views left out of the joint solve because they disagree with the other cameras' views of their frame.
    pub inconsistent_views: Vec<RigInconsistentView>,
    /// Things worth knowing that did not stop the calibration.
    pub warnings: Vec<String>,
}

/// The angle of the rotation `a^T b`, radians.
fn rotation_distance(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = ((a.transpose() * b).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos()
}

/// The median (NaN for no values).
fn median(values: &[f64]) -> f64 {
    crate::stats::median(values).unwrap_or(f64::NAN)
}

/// Robust average of rigid transforms: chordal mean of the rotations after rejecting outliers, per-axis median
/// of the translations of the kept ones. Returns the average and how many were rejected.
fn robust_average(estimates: &[Transform]) -> (Transform, usize) {
    let mean = |set: &[&Transform]| {
        nearest_rotation(&set.iter().fold(Matrix3::zeros(), |acc, e| acc + e.rot)).unwrap_or_else(Matrix3::identity)
    };
    let all: Vec<&Transform> = estimates.iter().collect();
    let first = mean(&all);
    let dist: Vec<f64> = estimates.iter().map(|e| rotation_distance(&first, &e.rot)).collect();
    let limit = (ROTATION_OUTLIER_FACTOR * median(&dist)).max(MIN_ROTATION_OUTLIER_RAD);
    let kept: Vec<&Transform> = estimates.iter().zip(&dist).filter(|(_, &d)| d <= limit).map(|(e, _)| e).collect();
    let kept = if kept.is_empty() { all } else { kept };
    let rot = mean(&kept);
    let t = Vector3::from_fn(|i, _| median(&kept.iter().map(|e| e.t[i]).collect::<Vec<_>>()));
    (Transform { rot, t }, estimates.len() - kept.len())
}

/// The joint problem: the observation model with the chain `[Frame(f)]` for camera 0 and
/// `[Global(c - 1), Frame(f)]` (`cam_c_from_rig * rig_from_board`) for camera `c`.
struct Joint<'a> {
    problem: Problem<'a>,
    /// Per observation, its camera and frame.
    obs: Vec<(usize, usize)>,
    cameras: usize,
    frames: usize,
}

/// What [`Joint::consistency`] found.
struct Consistency {
    /// Candidate culprits (observation indices).
    candidates: Vec<usize>,
    /// RMS of every observation, pixels (0 for one left out).
    rms: Vec<f64>,
    /// Median of those, pixels.
    median: f64,
    /// Whether each observation's camera can spare it.
    spare: Vec<bool>,
}

impl Joint<'_> {
    /// Whether the solve at `s` is consistent: `None` when no camera's view of a frame has an RMS above
    /// [`VIEW_OUTLIER_FACTOR`] times the median RMS of the views and [`VIEW_OUTLIER_MIN_PX`] (in a frame another
    /// camera saw too: a frame seen by one camera cannot disagree; the mono calibration judged it). Otherwise the
    /// candidates for the culprit: the views above twice the median in frames other cameras saw, worst first (at
    /// most [`MAX_CULPRIT_CANDIDATES`]).
    fn consistency(&self, s: &State) -> Option<Consistency> {
        let mut rms = Vec::with_capacity(self.obs.len());
        let mut seen_by = vec![0usize; self.frames];
        for (k, (o, &(_, frame))) in self.problem.observations().iter().zip(&self.obs).enumerate() {
            let (mut s2, mut n) = (0.0, 0);
            for (r, &on) in self.problem.residuals(s, k).iter().zip(&o.active) {
                if let (Some(r), true) = (r, on) {
                    s2 += r.norm_squared();
                    n += 1;
                }
            }
            if n > 0 {
                seen_by[frame] += 1;
            }
            rms.push((n > 0).then(|| (s2 / n as f64).sqrt()));
        }
        let sorted: Vec<f64> = rms.iter().flatten().copied().collect();
        if sorted.len() < 3 {
            return None;
        }
        let median = median(&sorted);
        let limit = (VIEW_OUTLIER_FACTOR * median).max(VIEW_OUTLIER_MIN_PX);
        let shared = |k: usize| seen_by[self.obs[k].1] >= 2;
        if !rms.iter().enumerate().any(|(k, r)| r.is_some_and(|r| r > limit) && shared(k)) {
            return None;
        }
        // Per camera, its views left, and those in frames another camera saw: leaving a view out must keep
        // MIN_VIEWS_LEFT views and one shared frame (else its intrinsics or cam_from_rig would be undetermined).
        let (mut views, mut shared_views) = (vec![0usize; self.cameras], vec![0usize; self.cameras]);
        for (k, (&(camera, _), r)) in self.obs.iter().zip(&rms).enumerate() {
            if r.is_some() {
                views[camera] += 1;
                shared_views[camera] += usize::from(shared(k));
            }
        }
        let mut candidates: Vec<usize> =
            (0..self.obs.len()).filter(|&k| shared(k) && rms[k].is_some_and(|r| r > 2.0 * median)).collect();
        candidates.sort_by(|&a, &b| rms[b].unwrap_or(0.0).total_cmp(&rms[a].unwrap_or(0.0)));
        candidates.truncate(MAX_CULPRIT_CANDIDATES);
        let spare = self.obs.iter().map(|&(c, _)| views[c] > MIN_VIEWS_LEFT && shared_views[c] >= 2).collect();
        Some(Consistency { candidates, rms: rms.iter().map(|r| r.unwrap_or(0.0)).collect(), median, spare })
    }

    /// The mean squared corner residual (pixels^2) of the solve without observation `k`, from `s`; `None` when
    /// it cannot be evaluated.
    fn mean_square_without(&mut self, k: usize, s: &State, max_iterations: usize) -> Option<f64> {
        let saved = std::mem::take(&mut self.problem.observations_mut()[k].active);
        self.problem.observations_mut()[k].active = vec![false; saved.len()];
        let corners = self.problem.corners();
        let run = self.problem.solve(s.clone(), max_iterations.min(CULPRIT_ITERATIONS));
        self.problem.observations_mut()[k].active = saved;
        let run = run.ok()?;
        (!run.residuals.is_empty()).then(|| 2.0 * run.final_cost / corners.max(1) as f64)
    }

    /// Leaves observation `k` out of the solve.
    fn leave_out(&mut self, k: usize) {
        self.problem.observations_mut()[k].active.iter_mut().for_each(|a| *a = false);
    }
}

/// Calibrates a rig of cameras (see the module documentation).
pub fn calibrate_rig(cameras: &[RigCameraInput], options: &RigOptions) -> Result<RigCalibration> {
    let t0 = Instant::now();
    options.loss.check()?;
    if !options.ports.is_empty() && options.ports.len() != cameras.len() {
        return Err(Error::InvalidArgument(format!(
            "{} ports given for {} cameras (one per camera, None for one in air)",
            options.ports.len(),
            cameras.len()
        )));
    }
    let port_of = |ci: usize| options.ports.get(ci).copied().flatten();
    if let Some(ci) =
        (0..cameras.len()).find(|&ci| options.held.get(ci).is_some_and(|h| h.is_some()) && port_of(ci).is_none())
    {
        return Err(Error::InvalidArgument(format!(
            "camera {}: held intrinsics are for a camera behind a port (a refit from air); it has none",
            cameras[ci].name
        )));
    }
    if cameras.len() < 2 {
        return Err(Error::InvalidArgument(format!("a rig needs at least 2 cameras, got {}", cameras.len())));
    }
    for (i, c) in cameras.iter().enumerate() {
        if let Some(d) = cameras[..i].iter().find(|d| d.name == c.name) {
            return Err(Error::InvalidArgument(format!("two cameras are named '{}'", d.name)));
        }
        let mut ids: Vec<&str> = c.views.iter().map(|v| v.frame.as_str()).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::InvalidArgument(format!("camera {}: two views have the frame id '{}'", c.name, w[0])));
        }
        if c.views.is_empty() {
            return Err(Error::RigCamera {
                camera: c.name.clone(),
                source: Box::new(Error::InvalidArgument("no views (no board was found in any of its images)".into())),
            });
        }
    }

    // 1. Mono calibrations.
    let mut monos = Vec::with_capacity(cameras.len());
    for c in cameras {
        let views: Vec<CalibView> = c.views.iter().map(|v| v.view.clone()).collect();
        let cal = calibrate(&views, &c.options)
            .map_err(|e| Error::RigCamera { camera: c.name.clone(), source: Box::new(e) })?;
        monos.push(cal);
    }

    // Frames: every id with at least one used view.
    let mut frame_index: BTreeMap<String, usize> = BTreeMap::new();
    let mut frame_ids: Vec<String> = Vec::new();
    // Per camera: frame index -> (view index, cam_from_board).
    let mut seen: Vec<BTreeMap<usize, (usize, Transform)>> = vec![BTreeMap::new(); cameras.len()];
    for (ci, (c, cal)) in cameras.iter().zip(&monos).enumerate() {
        for (vi, (v, r)) in c.views.iter().zip(&cal.views).enumerate() {
            let (true, Some(pose)) = (r.used, r.cam_from_board.as_ref()) else { continue };
            let next = frame_ids.len();
            let f = *frame_index.entry(v.frame.clone()).or_insert(next);
            if f == next {
                frame_ids.push(v.frame.clone());
            }
            seen[ci].insert(f, (vi, Transform::from_isometry(pose)));
        }
    }

    // 2. Pairwise relative poses.
    let n = cameras.len();
    let mut edges: BTreeMap<(usize, usize), (usize, Transform, usize)> = BTreeMap::new();
    for i in 0..n {
        for j in i + 1..n {
            let est: Vec<Transform> = seen[i]
                .iter()
                .filter_map(|(f, (_, pi))| {
                    let (_, pj) = seen[j].get(f)?;
                    // cam_j_from_cam_i = cam_j_from_board * board_from_cam_i
                    let rot = pj.rot * pi.rot.transpose();
                    Some(Transform { rot, t: pj.t - rot * pi.t })
                })
                .collect();
            if !est.is_empty() {
                let (avg, rejected) = robust_average(&est);
                edges.insert((i, j), (est.len(), avg, rejected));
            }
        }
    }

    // 3. Spanning tree from camera 0, best-connected edges first.
    let mut cam_from_rig: Vec<Option<Transform>> = vec![None; n];
    cam_from_rig[0] = Some(Transform::identity());
    let mut tree = Vec::new();
    loop {
        let mut best: Option<(usize, usize, usize, Transform)> = None;
        for (&(i, j), &(count, rel, _)) in &edges {
            // rel = cam_j_from_cam_i
            let cand = match (cam_from_rig[i], cam_from_rig[j]) {
                (Some(ei), None) => Some((i, j, Transform { rot: rel.rot * ei.rot, t: rel.rot * ei.t + rel.t })),
                (None, Some(ej)) => {
                    let inv_rot = rel.rot.transpose();
                    let inv_t = -(inv_rot * rel.t);
                    Some((j, i, Transform { rot: inv_rot * ej.rot, t: inv_rot * ej.t + inv_t }))
                }
                _ => None,
            };
            if let Some((p, c, e)) = cand {
                if best.as_ref().is_none_or(|b| count > b.2) {
                    best = Some((p, c, count, e));
                }
            }
        }
        let Some((p, c, _, e)) = best else { break };
        cam_from_rig[c] = Some(e);
        tree.push((p, c));
    }
    if cam_from_rig.iter().any(|e| e.is_none()) {
        let missing: Vec<&str> =
            (0..n).filter(|&i| cam_from_rig[i].is_none()).map(|i| cameras[i].name.as_str()).collect();
        let reached: Vec<&str> =
            (0..n).filter(|&i| cam_from_rig[i].is_some()).map(|i| cameras[i].name.as_str()).collect();
        return Err(Error::RigDisconnected { disconnected: missing.join(", "), connected: reached.join(", ") });
    }
    let extr: Vec<Transform> = cam_from_rig.into_iter().map(|e| e.unwrap_or_else(Transform::identity)).collect();

    // Frame starts: from the first camera that saw it.
    let mut frames0 = Vec::with_capacity(frame_ids.len());
    let mut frame_cams: Vec<Vec<usize>> = vec![Vec::new(); frame_ids.len()];
    for (ci, s) in seen.iter().enumerate() {
        for &f in s.keys() {
            frame_cams[f].push(ci);
        }
    }
    for (f, cams) in frame_cams.iter().enumerate() {
        let c = cams[0];
        let (_, p) = seen[c][&f];
        let e = &extr[c];
        // rig_from_board = rig_from_cam * cam_from_board
        let rot = e.rot.transpose() * p.rot;
        frames0.push(Transform { rot, t: e.rot.transpose() * (p.t - e.t) });
    }

    // 4. Joint solve.
    let mut blocks = Vec::with_capacity(n);
    let mut start_params = Vec::with_capacity(n);
    for (ci, (c, mono)) in cameras.iter().zip(&monos).enumerate() {
        let Some(port) = port_of(ci) else {
            let layout = ParamLayout::new(c.options.model, &c.options.fixed, c.options.aspect)?;
            blocks.push(CameraBlock { model: c.options.model.model(), layout });
            start_params.push(mono.camera.params.clone());
            continue;
        };
        let in_camera = |e: Error| Error::RigCamera { camera: c.name.clone(), source: Box::new(e) };
        let held = options.held.get(ci).cloned().flatten();
        let mut base = match &held {
            Some(h) => {
                if h.model != c.options.model || (h.width, h.height) != (c.options.width, c.options.height) {
                    return Err(in_camera(Error::InvalidArgument(format!(
                        "the intrinsics to hold are a {} {}x{}, the camera's images a {} {}x{}",
                        h.model, h.width, h.height, c.options.model, c.options.width, c.options.height
                    ))));
                }
                h.clone()
            }
            None => housed::joint_start(&mono.camera, port.magnification()).map_err(in_camera)?,
        };
        // Parameters fixed at a value keep it.
        for f in &c.options.fixed {
            if let (Some(v), Some(i)) = (f.value, base.model.param_names().iter().position(|n| *n == f.name)) {
                base.params[i] = v;
            }
        }
        let start = HousedCamera { camera: base, port: Some(port) };
        let (model, params, names) = start.solver_model().map_err(in_camera)?;
        let free = housed::PortCalibOptions::port_only(&port).free;
        let mut fixed = c.options.fixed.clone();
        if held.is_some() {
            fixed.extend(c.options.model.param_names().iter().map(|n| FixedParam::new(n)));
        }
        let nb = c.options.model.num_params();
        fixed.extend(names[nb..].iter().filter(|n| !free.iter().any(|f| f == *n)).map(|n| FixedParam::new(n)));
        let layout = ParamLayout::named(c.options.model.name(), &names, &fixed, c.options.aspect)?;
        blocks.push(CameraBlock { model, layout });
        start_params.push(params);
    }
    let mut observations = Vec::new();
    let mut obs_index = Vec::new();
    for (ci, s) in seen.iter().enumerate() {
        for (&f, &(vi, _)) in s {
            let v = &cameras[ci].views[vi].view;
            let r = &monos[ci].views[vi];
            let mut active = vec![true; v.image.len()];
            for &k in &r.dropped_corners {
                if let Some(a) = active.get_mut(k) {
                    *a = false;
                }
            }
            let chain = if ci == 0 { vec![Link::Frame(f)] } else { vec![Link::Global(ci - 1), Link::Frame(f)] };
            observations.push(Observation { camera: ci, chain, object: &v.object, image: &v.image, active });
            obs_index.push((ci, f));
        }
    }
    let problem = Problem::new(blocks, observations, n - 1, frame_ids.len(), options.loss)?;
    let mut joint = Joint { problem, obs: obs_index, cameras: n, frames: frame_ids.len() };
    let mut state = State { params: start_params, globals: extr[1..].to_vec(), frames: frames0 };
    let corners = joint.problem.corners().max(1) as f64;
    // Solve; while a camera's view of a frame disagrees with the other cameras' views of it, leave it out (worst
    // first) and solve again.
    let mut inconsistent = Vec::new();
    let mut kept_inconsistent = None;
    let mut first_initial_cost = None;
    let solution = loop {
        let run = joint.problem.solve(state, options.max_iterations)?;
        if run.residuals.is_empty() {
            return Err(Error::Degenerate(
                "a corner does not project at the start of the rig solve (inconsistent cameras?)".into(),
            ));
        }
        first_initial_cost.get_or_insert(run.initial_cost);
        state = run.state.clone();
        let Some(check) = joint.consistency(&state) else { break run };
        // The culprit is the view whose removal leaves the most consistent solve (a camera with few views can
        // bend towards a bad view of its own, so that the largest residuals are then in other cameras' views).
        let Some((k, _)) = check
            .candidates
            .iter()
            .filter_map(|&k| joint.mean_square_without(k, &state, options.max_iterations).map(|c| (k, c)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            break run;
        };
        let ((camera, frame), rms_px, median_px) = (joint.obs[k], check.rms[k], check.median);
        let view = RigInconsistentView { frame: frame_ids[frame].clone(), camera, rms_px, median_px };
        if !check.spare[k] || inconsistent.len() >= joint.obs.len() / MAX_INCONSISTENT_FRACTION {
            kept_inconsistent = Some(view);
            break run;
        }
        joint.leave_out(k);
        inconsistent.push(view);
    };
    let (iterations, converged, reason) = (solution.iterations, solution.converged, solution.reason.clone());
    let initial_cost = first_initial_cost.unwrap_or(f64::INFINITY);
    let kept_inconsistent = kept_inconsistent.map(|v| {
        format!(
            "camera {}'s view of frame {} disagrees with the other cameras' views of it (RMS {:.3} px, median of all \
             views {:.3} px) but is kept: the camera cannot spare it (its last 3 views or last shared frame), or a \
             quarter of the views are out already (did the board move between exposures, or are the frames \
             mismatched?)",
            cameras[v.camera].name, v.frame, v.rms_px, v.median_px
        )
    });

    // Covariance of the reduced unknowns: pseudo-inverse of the undamped Schur complement.
    let cov = solution.cov_global.clone().ok_or_else(|| {
        Error::Degenerate("a frame's board pose is not determined by its corners (singular block)".into())
    })?;
    let dof = (2 * joint.problem.corners()).saturating_sub(joint.problem.num_unknowns());
    let sigma2 = if dof > 0 { 2.0 * solution.final_cost / dof as f64 } else { 0.0 };

    // Residual figures.
    let res = &solution.residuals;
    let mut per_cam = vec![(0.0, 0usize, 0usize); n];
    let mut per_frame_cam: BTreeMap<(usize, usize), (f64, usize)> = BTreeMap::new();
    for ((o, &(camera, frame)), r) in joint.problem.observations().iter().zip(&joint.obs).zip(res) {
        let mut s2 = 0.0;
        let mut k = 0;
        for (r, &on) in r.iter().zip(&o.active) {
            if let (Some(r), true) = (r, on) {
                s2 += r.norm_squared();
                k += 1;
            }
        }
        if k == 0 {
            // Left out (inconsistent with the other cameras).
            continue;
        }
        per_cam[camera].0 += s2;
        per_cam[camera].1 += k;
        per_cam[camera].2 += 1;
        per_frame_cam.insert((frame, camera), (s2, k));
    }
    let total: (f64, usize) = per_cam.iter().fold((0.0, 0), |a, c| (a.0 + c.0, a.1 + c.1));
    let rms = |s: f64, k: usize| if k > 0 { (s / k as f64).sqrt() } else { f64::NAN };

    let mut results = Vec::with_capacity(n);
    for (ci, (c, mono)) in cameras.iter().zip(monos).enumerate() {
        let full = joint.problem.camera_covariance(&cov, ci) * sigma2;
        let std: Vec<f64> = (0..full.nrows()).map(|i| full[(i, i)].max(0.0).sqrt()).collect();
        let cam_from_rig_std = match ci {
            0 => [0.0; 6],
            _ => {
                let g = joint.problem.global_covariance(&cov, ci - 1);
                std::array::from_fn(|d| (g[(d, d)] * sigma2).max(0.0).sqrt())
            }
        };
        let nb = c.options.model.num_params();
        let camera = Camera::new(c.options.model, state.params[ci][..nb].to_vec(), c.options.width, c.options.height)?;
        let (port, port_std) = match port_of(ci) {
            None => (None, Vec::new()),
            Some(p) => {
                let housed = HousedCamera { camera: camera.clone(), port: Some(p) }
                    .with_solver_params(&state.params[ci])
                    .map_err(|e| Error::RigCamera { camera: c.name.clone(), source: Box::new(e) })?;
                let names = housed.solver_model()?.2;
                let layout = &joint.problem.cameras()[ci].layout;
                let stds =
                    (nb..names.len()).filter(|&i| !layout.held[i]).map(|i| (names[i].to_string(), std[i])).collect();
                (housed.port, stds)
            }
        };
        let std = std[..nb].to_vec();
        let cam_from_rig = if ci == 0 { Transform::identity() } else { state.globals[ci - 1] };
        let seen = (0..joint.frames).filter(|&f| per_frame_cam.contains_key(&(f, ci)));
        let projection = ProjectionCovariance::for_rig_camera(
            sigma2,
            cov.clone(),
            joint.problem.camera_selector(ci),
            (ci > 0).then(|| joint.problem.global_selector(ci - 1)),
            cam_from_rig,
            seen.map(|f| (state.frames[f], solution.frame_blocks.get(f).cloned().flatten())),
        )
        .filter(|_| port.is_none());
        results.push(RigCameraResult {
            name: c.name.clone(),
            camera,
            std,
            cam_from_rig: if ci == 0 { Isometry3::identity() } else { state.globals[ci - 1].to_isometry() },
            cam_from_rig_std,
            rms_px: rms(per_cam[ci].0, per_cam[ci].1),
            frames_used: per_cam[ci].2,
            corners_used: per_cam[ci].1,
            mono,
            projection,
            port,
            port_std,
        });
    }
    let mut pairs = Vec::new();
    for (&(a, b), &(count, _, rejected)) in &edges {
        let (mut s2, mut k) = (0.0, 0);
        for (f, cams) in frame_cams.iter().enumerate() {
            if cams.contains(&a) && cams.contains(&b) {
                for c in [a, b] {
                    if let Some(&(s, kk)) = per_frame_cam.get(&(f, c)) {
                        s2 += s;
                        k += kk;
                    }
                }
            }
        }
        let b_from_a = results[b].cam_from_rig * results[a].cam_from_rig.inverse();
        pairs.push(RigPair { a, b, common_frames: count, rms_px: rms(s2, k), b_from_a, rejected_estimates: rejected });
    }
    let frames = frame_ids
        .into_iter()
        .zip(&state.frames)
        .zip(frame_cams)
        .enumerate()
        .map(|(fi, ((id, f), cams))| RigFrame {
            id,
            rig_from_board: f.to_isometry(),
            cameras: cams.into_iter().filter(|&c| per_frame_cam.contains_key(&(fi, c))).collect(),
        })
        .collect();
    let mut warnings: Vec<String> = kept_inconsistent.into_iter().collect();
    for v in &inconsistent {
        warnings.push(format!(
            "camera {}'s view of frame {} disagrees with the other cameras' views of it (RMS {:.3} px, median of \
             all views {:.3} px): left out of the joint solve (did the board move between exposures, or are the \
             frames mismatched?)",
            cameras[v.camera].name, v.frame, v.rms_px, v.median_px
        ));
    }
    if !converged {
        warnings.push(format!("the rig solver did not converge: {reason}"));
    }
    Ok(RigCalibration {
        cameras: results,
        pairs,
        frames,
        tree,
        rms_px: rms(total.0, total.1),
        initial_rms_px: (2.0 * initial_cost / corners).sqrt(),
        sigma_px: sigma2.sqrt(),
        iterations,
        converged,
        reason,
        ms: t0.elapsed().as_secs_f64() * 1e3,
        loss: options.loss,
        inconsistent_views: inconsistent,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn robust_average_rejects_an_outlier() {
        let truth = Rotation3::from_euler_angles(0.1, -0.2, 0.3).into_inner();
        let t = Vector3::new(-0.1, 0.002, 0.01);
        let mut est: Vec<Transform> = (0..9)
            .map(|i| {
                let s = 1e-4 * (i as f64 - 4.0);
                Transform {
                    rot: Rotation3::new(Vector3::new(s, -s, 0.5 * s)).into_inner() * truth,
                    t: t + Vector3::repeat(s),
                }
            })
            .collect();
        est.push(Transform { rot: Rotation3::new(Vector3::new(0.3, 0.0, 0.0)).into_inner() * truth, t: t * 3.0 });
        let (avg, rejected) = robust_average(&est);
        assert_eq!(rejected, 1);
        assert!(rotation_distance(&avg.rot, &truth) < 1e-6);
        assert!((avg.t - t).norm() < 1e-9);
    }

    #[test]
    fn frame_ids() {
        assert_eq!(frame_id("images/left07.jpg", FrameMatch::Number).unwrap(), "7");
        assert_eq!(frame_id("right7.png", FrameMatch::Number).unwrap(), "7");
        assert_eq!(frame_id("cam3_000.png", FrameMatch::Number).unwrap(), "0");
        assert_eq!(frame_id("cam0/0007.png", FrameMatch::Name).unwrap(), "0007");
        assert!(frame_id("left.png", FrameMatch::Number).is_err());
    }
}
