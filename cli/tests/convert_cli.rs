//! `rigcal convert`: OCamCalib's calib_results.txt in and out (the fixture projects the same after a round trip),
//! another model refitted with its residual printed, bad inputs named with no output left.

mod common;

use std::path::Path;

use common::{assert_no_panic, fixture, rigcal, text};
use nalgebra::Vector3;
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
use rigcal::camera::{Camera, ModelKind};
use rigcal::formats::ocamcalib::read_ocamcalib;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// The largest pixel difference between two cameras over rays up to `deg` from the axis.
fn worst_difference(a: &Camera, b: &Camera, deg: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..=40 {
        for j in 0..24 {
            let (t, p) = ((i as f64 / 40.0 * deg).to_radians(), j as f64 / 24.0 * std::f64::consts::TAU);
            let ray = Vector3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
            let (pa, pb) = (a.project(&ray).unwrap(), b.project(&ray).unwrap());
            worst = worst.max((pa - pb).norm());
        }
    }
    worst
}

#[test]
fn ocamcalib_files_go_in_and_out_and_project_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let (yaml, txt) = (dir.path().join("cam.yaml"), dir.path().join("calib_results.txt"));
    let src = fixture("ocamcalib/calib_results.txt");
    let o = rigcal(&["convert", &s(&src), "--from", "ocamcalib", "--camera", "fisheye", "-o", &s(&yaml)]);
    assert!(o.status.success(), "{}", text(&o));
    let cam = CalibrationFile::load(&yaml).unwrap().camera("fisheye").unwrap();
    let original = read_ocamcalib(&src).unwrap().camera;
    assert_eq!(cam, original);
    let o = rigcal(&["convert", &s(&yaml), "--to", "ocamcalib", "-o", &s(&txt)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("refitted"), "{}", text(&o));
    let back = read_ocamcalib(&txt).unwrap().camera;
    assert!(worst_difference(&back, &original, 95.0) < 1e-9);
}

#[test]
fn another_model_is_refitted_and_the_residual_printed() {
    let dir = tempfile::tempdir().unwrap();
    let kb = ModelKind::KannalaBrandt.info().examples[1];
    let cam = Camera::new(ModelKind::KannalaBrandt, kb.params.to_vec(), kb.width, kb.height).unwrap();
    let yaml = dir.path().join("kb.yaml");
    CalibrationFile::new(vec![CameraEntry::new("fish", &cam, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&yaml)
        .unwrap();
    let txt = dir.path().join("calib_results.txt");
    let o = rigcal(&["convert", &s(&yaml), "--to", "ocamcalib", "-o", &s(&txt)]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    let rms: f64 = t.split("RMS ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(t.contains("refitted kannala-brandt as scaramuzza"), "{t}");
    // The written camera projects as the fit says, within its largest residual.
    let max: f64 = t.split("max ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let back = read_ocamcalib(&txt).unwrap().camera;
    assert!(rms > 0.0 && rms <= max, "{t}");
    assert!(worst_difference(&back, &cam, 60.0) <= max, "{t}");
}

#[test]
fn bad_inputs_are_named_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "#polynomial\n\n5 -337 0 x\n").unwrap();
    let out = dir.path().join("out.yaml");
    for (args, needle) in [
        (vec!["convert", &s(&bad) as &str, "--from", "ocamcalib", "-o", &s(&out)], "bad.txt"),
        (vec!["convert", &s(&bad), "--from", "kalibr-someday", "-o", &s(&out)], "unknown format"),
        (vec!["convert", &s(&bad), "-o", &s(&out)], "--to FORMAT"),
    ] {
        let args: Vec<&str> = args.iter().map(|a| a.as_ref()).collect();
        let o = rigcal(&args);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(needle), "{needle}: {}", text(&o));
        assert!(!out.exists());
    }
}

/// A rig file of two cameras of `model` (its first example), camera 1 moved along x and turned a little.
fn rig_file(dir: &Path, model: ModelKind) -> (std::path::PathBuf, Camera) {
    let e = model.info().examples[0];
    let cam = Camera::new(model, e.params.to_vec(), e.width, e.height).unwrap();
    let pose1 = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(-0.12, 0.001, 0.002),
        nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.02, 0.005)),
    );
    let entries = vec![
        CameraEntry::new("left", &cam, None, Some(&nalgebra::Isometry3::identity())),
        CameraEntry::new("right", &cam, None, Some(&pose1)),
    ];
    let path = dir.join(format!("{}.yaml", model.name()));
    CalibrationFile::new(entries, Provenance::now(None, 0, 0, 0.0)).save(&path).unwrap();
    (path, cam)
}

#[test]
fn every_format_goes_out_and_back_through_the_command() {
    let dir = tempfile::tempdir().unwrap();
    // (format, model it holds exactly, whether its files hold the pair)
    for (format, model, pair) in [
        ("opencv", ModelKind::KannalaBrandt, true),
        ("opencv-xml", ModelKind::PinholeRational8, true),
        ("ros", ModelKind::PinholeRadtan5, false),
        ("kalibr", ModelKind::from_name("eucm").unwrap(), true),
        ("mrcal", ModelKind::PinholeRadtan4, false),
        ("colmap", ModelKind::from_name("fov").unwrap(), true),
        ("colmap-rig", ModelKind::KannalaBrandt, true),
    ] {
        let (yaml, cam) = rig_file(dir.path(), model);
        let out = dir.path().join(format!("out.{format}"));
        let back = dir.path().join(format!("back.{format}.yaml"));
        let mut args = vec!["convert", yaml.to_str().unwrap(), "--to", format, "-o", out.to_str().unwrap()];
        if !pair {
            args.extend(["--camera", "right"]);
        }
        let o = rigcal(&args);
        assert!(o.status.success(), "{format}: {}", text(&o));
        assert!(!text(&o).contains("refitted"), "{format}: {}", text(&o));
        let mut args = vec!["convert", out.to_str().unwrap(), "--from", format, "-o", back.to_str().unwrap()];
        // COLMAP's rig configuration holds no image size.
        let size = format!("{}x{}", cam.width, cam.height);
        if format == "colmap-rig" {
            args.extend(["--size", &size]);
        }
        let o = rigcal(&args);
        assert!(o.status.success(), "{format}: {}", text(&o));
        let file = CalibrationFile::load(&back).unwrap();
        assert_eq!(file.cameras.len(), if pair { 2 } else { 1 }, "{format}");
        let got = file.entry(&file.cameras[0].name).unwrap().camera().unwrap();
        assert!(worst_difference(&got, &cam, 40.0) < 1e-9, "{format}");
        if pair && format != "colmap" {
            // The pose between the cameras survives (COLMAP's cameras.txt has no poses).
            let rel = file.cam_from_rig(&file.cameras[1].name).unwrap()
                * file.cam_from_rig(&file.cameras[0].name).unwrap().inverse();
            assert!((rel.translation.vector - Vector3::new(-0.12, 0.001, 0.002)).norm() < 1e-12, "{format}");
        }
    }
}

#[test]
fn a_model_the_format_lacks_is_refitted_with_its_residual_printed() {
    let dir = tempfile::tempdir().unwrap();
    // Double sphere to OpenCV (fitted as cv::fisheye) and to mrcal (a pinhole fit over the front 85 degrees).
    for (format, model, to, deg) in
        [("opencv", "double-sphere", "kannala-brandt", 80.0), ("mrcal", "eucm", "pinhole-rational8", 60.0)]
    {
        let (yaml, cam) = rig_file(dir.path(), ModelKind::from_name(model).unwrap());
        let out = dir.path().join(format!("fit.{format}"));
        let o = rigcal(&[
            "convert",
            yaml.to_str().unwrap(),
            "--to",
            format,
            "--camera",
            "left",
            "-o",
            out.to_str().unwrap(),
        ]);
        let t = text(&o);
        assert!(o.status.success(), "{t}");
        assert!(t.contains(&format!("refitted {model} as {to} (camera left)")), "{t}");
        let max: f64 = t.split("max ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        let back = dir.path().join("fit.yaml");
        let o = rigcal(&["convert", out.to_str().unwrap(), "--from", format, "-o", back.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        let got = CalibrationFile::load(&back).unwrap().cameras[0].camera().unwrap();
        assert_eq!(got.model.name(), to);
        let d = worst_difference(&got, &cam, deg);
        eprintln!("{model} -> {format} ({to}): reported max {max} px, measured {d:.4} px within {deg} degrees");
        assert!(d <= max * 1.05 + 1e-6, "{t}: {d}");
    }
}

#[test]
fn format_errors_name_the_file_and_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let (yaml, _) = rig_file(dir.path(), ModelKind::PinholeRadtan5);
    let out = dir.path().join("out.any");
    for (args, needle) in [
        (
            vec!["convert", yaml.to_str().unwrap(), "--to", "ros", "-o", out.to_str().unwrap()],
            "2 cameras (left, right); a ros file holds one",
        ),
        (
            vec!["convert", yaml.to_str().unwrap(), "--to", "mrcal", "--camera", "centre", "-o", out.to_str().unwrap()],
            "no camera 'centre'",
        ),
    ] {
        let o = rigcal(&args);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(needle) && text(&o).contains(".yaml"), "{needle}: {}", text(&o));
        assert!(!out.exists());
    }
    let bad = dir.path().join("camchain.yaml");
    std::fs::write(&bad, "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 2, 3]\n").unwrap();
    let o = rigcal(&["convert", bad.to_str().unwrap(), "--from", "kalibr", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("camchain.yaml: kalibr file: cam0.distortion_model: missing"), "{}", text(&o));
    assert!(!out.exists());
}
