//! Frame rate of seed 002's pipe estimator (issue 14, item 4: >= 30 stereo pairs per second at 1292x964 on one
//! core): 20 stereo pairs rendered once (day and night, 2 m, headings -60 to 60 degrees), then five rounds of the
//! estimator over all of them; the median time per pair of each round and the best round's, decoding excluded
//! (the estimator is one thread).
//!
//! `cargo run --release -p rigcal-pose --example pipe_frame_rate`

use nalgebra::Isometry3;
use rigcal::rng::Rng;
use rigcal_pose::pipe::PipeOptions;
use rigcal_pose::pipe_scene::{
    down_in_pitched_cam, level_pipe, render, seed002_rig_cameras, Lighting, PipeScene, RayTable, SEED002_LENGTH,
    SEED002_PITCH, SEED002_RADIUS,
};
use rigcal_pose::pipe_track::PipeEstimator;

fn main() {
    let rig = seed002_rig_cameras().expect("rig");
    let right_from_left = rig[1].cam_from_rig;
    let tables = [RayTable::new(&rig[0].camera), RayTable::new(&rig[1].camera)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    let mut rng = Rng::new(8);
    let pairs: Vec<_> = (0..20)
        .map(|k| {
            let pose = level_pipe(2.0, rng.uniform(-0.1, 0.1), 0.0, rng.uniform(-1.0, 1.0), SEED002_PITCH);
            let light = if k % 2 == 0 { Lighting::Day } else { Lighting::Night };
            let scene = PipeScene::seed002(pose, down, light, k);
            (render(&tables[0], &Isometry3::identity(), &scene), render(&tables[1], &right_from_left, &scene))
        })
        .collect();
    let mut rounds = vec![];
    for _ in 0..5 {
        let mut ms: Vec<f64> = pairs
            .iter()
            .map(|(l, r)| {
                let mut est =
                    PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, PipeOptions::default(), None);
                est.frame(&[l, r], &[None, None], None).ms
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        rounds.push(ms[ms.len() / 2]);
    }
    let best = rounds.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "median ms per stereo pair by round: {:?}; best {best:.2} ms: {:.0} pairs per second",
        rounds.iter().map(|r| (r * 100.0).round() / 100.0).collect::<Vec<_>>(),
        1e3 / best
    );
}
