//! The minimax fit of a tile's polynomial ([`super::tiles::TileFit::Minimax`]): minimise the largest distance
//! between the polynomial and the exact map over the tile's check points,
//!
//! ```text
//! minimise  e   subject to  || (u(s_k, t_k) - u_k, v(s_k, t_k) - v_k) || <= e   for every check point k,
//! ```
//!
//! a second-order cone program (one 3-dimensional cone per point) that clarabel solves in pure Rust (no BLAS:
//! only its semidefinite cones need one). It is solved for the correction to the least-squares coefficients,
//! scaled so that the largest least-squares residual is 1.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// The minimax coefficients (same layout as the least-squares ones, `2 n1^2`), or `None` when clarabel does not
/// solve the problem or the result is no better than `start`.
pub(crate) fn fit(n1: usize, checks: &[f64], values: &[(f64, f64)], start: &[f64]) -> Option<Vec<f64>> {
    let nc = n1 * n1;
    let c = checks.len();
    // Monomials s^i t^j of each check point, and the least-squares residuals.
    let mut rows = Vec::with_capacity(c * c);
    let mut worst = 0.0f64;
    for (k, &t) in checks.iter().enumerate() {
        for (l, &s) in checks.iter().enumerate() {
            let mono: Vec<f64> =
                (0..n1).flat_map(|i| (0..n1).map(move |j| s.powi(i as i32) * t.powi(j as i32))).collect();
            let pu: f64 = mono.iter().zip(&start[..nc]).map(|(m, a)| m * a).sum();
            let pv: f64 = mono.iter().zip(&start[nc..]).map(|(m, a)| m * a).sum();
            let (ru, rv) = (values[k * c + l].0 - pu, values[k * c + l].1 - pv);
            worst = worst.max(ru.hypot(rv));
            rows.push((mono, ru, rv));
        }
    }
    if worst <= 0.0 || !worst.is_finite() {
        return None;
    }
    // Variables: du (nc), dv (nc), e. Cone k: (e, ru_k - mono.du, rv_k - mono.dv) in SOC(3), as s = b - A x.
    let nv = 2 * nc + 1;
    let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, (mono, ru, rv)) in rows.iter().enumerate() {
        let r0 = 3 * k;
        ri.push(r0);
        ci.push(2 * nc);
        vals.push(-1.0);
        b.push(0.0);
        for (j, &m) in mono.iter().enumerate() {
            ri.extend([r0 + 1, r0 + 2]);
            ci.extend([j, nc + j]);
            vals.extend([m, m]);
        }
        b.extend([ru / worst, rv / worst]);
    }
    let a = CscMatrix::new_from_triplets(3 * rows.len(), nv, ri, ci, vals);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let mut q = vec![0.0; nv];
    q[2 * nc] = 1.0;
    let cones: Vec<SupportedConeT<f64>> = (0..rows.len()).map(|_| SupportedConeT::SecondOrderConeT(3)).collect();
    let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(100).build().ok()?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    let sol = &solver.solution;
    if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) || sol.x[2 * nc] >= 1.0 {
        return None;
    }
    Some(start.iter().zip(&sol.x[..2 * nc]).map(|(s, d)| s + d * worst).collect())
}
