//! Flat-port projection speed and accuracy (issue 11, item 3): points in water projected through a flat port,
//! one thread, against a reference solved by bisection to machine precision.
//!
//! `cargo run --release --example housing_bench`

use std::time::Instant;

use nalgebra::{Vector2, Vector3};
use rigcal::camera::housing::{FlatPort, HousedCamera};
use rigcal::camera::{Camera, ModelKind};

/// The inside direction by bisection on the sine of its angle to the normal, to the last bit.
fn reference(port: &FlatPort, x: &Vector3<f64>) -> Vector3<f64> {
    let n = port.normal;
    let z = n.dot(x);
    let radial = x - n * z;
    let r = radial.norm();
    let tan = |s: f64| s / (1.0 - s * s).sqrt();
    let f = |u: f64| {
        port.distance * tan(u)
            + port.thickness * tan(u * port.n_inside / port.n_glass)
            + (z - port.distance - port.thickness) * tan(u * port.n_inside / port.n_water)
            - r
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let u = 0.5 * (lo + hi);
    radial / r * u + n * (1.0 - u * u).sqrt()
}

fn main() {
    // Issue 11's render camera: 1280x960, fx = fy = 640, small radtan distortion; port 8 cm away, 10 mm glass.
    let camera = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![640.0, 640.0, 639.5, 479.5, -0.05, 0.01, 0.0002, -0.0001, 0.0],
        1280,
        960,
    )
    .expect("valid camera");
    let port = FlatPort::new(Vector3::new(0.005, -0.003, 1.0), 0.08, 0.01, 1.0, 1.49, 1.333).expect("valid port");
    let cam = HousedCamera::flat(camera.clone(), port);
    // Points in water: every pixel's ray of a 64x48 grid at depths 0.3 to 5 m.
    let mut points = Vec::new();
    for j in 0..48 {
        for i in 0..64 {
            let px = Vector2::new((i as f64 + 0.5) * 20.0, (j as f64 + 0.5) * 20.0);
            if let Some(ray) = cam.unproject(&px) {
                for k in 0..8 {
                    points.push(ray.at(0.3 + 0.6 * k as f64));
                }
            }
        }
    }
    let mut worst_px: f64 = 0.0;
    for x in &points {
        let a = cam.project(x).expect("projects");
        let b = camera.project(&reference(&port, x)).expect("projects");
        worst_px = worst_px.max((a - b).norm());
    }
    let mut best = f64::INFINITY;
    let mut sink = 0.0;
    for _ in 0..5 {
        let t = Instant::now();
        for x in &points {
            sink += cam.project(x).map_or(0.0, |p| p.x);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "{} points: {:.2} million points per second on one thread (best of 5), worst difference from the bisection \
         reference {:.1e} px (checksum {sink:.1})",
        points.len(),
        points.len() as f64 / best / 1e6,
        worst_px
    );
}
