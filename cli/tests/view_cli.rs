//! `rigcal view`: the report's contract fields, the tiles' bound at every pixel, the `.npy` map against the
//! library's exact map, viewed images, and the refusals (a view the camera cannot see, bad flags) with no output.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_no_panic, rigcal, text};
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
use rigcal::camera::{Camera, ModelKind};
use rigcal::rectify::{Projection, UndistortMap, View};

/// The ros-fisheye-8x6 lens (the registry's second Kannala-Brandt example) as `fish`, and a pinhole as `pin`.
fn cameras() -> Vec<(&'static str, Camera)> {
    let kb = ModelKind::KannalaBrandt.info().examples[1];
    let pin = ModelKind::PinholeK1k2.info().examples[0];
    vec![
        ("fish", Camera::new(ModelKind::KannalaBrandt, kb.params.to_vec(), kb.width, kb.height).unwrap()),
        ("pin", Camera::new(ModelKind::PinholeK1k2, pin.params.to_vec(), pin.width, pin.height).unwrap()),
    ]
}

fn camera_file(dir: &Path) -> PathBuf {
    let entries = cameras().iter().map(|(n, c)| CameraEntry::new(n, c, None, None)).collect();
    let path = dir.join("cams.yaml");
    CalibrationFile::new(entries, Provenance::now(None, 0, 0, 0.0)).save(&path).unwrap();
    path
}

/// Reads a `(h, w, 2)` float32 `.npy` written by `rigcal view`.
fn read_npy(path: &Path) -> (usize, usize, Vec<f32>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + hl]).unwrap();
    assert!(header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"), "{header}");
    let shape = header.split("'shape': (").nth(1).unwrap().split(')').next().unwrap();
    let dims: Vec<usize> =
        shape.split(',').map(|s| s.trim()).filter(|s| !s.is_empty()).map(|s| s.parse().unwrap()).collect();
    assert_eq!(dims.len(), 3);
    assert_eq!(dims[2], 2);
    let data = b[10 + hl..].chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect::<Vec<_>>();
    assert_eq!(data.len(), dims[0] * dims[1] * 2);
    (dims[0], dims[1], data)
}

#[test]
fn a_perspective_view_reports_tiles_within_the_bound_and_writes_the_map_they_evaluate_to() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let (report, npy) = (dir.path().join("view.json"), dir.path().join("map.npy"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let o = rigcal(&[
        "view",
        &s(&calib),
        "--camera",
        "fish",
        "--projection",
        "perspective",
        "--fov",
        "120",
        "--size",
        "960x540",
        "--yaw",
        "-10",
        "--pitch",
        "5",
        "--max-error",
        "0.02",
        "--report",
        &s(&report),
        "--map-out",
        &s(&npy),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let out = &r["output"];
    assert_eq!((out["width"].as_u64(), out["height"].as_u64()), (Some(960), Some(540)));
    assert_eq!(out["K"][0][2].as_f64(), Some(479.5));
    assert_eq!(out["R"].as_array().unwrap().len(), 3);
    let t = &r["tiles"];
    for key in ["grid", "order", "max_error_px", "rms_error_px", "memory_bytes", "build_ms"] {
        assert!(!t[key].is_null(), "tiles.{key} missing: {t}");
    }
    assert!(t["max_error_px"].as_f64().unwrap() <= 0.02, "{t}");
    let dense = &r["dense"];
    assert_eq!(dense["memory_bytes"].as_u64(), Some(960 * 540 * 8));
    assert!(dense["build_ms"].as_f64().unwrap() > 0.0);
    assert!(t["memory_bytes"].as_u64().unwrap() * 50 < dense["memory_bytes"].as_u64().unwrap());
    // The map file is what the tiles evaluate to: within the bound of the library's exact map of the same view.
    let (h, w, data) = read_npy(&npy);
    assert_eq!((h, w), (540, 960));
    let cam = &cameras()[0].1;
    let view = View::new(Projection::Perspective, 120.0, 960, 540, -10.0, 5.0, 0.0).unwrap();
    let exact = UndistortMap::exact(cam, &view).unwrap();
    let worst = (0..w * h)
        .map(|i| ((data[2 * i] - exact.map_x[i]) as f64).hypot((data[2 * i + 1] - exact.map_y[i]) as f64))
        .fold(0.0, f64::max);
    assert!(worst <= 0.02, "npy map {worst} px from the exact one");
}

#[test]
fn images_seen_through_an_equirectangular_view_are_written_with_the_unseen_part_reported() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let img = dir.path().join("fish.png");
    let grey = rigcal::imageio::GreyImage {
        width: 800,
        height: 503,
        data: (0usize..800 * 503).map(|i| (i % 800) as f32 * 0.3).collect(),
    };
    rigcal::imageio::save_grey_png(&img, &grey).unwrap();
    let (report, out_dir) = (dir.path().join("v.json"), dir.path().join("out"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let o = rigcal(&[
        "view",
        &s(&calib),
        "--camera",
        "fish",
        "--projection",
        "equirectangular",
        "--fov",
        "240",
        "--size",
        "480x200",
        "--report",
        &s(&report),
        &s(&img),
        "--out-dir",
        &s(&out_dir),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("sees no pixel"), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r["output"]["K"].is_null(), "only a perspective view has K");
    let seen = r["output"]["seen_fraction"].as_f64().unwrap();
    assert!(seen > 0.3 && seen < 1.0, "{seen}");
    let written = rigcal::imageio::load_grey(&out_dir.join("fish.png")).unwrap();
    assert_eq!((written.width, written.height), (480, 200));
}

#[test]
fn views_the_camera_cannot_see_and_bad_flags_are_refused_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let report = dir.path().join("view.json");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (c, r) = (s(&calib), s(&report));
    let cases: &[(&[&str], &str)] = &[
        (&["--camera", "pin", "--fov", "60", "--size", "64x48", "--yaw", "120"], "does not see the view's axis"),
        (&["--camera", "pin", "--fov", "180", "--size", "64x48"], "field of view"),
        (&["--camera", "nope", "--fov", "60", "--size", "64x48"], "nope"),
        (&["--fov", "60", "--size", "64x48"], "--camera"),
        (&["--camera", "pin", "--fov", "60", "--size", "64x48", "--projection", "fisheye"], "fisheye"),
        (&["--camera", "pin", "--fov", "60", "--size", "64x48", "--max-error", "0"], "--max-error"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["view", c.as_str()];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--report", r.as_str()]);
        let o = rigcal(&all);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: expected '{needle}' in {}", text(&o));
        assert!(!report.exists(), "{args:?} left a report");
    }
}
