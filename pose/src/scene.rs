//! The seeds' scenes for renders with ground truth (`docs/pose.md`, figures): seed 000's 180-degree equidistant
//! fisheye looking down at the two circles on the floor; seed 003's equiangular camera looking at the LED ring;
//! seed 001's Zhang-calibrated cameras (Tables 5.2 and 5.3) looking at the coded target on an A3 sheet.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rng::Rng;

use crate::render::{jpeg_roundtrip, render, Discs, Look};
use crate::target::{CodedTarget, LedRingTarget, TwoCirclesTarget};

/// Seed 000's circles: 0.30 and 0.15 m radius, 0.80 m apart.
pub const SEED000_TARGET: TwoCirclesTarget = TwoCirclesTarget { big_radius: 0.30, small_radius: 0.15, spacing: 0.80 };

/// A 1024x1024 equidistant fisheye (`kannala-brandt` with `k1..k4 = 0`) whose image circle (radius 512 px) is
/// 180 degrees across: `f = 512 / (pi / 2)`.
pub fn fisheye_180() -> Camera {
    let f = 512.0 / std::f64::consts::FRAC_PI_2;
    // Constant parameters the model allows (the tests build them through `Camera::new`).
    Camera {
        model: ModelKind::KannalaBrandt,
        params: vec![f, f, 511.5, 511.5, 0.0, 0.0, 0.0, 0.0],
        width: 1024,
        height: 1024,
    }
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

/// Seed 003's LED ring: a circle of 0.17 m radius, the tail LED 0.20 m behind and 0.10 m below its centre.
pub const SEED003_TARGET: LedRingTarget = LedRingTarget { radius: 0.17, tail_led: [0.20, 0.0, -0.10] };

/// Seed 003's camera: 640x480, the `equiangular` model (eq. 3) with a horizontal field of view of 60.8 degrees
/// (`fx = fy = w / eps`), the principal point at the image centre.
pub fn equiangular_seed003() -> Camera {
    let f = 640.0 / 60.8f64.to_radians();
    // Constant parameters the model allows (the tests build them through `Camera::new`).
    Camera { model: ModelKind::Equiangular, params: vec![f, f, 319.5, 239.5], width: 640, height: 480 }
}

/// A random view of the ring at `range` metres: its centre within 20 degrees (horizontally) and 15 (vertically)
/// of the optical axis, its normal between `min_angle` and `max_angle` radians off the line of sight (pointing
/// away from the camera), any yaw. Returns `cam_from_target`.
pub fn random_ring_view(rng: &mut Rng, range: f64, min_angle: f64, max_angle: f64) -> Isometry3<f64> {
    let (ax, ay) = (rng.uniform(-20f64, 20.0).to_radians(), rng.uniform(-15f64, 15.0).to_radians());
    let d = Vector3::new(ax.tan(), ay.tan(), 1.0).normalize();
    let e1 = d.cross(&Vector3::y()).normalize();
    let e2 = d.cross(&e1);
    let (alpha, phi) = (rng.uniform(min_angle, max_angle), rng.uniform(0.0, std::f64::consts::TAU));
    let n = d * alpha.cos() + (e1 * phi.cos() + e2 * phi.sin()) * alpha.sin();
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let x0 = (helper - n * n.dot(&helper)).normalize();
    let yaw = rng.uniform(0.0, std::f64::consts::TAU);
    let x = x0 * yaw.cos() + n.cross(&x0) * yaw.sin();
    let rot = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, n.cross(&x), n]));
    Isometry3::from_parts(Translation3::from(d * range), UnitQuaternion::from_rotation_matrix(&rot))
}

/// Seed 003's look, in colour: the LEDs' trace (a band 2 cm wide about the circle, cyan: red 20, green 200, blue
/// 230) and the tail LED (a disc of 1.2 cm radius facing the camera, red: 250, 30, 30; `tail: false`
/// leaves it out) on a dark grey scene (15); blur 0.8 px and noise 2 grey levels in each plane, 8x8 samples on
/// edge pixels. The two are rendered separately (the tail LED is off the ring's plane) as coverages and mixed as
/// light sources add. Returns the red, green and blue planes.
pub fn render_seed003(
    camera: &Camera,
    cam_from_target: &Isometry3<f64>,
    target: &LedRingTarget,
    tail: bool,
    seed: u64,
) -> [GreyImage; 3] {
    let (r, half_width) = (target.radius, 0.01);
    let ring = move |x: f64, y: f64| if ((x * x + y * y).sqrt() - r).abs() <= half_width { 1.0 } else { 0.0 };
    let sharp = Look { subsamples: 8, blur: 0.0, noise: 0.0, seed };
    let ring_cover = render(camera, cam_from_target, &ring, 0.0, &sharp);
    let tail_cover = if tail {
        // The LED seen as a disc facing the camera (a small light source looks round from any side).
        let at = cam_from_target * nalgebra::Point3::from(Vector3::from(target.tail_led));
        let facing =
            UnitQuaternion::rotation_between(&Vector3::z(), &at.coords).unwrap_or_else(UnitQuaternion::identity);
        let cam_from_tail = Isometry3::from_parts(Translation3::from(at.coords), facing);
        let led = |x: f64, y: f64| if x * x + y * y <= 0.012 * 0.012 { 1.0 } else { 0.0 };
        render(camera, &cam_from_tail, &led, 0.0, &sharp)
    } else {
        GreyImage::new(camera.width as usize, camera.height as usize, 0.0)
    };
    let colours = [(20.0, 250.0), (200.0, 30.0), (230.0, 30.0)];
    let mut planes = colours.map(|(ring_level, tail_level)| {
        let mut p = GreyImage::new(ring_cover.width, ring_cover.height, 0.0);
        for ((o, &c), &t) in p.data.iter_mut().zip(&ring_cover.data).zip(&tail_cover.data) {
            *o = (15.0 + (ring_level - 15.0) * c as f64 + (tail_level - 15.0) * t as f64).min(255.0) as f32;
        }
        rigcal::synth::gaussian_blur(&p, 0.8)
    });
    for (k, p) in planes.iter_mut().enumerate() {
        rigcal::synth::add_noise(p, 2.0, seed.wrapping_mul(3).wrapping_add(k as u64));
    }
    planes
}

/// Seed 001's target as issue 13 gives it: outer radius 0.14 m (an A3 sheet), inner 0.5 and code ring 0.75 of
/// it, dots of 0.015 m radius, a code of 10 slots that no rotation maps onto itself (the fixture
/// `fixtures/targets/coded-target.yaml`).
pub fn seed001_target() -> CodedTarget {
    CodedTarget {
        outer_radius: 0.14,
        inner_radius: 0.07,
        code_radius: 0.105,
        dot_radius: 0.015,
        code: vec![1, 0, 1, 1, 0, 0, 1, 0, 0, 0],
    }
}

/// Seed 001's Logitech C920 at 1280x720, Table 5.2 (`pinhole-k1k2`: alpha, beta, u0, v0, kappa1, kappa2).
pub fn c920_720p() -> Camera {
    // Constant parameters the model allows (the tests build them through `Camera::new`).
    Camera {
        model: ModelKind::PinholeK1k2,
        params: vec![923.66, 922.05, 664.03, 371.90, 0.10440, -0.18081],
        width: 1280,
        height: 720,
    }
}

/// Seed 001's Raspberry Pi Camera v1 at 640x480, Table 5.3 (the camera of Table 6.2's limits).
pub fn rpi_v1_480p() -> Camera {
    Camera {
        model: ModelKind::PinholeK1k2,
        params: vec![604.92, 613.29, 318.72, 244.96, 0.12422, -0.32018],
        width: 640,
        height: 480,
    }
}

/// The pose of a target seen facing the camera (its frame aligned with the camera's), then turned by `psi`
/// about the camera's `x`, `theta` about its `y` and `roll` about its own normal (radians): `R = Rx(psi) Ry(theta)
/// Rz(roll)`, its centre at `centre` (camera frame, metres). Returns `cam_from_target`.
pub fn target_pose(psi: f64, theta: f64, roll: f64, centre: Vector3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), psi)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), theta)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    Isometry3::from_parts(Translation3::from(centre), rot)
}

/// A random pose of the coded target for `camera`: depth `z` (along the optical axis) uniform in `z_range`,
/// the centre's pixel uniform over the image less a margin of 1.3 outer radii (as imaged facing the camera) plus
/// 4 pixels, so the whole target is in view; any roll; the tilt either `Tilt::Cone` (the normal within `max`
/// radians of the camera's axis, uniform in angle, in a random direction) or `Tilt::Box` (`psi` and `theta`
/// uniform within their bounds, Table 6.2's envelope). `None` when the margin leaves no room (too near for the
/// image).
pub fn random_coded_view(
    rng: &mut Rng,
    camera: &Camera,
    target: &CodedTarget,
    z_range: [f64; 2],
    tilt: Tilt,
) -> Option<Isometry3<f64>> {
    let z = rng.uniform(z_range[0], z_range[1]);
    let f = camera.params[0].max(camera.params[1]);
    let margin = 1.3 * target.outer_radius * f / z + 4.0;
    let (w, h) = (camera.width as f64, camera.height as f64);
    if 2.0 * margin >= w.min(h) {
        return None;
    }
    let pixel = nalgebra::Vector2::new(rng.uniform(margin, w - 1.0 - margin), rng.uniform(margin, h - 1.0 - margin));
    let ray = camera.unproject(&pixel)?;
    let centre = ray.direction * (z / ray.direction.z);
    let roll = rng.uniform(0.0, std::f64::consts::TAU);
    let (psi, theta) = match tilt {
        Tilt::Cone { max } => {
            let (a, dir) = (rng.uniform(0.0, max), rng.uniform(0.0, std::f64::consts::TAU));
            // Tilted by `a` about an axis in the camera's x-y plane, after the roll about the target's normal.
            let axis = nalgebra::Unit::new_normalize(Vector3::new(dir.cos(), dir.sin(), 0.0));
            let rot =
                UnitQuaternion::from_axis_angle(&axis, a) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
            return Some(Isometry3::from_parts(Translation3::from(centre), rot));
        }
        Tilt::Box { psi, theta } => (rng.uniform(-psi, psi), rng.uniform(-theta, theta)),
    };
    Some(target_pose(psi, theta, roll, centre))
}

/// How [`random_coded_view`] tilts the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tilt {
    /// The normal within `max` radians of the optical axis, in any direction.
    Cone {
        /// Largest tilt, radians.
        max: f64,
    },
    /// `psi` (about the camera's `x`) and `theta` (about its `y`) uniform within `+-psi`, `+-theta` radians.
    Box {
        /// Bound of `psi`, radians.
        psi: f64,
        /// Bound of `theta`, radians.
        theta: f64,
    },
}

/// Seed 001's look: the target black (30) and white (220) on a white A3 sheet (0.297 m along the target's `x`,
/// 0.42 m along its `y`, centred on the target), a grey background (120) beyond; 8x8 samples on edge pixels, then
/// `blur`, `noise` and, when `jpeg` is given, a JPEG encoding at that quality (issue 13, item 1: blur 0.7 px,
/// noise 3, JPEG 80).
pub fn render_seed001(
    camera: &Camera,
    cam_from_target: &Isometry3<f64>,
    target: &CodedTarget,
    look: &Look,
    jpeg: Option<u8>,
) -> crate::Result<GreyImage> {
    let discs = Discs::coded_target(target, 30.0, 220.0, f64::INFINITY, 120.0);
    let sheet = |x: f64, y: f64| {
        if x.abs() <= 0.1485 && y.abs() <= 0.21 {
            rigcal::synth::PlanarPattern::value(&discs, x, y)
        } else {
            120.0
        }
    };
    let img = render(camera, cam_from_target, &sheet, 120.0, look);
    match jpeg {
        Some(q) => jpeg_roundtrip(&img, q),
        None => Ok(img),
    }
}
