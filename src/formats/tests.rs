//! Tests of the formats: every model a format holds goes through its text and back projecting the same (and the
//! rig poses come back), the golden files of `fixtures/formats/` read as their comments say, and bad files
//! (wrong version, missing fields, wrong sizes, an alias bomb, a 1 GB file) give typed errors naming the place.

use std::path::PathBuf;

use nalgebra::{Translation3, UnitQuaternion, Vector2};

use super::*;
use crate::camera::MODELS;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/formats").join(name)
}

/// The largest pixel difference between two cameras over a grid of their image's rays (those `a` unprojects and
/// both project).
fn worst(a: &Camera, b: &Camera) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut w: f64 = 0.0;
    let mut n = 0;
    for j in 0..15 {
        for i in 0..20 {
            let px = Vector2::new(
                (i as f64 + 0.5) / 20.0 * a.width as f64 - 0.5,
                (j as f64 + 0.5) / 15.0 * a.height as f64 - 0.5,
            );
            let Some(r) = a.unproject(&px) else { continue };
            let (Some(pa), Some(pb)) = (a.project(&r.direction), b.project(&r.direction)) else { panic!("{px}") };
            w = w.max((pa - pb).norm());
            n += 1;
        }
    }
    assert!(n > 200);
    w
}

fn pose(r: [f64; 3], t: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
}

fn pose_diff(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let d = a.inverse() * b;
    d.translation.vector.norm() + d.rotation.scaled_axis().norm()
}

/// Writes the text of `format` to a temporary file and reads it back.
fn through(format: Format, cams: &[FormatCamera]) -> Imported {
    let text = write_text(format, cams, None).unwrap_or_else(|e| panic!("{}: {e}", format.name()));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("file");
    std::fs::write(&path, text).unwrap();
    // COLMAP's rig configuration holds no image size: it is given on reading.
    let size = (format == Format::ColmapRig).then(|| (cams[0].camera.width, cams[0].camera.height));
    read_sized(format, &path, Some("cam0"), size).unwrap_or_else(|e| panic!("{}: {e}", format.name()))
}

#[test]
fn every_model_a_format_holds_goes_through_it_and_projects_the_same() {
    let mut tried = 0;
    for format in FORMATS {
        for info in MODELS {
            let kind = info.kind();
            if format.exact_model(kind).is_none() {
                // A writer refuses a model its format cannot hold.
                let e = info.examples[0];
                let cam = Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap();
                let one = [FormatCamera { name: "c".into(), camera: cam, cam_from_rig: None }];
                assert!(matches!(write_text(format, &one, None), Err(FormatError::NotRepresentable(_))));
                continue;
            }
            for e in info.examples {
                let cam = Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap();
                let one = [FormatCamera { name: "cam0".into(), camera: cam.clone(), cam_from_rig: None }];
                let back = through(format, &one);
                assert_eq!(back.cameras.len(), 1);
                let w = worst(&cam, &back.cameras[0].camera);
                assert!(w < 1e-9, "{} {}: {w}", format.name(), info.name);
                tried += 1;
            }
        }
    }
    assert!(tried >= 25, "{tried}");
}

#[test]
fn rig_poses_go_through_opencv_kalibr_and_mrcal() {
    let kb = ModelKind::KannalaBrandt.info().examples[0];
    let cam = Camera::new(ModelKind::KannalaBrandt, kb.params.to_vec(), kb.width, kb.height).unwrap();
    let poses = [
        Isometry3::identity(),
        pose([0.01, -0.02, 0.03], [-0.1, 0.002, 0.003]),
        pose([0.2, 0.1, -0.05], [-0.2, 0.05, 0.01]),
    ];
    let cams: Vec<FormatCamera> = poses
        .iter()
        .enumerate()
        .map(|(i, p)| FormatCamera { name: format!("cam{i}"), camera: cam.clone(), cam_from_rig: Some(*p) })
        .collect();
    // Kalibr: the whole chain.
    let back = through(Format::Kalibr, &cams);
    for (c, p) in back.cameras.iter().zip(&poses) {
        let d = pose_diff(&c.cam_from_rig.unwrap(), p);
        assert!(d < 1e-10, "{} {d:e}", c.name);
    }
    // OpenCV: a pair, cam2_from_cam1.
    for format in [Format::Opencv, Format::OpencvXml] {
        let back = through(format, &cams[1..]);
        let rel = back.cameras[1].cam_from_rig.unwrap() * back.cameras[0].cam_from_rig.unwrap().inverse();
        assert!(pose_diff(&rel, &(poses[2] * poses[1].inverse())) < 1e-10, "{}", format.name());
        assert!(write_text(format, &cams, None).is_err(), "three cameras in an OpenCV file");
    }
    // COLMAP's rig configuration: every camera from the first (the reference sensor), also when the first is
    // not at the rig's origin (the others re-expressed from it).
    let back = through(Format::ColmapRig, &cams);
    for (c, p) in back.cameras.iter().zip(&poses) {
        assert!(pose_diff(&c.cam_from_rig.unwrap(), p) < 1e-12, "{}", c.name);
    }
    let back = through(Format::ColmapRig, &cams[1..]);
    assert_eq!(back.cameras[0].name, "cam1");
    assert!(pose_diff(&back.cameras[0].cam_from_rig.unwrap(), &Isometry3::identity()) < 1e-15);
    let rel = back.cameras[1].cam_from_rig.unwrap();
    assert!(pose_diff(&rel, &(poses[2] * poses[1].inverse())) < 1e-12);
    // mrcal: rt_cam_ref.
    let p = pose([0.3, -0.2, 0.1], [1.0, 2.0, -0.5]);
    let pinhole = Camera::new(ModelKind::PinholeRadtan5, MODELS[2].examples[0].params.to_vec(), 640, 480).unwrap();
    let back = through(Format::Mrcal, &[FormatCamera { name: "c".into(), camera: pinhole, cam_from_rig: Some(p) }]);
    assert!(pose_diff(&back.cameras[0].cam_from_rig.unwrap(), &p) < 1e-10);
}

#[test]
fn golden_files_read_as_documented() {
    // A Kalibr camchain: cam1 is 0.11 m to the left of cam0 (T_cn_cnm1's translation is cam0's centre in cam1).
    let f = read(Format::Kalibr, &fixture("kalibr_camchain.yaml"), None).unwrap();
    assert_eq!(f.cameras.len(), 2);
    assert_eq!(f.cameras[0].camera.model.name(), "double-sphere");
    assert_eq!(f.cameras[1].camera.model.name(), "pinhole-radtan4");
    let c1 = f.cameras[1].cam_from_rig.unwrap();
    assert!((c1.translation.vector - Vector3::new(-0.11, 0.0005, 0.001)).norm() < 1e-12);
    assert_eq!(f.cameras[0].camera.param("xi"), Some(-0.175));
    // COLMAP: its principal point is half a pixel from rigcal's.
    let f = read(Format::Colmap, &fixture("colmap_cameras.txt"), None).unwrap();
    assert_eq!(f.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["cam1", "cam2", "cam3"]);
    assert_eq!(f.cameras[0].camera.param("cx"), Some(319.5));
    assert_eq!(f.cameras[2].camera.model.name(), "kannala-brandt");
    // COLMAP's rig configuration in the layout of its documentation, with intrinsics: the image size is given.
    let path = fixture("colmap_rig_config.json");
    let f = read_sized(Format::ColmapRig, &path, None, Some((640, 480))).unwrap();
    assert_eq!(f.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["rig1/left", "rig1/right"]);
    assert_eq!(f.cameras[0].camera.model.name(), "pinhole-radtan4");
    assert_eq!(f.cameras[0].camera.param("cx"), Some(342.37));
    assert_eq!(f.cameras[1].camera.model.name(), "pinhole-k1k2");
    let right = f.cameras[1].cam_from_rig.unwrap();
    // One degree about y, the right camera 0.0998 m to the left of the left one's centre, seen from it.
    assert!((right.rotation.angle().to_degrees() - 1.0).abs() < 1e-9);
    assert!((right.translation.vector - Vector3::new(-0.0998, 0.0005, 0.0012)).norm() < 1e-15);
    assert_eq!(f.cameras[0].cam_from_rig, Some(Isometry3::identity()));
    let e = read(Format::ColmapRig, &path, None).unwrap_err().to_string();
    assert!(e.contains("colmap_rig_config.json") && e.contains("--size"), "{e}");
    let e = read_sized(Format::Colmap, &fixture("colmap_cameras.txt"), None, Some((640, 480))).unwrap_err();
    assert!(e.to_string().contains("only for colmap-rig"), "{e}");
    // mrcal, as mrcal 2.2 writes a file (with a valid-intrinsics region rigcal does not keep).
    let f = read(Format::Mrcal, &fixture("mrcal_opencv8.cameramodel"), None).unwrap();
    assert_eq!(f.cameras[0].camera.model.name(), "pinhole-rational8");
    assert!(f.cameras[0].cam_from_rig.is_some());
    // OpenCV, as cv2.FileStorage 4.x writes (`%YAML:1.0`), a pair.
    let f = read(Format::Opencv, &fixture("opencv_stereo.yml"), None).unwrap();
    assert_eq!(f.cameras.len(), 2);
    let t = f.cameras[1].cam_from_rig.unwrap().translation.vector;
    assert!((t - Vector3::new(-0.0998, 0.0012, -0.0004)).norm() < 1e-12, "{t}");
    assert!(f.notes.iter().any(|n| n.contains("R1 R2 P1 P2 Q")), "{:?}", f.notes);
    let f = read(Format::OpencvXml, &fixture("opencv_fisheye.xml"), None).unwrap();
    assert_eq!(f.cameras[0].camera.model.name(), "kannala-brandt");
    let f = read(Format::Ros, &fixture("ros_stereo_right.yaml"), None).unwrap();
    assert_eq!(f.cameras[0].name, "right");
}

/// The error of reading `text` as `format`: its message, which must name the file.
fn error_of(format: Format, text: &[u8]) -> Error {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad_file");
    std::fs::write(&path, text).unwrap();
    let size = (format == Format::ColmapRig).then_some((640, 480));
    let e = read_sized(format, &path, None, size).expect_err("a bad file");
    assert!(e.to_string().contains("bad_file"), "{e}");
    e
}

/// A golden file's text.
fn golden(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

fn source(e: &Error) -> &FormatError {
    match e {
        Error::Format { source, .. } => source,
        other => panic!("not a format error: {other}"),
    }
}

const OPENCV_MONO: &str = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   \
     cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   \
     rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.2, 0.05, 0., 0., 0. ]\n";

#[test]
fn bad_files_give_typed_errors_that_name_the_place() {
    // Our starting point reads.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ok.yml"), OPENCV_MONO).unwrap();
    read(Format::Opencv, &dir.path().join("ok.yml"), None).unwrap();
    let cases: Vec<(Format, String, &str)> = vec![
        (Format::Opencv, OPENCV_MONO.replace("%YAML:1.0", "%YAML:2.0"), "version 2.0"),
        (Format::Opencv, OPENCV_MONO.replace("image_height: 480\n", ""), "image_height: missing"),
        (Format::Opencv, OPENCV_MONO.replace("rows: 3\n   cols: 3", "rows: 2\n   cols: 3"), "camera_matrix.data: expected 6 numbers (2x3), found 9"),
        (Format::Opencv, OPENCV_MONO.replace("cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]", "cols: 2\n   dt: d\n   data: [ 500., 0., 0., 500., 0., 0. ]"), "camera_matrix: expected 3x3, found 3x2"),
        (Format::Opencv, OPENCV_MONO.replace("cols: 5", "cols: 6").replace("0., 0., 0. ]", "0., 0., 0., 0. ]"), "expected 4, 5, 8, 12 or 14 coefficients, found 6"),
        (Format::Opencv, OPENCV_MONO.replace("0., 0., 0. ]\n", "0., 0., 0. ]\ndistortion_model: tilted\n"), "model 'tilted' is not supported"),
        (Format::Opencv, OPENCV_MONO.replace("500., 0., 320.", "500., 1.5, 320."), "camera_matrix[0][1]: skew 1.5"),
        (Format::Opencv, OPENCV_MONO.replace("-0.2,", "x,"), "distortion_coefficients.data[0]: \"x\" is not a finite number"),
        (Format::OpencvXml, "<opencv_storage><image_width>640</image_width>".into(), "not closed"),
        (Format::Ros, "image_width: 640\nimage_height: 480\n".into(), "camera_matrix: missing"),
        (Format::Ros, std::fs::read_to_string(fixture("ros_plumb_bob.yaml")).unwrap().replace("plumb_bob", "fisheye"), "model 'fisheye' is not supported"),
        (Format::Ros, std::fs::read_to_string(fixture("ros_plumb_bob.yaml")).unwrap().replace("cols: 5", "cols: 4").replace(", 0.252215", ""), "distortion_coefficients: expected 5 numbers, found 4"),
        (Format::Kalibr, "cam0:\n  camera_model: pinhole\n".into(), "cam0.distortion_model: missing"),
        (Format::Kalibr, std::fs::read_to_string(fixture("kalibr_camchain.yaml")).unwrap().replace("  - [0.0, 0.0, 0.0, 1.0]\n", ""), "cam1.T_cn_cnm1: expected 4x4, found 3 rows"),
        (Format::Kalibr, std::fs::read_to_string(fixture("kalibr_camchain.yaml")).unwrap().replace("[1.0, 0.0, 0.0, -0.11]", "[1.0, 0.1, 0.0, -0.11]"), "cam1.T_cn_cnm1: not a rotation"),
        (Format::Kalibr, std::fs::read_to_string(fixture("kalibr_camchain.yaml")).unwrap().replace("distortion_coeffs: []", "distortion_coeffs: [0.1]"), "cam0.distortion_coeffs: distortion_model none with non-zero coefficients"),
        (Format::Mrcal, "{ 'lensmodel': 'LENSMODEL_OPENCV8', 'intrinsics': [1, 2, 3], 'imagersize': [640, 480] }".into(), "intrinsics: expected 12 numbers for LENSMODEL_OPENCV8, found 3"),
        (Format::Mrcal, "{ 'lensmodel': 'LENSMODEL_SPLINED_STEREOGRAPHIC_order=3_Nx=16_Ny=12_fov_x_deg=100', 'intrinsics': [], 'imagersize': [640, 480] }".into(), "is not supported"),
        (Format::Mrcal, "{ 'lensmodel': 'LENSMODEL_OPENCV4', 'intrinsics': [500, 500, 320, 240, 0, 0, 0, 0], }".into(), "imagersize: missing"),
        (Format::Mrcal, format!("{}1{}", "[".repeat(200), "]".repeat(200)), "nested too deep"),
        (Format::Colmap, "1 OPENCV 640 480 500 500 320 240\n".into(), "line 1: expected 8 parameters for OPENCV, found 4"),
        (Format::Colmap, "1 SIMPLE_RADIAL_FISHEYE 640 480 500 320 240 0.1\n".into(), "line 1: model 'SIMPLE_RADIAL_FISHEYE' is not supported"),
        (Format::Ocamcalib, "#polynomial\n\n5 -337 0 x\n".into(), "'x' in the direct polynomial is not a number"),
        (Format::ColmapRig, golden("colmap_rig_config.json").replace("\"ref_sensor\": true,", ""), "rig 0: ref_sensor: 0 cameras are the reference sensor"),
        (Format::ColmapRig, golden("colmap_rig_config.json").replace("\"camera_model_name\": \"PINHOLE\",", ""), "rig 0: camera 1: camera_model_name (a rigcal file needs the intrinsics"),
        (Format::ColmapRig, golden("colmap_rig_config.json").replace("0.9999619230641713", "0.99"), "camera 1: cam_from_rig_rotation: norm"),
        (Format::ColmapRig, golden("colmap_rig_config.json").replace("[-0.0998, 0.0005, 0.0012]", "[-0.0998, 0.0005]"), "cam_from_rig_translation: expected 3"),
        (Format::ColmapRig, golden("colmap_rig_config.json").replace("rig1/right/", "rig1/left/"), "camera name 'rig1/left' given twice"),
        (Format::ColmapRig, format!("[{0}, {0}]", golden("colmap_rig_config.json").trim().trim_start_matches('[').trim_end_matches(']')), "holds 2 rigs"),
        (Format::ColmapRig, "{\"cameras\": []}".into(), "not a list of rigs"),
    ];
    for (format, text, needle) in cases {
        let e = error_of(format, text.as_bytes());
        assert!(e.to_string().contains(needle), "{}: wanted '{needle}' in: {e}", format.name());
        eprintln!("{e}");
    }
    // Not UTF-8.
    let e = error_of(Format::Colmap, b"1 PINHOLE 640 480 \xff\xfe\n");
    assert!(matches!(source(&e), FormatError::Syntax(m) if m.contains("not UTF-8")), "{e}");
}

#[test]
fn an_alias_bomb_is_refused_quickly() {
    // The "billion laughs": nine levels of nine aliases each, 9^9 strings if expanded.
    let mut text =
        String::from("a0: &a0 [\"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\"]\n");
    for i in 1..10 {
        let prev = format!("*a{}", i - 1);
        text.push_str(&format!("a{i}: &a{i} [{}]\n", [prev.as_str(); 9].join(", ")));
    }
    for format in [Format::Opencv, Format::Ros, Format::Kalibr] {
        let start = std::time::Instant::now();
        let e = error_of(format, text.as_bytes());
        assert!(matches!(source(&e), FormatError::Syntax(_)), "{}: {e}", format.name());
        assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
        eprintln!("{}: {e} ({:.3} s)", format.name(), start.elapsed().as_secs_f64());
    }
}

#[test]
fn a_file_over_the_limit_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.yaml");
    // A sparse 1 GB file: nothing is written, the size is what the reader sees first.
    std::fs::File::create(&path).unwrap().set_len(1 << 30).unwrap();
    for format in FORMATS {
        let start = std::time::Instant::now();
        let e = read(format, &path, None).unwrap_err();
        assert!(
            matches!(&e, Error::Format { source, .. } if matches!(**source, FormatError::TooLarge { bytes, limit } if bytes == 1 << 30 && limit == MAX_FILE_BYTES)),
            "{e}"
        );
        assert!(e.to_string().contains("huge.yaml") && start.elapsed().as_secs_f64() < 0.5, "{e}");
    }
}

#[test]
fn numbers_are_written_so_that_yaml_1_1_reads_them_as_numbers() {
    for (v, s) in
        [(1e-5, "1.0e-5"), (-2.5e-7, "-2.5e-7"), (1e21, "1.0e+21"), (0.25, "0.25"), (-0.0, "0.0"), (500.0, "500.0")]
    {
        assert_eq!(num(v), s);
        assert_eq!(num(v).parse::<f64>().unwrap(), v);
    }
}

#[test]
fn a_rectified_pair_writes_its_rectification_into_opencv_and_ros() {
    use crate::calibfile::RectificationEntry;
    use crate::rectify::stereo_rectify;
    let e = MODELS[2].examples[0];
    let cam = Camera::new(ModelKind::PinholeRadtan5, e.params.to_vec(), e.width, e.height).unwrap();
    let right = pose([0.004, -0.01, 0.002], [-0.12, 0.001, 0.0005]);
    let rect = stereo_rectify(&cam, &cam, &right, 0.0, None).unwrap();
    let entry = RectificationEntry::new("left", "right", &rect);
    let cams = [
        FormatCamera { name: "left".into(), camera: cam.clone(), cam_from_rig: Some(Isometry3::identity()) },
        FormatCamera { name: "right".into(), camera: cam.clone(), cam_from_rig: Some(right) },
    ];
    // ROS: the right camera's R is R2 and its P has Tx = -fx' * baseline (the baseline is |T|, 0.12 m here).
    let text = write_text(Format::Ros, &cams[1..], Some(&entry)).unwrap();
    let v: serde_json::Value = from_yaml(&text).unwrap();
    let p: Vec<f64> = v["projection_matrix"]["data"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let r: Vec<f64> =
        v["rectification_matrix"]["data"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let baseline = right.translation.vector.norm();
    assert!((p[3] + p[0] * baseline).abs() < 1e-9 * p[0], "Tx {} fx' {} baseline {baseline}", p[3], p[0]);
    assert_eq!(r, entry.r2.iter().flatten().copied().collect::<Vec<_>>());
    let text = write_text(Format::Ros, &cams[..1], Some(&entry)).unwrap();
    let v: serde_json::Value = from_yaml(&text).unwrap();
    assert_eq!(v["projection_matrix"]["data"][3].as_f64(), Some(0.0));
    // OpenCV: R1 R2 P1 P2 Q written, checked and noted on reading.
    let text = write_text(Format::Opencv, &cams, Some(&entry)).unwrap();
    for key in ["R1:", "R2:", "P1:", "P2:", "Q:"] {
        assert!(text.contains(key), "{key}");
    }
    let back = opencv::parse_yaml(&text, "x").unwrap();
    assert!(back.notes.iter().any(|n| n.contains("R1 R2 P1 P2 Q checked but not kept")), "{:?}", back.notes);
    let bad = text.replacen("   rows: 3\n   cols: 4", "   rows: 4\n   cols: 3", 1);
    assert!(matches!(opencv::parse_yaml(&bad, "x"), Err(FormatError::WrongSize { place, .. }) if place == "P1"));
}

#[test]
fn mutated_golden_files_never_panic() {
    // Seeded mutations of every golden file (cut short, a byte changed, a line dropped, a line repeated), and of
    // rigcal's own calibration file: each parse ends in a camera or a typed error, never a panic.
    let files = [
        (Format::Opencv, "opencv_stereo.yml"),
        (Format::OpencvXml, "opencv_fisheye.xml"),
        (Format::Ros, "ros_stereo_right.yaml"),
        (Format::Kalibr, "kalibr_camchain.yaml"),
        (Format::Mrcal, "mrcal_opencv8.cameramodel"),
        (Format::Colmap, "colmap_cameras.txt"),
        (Format::ColmapRig, "colmap_rig_config.json"),
        // Standing for rigcal's own calibration file (`CalibrationFile::from_yaml`).
        (Format::Ocamcalib, "../calib/golden_v1.yaml"),
    ];
    let mut rng = crate::rng::Rng::new(12);
    let (mut ok, mut refused) = (0, 0);
    for (format, name) in files {
        let text = std::fs::read_to_string(fixture(name)).unwrap();
        let bytes = text.as_bytes();
        for k in 0..300 {
            let at = (rng.next_u64() % bytes.len() as u64) as usize;
            let lines: Vec<&str> = text.lines().collect();
            let line = (rng.next_u64() % lines.len() as u64) as usize;
            let mutated: Vec<u8> = match k % 4 {
                0 => bytes[..at].to_vec(),
                1 => {
                    let mut b = bytes.to_vec();
                    let set = b"0x:[]{}<>/-,.'\" \n#&*!9e";
                    b[at] = set[(rng.next_u64() % set.len() as u64) as usize];
                    b
                }
                2 => lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != line)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes(),
                _ => {
                    let mut l = lines.clone();
                    l.insert(line, lines[line]);
                    l.join("\n").into_bytes()
                }
            };
            let Ok(text) = String::from_utf8(mutated) else { continue };
            let parsed = match format {
                Format::Ocamcalib => CalibrationFile::from_yaml(&text, Path::new("golden_v1.yaml"))
                    .map(|_| Imported::default())
                    .map_err(|e| FormatError::Syntax(e.to_string())),
                Format::Opencv => opencv::parse_yaml(&text, "c"),
                Format::OpencvXml => opencv::parse_xml(&text, "c"),
                Format::Ros => ros::parse(&text, None),
                Format::Kalibr => kalibr::parse(&text),
                Format::Mrcal => mrcal::parse(&text, "c"),
                Format::Colmap => colmap::parse(&text, "c"),
                Format::ColmapRig => colmap_rig::parse(&text, Some((640, 480))),
            };
            match parsed {
                Ok(_) => ok += 1,
                Err(_) => refused += 1,
            }
        }
    }
    eprintln!("mutations: {ok} still read, {refused} refused with an error");
    assert!(refused > 600 && ok > 100, "{ok} {refused}");
}
