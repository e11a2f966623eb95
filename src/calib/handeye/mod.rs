//! Hand-eye calibration: eye-in-hand (the camera rides on the robot's gripper, the board is fixed in the robot's
//! base) and eye-to-hand (the camera is fixed, the board rides on the gripper). A configuration of the observation
//! model ([`super::observation`]). Written below for eye-in-hand; eye-to-hand is the same with the robot's pose
//! inverted (`X = base_from_cam`, `Z = gripper_from_board`, chain `[Global(cam_from_base), Known(base_from_gripper_i),
//! Global(gripper_from_board)]`).
//!
//! With the robot's `base_from_gripper_i` per view (known) and the unknowns `X = gripper_from_cam` and
//! `Z = base_from_board`:
//! ```text
//! cam_from_board_i = inverse(X) inverse(base_from_gripper_i) Z       chain [Global(cam_from_gripper),
//!                                                                           Known(gripper_from_base_i),
//!                                                                           Global(base_from_board)]
//! ```
//! 1. [`closed`]: the closed forms (Tsai-Lenz, Park-Martin, Daniilidis, Andreff, Shah) from the views' board
//!    poses; [`closed_form`] applies one to a setup.
//! 2. [`poses`]: maximum likelihood on the board poses alone (rotation and translation residuals weighted by their
//!    noise), the per-pose residuals that name the worst poses, and the covariance of `X` and `Z`.
//! 3. [`refine`]: maximum likelihood over the corners of every view: the reprojection error through
//!    the chain above, over `X` and `Z` with the camera fixed.
//!
//! Motions that cannot determine `X` (fewer than two rotations, or rotations about one axis only, which leave the
//! translation along it free) are refused with [`Error::Degenerate`], naming what is undetermined.

use nalgebra::{Vector2, Vector3};

use super::loss::Loss;
use super::observation::{CameraBlock, Link, Observation, Prior, Problem, State};
use super::params::{FixedParam, ParamLayout};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::transform::Transform;

#[cfg(feature = "certified")]
pub mod certified;
pub mod closed;
pub mod estimate;
pub mod poses;

pub use closed::{motion_pairs, ClosedForm, MIN_AXIS_SPREAD, MIN_MOTION_RAD};
pub use estimate::{estimate, Estimate, EstimateInput, Method};

/// One view of the board: the robot's pose and the corners.
#[derive(Clone, Debug)]
pub struct HandEyeView<'a> {
    /// The robot's `base_from_gripper` when the image was taken.
    pub base_from_gripper: Transform,
    /// Board points, board frame.
    pub object: &'a [Vector3<f64>],
    /// Measured pixels.
    pub image: &'a [Vector2<f64>],
}

/// Where the camera and the board are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setup {
    /// The camera on the gripper, the board fixed in the base: `X = gripper_from_cam`, `Z = base_from_board`.
    EyeInHand,
    /// The camera fixed, the board on the gripper: `X = base_from_cam`, `Z = gripper_from_board`.
    EyeToHand,
}

impl Setup {
    /// The robot's pose as the closed form and the chain use it (`M_i X C_i = Z`): `base_from_gripper`
    /// (eye-in-hand) or its inverse, `gripper_from_base` (eye-to-hand).
    pub fn motion(self, base_from_gripper: &Transform) -> Transform {
        match self {
            Setup::EyeInHand => *base_from_gripper,
            Setup::EyeToHand => base_from_gripper.inverse(),
        }
    }
}

/// A hand-eye calibration.
#[derive(Clone, Debug)]
pub struct HandEye {
    /// The setup.
    pub setup: Setup,
    /// `gripper_from_cam` (eye-in-hand) or `base_from_cam` (eye-to-hand).
    pub x: Transform,
    /// `base_from_board` (eye-in-hand) or `gripper_from_board` (eye-to-hand).
    pub z: Transform,
    /// Standard deviations of `inverse(x)` (`cam_from_gripper` or `cam_from_base`): rotation about the camera's
    /// axes (radians), then translation (metres), from the covariance of the solve.
    pub x_inverse_std: [f64; 6],
    /// Standard deviations of `z` (zero when it was given): rotation (radians), then translation (metres).
    pub z_std: [f64; 6],
    /// The camera (its parameters refined when the intrinsics were estimated jointly, else the input's).
    pub camera: Camera,
    /// RMS reprojection error of every corner through the chain, pixels.
    pub rms_px: f64,
    /// Iterations of the solve.
    pub iterations: usize,
    /// Whether it met a convergence test.
    pub converged: bool,
}

/// The closed-form start of a setup: `(X, Z)` from the robot's `base_from_gripper` and the camera's
/// `cam_from_board` of the same views ([`closed::solve`] on the setup's motions).
pub fn closed_form(
    setup: Setup,
    method: ClosedForm,
    base_from_gripper: &[Transform],
    cam_from_board: &[Transform],
) -> Result<(Transform, Transform)> {
    let motions: Vec<Transform> = base_from_gripper.iter().map(|g| setup.motion(g)).collect();
    closed::solve(method, &motions, cam_from_board)
}

/// Smallest pixel noise (per axis, pixels) the robot-noise model weighs the pixels with.
pub const MIN_PIXEL_SIGMA: f64 = 1e-3;

/// What the corner-based refinement estimates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOptions {
    /// `X` stays at the start (only `Z` moves: the best board for a given `X`, to score someone else's `X`).
    pub x_known: bool,
    /// `Z` stays at the start (the known-mount chain: the board's pose on the gripper is given).
    pub z_known: bool,
    /// The camera's parameters move too (the intrinsics calibrated jointly with the hand-eye transforms).
    pub intrinsics: bool,
    /// The robot's poses have this noise per axis (of `gripper_from_base` eye-in-hand, `base_from_gripper`
    /// eye-to-hand: rotation about its output axes in radians, translation in metres): each view's robot pose is
    /// then an unknown held near the measured one by a prior, and the pixels' noise is estimated from their
    /// residuals to weigh the two. `None`: the robot's poses are exact.
    pub robot_noise: Option<poses::PoseNoise>,
    /// Iteration limit.
    pub max_iterations: usize,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions { x_known: false, z_known: false, intrinsics: false, robot_noise: None, max_iterations: 100 }
    }
}

/// Maximum-likelihood hand-eye calibration over the corners of every view, the camera fixed, from a start (for
/// example [`closed_form`]). The chain of view `i`: eye-in-hand `[Global(cam_from_gripper),
/// Known(gripper_from_base_i), Global(base_from_board)]`, eye-to-hand `[Global(cam_from_base),
/// Known(base_from_gripper_i), Global(gripper_from_board)]`.
pub fn refine(
    setup: Setup,
    camera: &Camera,
    views: &[HandEyeView],
    x: &Transform,
    z: &Transform,
    max_iterations: usize,
) -> Result<HandEye> {
    refine_with(setup, camera, views, x, z, &RefineOptions { max_iterations, ..RefineOptions::default() })
}

/// [`refine`] with a choice of what moves ([`RefineOptions`]): `X`, `Z` and the camera's parameters, each
/// either estimated or held at the start.
pub fn refine_with(
    setup: Setup,
    camera: &Camera,
    views: &[HandEyeView],
    x: &Transform,
    z: &Transform,
    opts: &RefineOptions,
) -> Result<HandEye> {
    if opts.x_known && opts.z_known && !opts.intrinsics {
        return Err(Error::InvalidArgument("nothing to estimate: X, Z and the camera are all given".into()));
    }
    let fixed: Vec<FixedParam> = if opts.intrinsics {
        Vec::new()
    } else {
        camera.model.param_names().iter().map(|n| FixedParam::new(n)).collect()
    };
    let layout = ParamLayout::new(camera.model, &fixed, None)?;
    let free_params = layout.num_free();
    // Globals: inverse(X) unless known, then Z unless known.
    let mut globals = Vec::new();
    let x_link = if opts.x_known {
        Link::Known(x.inverse())
    } else {
        globals.push(x.inverse());
        Link::Global(globals.len() - 1)
    };
    let z_link = if opts.z_known {
        Link::Known(*z)
    } else {
        globals.push(*z);
        Link::Global(globals.len() - 1)
    };
    // The robot's poses: known, or (with a noise model) unknowns held near the measured ones by priors.
    let first_robot = globals.len();
    let robot_link = |k: usize, v: &HandEyeView| -> Link {
        match opts.robot_noise {
            Some(_) => Link::Global(first_robot + k),
            None => Link::Known(setup.motion(&v.base_from_gripper).inverse()),
        }
    };
    if opts.robot_noise.is_some() {
        globals.extend(views.iter().map(|v| setup.motion(&v.base_from_gripper).inverse()));
    }
    let observations: Vec<Observation> = views
        .iter()
        .enumerate()
        .map(|(k, v)| Observation {
            camera: 0,
            chain: vec![x_link, robot_link(k, v), z_link],
            object: v.object,
            image: v.image,
            active: vec![true; v.image.len()],
        })
        .collect();
    let num_globals = globals.len();
    let unknown_dof = 6 * first_robot + free_params;
    let corners: usize = observations.iter().map(|o| o.image.len()).sum();
    let build = |pixel_sigma: f64| -> Result<Problem> {
        let problem = Problem::new(
            vec![CameraBlock { model: camera.model.model(), layout: layout.clone() }],
            observations.clone(),
            num_globals,
            0,
            Loss::Squared,
        )?;
        let Some(noise) = opts.robot_noise else { return Ok(problem) };
        // Pixels carry unit weight, so the priors' deviations are the robot's over the pixels' (per axis).
        let priors = views
            .iter()
            .enumerate()
            .map(|(k, v)| Prior::Global {
                global: first_robot + k,
                value: setup.motion(&v.base_from_gripper).inverse(),
                sigma_rot: noise.rotation_rad / pixel_sigma,
                sigma_t: noise.translation_m / pixel_sigma,
            })
            .collect();
        problem.with_priors(priors)
    };
    let mut state = State { params: vec![camera.params.clone()], globals, frames: Vec::new() };
    // The pixels' noise, per axis: estimated from the pixel residuals when the robot's poses have a noise model
    // (it sets the balance between the two), else irrelevant to the estimate.
    let mut pixel_sigma = 1.0;
    let rounds = if opts.robot_noise.is_some() { 8 } else { 1 };
    let mut last = None;
    for _ in 0..rounds {
        let problem = build(pixel_sigma)?;
        let sol = problem.solve(state.clone(), opts.max_iterations)?;
        if sol.residuals.is_empty() {
            return Err(Error::Degenerate("a corner does not project through the hand-eye chain".into()));
        }
        state = sol.state.clone();
        let pixel_ss: f64 = sol.residuals.iter().flatten().flatten().map(|r| r.norm_squared()).sum();
        let dof = (2 * corners).saturating_sub(unknown_dof).max(1);
        // Floored at a thousandth of a pixel: on exact corners the priors keep a weight and the robot's poses stay
        // determined.
        let next = (pixel_ss / dof as f64).sqrt().max(MIN_PIXEL_SIGMA);
        let settled = (next / pixel_sigma - 1.0).abs() < 1e-3;
        last = Some((problem, sol, pixel_ss, next));
        if opts.robot_noise.is_none() || settled {
            break;
        }
        pixel_sigma = next;
    }
    let (problem, sol, pixel_ss, pixel_sigma) = last.ok_or_else(|| Error::Degenerate("no solve ran".into()))?;
    // The covariance: (J^T J)^-1 in units of unit-weight pixels, times the pixels' variance.
    let sigma2 = if opts.robot_noise.is_some() {
        pixel_sigma * pixel_sigma
    } else {
        let dof = (2 * corners).saturating_sub(unknown_dof);
        if dof > 0 {
            2.0 * sol.final_cost / dof as f64
        } else {
            0.0
        }
    };
    let cov = sol
        .cov_global
        .as_ref()
        .ok_or_else(|| Error::Degenerate("the views do not determine the camera's pose (singular system)".into()))?;
    if !sol.null_directions.is_empty() {
        return Err(Error::Degenerate(
            "the robot's motions leave part of the hand-eye transform undetermined (rotate the gripper about at \
             least two different axes)"
                .into(),
        ));
    }
    let std_of = |g: usize| -> [f64; 6] {
        let c = problem.global_covariance(cov, g);
        std::array::from_fn(|d| (c[(d, d)] * sigma2).max(0.0).sqrt())
    };
    let (x_out, x_inverse_std) =
        if opts.x_known { (*x, [0.0; 6]) } else { (sol.state.globals[0].inverse(), std_of(0)) };
    let z_index = usize::from(!opts.x_known);
    let (z_out, z_std) = if opts.z_known { (*z, [0.0; 6]) } else { (sol.state.globals[z_index], std_of(z_index)) };
    let mut refined = camera.clone();
    refined.params = sol.state.params[0].clone();
    Ok(HandEye {
        setup,
        x: x_out,
        z: z_out,
        x_inverse_std,
        z_std,
        camera: refined,
        rms_px: (pixel_ss / corners.max(1) as f64).sqrt(),
        iterations: sol.iterations,
        converged: sol.converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::Board;
    use crate::camera::ModelKind;
    use crate::synth::generate_poses;
    use crate::transform::rotation_log;

    fn tr(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Transform {
        Transform::new(nalgebra::Rotation3::from_euler_angles(rx, ry, rz).into_inner(), Vector3::from(t))
    }

    /// Motions (`M_i X C_i = Z`) that bring the camera to generated board views, for a known X and Z.
    fn setup_views(x: &Transform, z: &Transform) -> (Camera, Board, Vec<Transform>, Vec<Transform>) {
        let cam = Camera::new(ModelKind::PinholeK1k2, vec![800.0, 801.0, 320.0, 240.0, -0.1, 0.02], 640, 480).unwrap();
        let board = Board { cols: 8, rows: 6, square: 0.03 };
        let views: Vec<Transform> =
            generate_poses(&cam, &board, 12, 40.0, 3).unwrap().iter().map(Transform::from_isometry).collect();
        // M_i = Z inverse(C_i) inverse(X)
        let motions = views.iter().map(|c| z.compose(&c.inverse()).compose(&x.inverse())).collect();
        (cam, board, motions, views)
    }

    #[test]
    fn exact_poses_and_corners_give_the_exact_answer() {
        let x = tr(0.1, -0.05, 1.4, [0.0144, -0.1079, -0.0819]);
        let z = tr(0.02, 0.03, -0.5, [0.7, -0.1, 0.05]);
        for setup in [Setup::EyeInHand, Setup::EyeToHand] {
            let (cam, board, motions, views) = setup_views(&x, &z);
            // Robot poses: the motions are base_from_gripper (eye-in-hand) or gripper_from_base (eye-to-hand).
            let robot: Vec<Transform> = motions.iter().map(|m| setup.motion(m)).collect();
            for method in ClosedForm::ALL {
                let (cx, cz) = closed_form(setup, method, &robot, &views).unwrap();
                let (dr, dt) = (rotation_log(&(cx.rot * x.rot.transpose())).norm(), (cx.t - x.t).norm());
                assert!(dr < 1e-9 && dt < 1e-9, "{setup:?} {method:?}: {dr:e} rad, {dt:e} m");
                assert!((cz.t - z.t).norm() < 1e-9, "{setup:?} {method:?}");
                assert!(rotation_log(&(cz.rot * z.rot.transpose())).norm() < 1e-9, "{setup:?} {method:?}");
            }
            let object = board.corners();
            let images: Vec<Vec<Vector2<f64>>> =
                views.iter().map(|v| object.iter().map(|p| cam.project(&v.apply(p)).unwrap()).collect()).collect();
            let hv: Vec<HandEyeView> = robot
                .iter()
                .zip(&images)
                .map(|(g, img)| HandEyeView { base_from_gripper: *g, object: &object, image: img })
                .collect();
            // From a start well off the answer, the corners bring it back.
            let start_x = x.moved(&[0.03, -0.02, 0.04, 0.01, -0.02, 0.015]);
            let start_z = z.moved(&[-0.02, 0.03, 0.01, 0.02, 0.01, -0.01]);
            let r = refine(setup, &cam, &hv, &start_x, &start_z, 100).unwrap();
            assert!(rotation_log(&(r.x.rot * x.rot.transpose())).norm() < 1e-9, "{setup:?}");
            assert!((r.x.t - x.t).norm() < 1e-9, "{setup:?}");
            assert!((r.z.t - z.t).norm() < 1e-9, "{setup:?}");
            assert!(r.rms_px < 1e-8, "{setup:?}");
            // Each choice of what moves: Z given (known mount), X given, the intrinsics jointly (from a camera
            // a few pixels off).
            let mut off = cam.clone();
            off.params[0] += 4.0;
            off.params[2] -= 3.0;
            for (opts, start_x, start_z, camera) in [
                (RefineOptions { z_known: true, ..Default::default() }, start_x, z, &cam),
                (RefineOptions { x_known: true, ..Default::default() }, x, start_z, &cam),
                (RefineOptions { intrinsics: true, ..Default::default() }, start_x, start_z, &off),
                (RefineOptions { robot_noise: Some(Default::default()), ..Default::default() }, start_x, start_z, &cam),
            ] {
                let r = refine_with(setup, camera, &hv, &start_x, &start_z, &opts).unwrap();
                assert!(rotation_log(&(r.x.rot * x.rot.transpose())).norm() < 1e-9, "{setup:?} {opts:?}");
                assert!((r.x.t - x.t).norm() < 1e-9 && (r.z.t - z.t).norm() < 1e-9, "{setup:?} {opts:?}");
                assert!(r.rms_px < 1e-8, "{setup:?} {opts:?}");
                for (a, b) in r.camera.params.iter().zip(&cam.params) {
                    assert!((a - b).abs() < 1e-6 * b.abs().max(1.0), "{setup:?} {opts:?}: {a} {b}");
                }
            }
            let all = RefineOptions { x_known: true, z_known: true, ..Default::default() };
            assert!(matches!(refine_with(setup, &cam, &hv, &x, &z, &all), Err(Error::InvalidArgument(_))));
        }
    }

    #[test]
    fn motions_about_one_axis_are_refused() {
        let x = tr(0.1, -0.05, 1.4, [0.01, -0.1, -0.08]);
        // The gripper only turns about the base's z axis (and translates).
        let robot: Vec<Transform> =
            (0..8).map(|i| tr(0.0, 0.0, 0.3 * i as f64, [0.5 + 0.02 * i as f64, 0.1, 0.4])).collect();
        let z = tr(0.0, 0.0, 0.0, [0.6, 0.1, -0.3]);
        let views: Vec<Transform> = robot.iter().map(|g| x.inverse().compose(&g.inverse()).compose(&z)).collect();
        for method in ClosedForm::ALL {
            match closed::solve(method, &robot, &views) {
                Err(Error::Degenerate(m)) => assert!(m.contains("one axis"), "{m}"),
                other => panic!("{other:?}"),
            }
        }
        // Pure translations: no rotation at all.
        let robot: Vec<Transform> = (0..6).map(|i| tr(0.1, 0.2, 0.3, [0.5 + 0.05 * i as f64, 0.1, 0.4])).collect();
        let views: Vec<Transform> = robot.iter().map(|g| x.inverse().compose(&g.inverse()).compose(&z)).collect();
        for method in ClosedForm::ALL {
            match closed::solve(method, &robot, &views) {
                Err(Error::Degenerate(m)) => assert!(m.contains("pure translations"), "{m}"),
                other => panic!("{other:?}"),
            }
        }
        assert!(matches!(closed::solve(ClosedForm::Park, &robot[..3], &views), Err(Error::InvalidArgument(_))));
    }
}
