//! A consumer of calibration files (a pose estimator of the workspace): it loads a file, gets a camera by name,
//! projects and unprojects with it, and needs nothing but `rigcal::calibfile` and `rigcal::camera`.

use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};
use rigcal::calibfile::CalibrationFile;
use rigcal::camera::Camera;
use rigcal::error::CalibFileError;
use rigcal::Error;

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/calib/golden_v1.yaml")
}

/// The consumer's one line: a camera by name, with `?`.
fn camera_of(path: &Path, name: &str) -> rigcal::Result<Camera> {
    CalibrationFile::load(path)?.camera(name)
}

/// The unit direction of a pixel's ray.
fn direction(cam: &Camera, px: &Vector2<f64>) -> Vector3<f64> {
    cam.unproject(px).expect("the pixel unprojects").direction.normalize()
}

#[test]
fn a_camera_by_name_projects_and_unprojects() {
    let cam = camera_of(&golden(), "left").unwrap();
    assert_eq!((cam.width, cam.height), (640, 480));
    assert_eq!(cam.model.name(), "pinhole-radtan5");
    // A point in front of the camera goes to a pixel and back to the same ray.
    for p in [Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.12, -0.08, 0.9), Vector3::new(-0.2, 0.15, 1.3)] {
        let px = cam.project(&p).expect("the point projects");
        assert!(px.x > 0.0 && px.x < 640.0 && px.y > 0.0 && px.y < 480.0, "{px}");
        let d = direction(&cam, &px);
        assert!((d - p.normalize()).norm() < 1e-9, "{d} vs {}", p.normalize());
    }
    // The optical axis lands on the principal point.
    let c = cam.project(&Vector3::new(0.0, 0.0, 2.0)).unwrap();
    assert!((c - Vector2::new(342.37, 235.53)).norm() < 1e-12, "{c}");
    // The second camera of the rig, and its pose.
    let file = CalibrationFile::load(golden()).unwrap();
    let right = file.camera("right").unwrap();
    let px = right.project(&Vector3::new(0.05, 0.02, 1.0)).unwrap();
    assert!((direction(&right, &px) - Vector3::new(0.05, 0.02, 1.0).normalize()).norm() < 1e-9);
    let pose = file.cam_from_rig("right").unwrap();
    assert!((pose.translation.vector - Vector3::new(-0.1, 0.0, 0.0)).norm() < 1e-15);
}

#[test]
fn a_missing_camera_is_a_typed_error_listing_the_cameras() {
    let err = camera_of(&golden(), "cam0").unwrap_err();
    match &err {
        Error::CalibFile { source: CalibFileError::MissingCamera { name, known }, .. } => {
            assert_eq!(name, "cam0");
            assert_eq!(known, "left, right");
        }
        other => panic!("expected a missing camera, got {other:?}"),
    }
    assert_eq!(err.to_string(), "no camera 'cam0' (cameras: left, right)");
    // A camera without a rig pose, and a file that is not there (named in the error).
    let file = CalibrationFile::load(golden()).unwrap();
    assert!(matches!(file.cam_from_rig("left"), Err(Error::CalibFile { source: CalibFileError::MissingPose(_), .. })));
    let missing = golden().with_file_name("no_such_file.yaml");
    let err = CalibrationFile::load(&missing).unwrap_err();
    assert!(matches!(err, Error::Io { .. }) && err.to_string().contains("no_such_file.yaml"), "{err}");
}

#[test]
fn a_file_written_and_read_back_gives_the_same_camera() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("copy.yaml");
    let file = CalibrationFile::load(golden()).unwrap();
    file.save(&path).unwrap();
    assert_eq!(camera_of(&path, "right").unwrap(), file.camera("right").unwrap());
    // A schema this rigcal does not read is refused with the file named.
    let text = std::fs::read_to_string(&path).unwrap().replace("rigcal_calibration: 1", "rigcal_calibration: 7");
    std::fs::write(&path, text).unwrap();
    let err = CalibrationFile::load(&path).unwrap_err();
    assert!(
        matches!(
            &err,
            Error::CalibFile { path: Some(p), source: CalibFileError::UnsupportedSchema { found: 7, supported: 1 } }
                if p == &path
        ),
        "{err:?}"
    );
    assert!(err.to_string().starts_with(&format!("{}: schema version 7", path.display())), "{err}");
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/calib").join(name)
}

/// Largest difference between the homogeneous matrices of two transforms.
fn differ(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>) -> f64 {
    (a.to_homogeneous() - b.to_homogeneous()).amax()
}

#[test]
fn named_transforms_resolve_along_the_frame_graph() {
    let file = CalibrationFile::load(fixture("frames_v1.yaml")).unwrap();
    let gripper_from_left = file.transforms[0].isometry();
    let gripper_from_base = file.transforms[1].isometry();
    let right_from_rig = file.cam_from_rig("right").unwrap();
    // base_from_left = base_from_gripper * gripper_from_left: one entry inverted, one composed.
    let base_from_left = gripper_from_base.inverse() * gripper_from_left;
    assert!(differ(&file.transform("base", "left").unwrap(), &base_from_left) < 1e-12);
    assert!(differ(&file.transform("left", "base").unwrap(), &base_from_left.inverse()) < 1e-12);
    assert!(differ(&file.transform("right", "rig").unwrap(), &right_from_rig) < 1e-15);
    // This file's left camera has no cam_from_rig, so nothing joins it to the rig ...
    let err = file.transform("base", "right").unwrap_err();
    assert!(err.to_string().contains("frames reached from right: rig, right"), "{err}");
    // ... with one, base_from_right = base_from_left * left_from_rig * rig_from_right.
    let mut rig = file.clone();
    let left_from_rig = nalgebra::Isometry3::translation(0.05, 0.0, 0.0);
    rig.cameras[0].cam_from_rig = Some(rigcal::transform::RigidFile::from(&left_from_rig));
    let base_from_right = base_from_left * left_from_rig * right_from_rig.inverse();
    assert!(differ(&rig.transform("base", "right").unwrap(), &base_from_right) < 1e-12);
    // Written and read back, the section is unchanged; a file without it (the older form) has none.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.yaml");
    file.save(&path).unwrap();
    assert_eq!(CalibrationFile::load(&path).unwrap().transforms, file.transforms);
    assert!(CalibrationFile::load(golden()).unwrap().transforms.is_empty());
}

#[test]
fn missing_and_unknown_frames_and_bad_rotations_are_named() {
    let file = CalibrationFile::load(fixture("frames_v1.yaml")).unwrap();
    let err = file.transform("world", "left").unwrap_err();
    assert!(matches!(&err, Error::CalibFile { source: CalibFileError::UnknownFrame { .. }, .. }), "{err}");
    assert!(err.to_string().contains("no frame 'world'") && err.to_string().contains("gripper"), "{err}");
    let mut lonely = file.clone();
    lonely.transforms.push(rigcal::calibfile::TransformEntry::new(
        "board",
        "joint6",
        &nalgebra::Isometry3::identity(),
        None,
    ));
    let err = lonely.transform("board", "base").unwrap_err();
    assert!(err.to_string().contains("no chain of transforms gives board_from_base"), "{err}");
    let err = CalibrationFile::load(fixture("bad_transform_rotation.yaml")).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("bad_transform_rotation.yaml") && text.contains("gripper_from_left"), "{text}");
    assert!(text.contains("not a rotation"), "{text}");
}
