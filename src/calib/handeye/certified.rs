//! The certifiably globally optimal hand-eye solve (feature `certified`): a semidefinite (Shor) relaxation of the
//! joint rotation and translation least squares, solved with clarabel, and a certificate that says whether the
//! relaxation was tight, in which case the answer is the global minimum.
//!
//! # The problem
//! The unified form of both setups ([`super::Setup::motion`]): views `i` with the robot's known motion `M_i`
//! (eye-in-hand `base_from_gripper_i`, eye-to-hand `gripper_from_base_i`), the measured `C_i = cam_from_board_i`,
//! and the unknowns `X` (`gripper_from_cam` or `base_from_cam`) and `Z` (`base_from_board` or
//! `gripper_from_board`) with `M_i X C_i = Z`. The cost is
//! ```text
//! f = sum_i  w_r ||R_Mi R_X R_Ci - R_Z||_F^2  +  w_t ||R_Mi (R_X t_Ci + t_X) + t_Mi - t_Z||^2
//! ```
//! with [`Weights`] `w = 1 / sigma^2` (`sigma_r` in radians, `sigma_t` in metres; the default is 0.5 degrees and
//! 2 mm). Both residuals are linear in `x = [vec(R_X); vec(R_Z)]` (18 values, columns stacked) and the
//! translations `tau = [t_X; t_Z]`, with a constant: `f = |A [1; x] + D tau|^2`. Given the rotations the
//! translations are a linear least squares, `tau = -H^-1 G [1; x]`; eliminating them (the Schur complement)
//! leaves `f = [1; x]^T Q [1; x]` with a 19x19 positive semidefinite `Q`.
//!
//! # The relaxation
//! With `Y = [1; x] [1; x]^T` the cost is `trace(Q Y)` and every rotation constraint is linear in `Y`:
//! `Y_00 = 1`; for each of `R_X` and `R_Z` the orthonormal columns (`R^T R = I`, 6 equations) and rows
//! (`R R^T = I`, 6) and the right-handedness of the columns (`c_i x c_j = c_k`, 9) and of the rows
//! (`r_i x r_j = r_k`, 9), where the right-hand sides are the homogenising row's entries `Y_0k`: 61 equations in
//! all. Dropping `rank(Y) = 1` leaves the convex problem `min trace(Q Y)`, `Y` PSD, the 61 equations: its optimum
//! is a lower bound on `f` over SO(3) x SO(3) x R^6. The constraints are redundant for rank-one `Y` (orthonormal
//! columns imply orthonormal rows), not for the relaxation: the redundant ones, and the handedness equations that
//! exclude reflections, are what make it tight (Briales and Gonzalez-Jimenez 2017, Giamou et al. 2019).
//!
//! clarabel's form: the variables are `svec(Y)` (its upper triangle column by column, off-diagonal entries times
//! sqrt(2), as clarabel's `PSDTriangleConeT` takes them), the 61 equations a zero cone and `svec(Y)` itself the
//! PSD cone. `Q` is divided by its largest entry so that clarabel's tolerances are relative to a cost of order one.
//!
//! # Rounding and the certificate
//! `[1; x]` is the top eigenvector of `Y` scaled to a leading 1; each rotation is projected to SO(3)
//! ([`nearest_rotation`]) and the translations follow from the linear least squares. Then a few Gauss-Newton steps
//! on SO(3) x R^3 x SO(3) x R^3 on the same cost polish the last digits that the interior-point solve leaves
//! (about 1e-8 in the rotations; exact data then give the exact answer to 1e-9, tested); a step is kept only when
//! it lowers the cost. The [`Certificate`] compares the cost of the returned solution with the lower bound that
//! clarabel's dual multipliers prove (polished at the solution and evaluated in double precision, see
//! `dual_bound`), and reports the eigenvalue ratio of `Y`: the relaxation is tight, and the solution globally
//! optimal, when `Y` is rank one and the bound is attained.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, SymmetricEigen, Vector3};

use crate::error::{Error, Result};
use crate::transform::{nearest_rotation, Transform};

/// Default rotation noise, radians (0.5 degrees): the default weight is `1 / sigma^2`.
pub const DEFAULT_SIGMA_ROTATION_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Default translation noise, metres (2 mm).
pub const DEFAULT_SIGMA_TRANSLATION_M: f64 = 0.002;

/// Tight when the second eigenvalue of `Y` is below this fraction of the first. A rank-one optimum leaves the
/// interior-point solution's other eigenvalues at the order of the solver's complementarity gap. Measured on 1,600
/// seeded sets of 3-5 views with huge noise (1-2 rad, 0.1-0.3 m) and 64 of unrelated random poses: tight cases
/// reach at most 4.3e-6 (most below 1e-7), loose ones start at 1.1e-2. 1e-4 sits between, 1.4 decades above the
/// first and 2 below the second.
pub const TIGHT_EIGENVALUE_RATIO: f64 = 1e-4;
/// Tight when the relative duality gap (cost of the solution minus the proven lower bound, over
/// `max(1, |bound|)`) is below this. On the same sets the tight cases reach at most 2.1e-9 (the bound is evaluated
/// in double precision from polished multipliers, so only rounding remains) and the loose ones start at 4.5e-6.
/// A gap below this with a large eigenvalue ratio is a loose relaxation whose rounded solution happens to be
/// nearly optimal: `tight` asks for both.
pub const TIGHT_DUALITY_GAP: f64 = 1e-6;

/// Weights of the cost: `1 / sigma^2` with `sigma` the noise of the measured poses' rotations (radians) and
/// translations (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// Weight of `||R_Mi R_X R_Ci - R_Z||_F^2`, 1/rad^2.
    pub rotation: f64,
    /// Weight of the squared translation residual, 1/m^2.
    pub translation: f64,
}

impl Weights {
    /// The weights of noise `sigma_rotation` (radians) and `sigma_translation` (metres).
    pub fn from_sigmas(sigma_rotation: f64, sigma_translation: f64) -> Self {
        Weights { rotation: 1.0 / (sigma_rotation * sigma_rotation), translation: 1.0 / (sigma_translation.powi(2)) }
    }
}

impl Default for Weights {
    /// 0.5 degrees and 2 mm.
    fn default() -> Self {
        Weights::from_sigmas(DEFAULT_SIGMA_ROTATION_RAD, DEFAULT_SIGMA_TRANSLATION_M)
    }
}

/// What the relaxation says about the solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// Both [`TIGHT_EIGENVALUE_RATIO`] and [`TIGHT_DUALITY_GAP`] met: the solution is the global minimum.
    pub tight: bool,
    /// Second over first eigenvalue of the SDP's `Y` (0 for rank one).
    pub eigenvalue_ratio: f64,
    /// `(rounded_cost - lower_bound) / max(1, |lower_bound|)`.
    pub duality_gap: f64,
    /// The SDP's optimum (its dual objective), in the cost's units: no solution costs less.
    pub lower_bound: f64,
    /// The cost of the returned solution.
    pub rounded_cost: f64,
    /// clarabel's status (`Solved`, `AlmostSolved`).
    pub solver_status: String,
}

/// A certified hand-eye solution.
#[derive(Clone, Debug)]
pub struct Certified {
    /// `gripper_from_cam` (eye-in-hand) or `base_from_cam` (eye-to-hand).
    pub x: Transform,
    /// `base_from_board` (eye-in-hand) or `gripper_from_board` (eye-to-hand).
    pub z: Transform,
    /// The certificate.
    pub certificate: Certificate,
    /// Iterations of the interior-point solve.
    pub iterations: u32,
}

/// Size of the homogenised variable `[1; vec(R_X); vec(R_Z)]`.
const N: usize = 19;
type Mat19 = SMatrix<f64, N, N>;
type Vec19 = SVector<f64, N>;

/// Index in `[1; vec(R_X); vec(R_Z)]` of `R_X[r, c]` (`which` 0) or `R_Z[r, c]` (`which` 1).
fn var(which: usize, r: usize, c: usize) -> usize {
    1 + 9 * which + r + 3 * c
}

/// The cost as a quadratic form in `[1; x]`, and the translations as a linear map of it.
struct Quadratic {
    /// `f = [1; x]^T q [1; x]` with the translations at their optimum.
    q: Mat19,
    /// `tau = [t_X; t_Z] = -h_inv g [1; x]`.
    h_inv: Matrix6<f64>,
    g: SMatrix<f64, 6, N>,
}

fn quadratic(motions: &[Transform], cam_from_board: &[Transform], w: Weights) -> Result<Quadratic> {
    let mut q = Mat19::zeros();
    let mut f = Mat19::zeros();
    let mut h = Matrix6::zeros();
    let mut g = SMatrix::<f64, 6, N>::zeros();
    for (m, c) in motions.iter().zip(cam_from_board) {
        // Rotation: vec(R_M R_X R_C - R_Z), 9 rows over [1; x].
        let mut a = SMatrix::<f64, 9, N>::zeros();
        for r in 0..3 {
            for col in 0..3 {
                let row = r + 3 * col;
                for i in 0..3 {
                    for j in 0..3 {
                        a[(row, var(0, i, j))] += m.rot[(r, i)] * c.rot[(j, col)];
                    }
                }
                a[(row, var(1, r, col))] -= 1.0;
            }
        }
        q += w.rotation * a.transpose() * a;
        // Translation: B [1; x] + D tau with B = [t_M, R_M R_X t_C, 0] and D = [R_M, -I].
        let mut b = SMatrix::<f64, 3, N>::zeros();
        for r in 0..3 {
            b[(r, 0)] = m.t[r];
            for i in 0..3 {
                for j in 0..3 {
                    b[(r, var(0, i, j))] += m.rot[(r, i)] * c.t[j];
                }
            }
        }
        let mut d = SMatrix::<f64, 3, 6>::zeros();
        d.fixed_view_mut::<3, 3>(0, 0).copy_from(&m.rot);
        d.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-Matrix3::identity()));
        f += b.transpose() * b;
        h += d.transpose() * d;
        g += d.transpose() * b;
    }
    // H is singular when the motions' rotations share one axis (the translation along it is free).
    let eig = h.symmetric_eigen();
    let min = eig.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
    if min.is_nan() || min <= 1e-9 * motions.len() as f64 {
        return Err(Error::Degenerate(
            "the robot's motions all rotate about one axis (or not at all): the translations along it are not \
             determined (rotate the gripper about at least two different axes)"
                .into(),
        ));
    }
    let h_inv =
        eig.eigenvectors * Matrix6::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l)) * eig.eigenvectors.transpose();
    q += w.translation * (f - g.transpose() * h_inv * g);
    let q = 0.5 * (q + q.transpose());
    Ok(Quadratic { q, h_inv, g })
}

/// `[1; vec(R_X); vec(R_Z)]`.
fn stacked(rx: &Matrix3<f64>, rz: &Matrix3<f64>) -> Vec19 {
    let mut v = Vec19::zeros();
    v[0] = 1.0;
    for r in 0..3 {
        for c in 0..3 {
            v[var(0, r, c)] = rx[(r, c)];
            v[var(1, r, c)] = rz[(r, c)];
        }
    }
    v
}

/// `(t_X, t_Z)`: the translations' least squares given the rotations.
fn translations(quad: &Quadratic, v: &Vec19) -> (Vector3<f64>, Vector3<f64>) {
    let tau = -(quad.h_inv * (quad.g * v));
    (Vector3::new(tau[0], tau[1], tau[2]), Vector3::new(tau[3], tau[4], tau[5]))
}

/// The cost `f` of `X`, `Z`, evaluated on the residuals.
fn cost(motions: &[Transform], cam_from_board: &[Transform], w: Weights, x: &Transform, z: &Transform) -> f64 {
    motions
        .iter()
        .zip(cam_from_board)
        .map(|(m, c)| {
            let er = m.rot * x.rot * c.rot - z.rot;
            let et = m.rot * (x.rot * c.t + x.t) + m.t - z.t;
            w.rotation * er.norm_squared() + w.translation * et.norm_squared()
        })
        .sum()
}

/// Gauss-Newton on the cost from `(x, z)`, steps `Transform::moved` on each (12 unknowns); a step is kept only
/// when it lowers the cost.
fn gauss_newton(
    motions: &[Transform],
    cam_from_board: &[Transform],
    w: Weights,
    mut x: Transform,
    mut z: Transform,
    max_steps: usize,
) -> (Transform, Transform, f64) {
    let (sr, st) = (w.rotation.sqrt(), w.translation.sqrt());
    let mut current = cost(motions, cam_from_board, w, &x, &z);
    for _ in 0..max_steps {
        let mut jtj = SMatrix::<f64, 12, 12>::zeros();
        let mut jtr = SVector::<f64, 12>::zeros();
        for (m, c) in motions.iter().zip(cam_from_board) {
            // 9 rotation rows then 3 translation rows; unknowns [w_X, t_X, w_Z, t_Z].
            let mut j = SMatrix::<f64, 12, 12>::zeros();
            let mut r = SVector::<f64, 12>::zeros();
            let er = m.rot * x.rot * c.rot - z.rot;
            let xtc = x.rot * c.t;
            let et = m.rot * (xtc + x.t) + m.t - z.t;
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = 1.0;
                let ek = e.cross_matrix();
                let dx = m.rot * ek * x.rot * c.rot;
                let dz = -(ek * z.rot);
                for col in 0..3 {
                    for row in 0..3 {
                        j[(row + 3 * col, k)] = sr * dx[(row, col)];
                        j[(row + 3 * col, 6 + k)] = sr * dz[(row, col)];
                    }
                }
                let dt = m.rot * e.cross(&xtc);
                for row in 0..3 {
                    j[(9 + row, k)] = st * dt[row];
                }
            }
            for row in 0..3 {
                for col in 0..3 {
                    j[(9 + row, 3 + col)] = st * m.rot[(row, col)];
                }
                j[(9 + row, 9 + row)] = -st;
            }
            for col in 0..3 {
                for row in 0..3 {
                    r[row + 3 * col] = sr * er[(row, col)];
                }
            }
            for row in 0..3 {
                r[9 + row] = st * et[row];
            }
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        }
        let Some(chol) = jtj.cholesky() else { break };
        let step = -chol.solve(&jtr);
        let nx = x.moved(&step.as_slice()[0..6]);
        let nz = z.moved(&step.as_slice()[6..12]);
        let next = cost(motions, cam_from_board, w, &nx, &nz);
        if next.is_nan() || next >= current {
            break;
        }
        (x, z, current) = (nx, nz, next);
        if step.norm() < 1e-14 {
            break;
        }
    }
    (x, z, current)
}

/// One linear equation on `Y`: `sum coef Y[p, q] = rhs` (each `(p, q)` counted once as written, not mirrored).
struct Equation {
    terms: Vec<(usize, usize, f64)>,
    rhs: f64,
}

/// The 61 equations of the relaxation (see the module documentation).
fn equations() -> Vec<Equation> {
    let mut eqs = vec![Equation { terms: vec![(0, 0, 1.0)], rhs: 1.0 }];
    for which in 0..2 {
        let f = |r: usize, c: usize| var(which, r, c);
        for i in 0..3 {
            for j in i..3 {
                let rhs = if i == j { 1.0 } else { 0.0 };
                // Columns i and j: sum_r R[r, i] R[r, j]; rows i and j: sum_c R[i, c] R[j, c].
                eqs.push(Equation { terms: (0..3).map(|r| (f(r, i), f(r, j), 1.0)).collect(), rhs });
                eqs.push(Equation { terms: (0..3).map(|c| (f(i, c), f(j, c), 1.0)).collect(), rhs });
            }
        }
        for (i, j, k) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
            for (a, b, c) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
                // Columns: (c_i x c_j)[a] = c_i[b] c_j[c] - c_i[c] c_j[b] = c_k[a] (times the homogenising 1).
                eqs.push(Equation {
                    terms: vec![(f(b, i), f(c, j), 1.0), (f(c, i), f(b, j), -1.0), (0, f(a, k), -1.0)],
                    rhs: 0.0,
                });
                // Rows: (r_i x r_j)[a] = R[i, b] R[j, c] - R[i, c] R[j, b] = R[k, a].
                eqs.push(Equation {
                    terms: vec![(f(i, b), f(j, c), 1.0), (f(i, c), f(j, b), -1.0), (0, f(k, a), -1.0)],
                    rhs: 0.0,
                });
            }
        }
    }
    eqs
}

/// Index of `Y[p, q]` (`p <= q`) in clarabel's `svec`: the upper triangle column by column.
fn svec_index(p: usize, q: usize) -> usize {
    q * (q + 1) / 2 + p
}

/// The symmetric matrix `A` of an equation: `trace(A Y) = sum coef Y[p, q]` for symmetric `Y`.
fn equation_matrix(eq: &Equation) -> Mat19 {
    let mut a = Mat19::zeros();
    for &(p, q, coef) in &eq.terms {
        a[(p, q)] += 0.5 * coef;
        a[(q, p)] += 0.5 * coef;
    }
    a
}

/// The SDP's solution: `Y`, the multipliers `lambda` of the equations (the dual solution: `Q / scale - sum
/// lambda_k A_k` is PSD and `sum lambda_k b_k` is the dual objective), `scale` (`Q`'s largest entry, the SDP's
/// units), the status and the iterations.
struct Relaxation {
    y: Mat19,
    lambda: Vec<f64>,
    scale: f64,
    status: SolverStatus,
    iterations: u32,
}

/// The lower bound on the cost that multipliers `lambda` prove (weak duality, in the SDP's units): for every
/// feasible `v = [1; vec(R_X); vec(R_Z)]`, `v^T Q v = v^T S v + sum lambda_k b_k` with `S = Q - sum lambda_k A_k`,
/// and `|v|^2 = 7`, so `f >= sum lambda_k b_k + 7 min(0, lambda_min(S))`. Evaluated here in double precision
/// rather than taken from the solver's reported objective, whose accuracy is the solver's tolerance times the scale.
fn dual_bound(q: &Mat19, eqs: &[Equation], mats: &[Mat19], lambda: &[f64]) -> f64 {
    let mut sm = *q;
    let mut bound = 0.0;
    for ((eq, a), l) in eqs.iter().zip(mats).zip(lambda) {
        sm -= *l * a;
        bound += l * eq.rhs;
    }
    let min = SymmetricEigen::new(sm).eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
    bound + 7.0 * min.min(0.0)
}

/// The multipliers moved by the least correction that makes `S v = 0` at the solution `v` (the stationarity that a
/// tight relaxation's multipliers meet exactly): removes the interior-point solve's last inaccuracy.
fn polished(q: &Mat19, mats: &[Mat19], lambda: &[f64], v: &Vec19) -> Option<Vec<f64>> {
    let m = mats.len();
    let mut l = nalgebra::DMatrix::zeros(N, m);
    for (k, a) in mats.iter().enumerate() {
        l.set_column(k, &(a * v));
    }
    let lam = nalgebra::DVector::from_column_slice(lambda);
    let r = nalgebra::DVector::from_column_slice((q * v).as_slice()) - &l * &lam;
    let d = l.svd(true, true).solve(&r, 1e-12).ok()?;
    Some((lam + d).iter().copied().collect())
}

fn solve_relaxation(q: &Mat19) -> Result<Relaxation> {
    let scale = q.amax();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Degenerate(format!("the hand-eye cost has no finite non-zero entry (largest {scale})")));
    }
    let qs = q / scale;
    let nv = N * (N + 1) / 2;
    let sqrt2 = std::f64::consts::SQRT_2;
    let mut cost = vec![0.0; nv];
    for qq in 0..N {
        for p in 0..=qq {
            cost[svec_index(p, qq)] = if p == qq { qs[(p, p)] } else { sqrt2 * qs[(p, qq)] };
        }
    }
    let eqs = equations();
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(eqs.len() + nv);
    for (row, eq) in eqs.iter().enumerate() {
        for &(p, q, coef) in &eq.terms {
            let (p, q) = if p <= q { (p, q) } else { (q, p) };
            rows.push(row);
            cols.push(svec_index(p, q));
            vals.push(if p == q { coef } else { coef / sqrt2 });
        }
        b.push(eq.rhs);
    }
    // svec(Y) in the PSD cone: s = 0 - (-I) svec(Y).
    for k in 0..nv {
        rows.push(eqs.len() + k);
        cols.push(k);
        vals.push(-1.0);
        b.push(0.0);
    }
    let a = CscMatrix::new_from_triplets(eqs.len() + nv, nv, rows, cols, vals);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let cones = [SupportedConeT::ZeroConeT(eqs.len()), SupportedConeT::PSDTriangleConeT(N)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .tol_ktratio(1e-8)
        .build()
        .map_err(|e| Error::Solver(format!("clarabel's settings: {e}")))?;
    let mut solver = DefaultSolver::new(&p, &cost, &a, &b, &cones, settings)
        .map_err(|e| Error::Solver(format!("clarabel refused the problem: {e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(Error::Solver(format!(
            "the hand-eye relaxation (clarabel) stopped with status {:?} after {} iterations",
            sol.status, sol.iterations
        )));
    }
    let mut y = Mat19::zeros();
    for qq in 0..N {
        for p in 0..=qq {
            let v = sol.x[svec_index(p, qq)];
            let v = if p == qq { v } else { v / sqrt2 };
            y[(p, qq)] = v;
            y[(qq, p)] = v;
        }
    }
    // clarabel's dual z of `A svec(Y) + s = b`: the cost is `-A^T z`, so the equations' multipliers are `-z`.
    let lambda = sol.z[..eqs.len()].iter().map(|z| -z).collect();
    Ok(Relaxation { y, lambda, scale, status: sol.status, iterations: sol.iterations })
}

/// The certified hand-eye solve of `M_i X C_i = Z` (see the module documentation): `motions` are the robot's
/// `M_i` ([`super::Setup::motion`]), `cam_from_board` the measured `C_i`, of the same views.
pub fn solve(motions: &[Transform], cam_from_board: &[Transform], weights: Weights) -> Result<Certified> {
    if motions.len() != cam_from_board.len() {
        return Err(Error::InvalidArgument(format!(
            "{} robot motions but {} board poses",
            motions.len(),
            cam_from_board.len()
        )));
    }
    if motions.len() < 3 {
        return Err(Error::TooFewViews {
            usable: motions.len(),
            needed: 3,
            detail: "; the certified hand-eye solve needs three views (two motions)".into(),
        });
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !(positive(weights.rotation) && positive(weights.translation)) {
        return Err(Error::InvalidArgument(format!("hand-eye weights must be positive and finite: {weights:?}")));
    }
    let finite = |t: &Transform| t.rot.iter().chain(t.t.iter()).all(|v| v.is_finite());
    if !motions.iter().chain(cam_from_board).all(finite) {
        return Err(Error::InvalidArgument("a robot motion or board pose is not finite".into()));
    }
    let quad = quadratic(motions, cam_from_board, weights)?;
    let relax = solve_relaxation(&quad.q)?;
    let eig = SymmetricEigen::new(relax.y);
    let mut order: Vec<usize> = (0..N).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let (l1, l2) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    let top = eig.eigenvectors.column(order[0]);
    if top[0].is_nan() || top[0].abs() <= 1e-12 {
        return Err(Error::Solver("the relaxation's top eigenvector has no homogenising component".into()));
    }
    let v: Vec19 = top / top[0];
    let rx = Matrix3::from_fn(|r, c| v[var(0, r, c)]);
    let rz = Matrix3::from_fn(|r, c| v[var(1, r, c)]);
    let (rx, rz) = match (nearest_rotation(&rx), nearest_rotation(&rz)) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(Error::Solver("no rotation near the relaxation's solution (SVD failed)".into())),
    };
    let (tx, tz) = translations(&quad, &stacked(&rx, &rz));
    let (x, z, rounded_cost) =
        gauss_newton(motions, cam_from_board, weights, Transform::new(rx, tx), Transform::new(rz, tz), 10);
    let eigenvalue_ratio = if l1 > 0.0 { (l2 / l1).max(0.0) } else { f64::INFINITY };
    // The bound: from clarabel's multipliers, and from them polished at the solution; both are proofs.
    let qs = quad.q / relax.scale;
    let eqs = equations();
    let mats: Vec<Mat19> = eqs.iter().map(equation_matrix).collect();
    let mut bound = dual_bound(&qs, &eqs, &mats, &relax.lambda);
    if let Some(lambda) = polished(&qs, &mats, &relax.lambda, &stacked(&x.rot, &z.rot)) {
        bound = bound.max(dual_bound(&qs, &eqs, &mats, &lambda));
    }
    let lower_bound = bound * relax.scale;
    let duality_gap = (rounded_cost - lower_bound) / lower_bound.abs().max(1.0);
    Ok(Certified {
        x,
        z,
        certificate: Certificate {
            tight: eigenvalue_ratio < TIGHT_EIGENVALUE_RATIO && duality_gap < TIGHT_DUALITY_GAP,
            eigenvalue_ratio,
            duality_gap,
            lower_bound,
            rounded_cost,
            solver_status: format!("{:?}", relax.status),
        },
        iterations: relax.iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::handeye::{closed_form, Setup};
    use crate::rng::Rng;
    use crate::transform::rotation_log;
    use nalgebra::Rotation3;

    fn tr(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Transform {
        Transform::new(Rotation3::from_euler_angles(rx, ry, rz).into_inner(), Vector3::from(t))
    }

    fn random_rotation(rng: &mut Rng, max_angle: f64) -> Matrix3<f64> {
        let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        Rotation3::new(axis * rng.uniform(0.0, max_angle)).into_inner()
    }

    /// Board poses in the camera: 0.3-0.6 m in front, tilted up to 40 degrees off the optical axis, any roll.
    fn board_views(rng: &mut Rng, n: usize) -> Vec<Transform> {
        (0..n)
            .map(|_| {
                let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.uniform(-3.2, 3.2)).into_inner();
                let tilt_dir = rng.uniform(0.0, std::f64::consts::TAU);
                let tilt_axis = nalgebra::Unit::new_normalize(Vector3::new(tilt_dir.cos(), tilt_dir.sin(), 0.0));
                let tilt = Rotation3::from_axis_angle(&tilt_axis, rng.uniform(0.0, 40f64.to_radians())).into_inner();
                let depth = rng.uniform(0.3, 0.6);
                let t = Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), depth);
                Transform::new(tilt * roll, t)
            })
            .collect()
    }

    /// The measured pose: rotation times exp([w]), w ~ N(0, sigma_r^2 I), plus N(0, sigma_t^2 I) on t.
    fn perturbed(rng: &mut Rng, c: &Transform, sigma_r: f64, sigma_t: f64) -> Transform {
        let w = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma_r;
        let dt = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma_t;
        Transform::new(c.rot * Rotation3::new(w).into_inner(), c.t + dt)
    }

    /// Motions `M_i = Z inverse(C_i) inverse(X)` of exact board views.
    fn motions_of(x: &Transform, z: &Transform, views: &[Transform]) -> Vec<Transform> {
        views.iter().map(|c| z.compose(&c.inverse()).compose(&x.inverse())).collect()
    }

    fn rot_err(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        rotation_log(&(a * b.transpose())).norm()
    }

    #[test]
    fn the_quadratic_form_is_the_cost() {
        let mut rng = Rng::new(7);
        let x = tr(0.1, -0.05, 1.4, [0.0144, -0.1079, -0.0819]);
        let z = tr(0.02, 0.03, -0.5, [0.7, -0.1, 0.05]);
        let views = board_views(&mut rng, 8);
        let motions = motions_of(&x, &z, &views);
        let noisy: Vec<Transform> = views.iter().map(|c| perturbed(&mut rng, c, 0.01, 0.005)).collect();
        let w = Weights::default();
        let quad = quadratic(&motions, &noisy, w).unwrap();
        // Any rotations: the form equals the cost with the translations at their least squares.
        for _ in 0..3 {
            let (rx, rz) = (random_rotation(&mut rng, 3.0), random_rotation(&mut rng, 3.0));
            let v = stacked(&rx, &rz);
            let (tx, tz) = translations(&quad, &v);
            let direct = cost(&motions, &noisy, w, &Transform::new(rx, tx), &Transform::new(rz, tz));
            let form = (v.transpose() * quad.q * v)[0];
            assert!((direct - form).abs() < 1e-9 * direct.max(1.0), "{direct} {form}");
            // And those translations are the minimum: moving them costs more.
            let moved = cost(
                &motions,
                &noisy,
                w,
                &Transform::new(rx, tx + Vector3::new(1e-3, 0.0, 0.0)),
                &Transform::new(rz, tz),
            );
            assert!(moved > direct);
        }
        // Every equation holds for rotations and fails for a reflection.
        let (rx, rz) = (random_rotation(&mut rng, 3.0), random_rotation(&mut rng, 3.0));
        let y_of = |v: &Vec19| v * v.transpose();
        let residual = |y: &Mat19| {
            equations()
                .iter()
                .map(|e| (e.terms.iter().map(|&(p, q, c)| c * y[(p, q)]).sum::<f64>() - e.rhs).abs())
                .fold(0.0, f64::max)
        };
        assert_eq!(equations().len(), 61);
        assert!(residual(&y_of(&stacked(&rx, &rz))) < 1e-12);
        assert!(residual(&y_of(&stacked(&(-rx), &rz))) > 0.5);
    }

    #[test]
    fn exact_data_give_the_exact_answer_in_both_setups() {
        let mut rng = Rng::new(11);
        // Eye-in-hand: X = gripper_from_cam, Z = base_from_board, M = base_from_gripper.
        // Eye-to-hand: X = base_from_cam, Z = gripper_from_board, M = gripper_from_base (the robot's inverse).
        let cases = [
            (
                Setup::EyeInHand,
                tr(0.1, -0.05, 1.4, [0.0144, -0.1079, -0.0819]),
                tr(0.02, 0.03, -0.5, [0.7, -0.1, 0.05]),
            ),
            (Setup::EyeToHand, tr(2.0, 0.3, -0.7, [1.2, 0.4, 0.9]), tr(-0.2, 0.1, 0.4, [0.02, 0.01, 0.12])),
        ];
        for (setup, x, z) in cases {
            let views = board_views(&mut rng, 12);
            let base_from_gripper: Vec<Transform> = match setup {
                Setup::EyeInHand => motions_of(&x, &z, &views),
                Setup::EyeToHand => motions_of(&x, &z, &views).iter().map(Transform::inverse).collect(),
            };
            let motions: Vec<Transform> = base_from_gripper.iter().map(|g| setup.motion(g)).collect();
            let sol = solve(&motions, &views, Weights::default()).unwrap();
            let c = &sol.certificate;
            assert!(rot_err(&sol.x.rot, &x.rot) < 1e-9, "{setup:?} {:e}", rot_err(&sol.x.rot, &x.rot));
            assert!(rot_err(&sol.z.rot, &z.rot) < 1e-9, "{setup:?}");
            assert!((sol.x.t - x.t).norm() < 1e-9, "{setup:?} {:e}", (sol.x.t - x.t).norm());
            assert!((sol.z.t - z.t).norm() < 1e-9, "{setup:?}");
            assert!(c.tight, "{setup:?} {c:?}");
            assert!(c.rounded_cost < 1e-12, "{c:?}");
            assert!(c.lower_bound.abs() < 1e-5, "{c:?}");
        }
    }

    #[test]
    fn noisy_views_give_a_tight_certificate_and_the_local_optimum() {
        let mut rng = Rng::new(2024);
        let (sr, st) = (DEFAULT_SIGMA_ROTATION_RAD, DEFAULT_SIGMA_TRANSLATION_M);
        for trial in 0..3 {
            let x = Transform::new(random_rotation(&mut rng, 3.0), Vector3::new(0.02, -0.1, 0.08));
            let z = Transform::new(random_rotation(&mut rng, 3.0), Vector3::new(0.8, 0.1, -0.2));
            let views = board_views(&mut rng, 20);
            let motions = motions_of(&x, &z, &views);
            let measured: Vec<Transform> = views.iter().map(|c| perturbed(&mut rng, c, sr, st)).collect();
            let w = Weights::default();
            let sol = solve(&motions, &measured, w).unwrap();
            let c = &sol.certificate;
            assert!(c.tight, "trial {trial}: {c:?}");
            assert!(c.lower_bound <= c.rounded_cost + 1e-6 * c.rounded_cost, "{c:?}");
            // The closed form, polished by Gauss-Newton on the same cost, reaches the same minimum.
            let (cx, cz) =
                closed_form(Setup::EyeInHand, crate::calib::handeye::ClosedForm::Park, &motions, &measured).unwrap();
            let (lx, lz, lcost) = gauss_newton(&motions, &measured, w, cx, cz, 50);
            assert!(rot_err(&sol.x.rot, &lx.rot) < 1e-7, "{:e}", rot_err(&sol.x.rot, &lx.rot));
            assert!(rot_err(&sol.z.rot, &lz.rot) < 1e-7);
            assert!((sol.x.t - lx.t).norm() < 1e-8, "{:e}", (sol.x.t - lx.t).norm());
            assert!((sol.z.t - lz.t).norm() < 1e-8);
            assert!((c.rounded_cost - lcost).abs() < 1e-8 * lcost, "{} {lcost}", c.rounded_cost);
            // The noise is what the weights say: the answer is near the truth.
            assert!(rot_err(&sol.x.rot, &x.rot) < 5.0 * sr, "{}", rot_err(&sol.x.rot, &x.rot));
            assert!((sol.x.t - x.t).norm() < 10.0 * st);
        }
    }

    #[test]
    fn bad_inputs_are_refused() {
        let mut rng = Rng::new(3);
        let x = tr(0.1, -0.05, 1.4, [0.01, -0.1, -0.08]);
        let z = tr(0.0, 0.0, 0.0, [0.6, 0.1, -0.3]);
        let views = board_views(&mut rng, 5);
        let motions = motions_of(&x, &z, &views);
        assert!(matches!(solve(&motions[..4], &views, Weights::default()), Err(Error::InvalidArgument(_))));
        assert!(matches!(solve(&motions[..2], &views[..2], Weights::default()), Err(Error::TooFewViews { .. })));
        let w = Weights { rotation: 0.0, translation: 1.0 };
        assert!(matches!(solve(&motions, &views, w), Err(Error::InvalidArgument(_))));
        // Motions about one axis only leave the translation along it free.
        let robot: Vec<Transform> =
            (0..6).map(|i| tr(0.0, 0.0, 0.3 * i as f64, [0.5 + 0.02 * i as f64, 0.1, 0.4])).collect();
        let cams: Vec<Transform> = robot.iter().map(|g| x.inverse().compose(&g.inverse()).compose(&z)).collect();
        match solve(&robot, &cams, Weights::default()) {
            Err(Error::Degenerate(m)) => assert!(m.contains("one axis"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    /// Few views with huge noise (radians, metres) on the board poses: where a relaxation can be loose.
    fn huge_noise_case(seed: u64, n: usize, sigma_r: f64, sigma_t: f64) -> (Vec<Transform>, Vec<Transform>) {
        let mut rng = Rng::new(seed);
        let x = Transform::new(random_rotation(&mut rng, 3.0), Vector3::new(0.02, -0.1, 0.08));
        let z = Transform::new(random_rotation(&mut rng, 3.0), Vector3::new(0.8, 0.1, -0.2));
        let views = board_views(&mut rng, n);
        let motions = motions_of(&x, &z, &views);
        (motions, views.iter().map(|c| perturbed(&mut rng, c, sigma_r, sigma_t)).collect())
    }

    #[test]
    fn a_loose_relaxation_is_reported() {
        // Found by a seeded search (1,600 sets of 3-5 views with 1-2 rad and 0.1-0.3 m noise, about 1.5% loose):
        // three views, 1.5 rad and 0.1 m of noise on the board poses.
        let (motions, measured) = huge_noise_case(41, 3, 1.5, 0.1);
        let sol = solve(&motions, &measured, Weights::default()).unwrap();
        let c = &sol.certificate;
        assert!(!c.tight, "{c:?}");
        assert!(c.eigenvalue_ratio > 1e-2, "{c:?}");
        assert!(c.duality_gap > 1e-4, "{c:?}");
        // The bound is still a bound: the returned solution costs more, and so does a local optimum from a start
        // well off it (the closed forms refuse three views this noisy: their motions look like one axis).
        assert!(c.lower_bound < c.rounded_cost, "{c:?}");
        let (sx, sz) =
            (sol.x.moved(&[0.3, -0.2, 0.4, 0.05, 0.0, -0.05]), sol.z.moved(&[-0.2, 0.3, 0.1, 0.0, 0.05, 0.0]));
        let (_, _, lcost) = gauss_newton(&motions, &measured, Weights::default(), sx, sz, 50);
        assert!(lcost >= c.lower_bound, "{lcost} {c:?}");
        // The same views with moderate noise are tight again.
        let (motions, measured) = huge_noise_case(41, 3, 0.05, 0.01);
        let c = solve(&motions, &measured, Weights::default()).unwrap().certificate;
        assert!(c.tight, "{c:?}");
    }

    #[test]
    fn unrelated_random_poses_can_be_loose() {
        // Motions and board poses drawn independently: no hand-eye transform fits and the cost is large. Most such
        // sets are still tight (59 of 60 of 3-5 views in the search); this one (seed 101) is not.
        let mut rng = Rng::new(101);
        let motions: Vec<Transform> = (0..4)
            .map(|_| {
                let t = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.5;
                Transform::new(random_rotation(&mut rng, 3.1), t)
            })
            .collect();
        let cams = board_views(&mut rng, 4);
        let c = solve(&motions, &cams, Weights::default()).unwrap().certificate;
        assert!(c.rounded_cost > 1e3, "{c:?}");
        assert!(!c.tight && c.eigenvalue_ratio > 1e-2, "{c:?}");
        assert!(c.lower_bound < c.rounded_cost, "{c:?}");
    }
}
