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

/// A rig file of the renderer's true cameras (no rectification in it).
fn truth_rig_file(set: &std::path::Path, out: &std::path::Path) -> rigcal::calibfile::CalibrationFile {
    use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
    let truth = rigcal::synth::load_truth(&set.join("ground_truth.json")).unwrap();
    let cameras = truth
        .cameras
        .iter()
        .map(|c| CameraEntry::new(&c.name, &c.camera().unwrap(), None, Some(&c.cam_from_rig.to_isometry())))
        .collect();
    let file = CalibrationFile::new(cameras, Provenance::now(None, 0, 0, 0.0));
    file.save(out).unwrap();
    file
}

#[test]
fn rendered_fisheye_pair_is_rectified_equirectangular_and_perspective() {
    use nalgebra::{Point3, Vector2};
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    // Two circular 185-degree Kannala-Brandt fisheyes 12 cm apart, toed in by 3 degrees.
    let o = rigcal(&[
        "synth",
        "-o",
        set.to_str().unwrap(),
        "--cameras",
        "2",
        "--baseline",
        "0.12",
        "--toe-in",
        "3",
        "--model",
        "kannala-brandt",
        "--size",
        "640x640",
        "--params",
        "190,190.5,319.2,320.3,0.01,-0.004,0.0008,-0.0001",
        "--views",
        "2",
        "--subsamples",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let rig = dir.path().join("rig.yaml");
    let file = truth_rig_file(&set, &rig);
    let (c0, c1) = (format!("cam0={}", set.join("cam0").display()), format!("cam1={}", set.join("cam1").display()));
    let out = dir.path().join("eq");
    let run = |extra: &[&str], out: &std::path::Path| {
        let mut args = vec!["rectify", rig.to_str().unwrap(), &c0, &c1, "-o", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        rigcal(&args)
    };
    let o = run(&["--projection", "equirectangular", "--size", "720x640"], &out);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("720x640, equirectangular, field of view 180.00 deg"), "{}", text(&o));
    assert!(text(&o).contains("2 as 8-bit"), "{}", text(&o));
    // The images show what the sources show: at the centre of every square (flat grey) of both views, the
    // rectified image's grey level is the source's at the point's source pixel, and the two cameras' rectified
    // positions of one square centre share a row.
    let truth = rigcal::synth::load_truth(&set.join("ground_truth.json")).unwrap();
    let options = rigcal::rectify::RectifyOptions {
        size: Some((720, 640)),
        ..rigcal::rectify::RectifyOptions::default_for(rigcal::rectify::StereoProjection::Equirectangular)
    };
    let pair = rigcal::pipeline::rectify::pair(&file, &rig, None, Some(&options)).unwrap();
    let rect = &pair.rectification;
    let board = truth.board();
    let (mut compared, mut worst_row) = (0, 0f64);
    for view in 0..2 {
        let mut rows = Vec::new();
        for (i, cam) in pair.cameras.iter().enumerate() {
            let name = format!("cam{i}");
            let src = rigcal::imageio::load_grey(&set.join(&name).join(format!("view_00{view}.png"))).unwrap();
            let dst = rigcal::imageio::load_grey(&out.join(&name).join(format!("view_00{view}.png"))).unwrap();
            assert_eq!((dst.width, dst.height), (720, 640));
            let cam_from_board = truth.cam_from_board(view, i).unwrap();
            let mut per_square = Vec::new();
            for r in 0..board.rows - 1 {
                for c in 0..board.cols - 1 {
                    let p = Point3::new((c as f64 + 0.5) * board.square, (r as f64 + 0.5) * board.square, 0.0);
                    let s = cam.project(&(cam_from_board * p).coords).unwrap();
                    let d = rect.rectify_point(cam, i, &s).unwrap();
                    per_square.push(d);
                    let inside =
                        |q: &Vector2<f64>, w: f64, h: f64| q.x > 2.0 && q.y > 2.0 && q.x < w - 3.0 && q.y < h - 3.0;
                    // Only where the source is flat around the point (squares far off axis are a few pixels).
                    let around: Vec<f64> = [(-1.5, -1.5), (1.5, -1.5), (-1.5, 1.5), (1.5, 1.5), (0.0, 0.0)]
                        .iter()
                        .map(|(du, dv)| src.bilinear(s.x + du, s.y + dv))
                        .collect();
                    let flat = around.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                        - around.iter().cloned().fold(f64::INFINITY, f64::min)
                        < 8.0;
                    if flat && inside(&s, 640.0, 640.0) && inside(&d, 720.0, 640.0) {
                        let (a, b) = (src.bilinear(s.x, s.y), dst.bilinear(d.x, d.y));
                        assert!((a - b).abs() < 12.0, "view {view} camera {i} square {c},{r}: {a} vs {b}");
                        compared += 1;
                    }
                }
            }
            rows.push(per_square);
        }
        for (a, b) in rows[0].iter().zip(&rows[1]) {
            worst_row = worst_row.max((a.y - b.y).abs());
        }
    }
    assert!(compared > 40, "{compared}");
    assert!(worst_row < 1e-6, "{worst_row}");

    // Perspective by default: alpha does not apply to a circular fisheye, so 120 degrees, and a note says so.
    let o = run(&[], &dir.path().join("persp"));
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("perspective, field of view 120.00 deg") && t.contains("alpha 0 does not apply"), "{t}");
    let o = run(&["--fov", "100"], &dir.path().join("persp100"));
    assert!(o.status.success() && text(&o).contains("field of view 100.00 deg"), "{}", text(&o));
    // Asked for, alpha is refused with the reason; alpha with equirectangular, and an impossible field, too.
    for (extra, what) in [
        (&["--alpha", "0"][..], "does not unproject"),
        (&["--projection", "equirectangular", "--alpha", "0.5"][..], "alpha applies to perspective"),
        (&["--projection", "equirectangular", "--fov", "200"][..], "at most 180"),
        (&["--fov", "180"][..], "below 180"),
        (&["--projection", "cylinder"][..], "cylinder"),
    ] {
        let o = run(extra, &dir.path().join("bad"));
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(what), "{extra:?}: {}", text(&o));
    }
}
