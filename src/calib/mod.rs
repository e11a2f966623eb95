//! Mono calibration: Zhang's initialisation, then Levenberg-Marquardt over the camera and every board pose.
//!
//! [`calibrate`] takes views ([`CalibView`]: planar board points and their measured pixels) and
//! [`CalibOptions`], and returns a [`Calibration`]: the camera, parameter standard deviations and covariance,
//! per-view poses, residuals and outlier flags. The steps, one file each:
//! 1. `homography`: a normalised-DLT homography per view. A view whose corners do not fit any plane's image
//!    (corners in the wrong order) is set aside as an outlier, with the reason.
//! 2. `zhang`: the closed-form intrinsics (with skew, or with the constraints asked for) and the board poses;
//!    degenerate views (all fronto-parallel) stop here with [`Error::Degenerate`]; data that leave parameters
//!    undetermined after the solve stop with [`Error::DegenerateSolve`], which carries where the solver stopped.
//!    When the closed form's solution is no camera (homographies of strongly distorted views that fit no
//!    pinhole), the start is the best of [`FOCAL_SCAN_STEPS`] focal lengths instead, with a warning.
//! 3. `distortion`: the linear start of `k1 k2` with the camera and poses of step 2 (Zhang 1998 eq. 13), one
//!    Gauss-Newton step of the observation model with the poses known. A model with alternative starts in its
//!    registry row (double sphere) is then solved once from each start, and the one that ends clearly lowest goes
//!    on ([`ALTERNATIVE_START_GAIN`]).
//! 4. [`observation`]: Levenberg-Marquardt over the observation model configured for one camera (every view's
//!    chain is its board pose, `[Frame(view)]`), the pose blocks eliminated by a Schur complement, fixed and
//!    tied parameters ([`params`]) and an optional robust [`Loss`]. The rig solver ([`rig`]) is another
//!    configuration of the same model, and so is hand-eye calibration.
//! 5. `outliers`: views and corners whose residuals stand out are flagged; by default outlier views are set
//!    aside and the solve is repeated (reported as `used: false` with the reason), outlier corners are only
//!    flagged. Nothing is dropped without a trace in the result.
//! 6. Covariance: the inverse of the undamped normal equations (Schur complement) times the residual variance
//!    `sum |r|^2 / (2 N - n)` (N corners, n free parameters including 6 per pose).
//!
//! Skew: the pinhole models of the registry have none, and then the skew is zero throughout. The model
//! `pinhole-k1k2-skew` has one (`skew`, Zhang's gamma): it is estimated, or held at zero when fixed.

pub mod corner_files;
pub mod detections;
mod distortion;
pub mod figures;
pub mod fixed;
pub mod handeye;
mod homography;
pub mod housed;
pub mod loss;
pub mod observation;
mod outliers;
pub mod params;
pub mod report;
pub mod rig;
mod schur;
pub mod uncertainty;
mod zhang;

#[cfg(test)]
mod tests;

use std::time::Instant;

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector2, Vector3};

pub use detections::{views_from_detections, DetectedViews};
pub use loss::Loss;
pub use outliers::{CORNER_OUTLIER_MIN_PX, CORNER_OUTLIER_SIGMAS, VIEW_OUTLIER_FACTOR, VIEW_OUTLIER_MIN_PX};
pub use params::{FixedParam, ParamLayout};
pub use report::CalibReport;
pub use zhang::{ZhangConstraints, ZhangIntrinsics, MIN_CONDITION};

use crate::camera::{Camera, ModelKind, PinholeStart};
use crate::error::{Error, PartialSolve, Result};
use crate::transform::Transform;
use observation::{CameraBlock, Link, Observation, Problem, Solution, State};

/// Fewest usable views for a calibration.
pub const MIN_VIEWS: usize = 3;
/// Fewest corners in a view.
pub const MIN_CORNERS_PER_VIEW: usize = homography::MIN_POINTS;
/// A view whose homography residual exceeds this fraction of its corners' extent in the image cannot be the
/// image of a plane with its corners in order; it is set aside before the closed form.
pub const HOMOGRAPHY_OUTLIER_FRACTION: f64 = 0.05;
/// Board points farther than this from the plane z = 0 (in units of the board's extent) are refused.
const PLANAR_TOLERANCE: f64 = 1e-9;
/// Default iteration limit of the solver.
pub const DEFAULT_MAX_ITERATIONS: usize = 100;
/// Most solve rounds (each after setting outliers aside).
const MAX_ROUNDS: usize = 5;
/// A parameter takes part in an undetermined direction when its (scaled) component exceeds this.
const NULL_PARTICIPATION: f64 = 0.05;
/// An alternative start of a model ([`crate::camera::ModelInfo::alternative_starts`]) replaces the start when its
/// first solve ends with a cost lower by more than this fraction.
pub const ALTERNATIVE_START_GAIN: f64 = 1e-4;
/// When the relative standard deviation of a focal length exceeds this the focal length is not observable.
pub const MAX_FOCAL_REL_STD: f64 = 0.1;

/// One view: board points (board frame, metres or any unit, `z = 0`) and their measured pixels, in the same order.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibView {
    /// Name for reports (the image file, or the corner file).
    pub name: String,
    /// Board points, board frame; all with `z = 0`.
    pub object: Vec<Vector3<f64>>,
    /// Measured pixels (pixel centres at integers, top-left pixel at (0, 0)).
    pub image: Vec<Vector2<f64>>,
}

/// What to estimate and how.
#[derive(Clone, Debug)]
pub struct CalibOptions {
    /// The camera model.
    pub model: ModelKind,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Parameters held fixed. Without a value: `cx`, `cy` at the image centre `((W - 1) / 2, (H - 1) / 2)`,
    /// `skew` and distortion coefficients at 0, `fx`, `fy` at the closed-form estimate.
    pub fixed: Vec<FixedParam>,
    /// `fy / fx` held at this ratio.
    pub aspect: Option<f64>,
    /// The robust loss.
    pub loss: Loss,
    /// Set outlier views aside and solve again (default); otherwise they are only flagged.
    pub drop_outlier_views: bool,
    /// Set outlier corners aside and solve again; by default they are only flagged.
    pub drop_outlier_corners: bool,
    /// Iteration limit of each solve.
    pub max_iterations: usize,
    /// Starting parameters (model order) instead of the closed form.
    pub initial: Option<Vec<f64>>,
}

impl CalibOptions {
    /// Defaults for a model and image size: nothing fixed, squared loss, outlier views set aside.
    pub fn new(model: ModelKind, width: u32, height: u32) -> Self {
        CalibOptions {
            model,
            width,
            height,
            fixed: Vec::new(),
            aspect: None,
            loss: Loss::Squared,
            drop_outlier_views: true,
            drop_outlier_corners: false,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            initial: None,
        }
    }
}

/// The outcome for one view.
#[derive(Clone, Debug)]
pub struct ViewResult {
    /// The view's name.
    pub name: String,
    /// Whether the view took part in the final solve.
    pub used: bool,
    /// Whether it was flagged as an outlier.
    pub outlier: bool,
    /// Why it was not used or was flagged.
    pub note: Option<String>,
    /// The board pose (for a view set aside: refitted with the final camera), when known.
    pub cam_from_board: Option<Isometry3<f64>>,
    /// Standard deviations of the pose: rotation (radians, about the camera axes) and translation (board units).
    pub pose_std: Option<[f64; 6]>,
    /// RMS reprojection error over its corners (used corners for a used view), pixels.
    pub rms_px: Option<f64>,
    /// Per corner: projected minus measured pixel, or `None` where the corner does not project.
    pub residuals: Vec<Option<[f64; 2]>>,
    /// Corners flagged as outliers.
    pub outlier_corners: Vec<usize>,
    /// Corners left out of the solve.
    pub dropped_corners: Vec<usize>,
}

/// Solver figures.
#[derive(Clone, Debug)]
pub struct SolverInfo {
    /// Iterations of the last solve (when there was one round, with those of the first solve from the start kept,
    /// for a model with alternative starts).
    pub iterations: usize,
    /// Whether the last solve met a convergence test.
    pub converged: bool,
    /// The test that stopped it.
    pub reason: String,
    /// RMS at the start of the first solve (after the closed form and the linear distortion start), pixels.
    pub initial_rms_px: f64,
    /// Solve rounds (one more each time outliers were set aside).
    pub rounds: usize,
    /// Total time, milliseconds.
    pub ms: f64,
}

/// A calibration.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The camera.
    pub camera: Camera,
    /// Standard deviation of each parameter (model order); 0 for fixed ones, NaN for ones the views do not
    /// determine separately (see `warnings`).
    pub std: Vec<f64>,
    /// Whether each parameter was fixed (or tied to another).
    pub held: Vec<bool>,
    /// Covariance of the parameters (model order), scaled by the residual variance.
    pub covariance: DMatrix<f64>,
    /// Estimated standard deviation of a corner coordinate, pixels.
    pub sigma_px: f64,
    /// RMS reprojection error over the used corners of the used views, pixels.
    pub rms_px: f64,
    /// The closed-form start, when it was computed.
    pub zhang: Option<ZhangIntrinsics>,
    /// One entry per input view, in order.
    pub views: Vec<ViewResult>,
    /// Solver figures.
    pub solver: SolverInfo,
    /// The loss used.
    pub loss: Loss,
    /// Things worth knowing that did not stop the calibration.
    pub warnings: Vec<String>,
    /// The covariance blocks behind the projection uncertainty ([`uncertainty`]); `None` when the solve's
    /// system was singular at a view.
    pub projection: Option<uncertainty::ProjectionCovariance>,
}

impl Calibration {
    /// Number of views used.
    pub fn views_used(&self) -> usize {
        self.views.iter().filter(|v| v.used).count()
    }
}

/// Per-view state during the pipeline.
struct ViewState {
    usable: bool,
    outlier: bool,
    note: Option<String>,
    pose: Option<Transform>,
    active: Vec<bool>,
    outlier_corners: Vec<usize>,
}

/// Mono calibration as a configuration of the observation model: one camera, one frame per view, each view's
/// chain `[Frame(view)]` (`cam_from_board`).
fn mono_problem<'a>(
    model: ModelKind,
    layout: &ParamLayout,
    views: &[(&'a CalibView, &[bool])],
    loss: Loss,
) -> Result<Problem<'a>> {
    mono_problem_of(CameraBlock { model: model.model(), layout: layout.clone() }, views, loss)
}

/// The mono problem of one camera block (a registry model, or one behind a port: `housed.rs`): a frame per view,
/// the chain `[Frame(view)]`, the corners flagged active taking part.
pub(crate) fn mono_problem_of<'a>(
    camera: CameraBlock,
    views: &[(&'a CalibView, &[bool])],
    loss: Loss,
) -> Result<Problem<'a>> {
    let observations = views
        .iter()
        .enumerate()
        .map(|(f, (v, active))| Observation {
            camera: 0,
            chain: vec![Link::Frame(f)],
            object: &v.object,
            image: &v.image,
            active: active.to_vec(),
        })
        .collect();
    Problem::new(vec![camera], observations, 0, views.len(), loss)
}

/// Checks the views' shapes and numbers.
fn check_views(views: &[CalibView]) -> Result<()> {
    for v in views {
        if v.object.len() != v.image.len() {
            return Err(Error::InvalidArgument(format!(
                "view {}: {} board points but {} pixels",
                v.name,
                v.object.len(),
                v.image.len()
            )));
        }
        if let Some(k) = v.object.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::InvalidArgument(format!("view {}: board point {k} is not finite", v.name)));
        }
        if let Some(k) = v.image.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::InvalidArgument(format!("view {}: pixel {k} is not finite", v.name)));
        }
        let extent = v.object.iter().map(|p| p.xy().norm()).fold(0.0, f64::max);
        if let Some(k) = v.object.iter().position(|p| p.z.abs() > PLANAR_TOLERANCE * (1.0 + extent)) {
            return Err(Error::InvalidArgument(format!(
                "view {}: board point {k} has z = {}; board points must lie in the plane z = 0",
                v.name, v.object[k].z
            )));
        }
    }
    Ok(())
}

/// Which parameters make up a model's pinhole part, found through its registry hooks (not by name): those that
/// move its `pinhole` approximation, those that move its focal lengths, those that move its principal point, and
/// whether it has a skew.
struct PinholePart {
    /// Parameters that move the pinhole approximation.
    any: Vec<bool>,
    /// Parameters that move its focal lengths.
    focal: Vec<bool>,
    /// Parameters that move its principal point.
    centre: Vec<bool>,
    /// Whether the model has a skew.
    skew: bool,
}

impl PinholePart {
    fn of(model: ModelKind, params: &[f64]) -> Self {
        let base = model.pinhole(params);
        let n = params.len();
        let (mut any, mut focal, mut centre) = (vec![false; n], vec![false; n], vec![false; n]);
        for i in 0..n {
            let mut p = params.to_vec();
            p[i] += 1e-3 * (1.0 + p[i].abs());
            let q = model.pinhole(&p);
            focal[i] = q.fx != base.fx || q.fy != base.fy;
            centre[i] = q.cx != base.cx || q.cy != base.cy;
            any[i] = focal[i] || centre[i] || q.skew != base.skew;
        }
        let probe = PinholeStart { fx: 1.0, fy: 1.0, cx: 0.0, cy: 0.0, skew: 0.5 };
        let skew = model.start(&probe).is_some_and(|p| model.pinhole(&p).skew != 0.0);
        PinholePart { any, focal, centre, skew }
    }
}

/// Focal lengths tried by the start scan when Zhang's closed form finds no camera (`focal_scan`), spaced evenly in
/// their logarithm from [`FOCAL_SCAN_RANGE`]`.0` to `.1` times the mean image side.
pub const FOCAL_SCAN_STEPS: usize = 64;
/// See [`FOCAL_SCAN_STEPS`].
pub const FOCAL_SCAN_RANGE: (f64, f64) = (0.05, 4.0);

/// A start when Zhang's closed form finds no camera: for each of [`FOCAL_SCAN_STEPS`] focal lengths, the model's
/// start from that pinhole (principal point `pp`, square pixels or `opts.aspect`, no skew, fixed parameters at
/// their values), each view's board pose from its homography, and the RMS of the board's corners projected with
/// them; the pinhole of the lowest RMS (corners that do not project count as 1000 px). `None` when no focal
/// length lets any corner project.
fn focal_scan(
    model: ModelKind,
    views: &[(&CalibView, Matrix3<f64>)],
    pp: Vector2<f64>,
    opts: &CalibOptions,
) -> Option<PinholeStart> {
    const MISS_PX: f64 = 1000.0;
    let side = (opts.width as f64 + opts.height as f64) / 2.0;
    let (lo, hi) = (FOCAL_SCAN_RANGE.0.ln(), FOCAL_SCAN_RANGE.1.ln());
    let implementation = model.model();
    (0..FOCAL_SCAN_STEPS)
        .filter_map(|k| {
            let f = side * (lo + (hi - lo) * k as f64 / (FOCAL_SCAN_STEPS - 1) as f64).exp();
            let s = PinholeStart { fx: f, fy: f * opts.aspect.unwrap_or(1.0), cx: pp.x, cy: pp.y, skew: 0.0 };
            let mut p = model.start(&s)?;
            for fp in &opts.fixed {
                if let (Some(v), Ok(i)) = (fp.value, params::param_index(model, &fp.name)) {
                    p[i] = v;
                }
            }
            let c = model.pinhole(&p);
            let kmat = Matrix3::new(c.fx, c.skew, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0);
            let (mut sum, mut n, mut hits) = (0.0, 0usize, 0usize);
            for (v, h) in views {
                let Some(pose) = zhang::cam_from_board_from_homography(&kmat, h) else { continue };
                for (x, px) in v.object.iter().zip(&v.image) {
                    n += 1;
                    match implementation.project(&p, &(pose * nalgebra::Point3::from(*x)).coords, None) {
                        Some(q) => {
                            sum += (q - px).norm_squared();
                            hits += 1;
                        }
                        None => sum += MISS_PX * MISS_PX,
                    }
                }
            }
            (hits > 0).then(|| ((sum / n as f64).sqrt(), s))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, s)| s)
}

/// The model's parameters from a pinhole start (its registry hook).
fn start_params(model: ModelKind, s: &PinholeStart) -> Result<Vec<f64>> {
    model.start(s).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "model {} cannot start from Zhang's pinhole estimate: give starting parameters",
            model.name()
        ))
    })
}

/// A layout with every parameter of the model fixed (pose-only refits).
fn all_fixed(model: ModelKind) -> Result<ParamLayout> {
    ParamLayout::new(model, &model.param_names().iter().map(|n| FixedParam::new(n)).collect::<Vec<_>>(), None)
}

/// Refits one view's pose with the camera fixed, using the active corners.
fn refit_pose(
    model: ModelKind,
    params: &[f64],
    view: &CalibView,
    active: &[bool],
    pose: Transform,
    opts: &CalibOptions,
) -> Option<Transform> {
    let layout = all_fixed(model).ok()?;
    let problem = mono_problem(model, &layout, &[(view, active)], opts.loss).ok()?;
    let start = State { params: vec![params.to_vec()], globals: Vec::new(), frames: vec![pose] };
    problem.solve(start, opts.max_iterations).ok()?.state.frames.first().copied()
}

/// The outlier corners of a view, worst first, refitting the pose without the flagged ones after each.
fn flag_corners(
    model: ModelKind,
    params: &[f64],
    view: &CalibView,
    st: &ViewState,
    limit: f64,
    opts: &CalibOptions,
) -> Vec<usize> {
    let Some(mut pose) = st.pose else { return Vec::new() };
    let mut active = st.active.clone();
    let mut flagged = Vec::new();
    loop {
        let res = outliers::residuals(model, params, &Some(pose), view);
        let worst = res
            .iter()
            .enumerate()
            .filter(|(k, _)| active[*k])
            .map(|(k, r)| (k, r.map_or(f64::INFINITY, |r| r.norm())))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((k, e)) if e > limit && active.iter().filter(|&&a| a).count() > MIN_CORNERS_PER_VIEW => {
                flagged.push(k);
                active[k] = false;
                match refit_pose(model, params, view, &active, pose, opts) {
                    Some(p) => pose = p,
                    None => break,
                }
            }
            _ => break,
        }
    }
    flagged.sort_unstable();
    flagged
}

/// Calibrates one camera from views of a planar board (see the module documentation).
pub fn calibrate(views: &[CalibView], opts: &CalibOptions) -> Result<Calibration> {
    let t0 = Instant::now();
    opts.loss.check()?;
    if opts.width == 0 || opts.height == 0 {
        return Err(Error::InvalidArgument(format!("image size {}x{} has no pixels", opts.width, opts.height)));
    }
    check_views(views)?;
    let model = opts.model;
    let names = model.param_names();
    let layout = ParamLayout::new(model, &opts.fixed, opts.aspect)?;

    // 1. Homographies.
    let mut states: Vec<ViewState> = Vec::with_capacity(views.len());
    let mut homs: Vec<Option<Matrix3<f64>>> = Vec::with_capacity(views.len());
    for v in views {
        let mut st = ViewState {
            usable: false,
            outlier: false,
            note: None,
            pose: None,
            active: vec![true; v.image.len()],
            outlier_corners: Vec::new(),
        };
        let mut hom = None;
        if v.image.len() < MIN_CORNERS_PER_VIEW {
            st.note = Some(format!("{} corners, at least {MIN_CORNERS_PER_VIEW} are needed", v.image.len()));
        } else {
            let board: Vec<Vector2<f64>> = v.object.iter().map(|p| p.xy()).collect();
            match homography::fit_homography(&board, &v.image) {
                None => st.note = Some("the board points are collinear or the corners degenerate".into()),
                Some(h) => {
                    let extent = outliers::extent(&v.image);
                    if h.rms_px > HOMOGRAPHY_OUTLIER_FRACTION * extent {
                        st.outlier = true;
                        st.note = Some(format!(
                            "the corners do not fit the image of a plane (homography residual {:.1} px, {:.0} % of \
                             the corners' extent): corners in the wrong order?",
                            h.rms_px,
                            100.0 * h.rms_px / extent
                        ));
                    } else {
                        st.usable = true;
                        hom = Some(h.h);
                    }
                }
            }
        }
        states.push(st);
        homs.push(hom);
    }
    let too_few = |states: &[ViewState]| {
        let usable = states.iter().filter(|s| s.usable).count();
        let mut detail = String::new();
        for (v, s) in views.iter().zip(states) {
            if let (false, Some(n)) = (s.usable, &s.note) {
                detail.push_str(&format!("; {}: {n}", v.name));
            }
        }
        Error::TooFewViews { usable, needed: MIN_VIEWS, detail }
    };
    if states.iter().filter(|s| s.usable).count() < MIN_VIEWS {
        return Err(too_few(&states));
    }

    // 2. Closed form and poses, through the model's registry hooks: its parameters from a pinhole start, its
    // pinhole from its parameters. Parameters fixed without a value start where the hook puts them with the
    // principal point at the image centre ((W - 1) / 2, (H - 1) / 2).
    if !model.is_central() {
        return Err(Error::NotCentral {
            what: "the closed-form start (Zhang's homographies)",
            camera: views.first().map_or_else(String::new, |v| v.name.clone()),
            model: model.name(),
        });
    }
    let centre = PinholeStart {
        fx: 1.0,
        fy: 1.0,
        cx: (opts.width as f64 - 1.0) / 2.0,
        cy: (opts.height as f64 - 1.0) / 2.0,
        skew: 0.0,
    };
    let mut fixed_values = start_params(model, &centre)?;
    for f in &opts.fixed {
        if let Some(v) = f.value {
            fixed_values[params::param_index(model, &f.name)?] = v;
        }
    }
    let part = PinholePart::of(model, &fixed_values);
    let mut params = vec![0.0; names.len()];
    let mut closed = None;
    // Further starts of the model (its registry row), with the fixed parameters applied as to the start.
    let mut alternatives: Vec<Vec<f64>> = Vec::new();
    // Said in the warnings when the start had to be constrained.
    let mut start_note = None;
    match &opts.initial {
        Some(p) => {
            Camera::new(model, p.clone(), opts.width, opts.height)?;
            params.clone_from(p);
        }
        None => {
            let skew_held =
                (0..names.len()).any(|i| part.any[i] && layout.fixed[i] && !part.focal[i] && !part.centre[i]);
            let zero_skew = !part.skew || (skew_held && model.pinhole(&fixed_values).skew == 0.0);
            let centre_fixed = (0..names.len()).filter(|&i| part.centre[i]).all(|i| layout.fixed[i]);
            let pp = centre_fixed.then(|| {
                let c = model.pinhole(&fixed_values);
                Vector2::new(c.cx, c.cy)
            });
            let c = ZhangConstraints { zero_skew, aspect: opts.aspect, principal_point: pp };
            let hs: Vec<Matrix3<f64>> = homs.iter().flatten().copied().collect();
            let (zs, z) = match zhang::intrinsics_from_homographies(&hs, opts.width, opts.height, &c) {
                Ok(z) => (PinholeStart { fx: z.fx, fy: z.fy, cx: z.cx, cy: z.cy, skew: z.skew }, Some(z)),
                Err(zhang::Failure::NoCamera(why)) => {
                    let pp = c.principal_point.unwrap_or(Vector2::new(centre.cx, centre.cy));
                    let usable: Vec<(&CalibView, Matrix3<f64>)> =
                        views.iter().zip(&homs).filter_map(|(v, h)| Some((v, (*h)?))).collect();
                    let zs = focal_scan(model, &usable, pp, opts).ok_or(Error::Degenerate(why))?;
                    start_note = Some(format!(
                        "Zhang's closed form found no pinhole camera for these views (the plane homographies of \
                         strongly distorted views can fit none): the solve started from the focal length that \
                         fitted best among {FOCAL_SCAN_STEPS} tried ({:.1} px), with the principal point at \
                         ({:.1}, {:.1}), square pixels and no skew",
                        zs.fx, zs.cx, zs.cy
                    ));
                    (zs, None)
                }
                Err(f) => return Err(f.into()),
            };
            params = start_params(model, &zs)?;
            alternatives = model.alternative_starts(&zs);
            // Parameters fixed without a value: where the hook puts them, the focal length at Zhang's.
            let defaults = start_params(model, &PinholeStart { fx: zs.fx, fy: zs.fy, ..centre })?;
            for f in &opts.fixed {
                let i = params::param_index(model, &f.name)?;
                for p in std::iter::once(&mut params).chain(alternatives.iter_mut()) {
                    p[i] = f.value.unwrap_or(defaults[i]);
                }
            }
            if let Some((iy, ix, a)) = layout.tie {
                for p in &mut alternatives {
                    p[iy] = a * p[ix];
                }
            }
            alternatives.retain(|p| *p != params);
            alternatives.dedup();
            closed = z;
        }
    }
    if opts.initial.is_some() {
        for f in &opts.fixed {
            if let Some(v) = f.value {
                params[params::param_index(model, &f.name)?] = v;
            }
        }
    }
    if let Some((iy, ix, a)) = layout.tie {
        params[iy] = a * params[ix];
    }
    let kmat = {
        let p = model.pinhole(&params);
        Matrix3::new(p.fx, p.skew, p.cx, 0.0, p.fy, p.cy, 0.0, 0.0, 1.0)
    };
    for (st, h) in states.iter_mut().zip(&homs) {
        if let Some(h) = h {
            match zhang::cam_from_board_from_homography(&kmat, h) {
                Some(iso) => st.pose = Some(Transform::from_isometry(&iso)),
                None => {
                    st.usable = false;
                    st.note = Some("no board pose fits the corners".into());
                }
            }
        }
    }

    // 3. Linear distortion start.
    if opts.initial.is_none() {
        let obs: Vec<(&CalibView, &[bool], Transform)> = views
            .iter()
            .zip(&states)
            .filter(|(_, s)| s.usable)
            .filter_map(|(v, s)| Some((v, s.active.as_slice(), s.pose?)))
            .collect();
        distortion::linear_start(model, &mut params, &layout, &obs);
    }

    // 3b. A model with alternative starts (double sphere): a first solve from each start, the one that ends lowest
    // goes on.
    let mut initial_rms = None;
    let mut start_iterations = 0;
    if !alternatives.is_empty() {
        let used_idx: Vec<usize> = (0..views.len()).filter(|&i| states[i].usable && states[i].pose.is_some()).collect();
        if used_idx.len() >= MIN_VIEWS {
            let used: Vec<(&CalibView, &[bool])> =
                used_idx.iter().map(|&i| (&views[i], states[i].active.as_slice())).collect();
            let problem = mono_problem(model, &layout, &used, opts.loss)?;
            // The first solve from a start: (the solution, its end state).
            let solve_from = |mut p: Vec<f64>| -> Option<(Solution, State)> {
                let c = model.pinhole(&p);
                let k = Matrix3::new(c.fx, c.skew, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0);
                let poses: Vec<Transform> = used_idx
                    .iter()
                    .map(|&i| homs[i].and_then(|h| zhang::cam_from_board_from_homography(&k, &h)))
                    .map(|iso| iso.map(|iso| Transform::from_isometry(&iso)))
                    .collect::<Option<_>>()?;
                let obs: Vec<(&CalibView, &[bool], Transform)> =
                    used.iter().zip(&poses).map(|((v, a), t)| (*v, *a, *t)).collect();
                distortion::linear_start(model, &mut p, &layout, &obs);
                let start = State { params: vec![p], globals: Vec::new(), frames: poses };
                let mut sol = problem.solve(start, opts.max_iterations).ok()?;
                let end = std::mem::replace(
                    &mut sol.state,
                    State { params: Vec::new(), globals: Vec::new(), frames: Vec::new() },
                );
                Some((sol, end))
            };
            let mut solved: Vec<_> = std::iter::once(params.clone()).chain(alternatives).map(solve_from).collect();
            let primary_cost = solved[0].as_ref().map(|s| s.0.initial_cost);
            // An alternative replaces the start when it ends clearly lower, at a solution that determines every
            // parameter: in a flat valley the starts end at nearly equal costs, some where the valley's direction
            // is undetermined, and the start's own end is then kept.
            let bar = solved[0].as_ref().map_or(f64::INFINITY, |s| s.0.final_cost * (1.0 - ALTERNATIVE_START_GAIN));
            let better = (1..solved.len())
                .filter(|&k| {
                    solved[k].as_ref().is_some_and(|(sol, _)| {
                        sol.final_cost < bar && sol.cov_global.is_some() && sol.null_directions.is_empty()
                    })
                })
                .min_by(|&a, &b| {
                    let cost = |k: usize| solved[k].as_ref().map_or(f64::INFINITY, |s| s.0.final_cost);
                    cost(a).total_cmp(&cost(b))
                });
            if let Some((sol, mut end)) = solved.swap_remove(better.unwrap_or(0)) {
                params = end.params.swap_remove(0);
                for (&i, pose) in used_idx.iter().zip(end.frames) {
                    states[i].pose = Some(pose);
                }
                start_iterations = sol.iterations;
                initial_rms = primary_cost.map(|c| (2.0 * c / problem.corners().max(1) as f64).sqrt());
            }
        }
    }

    // 4-5. Solve, flag, set aside, solve again.
    let mut rounds = 0;
    let solution_and_residuals = loop {
        rounds += 1;
        let used_idx: Vec<usize> = (0..views.len()).filter(|&i| states[i].usable && states[i].pose.is_some()).collect();
        if used_idx.len() < MIN_VIEWS {
            return Err(too_few(&states));
        }
        let used: Vec<(&CalibView, &[bool])> =
            used_idx.iter().map(|&i| (&views[i], states[i].active.as_slice())).collect();
        let problem = mono_problem(model, &layout, &used, opts.loss)?;
        let poses: Vec<Transform> = used_idx.iter().filter_map(|&i| states[i].pose).collect();
        let start = State { params: vec![params.clone()], globals: Vec::new(), frames: poses };
        let mut sol = problem.solve(start, opts.max_iterations)?;
        if initial_rms.is_none() {
            initial_rms = Some((2.0 * sol.initial_cost / problem.corners().max(1) as f64).sqrt());
        }
        params.clone_from(&sol.state.params[0]);
        for (&i, p) in used_idx.iter().zip(&sol.state.frames) {
            states[i].pose = Some(*p);
        }
        let residuals: Vec<Vec<Option<Vector2<f64>>>> = if sol.residuals.len() == used_idx.len() {
            std::mem::take(&mut sol.residuals)
        } else {
            used_idx.iter().map(|&i| outliers::residuals(model, &params, &states[i].pose, &views[i])).collect()
        };
        let actives: Vec<&[bool]> = used_idx.iter().map(|&i| states[i].active.as_slice()).collect();
        let flags = outliers::find(&residuals, &actives);
        let mut changed = false;
        for (k, &i) in used_idx.iter().enumerate() {
            states[i].outlier_corners = if flags.corners[k].is_empty() || flags.views[k].is_some() {
                flags.corners[k].clone()
            } else {
                flag_corners(model, &params, &views[i], &states[i], flags.corner_limit, opts)
            };
            if let Some(why) = &flags.views[k] {
                states[i].outlier = true;
                if opts.drop_outlier_views && rounds < MAX_ROUNDS {
                    states[i].usable = false;
                    states[i].note = Some(format!("set aside as an outlier: {why}"));
                    changed = true;
                } else {
                    states[i].note = Some(format!("outlier: {why}"));
                }
            }
            if opts.drop_outlier_corners && rounds < MAX_ROUNDS && !states[i].outlier_corners.is_empty() {
                for c in states[i].outlier_corners.clone() {
                    if states[i].active[c] {
                        states[i].active[c] = false;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break (sol, used_idx, residuals);
        }
    };
    let (solution, used_idx, used_residuals) = solution_and_residuals;
    let mut final_res: Vec<Option<Vec<Option<Vector2<f64>>>>> = vec![None; views.len()];
    for (&i, r) in used_idx.iter().zip(used_residuals) {
        final_res[i] = Some(r);
    }

    // 6. Covariance.
    let mut used_corners = 0usize;
    let mut sum_sq = 0.0;
    for &i in &used_idx {
        let res = final_res[i].as_deref().unwrap_or(&[]);
        for (r, &on) in res.iter().zip(&states[i].active) {
            if let (Some(r), true) = (r, on) {
                sum_sq += r.norm_squared();
                used_corners += 1;
            }
        }
    }
    let n_free = layout.num_free() + 6 * used_idx.len();
    let dof = (2 * used_corners).saturating_sub(n_free);
    let rms_px = (sum_sq / used_corners.max(1) as f64).sqrt();
    let weighted = 2.0 * solution.final_cost;
    let sigma2 = if dof > 0 { weighted / dof as f64 } else { 0.0 };
    let n = names.len();
    let partial = |reason: String, undetermined: Vec<String>| Error::DegenerateSolve {
        reason,
        partial: Box::new(PartialSolve {
            model: model.name().to_string(),
            param_names: names.iter().map(|n| n.to_string()).collect(),
            params: params.clone(),
            undetermined,
            rms_px,
            iterations: solution.iterations,
        }),
    };
    let Some(cov_free) = &solution.cov_global else {
        return Err(partial(
            "the normal equations are singular at the solution: some parameters are not determined by the views \
             (fix them, or add views tilted in different directions)"
                .into(),
            Vec::new(),
        ));
    };
    let covariance = &layout.map * cov_free * layout.map.transpose() * sigma2;
    let projection = uncertainty::ProjectionCovariance::new(
        sigma2,
        cov_free.clone(),
        layout.map.clone(),
        solution.state.frames.iter().copied().zip(solution.frame_blocks.iter().cloned()),
    );
    let mut std: Vec<f64> = (0..n).map(|i| covariance[(i, i)].max(0.0).sqrt()).collect();
    let mut warnings = Vec::new();
    // Undetermined directions: an error when they involve the pinhole part, a warning for distortion alone.
    let free_names: Vec<usize> =
        (0..layout.num_free()).map(|j| (0..n).find(|&i| layout.map[(i, j)] == 1.0).unwrap_or(0)).collect();
    for dir in &solution.null_directions {
        let involved: Vec<usize> =
            (0..dir.len()).filter(|&j| dir[j].abs() > NULL_PARTICIPATION).map(|j| free_names[j]).collect();
        let list = involved.iter().map(|&i| names[i]).collect::<Vec<_>>().join(" ");
        if involved.iter().any(|&i| part.any[i]) {
            return Err(partial(
                format!(
                    "the views do not determine the parameters {list} (only a combination of them): fix some of \
                     them, or add views tilted by 20 to 50 degrees about different axes"
                ),
                involved.iter().map(|&i| names[i].to_string()).collect(),
            ));
        }
        for &i in &involved {
            std[i] = f64::NAN;
        }
        warnings.push(format!(
            "the distortion coefficients {list} are not separately determined by these views (only a combination \
             is); their standard deviations are unknown: the projection is still fitted, but consider a model with \
             fewer coefficients or fixing some"
        ));
    }
    // The pinhole's focal lengths (whatever parameters make them) and their standard deviations, from the
    // covariance and the hook's derivatives.
    let pin = model.pinhole(&params);
    for (axis, f) in [("fx", pin.fx), ("fy", pin.fy)] {
        let grad: Vec<f64> = (0..n)
            .map(|i| {
                let h = 1e-6 * (1.0 + params[i].abs());
                let mut p = params.clone();
                p[i] += h;
                let q = model.pinhole(&p);
                (if axis == "fx" { q.fx } else { q.fy } - f) / h
            })
            .collect();
        let var: f64 =
            (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| grad[i] * covariance[(i, j)] * grad[j]).sum();
        let sd = var.max(0.0).sqrt();
        if sd / f.abs().max(f64::MIN_POSITIVE) > MAX_FOCAL_REL_STD {
            let which: Vec<String> = (0..n).filter(|&i| grad[i] != 0.0).map(|i| names[i].to_string()).collect();
            return Err(partial(
                format!(
                    "the focal length is not observable from these views ({axis} = {f:.1} +- {sd:.1} px): tilt the \
                     board by 20 to 50 degrees about different axes and vary its distance"
                ),
                which,
            ));
        }
    }
    if !solution.converged {
        warnings.push(format!("the solver did not converge: {}", solution.reason));
    }
    warnings.extend(start_note);
    let camera = Camera::new(model, params.clone(), opts.width, opts.height)?;

    // Views set aside: refit their pose with the final camera to report their error.
    let mut results = Vec::with_capacity(views.len());
    let mut slot = vec![None; views.len()];
    for (k, &i) in used_idx.iter().enumerate() {
        slot[i] = Some(k);
    }
    for (i, (v, st)) in views.iter().zip(&states).enumerate() {
        let used = slot[i].is_some();
        let mut pose = st.pose;
        let mut pose_std = None;
        if let Some(k) = slot[i] {
            pose_std = solution
                .frame_cov
                .get(k)
                .copied()
                .flatten()
                .map(|c| std::array::from_fn(|d| (c[(d, d)] * sigma2).max(0.0).sqrt()));
        } else if let Some(p) = pose {
            pose = refit_pose(model, &params, v, &vec![true; v.image.len()], p, opts);
        }
        let residuals = match final_res[i].take() {
            Some(r) if used => r,
            _ => outliers::residuals(model, &params, &pose, v),
        };
        let rms = {
            let (mut s, mut c) = (0.0, 0usize);
            for (r, &on) in residuals.iter().zip(&st.active) {
                if let (Some(r), true) = (r, on || !used) {
                    s += r.norm_squared();
                    c += 1;
                }
            }
            (c > 0).then(|| (s / c as f64).sqrt())
        };
        results.push(ViewResult {
            name: v.name.clone(),
            used,
            outlier: st.outlier,
            note: st.note.clone(),
            cam_from_board: pose.as_ref().map(Transform::to_isometry),
            pose_std,
            rms_px: rms,
            residuals: residuals.iter().map(|r| r.map(|r| [r.x, r.y])).collect(),
            outlier_corners: st.outlier_corners.clone(),
            dropped_corners: st.active.iter().enumerate().filter(|(_, &a)| !a).map(|(k, _)| k).collect(),
        });
    }
    warnings.extend(edge_of_domain_warning(&camera, views, &results));
    Ok(Calibration {
        camera,
        std,
        held: layout.held.clone(),
        covariance,
        sigma_px: sigma2.sqrt(),
        rms_px,
        zhang: closed,
        views: results,
        solver: SolverInfo {
            iterations: solution.iterations + if rounds == 1 { start_iterations } else { 0 },
            converged: solution.converged,
            reason: solution.reason.clone(),
            initial_rms_px: initial_rms.unwrap_or(f64::NAN),
            rounds,
            ms: t0.elapsed().as_secs_f64() * 1e3,
        },
        loss: opts.loss,
        warnings,
        projection,
    })
}

/// Corners closer than this to 90 degrees from the optical axis (through the calibrated model and the view's pose)
/// are at the edge of the domain of a model that cannot image rays at or past 90 degrees.
pub const EDGE_OF_DOMAIN_DEG: f64 = 2.0;

/// For a model that images no ray at 90 degrees from the optical axis (FOV, equiangular, the pinhole models: probed
/// by projecting `(1, 0, 0)` and `(0, 1, 0)`), the warning that names the views whose corners reach the edge of its
/// domain or whose measured corners lie outside the image of it: the lens then probably sees past 90 degrees and
/// the fit bends the board poses to hide it.
fn edge_of_domain_warning(camera: &Camera, views: &[CalibView], results: &[ViewResult]) -> Option<String> {
    if camera.images_ninety_degrees() {
        return None;
    }
    let limit = (90.0 - EDGE_OF_DOMAIN_DEG).to_radians().cos();
    let mut named = Vec::new();
    let mut widest: f64 = 0.0;
    let mut outside = 0usize;
    for (v, r) in views.iter().zip(results) {
        let not_unprojected = v.image.iter().filter(|px| camera.unproject(px).is_none()).count();
        let mut edge = false;
        if let Some(pose) = &r.cam_from_board {
            for p in &v.object {
                let q = pose * nalgebra::Point3::from(*p);
                let n = q.coords.norm();
                if n > 0.0 {
                    widest = widest.max((q.z / n).clamp(-1.0, 1.0).acos().to_degrees());
                    edge |= q.z < limit * n;
                }
            }
        }
        if edge || not_unprojected > 0 {
            outside += not_unprojected;
            named.push(v.name.clone());
        }
    }
    (!named.is_empty()).then(|| {
        format!(
            "model {} cannot image rays at or past 90 degrees from the optical axis, and views {} reach the edge of \
             its domain (corners up to {widest:.1} degrees from the axis; {outside} measured corner(s) outside the \
             image of the domain): the lens probably sees past 90 degrees and these views' poses are bent to fit; \
             use a fisheye model (kannala-brandt, double-sphere) or leave these views out",
            camera.model,
            named.join(", ")
        )
    })
}
