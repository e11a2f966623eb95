//! Prints the mono and rig solvers' results on seeded synthetic corners at full precision, so that a change to the
//! solvers can be compared with the previous version by `diff` (a refactor must leave them equal to rounding).
//!
//! `cargo run --release --example solver_fingerprint > out.txt`

use nalgebra::{Point3, Vector2};
use rigcal::board::Board;
use rigcal::calib::rig::{calibrate_rig, RigCameraInput, RigOptions, RigView};
use rigcal::calib::{calibrate, CalibOptions, CalibView, Loss};
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::{generate_poses, project_corners, rng::Rng, simple_rig};

fn views(cam: &Camera, board: &Board, n: usize, seed: u64, noise: f64) -> Vec<CalibView> {
    let poses = generate_poses(cam, board, n, 50.0, seed).expect("poses");
    let mut rng = Rng::new(seed ^ 0x5eed);
    poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let object = board.corners();
            let image = object
                .iter()
                .map(|x| {
                    cam.project(&(pose * Point3::from(*x)).coords).expect("projects")
                        + Vector2::new(rng.normal(), rng.normal()) * noise
                })
                .collect();
            CalibView { name: format!("view{i:02}"), object, image }
        })
        .collect()
}

fn main() {
    let board = Board { cols: 10, rows: 10, square: 0.03 };
    let cams = [
        (ModelKind::PinholeK1k2, vec![832.5, 832.53, 303.96, 206.59, -0.228, 0.19]),
        (ModelKind::PinholeRadtan5, vec![536.07, 536.01, 342.37, 235.53, -0.2651, -0.0466, 0.00183, -0.00031, 0.2522]),
        (ModelKind::PinholeK1k2Skew, vec![832.5, 832.53, 303.96, 206.59, 0.2045, -0.228, 0.19]),
        (ModelKind::KannalaBrandt, vec![380.0, 381.0, 320.0, 240.0, 0.01, -0.02, 0.003, -0.001]),
    ];
    for (model, params) in cams {
        let cam = Camera::new(model, params, 640, 480).expect("camera");
        for loss in [Loss::Squared, Loss::Huber(1.0)] {
            let mut v = views(&cam, &board, 15, 3, 0.2);
            // One gross corner and one shifted view, to exercise the outlier logic.
            v[2].image[7] += Vector2::new(6.0, -4.0);
            for p in &mut v[5].image {
                *p += Vector2::new(9.0, 0.0);
            }
            let mut opts = CalibOptions::new(model, 640, 480);
            opts.loss = loss;
            match calibrate(&v, &opts) {
                Ok(cal) => {
                    println!(
                        "{} {:?}: rms {:.12e} sigma {:.12e} iters {} rounds {}",
                        model.name(),
                        loss,
                        cal.rms_px,
                        cal.sigma_px,
                        cal.solver.iterations,
                        cal.solver.rounds
                    );
                    println!("  params {:?}", cal.camera.params);
                    println!("  std {:?}", cal.std);
                    for r in &cal.views {
                        println!(
                            "  {} used {} outlier {} rms {:?} corners {:?} pose_t {:?}",
                            r.name,
                            r.used,
                            r.outlier,
                            r.rms_px,
                            r.outlier_corners,
                            r.cam_from_board.map(|p| p.translation.vector)
                        );
                    }
                    println!("  warnings {:?}", cal.warnings);
                }
                Err(e) => println!("{} {:?}: error {e}", model.name(), loss),
            }
        }
    }
    // A 3-camera rig with noise.
    let rig = simple_rig(3, 0.08, 4.0).expect("rig");
    let cams: Vec<Camera> = (0..3)
        .map(|i| {
            let d = i as f64;
            Camera::new(
                ModelKind::PinholeRadtan5,
                vec![520.0 + 3.0 * d, 519.0 + 3.0 * d, 318.6 + d, 241.3 - d, -0.28, 0.09, 0.0008, -0.0005, 0.0],
                640,
                480,
            )
            .expect("camera")
        })
        .collect();
    let poses = generate_poses(&cams[0], &board, 14, 45.0, 11).expect("poses");
    let mut rng = Rng::new(99);
    let inputs: Vec<RigCameraInput> = cams
        .iter()
        .zip(&rig)
        .enumerate()
        .map(|(ci, (cam, cam_from_rig))| {
            let mut views = Vec::new();
            for (f, rig_from_board) in poses.iter().enumerate() {
                let corners = project_corners(cam, &board, &(cam_from_rig * rig_from_board));
                if !corners.iter().all(|c| c.is_some_and(|p| cam.contains(&p))) {
                    continue;
                }
                let mut image: Vec<Vector2<f64>> =
                    corners.iter().flatten().map(|p| p + Vector2::new(rng.normal(), rng.normal()) * 0.15).collect();
                if ci == 1 && f == 4 {
                    for p in &mut image {
                        *p += Vector2::new(3.0, 1.0);
                    }
                }
                views.push(RigView {
                    frame: format!("{f:03}"),
                    view: CalibView { name: format!("c{ci}f{f}"), object: board.corners(), image },
                });
            }
            RigCameraInput {
                name: format!("cam{ci}"),
                options: CalibOptions::new(ModelKind::PinholeRadtan5, 640, 480),
                views,
            }
        })
        .collect();
    match calibrate_rig(&inputs, &RigOptions::default()) {
        Ok(r) => {
            println!(
                "rig: rms {:.12e} sigma {:.12e} iters {} initial {:.12e} {}",
                r.rms_px, r.sigma_px, r.iterations, r.initial_rms_px, r.reason
            );
            for c in &r.cameras {
                println!("  {} params {:?}", c.name, c.camera.params);
                println!("  {} std {:?}", c.name, c.std);
                println!(
                    "  {} t {:?} rot {:?} std {:?}",
                    c.name,
                    c.cam_from_rig.translation.vector,
                    c.cam_from_rig.rotation.scaled_axis(),
                    c.cam_from_rig_std
                );
            }
            for v in &r.inconsistent_views {
                println!("  inconsistent {:?}", v);
            }
            println!("  warnings {:?}", r.warnings);
        }
        Err(e) => println!("rig: error {e}"),
    }
}
