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
//! 1. [`park_martin`]: the closed form of Park and Martin (1994) from the views' board poses. For views `i`, `j`,
//!    `A = inverse(G_j) G_i` (gripper motion) and `B = C_j inverse(C_i)` (camera motion, `C = cam_from_board`)
//!    satisfy `A X = X B`; the rotation vectors then satisfy `a = R_X b`, so `R_X` is the rotation that best maps
//!    the `b` onto the `a` (the SVD of `sum a b^T`), and `(R_A - I) t_X = R_X t_B - t_A` gives `t_X` by least
//!    squares. `Z` is the mean of `G_i X C_i` (chordal mean of the rotations).
//! 2. [`refine`]: maximum likelihood over the corners of every view: the reprojection error through
//!    the chain above, over `X` and `Z` with the camera fixed.
//!
//! Motions that cannot determine `X` (fewer than two rotations, or rotations about one axis only, which leave the
//! translation along it free) are refused with [`Error::Degenerate`], naming what is undetermined.

use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};

use super::loss::Loss;
use super::observation::{CameraBlock, Link, Observation, Problem, State};
use super::params::{FixedParam, ParamLayout};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::transform::{nearest_rotation, rotation_log, Transform};

#[cfg(feature = "certified")]
pub mod certified;

/// A motion between two views whose rotation is below this (radians) carries no rotation axis.
pub const MIN_MOTION_RAD: f64 = 0.02;
/// Rotation axes whose spread (second over first singular value of `sum a b^T`) is below this are one axis.
pub const MIN_AXIS_SPREAD: f64 = 1e-3;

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
    /// RMS reprojection error of every corner through the chain, pixels.
    pub rms_px: f64,
    /// Iterations of the solve.
    pub iterations: usize,
    /// Whether it met a convergence test.
    pub converged: bool,
}

/// Park and Martin's closed form: `gripper_from_cam` from the robot's `base_from_gripper` and the camera's
/// `cam_from_board` of the same views (see the module documentation).
pub fn park_martin(base_from_gripper: &[Transform], cam_from_board: &[Transform]) -> Result<Transform> {
    if base_from_gripper.len() != cam_from_board.len() {
        return Err(Error::InvalidArgument(format!(
            "{} robot poses but {} board poses",
            base_from_gripper.len(),
            cam_from_board.len()
        )));
    }
    // Motions between consecutive views and between each view and the first: enough pairs, each view used.
    let n = base_from_gripper.len();
    let index_pairs = (1..n).map(|i| (i - 1, i)).chain((2..n).map(|i| (0, i)));
    let mut pairs = Vec::new();
    for (j, i) in index_pairs {
        let a = base_from_gripper[j].inverse().compose(&base_from_gripper[i]);
        let b = cam_from_board[j].compose(&cam_from_board[i].inverse());
        if rotation_log(&a.rot).norm() >= MIN_MOTION_RAD {
            pairs.push((a, b));
        }
    }
    if pairs.len() < 2 {
        return Err(Error::Degenerate(format!(
            "the robot's motions rotate the gripper by less than {MIN_MOTION_RAD} rad in all but {} pair(s) of \
             views: the camera's orientation on the gripper is not determined (rotate the gripper between views)",
            pairs.len()
        )));
    }
    let m = pairs
        .iter()
        .fold(Matrix3::zeros(), |acc, (a, b)| acc + rotation_log(&a.rot) * rotation_log(&b.rot).transpose());
    let sv = m.singular_values();
    let mut s: Vec<f64> = sv.iter().copied().collect();
    s.sort_by(|x, y| y.total_cmp(x));
    if s[1] < MIN_AXIS_SPREAD * s[0] {
        return Err(Error::Degenerate(
            "the robot's motions all rotate about one axis: the camera's position along that axis is not \
             determined (rotate the gripper about at least two different axes)"
                .into(),
        ));
    }
    let rot = nearest_rotation(&m).ok_or_else(|| Error::Degenerate("no rotation fits the motions".into()))?;
    // (R_A - I) t_X = R_X t_B - t_A, stacked.
    let mut lhs = DMatrix::zeros(3 * pairs.len(), 3);
    let mut rhs = DVector::zeros(3 * pairs.len());
    for (k, (a, b)) in pairs.iter().enumerate() {
        let ra = a.rot - Matrix3::identity();
        let r = rot * b.t - a.t;
        for i in 0..3 {
            for j in 0..3 {
                lhs[(3 * k + i, j)] = ra[(i, j)];
            }
            rhs[3 * k + i] = r[i];
        }
    }
    let t = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| Error::Degenerate(format!("the camera's position on the gripper is not determined ({e})")))?;
    Ok(Transform::new(rot, Vector3::new(t[0], t[1], t[2])))
}

/// `base_from_board` from `gripper_from_cam` and the views: the mean of `base_from_gripper_i X cam_from_board_i`.
pub fn base_from_board(
    base_from_gripper: &[Transform],
    cam_from_board: &[Transform],
    gripper_from_cam: &Transform,
) -> Option<Transform> {
    let each: Vec<Transform> =
        base_from_gripper.iter().zip(cam_from_board).map(|(g, c)| g.compose(gripper_from_cam).compose(c)).collect();
    if each.is_empty() {
        return None;
    }
    let rot = nearest_rotation(&each.iter().fold(Matrix3::zeros(), |acc, z| acc + z.rot))?;
    let t = each.iter().fold(Vector3::zeros(), |acc, z| acc + z.t) / each.len() as f64;
    Some(Transform::new(rot, t))
}

/// The closed-form start of a setup: `(X, Z)` from the robot's `base_from_gripper` and the camera's
/// `cam_from_board` of the same views ([`park_martin`] on the setup's motions, then the mean `Z`).
pub fn closed_form(
    setup: Setup,
    base_from_gripper: &[Transform],
    cam_from_board: &[Transform],
) -> Result<(Transform, Transform)> {
    let motions: Vec<Transform> = base_from_gripper.iter().map(|g| setup.motion(g)).collect();
    let x = park_martin(&motions, cam_from_board)?;
    let z = base_from_board(&motions, cam_from_board, &x)
        .ok_or_else(|| Error::Degenerate("no view to place the board from".into()))?;
    Ok((x, z))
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
    let fixed: Vec<FixedParam> = camera.model.param_names().iter().map(|n| FixedParam::new(n)).collect();
    let layout = ParamLayout::new(camera.model, &fixed, None)?;
    let observations = views
        .iter()
        .map(|v| Observation {
            camera: 0,
            chain: vec![Link::Global(0), Link::Known(setup.motion(&v.base_from_gripper).inverse()), Link::Global(1)],
            object: v.object,
            image: v.image,
            active: vec![true; v.image.len()],
        })
        .collect();
    let problem =
        Problem::new(vec![CameraBlock { model: camera.model.model(), layout }], observations, 2, 0, Loss::Squared)?;
    let start = State { params: vec![camera.params.clone()], globals: vec![x.inverse(), *z], frames: Vec::new() };
    let sol = problem.solve(start, max_iterations)?;
    if sol.residuals.is_empty() {
        return Err(Error::Degenerate("a corner does not project through the hand-eye chain".into()));
    }
    let corners = problem.corners();
    let dof = (2 * corners).saturating_sub(12);
    let sigma2 = if dof > 0 { 2.0 * sol.final_cost / dof as f64 } else { 0.0 };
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
    let g = problem.global_covariance(cov, 0);
    Ok(HandEye {
        setup,
        x: sol.state.globals[0].inverse(),
        z: sol.state.globals[1],
        x_inverse_std: std::array::from_fn(|d| (g[(d, d)] * sigma2).max(0.0).sqrt()),
        rms_px: (2.0 * sol.final_cost / corners.max(1) as f64).sqrt(),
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
            let (cx, cz) = closed_form(setup, &robot, &views).unwrap();
            assert!(rotation_log(&(cx.rot * x.rot.transpose())).norm() < 1e-9, "{setup:?}");
            assert!((cx.t - x.t).norm() < 1e-9, "{setup:?} {:e}", (cx.t - x.t).norm());
            assert!((cz.t - z.t).norm() < 1e-9, "{setup:?}");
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
        match park_martin(&robot, &views) {
            Err(Error::Degenerate(m)) => assert!(m.contains("one axis"), "{m}"),
            other => panic!("{other:?}"),
        }
        // Pure translations: no rotation at all.
        let robot: Vec<Transform> = (0..6).map(|i| tr(0.1, 0.2, 0.3, [0.5 + 0.05 * i as f64, 0.1, 0.4])).collect();
        let views: Vec<Transform> = robot.iter().map(|g| x.inverse().compose(&g.inverse()).compose(&z)).collect();
        assert!(matches!(park_martin(&robot, &views), Err(Error::Degenerate(_))));
        assert!(park_martin(&robot[..3], &views).is_err());
    }
}
