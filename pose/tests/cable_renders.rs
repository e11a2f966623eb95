//! Seed 000's cable tracking (issue 14, item 1) on renders: a 30 mm dark cable on a bright floor 5 m below the
//! camera, at angles -80 to 80 degrees and offsets up to 1.5 m, through the 180-degree fisheye of the
//! circular-target issue and through a pinhole camera; and the bad inputs.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rng::Rng;
use rigcal_pose::cable::{estimate, CableOptions};
use rigcal_pose::render::{render, Look};
use rigcal_pose::scene::fisheye_180;

const HEIGHT: f64 = 5.0;
const HALF_WIDTH: f64 = 0.015;

/// The floor 5 m below the camera, its cable along `angle` (from the camera's x axis) at perpendicular offset
/// `offset`, blur 0.8 px and noise 2 grey levels.
fn render_cable(camera: &Camera, angle: f64, offset: f64, seed: u64) -> GreyImage {
    let n = Vector2::new(-angle.sin(), angle.cos());
    let pattern =
        move |x: f64, y: f64| if (n.dot(&Vector2::new(x, y)) - offset).abs() < HALF_WIDTH { 40.0 } else { 170.0 };
    let floor = Isometry3::from_parts(Translation3::new(0.0, 0.0, HEIGHT), UnitQuaternion::identity());
    render(camera, &floor, &pattern, 170.0, &Look { subsamples: 4, blur: 0.8, noise: 2.0, seed })
}

/// Mean angle error (degrees) and mean intercept error (metres) over `frames` random cables.
fn errors(camera: &Camera, frames: usize, seed: u64) -> (f64, f64) {
    let mut rng = Rng::new(seed);
    let (mut da, mut db) = (0.0, 0.0);
    for k in 0..frames {
        let angle = rng.uniform(-80.0, 80.0).to_radians();
        let offset = rng.uniform(-1.5, 1.5);
        let img = render_cable(camera, angle, offset, seed * 100 + k as u64);
        let e = estimate(camera, &img, HEIGHT, &CableOptions::default());
        assert!(e.found, "frame {k} ({:.1} deg, {offset:.2} m): {:?}", angle.to_degrees(), e.warnings);
        let (a, b) = (e.angle_rad.unwrap(), e.intercept_m.unwrap());
        // Angles are lines' (modulo pi); near +-90 degrees the reported one may be the other end's.
        let mut d = (a - angle).to_degrees();
        let (mut b_err, flipped) = ((b - offset).abs(), d.abs() > 90.0);
        if flipped {
            d -= 180.0 * d.signum();
            b_err = (b + offset).abs();
        }
        da += d.abs();
        db += b_err;
        if k == 0 {
            eprintln!("frame 0: {:.2} ms (the test profile; the frame-rate figure is the release example's)", e.ms);
        }
        let line = e.line_in_cam.unwrap();
        assert!((line.point[2] - HEIGHT).abs() < 1e-12 && line.direction[2] == 0.0);
    }
    (da / frames as f64, db / frames as f64)
}

#[test]
fn the_cable_is_found_within_half_a_degree_and_two_centimetres() {
    let pinhole = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![800.0, 800.0, 511.5, 383.5, -0.12, 0.05, 0.0003, -0.0002, 0.0],
        1024,
        768,
    )
    .unwrap();
    for (name, camera) in [("fisheye", fisheye_180()), ("pinhole", pinhole)] {
        let (angle, intercept) = errors(&camera, 12, 7);
        eprintln!("{name}: mean angle error {angle:.3} deg, mean intercept error {:.2} cm", 100.0 * intercept);
        assert!(angle <= 0.5 && intercept <= 0.02, "{name}: {angle} deg, {intercept} m");
    }
}

#[test]
fn no_cable_is_not_found_and_never_nan() {
    let camera = fisheye_180();
    let flat = GreyImage::new(camera.width as usize, camera.height as usize, 120.0);
    let e = estimate(&camera, &flat, HEIGHT, &CableOptions::default());
    assert!(!e.found && e.angle_rad.is_none() && !e.warnings.is_empty());
    // A round dark blob is not a cable.
    let blob = |x: f64, y: f64| if x * x + y * y < 0.3 * 0.3 { 40.0 } else { 170.0 };
    let floor = Isometry3::from_parts(Translation3::new(0.0, 0.0, HEIGHT), UnitQuaternion::identity());
    let img = render(&camera, &floor, &blob, 170.0, &Look { subsamples: 4, blur: 0.8, noise: 2.0, seed: 3 });
    let e = estimate(&camera, &img, HEIGHT, &CableOptions::default());
    assert!(!e.found, "{:?}", e.angle_rad);
    assert!(e.warnings.iter().any(|w| w.contains("not elongated")), "{:?}", e.warnings);
    let e = estimate(&camera, &img, -1.0, &CableOptions::default());
    assert!(!e.found);
}
