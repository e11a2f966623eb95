//! `rigcal project` and `rigcal unproject`: points to pixels and back through cameras of several models, invalid
//! points, bad lines named, standard input.

mod common;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{rigcal, text};
use nalgebra::Vector3;
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
use rigcal::camera::{Camera, ModelKind};

/// Models whose registry examples go into the test file, one camera each, named after the model.
const MODELS: &[&str] = &["pinhole-radtan5", "kannala-brandt", "double-sphere", "eucm", "mei", "fov", "equiangular"];

/// A calibration file with the first registry example of every model of [`MODELS`].
fn camera_file(dir: &Path) -> PathBuf {
    let cameras = MODELS
        .iter()
        .map(|name| {
            let kind = ModelKind::from_name(name).unwrap();
            let e = &kind.info().examples[0];
            CameraEntry::new(name, &Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap(), None, None)
        })
        .collect();
    let file = CalibrationFile::new(cameras, Provenance::now(None, 0, 0, 0.0));
    let path = dir.join("cams.yaml");
    file.save(&path).unwrap();
    path
}

/// Parses `N` numbers of a line, `None` for `invalid`.
fn numbers(line: &str) -> Option<Vec<f64>> {
    (line != "invalid").then(|| line.split(' ').map(|x| x.parse().unwrap()).collect())
}

/// Runs `rigcal` with `stdin` as its standard input.
fn rigcal_stdin(args: &[&str], stdin: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigcal"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn project_then_unproject_gives_the_directions_back() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    // Directions within 60 degrees of the axis (every model of the file images them), at several distances.
    let mut dirs = Vec::new();
    for i in 0..7 {
        for j in 0..5 {
            let (theta, phi) = (i as f64 * 10f64.to_radians(), j as f64 * 1.3);
            dirs.push(Vector3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    let mut points = String::from("# x y z, metres\n\n");
    for (k, d) in dirs.iter().enumerate() {
        let p = d * (0.5 + k as f64 * 0.3);
        points += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    let pts = dir.path().join("points.txt");
    std::fs::write(&pts, &points).unwrap();
    for name in MODELS {
        let o = rigcal(&["project", calib.to_str().unwrap(), "--camera", name, "--points", pts.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let pixels = String::from_utf8(o.stdout).unwrap();
        assert_eq!(pixels.lines().count(), dirs.len(), "{name}: {pixels}");
        assert!(!pixels.contains("invalid") && !pixels.contains("NaN"), "{name}: {pixels}");
        let px_file = dir.path().join(format!("{name}.px"));
        std::fs::write(&px_file, &pixels).unwrap();
        let o =
            rigcal(&["unproject", calib.to_str().unwrap(), "--camera", name, "--pixels", px_file.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let rays = String::from_utf8(o.stdout).unwrap();
        assert_eq!(rays.lines().count(), dirs.len(), "{name}");
        for (line, d) in rays.lines().zip(&dirs) {
            let r = numbers(line).unwrap_or_else(|| panic!("{name}: invalid ray for {d:?}"));
            let r = Vector3::new(r[0], r[1], r[2]);
            assert!((r.norm() - 1.0).abs() < 1e-12 && (r - d).norm() < 1e-12, "{name}: {r:?} vs {d:?}");
        }
    }
}

#[test]
fn points_outside_the_domain_are_invalid() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let pts = dir.path().join("points.txt");
    // In front, behind, at the centre of projection.
    std::fs::write(&pts, "0 0 1\n0.1 0.2 -1\n0 0 0\n").unwrap();
    let o =
        rigcal(&["project", calib.to_str().unwrap(), "--camera", "pinhole-radtan5", "--points", pts.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    // radtan5 example: cx 342.37, cy 235.53.
    assert_eq!(lines, ["342.37 235.53", "invalid", "invalid"], "{out}");
    // A pixel far outside what a fisheye's model inverts: invalid too, never NaN.
    let px = dir.path().join("pixels.txt");
    std::fs::write(&px, "320 240\n1e9 1e9\n").unwrap();
    let o =
        rigcal(&["unproject", calib.to_str().unwrap(), "--camera", "double-sphere", "--pixels", px.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(!out.contains("NaN") && out.lines().nth(1) == Some("invalid"), "{out}");
}

#[test]
fn bad_lines_are_named_and_nothing_is_printed() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let pts = dir.path().join("points.txt");
    for (content, line) in [("0 0 1\n# c\n1 2\n", "line 3"), ("0 0 1\n0 0 zwei\n", "line 2"), ("inf 0 1\n", "line 1")] {
        std::fs::write(&pts, content).unwrap();
        let o = rigcal(&["project", calib.to_str().unwrap(), "--camera", "mei", "--points", pts.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(o.stdout.is_empty(), "printed before the error: {}", text(&o));
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(err.contains("points.txt") && err.contains(line), "{err}");
    }
    // An unknown camera names the file's cameras; a missing input file is named.
    let o = rigcal(&["project", calib.to_str().unwrap(), "--camera", "cam9", "--points", pts.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cam9") && text(&o).contains("kannala-brandt"), "{}", text(&o));
    let o = rigcal(&["unproject", calib.to_str().unwrap(), "--camera", "mei", "--pixels", "/nonexistent/px.txt"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("/nonexistent/px.txt"), "{}", text(&o));
}

#[test]
fn dash_reads_standard_input() {
    let dir = tempfile::tempdir().unwrap();
    let calib = camera_file(dir.path());
    let c = calib.to_str().unwrap();
    let o = rigcal_stdin(&["unproject", c, "--camera", "equiangular", "--pixels", "-"], "320.3 239.1\n");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), "0 0 1\n");
    let o = rigcal_stdin(&["project", c, "--camera", "kannala-brandt", "--points", "-"], "0 0 2\n");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), "320.5 239\n");
    // A bad line on stdin is named as such.
    let o = rigcal_stdin(&["project", c, "--camera", "kannala-brandt", "--points", "-"], "0 0 2\n1 2 3 4\n");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("<stdin>") && err.contains("line 2"), "{err}");
}
