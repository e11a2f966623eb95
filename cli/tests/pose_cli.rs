//! `rigcal pose two-circles`: renders of seed 000's scene through a calibration file's fisheye, the report, and
//! the bad inputs (an image of another size, a target with a negative radius, an image without the target).

mod common;

use common::{assert_no_panic, fixture, rigcal, text};
use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance};
use rigcal_pose::run::PoseReport;
use rigcal_pose::scene::{
    camera_above, equiangular_seed003, fisheye_180, random_ring_view, render_seed000, render_seed003, SEED000_TARGET,
    SEED003_TARGET,
};

#[test]
fn pose_two_circles_writes_the_report_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let camera = fisheye_180();
    let calib = dir.path().join("fisheye.yaml");
    CalibrationFile::new(vec![CameraEntry::new("cam0", &camera, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&calib)
        .unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let pose = camera_above(5.0, 0.15, 1.0, 0.4, [0.5, 0.2]);
    let img = render_seed000(&camera, &pose, &SEED000_TARGET, 1);
    rigcal::imageio::save_grey_png(&images.join("a_target.png"), &img).unwrap();
    let away = camera_above(5.0, 0.0, 0.0, 0.0, [40.0, 0.0]);
    rigcal::imageio::save_grey_png(&images.join("b_empty.png"), &render_seed000(&camera, &away, &SEED000_TARGET, 2))
        .unwrap();
    let report = dir.path().join("poses.json");
    let target = fixture("targets/two-circles.yaml");
    let args = |imgs: &str, target: &str| {
        vec![
            "pose".to_string(),
            "two-circles".into(),
            "--calib".into(),
            calib.display().to_string(),
            "--target".into(),
            target.to_string(),
            imgs.to_string(),
            "--report".into(),
            report.display().to_string(),
        ]
    };
    let run = |a: Vec<String>| rigcal(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let o = run(args(images.to_str().unwrap(), target.to_str().unwrap()));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("1 of 2 images"), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r.images.len(), 2);
    assert!(r.images[0].found && !r.images[1].found && !r.images[1].warnings.is_empty());
    assert!(r.images[1].cam_from_target.is_none());
    let got = r.images[0].cam_from_target.unwrap();
    let t = pose.translation.vector;
    let err = ((got.t[0] - t.x).powi(2) + (got.t[1] - t.y).powi(2) + (got.t[2] - t.z).powi(2)).sqrt();
    assert!(err < 0.1, "translation error {err} m");
    let raw: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(raw["images"][0]["cam_from_target"]["R"].is_array() && raw["images"][0]["ms"].is_number());

    // An image of another size: an error naming the image and the calibration file.
    let small = dir.path().join("small.png");
    rigcal::imageio::save_grey_png(&small, &rigcal::imageio::GreyImage::new(640, 480, 30.0)).unwrap();
    let o = run(args(small.to_str().unwrap(), target.to_str().unwrap()));
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("small.png") && t.contains("fisheye.yaml") && t.contains("1024x1024"), "{t}");
    assert_no_panic(&o);

    // A target with a negative radius: an error naming the target file.
    let bad = dir.path().join("negative.yaml");
    std::fs::write(&bad, "type: two-circles\nbig_radius: 0.3\nsmall_radius: -0.15\nspacing: 0.8\n").unwrap();
    let o = run(args(images.to_str().unwrap(), bad.to_str().unwrap()));
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("negative.yaml") && t.contains("small_radius"), "{t}");
    assert_no_panic(&o);
}

/// Issue 13, item 4: the estimator on the file that `rigcal calibrate` wrote for the rendering camera (not on the
/// renderer's true parameters): `rigcal synth` renders 12 checkerboard views through seed 000's fisheye,
/// `rigcal calibrate` fits a `kannala-brandt` camera to them, and `rigcal pose two-circles` reads that file for
/// renders of the two circles at 5 m.
#[test]
fn pose_two_circles_on_the_file_rigcal_calibrate_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let camera = fisheye_180();
    let calib = synth_and_calibrate(
        dir.path(),
        &camera,
        "1024x1024",
        "kannala-brandt",
        "0.05",
        "3",
        &["--blur", "0", "--subsamples", "2"],
        "kannala-brandt",
    );

    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let poses = [
        camera_above(5.0, 0.10, 0.5, 0.3, [0.3, 0.4]),
        camera_above(5.0, 0.20, 2.5, 1.9, [0.6, -0.5]),
        camera_above(5.0, 0.25, 4.0, -1.0, [0.1, 0.8]),
    ];
    for (k, pose) in poses.iter().enumerate() {
        let img = render_seed000(&camera, pose, &SEED000_TARGET, 10 + k as u64);
        rigcal::imageio::save_grey_png(&images.join(format!("{k}.png")), &img).unwrap();
    }
    let report = dir.path().join("poses.json");
    let o = rigcal(&[
        "pose",
        "two-circles",
        "--calib",
        calib.to_str().unwrap(),
        "--target",
        fixture("targets/two-circles.yaml").to_str().unwrap(),
        images.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for (entry, pose) in r.images.iter().zip(&poses) {
        assert!(entry.found, "{}: {:?}", entry.file, entry.warnings);
        let got = entry.cam_from_target.unwrap().to_isometry();
        // The camera's height above the plane: the plane's distance from the camera centre.
        let n = got.rotation * nalgebra::Vector3::z();
        let height = n.dot(&got.translation.vector);
        let n_true = pose.rotation * nalgebra::Vector3::z();
        eprintln!("{}: height {height:.4} m, normal error {:.2} deg", entry.file, n.angle(&n_true).to_degrees());
        assert!((height - 5.0).abs() < 0.03, "{}: height {height}", entry.file);
        assert!(n.angle(&n_true) < 2f64.to_radians());
    }
}

/// `rigcal pose led-ring` on colour renders of seed 003's scene through the equiangular camera's file: the ring
/// and the tail LED give the whole pose; without the tail LED the pose is flagged; a two-circles target file is
/// refused for the led-ring estimator.
#[test]
fn pose_led_ring_on_colour_images() {
    let dir = tempfile::tempdir().unwrap();
    let camera = equiangular_seed003();
    let calib = dir.path().join("equiangular.yaml");
    CalibrationFile::new(vec![CameraEntry::new("cam0", &camera, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&calib)
        .unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let mut rng = rigcal::rng::Rng::new(5);
    let pose = random_ring_view(&mut rng, 3.0, 0.6, 1.0);
    rigcal::imageio::save_rgb_png(
        &images.join("a_tail.png"),
        &render_seed003(&camera, &pose, &SEED003_TARGET, true, 1),
    )
    .unwrap();
    rigcal::imageio::save_rgb_png(
        &images.join("b_no_tail.png"),
        &render_seed003(&camera, &pose, &SEED003_TARGET, false, 2),
    )
    .unwrap();
    let report = dir.path().join("poses.json");
    let run = |target: &str| {
        rigcal(&[
            "pose",
            "led-ring",
            "--calib",
            calib.to_str().unwrap(),
            "--target",
            target,
            images.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ])
    };
    let o = run(fixture("targets/led-ring.yaml").to_str().unwrap());
    assert!(o.status.success(), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r.images[0].found && r.images[0].warnings.is_empty(), "{:?}", r.images[0].warnings);
    let got = r.images[0].cam_from_target.unwrap().to_isometry();
    assert!((got.translation.vector - pose.translation.vector).norm() < 0.03);
    let x_err = (got.rotation * nalgebra::Vector3::x()).angle(&(pose.rotation * nalgebra::Vector3::x()));
    assert!(x_err < 3f64.to_radians(), "yaw error {x_err}");
    assert!(r.images[1].found && r.images[1].warnings.iter().any(|w| w.contains("no tail LED")));
    let o = run(fixture("targets/two-circles.yaml").to_str().unwrap());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("two-circles.yaml") && text(&o).contains("led-ring estimator"), "{}", text(&o));
    assert_no_panic(&o);
}

/// Issue 13, item 4, for the LED ring: `rigcal synth` renders 12 checkerboard views through seed 003's
/// equiangular camera, `rigcal calibrate` fits an `equiangular` camera to them, and `rigcal pose led-ring` reads
/// that file for colour renders of the ring at 4 m.
#[test]
fn pose_led_ring_on_the_file_rigcal_calibrate_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let camera = equiangular_seed003();
    let calib = synth_and_calibrate(dir.path(), &camera, "640x480", "equiangular", "0.04", "4", &[], "equiangular");
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let mut rng = rigcal::rng::Rng::new(8);
    let poses: Vec<_> = (0..3).map(|_| random_ring_view(&mut rng, 4.0, 0.6, 1.0)).collect();
    for (k, pose) in poses.iter().enumerate() {
        let planes = render_seed003(&camera, pose, &SEED003_TARGET, true, 20 + k as u64);
        rigcal::imageio::save_rgb_png(&images.join(format!("{k}.png")), &planes).unwrap();
    }
    let report = dir.path().join("poses.json");
    let o = rigcal(&[
        "pose",
        "led-ring",
        "--calib",
        calib.to_str().unwrap(),
        "--target",
        fixture("targets/led-ring.yaml").to_str().unwrap(),
        images.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for (entry, pose) in r.images.iter().zip(&poses) {
        assert!(entry.found, "{}: {:?}", entry.file, entry.warnings);
        let got = entry.cam_from_target.unwrap().to_isometry();
        let dt = (got.translation.vector - pose.translation.vector).norm();
        let n_err = (got.rotation * nalgebra::Vector3::z()).angle(&(pose.rotation * nalgebra::Vector3::z()));
        eprintln!(
            "{}: position error {dt:.4} m, plane error {:.2} deg, {:?}",
            entry.file,
            n_err.to_degrees(),
            entry.warnings
        );
        assert!(dt < 0.04, "{}: position error {dt}", entry.file);
        if entry.warnings.is_empty() {
            assert!(n_err < 2f64.to_radians(), "{}: plane error {n_err}", entry.file);
        }
    }
}

/// `rigcal pose cable` (issue 14, item 1): `lines.json` with the cable's line on the floor, its angle and offset;
/// an image without a cable is `found: false`; a height that is not positive is an error.
#[test]
fn pose_cable_writes_lines_json() {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};
    use rigcal_pose::render::{render, Look};
    let dir = tempfile::tempdir().unwrap();
    let camera = fisheye_180();
    let calib = dir.path().join("fisheye.yaml");
    CalibrationFile::new(vec![CameraEntry::new("cam0", &camera, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&calib)
        .unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    // A 30 mm cable 5 m below at 30 degrees, 0.4 m from the nadir; and a bare floor.
    let (angle, offset) = (30f64.to_radians(), 0.4);
    let n = Vector2::new(-angle.sin(), angle.cos());
    let cable = move |x: f64, y: f64| if (n.dot(&Vector2::new(x, y)) - offset).abs() < 0.015 { 40.0 } else { 170.0 };
    let floor = Isometry3::from_parts(Translation3::new(0.0, 0.0, 5.0), UnitQuaternion::identity());
    let look = Look { subsamples: 4, blur: 0.8, noise: 2.0, seed: 5 };
    rigcal::imageio::save_grey_png(&images.join("a_cable.png"), &render(&camera, &floor, &cable, 170.0, &look))
        .unwrap();
    let bare = |_: f64, _: f64| 170.0;
    rigcal::imageio::save_grey_png(&images.join("b_bare.png"), &render(&camera, &floor, &bare, 170.0, &look)).unwrap();
    let report = dir.path().join("lines.json");
    let (c, i, r) = (calib.to_str().unwrap(), images.to_str().unwrap(), report.to_str().unwrap());
    let o = rigcal(&["pose", "cable", "--calib", c, "--height", "5", i, "--report", r]);
    assert_no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    let lines: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let first = &lines["images"][0];
    assert_eq!(first["found"], true, "{first}");
    assert!((first["angle_rad"].as_f64().unwrap() - angle).abs() < 0.01, "{first}");
    assert!((first["intercept_m"].as_f64().unwrap() - offset).abs() < 0.01, "{first}");
    assert_eq!(first["line_in_cam"]["point"][2], 5.0);
    assert_eq!(lines["images"][1]["found"], false);
    assert!(lines["images"][1]["angle_rad"].is_null());
    let o = rigcal(&["pose", "cable", "--calib", c, "--height", "-5", i, "--report", r]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--height -5"), "{}", text(&o));
}

/// Issue 14, item 5, for the cable: `rigcal pose cable` on the files `rigcal calibrate` wrote for item 1's two
/// cameras (seed 000's fisheye, `kannala-brandt`, and a 1024x768 pinhole with radtan distortion; 12 rendered board
/// views each), not on the renderer's true parameters: five cables 5 m below at angles from -70 to 70 degrees and
/// offsets up to 1.2 m, each found within 0.5 degree and 2 cm (item 1's bounds on the mean).
#[test]
fn pose_cable_on_the_file_rigcal_calibrate_wrote() {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};
    use rigcal_pose::render::{render, Look};
    let pinhole = rigcal::camera::Camera::new(
        rigcal::camera::ModelKind::PinholeRadtan5,
        vec![800.0, 800.0, 511.5, 383.5, -0.12, 0.05, 0.0003, -0.0002, 0.0],
        1024,
        768,
    )
    .unwrap();
    let cameras = [(fisheye_180(), "1024x1024", "kannala-brandt"), (pinhole, "1024x768", "pinhole-radtan5")];
    for (camera, size, model) in cameras {
        let dir = tempfile::tempdir().unwrap();
        let calib = synth_and_calibrate(
            dir.path(),
            &camera,
            size,
            model,
            "0.05",
            "6",
            &["--blur", "0", "--subsamples", "2"],
            model,
        );
        let images = dir.path().join("images");
        std::fs::create_dir(&images).unwrap();
        let floor = Isometry3::from_parts(Translation3::new(0.0, 0.0, 5.0), UnitQuaternion::identity());
        let cables = [(-70.0, -1.2), (-30.0, 0.5), (0.0, 0.0), (45.0, -0.8), (70.0, 1.2)];
        for (k, &(deg, offset)) in cables.iter().enumerate() {
            let angle = f64::to_radians(deg);
            let n = Vector2::new(-angle.sin(), angle.cos());
            let cable =
                move |x: f64, y: f64| if (n.dot(&Vector2::new(x, y)) - offset).abs() < 0.015 { 40.0 } else { 170.0 };
            let look = Look { subsamples: 4, blur: 0.8, noise: 2.0, seed: 10 + k as u64 };
            let img = render(&camera, &floor, &cable, 170.0, &look);
            rigcal::imageio::save_grey_png(&images.join(format!("{k}.png")), &img).unwrap();
        }
        let report = dir.path().join("lines.json");
        let (c, i, r) = (calib.to_str().unwrap(), images.to_str().unwrap(), report.to_str().unwrap());
        let o = rigcal(&["pose", "cable", "--calib", c, "--height", "5", i, "--report", r]);
        assert!(o.status.success(), "{}", text(&o));
        let lines: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        for (k, &(deg, offset)) in cables.iter().enumerate() {
            let got = &lines["images"][k];
            assert_eq!(got["found"], true, "{model}: {got}");
            let da = (got["angle_rad"].as_f64().unwrap() - f64::to_radians(deg)).abs().to_degrees();
            let db = (got["intercept_m"].as_f64().unwrap() - offset).abs();
            eprintln!("{model}, {deg} deg, {offset} m: angle error {da:.3} deg, intercept error {:.2} cm", db * 100.0);
            assert!(da < 0.5 && db < 0.02, "{model}, {deg} deg, {offset} m: {da} deg, {db} m");
        }
    }
}

/// `rigcal pose coded-target` on renders of seed 001's target through the C920's file (Table 5.2, JPEG 80): the
/// target found at its pose, an image without it not found, a target file of another code finds nothing, and a
/// coded-target file with the two-circles estimator is refused.
#[test]
fn pose_coded_target_writes_the_report() {
    use rigcal_pose::render::Look;
    use rigcal_pose::scene::{c920_720p, render_seed001, seed001_target, target_pose};
    let dir = tempfile::tempdir().unwrap();
    let camera = c920_720p();
    let calib = dir.path().join("c920.yaml");
    CalibrationFile::new(vec![CameraEntry::new("cam0", &camera, None, None)], Provenance::now(None, 0, 0, 0.0))
        .save(&calib)
        .unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let target = seed001_target();
    let pose = target_pose(0.5, -0.3, 1.3, nalgebra::Vector3::new(0.2, -0.1, 2.0));
    let look = Look { subsamples: 8, blur: 0.7, noise: 3.0, seed: 4 };
    let img = render_seed001(&camera, &pose, &target, &look, None).unwrap();
    let jpeg = rigcal::synth::encode_image(&img, 8, rigcal::synth::OutputFormat::Jpeg { quality: 80 }).unwrap();
    std::fs::write(images.join("a_target.jpg"), jpeg).unwrap();
    let away = target_pose(0.0, 0.0, 0.0, nalgebra::Vector3::new(5.0, 0.0, 2.0));
    rigcal::imageio::save_grey_png(
        &images.join("b_empty.png"),
        &render_seed001(&camera, &away, &target, &look, None).unwrap(),
    )
    .unwrap();
    let report = dir.path().join("poses.json");
    let args = |kind: &str, target: &str| {
        vec![
            "pose".to_string(),
            kind.into(),
            "--calib".into(),
            calib.display().to_string(),
            "--target".into(),
            target.to_string(),
            images.display().to_string(),
            "--report".into(),
            report.display().to_string(),
        ]
    };
    let run = |a: Vec<String>| rigcal(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let fixture_file = fixture("targets/coded-target.yaml");
    let o = run(args("coded-target", fixture_file.to_str().unwrap()));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("1 of 2 images"), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r.images[0].found && !r.images[1].found && !r.images[1].warnings.is_empty());
    let got = r.images[0].cam_from_target.unwrap();
    let t = pose.translation.vector;
    let err = ((got.t[0] - t.x).powi(2) + (got.t[1] - t.y).powi(2) + (got.t[2] - t.z).powi(2)).sqrt();
    assert!(err < 0.01, "translation error {err} m");
    // Slot 0 along x: the first column of R is the truth's x axis.
    let x_true = pose.rotation * nalgebra::Vector3::x();
    let x_got = nalgebra::Vector3::new(got.r[0][0], got.r[1][0], got.r[2][0]);
    assert!(x_true.dot(&x_got) > 0.999, "{x_true:?} vs {x_got:?}");

    // Another code: nothing found, the code named.
    let other = dir.path().join("other.yaml");
    std::fs::write(
        &other,
        "type: coded-target\nouter_radius: 0.14\ninner_radius: 0.07\ncode_radius: 0.105\ndot_radius: 0.015\ncode: [1, 1, 0, 1, 0, 0, 1, 0, 0, 0]\n",
    )
    .unwrap();
    let o = run(args("coded-target", other.to_str().unwrap()));
    assert!(o.status.success(), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(r.images.iter().all(|i| !i.found));
    assert!(r.images[0].warnings.iter().any(|w| w.contains("not the target's")), "{:?}", r.images[0].warnings);

    // The wrong estimator for the file: refused, naming it.
    let o = run(args("two-circles", fixture_file.to_str().unwrap()));
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("coded-target.yaml"), "{}", text(&o));
    assert_no_panic(&o);
}

/// Issue 13, item 4 for the coded target: `rigcal synth` renders 12 checkerboard views through the C920 (Table
/// 5.2, `pinhole-k1k2`, 1280x720), `rigcal calibrate` fits it, and `rigcal pose coded-target` reads that file for
/// three renders of the target (JPEG 80): positions within 1 cm, axes within half a degree.
#[test]
fn pose_coded_target_on_the_file_rigcal_calibrate_wrote() {
    use rigcal_pose::render::Look;
    use rigcal_pose::scene::{c920_720p, render_seed001, seed001_target, target_pose};
    let dir = tempfile::tempdir().unwrap();
    let camera = c920_720p();
    let calib = synth_and_calibrate(
        dir.path(),
        &camera,
        "1280x720",
        "pinhole-k1k2",
        "0.04",
        "5",
        &["--blur", "0", "--subsamples", "2"],
        "pinhole-k1k2",
    );

    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let target = seed001_target();
    let poses = [
        target_pose(0.4, -0.2, 0.5, nalgebra::Vector3::new(0.1, 0.05, 1.5)),
        target_pose(-0.3, 0.6, 2.5, nalgebra::Vector3::new(-0.3, -0.1, 2.0)),
        target_pose(0.7, 0.1, 4.0, nalgebra::Vector3::new(0.2, 0.2, 2.5)),
    ];
    for (k, pose) in poses.iter().enumerate() {
        let look = Look { subsamples: 8, blur: 0.7, noise: 3.0, seed: 20 + k as u64 };
        let img = render_seed001(&camera, pose, &target, &look, None).unwrap();
        let jpeg = rigcal::synth::encode_image(&img, 8, rigcal::synth::OutputFormat::Jpeg { quality: 80 }).unwrap();
        std::fs::write(images.join(format!("{k}.jpg")), jpeg).unwrap();
    }
    let report = dir.path().join("poses.json");
    let o = rigcal(&[
        "pose",
        "coded-target",
        "--calib",
        calib.to_str().unwrap(),
        "--target",
        fixture("targets/coded-target.yaml").to_str().unwrap(),
        images.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r: PoseReport = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for (entry, pose) in r.images.iter().zip(&poses) {
        let got = entry.cam_from_target.as_ref().unwrap_or_else(|| panic!("{}: {:?}", entry.file, entry.warnings));
        let t = pose.translation.vector;
        let err = ((got.t[0] - t.x).powi(2) + (got.t[1] - t.y).powi(2) + (got.t[2] - t.z).powi(2)).sqrt();
        let r_true = pose.rotation.to_rotation_matrix();
        let worst = (0..3)
            .map(|c| {
                let a = nalgebra::Vector3::new(got.r[0][c], got.r[1][c], got.r[2][c]);
                a.dot(&r_true.matrix().column(c)).clamp(-1.0, 1.0).acos().to_degrees()
            })
            .fold(0.0f64, f64::max);
        eprintln!("{}: position error {:.2} mm, axes within {worst:.3} deg", entry.file, err * 1e3);
        assert!(err < 0.01, "{}: position error {err} m", entry.file);
        assert!(worst < 0.5, "{}: axes off by {worst} deg", entry.file);
    }
}

/// Renders 12 views of a 9x6 board through `camera` (`rigcal synth --model MODEL --params ...`, with `extra`
/// flags), calibrates them with `rigcal calibrate --model CALIB_MODEL` and returns the file written, after
/// checking that it holds the fit, not the renderer's truth.
#[allow(clippy::too_many_arguments)]
fn synth_and_calibrate(
    dir: &std::path::Path,
    camera: &rigcal::camera::Camera,
    size: &str,
    model: &str,
    square: &str,
    seed: &str,
    extra: &[&str],
    calib_model: &str,
) -> std::path::PathBuf {
    let set = dir.join("boards");
    let params = camera.params.iter().map(|p| format!("{p}")).collect::<Vec<_>>().join(",");
    let s = set.to_str().unwrap();
    let mut args = vec![
        "synth", "-o", s, "--size", size, "--model", model, "--params", &params, "--views", "12", "--board", "9x6",
        "--square", square, "--seed", seed, "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    let calib = dir.join("calibrated.yaml");
    let o = rigcal(&[
        "calibrate",
        s,
        "--board",
        "9x6",
        "--square",
        square,
        "--model",
        calib_model,
        "-o",
        calib.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let fitted = CalibrationFile::load(&calib).unwrap().camera("cam0").unwrap();
    assert_ne!(fitted.params, camera.params, "the file holds the fit, not the truth");
    calib
}

/// `rigcal pose pipe` (issue 14, items 2, 5 and 6) on the rig file `rigcal stereo` wrote for seed 002's
/// rendering cameras (1292x964, fx = fy = 1564, 0.15 m apart): single frames within item 2's bounds, the
/// tracked sequence says so, masks hide the ends (the axis only), and bad files and arguments are refused.
#[test]
fn pose_pipe_on_the_rig_file_rigcal_stereo_wrote() {
    use nalgebra::{Isometry3, Vector3};
    use rigcal_pose::pipe::axis_angle;
    use rigcal_pose::pipe_scene::{
        arm_over_ends, down_in_pitched_cam, level_pipe, render_with_mask, seed002_rig, Lighting, PipeScene, RayTable,
        SEED002_PITCH,
    };
    let dir = tempfile::tempdir().unwrap();
    let (left, right, right_from_left) = seed002_rig().unwrap();
    let params = left.params.iter().map(|p| format!("{p}")).collect::<Vec<_>>().join(",");
    let boards = dir.path().join("boards");
    let b = boards.to_str().unwrap();
    let o = rigcal(&[
        "synth",
        "-o",
        b,
        "--size",
        "1292x964",
        "--model",
        "pinhole-radtan5",
        "--params",
        &params,
        "--views",
        "12",
        "--board",
        "9x6",
        "--square",
        "0.04",
        "--cameras",
        "2",
        "--baseline",
        "0.15",
        "--toe-in",
        "0",
        "--seed",
        "3",
        "--quiet",
        "--blur",
        "0",
        "--subsamples",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let calib = dir.path().join("rig.yaml");
    let (c0, c1) = (boards.join("cam0"), boards.join("cam1"));
    let o = rigcal(&[
        "stereo",
        c0.to_str().unwrap(),
        c1.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.04",
        "-o",
        calib.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let fitted = CalibrationFile::load(&calib).unwrap();
    assert_ne!(fitted.camera("left").unwrap().params, left.params, "the file holds the fit, not the truth");
    // Renders: three poses at 2 m, by day and by night; the third frame's ends under the arm, with its mask.
    let tables = [RayTable::new(&left), RayTable::new(&right)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    let (ld, rd, md) = (dir.path().join("l"), dir.path().join("r"), dir.path().join("masks"));
    for d in [&ld, &rd, &md.join("left"), &md.join("right")] {
        std::fs::create_dir_all(d).unwrap();
    }
    let poses = [
        (level_pipe(2.0, 0.03, 0.0, 0.3, SEED002_PITCH), Lighting::Day, false),
        (level_pipe(2.0, -0.05, 0.02, -0.6, SEED002_PITCH), Lighting::Night, false),
        (level_pipe(2.0, 0.0, 0.0, 0.1, SEED002_PITCH), Lighting::Day, true),
    ];
    for (k, (pose, lighting, arm)) in poses.iter().enumerate() {
        let mut scene = PipeScene::seed002(*pose, down, *lighting, 40 + k as u64);
        if *arm {
            scene.occluders = arm_over_ends(&scene);
        }
        let name = format!("{k:02}.png");
        for (table, from_left, folder, mask_folder) in [
            (&tables[0], Isometry3::identity(), &ld, md.join("left")),
            (&tables[1], right_from_left, &rd, md.join("right")),
        ] {
            let (img, mask) = render_with_mask(table, &from_left, &scene);
            rigcal::imageio::save_rgb_png(&folder.join(&name), &img).unwrap();
            if *arm {
                let m = rigcal::imageio::GreyImage {
                    width: 1292,
                    height: 964,
                    data: mask.iter().map(|&h| if h { 255.0 } else { 0.0 }).collect(),
                };
                rigcal::imageio::save_grey_png(&mask_folder.join(&name), &m).unwrap();
            }
        }
    }
    let report = dir.path().join("poses.json");
    let (c, l, r, m, rep) = (
        calib.to_str().unwrap(),
        ld.to_str().unwrap(),
        rd.to_str().unwrap(),
        md.to_str().unwrap(),
        report.to_str().unwrap(),
    );
    let down_arg = format!("{},{},{}", down.x, down.y, down.z);
    // `rigcal pose pipe` on the rig file and both folders, with `extra` flags; the report read back.
    let pipe = |extra: &[&str]| {
        let mut args = vec!["pose", "pipe", "--calib", c, "--radius", "0.05", "--length", "1.0", l, r];
        args.extend_from_slice(extra);
        args.extend(["--report", rep]);
        let o = rigcal(&args);
        let got: Option<serde_json::Value> =
            o.status.success().then(|| serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap());
        (o, got)
    };
    let cam_from_pipe = |e: &serde_json::Value| {
        serde_json::from_value::<rigcal::transform::RigidFile>(e["cam_from_pipe"].clone()).unwrap().to_isometry()
    };
    let (o, got) = pipe(&["--mask", m, "--down", &down_arg]);
    let got = got.unwrap_or_else(|| panic!("{}", text(&o)));
    assert_eq!(got["down_from"], "--down");
    for (k, (pose, _, arm)) in poses.iter().enumerate() {
        let e = &got["images"][k];
        assert_eq!(e["found"], true, "{e}");
        assert_eq!(e["axis_only"], *arm, "{e}");
        assert_eq!(e["tracked"], false);
        assert!(e["right_file"].as_str().unwrap().ends_with(&format!("{k:02}.png")));
        let rt = cam_from_pipe(e);
        let a = axis_angle(&(rt.rotation * Vector3::y()), &(pose.rotation * Vector3::y())).to_degrees();
        let c = (rt.translation.vector - pose.translation.vector).norm();
        eprintln!("frame {k}: axis {a:.3} deg, centre {:.2} cm", c * 100.0);
        assert!(a < 0.5, "frame {k}: {a} deg");
        if !*arm {
            assert!(c < 0.02, "frame {k}: {c} m");
        }
    }
    // As a sequence: the tracker's poses.
    // As a sequence without odometry: the three views are far apart (headings 17, -34 and 6 degrees), so no two
    // agree within the tracker's 30 degrees and it never locks.
    let (o, got) = pipe(&["--frames-per-second", "10"]);
    let got = got.unwrap_or_else(|| panic!("{}", text(&o)));
    for k in 0..3 {
        assert_eq!(got["images"][k]["tracked"], false, "{}", got["images"][k]);
        assert_eq!(got["images"][k]["found"], true);
    }
    assert_eq!(got["down_from"], "camera +y");
    // With the vehicle's odometry (the pipe fixed at the world's origin, world_from_cam = the pose's inverse):
    // frame 1 confirms frame 0 and locks; the masked frame's centre, unobserved along the axis, comes from the
    // tracker within 2 cm.
    let odometry = dir.path().join("odometry.json");
    let odo = odometry.to_str().unwrap();
    let world_from_cam: Vec<rigcal::transform::RigidFile> =
        poses.iter().map(|(p, _, _)| rigcal::transform::RigidFile::from(&p.inverse())).collect();
    std::fs::write(&odometry, serde_json::to_string(&world_from_cam).unwrap()).unwrap();
    let (o, got) = pipe(&["--mask", m, "--down", &down_arg, "--frames-per-second", "10", "--odometry", odo]);
    let got = got.unwrap_or_else(|| panic!("{}", text(&o)));
    assert_eq!(got["images"][0]["tracked"], false, "one measurement does not start a track");
    for (k, (pose, _, arm)) in poses.iter().enumerate().skip(1) {
        let e = &got["images"][k];
        assert_eq!(e["tracked"], true, "{e}");
        assert_eq!(e["axis_only"], *arm, "{e}");
        let c = (cam_from_pipe(e).translation.vector - pose.translation.vector).norm();
        assert!(c < 0.02, "tracked frame {k}: {c} m");
    }
    std::fs::write(&odometry, serde_json::to_string(&world_from_cam[..2]).unwrap()).unwrap();
    let (o, _) = pipe(&["--frames-per-second", "10", "--odometry", odo]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("2 poses for 3 frames"), "{}", text(&o));
    // Bad inputs: a one-camera file with right images, folders of different counts, a negative radius.
    let mono = dir.path().join("mono.yaml");
    let mut one = fitted.clone();
    one.cameras.truncate(1);
    one.rectification.clear();
    one.save(&mono).unwrap();
    let one_l = ld.join("00.png");
    for (args, needle) in [
        (vec!["--calib", mono.to_str().unwrap(), "--radius", "0.05", "--length", "1", l, r], "second camera"),
        (vec!["--calib", c, "--radius", "0.05", "--length", "1", one_l.to_str().unwrap(), r], "paired"),
        (vec!["--calib", c, "--radius", "-0.05", "--length", "1", l, r], "--radius"),
        (vec!["--calib", c, "--radius", "0.05", "--length", "1", l, r, "--hue", "400,20"], "--hue"),
    ] {
        let mut all = vec!["pose", "pipe"];
        all.extend(args);
        all.extend(["--report", rep]);
        let o = rigcal(&all);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(needle), "{needle}: {}", text(&o));
    }
    // One camera: the mono estimate with the radius.
    let o = rigcal(&[
        "pose",
        "pipe",
        "--calib",
        mono.to_str().unwrap(),
        "--radius",
        "0.05",
        "--length",
        "1",
        l,
        "--report",
        rep,
    ]);
    assert!(o.status.success(), "{}", text(&o));
}
