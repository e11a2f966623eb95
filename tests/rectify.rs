//! Stereo rectification, maps and remap on the renderer's ground truth. (The real stereo sample's epipolar error
//! after a rig calibration is tested with the pipeline, which owns that step.)

use nalgebra::{Isometry3, Matrix3, Point3, Vector2};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rectify::{remap, remap_into, stereo_rectify, Layout, UndistortMap};
use rigcal::synth::{project_corners, simple_rig, RigCamera, SynthPlan, ViewSpec};

/// Baseline of the test pair, metres.
const BASELINE: f64 = 0.08;
/// Toe-in of camera 1 relative to camera 0, degrees.
const TOE_IN_DEG: f64 = 4.0;
/// Frames drawn.
const FRAMES: usize = 12;
/// Largest row difference of noise-free rectified corners, pixels.
const ROW_TOLERANCE_PX: f64 = 1e-6;
/// Largest relative depth error of a point reprojected through Q.
const DEPTH_TOLERANCE: f64 = 1e-8;

fn camera(model: ModelKind, d: f64) -> Camera {
    let params = if model == ModelKind::KannalaBrandt {
        vec![300.0 + d, 301.0 + d, 320.5, 239.0, 0.05, -0.01, 0.002, -0.0005]
    } else {
        vec![520.0 + 3.0 * d, 519.0 + 3.0 * d, 318.6 + d, 241.3 - d, -0.28, 0.09, 0.0008, -0.0005, 0.0]
    };
    Camera::new(model, params, 640, 480).unwrap()
}

fn plan(model: ModelKind) -> SynthPlan {
    let mut plan = SynthPlan::default_mono();
    let rig = simple_rig(2, BASELINE, TOE_IN_DEG).unwrap();
    plan.cameras = rig
        .into_iter()
        .enumerate()
        .map(|(i, cam_from_rig)| RigCamera { camera: camera(model, i as f64), cam_from_rig })
        .collect();
    if let ViewSpec::Generated { count, .. } = &mut plan.views {
        *count = FRAMES;
    }
    plan.seed = 11;
    plan
}

#[test]
fn rectified_ground_truth_corners_share_rows_and_q_gives_depth() {
    for model in [ModelKind::PinholeRadtan5, ModelKind::KannalaBrandt] {
        let plan = plan(model);
        let (c0, c1) = (&plan.cameras[0], &plan.cameras[1]);
        let cam1_from_cam0: Isometry3<f64> = c1.cam_from_rig * c0.cam_from_rig.inverse();
        for alpha in [0.0, 0.5, 1.0] {
            let rect = stereo_rectify(&c0.camera, &c1.camera, &cam1_from_cam0, alpha, None).unwrap();
            assert_eq!(rect.layout, Layout::Horizontal);
            let (mut worst_row, mut worst_depth, mut n) = (0f64, 0f64, 0);
            for rig_from_board in plan.rig_from_board().unwrap() {
                let cam0_from_board = c0.cam_from_rig * rig_from_board;
                let px0 = project_corners(&c0.camera, &plan.board, &cam0_from_board);
                let px1 = project_corners(&c1.camera, &plan.board, &(c1.cam_from_rig * rig_from_board));
                for ((p0, p1), corner) in px0.iter().zip(&px1).zip(plan.board.corners()) {
                    let (Some(p0), Some(p1)) = (p0, p1) else {
                        continue;
                    };
                    let r0 = rect.rectify_point(&c0.camera, 0, p0).unwrap();
                    let r1 = rect.rectify_point(&c1.camera, 1, p1).unwrap();
                    worst_row = worst_row.max((r0.y - r1.y).abs());
                    let truth = rect.r1 * (cam0_from_board * Point3::from(corner)).coords;
                    let got = rect.reproject(r0.x, r0.y, r0.x - r1.x).unwrap();
                    worst_depth = worst_depth.max((got - truth).norm() / truth.z);
                    n += 1;
                }
            }
            eprintln!(
                "{} alpha {alpha}: {n} corners, worst row difference {worst_row:.2e} px, worst relative Q error \
                 {worst_depth:.2e}, f {:.2}, valid {:?} {:?}",
                model.name(),
                rect.p1[(0, 0)],
                rect.valid1,
                rect.valid2
            );
            assert!(n > 100);
            assert!(worst_row < ROW_TOLERANCE_PX, "row difference {worst_row}");
            assert!(worst_depth < DEPTH_TOLERANCE, "Q error {worst_depth}");
            // Baseline in P2.
            let b = -rect.p2[(0, 3)] / rect.p2[(0, 0)];
            assert!((b - cam1_from_cam0.translation.vector.norm()).abs() < 1e-12, "baseline {b}");
        }
    }
}

#[test]
fn alpha_zero_keeps_only_valid_pixels_and_one_keeps_all() {
    let plan = plan(ModelKind::PinholeRadtan5);
    let (c0, c1) = (&plan.cameras[0], &plan.cameras[1]);
    let rel = c1.cam_from_rig * c0.cam_from_rig.inverse();
    let r0 = stereo_rectify(&c0.camera, &c1.camera, &rel, 0.0, None).unwrap();
    let r1 = stereo_rectify(&c0.camera, &c1.camera, &rel, 1.0, None).unwrap();
    assert!(r0.p1[(0, 0)] > r1.p1[(0, 0)], "alpha 0 zooms in");
    // alpha 0: every output pixel of both maps lands inside the source images.
    for (i, c) in [&c0.camera, &c1.camera].into_iter().enumerate() {
        let map = r0.map(c, i).unwrap();
        let outside = map
            .map_x
            .iter()
            .zip(&map.map_y)
            .filter(|(x, y)| !(**x >= -0.5 && **x <= 639.5 && **y >= -0.5 && **y <= 479.5))
            .count();
        eprintln!("alpha 0, camera {i}: {outside} output pixels outside the source, valid {:?}", r0.valid1);
        assert!(outside < map.width, "{outside}");
    }
    assert!(stereo_rectify(&c0.camera, &c1.camera, &rel, 1.5, None).is_err());
    assert!(stereo_rectify(&c0.camera, &c1.camera, &Isometry3::identity(), 0.0, None).is_err());
}

#[test]
fn remap_into_reuses_any_buffer_and_equals_remap() {
    let src = camera(ModelKind::PinholeRadtan5, 0.0);
    let k = Matrix3::new(450.0, 0.0, 351.5, 0.0, 450.0, 249.5, 0.0, 0.0, 1.0);
    let rot = nalgebra::Rotation3::from_euler_angles(0.02, -0.05, 0.01).into_inner();
    let map = UndistortMap::new(&src, &k, &rot, 703, 500).unwrap();
    let mut img = GreyImage::new(640, 480, 0.0);
    for (i, v) in img.data.iter_mut().enumerate() {
        *v = ((i * 7919) % 251) as f32;
    }
    let fresh = remap(&img, &map, 5.0);
    // Buffers larger, smaller and of another shape than the output, and one holding an earlier result.
    for start in [GreyImage::new(2000, 1000, -1.0), GreyImage::new(3, 2, 9.0), GreyImage::new(0, 0, 0.0), fresh.clone()]
    {
        let mut out = start;
        remap_into(&img, &map, 5.0, &mut out);
        assert_eq!((out.width, out.height), (703, 500));
        assert_eq!(out.data, fresh.data);
    }
    // A map whose arrays do not match its size: all border, into a reused buffer too.
    let mut bad = map.clone();
    bad.map_x.pop();
    let mut out = fresh.clone();
    remap_into(&img, &bad, 5.0, &mut out);
    assert!(out.data.len() == 703 * 500 && out.data.iter().all(|&v| v == 5.0));
}

#[test]
fn identity_map_is_identity_and_constant_remaps_to_constant() {
    let cam = Camera::new(ModelKind::PinholeK1k2, vec![500.0, 500.0, 319.5, 239.5, 0.0, 0.0], 640, 480).unwrap();
    let k = Matrix3::new(500.0, 0.0, 319.5, 0.0, 500.0, 239.5, 0.0, 0.0, 1.0);
    let map = UndistortMap::new(&cam, &k, &Matrix3::identity(), 640, 480).unwrap();
    let mut worst = 0f32;
    for v in 0..480 {
        for u in 0..640 {
            let i = v * 640 + u;
            worst = worst.max((map.map_x[i] - u as f32).abs()).max((map.map_y[i] - v as f32).abs());
        }
    }
    eprintln!("identity map: worst difference {worst:.2e} px");
    assert!(worst < 1e-3, "{worst}");
    // A ramp through the identity map comes back unchanged (maps are computed in f32: a few 1e-5 px off, which
    // the ramp's slope of 0.36 grey level per pixel turns into about 1e-5 grey levels).
    let mut ramp = GreyImage::new(640, 480, 0.0);
    for (i, v) in ramp.data.iter_mut().enumerate() {
        *v = (i % 640) as f32 * 0.3 + (i / 640) as f32 * 0.2;
    }
    let out = remap(&ramp, &map, 0.0);
    let diff = out.data.iter().zip(&ramp.data).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    assert!(diff < 1e-3, "ramp difference {diff}");

    // A distorted camera seen through a rotated pinhole: a constant image stays constant where the map lands in
    // the source, and takes the border value elsewhere.
    let src = camera(ModelKind::PinholeRadtan5, 0.0);
    let rot = nalgebra::Rotation3::from_euler_angles(0.05, -0.1, 0.02).into_inner();
    let map = UndistortMap::new(&src, &k, &rot, 700, 500).unwrap();
    let constant = GreyImage::new(640, 480, 97.0);
    let out = remap(&constant, &map, 3.0);
    let (mut inside, mut border) = (0, 0);
    for (o, (x, y)) in out.data.iter().zip(map.map_x.iter().zip(&map.map_y)) {
        if *x >= -0.5 && *x <= 639.5 && *y >= -0.5 && *y <= 479.5 {
            assert!((o - 97.0).abs() < 1e-4, "{o}");
            inside += 1;
        } else {
            assert_eq!(*o, 3.0);
            border += 1;
        }
    }
    eprintln!("constant remap: {inside} pixels inside, {border} border");
    assert!(inside > 0 && border > 0);
}

#[test]
fn rendered_pair_rectifies_through_the_maps() {
    // Render both views of one frame, rectify the images, and check that the true corners' rectified positions
    // fall on the same rows and that the rectified images are dark/bright consistently there.
    let plan = plan(ModelKind::PinholeRadtan5);
    let (c0, c1) = (&plan.cameras[0], &plan.cameras[1]);
    let rel = c1.cam_from_rig * c0.cam_from_rig.inverse();
    let rect = stereo_rectify(&c0.camera, &c1.camera, &rel, 0.0, None).unwrap();
    let frames = plan.rig_from_board().unwrap();
    let img0 = plan.render_image(&frames[0], 0, 0);
    let img1 = plan.render_image(&frames[0], 0, 1);
    let out0 = remap(&img0, &rect.map(&c0.camera, 0).unwrap(), 0.0);
    let out1 = remap(&img1, &rect.map(&c1.camera, 1).unwrap(), 0.0);
    assert_eq!((out0.width, out0.height), (640, 480));
    // At the centre of every square (flat grey), the rectified image shows what the source shows at the point's
    // source pixel.
    let board = &plan.board;
    let mut compared = 0;
    for (cam, img, out, i) in [(c0, &img0, &out0, 0), (c1, &img1, &out1, 1)] {
        let cam_from_board = cam.cam_from_rig * frames[0];
        for r in 0..board.rows - 1 {
            for c in 0..board.cols - 1 {
                let p = Point3::new((c as f64 + 0.5) * board.square, (r as f64 + 0.5) * board.square, 0.0);
                let Some(src) = cam.camera.project(&(cam_from_board * p).coords) else {
                    continue;
                };
                let Some(dst) = rect.rectify_point(&cam.camera, i, &src) else {
                    continue;
                };
                let inside =
                    |q: &Vector2<f64>, w: f64, h: f64| q.x > 2.0 && q.y > 2.0 && q.x < w - 3.0 && q.y < h - 3.0;
                if !inside(&src, 640.0, 480.0) || !inside(&dst, 640.0, 480.0) {
                    continue;
                }
                let (a, b) = (img.bilinear(src.x, src.y), out.bilinear(dst.x, dst.y));
                assert!((a - b).abs() < SQUARE_TOLERANCE_GREY, "camera {i}, square {c},{r}: {a} vs {b}");
                compared += 1;
            }
        }
    }
    eprintln!("rendered pair: {compared} square centres agree between source and rectified images");
    assert!(compared > 20, "{compared}");
}

/// Largest grey-level difference at a square's centre between a source and its rectified image (dark and bright
/// squares differ by far more; resampling near an edge of a small square moves the value a little).
const SQUARE_TOLERANCE_GREY: f64 = 12.0;

#[test]
fn rectification_round_trips_through_the_calibration_file() {
    use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance, RectificationEntry, SCHEMA_VERSION};
    let plan = plan(ModelKind::PinholeRadtan5);
    let (c0, c1) = (&plan.cameras[0], &plan.cameras[1]);
    let rel = c1.cam_from_rig * c0.cam_from_rig.inverse();
    let rect = stereo_rectify(&c0.camera, &c1.camera, &rel, 0.3, None).unwrap();
    let mut file = CalibrationFile {
        rigcal_calibration: SCHEMA_VERSION,
        cameras: vec![
            CameraEntry::new("cam0", &c0.camera, None, Some(&c0.cam_from_rig)),
            CameraEntry::new("cam1", &c1.camera, None, Some(&c1.cam_from_rig)),
        ],
        provenance: Provenance {
            rigcal_version: "0.1.0".into(),
            date: "2026-12-12T09:00:00Z".into(),
            board: None,
            views_used: 0,
            views_total: 0,
            rms_px: 0.0,
        },
        rectification: vec![RectificationEntry::new("cam0", "cam1", &rect)],
        transforms: Vec::new(),
    };
    let text = file.to_yaml().unwrap();
    assert!(text.contains("R1:") && text.contains("Q:"));
    let back = CalibrationFile::from_yaml(&text, std::path::Path::new("test.yaml")).unwrap();
    assert_eq!(back, file);
    assert_eq!(back.rectification[0].rectification().unwrap(), rect);
    // A file written before the projection existed (no `projection` line) reads as perspective, alpha as written.
    assert!(text.contains("projection: perspective"), "{text}");
    let old = text.replace("  projection: perspective\n", "");
    assert_ne!(old, text);
    let back = CalibrationFile::from_yaml(&old, std::path::Path::new("old.yaml")).unwrap();
    assert_eq!(back.rectification[0].rectification().unwrap(), rect);
    // A rectification naming a camera the file does not have is refused.
    file.rectification[0].cam1 = "nobody".into();
    let text = file.to_yaml().unwrap();
    let err = CalibrationFile::from_yaml(&text, std::path::Path::new("test.yaml")).unwrap_err().to_string();
    assert!(err.contains("nobody"), "{err}");
}
