//! Times the certified hand-eye solve (feature `certified`) on synthetic eye-in-hand sets of 20 views with 0.5
//! degree / 2 mm noise on the board poses: `cargo run --release --features certified --example
//! handeye_certified_time [-- TRIALS]` (or `--profile test`, optimised too, to reuse the test build). Measured: a
//! median of 26 ms per solve (20 views; 21-35 ms) on the shared 2-core development machine.
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rigcal::calib::handeye::certified::{solve, Weights, DEFAULT_SIGMA_ROTATION_RAD, DEFAULT_SIGMA_TRANSLATION_M};
use rigcal::rng::Rng;
use rigcal::transform::Transform;
use std::time::Instant;

fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
    Rotation3::new(axis * rng.uniform(0.0, 3.0)).into_inner()
}

fn main() {
    let trials: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20);
    let mut rng = Rng::new(1);
    let (sr, st) = (DEFAULT_SIGMA_ROTATION_RAD, DEFAULT_SIGMA_TRANSLATION_M);
    let mut times = Vec::new();
    let mut tight = 0;
    for _ in 0..trials {
        let x = Transform::new(random_rotation(&mut rng), Vector3::new(0.02, -0.1, 0.08));
        let z = Transform::new(random_rotation(&mut rng), Vector3::new(0.8, 0.1, -0.2));
        let mut motions = Vec::new();
        let mut measured = Vec::new();
        for _ in 0..20 {
            let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.uniform(-3.2, 3.2)).into_inner();
            let dir = rng.uniform(0.0, std::f64::consts::TAU);
            let axis = Unit::new_normalize(Vector3::new(dir.cos(), dir.sin(), 0.0));
            let tilt = Rotation3::from_axis_angle(&axis, rng.uniform(0.0, 40f64.to_radians())).into_inner();
            let c = Transform::new(
                tilt * roll,
                Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.6)),
            );
            motions.push(z.compose(&c.inverse()).compose(&x.inverse()));
            let w = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sr;
            let dt = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * st;
            measured.push(Transform::new(c.rot * Rotation3::new(w).into_inner(), c.t + dt));
        }
        let start = Instant::now();
        let sol = solve(&motions, &measured, Weights::default()).expect("certified solve");
        times.push(start.elapsed().as_secs_f64() * 1e3);
        tight += usize::from(sol.certificate.tight);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "certified hand-eye solve, 20 views, {trials} trials: median {:.2} ms, min {:.2} ms, max {:.2} ms; \
         {tight}/{trials} tight",
        times[times.len() / 2],
        times[0],
        times[times.len() - 1]
    );
}
