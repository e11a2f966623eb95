//! Seed 000's scene for renders with ground truth: a 180-degree equidistant fisheye looking down at the two
//! circles on the floor (`docs/pose.md`, figures).

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rng::Rng;

use crate::render::{render, Discs, Look};
use crate::target::TwoCirclesTarget;

/// Seed 000's circles: 0.30 and 0.15 m radius, 0.80 m apart.
pub const SEED000_TARGET: TwoCirclesTarget = TwoCirclesTarget { big_radius: 0.30, small_radius: 0.15, spacing: 0.80 };

/// A 1024x1024 equidistant fisheye (`kannala-brandt` with `k1..k4 = 0`) whose image circle (radius 512 px) is
/// 180 degrees across: `f = 512 / (pi / 2)`.
pub fn fisheye_180() -> Camera {
    let f = 512.0 / std::f64::consts::FRAC_PI_2;
    // The parameters are valid for the model, so `Camera::new` cannot refuse them.
    Camera::new(
        ModelKind::from_name("kannala-brandt").expect("registered model"),
        vec![f, f, 511.5, 511.5, 0.0, 0.0, 0.0, 0.0],
        1024,
        1024,
    )
    .expect("valid parameters")
}

/// The camera `height` metres above the target's plane, its axis `tilt` radians off the plane's normal
/// (towards the direction `tilt_dir` in the plane), turned by `yaw` about the normal, its foot at `(fx, fy)` in
/// the target frame. Returns `cam_from_target`.
pub fn camera_above(height: f64, tilt: f64, tilt_dir: f64, yaw: f64, foot: [f64; 2]) -> Isometry3<f64> {
    let axis = Unit::new_normalize(Vector3::new(tilt_dir.cos(), tilt_dir.sin(), 0.0));
    let rot = UnitQuaternion::from_axis_angle(&axis, tilt) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    // The camera looks along the target's +z (into the plane) from z = -height.
    let target_from_cam = Isometry3::from_parts(Translation3::new(foot[0], foot[1], -height), rot);
    target_from_cam.inverse()
}

/// A random view of seed 000's scene: tilt uniform in `[tilt_min, tilt_max]` radians in a random direction, any
/// yaw, the camera's foot within `0.2 height` of the target's middle.
pub fn random_view(rng: &mut Rng, height: f64, tilt_min: f64, tilt_max: f64) -> Isometry3<f64> {
    let tilt = rng.uniform(tilt_min, tilt_max);
    let dir = rng.uniform(0.0, std::f64::consts::TAU);
    let yaw = rng.uniform(0.0, std::f64::consts::TAU);
    let mid = SEED000_TARGET.spacing / 2.0;
    let foot = [mid + rng.uniform(-0.2, 0.2) * height, rng.uniform(-0.2, 0.2) * height];
    camera_above(height, tilt, dir, yaw, foot)
}

/// Seed 000's look: bright circles (200) on a dark floor (40) 20 m across, darker beyond (20); blur 0.8 px,
/// noise 2 grey levels, 8x8 samples on edge pixels.
pub fn render_seed000(
    camera: &Camera,
    cam_from_target: &Isometry3<f64>,
    target: &TwoCirclesTarget,
    seed: u64,
) -> GreyImage {
    let discs = Discs::two_circles(target, 200.0, 40.0, 10.0, 20.0);
    render(camera, cam_from_target, &discs, 20.0, &Look { subsamples: 8, blur: 0.8, noise: 2.0, seed })
}
