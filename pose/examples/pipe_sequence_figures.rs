//! Seed 002's pipe tracked over approach sequences (issue 14, item 3): 300 frames at 10 Hz from 3 m to 0.8 m,
//! across the pipe and along its axis, the ends hidden by the arm in 20 % and in 80 % of the frames, 5 % of
//! the contour lines corrupted; by day and by night.
//!
//! `cargo run --release -p rigcal-pose --example pipe_sequence_figures [frames] [day|night|both] [cv]`

use rigcal_pose::pipe_scene::{approach, run_sequence, Lighting};

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(300);
    let lightings = match std::env::args().nth(2).as_deref() {
        Some("day") => vec![Lighting::Day],
        Some("night") => vec![Lighting::Night],
        _ => vec![Lighting::Day, Lighting::Night],
    };
    // The vehicle's motion (the paper's prediction) always; `cv` adds the constant-velocity prediction of the
    // command line (no motion input).
    let motions: Vec<bool> =
        if std::env::args().nth(3).as_deref() == Some("cv") { vec![true, false] } else { vec![true] };
    for lighting in lightings {
        for along in [false, true] {
            for hidden in [0.2, 0.8] {
                for use_motion in motions.iter().copied() {
                    let seq = approach(frames, along, hidden, 7);
                    let s = run_sequence(&seq, lighting, 0.05, use_motion, 3).expect("rig");
                    let mut axis: Vec<f64> = s.errors.iter().map(|e| e.0).collect();
                    let mut centre: Vec<f64> = s.errors.iter().map(|e| e.1).collect();
                    axis.sort_by(f64::total_cmp);
                    centre.sort_by(f64::total_cmp);
                    let p = |v: &[f64], q: f64| {
                        v.get(((v.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(f64::NAN)
                    };
                    println!(
                        "{lighting:?}, {}, ends hidden {:.0} %, {}: lock at frame {:?}, {} frames without a pose after it; \
                         within 2.25 deg and 7.5 cm: {:.1} %; axis median {:.2} p95 {:.2} deg, centre median {:.1} p95 {:.1} cm; \
                         largest jump {:.3} m (frame {}), {:.2} deg; axis-only frames {}, hidden ends not said {}; {} lines corrupted; {:.1} ms per pair",
                        if along { "along the axis" } else { "across" },
                        hidden * 100.0,
                        if use_motion { "vehicle motion" } else { "constant velocity" },
                        s.locked_at,
                        s.missing_after_lock,
                        100.0 * s.within(2.25, 0.075),
                        p(&axis, 0.5),
                        p(&axis, 0.95),
                        100.0 * p(&centre, 0.5),
                        100.0 * p(&centre, 0.95),
                        s.max_jump.0,
                        s.max_jump_at,
                        s.max_jump.1,
                        s.axis_only,
                        s.hidden_not_axis_only,
                        s.corrupted,
                        s.median_ms
                    );
                }
            }
        }
    }
}
