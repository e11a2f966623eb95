//! Board poses with the cameras fixed: the held-out fit of `rigcal validate`.
//!
//! Every camera's parameters (and, for a rig, every `cam_from_rig`) are held at a calibration's values; only the
//! board pose of each frame moves. It is the observation model (`observation.rs`) with every parameter held
//! (all-fixed [`ParamLayout`]s) and each view's chain `[Known(cam_from_rig), Frame(frame)]`: one board pose
//! `rig_from_board` per frame, shared by the cameras that saw it (a mono camera is a rig of one with
//! `cam_from_rig` the identity). The same Levenberg-Marquardt driver and tolerances as the calibrations.
//!
//! Start of a frame's pose: the first of its views whose corners give one. Its pixels are unprojected through its
//! camera to rays, the rays' points on the plane `z = 1` fitted by a homography from the board (`homography.rs`),
//! and the pose read from it with `K = I` (Zhang's section 3.1, `zhang.rs`), so the start sees the lens
//! distortion of any central model whose corners lie in front of the camera.
//!
//! A camera behind a port (`camera::housing`, a calibration file's `housing`) is held as its solver model
//! ([`fit_board_poses_housed`]: the base model's parameters and the port's, all held); its start takes the rays'
//! directions in water and leaves their origins on the port to the solve.

use nalgebra::{Matrix3, Vector2};

use super::observation::{CameraBlock, Link, Observation, Problem, State};
use super::params::{FixedParam, ParamLayout};
use super::{homography, zhang, CalibView, Loss, DEFAULT_MAX_ITERATIONS};
use crate::camera::housing::HousedCamera;
use crate::camera::Camera;
use crate::error::Result;
use crate::transform::Transform;

/// One view of a frame, seen by a camera held fixed.
#[derive(Clone, Copy, Debug)]
pub struct FixedView<'a> {
    /// Index of the camera in the cameras given to [`fit_board_poses`].
    pub camera: usize,
    /// The frame (board placement) the view belongs to, `0..frames`.
    pub frame: usize,
    /// Board points and measured pixels.
    pub view: &'a CalibView,
}

/// The fitted board poses and every view's residuals.
#[derive(Clone, Debug)]
pub struct FixedFit {
    /// Per frame, `rig_from_board` (`cam_from_board` for a mono camera); `None` when no view of it gave a start.
    pub rig_from_board: Vec<Option<Transform>>,
    /// Per view (in the order given), projected minus measured pixel of every corner (`None` where a corner does
    /// not project); empty for a view of a frame without a pose.
    pub residuals: Vec<Vec<Option<Vector2<f64>>>>,
    /// Whether the solver met a convergence test.
    pub converged: bool,
}

/// A layout with every parameter of a vector named `names` held.
fn all_held(model: &'static str, names: &[&str]) -> Result<ParamLayout> {
    let fixed: Vec<FixedParam> = names.iter().map(|n| FixedParam::new(n)).collect();
    ParamLayout::named(model, names, &fixed, None)
}

/// The starting `cam_from_board` of one view through its camera (see the module documentation).
pub fn start_pose(camera: &Camera, view: &CalibView) -> Option<Transform> {
    start_pose_housed(&HousedCamera { camera: camera.clone(), port: None }, view)
}

/// [`start_pose`] through a housing: the rays' directions (their origins on the port, centimetres from the
/// camera's centre, are left for the solve to account for).
pub fn start_pose_housed(camera: &HousedCamera, view: &CalibView) -> Option<Transform> {
    let mut board = Vec::with_capacity(view.image.len());
    let mut plane = Vec::with_capacity(view.image.len());
    for (x, px) in view.object.iter().zip(&view.image) {
        let ray = camera.unproject(px)?;
        let d = ray.direction;
        if d.z <= 1e-6 * d.norm() {
            continue;
        }
        board.push(x.xy());
        plane.push(Vector2::new(d.x / d.z, d.y / d.z));
    }
    let h = homography::fit_homography(&board, &plane)?;
    let iso = zhang::cam_from_board_from_homography(&Matrix3::identity(), &h.h)?;
    Some(Transform::from_isometry(&iso))
}

/// Fits the board pose of every frame with the cameras held: `cameras[i]` with its pose `cam_from_rig[i]` in the
/// rig (the identity for a mono camera). Errors only when the problem cannot be set up (a view with more pixels
/// than board points, an index out of range); a frame without a start stays without a pose.
pub fn fit_board_poses(
    cameras: &[Camera],
    cam_from_rig: &[Transform],
    views: &[FixedView],
    frames: usize,
    loss: Loss,
) -> Result<FixedFit> {
    let housed: Vec<HousedCamera> = cameras.iter().map(|c| HousedCamera { camera: c.clone(), port: None }).collect();
    fit_board_poses_housed(&housed, cam_from_rig, views, frames, loss)
}

/// [`fit_board_poses`] for cameras that may sit behind a housing (`camera::housing`): the held model of a housed
/// camera is [`HousedCamera::solver_model`]'s.
pub fn fit_board_poses_housed(
    cameras: &[HousedCamera],
    cam_from_rig: &[Transform],
    views: &[FixedView],
    frames: usize,
    loss: Loss,
) -> Result<FixedFit> {
    if cam_from_rig.len() != cameras.len() || views.iter().any(|v| v.camera >= cameras.len() || v.frame >= frames) {
        return Err(crate::Error::InvalidArgument(
            "fixed-camera fit: a camera or frame index out of range, or a camera without its cam_from_rig".into(),
        ));
    }
    let mut start: Vec<Option<Transform>> = vec![None; frames];
    for v in views {
        if start[v.frame].is_none() {
            start[v.frame] =
                start_pose_housed(&cameras[v.camera], v.view).map(|c| cam_from_rig[v.camera].inverse().compose(&c));
        }
    }
    // Frames with a start, renumbered.
    let mut slot = vec![None; frames];
    let mut poses = Vec::new();
    for (f, s) in start.iter().enumerate() {
        if let Some(p) = s {
            slot[f] = Some(poses.len());
            poses.push(*p);
        }
    }
    let models = cameras.iter().map(HousedCamera::solver_model).collect::<Result<Vec<_>>>()?;
    let blocks = cameras
        .iter()
        .zip(&models)
        .map(|(c, (model, _, names))| {
            Ok(CameraBlock { model: *model, layout: all_held(c.camera.model.name(), names)? })
        })
        .collect::<Result<_>>()?;
    let posed: Vec<(usize, usize)> = views.iter().enumerate().filter_map(|(i, v)| Some((i, slot[v.frame]?))).collect();
    let observations = posed
        .iter()
        .map(|&(i, f)| Observation {
            camera: views[i].camera,
            chain: vec![Link::Known(cam_from_rig[views[i].camera]), Link::Frame(f)],
            object: &views[i].view.object,
            image: &views[i].view.image,
            active: vec![true; views[i].view.image.len()],
        })
        .collect();
    let problem = Problem::new(blocks, observations, 0, poses.len(), loss)?;
    let state = State { params: models.into_iter().map(|(_, p, _)| p).collect(), globals: Vec::new(), frames: poses };
    let mut rig_from_board = vec![None; frames];
    let mut residuals = vec![Vec::new(); views.len()];
    if posed.is_empty() {
        return Ok(FixedFit { rig_from_board, residuals, converged: true });
    }
    let sol = problem.solve(state, DEFAULT_MAX_ITERATIONS)?;
    for (f, s) in slot.iter().enumerate() {
        rig_from_board[f] = s.map(|s| sol.state.frames[s]);
    }
    for (k, &(i, _)) in posed.iter().enumerate() {
        residuals[i] = match sol.residuals.get(k) {
            Some(r) => r.clone(),
            None => problem.residuals(&sol.state, k),
        };
    }
    Ok(FixedFit { rig_from_board, residuals, converged: sol.converged })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ModelKind;
    use crate::rng::Rng;
    use nalgebra::Vector3;

    fn board_points() -> Vec<Vector3<f64>> {
        (0..6).flat_map(|r| (0..9).map(move |c| Vector3::new(c as f64 * 0.03, r as f64 * 0.03, 0.0))).collect()
    }

    fn view(camera: &Camera, cam_from_board: &Transform, noise: f64, rng: &mut Rng) -> CalibView {
        let object = board_points();
        let image = object
            .iter()
            .map(|x| {
                camera.project(&cam_from_board.apply(x)).unwrap() + Vector2::new(rng.normal(), rng.normal()) * noise
            })
            .collect();
        CalibView { name: "v".into(), object, image }
    }

    fn pose(rx: f64, ry: f64, t: [f64; 3]) -> Transform {
        let r = crate::transform::rotation_from_axis_angle(&Vector3::new(rx, ry, 0.05));
        Transform::new(r.to_rotation_matrix().into_inner(), Vector3::from(t))
    }

    #[test]
    fn exact_views_give_exact_poses_and_zero_residuals_mono_and_rig() {
        let kb = ModelKind::from_name("kannala-brandt").unwrap();
        let ex = kb.info().examples[0];
        let cam0 = Camera::new(kb, ex.params.to_vec(), ex.width, ex.height).unwrap();
        let cam1 = Camera::new(
            ModelKind::PinholeRadtan5,
            vec![520.0, 521.0, 320.0, 240.0, -0.2, 0.05, 0.0, 0.0, 0.0],
            640,
            480,
        )
        .unwrap();
        let cam1_from_rig = pose(0.0, 0.1, [-0.1, 0.0, 0.0]);
        let mut rng = Rng::new(3);
        let truth = [pose(0.3, -0.2, [-0.1, -0.05, 0.5]), pose(-0.25, 0.3, [-0.05, -0.1, 0.6])];
        let v0: Vec<CalibView> = truth.iter().map(|t| view(&cam0, t, 0.0, &mut rng)).collect();
        let v1: Vec<CalibView> = truth.iter().map(|t| view(&cam1, &cam1_from_rig.compose(t), 0.0, &mut rng)).collect();
        let views = [
            FixedView { camera: 0, frame: 0, view: &v0[0] },
            FixedView { camera: 1, frame: 0, view: &v1[0] },
            FixedView { camera: 1, frame: 1, view: &v1[1] },
        ];
        let fit =
            fit_board_poses(&[cam0, cam1], &[Transform::identity(), cam1_from_rig], &views, 2, Loss::Squared).unwrap();
        for (f, t) in truth.iter().enumerate() {
            let p = fit.rig_from_board[f].unwrap();
            assert!((p.t - t.t).norm() < 1e-9 && (p.rot - t.rot).norm() < 1e-9, "frame {f}: {p:?} vs {t:?}");
        }
        for r in fit.residuals.iter().flatten() {
            assert!(r.unwrap().norm() < 1e-8);
        }
    }

    #[test]
    fn noisy_views_give_residuals_of_the_noise() {
        let cam = Camera::new(
            ModelKind::PinholeRadtan5,
            vec![520.0, 521.0, 320.0, 240.0, -0.3, 0.1, 0.0, 0.0, 0.0],
            640,
            480,
        )
        .unwrap();
        let mut rng = Rng::new(7);
        let sigma = 0.5;
        let views: Vec<CalibView> = (0..20)
            .map(|k| {
                let a = k as f64 * 0.3;
                view(&cam, &pose(0.3 * a.cos(), 0.3 * a.sin(), [-0.12, -0.08, 0.45 + 0.01 * k as f64]), sigma, &mut rng)
            })
            .collect();
        let fv: Vec<FixedView> =
            views.iter().enumerate().map(|(f, v)| FixedView { camera: 0, frame: f, view: v }).collect();
        let fit = fit_board_poses(&[cam], &[Transform::identity()], &fv, views.len(), Loss::Squared).unwrap();
        let sq: Vec<f64> = fit.residuals.iter().flatten().map(|r| r.unwrap().norm_squared()).collect();
        let rms = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
        // Two coordinates of noise sigma each, less the 6 pose unknowns of 108 coordinates per view.
        let expected = sigma * (2.0f64 * (1.0 - 6.0 / 108.0)).sqrt();
        assert!((rms / expected - 1.0).abs() < 0.05, "rms {rms} expected {expected}");
    }
}
