//! Noisy corners of a rendered rig (the renderer's ground truth plus seeded Gaussian noise), calibrated by
//! `calibrate_rig`; writes the corners, the truth and rigcal's `cam_from_rig` as JSON for
//! `bench/rig_vs_opencv.py` (OpenCV stereoCalibrate pairwise on the same corners).
//!
//! Usage: `cargo run --release --example rig_vs_opencv -- OUT.json [CAMERAS] [SEED] [NOISE_PX] [FRAMES] [SKIP]
//! [TOE_IN_DEG]`: camera `c > 0` leaves out frame `f` when `f + c` is a multiple of SKIP (default 5; 0 keeps every
//! frame); each camera is turned by TOE_IN_DEG (default 4) from the previous one.

use nalgebra::{Isometry3, Vector2};
use rigcal::board::Board;
use rigcal::calib::rig::{calibrate_rig, RigCameraInput, RigOptions, RigView};
use rigcal::calib::{CalibOptions, CalibView};
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::rng::Rng;
use rigcal::synth::{project_corners, simple_rig, RigCamera, SynthPlan, ViewSpec};
use rigcal::transform::RigidFile;

/// Baseline of the rig, metres.
const BASELINE: f64 = 0.08;
/// Toe-in of each camera relative to the previous one, degrees (default).
const TOE_IN_DEG: f64 = 4.0;
/// Every `SKIP_PERIOD`-th frame of a camera other than 0 is left out (frames seen by fewer cameras), by default.
const SKIP_PERIOD: usize = 5;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out =
        args.get(1).ok_or("usage: rig_vs_opencv OUT.json [CAMERAS] [SEED] [NOISE_PX] [FRAMES] [SKIP] [TOE_IN_DEG]")?;
    let count: usize = args.get(2).map_or(Ok(3), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(5), |s| s.parse())?;
    let noise: f64 = args.get(4).map_or(Ok(0.1), |s| s.parse())?;
    let frames_n: usize = args.get(5).map_or(Ok(14), |s| s.parse())?;
    let skip_period: usize = args.get(6).map_or(Ok(SKIP_PERIOD), |s| s.parse())?;
    let toe_in: f64 = args.get(7).map_or(Ok(TOE_IN_DEG), |s| s.parse())?;
    let mut plan = SynthPlan::default_mono();
    plan.cameras = simple_rig(count, BASELINE, toe_in)?
        .into_iter()
        .enumerate()
        .map(|(i, cam_from_rig)| {
            let d = i as f64;
            let params =
                vec![520.0 + 3.0 * d, 519.0 + 3.0 * d, 318.6 + d, 241.3 - d, -0.28, 0.09, 0.0008, -0.0005, 0.0];
            Camera::new(ModelKind::PinholeRadtan5, params, 640, 480).map(|camera| RigCamera { camera, cam_from_rig })
        })
        .collect::<Result<_, _>>()?;
    if let ViewSpec::Generated { count, .. } = &mut plan.views {
        *count = frames_n;
    }
    plan.seed = seed;
    let board: Board = plan.board;
    let frames = plan.rig_from_board()?;
    let mut rng = Rng::new(seed ^ 0x5eed);
    let mut inputs = Vec::new();
    for (ci, rc) in plan.cameras.iter().enumerate() {
        let mut views = Vec::new();
        for (f, rig_from_board) in frames.iter().enumerate() {
            let corners = project_corners(&rc.camera, &board, &(rc.cam_from_rig * rig_from_board));
            let skip = ci > 0 && skip_period > 0 && (f + ci).is_multiple_of(skip_period);
            if skip || !corners.iter().all(|c| c.is_some_and(|p| rc.camera.contains(&p))) {
                continue;
            }
            let image: Vec<Vector2<f64>> = corners
                .into_iter()
                .flatten()
                .map(|p| p + Vector2::new(noise * rng.normal(), noise * rng.normal()))
                .collect();
            views.push(RigView {
                frame: format!("frame{f:03}"),
                view: CalibView { name: format!("cam{ci}/frame{f:03}"), object: board.corners(), image },
            });
        }
        inputs.push(RigCameraInput {
            name: format!("cam{ci}"),
            options: CalibOptions::new(rc.camera.model, rc.camera.width, rc.camera.height),
            views,
        });
    }
    let cal = calibrate_rig(&inputs, &RigOptions::default())?;
    let pose = |iso: &Isometry3<f64>| serde_json::to_value(RigidFile::from(iso));
    let mut cams = Vec::new();
    for ((inp, res), rc) in inputs.iter().zip(&cal.cameras).zip(&plan.cameras) {
        let views: Vec<serde_json::Value> = inp
            .views
            .iter()
            .map(|v| serde_json::json!({"frame": v.frame, "corners": v.view.image.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()}))
            .collect();
        cams.push(serde_json::json!({
            "name": inp.name, "width": 640, "height": 480, "views": views,
            "truth_cam_from_rig": pose(&rc.cam_from_rig)?, "rigcal_cam_from_rig": pose(&res.cam_from_rig)?,
            "rigcal_cam_from_rig_std": res.cam_from_rig_std,
        }));
    }
    let doc = serde_json::json!({
        "board": {"cols": board.cols, "rows": board.rows, "square": board.square},
        "noise_px": noise, "seed": seed, "rigcal_rms_px": cal.rms_px, "cameras": cams,
    });
    std::fs::write(out, serde_json::to_string(&doc)?)?;
    Ok(())
}
