//! rigcal's side of `bench/handeye_synth.sh`: every trial folder that `examples/handeye_synth` wrote (and
//! `bench/handeye_vs_opencv.py` completed with the corner trials' solvePnP poses) solved by `rigcal::pipeline::
//! handeye::run` with each method, the result written as `rigcal_<method>.json` (`{"x": {"R", "t"}}`) beside the
//! trial for the Python script to score.
//!
//! - `DIR/<setup>/trial_<t>/`: robot poses and measured board poses (`--target-poses`), every method.
//! - `DIR/<setup>/trial_<t>/corners/`: the same robot poses with the corners (`--corners`, the true camera):
//!   `rigcal_ml.json` is the corner-based maximum likelihood; `rigcal_<method>_poses.json` the pose-only methods on
//!   the solvePnP poses of `corners/target_poses.csv` (when the Python script has written it).
//!
//! - `rigcal_oracle.json` in each poses trial: maximum likelihood on the poses with the true noise levels, started
//!   at the true `X` and `Z` (not a method: the reference an efficient estimator reaches on the trial).
//!
//! usage: cargo run --release --example handeye_solve -- DIR

use std::path::{Path, PathBuf};

use rigcal::board::{Board, BoardSize};
use rigcal::calib::handeye::poses::{refine_poses, PoseNoise};
use rigcal::calib::handeye::{Method, Setup};
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
use rigcal::camera::{Camera, ModelKind};
use rigcal::pipeline::handeye::{run, HandEyePlan, HandEyeSource};
use rigcal::transform::Transform;

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn write_x(path: &Path, x: &rigcal::pipeline::rig::ReportPose) {
    write_x_with(path, x, serde_json::Value::Null);
}

/// `{"x": {R, t}, "certificate": ...}`.
fn write_x_with(path: &Path, x: &rigcal::pipeline::rig::ReportPose, certificate: serde_json::Value) {
    let v = serde_json::json!({"x": {"R": x.r, "t": x.t}, "certificate": certificate});
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn plan(setup: Setup, dir: &Path, source: HandEyeSource, method: Method) -> HandEyePlan {
    HandEyePlan {
        setup,
        mount: None,
        robot_poses: dir.join("robot_poses.txt"),
        source,
        calibration: None,
        camera: None,
        board: None,
        method,
        invert_poses: false,
        intrinsics: false,
        robot_noise: None,
    }
}

/// Solves one trial with one plan and writes the camera transform.
fn solve(p: &HandEyePlan, out: &Path) {
    match run(p) {
        Ok(o) => {
            let r = &o.report;
            let x = r.gripper_from_cam.as_ref().or(r.base_from_cam.as_ref()).expect("a camera transform");
            write_x_with(out, x, serde_json::to_value(&r.certificate).unwrap());
        }
        Err(e) => eprintln!("{}: {e}", out.display()),
    }
}

/// A calibration file with the trial's true camera.
fn camera_file(dir: &Path, tmp: &Path) -> PathBuf {
    let c = json(&dir.join("camera.json"));
    let model = ModelKind::from_name(c["model"].as_str().unwrap()).unwrap();
    let params: Vec<f64> = c["params"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let cam =
        Camera::new(model, params, c["width"].as_u64().unwrap() as u32, c["height"].as_u64().unwrap() as u32).unwrap();
    let file = CalibrationFile::new(vec![CameraEntry::new("cam0", &cam, None, None)], Provenance::now(None, 0, 0, 0.0));
    let path = tmp.join("camera.yaml");
    file.save(&path).unwrap();
    path
}

/// A transform `{R (rows), t}` of a JSON value.
fn transform(v: &serde_json::Value) -> Transform {
    let r = &v["R"];
    let rot = nalgebra::Matrix3::from_fn(|i, j| r[i][j].as_f64().unwrap());
    let t = nalgebra::Vector3::from_fn(|i, _| v["t"][i].as_f64().unwrap());
    Transform::new(rot, t)
}

/// The oracle of a poses trial (see the module documentation).
fn oracle(setup: Setup, t: &Path) {
    let truth = json(&t.join("truth.json"));
    let (x, z) = (transform(&truth["x"]), transform(&truth["z"]));
    let robot = rigcal::pipeline::robot_poses::read_poses(&t.join("robot_poses.txt")).unwrap();
    let cams = rigcal::pipeline::robot_poses::read_target_poses(&t.join("target_poses.csv")).unwrap();
    let motions: Vec<Transform> = robot.iter().map(|g| setup.motion(&g.pose)).collect();
    let cams: Vec<Transform> = cams.iter().map(|c| c.pose).collect();
    let noise = PoseNoise {
        rotation_rad: truth["rot_noise_deg"].as_f64().unwrap().to_radians(),
        translation_m: truth["trans_noise_m"].as_f64().unwrap(),
    };
    let fit = refine_poses(&motions, &cams, &x, &z, Some(noise), false).unwrap();
    write_x(&t.join("rigcal_oracle.json"), &rigcal::pipeline::rig::ReportPose::from(&fit.x.to_isometry()));
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).expect("usage: handeye_solve DIR"));
    let methods = ["ml", "tsai", "park", "daniilidis", "andreff", "shah"]
        .into_iter()
        .chain(rigcal::calib::handeye::estimate::CERTIFIED_AVAILABLE.then_some("certified"));
    let methods: Vec<&str> = methods.collect();
    let tmp = std::env::temp_dir().join(format!("rigcal-handeye-solve-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for (setup_name, setup) in [("eye-in-hand", Setup::EyeInHand), ("eye-to-hand", Setup::EyeToHand)] {
        let mut trials: Vec<PathBuf> = std::fs::read_dir(dir.join(setup_name))
            .map(|r| r.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect())
            .unwrap_or_default();
        trials.sort();
        for t in &trials {
            oracle(setup, t);
            for m in &methods {
                let method = Method::parse(m).unwrap();
                let p = plan(setup, t, HandEyeSource::TargetPoses(t.join("target_poses.csv")), method);
                solve(&p, &t.join(format!("rigcal_{m}.json")));
            }
            let c = t.join("corners");
            if !c.is_dir() {
                continue;
            }
            let b = json(&c.join("board.json"));
            let size = BoardSize { cols: b["cols"].as_u64().unwrap() as u32, rows: b["rows"].as_u64().unwrap() as u32 };
            let board = Board::new(size, b["square"].as_f64().unwrap()).unwrap();
            let mut p = plan(setup, &c, HandEyeSource::Corners(c.join("corners.csv")), Method::Ml);
            p.calibration = Some(camera_file(&c, &tmp));
            p.board = Some(board);
            solve(&p, &c.join("rigcal_ml.json"));
            if c.join("target_poses.csv").exists() {
                for m in &methods {
                    let method = Method::parse(m).unwrap();
                    let p = plan(setup, &c, HandEyeSource::TargetPoses(c.join("target_poses.csv")), method);
                    solve(&p, &c.join(format!("rigcal_{m}_poses.json")));
                }
            }
        }
        eprintln!("{setup_name}: {} trials solved", trials.len());
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
