//! Synthetic hand-eye sets (issue 10, "Solvers"): the robot's poses, the true and the measured board poses of
//! each view, and optionally the board's corners as a camera sees them.
//!
//! Two setups ([`SynthSetup`]):
//! - **Eye-in-hand**: the camera rides on the gripper, the board is fixed in the base. `X = gripper_from_cam`,
//!   `Z = base_from_board`, and `base_from_gripper_i = Z C_i^-1 X^-1` (so `base_from_gripper_i X C_i = Z`).
//!   - `X`: a uniformly random rotation, the camera 5-15 cm from the flange in a random direction.
//!   - `Z`: a uniformly random rotation, the board's origin 0.5-1 m from the base in a random direction.
//!   - View `i`: the camera looks at an aim point within 3 cm of the board's centre, from 0.3-0.6 m, its optical
//!     axis up to 40 degrees off the board's normal (uniform on that cap), any roll about the optical axis.
//! - **Eye-to-hand**: the camera is fixed, the board rides on the gripper. `X = base_from_cam`,
//!   `Z = gripper_from_board`, and `base_from_gripper_i = X C_i Z^-1` (so `cam_from_board_i = X^-1
//!   base_from_gripper_i Z`).
//!   - `X`: the camera 1.0-1.5 m from the base (in the upper half-space), looking at a point within 0.2 m of
//!     (0, 0, 0.3) m, any roll.
//!   - `Z`: a uniformly random rotation, the board's origin 5-15 cm from the flange in a random direction.
//!   - View `i`: the board's centre 0.4-0.8 m in front of the camera (depth), within 8 degrees of the optical
//!     axis; its normal tilted up to 45 degrees from the optical axis (uniform on that cap), any turn in its
//!     plane.
//!
//! In both, the board's printed face is towards the camera (board `z` away from it, `docs/conventions.md`) and
//! the views' rotations differ by tens of degrees about axes in every direction, so the motions determine `X`.
//!
//! **Measurement noise** ([`generate`]): the measured `cam_from_board_i` is the true one with its rotation
//! right-multiplied by `exp([w])`, `w ~ N(0, sigma_r^2 I)` (radians), and `N(0, sigma_t^2 I)` added to its
//! translation. The robot's poses are exact.
//!
//! **Corners** ([`generate_with_corners`]): each view's corners are the true pose's projection plus
//! `N(0, sigma_px^2)` on `u` and on `v`. A view in which a corner (true or noisy) falls outside the image is
//! drawn again from the same view's stream, so the count stays as asked. Views that fit at the first draw are the
//! same as [`generate`]'s, with the same pose noise.
//!
//! Randomness: [`crate::rng`], one stream for `X` and `Z`, one per view for its pose, one per view for its pose
//! noise and one per view for its pixel noise, so a view's draw depends only on the seed, the setup and its index.

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector2, Vector3};

use crate::board::Board;
use crate::camera::{Camera, ModelKind};
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::transform::Transform;

/// Labels of the random streams (see [`crate::rng::derive_seed`]).
const STREAM_XZ: u64 = 0x4845_585a; // "HEXZ"
const STREAM_VIEW: u64 = 0x4845_5657; // "HEVW"
const STREAM_POSE_NOISE: u64 = 0x4845_504e; // "HEPN"
const STREAM_PIXEL_NOISE: u64 = 0x4845_5058; // "HEPX"

/// Most views a set may have.
pub const MAX_HANDEYE_VIEWS: usize = 100_000;
/// Draws of one view before [`generate_with_corners`] gives up.
const MAX_VIEW_ATTEMPTS: usize = 10_000;
/// Radius of the disc around the board's centre that the eye-in-hand camera aims at, metres.
const AIM_RADIUS: f64 = 0.03;

/// Which transforms a set is drawn for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SynthSetup {
    /// The camera on the gripper, the board fixed in the base: `X = gripper_from_cam`, `Z = base_from_board`.
    EyeInHand,
    /// The camera fixed, the board on the gripper: `X = base_from_cam`, `Z = gripper_from_board`.
    EyeToHand,
}

impl SynthSetup {
    /// `eye-in-hand` or `eye-to-hand`.
    pub fn name(self) -> &'static str {
        match self {
            SynthSetup::EyeInHand => "eye-in-hand",
            SynthSetup::EyeToHand => "eye-to-hand",
        }
    }

    /// A label that keeps the two setups' streams apart under one seed.
    fn label(self) -> u64 {
        match self {
            SynthSetup::EyeInHand => 1,
            SynthSetup::EyeToHand => 2,
        }
    }

    /// The robot's `base_from_gripper` that makes the chain hold exactly for `cam_from_board`.
    pub fn base_from_gripper(self, x: &Transform, z: &Transform, cam_from_board: &Transform) -> Transform {
        match self {
            SynthSetup::EyeInHand => z.compose(&cam_from_board.inverse()).compose(&x.inverse()),
            SynthSetup::EyeToHand => x.compose(cam_from_board).compose(&z.inverse()),
        }
    }

    /// The `cam_from_board` that the chain gives for a robot pose: `X^-1 base_from_gripper^-1 Z` (eye-in-hand)
    /// or `X^-1 base_from_gripper Z` (eye-to-hand).
    pub fn cam_from_board(self, x: &Transform, z: &Transform, base_from_gripper: &Transform) -> Transform {
        match self {
            SynthSetup::EyeInHand => x.inverse().compose(&base_from_gripper.inverse()).compose(z),
            SynthSetup::EyeToHand => x.inverse().compose(base_from_gripper).compose(z),
        }
    }
}

/// How a set is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandEyeSynthConfig {
    /// Eye-in-hand or eye-to-hand.
    pub setup: SynthSetup,
    /// Number of views (robot poses), default 20.
    pub views: usize,
    /// Per-axis standard deviation of the measured board poses' rotation noise, degrees (default 0.5).
    pub rot_noise_deg: f64,
    /// Per-axis standard deviation of their translation noise, metres (default 0.002).
    pub trans_noise_m: f64,
    /// Seed of every draw.
    pub seed: u64,
}

impl Default for HandEyeSynthConfig {
    fn default() -> Self {
        HandEyeSynthConfig {
            setup: SynthSetup::EyeInHand,
            views: 20,
            rot_noise_deg: 0.5,
            trans_noise_m: 0.002,
            seed: 1,
        }
    }
}

impl HandEyeSynthConfig {
    /// The issue's set (20 views, 0.5 degrees, 2 mm) for a setup and a seed.
    pub fn new(setup: SynthSetup, seed: u64) -> Self {
        HandEyeSynthConfig { setup, seed, ..HandEyeSynthConfig::default() }
    }

    /// Checks the ranges, with a message naming the bad setting.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidArgument(m));
        if !(2..=MAX_HANDEYE_VIEWS).contains(&self.views) {
            return bad(format!("{} views: a hand-eye set needs 2 to {MAX_HANDEYE_VIEWS}", self.views));
        }
        if !(self.rot_noise_deg.is_finite() && (0.0..=30.0).contains(&self.rot_noise_deg)) {
            return bad(format!("rotation noise {} degrees must be between 0 and 30", self.rot_noise_deg));
        }
        if !(self.trans_noise_m.is_finite() && (0.0..=1.0).contains(&self.trans_noise_m)) {
            return bad(format!("translation noise {} m must be between 0 and 1", self.trans_noise_m));
        }
        Ok(())
    }
}

/// A drawn set: the truth and what the robot and the camera measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HandEyeSynthSet {
    /// The setup.
    pub setup: SynthSetup,
    /// `gripper_from_cam` (eye-in-hand) or `base_from_cam` (eye-to-hand).
    pub x: Transform,
    /// `base_from_board` (eye-in-hand) or `gripper_from_board` (eye-to-hand).
    pub z: Transform,
    /// The robot's poses, exact.
    pub base_from_gripper: Vec<Transform>,
    /// The true board poses: the chain holds exactly for them.
    pub cam_from_board_true: Vec<Transform>,
    /// The measured board poses (true ones with the configured noise).
    pub cam_from_board: Vec<Transform>,
}

/// Draws a set of the configured setup, views, noise and seed (see the module's documentation).
pub fn generate(cfg: &HandEyeSynthConfig) -> Result<HandEyeSynthSet> {
    cfg.check()?;
    let board = default_board();
    let (x, z) = draw_x_z(cfg.setup, cfg.seed);
    let truth: Vec<Transform> =
        (0..cfg.views).map(|v| draw_cam_from_board(cfg.setup, &mut view_rng(cfg, v), &board_centre(&board))).collect();
    Ok(assemble(cfg, x, z, truth))
}

/// The camera of the corner sets: an undistorted `pinhole-radtan5` (all distortion zero), 1280x960,
/// fx = fy = 1000 px, principal point at the image centre (639.5, 479.5).
pub fn default_camera() -> Camera {
    Camera {
        model: ModelKind::PinholeRadtan5,
        params: vec![1000.0, 1000.0, 639.5, 479.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        width: 1280,
        height: 960,
    }
}

/// The board of the corner sets, and whose centre the eye-in-hand camera aims at in [`generate`]: 9x6 inner
/// corners, 25 mm squares (the pattern spans 0.2 x 0.125 m, in view at every distance and tilt of both setups
/// with [`default_camera`]).
pub fn default_board() -> Board {
    Board { cols: 9, rows: 6, square: 0.025 }
}

/// The camera, the board and the pixel noise of a corner set.
#[derive(Clone, Debug, PartialEq)]
pub struct HandEyeCornerConfig {
    /// The camera (its model, parameters and image size).
    pub camera: Camera,
    /// The board.
    pub board: Board,
    /// Standard deviation of the corners' pixel noise, on `u` and on `v`, pixels (default 0.5).
    pub pixel_noise_px: f64,
}

impl Default for HandEyeCornerConfig {
    fn default() -> Self {
        HandEyeCornerConfig { camera: default_camera(), board: default_board(), pixel_noise_px: 0.5 }
    }
}

/// A set with each view's corners.
#[derive(Clone, Debug, PartialEq)]
pub struct HandEyeCornerSet {
    /// The poses: as [`generate`] draws them, with views that did not fit the image drawn again.
    pub set: HandEyeSynthSet,
    /// The camera.
    pub camera: Camera,
    /// The board.
    pub board: Board,
    /// Each view's corners in board order, noisy (all inside the image).
    pub corners: Vec<Vec<Vector2<f64>>>,
    /// Each view's corners, the true projection.
    pub corners_true: Vec<Vec<Vector2<f64>>>,
    /// How many draws were rejected because a corner fell outside the image.
    pub redrawn: usize,
}

/// Draws a set as [`generate`] does, and each view's corners in `corner_cfg.camera` from the view's true pose
/// with `N(0, pixel_noise_px^2)` on each coordinate; a view with a corner outside the image is drawn again.
pub fn generate_with_corners(cfg: &HandEyeSynthConfig, corner_cfg: &HandEyeCornerConfig) -> Result<HandEyeCornerSet> {
    cfg.check()?;
    let (camera, board) = (&corner_cfg.camera, &corner_cfg.board);
    Camera::new(camera.model, camera.params.clone(), camera.width, camera.height)?;
    if camera.width == 0 || camera.height == 0 {
        return Err(Error::InvalidArgument(format!("image size {}x{} has no pixels", camera.width, camera.height)));
    }
    Board::new(board.size(), board.square)?;
    let sigma = corner_cfg.pixel_noise_px;
    if !(sigma.is_finite() && (0.0..=100.0).contains(&sigma)) {
        return Err(Error::InvalidArgument(format!("pixel noise {sigma} px must be between 0 and 100")));
    }
    let (x, z) = draw_x_z(cfg.setup, cfg.seed);
    let centre = board_centre(board);
    let points = board.corners();
    let mut redrawn = 0;
    let mut truth = Vec::with_capacity(cfg.views);
    let mut corners = Vec::with_capacity(cfg.views);
    let mut corners_true = Vec::with_capacity(cfg.views);
    for v in 0..cfg.views {
        let mut rng = view_rng(cfg, v);
        let mut noise = Rng::derived(cfg.seed, &[STREAM_PIXEL_NOISE, cfg.setup.label(), v as u64]);
        let mut placed = None;
        for _ in 0..MAX_VIEW_ATTEMPTS {
            let pose = draw_cam_from_board(cfg.setup, &mut rng, &centre);
            let exact: Option<Vec<Vector2<f64>>> = points
                .iter()
                .map(|p| {
                    let q = pose.apply(p);
                    (q.z > 0.0).then(|| camera.project(&q)).flatten().filter(|px| camera.contains(px))
                })
                .collect();
            let noisy: Option<Vec<Vector2<f64>>> = exact.as_ref().and_then(|e| {
                e.iter()
                    .map(|px| Some(px + Vector2::new(sigma * noise.normal(), sigma * noise.normal())))
                    .map(|px| px.filter(|p| camera.contains(p)))
                    .collect()
            });
            match (exact, noisy) {
                (Some(e), Some(n)) => {
                    placed = Some((pose, e, n));
                    break;
                }
                _ => redrawn += 1,
            }
        }
        let (pose, e, n) = placed.ok_or_else(|| {
            Error::InvalidArgument(format!(
                "cannot place view {v} of a {}x{} board with {} m squares inside the {}x{} image at the {} \
                 distances and tilts: the board is too large for the camera's field of view",
                board.cols,
                board.rows,
                board.square,
                camera.width,
                camera.height,
                cfg.setup.name()
            ))
        })?;
        truth.push(pose);
        corners_true.push(e);
        corners.push(n);
    }
    Ok(HandEyeCornerSet {
        set: assemble(cfg, x, z, truth),
        camera: camera.clone(),
        board: *board,
        corners,
        corners_true,
        redrawn,
    })
}

/// The robot's poses and the measured board poses for the true ones.
fn assemble(cfg: &HandEyeSynthConfig, x: Transform, z: Transform, truth: Vec<Transform>) -> HandEyeSynthSet {
    let base_from_gripper = truth.iter().map(|c| cfg.setup.base_from_gripper(&x, &z, c)).collect();
    let sigma_r = cfg.rot_noise_deg.to_radians();
    let measured = truth
        .iter()
        .enumerate()
        .map(|(v, c)| {
            let mut rng = Rng::derived(cfg.seed, &[STREAM_POSE_NOISE, cfg.setup.label(), v as u64]);
            let w = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma_r;
            let dt = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * cfg.trans_noise_m;
            Transform::new(c.rot * Rotation3::new(w).into_inner(), c.t + dt)
        })
        .collect();
    HandEyeSynthSet { setup: cfg.setup, x, z, base_from_gripper, cam_from_board_true: truth, cam_from_board: measured }
}

fn view_rng(cfg: &HandEyeSynthConfig, view: usize) -> Rng {
    Rng::derived(cfg.seed, &[STREAM_VIEW, cfg.setup.label(), view as u64])
}

fn board_centre(board: &Board) -> Vector3<f64> {
    Vector3::new((board.cols as f64 - 1.0) * board.square / 2.0, (board.rows as f64 - 1.0) * board.square / 2.0, 0.0)
}

/// A uniformly random rotation (a normalised 4-D Gaussian as a quaternion).
fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    loop {
        let q = Quaternion::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
        if q.norm() > 1e-6 {
            return UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner();
        }
    }
}

/// A uniformly random unit vector.
fn random_direction(rng: &mut Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.normal(), rng.normal(), rng.normal());
        if v.norm() > 1e-6 {
            return v.normalize();
        }
    }
}

/// A unit vector uniform on the cap of half-angle `max_deg` around `+z`.
fn direction_in_cap(rng: &mut Rng, max_deg: f64) -> Vector3<f64> {
    let cos_max = max_deg.to_radians().cos();
    let c = rng.uniform(cos_max, 1.0);
    let s = (1.0 - c * c).max(0.0).sqrt();
    let a = rng.uniform(0.0, TAU);
    Vector3::new(s * a.cos(), s * a.sin(), c)
}

/// A rotation whose third column is the unit vector `axis`, turned by a uniformly random angle about it.
fn frame_about(rng: &mut Rng, axis: &Vector3<f64>) -> Matrix3<f64> {
    let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = axis.cross(&helper).normalize();
    let e2 = axis.cross(&e1);
    let roll = rng.uniform(0.0, TAU);
    let x = e1 * roll.cos() + e2 * roll.sin();
    let y = axis.cross(&x);
    Matrix3::from_columns(&[x, y, *axis])
}

/// `X` and `Z` of a setup under a seed.
fn draw_x_z(setup: SynthSetup, seed: u64) -> (Transform, Transform) {
    let mut rng = Rng::derived(seed, &[STREAM_XZ, setup.label()]);
    match setup {
        SynthSetup::EyeInHand => {
            let x_rot = random_rotation(&mut rng);
            let x_t = random_direction(&mut rng) * rng.uniform(0.05, 0.15);
            let z_rot = random_rotation(&mut rng);
            let z_t = random_direction(&mut rng) * rng.uniform(0.5, 1.0);
            (Transform::new(x_rot, x_t), Transform::new(z_rot, z_t))
        }
        SynthSetup::EyeToHand => {
            // The camera in the upper half-space around the base, looking at the workspace.
            let mut dir = random_direction(&mut rng);
            dir.z = dir.z.abs();
            let position = dir * rng.uniform(1.0, 1.5) + Vector3::new(0.0, 0.0, 0.3);
            let target = Vector3::new(0.0, 0.0, 0.3) + random_direction(&mut rng) * rng.uniform(0.0, 0.2);
            let axis = (target - position).normalize();
            let x = Transform::new(frame_about(&mut rng, &axis), position);
            let z_rot = random_rotation(&mut rng);
            let z_t = random_direction(&mut rng) * rng.uniform(0.05, 0.15);
            (x, Transform::new(z_rot, z_t))
        }
    }
}

/// One view's true `cam_from_board`.
fn draw_cam_from_board(setup: SynthSetup, rng: &mut Rng, centre: &Vector3<f64>) -> Transform {
    match setup {
        SynthSetup::EyeInHand => {
            // In the board frame: the optical axis up to 40 degrees off the board's normal (+z), through an aim
            // point near the centre, the camera 0.3-0.6 m from it on the -z side (the board's z points away from
            // the camera).
            let rho = AIM_RADIUS * rng.next_f64().sqrt();
            let phi = rng.uniform(0.0, TAU);
            let aim = centre + Vector3::new(rho * phi.cos(), rho * phi.sin(), 0.0);
            let axis = direction_in_cap(rng, 40.0);
            let distance = rng.uniform(0.3, 0.6);
            let board_from_cam = Transform::new(frame_about(rng, &axis), aim - axis * distance);
            board_from_cam.inverse()
        }
        SynthSetup::EyeToHand => {
            let dir = direction_in_cap(rng, 8.0);
            let depth = rng.uniform(0.4, 0.8);
            let centre_in_cam = dir * (depth / dir.z);
            let normal = direction_in_cap(rng, 45.0);
            let rot = frame_about(rng, &normal);
            Transform::new(rot, centre_in_cam - rot * centre)
        }
    }
}

/// The pixel of a board point seen in a view (a helper of the tests and the example): `None` behind the camera.
pub fn project_point(camera: &Camera, cam_from_board: &Transform, point: &Vector3<f64>) -> Option<Vector2<f64>> {
    let q = cam_from_board.apply(point);
    (q.z > 0.0).then(|| camera.project(&q)).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transform::rotation_log;

    fn max_diff(a: &Transform, b: &Transform) -> f64 {
        (a.rot - b.rot).abs().max().max((a.t - b.t).abs().max())
    }

    #[test]
    fn chain_holds_exactly_on_true_poses() {
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            for seed in 0..5 {
                let s = generate(&HandEyeSynthConfig::new(setup, seed)).unwrap();
                assert_eq!(s.base_from_gripper.len(), 20);
                for (g, c) in s.base_from_gripper.iter().zip(&s.cam_from_board_true) {
                    // The chain written independently of SynthSetup::cam_from_board.
                    let (lhs, rhs) = match setup {
                        SynthSetup::EyeInHand => (g.compose(&s.x).compose(c), s.z),
                        SynthSetup::EyeToHand => (*c, s.x.inverse().compose(g).compose(&s.z)),
                    };
                    assert!(max_diff(&lhs, &rhs) < 1e-12, "{setup:?} seed {seed}: {}", max_diff(&lhs, &rhs));
                    assert!(max_diff(&setup.cam_from_board(&s.x, &s.z, g), c) < 1e-12);
                    // Every rotation is a rotation.
                    for r in [g.rot, c.rot] {
                        assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12);
                        assert!((r.determinant() - 1.0).abs() < 1e-12);
                    }
                }
                // Noisy but close.
                for (m, c) in s.cam_from_board.iter().zip(&s.cam_from_board_true) {
                    let dr = rotation_log(&(c.rot.transpose() * m.rot)).norm().to_degrees();
                    assert!(dr > 0.0 && dr < 3.0, "{dr}");
                    assert!((m.t - c.t).norm() > 0.0 && (m.t - c.t).norm() < 0.015);
                }
            }
        }
    }

    #[test]
    fn geometry_follows_the_issue() {
        let centre = board_centre(&default_board());
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            let cfg = HandEyeSynthConfig { views: 500, ..HandEyeSynthConfig::new(setup, 3) };
            let s = generate(&cfg).unwrap();
            let (mut max_tilt, mut min_d, mut max_d) = (0.0f64, f64::INFINITY, 0.0f64);
            for c in &s.cam_from_board_true {
                let normal = c.rot * Vector3::z();
                let tilt = normal.z.clamp(-1.0, 1.0).acos().to_degrees();
                max_tilt = max_tilt.max(tilt);
                let centre_in_cam = c.apply(&centre);
                // The board's printed side faces the camera and its centre is in front of it.
                assert!(normal.dot(&centre_in_cam) > 0.0 && centre_in_cam.z > 0.0);
                let d = match setup {
                    SynthSetup::EyeInHand => centre_in_cam.norm(),
                    SynthSetup::EyeToHand => centre_in_cam.z,
                };
                min_d = min_d.min(d);
                max_d = max_d.max(d);
            }
            let (tilt_lim, lo, hi) = match setup {
                SynthSetup::EyeInHand => (40.0, 0.3, 0.6),
                SynthSetup::EyeToHand => (45.0, 0.4, 0.8),
            };
            // Eye-in-hand aims within 3 cm of the centre: distance and tilt to the centre move a little.
            // The tilt is the optical axis's, exact in both; the eye-in-hand distance is to the aim point.
            let slack = if setup == SynthSetup::EyeInHand { AIM_RADIUS } else { 1e-9 };
            assert!(max_tilt <= tilt_lim + 1e-9 && max_tilt > tilt_lim - 3.0, "{setup:?} tilt {max_tilt}");
            assert!(min_d >= lo - slack && min_d < lo + 0.03, "{setup:?} {min_d}");
            assert!(max_d <= hi + slack && max_d > hi - 0.03, "{setup:?} {max_d}");
            // X and Z as documented.
            let (x_lo, x_hi, z_lo, z_hi) = match setup {
                SynthSetup::EyeInHand => (0.05, 0.15, 0.5, 1.0),
                SynthSetup::EyeToHand => (0.7, 1.8, 0.05, 0.15),
            };
            assert!((x_lo..=x_hi).contains(&s.x.t.norm()), "{}", s.x.t.norm());
            assert!((z_lo..=z_hi).contains(&s.z.t.norm()), "{}", s.z.t.norm());
        }
    }

    #[test]
    fn motions_are_well_spread() {
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            for seed in 0..10 {
                let s = generate(&HandEyeSynthConfig {
                    rot_noise_deg: 0.0,
                    trans_noise_m: 0.0,
                    ..HandEyeSynthConfig::new(setup, seed)
                })
                .unwrap();
                // Gripper motions between every pair of views: their rotation axes must span all three
                // directions (the scatter matrix's smallest eigenvalue well away from 0) and turn by tens of
                // degrees.
                let mut scatter = Matrix3::zeros();
                let mut angles = Vec::new();
                let g = &s.base_from_gripper;
                for i in 0..g.len() {
                    for j in i + 1..g.len() {
                        let w = rotation_log(&(g[i].rot.transpose() * g[j].rot));
                        angles.push(w.norm().to_degrees());
                        let a = w.normalize();
                        scatter += a * a.transpose();
                    }
                }
                scatter /= angles.len() as f64;
                let eig = scatter.symmetric_eigenvalues();
                let min_eig = eig.iter().cloned().fold(f64::INFINITY, f64::min);
                angles.sort_by(|a, b| a.total_cmp(b));
                let median = angles[angles.len() / 2];
                assert!(min_eig > 0.1, "{setup:?} seed {seed}: axes {eig:?}");
                assert!(median > 30.0, "{setup:?} seed {seed}: median motion {median} deg");
            }
        }
    }

    #[test]
    fn noise_statistics() {
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            let cfg = HandEyeSynthConfig { views: 2000, ..HandEyeSynthConfig::new(setup, 11) };
            let s = generate(&cfg).unwrap();
            let n = s.cam_from_board.len() as f64;
            let (mut w_sum, mut w_sq) = (Vector3::zeros(), Vector3::zeros());
            let (mut t_sum, mut t_sq) = (Vector3::zeros(), Vector3::zeros());
            for (m, c) in s.cam_from_board.iter().zip(&s.cam_from_board_true) {
                // Right-multiplied: R_meas = R_true exp([w]).
                let w = rotation_log(&(c.rot.transpose() * m.rot)).map(f64::to_degrees);
                let dt = m.t - c.t;
                w_sum += w;
                w_sq += w.component_mul(&w);
                t_sum += dt;
                t_sq += dt.component_mul(&dt);
            }
            for k in 0..3 {
                let w_std = (w_sq[k] / n - (w_sum[k] / n).powi(2)).sqrt();
                let t_std = (t_sq[k] / n - (t_sum[k] / n).powi(2)).sqrt();
                assert!((w_std / 0.5 - 1.0).abs() < 0.05, "{setup:?} axis {k}: rotation std {w_std} deg");
                assert!((t_std / 0.002 - 1.0).abs() < 0.05, "{setup:?} axis {k}: translation std {t_std} m");
                assert!((w_sum[k] / n).abs() < 0.05, "rotation mean {}", w_sum[k] / n);
                assert!((t_sum[k] / n).abs() < 0.0002, "translation mean {}", t_sum[k] / n);
            }
            // Left-multiplied noise would show as the same std in the camera frame, so also check that the noise
            // is in the board frame: exp([w]) = R_true^T R_meas, not R_meas R_true^T.
            let m = &s.cam_from_board[0];
            let c = &s.cam_from_board_true[0];
            let right = rotation_log(&(c.rot.transpose() * m.rot));
            let left = rotation_log(&(m.rot * c.rot.transpose()));
            assert!((right - left).norm() > 1e-6 || right.norm() < 1e-9);
        }
    }

    #[test]
    fn noise_free_sets_are_exact_and_seeds_repeat() {
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            let cfg =
                HandEyeSynthConfig { rot_noise_deg: 0.0, trans_noise_m: 0.0, ..HandEyeSynthConfig::new(setup, 5) };
            let s = generate(&cfg).unwrap();
            assert_eq!(s.cam_from_board, s.cam_from_board_true);
            let again = generate(&HandEyeSynthConfig::new(setup, 5)).unwrap();
            assert_eq!(again.cam_from_board_true, s.cam_from_board_true);
            assert_eq!((again.x, again.z), (s.x, s.z));
            let other = generate(&HandEyeSynthConfig::new(setup, 6)).unwrap();
            assert_ne!(other.x, s.x);
        }
        // The setups draw apart under one seed.
        let a = generate(&HandEyeSynthConfig::new(SynthSetup::EyeInHand, 5)).unwrap();
        let b = generate(&HandEyeSynthConfig::new(SynthSetup::EyeToHand, 5)).unwrap();
        assert_ne!(a.x, b.x);
    }

    #[test]
    fn bad_configs_are_errors() {
        let ok = HandEyeSynthConfig::default();
        for bad in [
            HandEyeSynthConfig { views: 1, ..ok },
            HandEyeSynthConfig { rot_noise_deg: -1.0, ..ok },
            HandEyeSynthConfig { rot_noise_deg: f64::NAN, ..ok },
            HandEyeSynthConfig { trans_noise_m: f64::INFINITY, ..ok },
        ] {
            let e = generate(&bad).unwrap_err().to_string();
            assert!(e.contains("views") || e.contains("noise"), "{e}");
        }
        let tiny = HandEyeCornerConfig {
            camera: Camera { width: 40, height: 30, ..default_camera() },
            ..HandEyeCornerConfig::default()
        };
        let e = generate_with_corners(&HandEyeSynthConfig { views: 2, ..ok }, &tiny).unwrap_err().to_string();
        assert!(e.contains("too large"), "{e}");
    }

    #[test]
    fn corners_are_in_view_and_noisy_as_configured() {
        for setup in [SynthSetup::EyeInHand, SynthSetup::EyeToHand] {
            let cfg = HandEyeSynthConfig::new(setup, 2);
            let cc = HandEyeCornerConfig::default();
            let cs = generate_with_corners(&cfg, &cc).unwrap();
            let plain = generate(&cfg).unwrap();
            assert_eq!(cs.corners.len(), 20);
            assert_eq!(cs.set.x, plain.x);
            let n_corners = cc.board.size().count();
            let (mut sq, mut count, mut same_views) = (0.0, 0usize, 0usize);
            for (v, pose) in cs.set.cam_from_board_true.iter().enumerate() {
                assert_eq!(cs.corners[v].len(), n_corners);
                for (k, (noisy, exact)) in cs.corners[v].iter().zip(&cs.corners_true[v]).enumerate() {
                    assert!(cc.camera.contains(noisy) && cc.camera.contains(exact));
                    let p = project_point(&cc.camera, pose, &cc.board.corner(k)).unwrap();
                    assert!((p - exact).norm() < 1e-9);
                    sq += (noisy - exact).norm_squared();
                    count += 2;
                }
                same_views += (*pose == plain.cam_from_board_true[v]) as usize;
            }
            // Views that fit at their first draw are generate's, so most are shared.
            assert!(same_views + cs.redrawn >= 20);
            assert!(same_views >= 15, "{setup:?}: {same_views} views as generate's, {} redrawn", cs.redrawn);
            let std = (sq / count as f64).sqrt();
            assert!((std / 0.5 - 1.0).abs() < 0.05, "{setup:?}: pixel noise std {std}");
            // The chain holds for the redrawn views too.
            for (g, c) in cs.set.base_from_gripper.iter().zip(&cs.set.cam_from_board_true) {
                assert!(max_diff(&setup.cam_from_board(&cs.set.x, &cs.set.z, g), c) < 1e-12);
            }
        }
    }
}
