//! The linear start of the radial distortion (Zhang 1998 eq. 13).
//!
//! With the closed-form camera and poses, and the distortion at zero, the pixel is linear in `k1, k2`:
//! ```text
//! u~ - u = (u - u0) (k1 r^2 + k2 r^4),   v~ - v = (v - v0) (k1 r^2 + k2 r^4)
//! ```
//! Written for any model through the observation model ([`super::observation`]): one Gauss-Newton step on the
//! free coefficients the model's registry row names for it (`k1` and `k2`) from zero, with the poses known, which
//! for the radial-tangential family is exactly Zhang's linear least squares. The step is kept only when it lowers
//! the reprojection error. With many views, every few views are used (the two unknowns need few equations).

use super::loss::Loss;
use super::observation::{CameraBlock, Link, Observation, Problem, State};
use super::params::{FixedParam, ParamLayout};
use super::CalibView;
use crate::camera::ModelKind;
use crate::transform::Transform;

/// Two unknowns need few equations: with more corners than this, every few views are used (evenly spread).
const MAX_CORNERS: usize = 5000;

/// Sets the free coefficients the registry row names for a linear start (`k1`, `k2`) of `params` by linear
/// least squares (see the module documentation); `views` are the
/// views with their active corners and `cam_from_board`.
pub fn linear_start(
    model: ModelKind,
    params: &mut [f64],
    layout: &ParamLayout,
    views: &[(&CalibView, &[bool], Transform)],
) {
    let names = model.param_names();
    let free: Vec<&str> = model
        .linear_start()
        .iter()
        .copied()
        .filter(|n| names.iter().position(|m| m == n).is_some_and(|i| !layout.held[i]))
        .collect();
    if free.is_empty() {
        return;
    }
    let held: Vec<FixedParam> = names.iter().filter(|n| !free.contains(n)).map(|n| FixedParam::new(n)).collect();
    let Ok(layout) = ParamLayout::new(model, &held, None) else { return };
    let total: usize = views.iter().map(|(v, _, _)| v.image.len()).sum();
    let stride = total.div_ceil(MAX_CORNERS).max(1);
    let observations: Vec<Observation> = views
        .iter()
        .step_by(stride)
        .map(|(v, active, pose)| Observation {
            camera: 0,
            chain: vec![Link::Known(*pose)],
            object: &v.object,
            image: &v.image,
            active: active.to_vec(),
        })
        .collect();
    let Ok(problem) =
        Problem::new(vec![CameraBlock { model: model.model(), layout }], observations, 0, 0, Loss::Squared)
    else {
        return;
    };
    let state = State { params: vec![params.to_vec()], globals: Vec::new(), frames: Vec::new() };
    let Some((before, trial)) = problem.gauss_newton_step(&state) else { return };
    if problem.total_cost(&trial).is_some_and(|after| after < before) {
        params.copy_from_slice(&trial.params[0]);
    }
}
