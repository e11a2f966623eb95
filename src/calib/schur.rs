//! The arrow-shaped normal equations shared by the mono and rig solvers, their damped Schur-complement step, the
//! covariance from the undamped system, and the one Levenberg-Marquardt control loop both solvers run.
//!
//! Unknowns: a global block `x` (camera parameters; in a rig every camera's intrinsics and extrinsics) and one
//! 6-vector `d_i` per local block (a board pose per view, or per rig frame). With `U` the global block of the
//! normal equations, `V_i` the local ones, `W_i` the couplings and `g`, `g_i` the gradients:
//! ```text
//! (U - sum W_i V_i^-1 W_i^T) x = -g + sum W_i V_i^-1 g_i,     d_i = V_i^-1 (-g_i - W_i^T x)
//! ```
//! so an iteration costs time linear in the number of local blocks. Damping is Marquardt's (`lambda diag`), with
//! Nielsen's update of `lambda`. Reference: Triggs et al., "Bundle adjustment, a modern synthesis", 2000;
//! Nielsen 1999.

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

/// Starting damping.
const INITIAL_LAMBDA: f64 = 1e-4;
/// Above this damping no step decreases the cost: the solver stops.
const MAX_LAMBDA: f64 = 1e14;
/// Damping at or below which a step's predicted decrease stands for the undamped (Gauss-Newton) one's to within
/// a tenth of a percent: the largest decrease the quadratic model allows from the current point.
const PREDICTION_MAX_LAMBDA: f64 = 1e-3;
/// Converged, without evaluating the step, when its predicted decrease is below this fraction of the function
/// tolerance times the cost: the step would move the unknowns by well under a thousandth of their standard
/// deviations (`sqrt(2 x predicted)` in units of them).
const PREDICTION_FRACTION: f64 = 1e-2;
/// Floor of the diagonal used for damping and scaling (the problem's own units).
const MIN_DIAGONAL: f64 = 1e-12;

/// The normal equations at a linearisation point.
#[derive(Clone, Debug)]
pub(crate) struct ArrowSystem {
    /// Global block (m x m).
    pub u: DMatrix<f64>,
    /// Global gradient.
    pub g: DVector<f64>,
    /// Per local block, the coupling (m x 6).
    pub w: Vec<DMatrix<f64>>,
    /// Per local block, its 6x6 block.
    pub v: Vec<Matrix6<f64>>,
    /// Per local block, its gradient.
    pub gp: Vec<Vector6<f64>>,
    /// `1/2 sum rho` at the linearisation point.
    pub cost: f64,
}

/// A damped step.
pub(crate) struct Step {
    /// Step of the global unknowns.
    pub global: DVector<f64>,
    /// Step of each local block.
    pub local: Vec<Vector6<f64>>,
    /// Decrease of the cost the quadratic model predicts.
    pub predicted: f64,
}

/// The step with damping `lambda`; `None` when a block cannot be factorised or the step is not finite.
fn damped_step(sys: &ArrowSystem, lambda: f64) -> Option<Step> {
    let m = sys.u.nrows();
    let dg: Vec<f64> = (0..m).map(|i| sys.u[(i, i)].max(MIN_DIAGONAL)).collect();
    let mut s = sys.u.clone();
    for (i, d) in dg.iter().enumerate() {
        s[(i, i)] += lambda * d;
    }
    let mut rhs = -&sys.g;
    let mut vis = Vec::with_capacity(sys.v.len());
    for ((w, v), gp) in sys.w.iter().zip(&sys.v).zip(&sys.gp) {
        let mut vd = *v;
        let diag = Vector6::from_fn(|i, _| v[(i, i)].max(MIN_DIAGONAL));
        for i in 0..6 {
            vd[(i, i)] += lambda * diag[i];
        }
        let vi = vd.cholesky()?.inverse();
        let y = w * vi;
        s -= &y * w.transpose();
        rhs += &y * gp;
        vis.push((vi, diag));
    }
    let global = if m > 0 { scaled_inverse(&s)? * &rhs } else { DVector::zeros(0) };
    let mut predicted = 0.5 * (0..m).map(|i| global[i] * (lambda * dg[i] * global[i] - sys.g[i])).sum::<f64>();
    let mut local = Vec::with_capacity(sys.v.len());
    for ((w, gp), (vi, diag)) in sys.w.iter().zip(&sys.gp).zip(&vis) {
        let d = vi * (-gp - w.transpose() * &global);
        predicted += 0.5 * (0..6).map(|i| d[i] * (lambda * diag[i] * d[i] - gp[i])).sum::<f64>();
        local.push(d);
    }
    if !global.iter().chain(local.iter().flat_map(|d| d.iter())).all(|v| v.is_finite()) {
        return None;
    }
    Some(Step { global, local, predicted })
}

/// The inverse of a symmetric positive definite matrix, through the Cholesky factor of its Jacobi-scaled form
/// `D^-1/2 S D^-1/2` (parameters of very different units, like focal lengths and high-order distortion
/// coefficients, would otherwise make the factorisation fail on conditioning alone).
fn scaled_inverse(s: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = s.nrows();
    let d: Vec<f64> = (0..n).map(|i| 1.0 / s[(i, i)].max(MIN_DIAGONAL).sqrt()).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| s[(i, j)] * d[i] * d[j]);
    let inv = scaled.cholesky()?.inverse();
    Some(DMatrix::from_fn(n, n, |i, j| inv[(i, j)] * d[i] * d[j]))
}

/// The pseudo-inverse of a symmetric positive semi-definite matrix (Jacobi-scaled eigen-decomposition) without
/// its undetermined directions, those below `null_fraction` of the largest eigenvalue, and those directions
/// (unit vectors in scaled coordinates).
fn scaled_pseudo_inverse(s: &DMatrix<f64>, null_fraction: f64) -> (DMatrix<f64>, Vec<DVector<f64>>) {
    let n = s.nrows();
    let d: Vec<f64> = (0..n).map(|i| 1.0 / s[(i, i)].max(MIN_DIAGONAL).sqrt()).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| s[(i, j)] * d[i] * d[j]);
    let eig = nalgebra::SymmetricEigen::new(scaled);
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut inv = DMatrix::zeros(n, n);
    let mut null = Vec::new();
    for (k, &e) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(k);
        if e > null_fraction * top {
            inv += v * v.transpose() / e;
        } else {
            null.push(v.into_owned());
        }
    }
    (DMatrix::from_fn(n, n, |i, j| inv[(i, j)] * d[i] * d[j]), null)
}

/// Unscaled covariances from the undamped system (still to be multiplied by the residual variance).
pub(crate) struct Covariance {
    /// Of the global unknowns: the pseudo-inverse of the Schur complement; `None` when a local block is
    /// singular.
    pub global: Option<DMatrix<f64>>,
    /// Directions of the global unknowns (Jacobi-scaled) that the data do not determine.
    pub null_directions: Vec<DVector<f64>>,
    /// Of each local block, `V_i^-1 + V_i^-1 W_i^T S^-1 W_i V_i^-1`.
    pub local: Vec<Option<Matrix6<f64>>>,
    /// Of each local block, `(V_i^-1, W_i V_i^-1)`: with `global`, every covariance of the system (between two
    /// blocks `i != j`: `(W_i V_i^-1)^T S^-1 (W_j V_j^-1)`; between the globals and block `i`:
    /// `-S^-1 W_i V_i^-1`), for quantities that depend on several blocks at once (the projection uncertainty).
    pub blocks: Vec<Option<(Matrix6<f64>, DMatrix<f64>)>>,
}

impl ArrowSystem {
    /// The covariances; directions below `null_fraction` of the largest eigenvalue of the scaled Schur
    /// complement count as undetermined.
    pub fn covariance(&self, null_fraction: f64) -> Covariance {
        let m = self.u.nrows();
        let mut s = self.u.clone();
        let mut ys = Vec::with_capacity(self.v.len());
        for (w, v) in self.w.iter().zip(&self.v) {
            let Some(ch) = v.cholesky() else {
                ys.push(None);
                continue;
            };
            let vi = ch.inverse();
            let y = w * vi;
            s -= &y * w.transpose();
            ys.push(Some((vi, y)));
        }
        if ys.iter().any(|y| y.is_none()) {
            return Covariance {
                global: None,
                null_directions: Vec::new(),
                local: vec![None; self.v.len()],
                blocks: vec![None; self.v.len()],
            };
        }
        let (sinv, null) =
            if m == 0 { (DMatrix::zeros(0, 0), Vec::new()) } else { scaled_pseudo_inverse(&s, null_fraction) };
        let local = ys
            .iter()
            .map(|y| {
                let (vi, y) = y.as_ref()?;
                let extra = y.transpose() * &sinv * y;
                Some(vi + Matrix6::from_iterator(extra.iter().copied()))
            })
            .collect();
        let blocks = ys
            .into_iter()
            .map(|y| y.map(|(vi, y)| (vi, DMatrix::from_column_slice(y.nrows(), 6, y.as_slice()))))
            .collect();
        Covariance { global: Some(sinv), null_directions: null, local, blocks }
    }
}

/// A least-squares problem of arrow structure, for [`levenberg_marquardt`].
pub(crate) trait ArrowProblem {
    /// The unknowns.
    type State;
    /// A linearisation: the normal equations and whatever the problem keeps with them (residuals).
    type Lin;
    /// Linearises at `s`; `None` when a residual cannot be evaluated there (a corner does not project).
    fn linearise(&self, s: &Self::State) -> Option<Self::Lin>;
    /// The normal equations of a linearisation.
    fn system(lin: &Self::Lin) -> &ArrowSystem;
    /// `s` moved by `step`.
    fn apply(&self, s: &Self::State, step: &Step) -> Self::State;
    /// Whether `step` from `s` is below the convergence tolerance.
    fn step_is_small(&self, s: &Self::State, step: &Step) -> bool;
}

/// Settings of [`levenberg_marquardt`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct LmSettings {
    /// Iteration (linearisation) limit.
    pub max_iterations: usize,
    /// Converged when an accepted step lowers the cost by less than this fraction.
    pub function_tolerance: f64,
    /// Converged when the mean squared residual per corner, `2 cost / corners`, is below this (pixels squared):
    /// exact data.
    pub zero_cost_px2: f64,
    /// Corners taking part, for the exact-data test.
    pub corners: usize,
}

/// What [`levenberg_marquardt`] ends with.
pub(crate) struct LmRun<S, L> {
    /// The unknowns at the end.
    pub state: S,
    /// The linearisation at `state` (`None` only when the start could not be linearised).
    pub lin: Option<L>,
    /// Iterations done.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
    /// Which test stopped the solver.
    pub reason: String,
    /// `1/2 sum rho` at the start (infinite when the start could not be linearised).
    pub initial_cost: f64,
    /// `1/2 sum rho` at the end.
    pub final_cost: f64,
}

/// Levenberg-Marquardt from `state`. Every trial point is linearised at once (one pass over the residuals gives
/// its cost and, when it is accepted, the next normal equations), so the linearisation kept is always that of the
/// current state.
pub(crate) fn levenberg_marquardt<P: ArrowProblem>(
    problem: &P,
    state: P::State,
    settings: &LmSettings,
) -> LmRun<P::State, P::Lin> {
    let mut state = state;
    let mut current = problem.linearise(&state);
    let initial_cost = current.as_ref().map_or(f64::INFINITY, |l| P::system(l).cost);
    let mut cost = initial_cost;
    let mut lambda = INITIAL_LAMBDA;
    let mut nu = 2.0;
    let mut converged = false;
    let mut reason = format!("stopped after {} iterations without meeting a convergence test", settings.max_iterations);
    if current.is_none() {
        reason = "a corner does not project at the starting point".into();
    }
    let corners = settings.corners.max(1) as f64;
    let mut iterations = 0;
    'outer: while iterations < settings.max_iterations {
        let Some(lin) = current.as_ref() else { break };
        if 2.0 * cost / corners < settings.zero_cost_px2 {
            converged = true;
            reason = "residuals at rounding level (exact data)".into();
            break;
        }
        iterations += 1;
        loop {
            let Some(step) = damped_step(P::system(lin), lambda) else {
                lambda *= nu;
                nu *= 2.0;
                if lambda > MAX_LAMBDA {
                    reason = "the normal equations are singular".into();
                    break 'outer;
                }
                continue;
            };
            // Converged before evaluating the step when even the model's best decrease is far below the tolerance
            // (the cost test below would stop after the step, at the price of one more linearisation).
            if lambda <= PREDICTION_MAX_LAMBDA
                && step.predicted <= PREDICTION_FRACTION * settings.function_tolerance * cost
            {
                iterations -= 1;
                converged = true;
                reason = "predicted decrease below tolerance".into();
                break 'outer;
            }
            let trial_state = problem.apply(&state, &step);
            let trial = problem.linearise(&trial_state);
            let new_cost = trial.as_ref().map_or(f64::INFINITY, |l| P::system(l).cost);
            let rho = (cost - new_cost) / step.predicted.max(f64::MIN_POSITIVE);
            if new_cost.is_finite() && new_cost <= cost && rho > 0.0 {
                let small = problem.step_is_small(&state, &step);
                let decrease = cost - new_cost;
                state = trial_state;
                cost = new_cost;
                current = trial;
                lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                if small {
                    converged = true;
                    reason = "step below tolerance".into();
                    break 'outer;
                }
                if decrease <= settings.function_tolerance * cost {
                    converged = true;
                    reason = "cost decrease below tolerance".into();
                    break 'outer;
                }
                break;
            }
            lambda *= nu;
            nu *= 2.0;
            if lambda > MAX_LAMBDA {
                converged = true;
                reason = "no step lowers the cost further".into();
                break 'outer;
            }
        }
    }
    LmRun { state, lin: current, iterations, converged, reason, initial_cost, final_cost: cost }
}
