//! The observation model: one residual and one Jacobian for every solver configuration (mono, rig, hand-eye).
//!
//! An [`Observation`] is one camera's view of a target (a board) in one frame: target points `X_k`, measured
//! pixels `x_k`, and an ordered chain of rigid transforms from the target to the camera
//! ```text
//! cam_from_target = T_1 T_2 ... T_L            (T_1 next to the camera, T_L next to the target)
//! ```
//! where each link ([`Link`]) is a known transform (a robot pose, a known mount: per observation), a global
//! unknown shared by every frame (`cam_from_rig`, `gripper_from_cam`, `base_from_board`) or the unknown pose of
//! the observation's frame (a board pose; at most one per chain). The residual of corner `k` is
//! ```text
//! r_k = project(params_c, T_1 ... T_L X_k) - x_k        (pixels), cost 1/2 sum rho(|r_k|^2)
//! ```
//! with the robust loss `rho` ([`Loss`]). Unknown transforms move by local steps, `R <- exp([dw]x) R`,
//! `t <- t + dt` ([`Transform::moved`]). With `p_i = T_i ... T_L X` (the point in the output frame of link `i`),
//! `q_i = R_i p_(i+1)`, `A_i` the rotation of `T_1 ... T_(i-1)` and `D = d pixel / d point_in_cam`, row `j` of
//! the Jacobian of link `i` is
//! ```text
//! rotation: q_i x (A_i^T D_j),        translation: A_i^T D_j
//! ```
//! and the camera parameters' columns are the model's own parameter Jacobian, mapped to the free parameters by
//! each camera's [`ParamLayout`]. So mono calibration is the chain `[Frame]`, a rig camera `[Global(cam_from_rig),
//! Frame]`, eye-in-hand `[Global(cam_from_gripper), Known(gripper_from_base), Global(base_from_board)]`.
//!
//! Unknowns: a global vector (every camera's free parameters, then 6 per global transform) and one 6-vector per
//! frame. Every observation touches at most one frame, so the normal equations have the arrow structure that
//! the damped Schur step of `calib::schur` eliminates frame by frame; that one Levenberg-Marquardt driver runs
//! every configuration. Residual blocks other than pixels ([`Prior`]: a parameter or a global transform near a
//! value with a standard deviation) add to the global block and do not change the driver.
//!
//! One set of tolerances ([`TOLERANCES`]) serves every configuration: see [`Tolerances`] for why each value.

use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix2xX, Matrix3, Matrix6, Vector2, Vector3, Vector6};
use rayon::prelude::*;

use super::loss::Loss;
use super::params::ParamLayout;
use super::schur::{levenberg_marquardt, ArrowProblem, ArrowSystem, LmSettings, Step};
use crate::camera::{CameraModel, ProjectJacobians};
use crate::error::{Error, Result};
use crate::transform::{rotation_log, Transform};

/// The solvers' convergence and rank tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Converged when no unknown moves by more than this relative to `|value| + 1` (camera parameters,
    /// translations) or by more than this in radians (rotations): far below any parameter's uncertainty
    /// (relative standard deviations are 1e-5 or more with real corners).
    pub step: f64,
    /// Converged when an accepted step lowers the cost by less than this fraction. Near the minimum the cost
    /// exceeds its minimum `C` by `1/2 |d|^2` (`d` the distance in standard deviations, times `sigma^2`), and
    /// `C = N sigma^2 / 2` for `N` residuals, so a decrease below `1e-7 C` means the step moved the solution by
    /// less than `sqrt(1e-7 N)` standard deviations (0.02 for 1500 corners), and Levenberg-Marquardt's steps
    /// shrink fast there: measured, the next step moves parameters by about 1e-4 of their standard deviation.
    /// Tighter values cost an iteration (14 % of the solve) for nothing measurable.
    pub function: f64,
    /// Converged when the mean squared residual per corner is below this (pixels squared): exact data, where
    /// the relative decrease test never fires; residuals of 1e-11 px leave parameters correct to about 1e-11.
    pub zero_cost_px2: f64,
    /// Directions of the Jacobi-scaled reduced system with an eigenvalue below this fraction of the largest
    /// are undetermined by the data (reported, not inverted): double precision keeps about 1e-16 of the
    /// largest eigenvalue, so 1e-11 leaves five digits of margin above rounding, and a direction below it has
    /// a standard deviation over 3e5 times the best-determined one's.
    pub null_eigenvalue_fraction: f64,
}

/// The tolerances of every solver configuration (mono, rig, hand-eye, pose refits).
pub const TOLERANCES: Tolerances =
    Tolerances { step: 1e-11, function: 1e-7, zero_cost_px2: 1e-22, null_eigenvalue_fraction: 1e-11 };

/// One camera of a problem: its model and which of its parameters move.
#[derive(Clone)]
pub struct CameraBlock {
    /// The model.
    pub model: &'static dyn CameraModel,
    /// Its free and held parameters.
    pub layout: ParamLayout,
}

impl std::fmt::Debug for CameraBlock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CameraBlock").field("layout", &self.layout).finish_non_exhaustive()
    }
}

/// A link of an observation's chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Link {
    /// A known transform (a robot pose, a known mount), per observation.
    Known(Transform),
    /// A global unknown shared by every frame: index into [`State::globals`].
    Global(usize),
    /// The unknown pose of the observation's frame: index into [`State::frames`]. At most one per chain.
    Frame(usize),
}

/// One camera's view of the target in one frame.
#[derive(Clone, Debug)]
pub struct Observation<'a> {
    /// Index of the camera in [`Problem::cameras`].
    pub camera: usize,
    /// `cam_from_target` as a product of links, camera side first.
    pub chain: Vec<Link>,
    /// Target points, target frame.
    pub object: &'a [Vector3<f64>],
    /// Measured pixels.
    pub image: &'a [Vector2<f64>],
    /// Which corners take part.
    pub active: Vec<bool>,
}

impl Observation<'_> {
    /// The frame this observation's chain holds, if any.
    pub fn frame(&self) -> Option<usize> {
        self.chain.iter().find_map(|l| match l {
            Link::Frame(f) => Some(*f),
            _ => None,
        })
    }
    /// Active corners.
    pub fn corners(&self) -> usize {
        self.active.iter().filter(|&&a| a).count()
    }
}

/// A residual block other than pixels: a soft constraint with a standard deviation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Prior {
    /// Parameter `index` (model order) of camera `camera` near `value`: residual `(p - value) / sigma`.
    Param {
        /// The camera.
        camera: usize,
        /// The parameter, model order.
        index: usize,
        /// Its expected value.
        value: f64,
        /// Its standard deviation.
        sigma: f64,
    },
    /// Global transform `global` near `value`: residual `(log(R R0^T) / sigma_rot, (t - t0) / sigma_t)`.
    Global {
        /// The global transform.
        global: usize,
        /// Its expected value.
        value: Transform,
        /// Standard deviation of its rotation, radians.
        sigma_rot: f64,
        /// Standard deviation of its translation.
        sigma_t: f64,
    },
}

/// The unknowns.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Every camera's parameters, model order.
    pub params: Vec<Vec<f64>>,
    /// The global transforms.
    pub globals: Vec<Transform>,
    /// Every frame's transform.
    pub frames: Vec<Transform>,
}

/// A least-squares problem over observations (see the module documentation).
#[derive(Clone, Debug)]
pub struct Problem<'a> {
    cameras: Vec<CameraBlock>,
    observations: Vec<Observation<'a>>,
    priors: Vec<Prior>,
    loss: Loss,
    num_globals: usize,
    num_frames: usize,
    /// Offset of each camera's model parameters in the expanded global vector.
    exp_off: Vec<usize>,
    /// Offset of each camera's free parameters in the reduced global vector.
    red_off: Vec<usize>,
    /// Offsets of the global transforms in the expanded and reduced vectors.
    glob_exp: usize,
    glob_red: usize,
    /// `d expanded / d reduced`: every camera's layout map and the identity for the transforms.
    map: DMatrix<f64>,
    /// The same by rows: for each expanded index, its reduced indices and coefficients.
    map_rows: Vec<Vec<(usize, f64)>>,
}

/// The normal equations and the residuals at a state.
pub(crate) struct Linearised {
    sys: ArrowSystem,
    residuals: Vec<Vec<Option<Vector2<f64>>>>,
}

/// The normal-equation blocks of one observation, over its own columns: the camera's model parameters, 6 per
/// global link (chain order), 6 for the frame.
struct ObsLin {
    /// Expanded index of each global column (camera parameters, then 6 per global link in chain order).
    idx: Vec<usize>,
    /// Upper triangle of the global columns' block, `idx.len()` squared, row-major.
    h: Vec<f64>,
    /// Gradient of the global columns.
    g: Vec<f64>,
    /// The frame's blocks: its index, the coupling already in reduced global order (`m x 6`), its 6x6 block
    /// and its gradient.
    frame: Option<FrameBlocks>,
    cost: f64,
    residuals: Vec<Option<Vector2<f64>>>,
}

/// One observation's blocks of its frame: the frame, the coupling in reduced global order (`m x 6`), the 6x6 block
/// and the gradient.
type FrameBlocks = (usize, DMatrix<f64>, Matrix6<f64>, Vector6<f64>);

/// What a solve ends with.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The unknowns at the end.
    pub state: State,
    /// Iterations (linearisations) done.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
    /// Which test stopped the solver.
    pub reason: String,
    /// `1/2 sum rho` at the start (infinite when the start could not be linearised).
    pub initial_cost: f64,
    /// `1/2 sum rho` at the end.
    pub final_cost: f64,
    /// Pseudo-inverse of the undamped reduced system of the global unknowns without its undetermined
    /// directions (unscaled: multiply by the residual variance); `None` when a frame block is singular or the
    /// end could not be linearised.
    pub cov_global: Option<DMatrix<f64>>,
    /// Undetermined directions of the global unknowns (Jacobi-scaled, reduced order).
    pub null_directions: Vec<DVector<f64>>,
    /// Per frame, the unscaled covariance of its local step `(dw, dt)`.
    pub frame_cov: Vec<Option<Matrix6<f64>>>,
    /// Per frame, `(V^-1, W V^-1)` of the undamped system at the end (unscaled; see `schur::Covariance::blocks`),
    /// from which the covariance between frames and with the global unknowns follows.
    pub(crate) frame_blocks: Vec<Option<(Matrix6<f64>, DMatrix<f64>)>>,
    /// Per observation, projected minus measured pixel of every corner (inactive ones too; `None` where it
    /// does not project); empty when the end could not be linearised.
    pub residuals: Vec<Vec<Option<Vector2<f64>>>>,
}

/// Projected minus measured pixel of every corner of a target seen through `cam_from_target` (`None` where a
/// corner does not project). The one residual evaluation of the solvers and their reports.
pub fn residuals(
    model: &dyn CameraModel,
    params: &[f64],
    cam_from_target: &Transform,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Vec<Option<Vector2<f64>>> {
    object
        .iter()
        .zip(image)
        .map(|(x, m)| model.project(params, &cam_from_target.apply(x), None).map(|p| p - m))
        .collect()
}

impl<'a> Problem<'a> {
    /// A problem, checked: camera, global and frame indices in range, at most one frame link and no global twice
    /// in a chain, as many pixels and flags as target points.
    pub fn new(
        cameras: Vec<CameraBlock>,
        observations: Vec<Observation<'a>>,
        num_globals: usize,
        num_frames: usize,
        loss: Loss,
    ) -> Result<Self> {
        loss.check()?;
        for (k, o) in observations.iter().enumerate() {
            let bad = |why: String| Err(Error::InvalidArgument(format!("observation {k}: {why}")));
            if o.camera >= cameras.len() {
                return bad(format!("camera {} of {}", o.camera, cameras.len()));
            }
            if o.object.len() != o.image.len() || o.active.len() != o.image.len() {
                return bad(format!(
                    "{} target points, {} pixels, {} flags",
                    o.object.len(),
                    o.image.len(),
                    o.active.len()
                ));
            }
            let mut frames = 0;
            let mut globals = Vec::new();
            for l in &o.chain {
                match *l {
                    Link::Frame(f) if f >= num_frames => return bad(format!("frame {f} of {num_frames}")),
                    Link::Frame(_) => frames += 1,
                    Link::Global(g) if g >= num_globals => return bad(format!("global {g} of {num_globals}")),
                    Link::Global(g) if globals.contains(&g) => return bad(format!("global {g} twice in the chain")),
                    Link::Global(g) => globals.push(g),
                    Link::Known(_) => {}
                }
            }
            if frames > 1 {
                return bad("more than one frame transform in the chain".into());
            }
        }
        let mut exp_off = Vec::with_capacity(cameras.len());
        let mut red_off = Vec::with_capacity(cameras.len());
        let (mut me, mut m) = (0, 0);
        for c in &cameras {
            exp_off.push(me);
            red_off.push(m);
            me += c.layout.map.nrows();
            m += c.layout.num_free();
        }
        let (glob_exp, glob_red) = (me, m);
        me += 6 * num_globals;
        m += 6 * num_globals;
        let mut map = DMatrix::zeros(me, m);
        for (c, cam) in cameras.iter().enumerate() {
            map.view_mut((exp_off[c], red_off[c]), cam.layout.map.shape()).copy_from(&cam.layout.map);
        }
        for k in 0..6 * num_globals {
            map[(glob_exp + k, glob_red + k)] = 1.0;
        }
        Ok(Problem {
            cameras,
            observations,
            priors: Vec::new(),
            loss,
            num_globals,
            num_frames,
            exp_off,
            red_off,
            glob_exp,
            glob_red,
            map_rows: (0..me)
                .map(|i| (0..m).filter(|&j| map[(i, j)] != 0.0).map(|j| (j, map[(i, j)])).collect())
                .collect(),
            map,
        })
    }

    /// Adds residual blocks other than pixels.
    pub fn with_priors(mut self, priors: Vec<Prior>) -> Result<Self> {
        for p in &priors {
            let ok = match *p {
                Prior::Param { camera, index, sigma, value } => {
                    camera < self.cameras.len()
                        && index < self.cameras[camera].layout.map.nrows()
                        && sigma > 0.0
                        && value.is_finite()
                }
                Prior::Global { global, sigma_rot, sigma_t, .. } => {
                    global < self.num_globals && sigma_rot > 0.0 && sigma_t > 0.0
                }
            };
            if !ok {
                return Err(Error::InvalidArgument(format!("prior {p:?}: index out of range or sigma not positive")));
            }
        }
        self.priors = priors;
        Ok(self)
    }

    /// The observations.
    pub fn observations(&self) -> &[Observation<'a>] {
        &self.observations
    }

    /// The observations, to change which corners take part.
    pub fn observations_mut(&mut self) -> &mut [Observation<'a>] {
        &mut self.observations
    }

    /// The cameras.
    pub fn cameras(&self) -> &[CameraBlock] {
        &self.cameras
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.num_frames
    }

    /// Active corners over all observations.
    pub fn corners(&self) -> usize {
        self.observations.iter().map(|o| o.corners()).sum()
    }

    /// Size of the reduced global vector (every free camera parameter and 6 per global transform).
    pub fn num_global_unknowns(&self) -> usize {
        self.map.ncols()
    }

    /// Unknowns in all: the global ones and 6 per frame.
    pub fn num_unknowns(&self) -> usize {
        self.map.ncols() + 6 * self.num_frames
    }

    /// The covariance of camera `c`'s parameters (model order, zero rows for held ones) from a covariance of the
    /// reduced global unknowns.
    pub fn camera_covariance(&self, cov: &DMatrix<f64>, c: usize) -> DMatrix<f64> {
        let map = &self.cameras[c].layout.map;
        let nf = map.ncols();
        let o = self.red_off[c];
        let block = cov.view((o, o), (nf, nf));
        map * block * map.transpose()
    }

    /// Camera `c`'s parameters (model order; zero rows for held ones) from the reduced global unknowns (`n x m`).
    pub(crate) fn camera_selector(&self, c: usize) -> DMatrix<f64> {
        let map = &self.cameras[c].layout.map;
        let mut sel = DMatrix::zeros(map.nrows(), self.map.ncols());
        sel.view_mut((0, self.red_off[c]), map.shape()).copy_from(map);
        sel
    }

    /// Global transform `g`'s local step `(dw, dt)` from the reduced global unknowns (`6 x m`).
    pub(crate) fn global_selector(&self, g: usize) -> DMatrix<f64> {
        let mut sel = DMatrix::zeros(6, self.map.ncols());
        for k in 0..6 {
            sel[(k, self.glob_red + 6 * g + k)] = 1.0;
        }
        sel
    }

    /// The 6x6 covariance of global transform `g`'s local step from a covariance of the reduced global unknowns.
    pub fn global_covariance(&self, cov: &DMatrix<f64>, g: usize) -> Matrix6<f64> {
        let o = self.glob_red + 6 * g;
        Matrix6::from_fn(|i, j| cov[(o + i, o + j)])
    }

    /// The transform of a link at a state.
    fn link(&self, s: &State, l: &Link) -> Transform {
        match *l {
            Link::Known(t) => t,
            Link::Global(g) => s.globals[g],
            Link::Frame(f) => s.frames[f],
        }
    }

    /// `cam_from_target` of observation `k` at a state.
    pub fn cam_from_target(&self, s: &State, k: usize) -> Transform {
        let o = &self.observations[k];
        let mut it = o.chain.iter().map(|l| self.link(s, l));
        let first = it.next().unwrap_or_else(Transform::identity);
        it.fold(first, |acc, t| acc.compose(&t))
    }

    /// Residuals of observation `k` at a state (every corner, active or not).
    pub fn residuals(&self, s: &State, k: usize) -> Vec<Option<Vector2<f64>>> {
        let o = &self.observations[k];
        residuals(self.cameras[o.camera].model, &s.params[o.camera], &self.cam_from_target(s, k), o.object, o.image)
    }

    /// Linearises observation `k`: `None` when an active corner does not project.
    fn linearise_obs(&self, s: &State, k: usize) -> Option<ObsLin> {
        let o = &self.observations[k];
        let n = s.params[o.camera].len();
        let unknown = o.chain.iter().filter(|l| !matches!(l, Link::Known(_))).count();
        let cols = n + 6 * unknown;
        macro_rules! sizes {
            ($($m:literal)*) => {
                match cols {
                    $($m => self.linearise_obs_m::<$m>(s, k),)*
                    c if c <= 32 => self.linearise_obs_m::<32>(s, k),
                    c if c <= 48 => self.linearise_obs_m::<48>(s, k),
                    c if c <= MAX_COLUMNS => self.linearise_obs_m::<MAX_COLUMNS>(s, k),
                    _ => None,
                }
            };
        }
        // Every size of the registry's models with and without a frame, rig cameras (a global and a frame) and the
        // linear starts' few coefficients (known poses).
        sizes!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24)
    }

    /// Linearises observation `k` with rows of `M >= cols` entries (the loops over fixed sizes unroll and
    /// vectorise; entries past `cols` stay zero), compiled for AVX2 when the CPU has it (`crate::simd`: the
    /// normal matrix's update vectorises 4 doubles wide; no FMA contraction, so the sums are the same).
    fn linearise_obs_m<const M: usize>(&self, s: &State, k: usize) -> Option<ObsLin> {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2,fma")]
            fn avx2<const M: usize>(p: &Problem, s: &State, k: usize) -> Option<ObsLin> {
                p.linearise_obs_body::<M>(s, k)
            }
            if crate::simd::has_avx2_fma() {
                // SAFETY: the CPU has the features `avx2` is compiled for.
                return unsafe { avx2::<M>(self, s, k) };
            }
        }
        self.linearise_obs_body::<M>(s, k)
    }

    /// [`Problem::linearise_obs_m`], as built.
    #[inline(always)]
    fn linearise_obs_body<const M: usize>(&self, s: &State, k: usize) -> Option<ObsLin> {
        let o = &self.observations[k];
        let model = self.cameras[o.camera].model;
        let params = &s.params[o.camera];
        let n = params.len();
        // The unknown links: prefix rotation A_i (None for the identity), the link's rotation, the suffix
        // transform S_(i+1) (None when the link is next to the target).
        // The links, camera side first, and for each unknown one its slot; the prefix rotation `A_i` of each
        // unknown link (None for the identity).
        let links: Vec<Transform> = o.chain.iter().map(|l| self.link(s, l)).collect();
        // Slots: the global links in chain order, the frame's last (so the global columns come first).
        let num_global_links = o.chain.iter().filter(|l| matches!(l, Link::Global(_))).count();
        let slot: Vec<Option<usize>> = o
            .chain
            .iter()
            .scan(0, |next, l| {
                Some(match l {
                    Link::Known(_) => None,
                    Link::Frame(_) => Some(num_global_links),
                    Link::Global(_) => {
                        *next += 1;
                        Some(*next - 1)
                    }
                })
            })
            .collect();
        let mut prefixes: Vec<Option<Matrix3<f64>>> = vec![None; slot.iter().flatten().count()];
        let mut prefix: Option<Transform> = None;
        for (t, sl) in links.iter().zip(&slot) {
            if let Some(u) = sl {
                prefixes[*u] = prefix.map(|p| p.rot);
            }
            prefix = Some(match prefix {
                None => *t,
                Some(p) => p.compose(t),
            });
        }
        let cam_from_target = prefix.unwrap_or_else(Transform::identity);
        let unknowns = prefixes.len();
        let cols = n + 6 * unknowns;
        debug_assert!(cols <= M);
        let mut h = [[0.0f64; M]; M];
        let mut g = [0.0f64; M];
        let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(n) };
        let mut j0 = [0.0f64; M];
        let mut j1 = [0.0f64; M];
        let mut cost = 0.0;
        let mut res = Vec::with_capacity(o.image.len());
        let mut qs = vec![Vector3::zeros(); unknowns];
        for ((x, meas), &on) in o.object.iter().zip(o.image).zip(&o.active) {
            if !on {
                res.push(model.project(params, &cam_from_target.apply(x), None).map(|px| px - meas));
                continue;
            }
            // From the target to the camera: q_i = R_i p_(i+1), p_i = q_i + t_i.
            let mut p = *x;
            for (t, sl) in links.iter().zip(&slot).rev() {
                let q = t.rot * p;
                if let Some(u) = sl {
                    qs[*u] = q;
                }
                p = q + t.t;
            }
            let px = model.project(params, &p, Some(&mut jac))?;
            let r = px - meas;
            res.push(Some(r));
            let (rho, w) = self.loss.eval(r.norm_squared());
            cost += rho;
            let d = &jac.d_point;
            let dps = jac.d_params.as_slice(); // column-major, 2 x n
            for (row, j) in [&mut j0, &mut j1].into_iter().enumerate() {
                for (jc, col) in j.iter_mut().zip(dps.chunks_exact(2)) {
                    *jc = col[row];
                }
                let dr = Vector3::new(d[(row, 0)], d[(row, 1)], d[(row, 2)]);
                for (u, (a, q)) in prefixes.iter().zip(&qs).enumerate() {
                    let a_dr = match a {
                        Some(a) => a.transpose() * dr,
                        None => dr,
                    };
                    let r3 = q.cross(&a_dr);
                    let c0 = n + 6 * u;
                    j[c0..c0 + 3].copy_from_slice(r3.as_slice());
                    j[c0 + 3..c0 + 6].copy_from_slice(a_dr.as_slice());
                }
            }
            let (r0, r1) = (w * r.x, w * r.y);
            for a in 0..M {
                g[a] += j0[a] * r0 + j1[a] * r1;
            }
            // w J^T J, whole rows (fixed length: they vectorise; only the upper triangle is read).
            for a in 0..M {
                let (a0, a1) = (w * j0[a], w * j1[a]);
                for (hb, (b0, b1)) in h[a].iter_mut().zip(j0.iter().zip(&j1)) {
                    *hb += a0 * b0 + a1 * b1;
                }
            }
        }
        // The global columns' expanded indices, their block and gradient; the frame's blocks, its coupling mapped
        // to the reduced global order here (in parallel) rather than in the serial sum.
        let mut idx: Vec<usize> = (self.exp_off[o.camera]..self.exp_off[o.camera] + n).collect();
        let mut frame = None;
        for link in &o.chain {
            match *link {
                Link::Global(gi) => idx.extend(self.glob_exp + 6 * gi..self.glob_exp + 6 * gi + 6),
                Link::Frame(f) => frame = Some(f),
                Link::Known(_) => {}
            }
        }
        let cg = idx.len();
        let mut hv = vec![0.0; cg * cg];
        for a in 0..cg {
            hv[a * cg + a..(a + 1) * cg].copy_from_slice(&h[a][a..cg]);
        }
        let frame = frame.map(|f| {
            let mut w = DMatrix::zeros(self.map.ncols(), 6);
            for (a, &ia) in idx.iter().enumerate() {
                for &(r, coef) in &self.map_rows[ia] {
                    for d in 0..6 {
                        w[(r, d)] += coef * h[a][cg + d];
                    }
                }
            }
            let v = Matrix6::from_fn(|a, b| if a <= b { h[cg + a][cg + b] } else { h[cg + b][cg + a] });
            (f, w, v, Vector6::from_fn(|a, _| g[cg + a]))
        });
        Some(ObsLin { idx, h: hv, g: g[..cg].to_vec(), frame, cost: 0.5 * cost, residuals: res })
    }

    /// `f` of every observation, in order; `None` when one gives `None`. In parallel, except when the pool has one
    /// thread: handing each pass to its single worker only adds a wake-up (on a shared machine up to a tenth of a
    /// millisecond per pass, as much as a small solve's whole pass), so the calling thread does it.
    fn per_observation<T: Send>(&self, f: impl Fn(usize) -> Option<T> + Sync + Send) -> Option<Vec<T>> {
        let n = self.observations.len();
        if rayon::current_num_threads() == 1 {
            (0..n).map(f).collect()
        } else {
            (0..n).into_par_iter().map(f).collect()
        }
    }

    /// The normal equations at a state; `None` when an active corner does not project.
    fn linearise(&self, s: &State) -> Option<Linearised> {
        let lins = self.per_observation(|k| self.linearise_obs(s, k));
        let lins = lins?;
        let me = self.map.nrows();
        let m = self.map.ncols();
        let mut u_e = DMatrix::zeros(me, me);
        let mut g_e = DVector::zeros(me);
        let mut w = vec![DMatrix::zeros(m, 6); self.num_frames];
        let mut v = vec![Matrix6::zeros(); self.num_frames];
        let mut gp = vec![Vector6::zeros(); self.num_frames];
        let mut cost = 0.0;
        let mut residuals = Vec::with_capacity(lins.len());
        for l in lins {
            let cg = l.idx.len();
            {
                let ue = u_e.as_mut_slice();
                for (a, &ia) in l.idx.iter().enumerate() {
                    g_e[ia] += l.g[a];
                    let row = &l.h[a * cg..(a + 1) * cg];
                    ue[ia + ia * me] += row[a];
                    for (b, &ib) in l.idx.iter().enumerate().skip(a + 1) {
                        ue[ia + ib * me] += row[b];
                        ue[ib + ia * me] += row[b];
                    }
                }
            }
            if let Some((f, wf, vf, gf)) = l.frame {
                w[f] += wf;
                v[f] += vf;
                gp[f] += gf;
            }
            cost += l.cost;
            residuals.push(l.residuals);
        }
        cost += self.add_priors(s, &mut u_e, &mut g_e);
        let mt = self.map.transpose();
        let u = &mt * u_e * &self.map;
        let g = &mt * g_e;
        Some(Linearised { sys: ArrowSystem { u, g, w, v, gp, cost }, residuals })
    }

    /// Adds the priors' normal equations (expanded order) and returns their cost `1/2 sum |r|^2`.
    fn add_priors(&self, s: &State, u_e: &mut DMatrix<f64>, g_e: &mut DVector<f64>) -> f64 {
        let mut cost = 0.0;
        for p in &self.priors {
            match *p {
                Prior::Param { camera, index, value, sigma } => {
                    let i = self.exp_off[camera] + index;
                    let r = (s.params[camera][index] - value) / sigma;
                    cost += 0.5 * r * r;
                    g_e[i] += r / sigma;
                    u_e[(i, i)] += 1.0 / (sigma * sigma);
                }
                Prior::Global { global, value, sigma_rot, sigma_t } => {
                    let t = &s.globals[global];
                    let phi = rotation_log(&(t.rot * value.rot.transpose()));
                    let jr = left_jacobian_inverse(&phi) / sigma_rot;
                    let rr = phi / sigma_rot;
                    let rt = (t.t - value.t) / sigma_t;
                    cost += 0.5 * (rr.norm_squared() + rt.norm_squared());
                    let o = self.glob_exp + 6 * global;
                    let gr = jr.transpose() * rr;
                    let hr = jr.transpose() * jr;
                    for a in 0..3 {
                        g_e[o + a] += gr[a];
                        g_e[o + 3 + a] += rt[a] / sigma_t;
                        u_e[(o + 3 + a, o + 3 + a)] += 1.0 / (sigma_t * sigma_t);
                        for b in 0..3 {
                            u_e[(o + a, o + b)] += hr[(a, b)];
                        }
                    }
                }
            }
        }
        cost
    }

    /// `s` moved by a step of the reduced global unknowns and of every frame.
    fn apply_step(&self, s: &State, global: &DVector<f64>, local: &[Vector6<f64>]) -> State {
        let de = &self.map * global;
        let mut out = s.clone();
        for (c, p) in out.params.iter_mut().enumerate() {
            let o = self.exp_off[c];
            for (k, v) in p.iter_mut().enumerate() {
                *v += de[o + k];
            }
        }
        for (gi, t) in out.globals.iter_mut().enumerate() {
            let o = self.glob_exp + 6 * gi;
            *t = t.moved(&de.as_slice()[o..o + 6]);
        }
        for (t, d) in out.frames.iter_mut().zip(local) {
            *t = t.moved(d.as_slice());
        }
        out
    }

    /// Whether a step is below [`Tolerances::step`].
    fn small_step(&self, s: &State, global: &DVector<f64>, local: &[Vector6<f64>]) -> bool {
        let tol = TOLERANCES.step;
        let de = &self.map * global;
        let pose_ok = |t: &Transform, d: &[f64]| {
            Vector3::new(d[0], d[1], d[2]).norm() <= tol
                && Vector3::new(d[3], d[4], d[5]).norm() <= tol * (1.0 + t.t.norm())
        };
        let cams = s.params.iter().enumerate().all(|(c, p)| {
            let o = self.exp_off[c];
            p.iter().enumerate().all(|(k, v)| de[o + k].abs() <= tol * (1.0 + v.abs()))
        });
        let globals = s.globals.iter().enumerate().all(|(gi, t)| {
            let o = self.glob_exp + 6 * gi;
            pose_ok(t, &de.as_slice()[o..o + 6])
        });
        cams && globals && s.frames.iter().zip(local).all(|(t, d)| pose_ok(t, d.as_slice()))
    }

    /// Checks a state's shape against the problem.
    fn check_state(&self, s: &State) -> Result<()> {
        let shape_ok = s.params.len() == self.cameras.len()
            && s.params.iter().zip(&self.cameras).all(|(p, c)| p.len() == c.layout.map.nrows())
            && s.globals.len() == self.num_globals
            && s.frames.len() == self.num_frames;
        if shape_ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument("the starting state does not match the problem's unknowns".into()))
        }
    }

    /// Runs Levenberg-Marquardt from `start` (at most `max_iterations` linearisations).
    pub fn solve(&self, start: State, max_iterations: usize) -> Result<Solution> {
        self.check_state(&start)?;
        let settings = LmSettings {
            max_iterations,
            function_tolerance: TOLERANCES.function,
            zero_cost_px2: TOLERANCES.zero_cost_px2,
            corners: self.corners(),
        };
        let run = levenberg_marquardt(self, start, &settings);
        let (cov_global, null_directions, frame_cov, frame_blocks, residuals) = match run.lin {
            Some(lin) => {
                let c = lin.sys.covariance(TOLERANCES.null_eigenvalue_fraction);
                (c.global, c.null_directions, c.local, c.blocks, lin.residuals)
            }
            None => (None, Vec::new(), vec![None; self.num_frames], vec![None; self.num_frames], Vec::new()),
        };
        Ok(Solution {
            state: run.state,
            iterations: run.iterations,
            converged: run.converged,
            reason: run.reason,
            initial_cost: run.initial_cost,
            final_cost: run.final_cost,
            cov_global,
            null_directions,
            frame_cov,
            frame_blocks,
            residuals,
        })
    }

    /// The cost at a state and the state after one undamped Gauss-Newton step (problems without frames, such as
    /// linear starts with known poses); `None` when a corner does not project or the system is singular.
    pub(crate) fn gauss_newton_step(&self, s: &State) -> Option<(f64, State)> {
        let lin = self.linearise(s)?;
        let step = lin.sys.u.clone().cholesky()?.solve(&-&lin.sys.g);
        let local = vec![Vector6::zeros(); self.num_frames];
        Some((lin.sys.cost, self.apply_step(s, &step, &local)))
    }

    /// `1/2 sum rho` (and the priors) at a state; `None` when an active corner does not project.
    pub fn total_cost(&self, s: &State) -> Option<f64> {
        let cost_of = |k: usize| {
            let o = &self.observations[k];
            let mut c = 0.0;
            for (r, &on) in self.residuals(s, k).iter().zip(&o.active) {
                if on {
                    c += self.loss.eval(r.as_ref()?.norm_squared()).0;
                }
            }
            Some(0.5 * c)
        };
        let costs = self.per_observation(cost_of);
        let me = self.map.nrows();
        let prior = self.add_priors(s, &mut DMatrix::zeros(me, me), &mut DVector::zeros(me));
        costs.map(|c| c.iter().sum::<f64>() + prior)
    }

    /// The reduced normal equations at a state (tests: the generic Jacobian check).
    #[cfg(test)]
    pub(crate) fn normal_equations(&self, s: &State) -> Option<ArrowSystem> {
        self.linearise(s).map(|l| l.sys)
    }

    /// `s` moved by a step (tests).
    #[cfg(test)]
    pub(crate) fn moved(&self, s: &State, global: &DVector<f64>, local: &[Vector6<f64>]) -> State {
        self.apply_step(s, global, local)
    }

    /// The total cost `1/2 sum rho + priors` at a state (tests).
    #[cfg(test)]
    pub(crate) fn cost(&self, s: &State) -> Option<f64> {
        self.linearise(s).map(|l| l.sys.cost)
    }
}

/// Largest number of columns of one observation (camera parameters plus 6 per unknown link).
const MAX_COLUMNS: usize = 64;

/// The inverse of SO(3)'s left Jacobian at `phi`: `d log(exp(dw) exp(phi)) / d dw` at `dw = 0`.
fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = phi.cross_matrix();
    if theta < 1e-8 {
        return Matrix3::identity() - 0.5 * k + k * k / 12.0;
    }
    let c = 1.0 / (theta * theta) - (1.0 + theta.cos()) / (2.0 * theta * theta.sin());
    Matrix3::identity() - 0.5 * k + c * k * k
}

impl ArrowProblem for Problem<'_> {
    type State = State;
    type Lin = Linearised;

    fn linearise(&self, s: &State) -> Option<Linearised> {
        Problem::linearise(self, s)
    }

    fn system(lin: &Linearised) -> &ArrowSystem {
        &lin.sys
    }

    fn apply(&self, s: &State, step: &Step) -> State {
        self.apply_step(s, &step.global, &step.local)
    }

    fn step_is_small(&self, s: &State, step: &Step) -> bool {
        self.small_step(s, &step.global, &step.local)
    }
}

#[cfg(test)]
mod tests;
