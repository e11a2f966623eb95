//! Seed 000's cable tracking on renders (issue 14, item 1; `docs/pose.md`): a 30 mm dark cable 5 m below the
//! camera at angles -80 to 80 degrees and offsets up to 1.5 m, through the 180-degree fisheye and a pinhole
//! camera; the mean errors and the time per frame (decoding excluded).
//!
//! `cargo run --release -p rigcal-pose --example cable_figures`

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};
use rigcal::camera::{Camera, ModelKind};
use rigcal::rng::Rng;
use rigcal_pose::cable::{estimate, CableOptions};
use rigcal_pose::render::{render, Look};
use rigcal_pose::scene::fisheye_180;

fn main() {
    let pinhole = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![800.0, 800.0, 511.5, 383.5, -0.12, 0.05, 0.0003, -0.0002, 0.0],
        1024,
        768,
    )
    .expect("valid camera");
    for (name, camera) in [("fisheye 1024x1024", fisheye_180()), ("pinhole 1024x768", pinhole)] {
        let mut rng = Rng::new(11);
        let (mut da, mut db, mut ms, mut found) = (Vec::new(), Vec::new(), Vec::new(), 0);
        let frames = 100;
        for k in 0..frames {
            let angle = rng.uniform(-80.0, 80.0).to_radians();
            let offset = rng.uniform(-1.5, 1.5);
            let n = Vector2::new(-angle.sin(), angle.cos());
            let pattern =
                move |x: f64, y: f64| if (n.dot(&Vector2::new(x, y)) - offset).abs() < 0.015 { 40.0 } else { 170.0 };
            let floor = Isometry3::from_parts(Translation3::new(0.0, 0.0, 5.0), UnitQuaternion::identity());
            let img = render(&camera, &floor, &pattern, 170.0, &Look { subsamples: 4, blur: 0.8, noise: 2.0, seed: k });
            let e = estimate(&camera, &img, 5.0, &CableOptions::default());
            ms.push(e.ms);
            let (Some(a), Some(b)) = (e.angle_rad, e.intercept_m) else { continue };
            found += 1;
            let mut d = (a - angle).to_degrees();
            let mut bd = (b - offset).abs();
            if d.abs() > 90.0 {
                d -= 180.0 * d.signum();
                bd = (b + offset).abs();
            }
            da.push(d.abs());
            db.push(bd);
        }
        ms.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        println!(
            "{name}: found {found}/{frames}, mean angle error {:.4} deg, mean intercept error {:.3} cm, median {:.2} ms \
             per frame (max {:.2})",
            mean(&da),
            100.0 * mean(&db),
            ms[ms.len() / 2],
            ms[ms.len() - 1]
        );
    }
}
