//! Board poses that together cover the image, and simple camera rigs.
//!
//! A generated pose tilts the board (up to a maximum angle between its normal and the optical axis, about a
//! random axis in the board plane), turns it in its plane by a random angle, sets its distance so that the
//! pattern spans a random share (35 to 80 % by default) of the image's smaller side, and places it at a target
//! position that cycles through a 3x3 grid of image regions (with jitter), pushed as far towards the image
//! edges as the board allows. Poses where any inner corner, or a point 1.5 squares from it along the board axes,
//! does not project inside the image are rejected and redrawn. Each view's pose depends only on the seed and the
//! view's index.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector2, Vector3};

use super::rng::Rng;
use crate::board::Board;
use crate::camera::{Camera, Ray};
use crate::error::{Error, Result};

/// Label of the pose streams in [`super::rng::derive_seed`].
const STREAM_POSES: u64 = 0x504f_5345; // "POSE"
/// Draws per view before giving up.
const MAX_ATTEMPTS: usize = 2000;
/// Target image regions, in units of the free room towards each side: centre, corners and edge middles, in an
/// order that spreads the first few views.
const GRID: [(f64, f64); 9] =
    [(-1.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (0.0, 0.0), (0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)];

/// How poses are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseOptions {
    /// Largest angle between the board's normal and the camera's optical axis, degrees (default 50).
    pub max_tilt_deg: f64,
    /// Largest in-plane rotation either way, degrees (default 180: any angle).
    pub max_roll_deg: f64,
    /// Smallest share of the image's smaller side that the pattern spans (default 0.35).
    pub min_span: f64,
    /// Largest share (default 0.8).
    pub max_span: f64,
    /// Room to keep around every inner corner, in squares (default 1.5).
    pub margin_squares: f64,
}

impl Default for PoseOptions {
    fn default() -> Self {
        PoseOptions { max_tilt_deg: 50.0, max_roll_deg: 180.0, min_span: 0.35, max_span: 0.8, margin_squares: 1.5 }
    }
}

impl PoseOptions {
    /// Checks the ranges, with a message naming the bad option.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidArgument(m));
        if !(self.max_tilt_deg.is_finite() && (0.0..=85.0).contains(&self.max_tilt_deg)) {
            return bad(format!("maximum board tilt {} degrees must be between 0 and 85", self.max_tilt_deg));
        }
        if !(self.max_roll_deg.is_finite() && (0.0..=180.0).contains(&self.max_roll_deg)) {
            return bad(format!("maximum in-plane rotation {} degrees must be between 0 and 180", self.max_roll_deg));
        }
        if !(self.min_span.is_finite()
            && self.max_span.is_finite()
            && self.min_span > 0.0
            && self.min_span <= self.max_span
            && self.max_span <= 1.0)
        {
            return bad(format!(
                "board span {}..{} (share of the image's smaller side) must satisfy 0 < min <= max <= 1",
                self.min_span, self.max_span
            ));
        }
        if !(self.margin_squares.is_finite() && self.margin_squares >= 0.0) {
            return bad(format!("corner margin {} squares must be a number >= 0", self.margin_squares));
        }
        Ok(())
    }
}

/// `count` poses `cam_from_board` that cover the image, with the default options except the tilt.
pub fn generate_poses(
    camera: &Camera,
    board: &Board,
    count: usize,
    max_tilt_deg: f64,
    seed: u64,
) -> Result<Vec<Isometry3<f64>>> {
    generate_poses_with(camera, board, count, &PoseOptions { max_tilt_deg, ..PoseOptions::default() }, seed)
}

/// `count` poses `cam_from_board` drawn with the given options; deterministic in `seed`, and each view's pose
/// depends only on the seed and its index. Fails when a view cannot be placed (board far too large for the
/// camera's field of view).
pub fn generate_poses_with(
    camera: &Camera,
    board: &Board,
    count: usize,
    options: &PoseOptions,
    seed: u64,
) -> Result<Vec<Isometry3<f64>>> {
    options.check()?;
    if camera.width == 0 || camera.height == 0 {
        return Err(Error::InvalidArgument(format!("image size {}x{} has no pixels", camera.width, camera.height)));
    }
    let placer = Placer::new(camera, board, options)?;
    (0..count).map(|view| placer.place(view, seed)).collect()
}

/// What stays the same for all views.
struct Placer<'a> {
    camera: &'a Camera,
    board: &'a Board,
    options: &'a PoseOptions,
    /// Pixels per radian at the image centre.
    focal_px: f64,
    centre_px: Vector2<f64>,
    /// The ray of the image centre.
    centre_ray: Ray,
    board_centre: Vector3<f64>,
    /// The pattern's longer side, metres.
    board_extent: f64,
}

impl<'a> Placer<'a> {
    fn new(camera: &'a Camera, board: &'a Board, options: &'a PoseOptions) -> Result<Self> {
        let centre_px = Vector2::new((camera.width as f64 - 1.0) / 2.0, (camera.height as f64 - 1.0) / 2.0);
        let no_centre = || Error::InvalidArgument("the camera model cannot unproject the image centre".to_string());
        let r0 = camera.unproject(&centre_px).ok_or_else(no_centre)?;
        let r1 = camera.unproject(&(centre_px + Vector2::new(1.0, 0.0))).ok_or_else(no_centre)?;
        let (d0, d1) = (r0.direction, r1.direction);
        let angle = d0.cross(&d1).norm().atan2(d0.dot(&d1));
        if !(angle.is_finite() && angle > 0.0 && d0.z > 0.0) {
            return Err(Error::InvalidArgument(
                "the camera model gives no usable focal length at the image centre".into(),
            ));
        }
        let s = board.square;
        Ok(Placer {
            camera,
            board,
            options,
            focal_px: 1.0 / angle,
            centre_px,
            centre_ray: r0,
            board_centre: Vector3::new((board.cols as f64 - 1.0) * s / 2.0, (board.rows as f64 - 1.0) * s / 2.0, 0.0),
            board_extent: (board.cols.max(board.rows) as f64 + 1.0) * s,
        })
    }

    fn place(&self, view: usize, seed: u64) -> Result<Isometry3<f64>> {
        let o = self.options;
        let mut rng = Rng::derived(seed, &[STREAM_POSES, view as u64]);
        let (gx, gy) = GRID[view % GRID.len()];
        let min_side = self.camera.width.min(self.camera.height) as f64;
        let (w, h) = (self.camera.width as f64, self.camera.height as f64);
        // Spans shrink slowly while draws keep failing, so that an awkward board still gets placed.
        let mut shrink = 1.0;
        for _ in 0..MAX_ATTEMPTS {
            let tilt = o.max_tilt_deg.to_radians() * rng.next_f64().sqrt();
            let tilt_axis = rng.uniform(0.0, TAU);
            let roll = o.max_roll_deg.to_radians() * rng.uniform(-1.0, 1.0);
            let span = rng.uniform(o.min_span, o.max_span) * shrink;
            let ox = (gx + rng.uniform(-0.25, 0.25)).clamp(-1.0, 1.0);
            let oy = (gy + rng.uniform(-0.25, 0.25)).clamp(-1.0, 1.0);
            shrink *= 0.995;

            let axis = Unit::new_normalize(Vector3::new(tilt_axis.cos(), tilt_axis.sin(), 0.0));
            let rot = UnitQuaternion::from_axis_angle(&axis, tilt)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
            let depth = self.focal_px * self.board_extent / (span * min_side);
            let centre_in_cam = self.centre_ray.at_z(depth);
            let t0 = centre_in_cam - rot * self.board_centre;
            let pose0 = Isometry3::from_parts(Translation3::from(t0), rot);
            // Room around the board placed at the centre.
            let Some((lo, hi)) = self.check_points_box(&pose0) else { continue };
            let room = [lo.x + 0.5, w - 0.5 - hi.x, lo.y + 0.5, h - 0.5 - hi.y];
            if room.iter().any(|r| *r < 0.0) {
                continue;
            }
            let mut du = 0.9 * if ox < 0.0 { ox * room[0] } else { ox * room[1] };
            let mut dv = 0.9 * if oy < 0.0 { oy * room[2] } else { oy * room[3] };
            for _ in 0..4 {
                let target = self.centre_px + Vector2::new(du, dv);
                if let Some(ray) = self.camera.unproject(&target).filter(|r| r.direction.z > 0.0) {
                    let moved = ray.at_z(depth);
                    let pose = Isometry3::from_parts(Translation3::from(t0 + (moved - centre_in_cam)), rot);
                    if faces_camera(&pose, &self.board_centre)
                        && corners_in_view(self.camera, self.board, &pose, o.margin_squares)
                    {
                        return Ok(pose);
                    }
                }
                du *= 0.5;
                dv *= 0.5;
            }
        }
        Err(Error::InvalidArgument(format!(
            "cannot place view {view} of a {}x{} board with {} m squares inside the {}x{} image: the board is too \
             large for the camera's field of view at these settings",
            self.board.cols, self.board.rows, self.board.square, self.camera.width, self.camera.height
        )))
    }

    /// The bounding box of the projected check points (corners and their margin points), if all project.
    fn check_points_box(&self, pose: &Isometry3<f64>) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for p in check_points(self.board, self.options.margin_squares) {
            let px = self.camera.project(&(pose * Point3::from(p)).coords)?;
            lo = lo.inf(&px);
            hi = hi.sup(&px);
        }
        Some((lo, hi))
    }
}

/// Every inner corner and the points `margin` squares from it along the board's x and y axes, board frame.
fn check_points(board: &Board, margin_squares: f64) -> Vec<Vector3<f64>> {
    let d = margin_squares * board.square;
    let offsets = [
        Vector3::zeros(),
        Vector3::new(d, 0.0, 0.0),
        Vector3::new(-d, 0.0, 0.0),
        Vector3::new(0.0, d, 0.0),
        Vector3::new(0.0, -d, 0.0),
    ];
    board.corners().into_iter().flat_map(|c| offsets.iter().map(move |o| c + o)).collect()
}

/// Whether the camera sees the board's printed face (board z pointing away from the camera), not at a grazing
/// angle (more than about 84 degrees from the line of sight).
fn faces_camera(cam_from_board: &Isometry3<f64>, board_centre: &Vector3<f64>) -> bool {
    let normal = cam_from_board.rotation * Vector3::z();
    let centre = (cam_from_board * Point3::from(*board_centre)).coords;
    normal.dot(&centre) > 0.1 * centre.norm()
}

/// Whether every inner corner, and every point `margin_squares` squares from a corner along the board's x and y
/// axes, projects inside the image.
pub fn corners_in_view(camera: &Camera, board: &Board, cam_from_board: &Isometry3<f64>, margin_squares: f64) -> bool {
    check_points(board, margin_squares)
        .iter()
        .all(|p| camera.project(&(cam_from_board * Point3::from(*p)).coords).is_some_and(|px| camera.contains(&px)))
}

/// The true projection of every inner corner in board order; `None` for a corner that does not project.
pub fn project_corners(camera: &Camera, board: &Board, cam_from_board: &Isometry3<f64>) -> Vec<Option<Vector2<f64>>> {
    board.corners().iter().map(|c| camera.project(&(cam_from_board * Point3::from(*c)).coords)).collect()
}

/// The angle between the board's normal and the camera's optical axis, degrees.
pub fn tilt_deg(cam_from_board: &Isometry3<f64>) -> f64 {
    let normal = cam_from_board.rotation * Vector3::z();
    normal.z.clamp(-1.0, 1.0).acos() * 180.0 / PI
}

/// `cam_from_rig` for `count` cameras in a row along the rig's x axis, `baseline` metres apart, camera 0 at the
/// origin with the identity rotation; camera `i` is turned by `i * toe_in_deg` degrees about the y axis towards
/// camera 0's side (toed in), so that the views overlap in front of the rig.
pub fn simple_rig(count: usize, baseline: f64, toe_in_deg: f64) -> Result<Vec<Isometry3<f64>>> {
    if count == 0 {
        return Err(Error::InvalidArgument("a rig needs at least one camera".into()));
    }
    if !baseline.is_finite() || !toe_in_deg.is_finite() || toe_in_deg.abs() >= 45.0 {
        return Err(Error::InvalidArgument(format!(
            "rig baseline {baseline} m must be a number and toe-in {toe_in_deg} degrees between -45 and 45"
        )));
    }
    Ok((0..count)
        .map(|i| {
            // rig_from_cam turns the camera's z towards -x by the toe-in, so cam_from_rig turns by +angle about y.
            let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), (i as f64 * toe_in_deg).to_radians());
            let centre_in_rig = Vector3::new(i as f64 * baseline, 0.0, 0.0);
            Isometry3::from_parts(Translation3::from(-(rot * centre_in_rig)), rot)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ModelKind;

    fn camera() -> Camera {
        Camera::new(
            ModelKind::PinholeRadtan5,
            vec![520.0, 520.0, 318.6, 241.3, -0.28, 0.09, 0.0008, -0.0005, 0.0],
            640,
            480,
        )
        .unwrap()
    }

    #[test]
    fn poses_are_deterministic_and_in_view() {
        let cam = camera();
        let board = Board { cols: 9, rows: 6, square: 0.03 };
        let a = generate_poses(&cam, &board, 12, 50.0, 1).unwrap();
        let b = generate_poses(&cam, &board, 12, 50.0, 1).unwrap();
        let c = generate_poses(&cam, &board, 12, 50.0, 2).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        // A view's pose does not depend on how many are asked for.
        assert_eq!(generate_poses(&cam, &board, 3, 50.0, 1).unwrap()[..], a[..3]);
        for p in &a {
            assert!(corners_in_view(&cam, &board, p, 1.5));
            assert!(tilt_deg(p) <= 50.0 + 1e-9);
        }
    }

    #[test]
    fn rig_cameras_toe_in() {
        let rig = simple_rig(3, 0.1, 3.0).unwrap();
        assert_eq!(rig[0], Isometry3::identity());
        // Camera 2 sits at x = 0.2 in the rig and looks slightly towards -x.
        let centre = rig[2].inverse() * Point3::origin();
        assert!((centre.coords - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-12);
        let axis_in_rig = rig[2].inverse().rotation * Vector3::z();
        assert!(axis_in_rig.x < 0.0 && (axis_in_rig.x + 6f64.to_radians().sin()).abs() < 1e-12);
        assert!(simple_rig(0, 0.1, 3.0).is_err());
    }
}
