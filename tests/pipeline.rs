//! `rigcal::pipeline` called from Rust: a mono calibration from images and from a detection JSON (the images
//! without a board in the report and the file's count), outputs written report first and not at all on error,
//! and the rig pipeline on the OpenCV stereo sample (the frame-name notice, every pair rectified).

mod common;

use std::path::{Path, PathBuf};

use rigcal::board::Board;
use rigcal::calib::rig::FrameMatch;
use rigcal::calib::Loss;
use rigcal::calibfile::CalibrationFile;
use rigcal::camera::ModelKind;
use rigcal::detect::{detect_files, DetectOptions};
use rigcal::pipeline::detections::write_detections;
use rigcal::pipeline::mono::{self, MonoPlan, MonoSource};
use rigcal::pipeline::rig::{self, RigCameraPlan, RigPlan};
use rigcal::Error;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn board() -> Board {
    Board::new("9x6".parse().unwrap(), 0.03).unwrap()
}

#[test]
fn mono_from_images_counts_the_images_without_a_board() {
    let inputs = vec![repo("calib_sets/default"), repo("fixtures/noboard/noise.png")];
    let source = MonoSource::Images { inputs, board: board(), detect: DetectOptions::precise() };
    let outcome = mono::run(&MonoPlan::new(source, ModelKind::PinholeRadtan5)).unwrap();
    assert_eq!(outcome.calibration.views.len(), 12);
    assert_eq!(outcome.missing.len(), 1);
    assert!(outcome.missing[0].0.ends_with("noise.png"), "{:?}", outcome.missing);
    assert_eq!((outcome.report.views.len(), outcome.report.views_total), (13, 13));
    let last = outcome.report.views.last().unwrap();
    assert!(!last.used && last.note.as_deref().unwrap().starts_with("board not found"), "{:?}", last.note);
    assert_eq!((outcome.file.provenance.views_used, outcome.file.provenance.views_total), (12, 13));
    assert!(outcome.calibration.rms_px < 0.05, "{}", outcome.calibration.rms_px);
    // Written: the report, then the file; the file loads back with the camera.
    let dir = tempfile::tempdir().unwrap();
    let (out, report) = (dir.path().join("camera.yaml"), dir.path().join("report.json"));
    outcome.write(&out, Some(&report)).unwrap();
    let file = CalibrationFile::load(&out).unwrap();
    assert_eq!(file.camera("cam0").unwrap(), outcome.calibration.camera);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["views"].as_array().unwrap().len(), 13);
    // A report that cannot be written leaves no calibration file either.
    let fresh = dir.path().join("fresh.yaml");
    assert!(outcome.write(&fresh, Some(&dir.path().join("nowhere/report.json"))).is_err());
    assert!(!fresh.exists());
}

#[test]
fn mono_from_a_detection_json_matches_mono_from_images() {
    let files = vec![repo("calib_sets/default")];
    let report = detect_files(&files, board().size(), &DetectOptions::precise(), &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("det.json");
    write_detections(&json, &report).unwrap();
    let mut plan =
        MonoPlan::new(MonoSource::Detections { path: json.clone(), board: board() }, ModelKind::PinholeRadtan5);
    plan.fixed = mono::parse_fixed(&["k3"]).unwrap();
    let from_json = mono::run(&plan).unwrap();
    plan.source = MonoSource::Images { inputs: files, board: board(), detect: DetectOptions::precise() };
    let from_images = mono::run(&plan).unwrap();
    assert_eq!(from_json.calibration.camera, from_images.calibration.camera);
    assert_eq!(from_json.calibration.camera.param("k3"), Some(0.0));
    // Detections of another board are refused, naming the file.
    plan.source = MonoSource::Detections { path: json, board: Board::new("7x5".parse().unwrap(), 0.03).unwrap() };
    let err = mono::run(&plan).unwrap_err();
    assert!(matches!(err, Error::DetectionsFile { .. }) && err.to_string().contains("det.json"), "{err}");
}

fn stereo_plan(frame_match: FrameMatch) -> Option<RigPlan> {
    let dir = common::data_dir("opencv-stereo-9x6")?;
    let camera = |side: &str| RigCameraPlan {
        name: side.into(),
        input: dir.join("images").join(format!("{side}*.jpg")).to_str().unwrap().to_string(),
        model: ModelKind::PinholeRadtan5,
    };
    Some(RigPlan {
        cameras: vec![camera("left"), camera("right")],
        board: board(),
        frame_match,
        detect: DetectOptions::precise(),
        loss: Loss::Squared,
        alpha: 0.0,
        culprits: false,
        port: None,
        air: None,
    })
}

#[test]
fn rig_of_the_stereo_sample_with_report_and_file() {
    let Some(plan) = stereo_plan(FrameMatch::Number) else { return };
    let outcome = rig::run(&plan).unwrap();
    assert!(outcome.notices.is_empty(), "{:?}", outcome.notices);
    assert_eq!(outcome.report.cameras.len(), 2);
    assert_eq!(outcome.report.cameras[1].images, 13);
    let pair = &outcome.report.pairs[0];
    assert_eq!((pair.a.as_str(), pair.b.as_str(), pair.common_frames), ("left", "right", 13));
    assert!((pair.baseline_m - 0.0998).abs() < 1e-3, "{}", pair.baseline_m);
    // The rectified epipolar error against OpenCV's on the same sample (median 0.085 px, p95 0.32 px; issue 4).
    let (median, p95) = (pair.epipolar_median_px.unwrap(), pair.epipolar_p95_px.unwrap());
    eprintln!("opencv-stereo-9x6: epipolar error median {median:.4} px, p95 {p95:.4} px (OpenCV 0.085 / 0.32)");
    assert!(median <= 0.085 && p95 <= 0.32 && pair.epipolar_corners == 13 * 54, "{median} {p95}");
    assert_eq!(outcome.file.rectification.len(), 1);
    assert_eq!(outcome.file.provenance.views_total, 26);
    // The report's JSON names are the contract of docs/rig.md.
    let v = serde_json::to_value(&outcome.report).unwrap();
    for k in ["rms_px", "sigma_px", "cameras", "pairs", "tree", "frames", "inconsistent_views", "solver", "warnings"] {
        assert!(v.get(k).is_some(), "{k}");
    }
    assert!(
        v["cameras"][1]["cam_from_rig"]["R"].is_array()
            && v["cameras"][1]["cam_from_rig_std"]["rotation_rad"].is_array()
    );
    // Matched by name, the frames of left01.jpg and right01.jpg never meet: the notice says so first.
    let plan = stereo_plan(FrameMatch::Name).unwrap();
    let inputs = rig::detect(&plan).unwrap();
    assert_eq!(inputs.notices.len(), 1);
    assert!(inputs.notices[0].contains("--match number"), "{}", inputs.notices[0]);
    assert!(matches!(rig::calibrate(&plan, inputs), Err(Error::RigDisconnected { .. })));
}
