//! `rigcal validate` and `rigcal diff` as a user runs them: held-out renders and real images, another camera
//! flagged, a rig, the projection difference of two calibrations, bad input.

mod common;
use std::path::Path;

use common::{data_dir, default_set, rigcal, text};

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn calibrate(inputs: &[String], out: &Path, report: Option<&Path>) {
    let mut args: Vec<&str> = vec!["calibrate"];
    args.extend(inputs.iter().map(String::as_str));
    let out_s = out.to_str().unwrap();
    args.extend(["--board", "9x6", "--square", "0.03", "-o", out_s, "--quiet", "--threads", "1"]);
    let r = report.map(|r| r.to_str().unwrap().to_string());
    if let Some(r) = &r {
        args.extend(["--report", r.as_str(), "--culprits"]);
    }
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
}

/// Runs `rigcal validate FILE INPUTS... --report` and returns the report.
fn validate(file: &Path, inputs: &[String], report: &Path) -> serde_json::Value {
    let mut args: Vec<&str> = vec!["validate", file.to_str().unwrap()];
    args.extend(inputs.iter().map(String::as_str));
    args.extend(["--board", "9x6", "--square", "0.03", "--threads", "1", "--report", report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    json(report)
}

fn render(dir: &Path, name: &str, seed: &str, params: Option<&str>) -> String {
    let out = dir.join(name);
    let s = out.to_str().unwrap();
    let mut args = vec!["synth", "-o", s, "--seed", seed, "--views", "8", "--subsamples", "2", "--quiet"];
    if let Some(p) = params {
        args.extend(["--params", p]);
    }
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    s.to_string()
}

#[test]
fn held_out_renders_fit_and_a_changed_lens_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cam.yaml");
    calibrate(&[default_set("").to_str().unwrap().to_string()], &cal, None);
    let report = dir.path().join("v.json");
    // New poses of the same camera (seed 2): the held-out RMS within 10 % of the calibration's.
    let same = render(dir.path(), "same", "2", None);
    let r = validate(&cal, &[same], &report);
    let ratio = r["ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.1, "held-out / calibration RMS {ratio}");
    assert_eq!(r["verdict"], "consistent");
    assert_eq!(r["n_views"], 8);
    assert_eq!(r["n_corners"], 8 * 54);
    let v = &r["views"][0];
    assert!(v["file"].as_str().unwrap().ends_with("view_000.png"));
    assert!(v["rms_px"].as_f64().unwrap() < 0.05 && v["max_px"].as_f64().unwrap() >= v["rms_px"].as_f64().unwrap());
    assert_eq!(v["residuals"].as_array().unwrap().len(), 54);
    assert!(r["calibration_rms_px"].as_f64().unwrap() > 0.0);
    // The same poses through a lens whose k1 moved by 0.03 (a changed focus): flagged, exit status still 0.
    let changed = render(dir.path(), "changed", "2", Some("520,520,318.6,241.3,-0.25,0.09,0.0008,-0.0005,0"));
    let o = rigcal(&["validate", cal.to_str().unwrap(), &changed, "--board", "9x6", "--square", "0.03"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("do not fit this calibration"), "{}", text(&o));
    let r = validate(&cal, &[changed], &report);
    assert_eq!(r["verdict"], "inconsistent", "{}", r["ratio"]);
    assert!(r["ratio"].as_f64().unwrap() > 3.0);
}

#[test]
fn real_held_out_halves_fit_and_the_other_camera_is_flagged() {
    let Some(data) = data_dir("opencv-stereo-9x6") else { return };
    let images = |side: &str, parity: usize| -> Vec<String> {
        let mut files: Vec<String> = std::fs::read_dir(data.join("images"))
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.path().to_str().unwrap().to_string())
            .filter(|p| Path::new(p).file_name().unwrap().to_str().unwrap().starts_with(side))
            .collect();
        files.sort();
        files.into_iter().enumerate().filter(|(k, _)| parity == 2 || k % 2 == parity).map(|(_, f)| f).collect()
    };
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("v.json");
    // Calibrate on the odd left views, validate on the even ones: within 10 % (measured 1.05).
    let odd = dir.path().join("odd.yaml");
    calibrate(&images("left", 0), &odd, None);
    let r = validate(&odd, &images("left", 1), &report);
    let ratio = r["ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.1, "held-out / calibration RMS {ratio}");
    assert_eq!(r["verdict"], "consistent");
    // The same from a detection JSON of the even views.
    let det = dir.path().join("det.json");
    let mut args: Vec<String> = vec!["detect".into()];
    args.extend(images("left", 1));
    args.extend(["--board", "9x6", "--precise", "--json", det.to_str().unwrap(), "--quiet"].map(String::from));
    let o = rigcal(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o));
    let from_det = dir.path().join("vd.json");
    let args = ["validate", odd.to_str().unwrap(), "--detections", det.to_str().unwrap(), "--board", "9x6"];
    let o = rigcal(&[&args[..], &["--square", "0.03", "--report", from_det.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let d = json(&from_det);
    assert_eq!(d["n_views"], r["n_views"]);
    let (a, b) = (r["rms_px"].as_f64().unwrap(), d["rms_px"].as_f64().unwrap());
    assert!((a - b).abs() < 1e-9, "held-out RMS from images {a} px, from their detection JSON {b} px");
    // The left camera's file on the right camera's images (measured 2.39 times).
    let left = dir.path().join("left.yaml");
    let left_report = dir.path().join("left.json");
    calibrate(&images("left", 2), &left, Some(&left_report));
    let culprits = json(&left_report)["culprits"].as_array().unwrap().clone();
    assert_eq!(culprits.len(), 13);
    assert_eq!(culprits[0]["influence_rank"], 1);
    assert!(culprits.iter().all(|c| c["held_out_rms_px"].as_f64().unwrap() >= 0.9 * c["rms_px"].as_f64().unwrap()));
    let r = validate(&left, &images("right", 2), &report);
    assert_eq!(r["verdict"], "inconsistent", "ratio {}", r["ratio"]);
    assert!(r["ratio"].as_f64().unwrap() > 1.8);
    // Two calibrations of the same camera differ little where the boards were; left and right differ more.
    let even = dir.path().join("even.yaml");
    calibrate(&images("left", 1), &even, None);
    let diff = dir.path().join("d.json");
    let run_diff = |b: &Path| {
        let o = rigcal(&[
            "diff",
            left.to_str().unwrap(),
            b.to_str().unwrap(),
            "--covered",
            left_report.to_str().unwrap(),
            "--report",
            diff.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        json(&diff)
    };
    let same = run_diff(&even);
    let covered = same["covered"]["mean_px"].as_f64().unwrap();
    assert!(covered < 0.15, "halves of one camera: {covered} px over the covered area");
    assert!(same["mean_px"].as_f64().unwrap() >= covered);
    assert_eq!(same["fitted_over"], "covered");
    let right = dir.path().join("right.yaml");
    calibrate(&images("right", 2), &right, None);
    let other = run_diff(&right);
    assert!(other["covered"]["mean_px"].as_f64().unwrap() > 5.0 * covered, "{}", other["covered"]);
}

#[test]
fn a_rig_is_validated_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    // Two renders of the same rig, without blur (quicker to render).
    let render = |name: &str, seed: &str, extra: &[&str]| {
        let set = dir.path().join(name);
        let s = set.to_str().unwrap();
        let args =
            ["synth", "-o", s, "--cameras", "2", "--views", "8", "--seed", seed, "--subsamples", "2", "--blur", "0"];
        let o = rigcal(&[&args[..], extra, &["--quiet"]].concat());
        assert!(o.status.success(), "{}", text(&o));
        set
    };
    let (train, test) = (render("a", "1", &[]), render("b", "2", &[]));
    let file = dir.path().join("rig.yaml");
    let (t0, t1) = (format!("cam0={}/cam0", train.display()), format!("cam1={}/cam1", train.display()));
    let rig_report = dir.path().join("rig.json");
    let rr = rig_report.to_str().unwrap();
    let o = rigcal(&[
        "rig",
        &t0,
        &t1,
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        file.to_str().unwrap(),
        "--report",
        rr,
        "--culprits",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The rig report ranks every frame (culprits).
    let culprits = json(&rig_report)["culprits"].as_array().unwrap().clone();
    assert_eq!(culprits.len(), json(&rig_report)["frames"].as_u64().unwrap() as usize);
    assert_eq!(culprits[0]["influence_rank"], 1);
    assert!(culprits.iter().all(|c| c["held_out_rms_px"].as_f64().is_some_and(|r| r > 0.0 && r < 0.1)));
    let report = dir.path().join("v.json");
    let (c0, c1) = (format!("cam0={}/cam0", test.display()), format!("cam1={}/cam1", test.display()));
    let r = validate(&file, &[c0, c1], &report);
    assert_eq!(r["verdict"], "consistent", "{}", r["ratio"]);
    assert!((r["ratio"].as_f64().unwrap() - 1.0).abs() < 0.1, "{}", r["ratio"]);
    assert_eq!(r["cameras"].as_array().unwrap().len(), 2);
    // The cameras' images swapped: the rig's geometry does not fit them.
    let (s0, s1) = (format!("cam0={}/cam1", test.display()), format!("cam1={}/cam0", test.display()));
    let r = validate(&file, &[s0, s1], &report);
    assert_eq!(r["verdict"], "inconsistent");
    let rig_named = r["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("cam_from_rig"));
    assert!(rig_named, "{}", r["warnings"]);
    // The same frames with camera 1's lens changed (k1 -0.25 instead of -0.28): camera 1 is named.
    let changed = render("c", "2", &["--params", "520,520,318.6,241.3,-0.25,0.09,0.0008,-0.0005,0"]);
    let (c0, c1) = (format!("cam0={}/cam0", test.display()), format!("cam1={}/cam1", changed.display()));
    let r = validate(&file, &[c0, c1], &report);
    assert_eq!(r["verdict"], "inconsistent");
    let cams = &r["cameras"];
    assert!(cams[0]["alone_ratio"].as_f64().unwrap() < 1.1, "{cams}");
    assert!(cams[1]["alone_ratio"].as_f64().unwrap() > 3.0, "{cams}");
    let warned = r["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().starts_with("camera cam1"));
    assert!(warned, "{}", r["warnings"]);
    // One camera of the rig file alone, by name.
    let one = format!("{}/cam1", test.display());
    let o =
        rigcal(&["validate", file.to_str().unwrap(), &one, "--camera", "cam1", "--board", "9x6", "--square", "0.03"]);
    assert!(o.status.success() && text(&o).contains("consistent"), "{}", text(&o));
    // Without a name the file's two cameras are named in the error.
    let o = rigcal(&["validate", file.to_str().unwrap(), &one, "--board", "9x6", "--square", "0.03"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cam0, cam1"), "{}", text(&o));
}

#[test]
fn a_file_against_itself_differs_by_nothing_and_bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cam.yaml");
    calibrate(&[default_set("").to_str().unwrap().to_string()], &cal, None);
    let c = cal.to_str().unwrap();
    let report = dir.path().join("d.json");
    let o = rigcal(&["diff", c, c, "--report", report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&report);
    assert!(r["max_px"].as_f64().unwrap() < 1e-9, "{}", r["max_px"]);
    assert!(r["covered"].is_null());
    assert_eq!(r["map"]["px"].as_array().unwrap().len(), 12);
    assert_eq!(r["map"]["px"][0].as_array().unwrap().len(), 16);
    // A missing file, an image of another size: exit status 2, nothing written.
    let fresh = dir.path().join("never.json");
    let o = rigcal(&["diff", c, "missing.yaml", "--report", fresh.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("missing.yaml"), "{}", text(&o));
    let small = dir.path().join("small");
    let o = rigcal(&["synth", "-o", small.to_str().unwrap(), "--views", "1", "--size", "320x240", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = rigcal(&[
        "validate",
        c,
        small.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "--report",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("320x240"), "{}", text(&o));
    assert!(!fresh.exists());
}

/// Five-fold cross-validation of a real set through `rigcal calibrate` and `rigcal validate`: each fifth of the
/// views (every fifth view) is validated against the calibration of the other four fifths. Returns the held-out
/// RMS pooled over every corner of every fold, over the RMS of the calibration of all the views.
fn cross_validated_ratio(files: &[String], board: &str, square: &str, model: &str) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let det = dir.path().join("det.json");
    let mut args: Vec<&str> = vec!["detect"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--board", board, "--precise", "--json", det.to_str().unwrap(), "--quiet"]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    let all = json(&det);
    let found: Vec<serde_json::Value> =
        all["images"].as_array().unwrap().iter().filter(|v| v["found"] == true).cloned().collect();
    let subset = |name: &str, keep: &dyn Fn(usize) -> bool| {
        let mut d = all.clone();
        d["images"] = found.iter().enumerate().filter(|(i, _)| keep(*i)).map(|(_, v)| v.clone()).collect();
        let p = dir.path().join(name);
        std::fs::write(&p, serde_json::to_vec(&d).unwrap()).unwrap();
        p
    };
    let calibrate = |det: &Path, name: &str| -> f64 {
        let (out, report) = (dir.path().join(format!("{name}.yaml")), dir.path().join(format!("{name}.json")));
        let o = rigcal(&[
            "calibrate",
            "--detections",
            det.to_str().unwrap(),
            "--board",
            board,
            "--square",
            square,
            "--model",
            model,
            "-o",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        json(&report)["rms_px"].as_f64().unwrap()
    };
    let full = calibrate(&subset("all.json", &|_| true), "all");
    let (mut squares, mut corners) = (0.0, 0.0);
    for k in 0..5 {
        let name = format!("fold{k}");
        calibrate(&subset(&format!("train{k}.json"), &|i| i % 5 != k), &name);
        let test = subset(&format!("test{k}.json"), &|i| i % 5 == k);
        let report = dir.path().join(format!("val{k}.json"));
        let file = dir.path().join(format!("{name}.yaml"));
        let args = ["validate", file.to_str().unwrap(), "--detections", test.to_str().unwrap(), "--board", board];
        let o = rigcal(&[&args[..], &["--square", square, "--report", report.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", text(&o));
        let v = json(&report);
        let n = v["n_corners"].as_f64().unwrap();
        squares += v["rms_px"].as_f64().unwrap().powi(2) * n;
        corners += n;
    }
    (squares / corners).sqrt() / full
}

/// Issue 12, item 3: on real sets calibrated well, the held-out RMS of every view, each validated against a
/// calibration that did not see it, is within 10 % of the calibration's RMS (measured: stereo left 1.025, fish_1
/// with kannala-brandt 1.075, ros-fisheye 1.038, kuka_2 1.007, underwater air 1.019 and water 1.020; table in docs/validate.md).
#[test]
fn cross_validated_held_out_rms_is_within_a_tenth_of_the_calibration_rms() {
    let files = |set: &str, sub: &str, prefix: &str| -> Option<Vec<String>> {
        let dir = data_dir(set)?.join(sub);
        let mut f: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.file_name().unwrap().to_str().unwrap().starts_with(prefix))
            .map(|p| p.to_str().unwrap().to_string())
            .collect();
        f.sort();
        Some(f)
    };
    let cases = [
        ("opencv-stereo-9x6", "images", "left", "9x6", "0.03", "pinhole-radtan5"),
        ("ocamcalib-fisheye", "fish_1", "Fisheye", "8x6", "0.0325", "kannala-brandt"),
        ("ros-fisheye-8x6", "mono", "", "8x6", "0.039", "kannala-brandt"),
        ("kuka-handeye", "kuka_2", "im_", "24x17", "0.015", "pinhole-radtan5"),
        ("underwater-dome-8x6", "air", "", "8x6", "0.03", "pinhole-radtan5"),
        ("underwater-dome-8x6", "underwater", "", "8x6", "0.03", "pinhole-radtan5"),
    ];
    for (set, sub, prefix, board, square, model) in cases {
        let Some(f) = files(set, sub, prefix) else { continue };
        let ratio = cross_validated_ratio(&f, board, square, model);
        eprintln!("{set}/{sub} ({model}): five-fold held-out / calibration RMS {ratio:.3}");
        assert!((ratio - 1.0).abs() < 0.1, "{set}: five-fold held-out / calibration RMS {ratio}");
    }
}
