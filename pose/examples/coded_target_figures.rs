//! Seed 001's figures (issue 13, item 1) on renders of its geometry: the coded target of 0.14 m outer radius
//! (inner 0.07, code ring 0.105, dots 0.015, 10 slots) on an A3 sheet before a grey background, blur 0.7 px,
//! noise 3 grey levels, JPEG 80.
//!
//! `cargo run --profile test -p rigcal-pose --example coded_target_figures [FRAMES]` (default 100). Prints:
//! - the C920 at 1280x720 (Table 5.2), 1-3 m, any roll, tilts to 60 degrees in any direction: the standard
//!   deviations and RMS of the errors (position in the camera frame; rotation as the error rotation's vector
//!   `R_est R_true^T` in the camera frame, about x (the seed's psi), y (theta), z (phi)) against half of Table 6.1;
//! - the Raspberry Pi camera v1 at 640x480 (Table 5.3): Table 6.2's limits one at a time (z 0.6-3.5 m facing the
//!   camera; psi within 60, theta within 55 degrees at 2 m) and as a box (all three together): found, position
//!   within 5 % of the range, the estimate's time (median, worst; one thread, without rendering and decoding) and
//!   the frame rate it gives, and the time on frames without the target;
//! - noise-free renders at 2 m and 45 degrees of tilt: the refined centre's and Kim's centre's image errors;
//! - targets of three other codes: how many were given the target's identity.

use nalgebra::{Isometry3, Vector3};
use rigcal::camera::Camera;
use rigcal::rng::Rng;
use rigcal_pose::coded_target::{estimate, CodedTargetOptions};
use rigcal_pose::render::Look;
use rigcal_pose::scene::{
    c920_720p, random_coded_view, render_seed001, rpi_v1_480p, seed001_target, target_pose, Tilt,
};
use rigcal_pose::target::CodedTarget;

fn look(seed: u64) -> Look {
    Look { subsamples: 8, blur: 0.7, noise: 3.0, seed }
}

fn std(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0).max(1.0)).sqrt()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn median_max(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v.get(v.len() / 2).copied().unwrap_or(f64::NAN), v.last().copied().unwrap_or(f64::NAN))
}

/// Runs the estimator on `frames` renders of `poses`; returns (found, within 5 % of range, errors, times).
fn run(
    camera: &Camera,
    target: &CodedTarget,
    frames: usize,
    seed: u64,
    poses: &dyn Fn(&mut Rng, usize) -> Isometry3<f64>,
) -> (usize, usize, Vec<[f64; 6]>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let opts = CodedTargetOptions::default();
    let (mut found, mut within, mut errs, mut ms) = (0, 0, Vec::new(), Vec::new());
    for k in 0..frames {
        let truth = poses(&mut rng, k);
        let Ok(img) = render_seed001(camera, &truth, target, &look(seed * 10_000 + k as u64), Some(80)) else {
            continue;
        };
        let est = estimate(camera, &img, target, &opts);
        ms.push(est.ms);
        let Some(got) = est.cam_from_target else { continue };
        found += 1;
        let dt = got.translation.vector - truth.translation.vector;
        within += usize::from(dt.norm() <= 0.05 * truth.translation.vector.norm());
        let dr = (got.rotation * truth.rotation.inverse()).scaled_axis();
        errs.push([dt.x, dt.y, dt.z, dr.x.to_degrees(), dr.y.to_degrees(), dr.z.to_degrees()]);
    }
    (found, within, errs, ms)
}

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let target = seed001_target();

    // Item 1 on the C920.
    let c920 = c920_720p();
    let cone = Tilt::Cone { max: 60f64.to_radians() };
    let poses = |rng: &mut Rng, _: usize| random_coded_view(rng, &c920, &target, [1.0, 3.0], cone).unwrap();
    let (found, _, errs, mut ms) = run(&c920, &target, frames, 1, &poses);
    let half = [0.0296 / 2.0, 0.0190 / 2.0, 0.0435 / 2.0, 3.34 / 2.0, 3.82 / 2.0, 6.31 / 2.0];
    println!("C920 1280x720, 1-3 m, tilt <= 60 deg, any roll, blur 0.7, noise 3, JPEG 80: found {found}/{frames}");
    println!("| error | std | RMS | bound (half of Table 6.1) |");
    println!("|---|---|---|---|");
    for (i, name) in ["x (m)", "y (m)", "z (m)", "about x, psi (deg)", "about y, theta (deg)", "about z, phi (deg)"]
        .iter()
        .enumerate()
    {
        let col: Vec<f64> = errs.iter().map(|e| e[i]).collect();
        println!("| {name} | {:.5} | {:.5} | {:.4} |", std(&col), rms(&col), half[i]);
    }
    let (med, max) = median_max(&mut ms);
    println!("C920 time per frame: median {med:.2} ms, max {max:.2} ms\n");

    // Table 6.2 on the Raspberry Pi camera v1.
    let rpi = rpi_v1_480p();
    let one_at_a_time = |rng: &mut Rng, k: usize| {
        let (z, psi, theta) = match k % 3 {
            0 => (rng.uniform(0.6, 3.5), 0.0, 0.0),
            1 => (2.0, rng.uniform(-60f64, 60.0).to_radians(), 0.0),
            _ => (2.0, 0.0, rng.uniform(-55f64, 55.0).to_radians()),
        };
        let view = random_coded_view(rng, &rpi, &target, [z, z], Tilt::Box { psi: 0.0, theta: 0.0 }).unwrap();
        target_pose(psi, theta, rng.uniform(0.0, std::f64::consts::TAU), view.translation.vector)
    };
    let boxed = Tilt::Box { psi: 60f64.to_radians(), theta: 55f64.to_radians() };
    let in_box = |rng: &mut Rng, _: usize| random_coded_view(rng, &rpi, &target, [0.6, 3.5], boxed).unwrap();
    // Frames without the target: the sheet turned away (the target behind the camera).
    let away = |_: &mut Rng, _: usize| target_pose(0.0, 0.0, 0.0, Vector3::new(0.0, 0.0, -2.0));
    println!("Raspberry Pi camera v1 640x480, Table 6.2 (blur 0.7, noise 3, JPEG 80):");
    println!("| set | found | within 5 % of range | ms median | ms max | frames/s (median) |");
    println!("|---|---|---|---|---|---|");
    for (name, f, seed) in [
        ("limits one at a time", &one_at_a_time as &dyn Fn(&mut Rng, usize) -> Isometry3<f64>, 2u64),
        ("the box", &in_box, 3),
        ("no target", &away, 4),
    ] {
        let (found, within, _, mut ms) = run(&rpi, &target, frames, seed, f);
        let (med, max) = median_max(&mut ms);
        println!("| {name} | {found}/{frames} | {within}/{frames} | {med:.2} | {max:.2} | {:.0} |", 1000.0 / med);
    }
    println!();

    // The centre, noise-free.
    let (mut refined, mut kim) = (Vec::new(), Vec::new());
    let mut rng = Rng::new(5);
    for k in 0..frames.min(30) {
        let dir = rng.uniform(0.0, std::f64::consts::TAU);
        let axis = nalgebra::Unit::new_normalize(Vector3::new(dir.cos(), dir.sin(), 0.0));
        let rot = nalgebra::UnitQuaternion::from_axis_angle(&axis, 45f64.to_radians())
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.uniform(0.0, std::f64::consts::TAU));
        let centre = Vector3::new(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), 2.0);
        let truth = Isometry3::from_parts(nalgebra::Translation3::from(centre), rot);
        let clean = Look { subsamples: 16, blur: 0.7, noise: 0.0, seed: k as u64 };
        let Ok(img) = render_seed001(&c920, &truth, &target, &clean, None) else { continue };
        let est = estimate(&c920, &img, &target, &CodedTargetOptions::default());
        let Some(true_px) = c920.project(&centre) else { continue };
        if let (Some(c), Some(kc)) = (est.centre_px, est.kim_centre_px) {
            refined.push((c - true_px).norm());
            kim.push((kc - true_px).norm());
        }
    }
    let (rm, rx) = median_max(&mut refined);
    let (km, kx) = median_max(&mut kim);
    println!(
        "Noise-free, 2 m, 45 deg (C920), {} frames found: refined centre error median {rm:.4} px, max {rx:.4} px; Kim's median {km:.4} px, max {kx:.4} px\n",
        refined.len()
    );

    // Other codes.
    let codes: [&[u8]; 3] =
        [&[1, 1, 0, 1, 0, 0, 1, 0, 0, 0], &[1, 0, 1, 0, 1, 0, 0, 0, 0, 0], &[0, 1, 1, 0, 1, 1, 0, 0, 1, 0]];
    let (mut claimed, mut total, mut own) = (0usize, 0usize, 0usize);
    for (i, code) in codes.iter().enumerate() {
        let other = CodedTarget { code: code.to_vec(), ..seed001_target() };
        let mut rng = Rng::new(60 + i as u64);
        for k in 0..frames / 3 {
            let truth = random_coded_view(&mut rng, &c920, &target, [1.0, 3.0], cone).unwrap();
            let Ok(img) = render_seed001(&c920, &truth, &other, &look(7000 + k as u64), Some(80)) else { continue };
            total += 1;
            claimed += usize::from(estimate(&c920, &img, &target, &CodedTargetOptions::default()).found);
            own += usize::from(estimate(&c920, &img, &other, &CodedTargetOptions::default()).found);
        }
    }
    println!("Other codes (C920, 1-3 m, tilt <= 60): {claimed}/{total} given the target's identity; {own}/{total} found with their own code");
}
