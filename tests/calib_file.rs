//! The calibration file: golden files, round trips, bad files.

use rigcal::camera::housing::Port;
use std::path::Path;

use rigcal::calibfile::{load, save, CalibrationFile, CameraEntry, Provenance, ProvenanceBoard, SCHEMA_VERSION};
use rigcal::camera::{Camera, ModelKind};
use rigcal::Error;

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/calib").join(name)
}

/// The file of the golden fixture, built in code.
fn golden() -> CalibrationFile {
    let cam = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![536.07, 536.01, 342.37, 235.53, -0.2651, -0.0466, 0.00183, -0.00031, 0.2522],
        640,
        480,
    )
    .unwrap();
    let std = [0.81, 0.79, 0.52, 0.47, 0.0041, 0.052, 0.00012, 0.00011, f64::NAN];
    let right =
        Camera::new(ModelKind::PinholeK1k2Skew, vec![832.5, 832.53, 303.959, 206.585, 0.2045, -0.228, 0.19], 640, 480)
            .unwrap();
    let rig = nalgebra::Isometry3::translation(-0.1, 0.0, 0.0);
    CalibrationFile {
        rigcal_calibration: SCHEMA_VERSION,
        cameras: vec![
            CameraEntry::new("left", &cam, Some(&std), None),
            CameraEntry::new("right", &right, None, Some(&rig)),
        ],
        provenance: Provenance {
            rigcal_version: "0.1.0".into(),
            date: "2026-12-12T07:40:00Z".into(),
            board: Some(ProvenanceBoard { cols: 9, rows: 6, square: 0.03 }),
            views_used: 13,
            views_total: 13,
            rms_px: 0.391,
        },
        rectification: Vec::new(),
        transforms: Vec::new(),
    }
}

#[test]
fn golden_file_is_written_byte_for_byte() {
    let text = golden().to_yaml().unwrap();
    let path = fixture("golden_v1.yaml");
    if std::env::var_os("RIGCAL_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let expected = std::fs::read_to_string(&path).expect("fixtures/calib/golden_v1.yaml (RIGCAL_BLESS=1 writes it)");
    assert_eq!(text, expected);
}

#[test]
fn golden_file_loads_back() {
    let file = load(&fixture("golden_v1.yaml")).unwrap();
    assert_eq!(file, golden());
    let cam = file.camera("left").unwrap();
    assert_eq!(cam.param("k3"), Some(0.2522));
    assert!(file.cameras[0].std.as_ref().unwrap().get("k3").is_none());
    assert_eq!(file.camera("right").unwrap().model, ModelKind::PinholeK1k2Skew);
    assert!(file.camera("middle").is_err());
}

#[test]
fn save_then_load_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("camera.yaml");
    let mut file = golden();
    file.cameras[0].params.0[0].1 = 536.0712345678901;
    save(&path, &file).unwrap();
    assert_eq!(load(&path).unwrap(), file);
}

#[test]
fn bad_files_are_refused_with_the_file_named() {
    for (name, needle) in [
        ("bad_version.yaml", "schema version 2"),
        ("bad_missing_param.yaml", "parameter k3"),
        ("bad_unknown_model.yaml", "unknown camera model"),
        ("bad_extra_param.yaml", "no parameter 'k9'"),
        ("bad_syntax.yaml", "not a rigcal calibration file"),
    ] {
        let path = fixture(name);
        let err = load(&path).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::CalibFile { .. }), "{name}: {msg}");
        assert!(msg.contains(name) && msg.contains(needle), "{name}: {msg}");
    }
}

#[test]
fn an_alias_bomb_a_huge_file_and_a_wrong_sized_matrix_are_refused() {
    use rigcal::error::CalibFileError;
    let dir = tempfile::tempdir().unwrap();
    // The "billion laughs": 9^9 strings if the aliases were expanded; serde-saphyr's budget stops it.
    let mut text =
        String::from("a0: &a0 [\"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\"]\n");
    for i in 1..10 {
        text.push_str(&format!("a{i}: &a{i} [{}]\n", vec![format!("*a{}", i - 1); 9].join(", ")));
    }
    let bomb = dir.path().join("bomb.yaml");
    std::fs::write(&bomb, &text).unwrap();
    let start = std::time::Instant::now();
    let e = load(&bomb).unwrap_err();
    assert!(
        matches!(&e, Error::CalibFile { source: CalibFileError::Syntax(_), .. }) && e.to_string().contains("bomb.yaml"),
        "{e}"
    );
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
    // A sparse 1 GB file: refused from its size, before reading.
    let huge = dir.path().join("huge.yaml");
    std::fs::File::create(&huge).unwrap().set_len(1 << 30).unwrap();
    let e = load(&huge).unwrap_err();
    assert!(
        matches!(&e, Error::CalibFile { source: CalibFileError::TooLarge { bytes, .. }, .. } if *bytes == 1 << 30),
        "{e}"
    );
    assert!(e.to_string().contains("huge.yaml"), "{e}");
    // A rotation of two rows in a camera's cam_from_rig: the place is named.
    let text = std::fs::read_to_string(fixture("golden_v1.yaml")).unwrap();
    let rows = "    - - 0.0\n      - 0.0\n      - 1.0\n    t:";
    assert!(text.contains(rows));
    let bad = dir.path().join("two_rows.yaml");
    std::fs::write(&bad, text.replace(rows, "    t:")).unwrap();
    let e = load(&bad).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(e.contains("two_rows.yaml") && e.contains("line") && e.contains("length 2"), "{e}");
    // Not UTF-8.
    let bin = dir.path().join("binary.yaml");
    std::fs::write(&bin, b"rigcal_calibration: 1\n\xff\xfe").unwrap();
    let e = load(&bin).unwrap_err().to_string();
    assert!(e.contains("binary.yaml") && e.contains("not UTF-8"), "{e}");
}

#[test]
fn an_unwritable_path_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing_dir/camera.yaml");
    assert!(save(&path, &golden()).is_err());
    assert!(!path.exists());
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| e.unwrap().file_name() == "missing_dir"));
}

/// A camera behind a flat port (issue 11): the housing goes through the file, the consumer gets rays in water
/// from the port's outer surface, `n_water` defaults to 1.333, and a bad or unknown housing is refused naming the
/// camera.
#[test]
fn a_flat_port_housing_goes_through_the_file_and_gives_rays_in_water() {
    use rigcal::calibfile::HousingEntry;
    use rigcal::camera::housing::FlatPort;
    let mut file = golden();
    let port = FlatPort::new(nalgebra::Vector3::new(0.0, 0.01, 1.0), 0.015, 0.01, 1.0, 1.49, 1.34).unwrap();
    file.cameras[0].housing = Some(HousingEntry::flat(&port));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wet.yaml");
    file.save(&path).unwrap();
    let back = CalibrationFile::load(&path).unwrap();
    let cam = back.housed_camera("left").unwrap();
    assert_eq!(cam.port, Some(Port::Flat(port)));
    let px = nalgebra::Vector2::new(600.0, 40.0);
    let ray = cam.unproject(&px).unwrap();
    assert!((port.normal.dot(&ray.origin) - 0.025).abs() < 1e-15, "the ray starts on the outer surface");
    assert!((cam.project(&ray.at(2.0)).unwrap() - px).norm() < 1e-7);
    // A camera without a housing is the camera itself.
    assert_eq!(back.housed_camera("right").unwrap().port, None);
    // Defaults, and refusals.
    let text = std::fs::read_to_string(&path).unwrap();
    let defaulted: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("n_water:") && !l.trim_start().starts_with("n_inside:"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(defaulted, text);
    let f = CalibrationFile::from_yaml(&defaulted, &path).unwrap();
    let Some(Port::Flat(p)) = f.housed_camera("left").unwrap().port else { panic!("a flat port") };
    assert_eq!((p.n_inside, p.n_water), (1.0, 1.333));
    let bad = text.replace("distance: 0.015", "distance: -0.015");
    let e = CalibrationFile::from_yaml(&bad, &path).unwrap_err().to_string();
    assert!(e.contains("left") && e.contains("distance = -0.015"), "{e}");
    // A dome entry with a flat port's fields is refused.
    let dome = text.replace("type: flat", "type: dome");
    let e = CalibrationFile::from_yaml(&dome, &path).unwrap_err().to_string();
    assert!(e.contains("normal"), "{e}");
}

/// A dome port goes through the file; a camera centre outside its dome is refused naming the camera.
#[test]
fn a_dome_port_housing_goes_through_the_file_and_gives_rays_in_water() {
    use rigcal::calibfile::HousingEntry;
    use rigcal::camera::DomePort;
    let mut file = golden();
    let dome = DomePort::new(nalgebra::Vector3::new(0.001, 0.0, 0.004), 0.05, 0.006, 1.0, 1.49, 1.333).unwrap();
    file.cameras[0].housing = Some(HousingEntry::of(&Port::Dome(dome)));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dome.yaml");
    file.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("type: dome") && text.contains("radius: 0.05"), "{text}");
    let back = CalibrationFile::load(&path).unwrap();
    let cam = back.housed_camera("left").unwrap();
    assert_eq!(cam.port, Some(Port::Dome(dome)));
    let px = nalgebra::Vector2::new(600.0, 40.0);
    let ray = cam.unproject(&px).unwrap();
    assert!(((ray.origin - dome.centre).norm() - 0.056).abs() < 1e-12, "the ray starts on the outer surface");
    assert!((cam.project(&ray.at(2.0)).unwrap() - px).norm() < 1e-7);
    let outside = text.replace("radius: 0.05", "radius: 0.003");
    let e = CalibrationFile::from_yaml(&outside, &path).unwrap_err().to_string();
    assert!(e.contains("left") && e.contains("outside its dome"), "{e}");
}
