//! Projection uncertainty of a mono calibration: how far the projection of a point could move if the calibration
//! were repeated with new corner noise, from the parameter covariance (issue 12).
//!
//! **The quantity.** A pixel `p` of the calibrated camera and a distance `d` (metres, or the board's units) give
//! the point `X = d u` on the ray `u = unproject(p)`. The point is tied to the world the calibration saw, the
//! boards, not to the camera: as mrcal does, it is carried into every used view's board frame, `X_i =
//! board_i_from_cam X`, and back through the perturbed solution, `X' = 1/N sum_i cam_from_board_i' X_i` (the
//! camera frame is only known through the boards it saw), then projected by the perturbed intrinsics. Without the
//! poses, a central camera's projection of a camera-frame point would not depend on the distance at all, and
//! would leave out how uncertain the camera frame itself is.
//!
//! **The linearisation.** With the solvers' left perturbation of a pose (`rot <- exp([dw]x) rot`, `t <- t + dt`),
//! `d(cam_from_board_i X_i) = -[X - t_i]x dw_i + dt_i`, so
//! `dq = J_theta dtheta + sum_i B_i dxi_i` with `B_i = J_X / N [-[X - t_i]x | I]`. The arrow system's blocks
//! (`S^-1` of the intrinsics, `V_i^-1` and `W_i V_i^-1` of each view) give its covariance without forming the full
//! inverse: `Sigma_q = sigma^2 [(J_theta - C) S^-1 (J_theta - C)^T + sum_i B_i V_i^-1 B_i^T]`, `C = sum_i B_i (W_i
//! V_i^-1)^T`. At infinity (`d = None`) the translations drop out: `X` is the unit ray, `B_i = J_u / N [-[u]x | 0]`.
//!
//! **A rig's camera.** Camera `c` of a rig sees through `cam_from_rig` (a global unknown, the same left step) and
//! the frames' `rig_from_board_i`: `X' = cam_from_rig' (1/N sum_i rig_from_board_i' X_i)` over the frames it saw,
//! `Y = rig_from_cam X`, so `B_i = J_X R_c / N [-[Y - t_i]x | I]` and the global row gains
//! `J_X [-[X - t_c]x | I] E_c` (`E_c` picks `cam_from_rig`'s step from the reduced unknowns; at infinity the
//! translations drop out as above). With `cam_from_rig` the identity and no `E_c` this is the mono formula.
//!
//! **The number.** `std_px` is the semi-major axis of the projection's 1-sigma ellipse (the square root of the
//! largest eigenvalue of `Sigma_q`), pixels.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix3x6, Matrix6, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::transform::Transform;

/// One used view's (a rig's frame's) part of the covariance.
#[derive(Clone, Debug)]
struct ViewBlock {
    /// `cam_from_board` of a mono calibration, `rig_from_board` of a rig's frame.
    rig_from_board: Transform,
    /// `V^-1` (unscaled).
    v_inv: Matrix6<f64>,
    /// `W V^-1` (free parameters x 6, unscaled).
    y: DMatrix<f64>,
}

/// What the projection uncertainty of a calibration needs: the covariance blocks of its solve.
#[derive(Clone, Debug)]
pub struct ProjectionCovariance {
    /// The residual variance the covariance is scaled by, pixels squared.
    sigma2: f64,
    /// `S^-1` over the free parameters (unscaled).
    s_inv: DMatrix<f64>,
    /// Free parameters to the model's parameters (`n x m`).
    map: DMatrix<f64>,
    /// A rig's camera other than the reference: the reduced unknowns to the local step of its `cam_from_rig`
    /// (`6 x m`).
    extrinsic: Option<DMatrix<f64>>,
    /// The camera's `cam_from_rig` (the identity for a mono calibration).
    cam_from_rig: Transform,
    views: Vec<ViewBlock>,
}

impl ProjectionCovariance {
    /// From a solve's blocks; `None` when a used view has none (a singular system).
    pub(crate) fn new(
        sigma2: f64,
        s_inv: DMatrix<f64>,
        map: DMatrix<f64>,
        views: impl IntoIterator<Item = (Transform, Option<(Matrix6<f64>, DMatrix<f64>)>)>,
    ) -> Option<Self> {
        Self::for_rig_camera(sigma2, s_inv, map, None, Transform::identity(), views)
    }

    /// From a rig solve's blocks, for one camera: `map` takes the reduced unknowns to its parameters, `extrinsic`
    /// to its `cam_from_rig`'s step (`None` for the reference camera), `views` are the frames it saw
    /// (`rig_from_board` and their blocks). `None` when a frame has no blocks.
    pub(crate) fn for_rig_camera(
        sigma2: f64,
        s_inv: DMatrix<f64>,
        map: DMatrix<f64>,
        extrinsic: Option<DMatrix<f64>>,
        cam_from_rig: Transform,
        views: impl IntoIterator<Item = (Transform, Option<(Matrix6<f64>, DMatrix<f64>)>)>,
    ) -> Option<Self> {
        let views = views
            .into_iter()
            .map(|(rig_from_board, b)| b.map(|(v_inv, y)| ViewBlock { rig_from_board, v_inv, y }))
            .collect::<Option<Vec<_>>>()?;
        (!views.is_empty()).then_some(ProjectionCovariance { sigma2, s_inv, map, extrinsic, cam_from_rig, views })
    }

    /// The 2x2 covariance of the projection of the point at `distance` along the ray of `pixel` (`None`:
    /// at infinity), pixels squared; `None` where the pixel does not unproject or the point does not project.
    pub fn projection_covariance(
        &self,
        camera: &Camera,
        pixel: &Vector2<f64>,
        distance: Option<f64>,
    ) -> Option<Matrix2<f64>> {
        let ray = camera.unproject(pixel)?;
        let x = match distance {
            Some(d) => ray.at(d),
            None => ray.direction,
        };
        let (_, jac) = camera.project_with_jacobians(&x)?;
        let mut j_theta = DMatrix::from_fn(2, jac.d_params.ncols(), |r, c| jac.d_params[(r, c)]) * &self.map;
        let (rc, tc) = (self.cam_from_rig.rot, self.cam_from_rig.t);
        // The step of the point in the camera frame, `dX = [-[arm]x | I] d` (at infinity `[-[arm]x | 0]`).
        let step = |arm: &Vector3<f64>| {
            let mut a = Matrix3x6::<f64>::zeros();
            a.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(arm)));
            if distance.is_some() {
                a.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
            }
            a
        };
        if let Some(e) = &self.extrinsic {
            let arm = if distance.is_some() { x - tc } else { x };
            let b = jac.d_point * step(&arm);
            j_theta += DMatrix::from_fn(2, 6, |r, k| b[(r, k)]) * e;
        }
        // The point in the rig frame (a direction at infinity).
        let y = match distance {
            Some(_) => rc.transpose() * (x - tc),
            None => rc.transpose() * x,
        };
        let n = self.views.len() as f64;
        let m = self.map.ncols();
        let mut c = DMatrix::<f64>::zeros(2, m);
        let mut local = Matrix2::<f64>::zeros();
        for v in &self.views {
            let arm = if distance.is_some() { y - v.rig_from_board.t } else { y };
            let b = jac.d_point * rc * step(&arm) / n;
            local += b * v.v_inv * b.transpose();
            let b_dyn = DMatrix::from_fn(2, 6, |r, k| b[(r, k)]);
            c += b_dyn * v.y.transpose();
        }
        let g = j_theta - c;
        let global = &g * &self.s_inv * g.transpose();
        let cov = (Matrix2::new(global[(0, 0)], global[(0, 1)], global[(1, 0)], global[(1, 1)]) + local) * self.sigma2;
        cov.iter().all(|v| v.is_finite()).then_some(cov)
    }

    /// The semi-major axis of the projection's 1-sigma ellipse, pixels (see [`Self::projection_covariance`]).
    pub fn projection_std(&self, camera: &Camera, pixel: &Vector2<f64>, distance: Option<f64>) -> Option<f64> {
        self.projection_covariance(camera, pixel, distance).map(|c| semi_major(&c))
    }

    /// The uncertainty over the image: a grid of `cols x rows` cells, each evaluated at its centre.
    pub fn map(&self, camera: &Camera, distance: Option<f64>, cols: usize, rows: usize) -> UncertaintyMap {
        let (w, h) = (camera.width as f64, camera.height as f64);
        let at = |u: f64, v: f64| self.projection_std(camera, &Vector2::new(u, v), distance);
        let std_px: Vec<Option<f64>> = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (c, r)))
            .map(|(c, r)| at((c as f64 + 0.5) * w / cols as f64, (r as f64 + 0.5) * h / rows as f64))
            .collect();
        let known: Vec<f64> = std_px.iter().flatten().copied().collect();
        // The corners: half a cell in from each image corner (the image's own corner pixels may not unproject).
        let (du, dv) = (0.5 * w / cols as f64, 0.5 * h / rows as f64);
        let corners_px = [(du, dv), (w - du, dv), (du, h - dv), (w - du, h - dv)].map(|(u, v)| at(u, v));
        UncertaintyMap {
            distance_m: distance,
            centre_px: at(camera.model.pinhole(&camera.params).cx, camera.model.pinhole(&camera.params).cy),
            corners_px,
            mean_px: (!known.is_empty()).then(|| known.iter().sum::<f64>() / known.len() as f64),
            max_px: known.iter().copied().reduce(f64::max),
            cols,
            rows,
            std_px,
        }
    }
}

/// The projection uncertainty over the image at one distance (`report.json`'s `uncertainty[]`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct UncertaintyMap {
    /// The distance along each pixel's ray, in the board's units (metres when the square was); null: at infinity.
    pub distance_m: Option<f64>,
    /// At the principal point, pixels (semi-major axis of the 1-sigma ellipse).
    pub centre_px: Option<f64>,
    /// At the image's corners (top-left, top-right, bottom-left, bottom-right; half a cell in), pixels.
    pub corners_px: [Option<f64>; 4],
    /// Mean over the grid's cells, pixels.
    pub mean_px: Option<f64>,
    /// Largest over the grid's cells, pixels.
    pub max_px: Option<f64>,
    /// Grid columns.
    pub cols: usize,
    /// Grid rows.
    pub rows: usize,
    /// Row-major, one value per cell (at its centre; null where the pixel does not unproject).
    pub std_px: Vec<Option<f64>>,
}

/// The square root of the larger eigenvalue of a symmetric 2x2 matrix.
pub fn semi_major(c: &Matrix2<f64>) -> f64 {
    let (a, b, d) = (c[(0, 0)], 0.5 * (c[(0, 1)] + c[(1, 0)]), c[(1, 1)]);
    let mean = 0.5 * (a + d);
    let half = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (mean + half).max(0.0).sqrt()
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}
