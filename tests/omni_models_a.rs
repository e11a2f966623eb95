//! The EUCM and Mei models (issue 9, "Models"): parameter checks, noise-free synthetic round trips through the mono
//! solver, and the real fisheye figures (skipping with a notice when `../shared/data` is absent).

mod common;

use nalgebra::Point3;
use rigcal::board::Board;
use rigcal::calib::{calibrate, CalibOptions, CalibView, Calibration, DEFAULT_MAX_ITERATIONS};
use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::generate_poses;

fn model(name: &str) -> ModelKind {
    ModelKind::from_name(name).unwrap()
}

/// Noise-free views of a board through `cam` at generated poses.
fn synth_views(cam: &Camera, board: &Board, n: usize, tilt: f64, seed: u64) -> Vec<CalibView> {
    generate_poses(cam, board, n, tilt, seed)
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let object = board.corners();
            let image = object.iter().map(|x| cam.project(&(pose * Point3::from(*x)).coords).unwrap()).collect();
            CalibView { name: format!("view{i:02}"), object, image }
        })
        .collect()
}

/// Calibrates the truth's model on noise-free views (at most `iterations` solver iterations) and returns the
/// worst relative parameter error.
fn round_trip(truth: &Camera, n: usize, tilt: f64, iterations: usize) -> (Calibration, f64) {
    let board = Board { cols: 10, rows: 8, square: 0.03 };
    let views = synth_views(truth, &board, n, tilt, 11);
    let mut opts = CalibOptions::new(truth.model, truth.width, truth.height);
    opts.max_iterations = iterations;
    let cal = calibrate(&views, &opts).unwrap_or_else(|e| panic!("{}: {e}", truth.model));
    let mut worst = 0.0f64;
    for (k, (est, t)) in cal.camera.params.iter().zip(&truth.params).enumerate() {
        let rel = (est - t).abs() / t.abs().max(1e-3);
        eprintln!("{} {}: {est} vs {t} ({rel:.1e})", truth.model, truth.model.param_names()[k]);
        worst = worst.max(rel);
    }
    eprintln!(
        "{}: rms {:.2e} px, worst relative error {worst:.1e}, {:?}, warnings {:?}",
        truth.model, cal.rms_px, cal.solver, cal.warnings
    );
    (cal, worst)
}

#[test]
fn eucm_noise_free_round_trip_recovers_the_parameters() {
    let truth = Camera::new(model("eucm"), vec![380.0, 381.0, 320.0, 240.0, 0.63, 1.1], 640, 480).unwrap();
    let (cal, worst) = round_trip(&truth, 16, 50.0, DEFAULT_MAX_ITERATIONS);
    assert!(worst < 1e-6, "{worst}");
    assert!(cal.rms_px < 1e-8 && cal.solver.converged);
}

#[test]
fn mei_noise_free_round_trip_recovers_the_parameters() {
    // The ros-fisheye lens as Mei fits it (xi near 1, strong k1): converges within the default iteration limit.
    let ros = [0.9065, 553.27, 551.49, 400.36, 268.81, -0.4714, 0.1611, 0.0049, -0.00077];
    let truth = Camera::new(model("mei"), ros.to_vec(), 800, 503).unwrap();
    let (cal, worst) = round_trip(&truth, 16, 50.0, DEFAULT_MAX_ITERATIONS);
    assert!(worst < 1e-6, "{worst}");
    assert!(cal.rms_px < 1e-8 && cal.solver.converged);
}

#[test]
fn mei_far_from_its_start_is_reached_from_an_alternative_start() {
    // xi = 1.6 against the main start's xi = 1: xi, the focal lengths and k1 trade against each other along a
    // curved valley (they agree to third order in the angle), which the solver follows slowly from xi = 1 (about
    // 230 iterations; not converged after the default 100, rms 4e-4 px there). The registry's further starts
    // (xi = 0.5 and 2) include one beside the truth, and the solve from it converges within the default limit.
    let truth =
        Camera::new(model("mei"), vec![1.6, 754.0, 752.0, 400.0, 274.0, -0.05, 0.01, 0.0005, -0.0003], 800, 503)
            .unwrap();
    let (cal, worst) = round_trip(&truth, 16, 50.0, DEFAULT_MAX_ITERATIONS);
    assert!(worst < 1e-6, "{worst}");
    assert!(cal.rms_px < 1e-8 && cal.solver.converged);
}

fn calibrate_real(set: &str, square: f64, models: &[&str]) -> Option<Vec<(String, Calibration, usize)>> {
    common::calibrate_models(set, square, models).map(|(cals, _)| cals)
}

#[test]
fn ros_fisheye_eucm_and_mei_against_kannala_brandt() {
    let models = ["kannala-brandt", "eucm", "mei", "double-sphere"];
    let Some(cals) = calibrate_real("ros-fisheye-8x6/mono", 0.039, &models) else { return };
    for (name, cal, n) in &cals {
        assert_eq!((*n, cal.views_used()), (24, 24), "{name}");
        assert!(cal.solver.converged, "{name}");
    }
    let rms: Vec<f64> = cals.iter().map(|c| c.1.rms_px).collect();
    let (kb, eucm, mei, ds) = (rms[0], rms[1], rms[2], rms[3]);
    // Measured: Kannala-Brandt 0.4597, EUCM 0.4635, Mei 0.4426, double sphere 0.4635 px.
    // Mei (9 parameters, with tangential terms) fits better than Kannala-Brandt.
    assert!(mei <= kb, "mei {mei} vs Kannala-Brandt {kb}");
    // EUCM (6 parameters) does not reach Kannala-Brandt's 8: 0.8 % above it, as double sphere (its near-equivalent
    // with as many parameters, fitted independently) to within 0.001 px, so the shortfall is the model's.
    assert!(eucm <= 1.01 * kb, "eucm {eucm} vs Kannala-Brandt {kb}");
    assert!((eucm - ds).abs() < 1e-3, "eucm {eucm} vs double sphere {ds}");
    // Started from Kannala-Brandt's calibration (each model fitted to it over the corners' field of view), EUCM
    // and double sphere end where their own start took them: the shortfall is not a local minimum.
    let Some((views, w, h, _)) = common::detected_views("ros-fisheye-8x6/mono", "8x6", 0.039) else { return };
    for (name, own) in [("eucm", eucm), ("double-sphere", ds)] {
        let fit = rigcal::camera::fit_model(&cals[0].1.camera, model(name), 100.0).unwrap();
        let mut opts = CalibOptions::new(model(name), w, h);
        opts.initial = Some(fit.camera.params.clone());
        // EUCM's optimum here has beta = 0.995, next to the unified model (beta = 1), which is double sphere at
        // xi = 0; there, to first order, a change of xi is a change of fx, fy and alpha (the denominator's
        // derivative in xi is D + (1 - 2 alpha) dD/dalpha), so a double-sphere solve that ends at xi ~ 0 is
        // rightly reported as not determining them; its partial solve still says where it ended.
        let rms = match calibrate(&views, &opts) {
            Ok(cal) => cal.rms_px,
            Err(rigcal::Error::DegenerateSolve { partial, .. }) if name == "double-sphere" => {
                let xi = partial.params[4];
                assert!(xi.abs() < 0.05, "double sphere undetermined away from xi = 0: xi {xi}");
                partial.rms_px
            }
            Err(e) => panic!("{name}: {e}"),
        };
        eprintln!("{name}: from the Kannala-Brandt fit ({:.4} px) RMS {rms:.6} vs {own:.6}", fit.rms_px);
        assert!((rms - own).abs() < 1e-5, "{name}: {rms} vs {own}");
    }
}

#[test]
fn ocamcalib_fish_1_calibrates_all_views_with_eucm_and_mei() {
    let models = ["kannala-brandt", "eucm", "mei"];
    let Some(cals) = calibrate_real("ocamcalib-fisheye/fish_1", 0.0325, &models) else { return };
    for (name, cal, n) in &cals {
        assert_eq!((*n, cal.views_used()), (15, 15), "{name}");
        assert!(cal.solver.converged, "{name}");
    }
    // Measured: Kannala-Brandt 0.3751, EUCM 0.3766, Mei 0.3716 px (0.3738 before its alternative starts: xi 2.29 from the start at 2).
    let kb = cals[0].1.rms_px;
    for (name, cal, _) in &cals[1..] {
        assert!(cal.rms_px <= 1.01 * kb, "{name}: {} vs Kannala-Brandt {kb}", cal.rms_px);
    }
}

#[test]
fn parameters_outside_their_range_are_refused_by_name() {
    let eucm = model("eucm");
    for (alpha, beta, bad) in [(1.2, 1.0, "alpha"), (-0.1, 1.0, "alpha"), (0.5, 0.0, "beta"), (0.5, -2.0, "beta")] {
        let err = Camera::new(eucm, vec![300.0, 300.0, 320.0, 240.0, alpha, beta], 640, 480).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(&format!("parameter {bad} ")) && msg.contains("eucm"), "{msg}");
    }
    assert!(Camera::new(eucm, vec![300.0, 300.0, 320.0, 240.0, 1.0, 0.5], 640, 480).is_ok());
    let mei = model("mei");
    let err = Camera::new(mei, vec![-0.01, 600.0, 600.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0], 640, 480).unwrap_err();
    assert!(err.to_string().contains("parameter xi = -0.01"), "{err}");
    assert!(Camera::new(mei, vec![0.0, 600.0, 600.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0], 640, 480).is_ok());
}

#[test]
fn calibration_files_round_trip_and_bad_parameters_are_refused_with_the_file_named() {
    use rigcal::calibfile::{load, save, CalibrationFile, CameraEntry, Provenance, SCHEMA_VERSION};
    let eucm = Camera::new(model("eucm"), vec![290.07, 288.98, 399.15, 273.72, 0.7515, 0.9951], 800, 503).unwrap();
    let mei = Camera::new(
        model("mei"),
        vec![0.9065, 553.27, 551.49, 400.36, 268.81, -0.4714, 0.1611, 0.0049, -0.00077],
        800,
        503,
    )
    .unwrap();
    let file = CalibrationFile {
        rigcal_calibration: SCHEMA_VERSION,
        cameras: vec![CameraEntry::new("eucm", &eucm, None, None), CameraEntry::new("mei", &mei, None, None)],
        provenance: Provenance {
            rigcal_version: "0.1.0".into(),
            date: "2026-12-15T08:00:00Z".into(),
            board: None,
            views_used: 24,
            views_total: 24,
            rms_px: 0.44,
        },
        rectification: Vec::new(),
        transforms: Vec::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("omni.yaml");
    save(&path, &file).unwrap();
    let back = load(&path).unwrap();
    assert_eq!(back, file);
    assert_eq!((back.camera("eucm").unwrap(), back.camera("mei").unwrap()), (eucm, mei));
    // Saving checks the cameras, so the bad files are edited by hand.
    let text = std::fs::read_to_string(&path).unwrap();
    for (from, to, needle) in
        [("xi: 0.9065", "xi: -0.5", "parameter xi = -0.5"), ("alpha: 0.7515", "alpha: 1.5", "parameter alpha = 1.5")]
    {
        assert!(text.contains(from), "{text}");
        let bad = dir.path().join("bad.yaml");
        std::fs::write(&bad, text.replace(from, to)).unwrap();
        let msg = load(&bad).unwrap_err().to_string();
        assert!(msg.contains("bad.yaml") && msg.contains(needle), "{msg}");
    }
}
