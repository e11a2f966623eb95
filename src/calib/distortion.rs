//! The linear start of the radial distortion (Zhang 1998 eq. 13).
//!
//! With the closed-form camera and poses, and the distortion at zero, the pixel is linear in `k1, k2`:
//! ```text
//! u~ - u = (u - u0) (k1 r^2 + k2 r^4),   v~ - v = (v - v0) (k1 r^2 + k2 r^4)
//! ```
//! Written for any model through its parameter Jacobian: one Gauss-Newton step on the free coefficients named
//! `k1` and `k2` from zero, which for the radial-tangential family is exactly Zhang's linear least squares. The
//! step is kept only when it lowers the reprojection error. With many views, every few views are used (the two
//! unknowns need few equations).

use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix2xX};

use super::lm::{Obs, Pose};
use super::params::ParamLayout;
use crate::camera::{ModelKind, ProjectJacobians};

/// The coefficients given a linear start.
const LINEAR_START: [&str; 2] = ["k1", "k2"];
/// Two unknowns need few equations: with more corners than this, every few views are used (evenly spread).
const MAX_CORNERS: usize = 5000;

fn sum_sq(model: ModelKind, params: &[f64], views: &[(Obs, Pose)]) -> Option<f64> {
    let m = model.model();
    let mut s = 0.0;
    for (o, p) in views {
        for ((x, meas), &on) in o.object.iter().zip(o.image).zip(o.active) {
            if on {
                s += (m.project(params, &p.apply(x), None)? - meas).norm_squared();
            }
        }
    }
    Some(s)
}

/// Sets the free `k1`, `k2` of `params` by linear least squares (see the module documentation).
pub fn linear_start(model: ModelKind, params: &mut [f64], layout: &ParamLayout, views: &[(Obs, Pose)]) {
    let names = model.param_names();
    let idx: Vec<usize> =
        LINEAR_START.iter().filter_map(|n| names.iter().position(|m| m == n)).filter(|&i| !layout.held[i]).collect();
    if idx.is_empty() {
        return;
    }
    let total: usize = views.iter().map(|(o, _)| o.image.len()).sum();
    let stride = total.div_ceil(MAX_CORNERS).max(1);
    let subset: Vec<(Obs, Pose)> = views.iter().step_by(stride).copied().collect();
    let views = &subset[..];
    let m = model.model();
    let k = idx.len();
    let mut ata = DMatrix::<f64>::zeros(k, k);
    let mut atb = DVector::<f64>::zeros(k);
    let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(params.len()) };
    let mut before = 0.0;
    for (o, p) in views {
        for ((x, meas), &on) in o.object.iter().zip(o.image).zip(o.active) {
            if !on {
                continue;
            }
            let Some(px) = m.project(params, &p.apply(x), Some(&mut jac)) else { return };
            let r = px - meas;
            before += r.norm_squared();
            for row in 0..2 {
                for a in 0..k {
                    let ja = jac.d_params[(row, idx[a])];
                    atb[a] -= ja * r[row];
                    for b in 0..k {
                        ata[(a, b)] += ja * jac.d_params[(row, idx[b])];
                    }
                }
            }
        }
    }
    let Some(delta) = ata.cholesky().map(|c| c.solve(&atb)) else { return };
    let mut trial = params.to_vec();
    for (a, &i) in idx.iter().enumerate() {
        trial[i] += delta[a];
    }
    if let Some(a) = sum_sq(model, &trial, views) {
        if a < before {
            params.copy_from_slice(&trial);
        }
    }
}
