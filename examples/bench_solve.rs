//! Solve-time benchmark: synthetic corners of a 10x10 board through the default pinhole-radtan5 camera, for
//! the view counts given (default 13 100 500), calibrated by rigcal; the same corners are written to
//! `OUT/corners-N.json` for `bench/calib_vs_opencv.py`, which times OpenCV's calibrateCamera on them.
//!
//! `cargo run --release --example bench_solve -- [--out DIR] [--repeat R] [--noise PX] [N ...]`

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::{Point3, Vector2};
use rigcal::board::Board;
use rigcal::calib::{calibrate, CalibOptions, CalibView};
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::{generate_poses, rng::Rng};

fn main() {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("/tmp/rigcal-bench/solve");
    let mut repeat = 5usize;
    let mut noise = 0.2f64;
    let mut counts = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().expect("--out DIR")),
            "--repeat" => repeat = args.next().and_then(|v| v.parse().ok()).expect("--repeat N"),
            "--noise" => noise = args.next().and_then(|v| v.parse().ok()).expect("--noise PX"),
            n => counts.push(n.parse::<usize>().expect("a view count")),
        }
    }
    if counts.is_empty() {
        counts = vec![13, 100, 500];
    }
    std::fs::create_dir_all(&out).expect("create the output folder");
    let cam = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![520.0, 520.0, 318.6, 241.3, -0.28, 0.09, 0.0008, -0.0005, 0.0],
        640,
        480,
    )
    .expect("camera");
    let board = Board { cols: 10, rows: 10, square: 0.03 };
    for &n in &counts {
        let poses = generate_poses(&cam, &board, n, 50.0, 1).expect("poses");
        let mut rng = Rng::new(42);
        let views: Vec<CalibView> = poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let object = board.corners();
                let image = object
                    .iter()
                    .map(|x| {
                        cam.project(&(p * Point3::from(*x)).coords).expect("projects")
                            + Vector2::new(rng.normal(), rng.normal()) * noise
                    })
                    .collect();
                CalibView { name: format!("view{i}"), object, image }
            })
            .collect();
        let json = serde_json::json!({
            "width": 640, "height": 480,
            "object": board.corners().iter().map(|p| [p.x, p.y, 0.0]).collect::<Vec<_>>(),
            "views": views.iter().map(|v| v.image.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        });
        std::fs::write(out.join(format!("corners-{n}.json")), json.to_string()).expect("write corners");
        let opts = CalibOptions::new(ModelKind::PinholeRadtan5, 640, 480);
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..repeat {
            let t = Instant::now();
            let cal = calibrate(&views, &opts).expect("calibrates");
            times.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(cal);
        }

        let cal = last.expect("at least one run");
        println!(
            "{{\"tool\": \"rigcal\", \"views\": {n}, \"ms\": {:.3}, \"rms_px\": {:.5}, \"fx\": {:.4}, \"iterations\": {}, \"threads\": {}}}",
            rigcal::stats::median(&times).unwrap_or(f64::NAN),
            cal.rms_px,
            cal.camera.params[0],
            cal.solver.iterations,
            rayon::current_num_threads()
        );
    }
}
