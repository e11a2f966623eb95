//! `rigcal rectify` as a user runs it: a rendered stereo pair calibrated, then rectified; the report's epipolar
//! figures; bad input.

mod common;
use common::{render_rig, rigcal, text};

#[test]
fn rendered_pair_is_rectified() {
    let dir = tempfile::tempdir().unwrap();
    let set = render_rig(dir.path(), 5, 3, 2);
    let s = set.to_str().unwrap();
    let rig = dir.path().join("rig.yaml");
    let report = dir.path().join("report.json");
    let (c0, c1) = (format!("{s}/cam0"), format!("{s}/cam1"));
    let o = rigcal(&[
        "stereo",
        &c0,
        &c1,
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        rig.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rectified epipolar error median"), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let median = r["pairs"][0]["epipolar_median_px"].as_f64().unwrap();
    let p95 = r["pairs"][0]["epipolar_p95_px"].as_f64().unwrap();
    assert!(median >= 0.0 && median <= p95 && p95 < 0.5, "{median} {p95}");
    let file = rigcal::calibfile::CalibrationFile::load(&rig).unwrap();
    assert_eq!(file.rectification.len(), 1);
    assert_eq!((file.rectification[0].cam0.as_str(), file.rectification[0].cam1.as_str()), ("left", "right"));

    let out = dir.path().join("rectified");
    let o = rigcal(&[
        "rectify",
        rig.to_str().unwrap(),
        &format!("cam0={c0}"),
        &format!("right={c1}"),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for cam in ["left", "right"] {
        let n = std::fs::read_dir(out.join(cam)).unwrap().count();
        assert_eq!(n, 5, "{cam}");
    }
    let img = rigcal::imageio::load_grey(&out.join("left/view_000.png")).unwrap();
    assert_eq!((img.width, img.height), (640, 480));

    // Bad prefixes and alpha are refused.
    let o = rigcal(&["rectify", rig.to_str().unwrap(), &format!("cam7={c0}"), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cam7"), "{}", text(&o));
    let o =
        rigcal(&["rectify", rig.to_str().unwrap(), &format!("cam0={c0}"), "-o", out.to_str().unwrap(), "--alpha", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("alpha"), "{}", text(&o));
}
