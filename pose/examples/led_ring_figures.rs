//! Seed 003's figures (issue 13, item 3) on renders of its scene: 640x480, the `equiangular` model with a
//! 60.8-degree horizontal field of view, an LED circle of 0.17 m radius, the tail LED 0.20 m behind and 0.10 m
//! below its centre, ranges 1.5 to 7.6 m, the ring's normal 30 to 65 degrees off the line of sight.
//!
//! `cargo run --profile test -p rigcal-pose --example led_ring_figures [FRAMES_PER_RANGE]` (default 100). Prints,
//! per range: frames found; frames flagged (a warning: no tail LED, the tail LED fitting no pose or both planes);
//! frames whose plane is the right one of the two (within 5 degrees), of all found; over the unflagged frames,
//! RMS errors as percentages of the range (the paper's eq. 13 and 14): along the optical axis (the paper's x),
//! across it (its y and z), the plane's tilt and the yaw as percentages of 2 pi; the estimate's time per frame
//! (median and worst, one thread, without rendering).

use nalgebra::Vector3;
use rigcal::rng::Rng;
use rigcal_pose::circle::angle_between;
use rigcal_pose::led_ring::{colour_scores, estimate, LedRingOptions};
use rigcal_pose::scene::{equiangular_seed003, random_ring_view, render_seed003, SEED003_TARGET};

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let camera = equiangular_seed003();
    let opts = LedRingOptions::default();
    let tau = std::f64::consts::TAU;
    println!("| range | found | flagged | right plane | along axis | across (x, y) | plane tilt | yaw | ms median | ms max |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for range in [1.5, 3.0, 4.5, 6.0, 7.0, 7.6] {
        let mut rng = Rng::new(3000 + (range * 10.0) as u64);
        let (mut along, mut across, mut plane, mut yaw, mut ms) = (vec![], vec![], vec![], vec![], vec![]);
        let (mut found, mut flagged, mut right) = (0usize, 0usize, 0usize);
        for k in 0..frames {
            let pose = random_ring_view(&mut rng, range, 30f64.to_radians(), 65f64.to_radians());
            let planes = render_seed003(&camera, &pose, &SEED003_TARGET, true, k as u64 + 11);
            let (cyan, red) = colour_scores(&planes);
            let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &opts);
            ms.push(est.ms);
            let Some(got) = est.cam_from_target else { continue };
            found += 1;
            let n_true: Vector3<f64> = pose.rotation * Vector3::z();
            let tilt = angle_between(&n_true, &(got.rotation * Vector3::z()));
            right += usize::from(tilt < 5f64.to_radians());
            if !est.warnings.is_empty() {
                flagged += 1;
                continue;
            }
            let dt = got.translation.vector - pose.translation.vector;
            along.push(dt.z / range);
            across.push((dt.x / range, dt.y / range));
            plane.push(tilt);
            let proj = |v: Vector3<f64>| (v - n_true * n_true.dot(&v)).normalize();
            yaw.push(angle_between(&proj(pose.rotation * Vector3::x()), &proj(got.rotation * Vector3::x())));
        }
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
        let (ax, ay): (Vec<f64>, Vec<f64>) = across.iter().copied().unzip();
        ms.sort_by(f64::total_cmp);
        println!(
            "| {range} m | {found}/{frames} | {flagged} | {right} | {:.3} % | {:.3} %, {:.3} % | {:.3} % | {:.3} % | {:.2} | {:.2} |",
            100.0 * rms(&along),
            100.0 * rms(&ax),
            100.0 * rms(&ay),
            100.0 * rms(&plane) / tau,
            100.0 * rms(&yaw) / tau,
            ms[ms.len() / 2],
            ms[ms.len() - 1],
        );
    }
}
