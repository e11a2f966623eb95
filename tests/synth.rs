//! Integration tests of the synthetic renderer: files, ground truth, rigs, errors.

use std::path::Path;

use nalgebra::{Isometry3, Point3};
use rigcal::board::Board;
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::load_grey;
use rigcal::synth::{
    generate_poses, load_truth, render_set, render_view, simple_rig, Appearance, OutputFormat, PoseOptions, RigCamera,
    SynthPlan, ViewSpec, TRUTH_FILE,
};
use rigcal::Error;

/// The default plan, smaller: 3 views of a 7x5 board at 320x240.
fn small_plan() -> SynthPlan {
    let mut plan = SynthPlan::default_mono();
    plan.cameras[0].camera = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![260.0, 260.0, 159.3, 120.6, -0.28, 0.09, 0.0008, -0.0005, 0.0],
        320,
        240,
    )
    .unwrap();
    plan.board = Board { cols: 7, rows: 5, square: 0.03 };
    plan.views = ViewSpec::Generated { count: 3, options: PoseOptions::default() };
    plan
}

/// Two JSON values equal except for numbers, which may differ by 1e-12 relative.
fn assert_close(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()), "{at}: {x} vs {y}");
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                assert_close(x, y, &format!("{at}[{i}]"));
            }
        }
        (V::Object(x), V::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            for (k, x) in x {
                assert_close(x, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn render_set_writes_images_and_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan();
    let summary = render_set(&plan, dir.path()).unwrap();
    assert_eq!(files_in(dir.path()), vec!["ground_truth.json", "view_000.png", "view_001.png", "view_002.png"]);
    assert_eq!(summary.image_files.len(), 3);
    assert_eq!(summary.images_all_corners_visible, 3);

    let truth = load_truth(&dir.path().join(TRUTH_FILE)).unwrap();
    // Equal to what was written, up to the last bit of the JSON float parser.
    assert_close(&serde_json::to_value(&truth).unwrap(), &serde_json::to_value(&summary.truth).unwrap(), "truth");
    assert_eq!(truth.rigcal_version, "0.1.0");
    assert_eq!((truth.board.cols, truth.board.rows, truth.board.square), (7, 5, 0.03));
    assert_eq!(truth.render.subsamples, 4);
    assert_eq!(truth.render.format, "png");
    assert_eq!(truth.cameras.len(), 1);
    let cam = truth.cameras[0].camera().unwrap();
    assert_eq!(cam, plan.cameras[0].camera);
    assert_eq!(truth.cameras[0].param_order, ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]);

    // Corners are the model's projections of the board corners under the recorded pose.
    let board = truth.board();
    let poses = plan.rig_from_board().unwrap();
    for (v, view) in truth.views.iter().enumerate() {
        assert_eq!(view.index, v);
        let pose = truth.cam_from_board(v, 0).unwrap();
        assert!((pose.translation.vector - poses[v].translation.vector).norm() < 1e-12);
        let img = &view.images[0];
        assert_eq!(img.camera, "cam0");
        assert_eq!(img.file, format!("view_{v:03}.png"));
        assert!(img.all_corners_visible);
        assert_eq!(img.corners.len(), 35);
        for (k, c) in img.corners.iter().enumerate() {
            let want = cam.project(&(poses[v] * Point3::from(board.corner(k))).coords).unwrap();
            let got = c.unwrap();
            assert!((got[0] - want.x).abs() < 1e-9 && (got[1] - want.y).abs() < 1e-9, "view {v} corner {k}");
        }
        // The file holds the render: 8-bit grey of the camera's size, dark where square (0, 0) is.
        let image = load_grey(&dir.path().join(&img.file)).unwrap();
        assert_eq!((image.width, image.height), (320, 240));
        let s = board.square;
        let centre = cam.project(&(poses[v] * Point3::new(0.5 * s, 0.5 * s, 0.0)).coords).unwrap();
        assert!(image.bilinear(centre.x, centre.y) < 70.0);
        let light = cam.project(&(poses[v] * Point3::new(1.5 * s, 0.5 * s, 0.0)).coords).unwrap();
        assert!(image.bilinear(light.x, light.y) > 180.0);
    }

    // Rendering again gives the same bytes (seeded noise).
    let again = tempfile::tempdir().unwrap();
    render_set(&plan, again.path()).unwrap();
    for f in ["view_000.png", "view_002.png", "ground_truth.json"] {
        assert_eq!(std::fs::read(dir.path().join(f)).unwrap(), std::fs::read(again.path().join(f)).unwrap(), "{f}");
    }
}

#[test]
fn ground_truth_uses_the_documented_field_names() {
    let dir = tempfile::tempdir().unwrap();
    let mut plan = small_plan();
    plan.views = ViewSpec::Generated { count: 1, options: PoseOptions::default() };
    render_set(&plan, dir.path()).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(TRUTH_FILE)).unwrap()).unwrap();
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&v), ["board", "cameras", "render", "rigcal_version", "views"]);
    assert_eq!(keys(&v["board"]), ["background", "cols", "dark", "light", "margin_squares", "rows", "square"]);
    assert_eq!(
        keys(&v["render"]),
        ["bit_depth", "blur_px", "format", "gradient", "max_tilt_deg", "noise_grey", "seed", "subsamples"]
    );
    let cam = &v["cameras"][0];
    assert_eq!(keys(cam), ["cam_from_rig", "height", "model", "name", "param_order", "params", "width"]);
    assert_eq!(cam["model"], "pinhole-radtan5");
    assert_eq!(cam["params"]["fx"], 260.0);
    assert_eq!(keys(&cam["cam_from_rig"]), ["R", "t"]);
    assert_eq!(cam["cam_from_rig"]["R"][1][1], 1.0);
    let view = &v["views"][0];
    assert_eq!(keys(view), ["images", "index", "rig_from_board"]);
    assert_eq!(keys(&view["images"][0]), ["all_corners_visible", "camera", "corners", "file"]);
    assert_eq!(view["images"][0]["corners"][0].as_array().unwrap().len(), 2);
    // The parameters keep the registry's order in the file.
    let text = std::fs::read_to_string(dir.path().join(TRUTH_FILE)).unwrap();
    let positions: Vec<usize> =
        ["\"fx\":", "\"fy\":", "\"cx\":", "\"k1\":", "\"k3\":"].iter().map(|k| text.find(k).unwrap()).collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn rig_renders_every_camera_and_records_visibility() {
    let dir = tempfile::tempdir().unwrap();
    let mut plan = small_plan();
    plan.noise = 0.0;
    let cam = plan.cameras[0].camera.clone();
    // Three cameras; the third so far to the side that some views lose corners.
    let rig = simple_rig(3, 0.12, 4.0).unwrap();
    plan.cameras = rig.iter().map(|p| RigCamera { camera: cam.clone(), cam_from_rig: *p }).collect();
    plan.cameras[2].cam_from_rig = Isometry3::translation(-0.6, 0.0, 0.0);
    plan.views = ViewSpec::Generated { count: 4, options: PoseOptions::default() };
    let summary = render_set(&plan, dir.path()).unwrap();
    assert_eq!(files_in(dir.path()), ["cam0", "cam1", "cam2", "ground_truth.json"]);
    for c in ["cam0", "cam1", "cam2"] {
        assert_eq!(files_in(&dir.path().join(c)), ["view_000.png", "view_001.png", "view_002.png", "view_003.png"]);
    }
    let truth = load_truth(&summary.truth_file).unwrap();
    assert_eq!(truth.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["cam0", "cam1", "cam2"]);
    let mut hidden = 0;
    for view in &truth.views {
        assert_eq!(view.images.len(), 3);
        assert_eq!(view.images[1].file, format!("cam1/view_{:03}.png", view.index));
        assert!(view.images[0].all_corners_visible, "generated poses target camera 0");
        for (c, img) in view.images.iter().enumerate() {
            let camera = truth.cameras[c].camera().unwrap();
            let pose = truth.cam_from_board(view.index, c).unwrap();
            let visible =
                img.corners.iter().all(|p| p.is_some_and(|p| camera.contains(&nalgebra::Vector2::new(p[0], p[1]))));
            assert_eq!(visible, img.all_corners_visible);
            for (k, p) in img.corners.iter().enumerate() {
                let want = camera.project(&(pose * Point3::from(truth.board().corner(k))).coords);
                assert_eq!(p.is_some(), want.is_some());
                if let (Some(p), Some(w)) = (p, want) {
                    assert!((p[0] - w.x).abs() < 1e-9 && (p[1] - w.y).abs() < 1e-9);
                }
            }
            hidden += !img.all_corners_visible as usize;
        }
    }
    assert!(hidden > 0, "the far camera should miss corners in some views");
    assert_eq!(summary.images_all_corners_visible, 12 - hidden);
}

#[test]
fn explicit_poses_sixteen_bit_and_jpeg() {
    let mut plan = small_plan();
    let cam = plan.cameras[0].camera.clone();
    let poses = generate_poses(&cam, &plan.board, 2, 30.0, 77).unwrap();
    plan.views = ViewSpec::Explicit(poses.clone());
    plan.bit_depth = 16;
    plan.noise = 0.0;
    plan.blur = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let summary = render_set(&plan, dir.path()).unwrap();
    assert!(summary.truth.render.max_tilt_deg <= 30.0 + 1e-9);
    assert_eq!(summary.truth.render.bit_depth, 16);
    let decoded = image::open(dir.path().join("view_001.png")).unwrap();
    assert_eq!(decoded.color(), image::ColorType::L16);
    // Without blur and noise the 16-bit file holds the exact render to 1/257 of a grey level.
    let exact = render_view(&cam, &poses[1], &plan.board, &Appearance::default(), 4);
    let back = load_grey(&dir.path().join("view_001.png")).unwrap();
    let worst = exact.data.iter().zip(&back.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst <= 0.5 / 257.0 + 1e-4, "{worst}");

    plan.bit_depth = 8;
    plan.format = OutputFormat::Jpeg { quality: 92 };
    let dir = tempfile::tempdir().unwrap();
    let summary = render_set(&plan, dir.path()).unwrap();
    assert_eq!(files_in(dir.path()), ["ground_truth.json", "view_000.jpg", "view_001.jpg"]);
    assert_eq!(summary.truth.render.format, "jpeg");
    assert_eq!(summary.truth.render.jpeg_quality, Some(92));
    let back = load_grey(&dir.path().join("view_000.jpg")).unwrap();
    assert_eq!((back.width, back.height), (320, 240));
}

#[test]
fn invalid_plans_and_unwritable_folders_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    for (change, needle) in [
        (
            Box::new(|p: &mut SynthPlan| p.views = ViewSpec::Generated { count: 0, options: PoseOptions::default() })
                as Box<dyn Fn(&mut SynthPlan)>,
            "view",
        ),
        (Box::new(|p: &mut SynthPlan| p.blur = -1.0), "blur"),
        (Box::new(|p: &mut SynthPlan| p.subsamples = 0), "subsamples"),
    ] {
        let mut plan = small_plan();
        change(&mut plan);
        let out = dir.path().join("never");
        let e = render_set(&plan, &out).unwrap_err();
        assert!(matches!(e, Error::InvalidArgument(_)) && e.to_string().contains(needle), "{e}");
        assert!(!out.exists(), "an invalid plan must not create the output folder");
    }

    // The output folder cannot be made: its parent is a file.
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"x").unwrap();
    let e = render_set(&small_plan(), &file.join("out")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("a_file"), "{e}");

    // The ground-truth file cannot be written (a folder is in its place): an error naming it, the images
    // complete, and no temporary or partial file left behind.
    let out = dir.path().join("blocked");
    std::fs::create_dir_all(out.join(TRUTH_FILE).join("inside")).unwrap();
    let e = render_set(&small_plan(), &out).unwrap_err();
    assert!(e.to_string().contains(TRUTH_FILE), "{e}");
    assert_eq!(files_in(&out), ["ground_truth.json", "view_000.png", "view_001.png", "view_002.png"]);
    assert!(out.join(TRUTH_FILE).is_dir());
    for f in ["view_000.png", "view_002.png"] {
        load_grey(&out.join(f)).unwrap();
    }

    // load_truth names the file on every failure.
    let missing = dir.path().join("missing.json");
    assert!(load_truth(&missing).unwrap_err().to_string().contains("missing.json"));
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "{\"rigcal_version\": \"0.1.0\", \"board\": ").unwrap();
    let e = load_truth(&broken).unwrap_err();
    assert!(matches!(e, Error::Parse { .. }) && e.to_string().contains("broken.json"), "{e}");
}

#[test]
fn pose_generation_is_deterministic_and_keeps_corners_inside() {
    let plan = SynthPlan::default_mono();
    let cam = &plan.cameras[0].camera;
    let a = generate_poses(cam, &plan.board, 24, 50.0, 3).unwrap();
    assert_eq!(a, generate_poses(cam, &plan.board, 24, 50.0, 3).unwrap());
    assert_ne!(a, generate_poses(cam, &plan.board, 24, 50.0, 4).unwrap());
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut centres = Vec::new();
    for p in &a {
        let px: Vec<_> =
            plan.board.corners().iter().map(|c| cam.project(&(p * Point3::from(*c)).coords).unwrap()).collect();
        assert!(px.iter().all(|q| cam.contains(q)));
        let mean = px.iter().fold(nalgebra::Vector2::zeros(), |s, q| s + q) / px.len() as f64;
        centres.push(mean);
    }
    // The views reach all four quadrants of the image.
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        assert!(
            centres.iter().any(|c| (c.x - w / 2.0) * sx > 0.1 * w && (c.y - h / 2.0) * sy > 0.1 * h),
            "no view towards ({sx}, {sy}): {centres:?}"
        );
    }
    // Limiting the in-plane rotation keeps the board's x axis near the image's u axis.
    let opts = PoseOptions { max_roll_deg: 10.0, max_tilt_deg: 0.0, ..PoseOptions::default() };
    for p in rigcal::synth::generate_poses_with(cam, &plan.board, 6, &opts, 1).unwrap() {
        let x_axis = p.rotation * nalgebra::Vector3::x();
        assert!(x_axis.y.atan2(x_axis.x).abs() <= 10f64.to_radians() + 1e-9);
    }
}
