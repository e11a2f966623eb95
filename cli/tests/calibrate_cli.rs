//! `rigcal calibrate` as a user runs it (issue 3): corner files, the report's stable fields, bad corner files
//! named with their line, an unwritable output path leaving no file, and degenerate data explained.

use std::path::Path;

mod common;
use common::{assert_no_panic, fixture, rigcal, text};

use nalgebra::{Point3, Vector2};
use rigcal::board::Board;
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::generate_poses;

fn camera() -> Camera {
    Camera::new(
        ModelKind::PinholeRadtan5,
        vec![520.0, 518.0, 318.6, 241.3, -0.28, 0.09, 0.0008, -0.0005, 0.0],
        640,
        480,
    )
    .unwrap()
}

/// Writes `n` corner files and a model file of a 9x6 board seen through `camera()` into `dir`.
fn write_corner_files(dir: &Path, n: usize) -> (Vec<String>, String) {
    let cam = camera();
    let board = Board { cols: 9, rows: 6, square: 0.03 };
    let model = dir.join("model.txt");
    let m: String = board.corners().iter().map(|p| format!("{} {}\n", p.x, p.y)).collect();
    std::fs::write(&model, m).unwrap();
    let mut files = Vec::new();
    for (i, pose) in generate_poses(&cam, &board, n, 50.0, 3).unwrap().iter().enumerate() {
        let px: Vec<Vector2<f64>> =
            board.corners().iter().map(|c| cam.project(&(pose * Point3::from(*c)).coords).unwrap()).collect();
        let f = dir.join(format!("view{i}.txt"));
        std::fs::write(&f, px.iter().map(|p| format!("{:.17} {:.17}\n", p.x, p.y)).collect::<String>()).unwrap();
        files.push(f.display().to_string());
    }
    (files, model.display().to_string())
}

#[test]
fn corner_files_calibrate_and_the_report_has_its_stable_fields() {
    let dir = tempfile::tempdir().unwrap();
    let (files, model) = write_corner_files(dir.path(), 6);
    let out = dir.path().join("camera.yaml");
    let report = dir.path().join("report.json");
    let mut args = vec!["calibrate", "--corners"];
    args.extend(files.iter().map(|s| s.as_str()));
    args.extend(["--model-points", &model, "--size", "640x480", "-o", out.to_str().unwrap()]);
    args.extend(["--report", report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert_no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("from 6/6 views") && t.contains("RMS") && t.contains("fx") && t.contains("worst views"), "{t}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r["rms_px"].as_f64().unwrap() < 1e-6);
    let cam = &r["cameras"][0];
    assert_eq!(cam["name"], "cam0");
    assert_eq!(cam["model"], "pinhole-radtan5");
    for (name, truth) in ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"].iter().zip(camera().params) {
        let v = cam["params"][name].as_f64().unwrap();
        assert!((v - truth).abs() < 1e-6 * truth.abs().max(1e-3), "{name}: {v} vs {truth}");
    }
    let views = r["views"].as_array().unwrap();
    assert_eq!(views.len(), 6);
    for v in views {
        assert!(v["file"].as_str().unwrap().ends_with(".txt"));
        assert_eq!(v["used"], true);
        assert!(v["rms_px"].as_f64().unwrap() < 1e-6);
        assert_eq!(v["residuals"].as_array().unwrap().len(), 54);
    }
    let file = rigcal::calibfile::CalibrationFile::load(&out).unwrap();
    assert_eq!(file.cameras[0].name, "cam0");
    assert_eq!(file.provenance.views_used, 6);
}

#[test]
fn bad_corner_files_name_the_file_and_line() {
    let model = fixture("calib/corners/model.txt");
    for (file, needle) in [
        ("missing_number.txt", "line 2: 5 numbers"),
        ("nan.txt", "line 2: 'NaN' is not a finite number"),
        ("not_a_number.txt", "line 2: '3x1' is not a number"),
        ("wrong_count.txt", "4 points, but the model file"),
    ] {
        let path = fixture(&format!("calib/corners/{file}"));
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("camera.yaml");
        let o = rigcal(&[
            "calibrate",
            "--corners",
            path.to_str().unwrap(),
            "--model-points",
            model.to_str().unwrap(),
            "--size",
            "640x480",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_no_panic(&o);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {t}");
        assert!(t.contains(file) && t.contains(needle), "{file}: {t}");
        assert!(!out.exists());
    }
}

#[test]
fn an_unwritable_output_gives_an_error_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let (files, model) = write_corner_files(dir.path(), 4);
    let out = dir.path().join("no_such_dir/camera.yaml");
    let mut args = vec!["calibrate", "--corners"];
    args.extend(files.iter().map(|s| s.as_str()));
    args.extend(["--model-points", &model, "--size", "640x480", "-o", out.to_str().unwrap()]);
    let o = rigcal(&args);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no_such_dir"), "{}", text(&o));
    assert!(!out.exists() && !dir.path().join("no_such_dir").exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("camera"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn two_views_are_too_few() {
    let dir = tempfile::tempdir().unwrap();
    let (files, model) = write_corner_files(dir.path(), 2);
    let out = dir.path().join("camera.yaml");
    let o = rigcal(&[
        "calibrate",
        "--corners",
        &files[0],
        &files[1],
        "--model-points",
        &model,
        "--size",
        "640x480",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("only 2 usable view(s), calibration needs at least 3"), "{}", text(&o));
    assert!(!out.exists());
}

/// `--model a,b,...` on fish_1 (15 views): every model fitted to the same views, the best named in the report and
/// written to the file, the two 90-degree models warned of (they fit clearly worse and cannot image the lens's
/// whole field). Skips without the data.
#[test]
fn several_models_are_compared_and_the_best_is_named_and_kept() {
    let Some(set) = common::data_dir("ocamcalib-fisheye/fish_1") else { return };
    let dir = tempfile::tempdir().unwrap();
    let (out, report) = (dir.path().join("cam.yaml"), dir.path().join("report.json"));
    let models = "kannala-brandt,mei,double-sphere,eucm,scaramuzza,fov,equiangular";
    let o = rigcal(&[
        "calibrate",
        set.to_str().unwrap(),
        "--board",
        "8x6",
        "--square",
        "0.0325",
        "--model",
        models,
        "-o",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let table = r["models"].as_array().unwrap();
    assert_eq!(table.iter().map(|m| m["model"].as_str().unwrap()).collect::<Vec<_>>().join(","), models);
    let best = r["best_model"].as_str().unwrap();
    let sigma = |m: &serde_json::Value| m["sigma_px"].as_f64().unwrap();
    let lowest = table.iter().map(sigma).fold(f64::INFINITY, f64::min);
    let best_row = table.iter().find(|m| m["model"] == best).unwrap();
    assert_eq!(sigma(best_row), lowest);
    assert_eq!(r["cameras"][0]["model"].as_str(), Some(best));
    let file = rigcal::calibfile::CalibrationFile::load(&out).unwrap();
    assert_eq!(file.camera("cam0").unwrap().model.name(), best);
    for m in table {
        assert_eq!(m["views_used"].as_u64(), Some(15), "{m}");
        let warned = m["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("90 degrees"));
        let ninety = matches!(m["model"].as_str(), Some("fov" | "equiangular"));
        assert_eq!(warned, ninety, "{m}");
    }
    assert!(text(&o).contains(&format!("best-fitting model: {best}")), "{}", text(&o));
}

/// Regression: a quoted pattern (`'view_00*.png'`, left to rigcal by the shell) is expanded as `rig` and
/// `validate` expand theirs, and one that matches nothing is an error naming it.
#[test]
fn a_quoted_pattern_is_expanded() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cam.yaml");
    let report = dir.path().join("report.json");
    let pattern = common::default_set("view_00*.png");
    let args = ["calibrate", pattern.to_str().unwrap(), "--board", "9x6", "--square", "0.03", "--quiet"];
    let o = rigcal(&[&args[..], &["-o", out.to_str().unwrap(), "--report", report.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["views_total"], 10, "view_000 to view_009");
    let none = common::default_set("nothing_*.png");
    let o = rigcal(&[
        "calibrate",
        none.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("nothing_*.png: no file matches"), "{}", text(&o));
}
