//! `rigcal handeye` as a user runs it on the KUKA set (skipped when the data is absent), and bad pose files.

mod common;

use common::{assert_no_panic, data_dir, rigcal, text};
use rigcal::calibfile::CalibrationFile;

/// Calibrates the KUKA camera into `dir/kuka.yaml` and returns that path.
fn calibrate_kuka(set: &std::path::Path, dir: &std::path::Path) -> std::path::PathBuf {
    let cam = dir.join("kuka.yaml");
    let o = rigcal(&[
        "calibrate",
        set.to_str().unwrap(),
        "--board",
        "24x17",
        "--square",
        "0.015",
        "-o",
        cam.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    cam
}

/// `rigcal handeye` on the KUKA images, eye-in-hand, with these poses and camera, writing `out`, more flags after.
fn handeye(
    set: &std::path::Path,
    poses: &std::path::Path,
    cam: &std::path::Path,
    out: &std::path::Path,
    more: &[&str],
) -> std::process::Output {
    let mut args = vec![
        "handeye",
        set.to_str().unwrap(),
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        poses.to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--board",
        "24x17",
        "--square",
        "0.015",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(more);
    rigcal(&args)
}

#[test]
fn kuka_2_eye_in_hand_file_and_report() {
    let Some(set) = data_dir("kuka-handeye/kuka_2") else { return };
    let dir = tempfile::tempdir().unwrap();
    let cam = calibrate_kuka(&set, dir.path());
    let poses = set.join("RobotPosesVec.txt");
    let out = dir.path().join("he.yaml");
    let report = dir.path().join("he.json");
    let o = handeye(&set, &poses, &cam, &out, &["--report", report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("warning"), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["setup"], "eye-in-hand");
    assert_eq!(r["method"], "ml");
    assert!(r["base_from_board"]["R"].is_array() && r["std"]["rotation_rad"].is_array());
    assert!(r["board_std"]["translation_m"].is_array() && r["pose_noise"]["rotation_deg"].as_f64().unwrap() > 0.0);
    assert_eq!(r["input"], "images");
    // The certificate: computed with the `certified` feature, else said not to be.
    let c = &r["certificate"];
    assert!(c["computed"].is_boolean(), "{c}");
    if c["computed"] == false {
        assert!(c["note"].as_str().unwrap().contains("not computed"), "{c}");
    } else {
        assert_eq!(c["tight"], true, "{c}");
    }
    for m in ["tsai", "park", "daniilidis", "andreff", "shah"] {
        assert!(r["closed_forms"][m]["t"].is_array(), "{m}: {}", r["closed_forms"]);
    }
    let v0 = &r["views"][0];
    assert!(v0["frame"].is_string() && v0["pose_residual"]["rotation_deg"].as_f64().is_some(), "{v0}");
    let t: Vec<f64> = r["gripper_from_cam"]["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    // OpenCV's calibrateHandEye on this set: (0.0144, -0.1079, -0.0819) m.
    let d = ((t[0] - 0.0144).powi(2) + (t[1] + 0.1079).powi(2) + (t[2] + 0.0819).powi(2)).sqrt();
    assert!(d < 1e-3, "{t:?}: {d} m from OpenCV's");
    assert_eq!(r["views"].as_array().unwrap().len(), 28);
    // The file keeps the camera and resolves the camera's pose in the base through the named frames.
    let file = CalibrationFile::load(&out).unwrap();
    let name = file.cameras[0].name.clone();
    file.camera(&name).unwrap();
    let gripper_from_cam = file.transform("gripper", &name).unwrap();
    assert!((gripper_from_cam.translation.vector - nalgebra::Vector3::new(t[0], t[1], t[2])).norm() < 1e-9);
    assert!(file.transform("base", "board").is_ok());
    // The gripper moves in the base from image to image: no fixed chain joins them, and the file says so.
    let err = file.transform("base", &name).unwrap_err();
    assert!(err.to_string().contains("no chain of transforms gives base_from_"), "{err}");
    // The same poses read the other way round: both warnings say so (the inverted fit is hundreds of times better).
    let o = handeye(&set, &poses, &cam, &out, &["--invert-poses"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("better inverted") && t.contains("free board poses"), "{t}");
}

#[test]
fn pose_files_that_do_not_fit_are_named() {
    let Some(set) = data_dir("kuka-handeye/kuka_2") else { return };
    let dir = tempfile::tempdir().unwrap();
    let cam = calibrate_kuka(&set, dir.path());
    let lines: Vec<String> =
        std::fs::read_to_string(set.join("RobotPosesVec.txt")).unwrap().lines().map(str::to_string).collect();
    let run = |poses: &str| {
        let p = dir.path().join("poses.txt");
        std::fs::write(&p, poses).unwrap();
        let out = dir.path().join("he.yaml");
        let o = handeye(&set, &p, &cam, &out, &[]);
        assert_no_panic(&o);
        assert!(!out.exists(), "an output file was written: {}", text(&o));
        o
    };
    // One pose short.
    let o = run(&lines[..27].join("\n"));
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("27 robot poses for 28 images"), "{}", text(&o));
    // A matrix that is not a rotation, on line 5.
    let mut bad = lines.clone();
    let mut fields: Vec<&str> = bad[4].split_whitespace().collect();
    fields[0] = "-0.5";
    bad[4] = fields.join(" ");
    let o = run(&bad.join("\n"));
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("poses.txt") && t.contains("line 5") && t.contains("not orthonormal"), "{t}");
}
