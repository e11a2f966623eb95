//! `rigcal rig` and `rigcal stereo` as a user runs them: a rendered rig, the file and report, and bad input.

mod common;
use common::{render_rig, rigcal, text};

#[test]
fn rendered_rig_calibrates_and_writes_file_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let set = render_rig(dir.path(), 5, 3, 2);
    let s = set.to_str().unwrap();
    let out = dir.path().join("rig.yaml");
    let report = dir.path().join("report.json");
    let (c0, c1) = (format!("{s}/cam0"), format!("{s}/cam1"));
    let (out_s, report_s) = (out.to_str().unwrap(), report.to_str().unwrap());
    // `rigcal stereo` on the rendered pair, writing `file`, with extra flags.
    let stereo = |file: &str, extra: &[&str]| {
        let mut args = vec!["stereo", &c0, &c1, "--board", "9x6", "--square", "0.03", "-o", file, "--threads", "1"];
        args.extend_from_slice(extra);
        rigcal(&args)
    };
    let o = stereo(out_s, &["--report", report_s]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("pair left-right"), "{}", text(&o));
    let file = rigcal::calibfile::CalibrationFile::load(&out).unwrap();
    assert_eq!(file.cameras.len(), 2);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(set.join("ground_truth.json")).unwrap()).unwrap();
    let t = &r["cameras"][1]["cam_from_rig"]["t"];
    let tt = &truth["cameras"][1]["cam_from_rig"]["t"];
    assert_eq!(r["cameras"][1]["cam_from_rig"]["R"].as_array().unwrap().len(), 3);
    for k in 0..3 {
        let (a, b) = (t[k].as_f64().unwrap(), tt[k].as_f64().unwrap());
        assert!((a - b).abs() < 1e-3, "t[{k}] = {a}, truth {b}");
    }
    assert!(r["pairs"][0]["baseline_m"].as_f64().unwrap() > 0.09);
    assert_eq!(r["solver"]["loss"], "squared");
    assert_eq!(r["inconsistent_views"].as_array().map(Vec::len), Some(0), "{}", r["inconsistent_views"]);
    // A robust loss; a bad one is refused before anything is written.
    let o = stereo(out_s, &["--report", report_s, "--loss", "huber:1.5"]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["solver"]["loss"], "huber(1.5 px)");
    let fresh = dir.path().join("never.yaml");
    let o = stereo(fresh.to_str().unwrap(), &["--loss", "huber:-2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--loss") || text(&o).contains("scale must be positive"), "{}", text(&o));
    assert!(!fresh.exists());
    // The rig form with the same folders; cameras named as given.
    let o = rigcal(&[
        "rig",
        &format!("a={c0}"),
        &format!("b={c1}"),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("pair a-b"), "{}", text(&o));
}

#[test]
fn bad_rig_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let set = render_rig(dir.path(), 4, 5, 1);
    let s = set.to_str().unwrap();
    let out = dir.path().join("rig.yaml");
    let o = rigcal(&[
        "rig",
        &format!("{s}/cam0"),
        &format!("b={s}/cam1"),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected NAME=FOLDER"), "{}", text(&o));
    // Frames matched by number: the rendered files view_000.png ... still match; an empty folder does not.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = rigcal(&[
        "rig",
        &format!("a={s}/cam0"),
        &format!("b={}", empty.display()),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("no image files"), "{}", text(&o));
    assert!(!out.exists());
}
