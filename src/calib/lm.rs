//! Levenberg-Marquardt over the camera parameters and every board pose, written once for all camera models
//! through [`CameraModel::project`] and its Jacobians.
//!
//! Residual of corner `k` of view `i`: `r = project(params, R_i X_k + t_i) - x_ik` (pixels), weighted by the
//! robust loss ([`Loss`]). Pose updates are local: `R <- exp([dw]x) R`, `t <- t + dt`, so with `q = R X`
//! ```text
//! d r / d dw = D (q x .)  i.e. row j of the block is  q x D_j,      d r / d dt = D,      D = d pixel / d point
//! ```
//! The normal equations have an arrow structure: the camera block `U` (free parameters, at most a dozen), one
//! 6x6 block `V_i` per view and the couplings `W_i`. The pose blocks are eliminated by the Schur complement
//! ```text
//! (U - sum W_i V_i^-1 W_i^T) d_cam = -g_cam + sum W_i V_i^-1 g_i,     d_i = V_i^-1 (-g_i - W_i^T d_cam)
//! ```
//! so one iteration costs time linear in the number of views (the step, the control loop and the covariance are
//! those of the private `calib::schur`, shared with the rig solver). The covariance of the free camera parameters
//! is the inverse of the undamped Schur complement, that of a pose `V_i^-1 + V_i^-1 W_i^T S^-1 W_i V_i^-1` (both
//! still to be multiplied by the residual variance).

use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix2xX, Matrix3, Matrix6, Rotation3, Vector2, Vector3, Vector6};
use rayon::prelude::*;

use super::loss::Loss;
use super::params::ParamLayout;
use super::schur::{levenberg_marquardt, ArrowProblem, ArrowSystem, LmSettings, Step};
use crate::camera::{CameraModel, ProjectJacobians};

/// Converged when no parameter moves by more than this relative to `|value| + 1`.
const STEP_TOLERANCE: f64 = 1e-11;
/// Converged when an accepted step lowers the cost by less than this fraction.
const FUNCTION_TOLERANCE: f64 = 1e-7;
/// Converged when the mean squared residual is below this (pixels squared): exact data.
const ZERO_COST_PX2: f64 = 1e-22;

/// A board pose `cam_from_board` as a rotation matrix and a translation (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation, board to camera.
    pub rot: Matrix3<f64>,
    /// Translation, metres.
    pub t: Vector3<f64>,
}

impl Pose {
    /// A board point in the camera frame.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rot * x + self.t
    }
    /// The pose moved by a local step `(dw, dt)`.
    pub(crate) fn moved(&self, d: &Vector6<f64>) -> Pose {
        let dw = Vector3::new(d[0], d[1], d[2]);
        Pose { rot: Rotation3::new(dw).into_inner() * self.rot, t: self.t + Vector3::new(d[3], d[4], d[5]) }
    }
}

/// The observations of one view in the solve.
#[derive(Clone, Copy, Debug)]
pub struct Obs<'a> {
    /// Board points, board frame.
    pub object: &'a [Vector3<f64>],
    /// Measured pixels.
    pub image: &'a [Vector2<f64>],
    /// Which corners take part.
    pub active: &'a [bool],
}

/// The problem: the model, the views and which parameters move.
pub struct Problem<'a> {
    /// The camera model.
    pub model: &'a dyn CameraModel,
    /// The views.
    pub views: Vec<Obs<'a>>,
    /// Free and fixed parameters.
    pub layout: &'a ParamLayout,
    /// The robust loss.
    pub loss: Loss,
}

/// The solver's result.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Camera parameters (model order).
    pub params: Vec<f64>,
    /// Board poses, one per view of the problem.
    pub poses: Vec<Pose>,
    /// Iterations (linearisations) done.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
    /// Which test stopped the solver.
    pub reason: String,
    /// `1/2 sum rho` at the start.
    pub initial_cost: f64,
    /// `1/2 sum rho` at the end.
    pub final_cost: f64,
    /// Pseudo-inverse of the undamped Schur complement (free camera parameters) without its undetermined
    /// directions; `None` when a pose block is singular.
    pub cov_free: Option<DMatrix<f64>>,
    /// Directions of the free camera parameters (Jacobi-scaled) that the data do not determine.
    pub null_directions: Vec<DVector<f64>>,
    /// Per view, the unscaled covariance of the local pose step `(dw, dt)`.
    pub pose_cov: Vec<Option<Matrix6<f64>>>,
    /// Per view, projected minus measured pixel of every corner at the solution (empty when the solution
    /// could not be linearised; then compute them with [`super::outliers::residuals`]).
    pub residuals: Vec<Vec<Option<Vector2<f64>>>>,
}

/// The normal-equation blocks of one view.
struct ViewLin {
    /// Camera-camera block in model parameters (n x n), row-major.
    u: Vec<f64>,
    /// Camera-pose coupling in model parameters (n x 6), row-major.
    w: Vec<f64>,
    v: Matrix6<f64>,
    g_cam: Vec<f64>,
    g_pose: Vector6<f64>,
    cost: f64,
    /// Projected minus measured pixel of every corner (inactive ones too), `None` where it does not project.
    residuals: Vec<Option<Vector2<f64>>>,
}

#[cfg(test)]
fn view_cost(model: &dyn CameraModel, params: &[f64], pose: &Pose, obs: &Obs, loss: Loss) -> Option<f64> {
    let mut cost = 0.0;
    for ((x, m), &on) in obs.object.iter().zip(obs.image).zip(obs.active) {
        if on {
            let r = model.project(params, &pose.apply(x), None)? - m;
            cost += loss.eval(r.norm_squared()).0;
        }
    }
    Some(0.5 * cost)
}

/// Linearises one view: `None` when a corner does not project.
fn linearise_view(model: &dyn CameraModel, params: &[f64], pose: &Pose, obs: &Obs, loss: Loss) -> Option<ViewLin> {
    // Fixed-size rows for the common sizes (the loops unroll and vectorise), any size otherwise.
    match params.len() + 6 {
        12 => linearise_view_m::<12>(model, params, pose, obs, loss),
        13 => linearise_view_m::<13>(model, params, pose, obs, loss),
        14 => linearise_view_m::<14>(model, params, pose, obs, loss),
        15 => linearise_view_m::<15>(model, params, pose, obs, loss),
        18 => linearise_view_m::<18>(model, params, pose, obs, loss),
        m if m <= MAX_BLOCK => linearise_view_m::<MAX_BLOCK>(model, params, pose, obs, loss),
        _ => None,
    }
}

/// Largest camera block plus pose block handled (camera models with up to 26 parameters).
const MAX_BLOCK: usize = 32;

/// Linearises one view with rows of `M >= n + 6` entries (entries past `n + 6` stay zero).
fn linearise_view_m<const M: usize>(
    model: &dyn CameraModel,
    params: &[f64],
    pose: &Pose,
    obs: &Obs,
    loss: Loss,
) -> Option<ViewLin> {
    let n = params.len();
    let m = n + 6;
    let mut h = [[0.0f64; M]; M];
    let mut g = [0.0f64; M];
    let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(n) };
    let mut j0 = [0.0f64; M];
    let mut j1 = [0.0f64; M];
    let mut cost = 0.0;
    let mut residuals = Vec::with_capacity(obs.image.len());
    for ((x, meas), &on) in obs.object.iter().zip(obs.image).zip(obs.active) {
        if !on {
            residuals.push(model.project(params, &pose.apply(x), None).map(|px| px - meas));
            continue;
        }
        let q = pose.rot * x;
        let px = model.project(params, &(q + pose.t), Some(&mut jac))?;
        let r = px - meas;
        residuals.push(Some(r));
        let (rho, w) = loss.eval(r.norm_squared());
        cost += rho;
        let d = &jac.d_point;
        for (row, j) in [&mut j0, &mut j1].into_iter().enumerate() {
            for (k, jk) in j.iter_mut().enumerate().take(n) {
                *jk = jac.d_params[(row, k)];
            }
            let dr = Vector3::new(d[(row, 0)], d[(row, 1)], d[(row, 2)]);
            let rot = q.cross(&dr);
            j[n..n + 3].copy_from_slice(rot.as_slice());
            j[n + 3..n + 6].copy_from_slice(dr.as_slice());
        }
        let (r0, r1) = (w * r.x, w * r.y);
        for a in 0..M {
            g[a] += j0[a] * r0 + j1[a] * r1;
        }
        // Upper triangle of w J^T J.
        for a in 0..M {
            let (a0, a1) = (w * j0[a], w * j1[a]);
            let row = &mut h[a];
            for b in a..M {
                row[b] += a0 * j0[b] + a1 * j1[b];
            }
        }
    }
    let mut u = vec![0.0; n * n];
    let mut wmat = vec![0.0; n * 6];
    for a in 0..n {
        for b in a..n {
            u[a * n + b] = h[a][b];
            u[b * n + a] = h[a][b];
        }
        for b in 0..6 {
            wmat[a * 6 + b] = h[a][n + b];
        }
    }
    let v = Matrix6::from_fn(|a, b| if a <= b { h[n + a][n + b] } else { h[n + b][n + a] });
    let g_pose = Vector6::from_fn(|a, _| g[n + a]);
    debug_assert!(m <= M);
    Some(ViewLin { u, w: wmat, v, g_cam: g[..n].to_vec(), g_pose, cost: 0.5 * cost, residuals })
}

/// The blocks reduced to the free camera parameters.
pub(crate) struct Linearised {
    sys: ArrowSystem,
    /// Per view, the residuals of every corner.
    residuals: Vec<Vec<Option<Vector2<f64>>>>,
}

/// The unknowns of the mono solve.
pub(crate) struct MonoState {
    params: Vec<f64>,
    poses: Vec<Pose>,
}

impl Problem<'_> {
    #[cfg(test)]
    fn cost(&self, params: &[f64], poses: &[Pose]) -> Option<f64> {
        let costs: Option<Vec<f64>> =
            self.views.par_iter().zip(poses).map(|(o, p)| view_cost(self.model, params, p, o, self.loss)).collect();
        costs.map(|c| c.iter().sum())
    }

    fn linearise(&self, params: &[f64], poses: &[Pose]) -> Option<Linearised> {
        let lins: Option<Vec<ViewLin>> = self
            .views
            .par_iter()
            .zip(poses)
            .map(|(o, p)| linearise_view(self.model, params, p, o, self.loss))
            .collect();
        let lins = lins?;
        let n = params.len();
        let map = &self.layout.map;
        let mut u_full = DMatrix::zeros(n, n);
        let mut g_full = DVector::zeros(n);
        let mut cost = 0.0;
        let mut w = Vec::with_capacity(lins.len());
        let mut v = Vec::with_capacity(lins.len());
        let mut gp = Vec::with_capacity(lins.len());
        let mut residuals = Vec::with_capacity(lins.len());
        let mt = map.transpose();
        for l in lins {
            residuals.push(l.residuals);
            u_full += DMatrix::from_row_slice(n, n, &l.u);
            g_full += DVector::from_column_slice(&l.g_cam);
            cost += l.cost;
            w.push(&mt * DMatrix::from_row_slice(n, 6, &l.w));
            v.push(l.v);
            gp.push(l.g_pose);
        }
        Some(Linearised { sys: ArrowSystem { u: &mt * u_full * map, g: &mt * g_full, w, v, gp, cost }, residuals })
    }

    /// `1/2 sum rho` over all views (tests).
    #[cfg(test)]
    pub(crate) fn total_cost(&self, params: &[f64], poses: &[Pose]) -> Option<f64> {
        self.cost(params, poses)
    }

    /// The gradient of `1/2 sum rho` in model parameters and per pose (tests).
    #[cfg(test)]
    pub(crate) fn gradient(&self, params: &[f64], poses: &[Pose]) -> Option<(Vec<f64>, Vec<Vector6<f64>>)> {
        let mut g = vec![0.0; params.len()];
        let mut gp = Vec::new();
        for (o, p) in self.views.iter().zip(poses) {
            let l = linearise_view(self.model, params, p, o, self.loss)?;
            g.iter_mut().zip(&l.g_cam).for_each(|(a, b)| *a += b);
            gp.push(l.g_pose);
        }
        Some((g, gp))
    }

    /// Total number of corners taking part.
    pub fn num_corners(&self) -> usize {
        self.views.iter().map(|o| o.active.iter().filter(|&&a| a).count()).sum()
    }

    /// Runs Levenberg-Marquardt from `params`, `poses`.
    pub fn solve(&self, params: Vec<f64>, poses: Vec<Pose>, max_iterations: usize) -> Solution {
        let n_views = poses.len();
        let settings = LmSettings {
            max_iterations,
            function_tolerance: FUNCTION_TOLERANCE,
            zero_cost_px2: ZERO_COST_PX2,
            corners: self.num_corners(),
        };
        let run = levenberg_marquardt(self, MonoState { params, poses }, &settings);
        let mut lin = run.lin;
        let residuals = lin.as_mut().map(|l| std::mem::take(&mut l.residuals)).unwrap_or_default();
        let (cov_free, null_directions, pose_cov) = match lin {
            Some(lin) => {
                let c = lin.sys.covariance(NULL_EIGENVALUE_FRACTION);
                (c.global, c.null_directions, c.local)
            }
            None => (None, Vec::new(), vec![None; n_views]),
        };
        Solution {
            params: run.state.params,
            poses: run.state.poses,
            iterations: run.iterations,
            converged: run.converged,
            reason: run.reason,
            initial_cost: run.initial_cost,
            final_cost: run.final_cost,
            cov_free,
            null_directions,
            pose_cov,
            residuals,
        }
    }
}

impl ArrowProblem for Problem<'_> {
    type State = MonoState;
    type Lin = Linearised;

    fn linearise(&self, s: &MonoState) -> Option<Linearised> {
        Problem::linearise(self, &s.params, &s.poses)
    }

    fn system(lin: &Linearised) -> &ArrowSystem {
        &lin.sys
    }

    fn apply(&self, s: &MonoState, step: &Step) -> MonoState {
        let dparams = &self.layout.map * &step.global;
        MonoState {
            params: s.params.iter().zip(dparams.iter()).map(|(p, d)| p + d).collect(),
            poses: s.poses.iter().zip(&step.local).map(|(p, d)| p.moved(d)).collect(),
        }
    }

    fn step_is_small(&self, s: &MonoState, step: &Step) -> bool {
        let dparams = &self.layout.map * &step.global;
        let cam_ok = s.params.iter().zip(dparams.iter()).all(|(p, d)| d.abs() <= STEP_TOLERANCE * (1.0 + p.abs()));
        let pose_ok = step.local.iter().zip(&s.poses).all(|(d, p)| {
            let rot = Vector3::new(d[0], d[1], d[2]).norm();
            let tr = Vector3::new(d[3], d[4], d[5]).norm();
            rot <= STEP_TOLERANCE && tr <= STEP_TOLERANCE * (1.0 + p.t.norm())
        });
        cam_ok && pose_ok
    }
}

/// Below this fraction of the largest eigenvalue of the Jacobi-scaled Schur complement, a direction of the free
/// camera parameters is not determined by the data.
pub const NULL_EIGENVALUE_FRACTION: f64 = 1e-11;
