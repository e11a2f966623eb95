//! Seed 002's pipe on renders (issue 14, item 2): single stereo frames at 2 m with an end visible, by day and by
//! night; axis and centre errors against the renders' ground truth, and the time per stereo pair.
//!
//! `cargo run --release -p rigcal-pose --example pipe_figures [frames] [seed]` (`PIPE_RANGE=3` for another range than
//! 2 m, `PIPE_VERBOSE=1` for every frame, `PIPE_DUMP=Night7` to write frame 7 by night to `/tmp/pipe_l.png` and
//! `/tmp/pipe_r.png`)

use nalgebra::Vector3;
use rigcal::rng::Rng;
use rigcal_pose::pipe::{axis_angle, PipeOptions};
use rigcal_pose::pipe_scene::{
    down_in_pitched_cam, level_pipe, render, seed002_rig_cameras, Lighting, PipeScene, RayTable, SEED002_LENGTH,
    SEED002_PITCH, SEED002_RADIUS,
};
use rigcal_pose::pipe_track::PipeEstimator;

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(40);
    let rig = seed002_rig_cameras().expect("rig");
    let right_from_left = rig[1].cam_from_rig;
    let tables = [RayTable::new(&rig[0].camera), RayTable::new(&rig[1].camera)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    for lighting in [Lighting::Day, Lighting::Night] {
        let mut rng = Rng::new(std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(5));
        let (mut axis, mut centre, mut ms, mut found, mut with_centre) = (vec![], vec![], vec![], 0, 0);
        for k in 0..frames {
            let yaw = rng.uniform(-60f64, 60.0).to_radians();
            let az = rng.uniform(-8f64, 8.0).to_radians();
            let el = rng.uniform(-5f64, 5.0).to_radians();
            let range: f64 = std::env::var("PIPE_RANGE").ok().and_then(|v| v.parse().ok()).unwrap_or(2.0);
            let pose = level_pipe(range, az, el, yaw, SEED002_PITCH);
            let scene = PipeScene::seed002(pose, down, lighting, k as u64);
            let l = render(&tables[0], &nalgebra::Isometry3::identity(), &scene);
            let r = render(&tables[1], &right_from_left, &scene);
            if std::env::var("PIPE_DUMP").is_ok_and(|v| v == format!("{lighting:?}{k}")) {
                rigcal::imageio::save_rgb_png(std::path::Path::new("/tmp/pipe_l.png"), &l).expect("save");
                rigcal::imageio::save_rgb_png(std::path::Path::new("/tmp/pipe_r.png"), &r).expect("save");
            }
            let mut est =
                PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, PipeOptions::default(), None);
            let f = est.frame(&[&l, &r], &[None, None], None);
            ms.push(f.ms);
            let Some(p) = f.cam_from_pipe else {
                eprintln!("{lighting:?} frame {k}: not found {:?}", f.warnings);
                continue;
            };
            found += 1;
            let a = axis_angle(&(p.rotation * Vector3::y()), &(pose.rotation * Vector3::y())).to_degrees();
            axis.push(a);
            if !f.axis_only {
                with_centre += 1;
                let c = (p.translation.vector - pose.translation.vector).norm();
                centre.push(c);
                let e = p.translation.vector - pose.translation.vector;
                let y = pose.rotation * Vector3::y();
                if std::env::var("PIPE_VERBOSE").is_ok() || c > 0.05 || a > 1.5 {
                    eprintln!(
                        "{lighting:?} frame {k}: axis {a:.2} deg centre {:.1} cm (along {:.1}, across {:.1}) {:?}",
                        c * 100.0,
                        100.0 * e.dot(&y),
                        100.0 * (e - y * e.dot(&y)).norm(),
                        f.warnings
                    );
                }
            }
        }
        let q = |v: &mut Vec<f64>, p: f64| {
            v.sort_by(f64::total_cmp);
            if v.is_empty() {
                f64::NAN
            } else {
                v[((v.len() - 1) as f64 * p).round() as usize]
            }
        };
        println!(
            "{lighting:?}: found {found}/{frames} ({with_centre} with a centre); axis error median {:.3} p95 {:.3} deg; centre error median {:.2} p95 {:.2} cm; median {:.1} ms per pair",
            q(&mut axis, 0.5), q(&mut axis, 0.95), 100.0 * q(&mut centre, 0.5), 100.0 * q(&mut centre, 0.95), q(&mut ms, 0.5)
        );
    }
}
