//! The FOV and equiangular models (issue 9): noise-free synthetic round trips through the mono solver, and the real
//! fisheye sets (`../shared/data`, skipping with a notice when absent).

mod common;

use rigcal::board::Board;
use rigcal::calib::{calibrate, CalibOptions, CalibView, Calibration};
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::{generate_poses, project_corners};

/// Renders the corners of `views` generated board poses through `camera` (exact, noise-free), calibrates with the
/// camera's model from the closed form, and returns the calibration.
fn round_trip(camera: &Camera, views: usize, seed: u64) -> Calibration {
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let poses = generate_poses(camera, &board, views, 50.0, seed).unwrap();
    let object = board.corners();
    let views: Vec<CalibView> = poses
        .iter()
        .enumerate()
        .map(|(i, pose)| CalibView {
            name: format!("view_{i:03}"),
            object: object.clone(),
            image: project_corners(camera, &board, pose).into_iter().map(|p| p.expect("corner projects")).collect(),
        })
        .collect();
    calibrate(&views, &CalibOptions::new(camera.model, camera.width, camera.height)).unwrap()
}

fn assert_recovers(truth: &Camera, cal: &Calibration) {
    eprintln!(
        "{}: RMS {:.2e} px, {} iterations, estimated {:?} (true {:?})",
        truth.model, cal.rms_px, cal.solver.iterations, cal.camera.params, truth.params
    );
    assert_eq!(cal.views_used(), cal.views.len());
    for (k, (&e, &t)) in cal.camera.params.iter().zip(&truth.params).enumerate() {
        assert!(
            (e - t).abs() <= 1e-6 * t.abs(),
            "{}: {} = {e} vs {t} (relative {:.1e})",
            truth.model,
            truth.model.param_names()[k],
            (e - t).abs() / t.abs()
        );
    }
    assert!(cal.rms_px < 1e-6, "{}", cal.rms_px);
}

#[test]
fn fov_noise_free_renders_give_back_the_parameters() {
    let fov = ModelKind::from_name("fov").unwrap();
    // A wide lens: the image corners about 75 degrees off axis.
    let truth = Camera::new(fov, vec![281.4, 280.2, 321.7, 238.9, 0.97], 640, 480).unwrap();
    let corner = truth.unproject(&nalgebra::Vector2::new(0.0, 0.0)).unwrap().direction;
    assert!(corner.z.acos().to_degrees() > 70.0, "{}", corner.z.acos().to_degrees());
    assert_recovers(&truth, &round_trip(&truth, 15, 7));
}

#[test]
fn equiangular_noise_free_renders_give_back_the_parameters() {
    let eq = ModelKind::from_name("equiangular").unwrap();
    // 150 degrees across the width (the seed's fx = fy = w / eps), a slightly different fy.
    let fx = 640.0 / 150f64.to_radians();
    let truth = Camera::new(eq, vec![fx, fx * 1.003, 318.4, 242.2], 640, 480).unwrap();
    assert_recovers(&truth, &round_trip(&truth, 15, 11));
}

/// Detects the board in every image of a data set (precise preset) and returns its views.
fn detected_views(set: &str, board: &str, square: f64) -> Option<(Vec<CalibView>, u32, u32)> {
    common::detected_views(set, board, square).map(|(v, w, h, _)| (v, w, h))
}

/// Calibrates the views with the named model from the closed form.
fn calibrate_with(name: &str, views: &[CalibView], w: u32, h: u32) -> Calibration {
    let cal = calibrate(views, &CalibOptions::new(ModelKind::from_name(name).unwrap(), w, h))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    eprintln!(
        "{name}: {}/{} views, RMS {:.4} px, {:?}, warnings {:?}",
        cal.views_used(),
        views.len(),
        cal.rms_px,
        cal.camera.params,
        cal.warnings
    );
    cal
}

/// The largest angle from the optical axis of the rays of the measured corners, through a calibration, degrees.
fn widest_corner_deg(cal: &Calibration, views: &[CalibView]) -> f64 {
    views
        .iter()
        .flat_map(|v| v.image.iter())
        .map(|px| cal.camera.unproject(px).expect("a measured corner unprojects").direction.z.acos().to_degrees())
        .fold(0.0, f64::max)
}

/// fish_1 (15 views, 8x6, 32.5 mm): the image circle reaches past 90 degrees, but the detected corners do not
/// (84 degrees at most through rigcal's Kannala-Brandt fit), so both 90-degree models take every view; FOV fits
/// at about twice Kannala-Brandt's RMS, equiangular (one angle per image axis, not a radial fisheye) fails to fit.
#[test]
fn fish_1_with_fov_and_equiangular() {
    let Some((views, w, h)) = detected_views("ocamcalib-fisheye/fish_1", "8x6", 0.0325) else { return };
    assert_eq!(views.len(), 15);
    let kb = calibrate_with("kannala-brandt", &views, w, h);
    let widest = widest_corner_deg(&kb, &views);
    eprintln!("fish_1: widest corner {widest:.1} degrees from the axis (Kannala-Brandt)");
    assert!(widest < 90.0, "{widest}");
    let fov = calibrate_with("fov", &views, w, h);
    assert_eq!(fov.views_used(), 15);
    assert!(fov.rms_px > kb.rms_px && fov.rms_px < 1.0, "fov {} vs kannala-brandt {}", fov.rms_px, kb.rms_px);
    assert!(widest_corner_deg(&fov, &views) < 90.0);
    // Far enough from 90 degrees: no warning about the edge of the domain.
    assert!(fov.warnings.is_empty(), "{:?}", fov.warnings);
    let eq = calibrate_with("equiangular", &views, w, h);
    assert!(eq.rms_px > 10.0, "equiangular {}", eq.rms_px);
}

/// ros-fisheye-8x6 (24 views, a fisheye of moderate field): FOV's RMS against rigcal's Kannala-Brandt.
#[test]
fn ros_fisheye_with_fov() {
    let Some((views, w, h)) = detected_views("ros-fisheye-8x6/mono", "8x6", 0.039) else { return };
    let kb = calibrate_with("kannala-brandt", &views, w, h);
    let fov = calibrate_with("fov", &views, w, h);
    let eq = calibrate_with("equiangular", &views, w, h);
    eprintln!(
        "ros-fisheye: RMS kannala-brandt {:.4}, fov {:.4}, equiangular {:.4} px",
        kb.rms_px, fov.rms_px, eq.rms_px
    );
    assert_eq!((kb.views_used(), fov.views_used()), (24, 24));
    assert!(fov.rms_px < 0.6 && fov.rms_px > kb.rms_px, "fov {} vs kannala-brandt {}", fov.rms_px, kb.rms_px);
}

/// Views of a Kannala-Brandt lens (equidistant, 150 px per radian, 640x480): 12 generated ones and three boards
/// beside the camera whose corners reach 95 to 99 degrees from the axis (all inside the image); exact corners.
fn past_ninety_set() -> (Camera, Vec<CalibView>) {
    use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
    let truth =
        Camera::new(ModelKind::KannalaBrandt, vec![150.0, 150.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0], 640, 480).unwrap();
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let mut poses = generate_poses(&truth, &board, 12, 50.0, 3).unwrap();
    let object = board.corners();
    let centre = object.iter().fold(Vector3::zeros(), |a, c| a + c) / object.len() as f64;
    // Boards facing the camera, their centres 78, -80 and 76 degrees off axis, 0.35 m away.
    for deg in [78f64, -80.0, 76.0] {
        let a = deg.to_radians();
        let d = Vector3::new(a.sin(), 0.0, a.cos());
        let r = Matrix3::from_columns(&[Vector3::new(a.cos(), 0.0, -a.sin()), Vector3::y(), d]);
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        poses.push(Isometry3::from_parts(Translation3::from(d * 0.35 - rot * centre), rot));
    }
    let widest: Vec<f64> = poses
        .iter()
        .map(|pose| {
            object
                .iter()
                .map(|c| (pose * Point3::from(*c)).coords)
                .map(|p| p.xy().norm().atan2(p.z).to_degrees())
                .fold(0.0, f64::max)
        })
        .collect();
    assert!(widest[..12].iter().all(|&w| w < 85.0) && widest[12..].iter().all(|&w| w > 94.0), "{widest:?}");
    let views = poses
        .iter()
        .enumerate()
        .map(|(i, pose)| CalibView {
            name: format!("view_{i:03}"),
            object: object.clone(),
            image: project_corners(&truth, &board, pose)
                .into_iter()
                .map(|p| p.filter(|p| truth.contains(p)).expect("corner in the image"))
                .collect(),
        })
        .collect();
    (truth, views)
}

/// A lens that sees past 90 degrees, calibrated with FOV: the fit bends the poses of the views beyond 90 degrees
/// and would pass silently (RMS 1.2 px, every view used); the calibration's warning names those views. The true
/// model gets no such warning.
#[test]
fn fov_warns_about_views_past_ninety_degrees() {
    let (truth, views) = past_ninety_set();
    let calibrate_from = |name: &str, start: Vec<f64>| {
        let mut opts = CalibOptions::new(ModelKind::from_name(name).unwrap(), 640, 480);
        // From a start (Zhang's closed form refuses these views for every model: see the report).
        opts.initial = Some(start);
        let cal = calibrate(&views, &opts).unwrap();
        eprintln!("{name}: {}/15 views, RMS {:.3} px, warnings {:?}", cal.views_used(), cal.rms_px, cal.warnings);
        cal
    };
    let kb = calibrate_from("kannala-brandt", truth.params.clone());
    assert!(kb.rms_px < 1e-6 && kb.warnings.is_empty(), "{:?}", kb.warnings);
    // FOV with 2 tan(omega / 2) = 1 is the equidistant lens up to 90 degrees.
    let fov = calibrate_from("fov", vec![150.0, 150.0, 320.0, 240.0, 2.0 * 0.5f64.atan()]);
    let w: Vec<&String> = fov.warnings.iter().filter(|w| w.contains("past 90 degrees")).collect();
    assert_eq!(w.len(), 1, "{:?}", fov.warnings);
    assert!(w[0].contains("model fov") && w[0].contains("view_013"), "{}", w[0]);
    assert!(!w[0].contains("view_000") && !w[0].contains("view_011"), "{}", w[0]);
}

/// Both models go through the calibration file and come back equal, and project the same.
#[test]
fn calibration_file_round_trip() {
    use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance, SCHEMA_VERSION};
    let cams = [
        Camera::new(ModelKind::from_name("fov").unwrap(), vec![281.4, 280.2, 321.7, 238.9, 0.97], 640, 480).unwrap(),
        Camera::new(ModelKind::from_name("equiangular").unwrap(), vec![244.46, 245.2, 318.4, 242.2], 640, 480).unwrap(),
    ];
    let file = CalibrationFile {
        rigcal_calibration: SCHEMA_VERSION,
        cameras: vec![CameraEntry::new("a", &cams[0], None, None), CameraEntry::new("b", &cams[1], None, None)],
        provenance: Provenance {
            rigcal_version: "0.1.0".into(),
            date: "2026-12-15T08:00:00Z".into(),
            board: None,
            views_used: 15,
            views_total: 15,
            rms_px: 0.5,
        },
        rectification: Vec::new(),
        transforms: Vec::new(),
    };
    let text = file.to_yaml().unwrap();
    assert!(text.contains("model: fov") && text.contains("omega: 0.97") && text.contains("model: equiangular"));
    let back = CalibrationFile::from_yaml(&text, std::path::Path::new("mem.yaml")).unwrap();
    for (name, cam) in ["a", "b"].iter().zip(&cams) {
        let c = back.camera(name).unwrap();
        assert_eq!(&c, cam);
        let p = nalgebra::Vector3::new(0.4, -0.3, 1.1);
        assert_eq!(c.project(&p), cam.project(&p));
    }
}
