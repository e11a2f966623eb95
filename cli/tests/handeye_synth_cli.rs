//! `rigcal handeye` on synthetic sets written to files as users hold them: robot poses and board poses as CSV
//! (`--target-poses`), corners (`--corners`), a known mount (`--setup known-mount --mount`), poses written the
//! other way round, motions that cannot determine the answer.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_no_panic, rigcal, text};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance, TransformEntry};
use rigcal::synth::handeye::{generate, generate_with_corners, HandEyeCornerConfig, HandEyeSynthConfig, SynthSetup};
use rigcal::transform::{rotation_log, Transform};

/// `frame_id,tx,ty,tz,qx,qy,qz,qw` lines of the poses, frames `view_NN`.
fn pose_csv(path: &Path, poses: &[Transform]) {
    let mut s = String::from("frame_id,tx,ty,tz,qx,qy,qz,qw\n");
    for (k, p) in poses.iter().enumerate() {
        let q = UnitQuaternion::from_matrix(&p.rot);
        s += &format!("view_{k:02},{},{},{},{},{},{},{}\n", p.t.x, p.t.y, p.t.z, q.i, q.j, q.k, q.w);
    }
    std::fs::write(path, s).unwrap();
}

fn errors(a: &Transform, b: &Transform) -> (f64, f64) {
    (rotation_log(&(a.rot * b.rot.transpose())).norm(), (a.t - b.t).norm())
}

fn from_iso(iso: &nalgebra::Isometry3<f64>) -> Transform {
    Transform::from_isometry(iso)
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

struct Files {
    _dir: tempfile::TempDir,
    robot: PathBuf,
    target: PathBuf,
    out: PathBuf,
    json: PathBuf,
}

fn files(robot: &[Transform], cams: &[Transform]) -> Files {
    let dir = tempfile::tempdir().unwrap();
    let (r, t) = (dir.path().join("robot.csv"), dir.path().join("target.csv"));
    pose_csv(&r, robot);
    pose_csv(&t, cams);
    let (out, json) = (dir.path().join("out.yaml"), dir.path().join("he.json"));
    Files { _dir: dir, robot: r, target: t, out, json }
}

fn run_poses(f: &Files, setup: &str, more: &[&str]) -> std::process::Output {
    let mut args = vec![
        "handeye",
        "--setup",
        setup,
        "--robot-poses",
        f.robot.to_str().unwrap(),
        "--target-poses",
        f.target.to_str().unwrap(),
        "-o",
        f.out.to_str().unwrap(),
        "--report",
        f.json.to_str().unwrap(),
    ];
    args.extend_from_slice(more);
    let o = rigcal(&args);
    assert_no_panic(&o);
    o
}

#[test]
fn exact_target_poses_give_the_exact_answer_with_every_method_in_both_setups() {
    for (setup, name) in [(SynthSetup::EyeInHand, "eye-in-hand"), (SynthSetup::EyeToHand, "eye-to-hand")] {
        let mut cfg = HandEyeSynthConfig::new(setup, 11);
        cfg.rot_noise_deg = 0.0;
        cfg.trans_noise_m = 0.0;
        let set = generate(&cfg).unwrap();
        let f = files(&set.base_from_gripper, &set.cam_from_board);
        for method in ["ml", "tsai", "park", "daniilidis", "andreff", "shah"] {
            let o = run_poses(&f, name, &["--method", method]);
            assert!(o.status.success(), "{name} {method}: {}", text(&o));
            let r = report(&f.json);
            assert_eq!(r["input"], "target-poses");
            assert!(r["rms_px"].is_null());
            // A file of transforms alone (no --calib), resolved through the named frames.
            let file = CalibrationFile::load(&f.out).unwrap();
            assert!(file.cameras.is_empty());
            let x = match setup {
                SynthSetup::EyeInHand => from_iso(&file.transform("gripper", "cam0").unwrap()),
                SynthSetup::EyeToHand => from_iso(&file.transform("base", "cam0").unwrap()),
            };
            let (dr, dt) = errors(&x, &set.x);
            assert!(dr < 1e-9 && dt < 1e-9, "{name} {method}: {dr:e} rad {dt:e} m");
            assert!(r["warnings"].as_array().unwrap().is_empty(), "{name} {method}: {}", r["warnings"]);
        }
        // The certified solve: exact with the `certified` feature, else refused saying so.
        let o = run_poses(&f, name, &["--method", "certified"]);
        if o.status.success() {
            let r = report(&f.json);
            assert_eq!(r["certificate"]["tight"], true, "{}", r["certificate"]);
            let t: Vec<f64> = r[if setup == SynthSetup::EyeInHand { "gripper_from_cam" } else { "base_from_cam" }]["t"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert!((Vector3::new(t[0], t[1], t[2]) - set.x.t).norm() < 1e-9, "{name}: {t:?}");
        } else {
            assert_eq!(o.status.code(), Some(2));
            assert!(text(&o).contains("`certified` feature"), "{}", text(&o));
        }
    }
}

#[test]
fn poses_written_the_other_way_round_are_named() {
    let set = generate(&HandEyeSynthConfig::new(SynthSetup::EyeInHand, 12)).unwrap();
    let inverted: Vec<Transform> = set.base_from_gripper.iter().map(Transform::inverse).collect();
    let f = files(&inverted, &set.cam_from_board);
    let o = run_poses(&f, "eye-in-hand", &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("better inverted"), "{}", text(&o));
    // With --invert-poses: the answer, and no warning.
    let o = run_poses(&f, "eye-in-hand", &["--invert-poses"]);
    assert!(o.status.success() && !text(&o).contains("warning"), "{}", text(&o));
    let r = report(&f.json);
    let t: Vec<f64> = r["gripper_from_cam"]["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((Vector3::new(t[0], t[1], t[2]) - set.x.t).norm() < 5e-3, "{t:?} vs {:?}", set.x.t);
}

#[test]
fn motions_that_cannot_determine_the_answer_are_refused() {
    let set = generate(&HandEyeSynthConfig::new(SynthSetup::EyeInHand, 13)).unwrap();
    // Pure translations of the gripper: every pose with the first one's rotation.
    let r0 = set.base_from_gripper[0].rot;
    let robot: Vec<Transform> = set.base_from_gripper.iter().map(|g| Transform::new(r0, g.t)).collect();
    let cams: Vec<Transform> = robot.iter().map(|g| set.x.inverse().compose(&g.inverse()).compose(&set.z)).collect();
    let f = files(&robot, &cams);
    let o = run_poses(&f, "eye-in-hand", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("pure translations") && text(&o).contains("not determined"), "{}", text(&o));
    assert!(!f.out.exists() && !f.json.exists());
    // One rotation axis: the gripper turns about its own z only.
    let robot: Vec<Transform> = (0..10)
        .map(|k| {
            let rot = r0 * Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3 * k as f64).into_inner();
            Transform::new(rot, set.base_from_gripper[k].t)
        })
        .collect();
    let cams: Vec<Transform> = robot.iter().map(|g| set.x.inverse().compose(&g.inverse()).compose(&set.z)).collect();
    let f = files(&robot, &cams);
    let o = run_poses(&f, "eye-in-hand", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("one axis"), "{}", text(&o));
    // A board pose missing for a robot pose's frame.
    let set = generate(&HandEyeSynthConfig::new(SynthSetup::EyeInHand, 14)).unwrap();
    let f = files(&set.base_from_gripper, &set.cam_from_board[..19]);
    let o = run_poses(&f, "eye-in-hand", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("view_19") && text(&o).contains("robot.csv"), "{}", text(&o));
}

#[test]
fn a_known_mount_gives_the_camera_in_the_base_and_checks_the_mount() {
    let set = generate(&HandEyeSynthConfig::new(SynthSetup::EyeToHand, 15)).unwrap();
    let f = files(&set.base_from_gripper, &set.cam_from_board);
    // The mount (gripper_from_board) as a one-line 4x4.
    let mount = f.robot.with_file_name("mount.txt");
    let (r, t) = (set.z.rot, set.z.t);
    let line: Vec<String> = (0..3)
        .flat_map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]])
        .chain([0.0, 0.0, 0.0, 1.0])
        .map(|v| v.to_string())
        .collect();
    std::fs::write(&mount, line.join(" ")).unwrap();
    let o = run_poses(&f, "known-mount", &["--mount", mount.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let rep = report(&f.json);
    assert_eq!(rep["setup"], "known-mount");
    assert_eq!(rep["start"], "mount");
    let file = CalibrationFile::load(&f.out).unwrap();
    let x = from_iso(&file.transform("base", "cam0").unwrap());
    let (dr, dt) = errors(&x, &set.x);
    // 20 views of 0.5 degree / 2 mm board poses, the mount exact: well under a tenth of a degree and 2 mm.
    assert!(dr.to_degrees() < 0.15 && dt < 2e-3, "{} deg {dt} m", dr.to_degrees());
    // The mount against a free estimate from the same data: near, with the free estimate's noise.
    let m = &rep["mount_check"];
    assert!(m["rotation_deg"].as_f64().unwrap() < 0.5 && m["translation_mm"].as_f64().unwrap() < 5.0, "{m}");
    // The mount from the calibration file's frames (seed 002's joint6_from_board), no --mount.
    let calib = f.robot.with_file_name("cam.yaml");
    let mut file = CalibrationFile::new(
        vec![CameraEntry::new("cam0", &rigcal::synth::handeye::default_camera(), None, None)],
        Provenance::now(None, 0, 0, 0.0),
    );
    file.transforms.push(TransformEntry::new("joint6", "board", &set.z.to_isometry(), None));
    file.save(&calib).unwrap();
    let o = run_poses(&f, "known-mount", &["--calib", calib.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = CalibrationFile::load(&f.out).unwrap();
    let x2 = from_iso(&out.transform("base", "cam0").unwrap());
    assert!(errors(&x2, &x).0 < 1e-9 && errors(&x2, &x).1 < 1e-9, "{:?}", errors(&x2, &x));
    // The mount came from the file: kept as it was, not written again as gripper_from_board.
    assert!(out.transform("joint6", "board").is_ok());
    assert!(out.transforms.iter().all(|t| !(t.to == "gripper" && t.from == "board")));
    // Neither --mount nor a mount in the file: the error says what to give.
    std::fs::remove_file(&f.out).ok();
    let bare = f.robot.with_file_name("bare.yaml");
    file.transforms.clear();
    file.save(&bare).unwrap();
    let o = run_poses(&f, "known-mount", &["--calib", bare.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("joint6_from_board") && text(&o).contains("--mount"), "{}", text(&o));
    // --mount belongs to known-mount only.
    let o = run_poses(&f, "eye-to-hand", &["--mount", mount.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn corners_are_used_through_the_chain() {
    let cfg = HandEyeSynthConfig::new(SynthSetup::EyeInHand, 16);
    let cs = generate_with_corners(&cfg, &HandEyeCornerConfig::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let corners = dir.path().join("corners.csv");
    let mut s = String::from("frame_id,corner_id,u,v\n");
    for (k, view) in cs.corners.iter().enumerate() {
        for (id, p) in view.iter().enumerate() {
            s += &format!("view_{k:02},{id},{},{}\n", p.x, p.y);
        }
    }
    std::fs::write(&corners, s).unwrap();
    let robot = dir.path().join("robot.csv");
    pose_csv(&robot, &cs.set.base_from_gripper);
    let calib = dir.path().join("cam.yaml");
    CalibrationFile::new(vec![CameraEntry::new("cam0", &cs.camera, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&calib)
        .unwrap();
    let (out, json) = (dir.path().join("out.yaml"), dir.path().join("he.json"));
    let board = format!("{}x{}", cs.board.cols, cs.board.rows);
    let square = cs.board.square.to_string();
    let mut args: Vec<String> = [
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        robot.to_str().unwrap(),
        "--corners",
        corners.to_str().unwrap(),
        "--calib",
        calib.to_str().unwrap(),
        "--board",
        &board,
        "--square",
        &square,
        "-o",
        out.to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
    ]
    .into_iter()
    .map(String::from)
    .collect();
    let html = dir.path().join("he.html");
    let with_html = [&args[..], &["--html".to_string(), html.to_str().unwrap().to_string()]].concat();
    let o = rigcal(&with_html.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o));
    // The HTML report: per-view RMS through the chain, the pose residuals' rotation and translation, the residual
    // vectors and the base frame from above, every one drawn in headless Chromium.
    common::assert_page_draws(&html, 5, "hand-eye page");
    let r = report(&json);
    assert_eq!(r["input"], "corners");
    let corners_per_view = cs.corners[0].len();
    assert_eq!(r["views"][0]["residuals"].as_array().unwrap().len(), corners_per_view);
    // 0.5 px of corner noise on u and on v: the chain's RMS (of the residuals' lengths) is 0.5 sqrt(2) = 0.71 px
    // less the fitted degrees of freedom, and X is within a few hundredths of a degree.
    let rms = r["rms_px"].as_f64().unwrap();
    assert!((0.65..0.72).contains(&rms), "{rms}");
    let file = CalibrationFile::load(&out).unwrap();
    let x = from_iso(&file.transform("gripper", "cam0").unwrap());
    let (dr, dt) = errors(&x, &cs.set.x);
    assert!(dr.to_degrees() < 0.05 && dt < 0.5e-3, "{} deg {dt} m", dr.to_degrees());
    file.camera("cam0").unwrap();
    // With a robot-pose noise model (these robot poses are exact: a small one changes little).
    args.extend(["--robot-noise".to_string(), "0.005,0.05".to_string()]);
    let o = rigcal(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o));
    let r = report(&json);
    assert!((r["robot_noise"]["translation_mm"].as_f64().unwrap() - 0.05).abs() < 1e-12, "{}", r["robot_noise"]);
    let x = from_iso(&CalibrationFile::load(&out).unwrap().transform("gripper", "cam0").unwrap());
    let (dr, dt) = errors(&x, &cs.set.x);
    assert!(dr.to_degrees() < 0.1 && dt < 1e-3, "{} deg {dt} m", dr.to_degrees());
    // A malformed model is refused by the parser.
    let last = args.len() - 1;
    args[last] = "0.005".into();
    let o = rigcal(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("DEG,MM"), "{}", text(&o));
}
