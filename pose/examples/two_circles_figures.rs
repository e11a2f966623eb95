//! Seed 000's figures (issue 13, item 2) on renders of its scene: a 1024x1024 180-degree equidistant fisheye
//! looking down at circles of 0.30 / 0.15 m radius, 0.80 m apart, from 3, 5 and 8 m, tilted up to 15 degrees.
//!
//! `cargo run --release -p rigcal-pose --example two_circles_figures [FRAMES_PER_CASE]` (default 100). Prints,
//! per height and tilt range: frames found, mean and RMS height error, mean spacing and its spread, median and
//! 95th-percentile normal error, the share of frames whose chosen branch is the right one, and the estimate's
//! time per frame (median and worst, one thread, without rendering).

use nalgebra::Vector3;
use rigcal::rng::Rng;
use rigcal_pose::circle::angle_between;
use rigcal_pose::scene::{fisheye_180, random_view, render_seed000, SEED000_TARGET};
use rigcal_pose::two_circles::{estimate, plane_distance, TwoCirclesOptions};

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[((s.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let camera = fisheye_180();
    let opts = TwoCirclesOptions::default();
    println!("| height | tilt | found | mean height error | RMS height error | mean spacing | spacing std | median normal error | p95 normal error | right branch | ms median | ms max |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for height in [3.0, 5.0, 8.0] {
        for (tmin, tmax) in [(0.0, 5.0), (5.0, 15.0)] {
            let mut rng = Rng::new(1000 + (height * 10.0) as u64 + tmin as u64);
            let (mut dh, mut sp, mut nd, mut ms) = (vec![], vec![], vec![], vec![]);
            let (mut found, mut right) = (0usize, 0usize);
            for k in 0..frames {
                let pose = random_view(&mut rng, height, f64::to_radians(tmin), f64::to_radians(tmax));
                let img = render_seed000(&camera, &pose, &SEED000_TARGET, k as u64 + 7);
                let est = estimate(&camera, &img, &SEED000_TARGET, &opts);
                ms.push(est.ms);
                let Some(got) = est.cam_from_target else { continue };
                found += 1;
                let n_true: Vector3<f64> = pose.rotation * Vector3::z();
                dh.push(plane_distance(&got) - height);
                sp.push(est.spacing.unwrap_or(f64::NAN));
                nd.push(angle_between(&n_true, &(got.rotation * Vector3::z())).to_degrees());
                if let Some(big) = est.big {
                    if angle_between(&big[0].normal, &n_true) < angle_between(&big[1].normal, &n_true) {
                        right += 1;
                    }
                }
            }
            let n = dh.len().max(1) as f64;
            let mean_h = dh.iter().sum::<f64>() / n;
            let rms_h = (dh.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            let mean_s = sp.iter().sum::<f64>() / n;
            let std_s = (sp.iter().map(|x| (x - mean_s).powi(2)).sum::<f64>() / n).sqrt();
            println!(
                "| {height} m | {tmin}-{tmax} deg | {found}/{frames} | {:.2} cm | {:.2} cm | {:.2} cm | {:.2} cm | {:.2} deg | {:.2} deg | {:.1} % | {:.2} | {:.2} |",
                mean_h * 100.0,
                rms_h * 100.0,
                mean_s * 100.0,
                std_s * 100.0,
                percentile(&nd, 0.5),
                percentile(&nd, 0.95),
                100.0 * right as f64 / found.max(1) as f64,
                percentile(&ms, 0.5),
                percentile(&ms, 1.0),
            );
        }
    }
}
