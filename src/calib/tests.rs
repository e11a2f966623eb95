//! Unit tests of the calibration pipeline on corners projected through known cameras.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3, Vector6};

use super::observation::{CameraBlock, Link, Observation, Problem, State};
use super::*;
use crate::board::Board;
use crate::synth::{generate_poses, rng::Rng};

/// One camera of every model of the registry: its first example (the registry's generic tests fail for a row
/// without one). In registry order, so index 2 is `pinhole-radtan5` and 4 `pinhole-k1k2-skew`.
pub(crate) fn cameras() -> Vec<Camera> {
    let cams: Vec<Camera> = crate::camera::MODELS
        .iter()
        .map(|m| {
            let e = m.examples.first().unwrap_or_else(|| panic!("{}: no example parameters", m.name));
            Camera::new(m.kind(), e.params.to_vec(), e.width, e.height).unwrap()
        })
        .collect();
    assert_eq!(cams[2].model, ModelKind::PinholeRadtan5);
    assert_eq!(cams[4].model, ModelKind::PinholeK1k2Skew);
    cams
}

/// Views of a `cols x rows` board through `cam` at generated poses, with Gaussian pixel noise `noise`.
pub(crate) fn views(cam: &Camera, board: &Board, n: usize, seed: u64, noise: f64) -> Vec<CalibView> {
    let poses = generate_poses(cam, board, n, 50.0, seed).unwrap();
    let mut rng = Rng::new(seed ^ 0x5eed);
    poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let object = board.corners();
            let image = object
                .iter()
                .map(|x| {
                    let px = cam.project(&(pose * Point3::from(*x)).coords).unwrap();
                    px + Vector2::new(rng.normal(), rng.normal()) * noise
                })
                .collect();
            CalibView { name: format!("view{i:02}"), object, image }
        })
        .collect()
}

fn board() -> Board {
    Board { cols: 10, rows: 10, square: 0.03 }
}

#[test]
fn noise_free_round_trip_recovers_every_model() {
    for cam in cameras() {
        let v = views(&cam, &board(), 12, 7, 0.0);
        let cal = calibrate(&v, &CalibOptions::new(cam.model, cam.width, cam.height))
            .unwrap_or_else(|e| panic!("{:?}: {e}", cam.model));
        if cam.model == ModelKind::PinholeRational8 {
            // Numerator and denominator trade against each other: the coefficients are not identifiable at this
            // field of view (the solver says so), the projection is. Compare the projections over the image.
            assert!(cal.warnings.iter().any(|w| w.contains("not separately determined")), "{:?}", cal.warnings);
            // Over the part of the image the views cover (extrapolation beyond the data is not determined).
            let mut worst = 0.0f64;
            for px in v.iter().flat_map(|w| w.image.iter()) {
                let ray = cam.unproject(px).unwrap();
                worst = worst.max((cal.camera.project(&ray.at(1.0)).unwrap() - px).norm());
            }
            eprintln!("pinhole-rational8: projections differ by at most {worst:.1e} px over the views' corners");
            assert!(worst < 1e-6, "rational8: projections differ by {worst} px");
            continue;
        }
        let mut worst = 0.0f64;
        for (k, (est, truth)) in cal.camera.params.iter().zip(&cam.params).enumerate() {
            let name = cam.model.param_names()[k];
            let tol = 1e-6 * truth.abs().max(1e-3);
            worst = worst.max((est - truth).abs() / truth.abs().max(1e-3));
            assert!((est - truth).abs() <= tol, "{:?} {name}: {est} vs {truth}", cam.model);
        }
        eprintln!("{}: worst relative parameter error {worst:.1e}", cam.model.name());
        assert!(cal.rms_px < 1e-8, "{:?}: rms {}", cam.model, cal.rms_px);
        assert!(cal.views.iter().all(|v| v.used && !v.outlier));
    }
}

#[test]
fn gradient_matches_numeric_differences() {
    // The solver's first step from a perturbed start must point downhill: the Gauss-Newton gradient of every
    // parameter and pose coordinate equals central differences of the cost, for every model of these tests and
    // every loss (the observation model's own test covers every chain shape).
    for cam in cameras() {
        let b = Board { cols: 6, rows: 5, square: 0.04 };
        let v = views(&cam, &b, 3, 3, 0.3);
        let poses: Vec<Transform> =
            generate_poses(&cam, &b, 3, 50.0, 3).unwrap().iter().map(Transform::from_isometry).collect();
        for loss in [Loss::Squared, Loss::Huber(0.2), Loss::Cauchy(0.3)] {
            let observations = v
                .iter()
                .enumerate()
                .map(|(f, v)| Observation {
                    camera: 0,
                    chain: vec![Link::Frame(f)],
                    object: &v.object,
                    image: &v.image,
                    active: vec![true; v.image.len()],
                })
                .collect();
            let block =
                CameraBlock { model: cam.model.model(), layout: ParamLayout::new(cam.model, &[], None).unwrap() };
            let problem = Problem::new(vec![block], observations, 0, v.len(), loss).unwrap();
            let state = State { params: vec![cam.params.clone()], globals: Vec::new(), frames: poses.clone() };
            let sys = problem.normal_equations(&state).unwrap();
            let n = cam.params.len();
            for col in 0..n + 6 * poses.len() {
                let h = if col < n { 1e-6 * (1.0 + cam.params[col].abs()) } else { 1e-7 };
                let at = |h: f64| {
                    let mut g = nalgebra::DVector::zeros(n);
                    let mut l = vec![Vector6::zeros(); poses.len()];
                    if col < n {
                        g[col] = h;
                    } else {
                        l[(col - n) / 6][(col - n) % 6] = h;
                    }
                    problem.total_cost(&problem.moved(&state, &g, &l)).unwrap()
                };
                let num = (at(h) - at(-h)) / (2.0 * h);
                let ana = if col < n { sys.g[col] } else { sys.gp[(col - n) / 6][(col - n) % 6] };
                assert!(
                    (num - ana).abs() <= 1e-5 * (1.0 + num.abs()),
                    "{:?} {loss:?} column {col}: {ana} vs {num}",
                    cam.model
                );
            }
        }
    }
}

#[test]
fn fixed_and_tied_parameters_stay_put() {
    let cam = &cameras()[2];
    let v = views(cam, &board(), 10, 11, 0.1);
    let mut opts = CalibOptions::new(cam.model, 640, 480);
    opts.fixed = vec![FixedParam::new("k3"), FixedParam::at("cx", 320.0), FixedParam::at("cy", 240.0)];
    opts.aspect = Some(1.0);
    let cal = calibrate(&v, &opts).unwrap();
    let p = &cal.camera.params;
    assert_eq!(p[8], 0.0);
    assert_eq!((p[2], p[3]), (320.0, 240.0));
    assert!((p[1] - p[0]).abs() < 1e-9);
    assert_eq!(cal.std[8], 0.0);
    assert!(cal.std[0] > 0.0 && (cal.std[1] - cal.std[0]).abs() < 1e-9 * cal.std[0]);
    assert!(cal.held[8] && cal.held[2] && cal.held[1] && !cal.held[0]);
    // Zhang's model with the skew held at zero.
    let zc = &cameras()[4];
    let mut truth = zc.clone();
    truth.params[4] = 0.0;
    let v = views(&truth, &board(), 8, 5, 0.0);
    let mut opts = CalibOptions::new(zc.model, 640, 480);
    opts.fixed = vec![FixedParam::new("skew")];
    let cal = calibrate(&v, &opts).unwrap();
    assert_eq!(cal.camera.params[4], 0.0);
    assert!((cal.camera.params[0] - truth.params[0]).abs() < 1e-6 * truth.params[0]);
    let bad = CalibOptions { fixed: vec![FixedParam::new("k9")], ..CalibOptions::new(zc.model, 640, 480) };
    assert!(matches!(calibrate(&v, &bad), Err(Error::UnknownParam { .. })));
}

#[test]
fn standard_deviations_match_the_scatter_of_estimates() {
    // Over seeds, the error of fx divided by its reported std must have a spread near 1.
    let cam = &cameras()[2];
    let mut z = Vec::new();
    for seed in 0..24 {
        let v = views(cam, &board(), 10, 100 + seed, 0.3);
        let cal = calibrate(&v, &CalibOptions::new(cam.model, 640, 480)).unwrap();
        for k in [0, 2, 3, 4] {
            z.push((cal.camera.params[k] - cam.params[k]) / cal.std[k]);
        }
        assert!((cal.sigma_px - 0.3).abs() < 0.03, "sigma {}", cal.sigma_px);
    }
    let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    assert!((0.6..1.5).contains(&rms), "normalised errors have RMS {rms}");
}

#[test]
fn fewer_than_three_views_is_refused() {
    let cam = &cameras()[2];
    let v = views(cam, &board(), 2, 1, 0.0);
    match calibrate(&v, &CalibOptions::new(cam.model, 640, 480)) {
        Err(Error::TooFewViews { usable: 2, needed: 3, .. }) => {}
        other => panic!("expected TooFewViews, got {other:?}"),
    }
}

/// Fronto-parallel poses at one distance, turned in the image plane and shifted.
fn fronto_parallel(cam: &Camera, n: usize, noise: f64) -> Vec<CalibView> {
    let b = Board { cols: 9, rows: 6, square: 0.03 };
    let mut rng = Rng::new(9);
    (0..n)
        .map(|i| {
            let roll = 0.4 * i as f64;
            let rot = UnitQuaternion::from_scaled_axis(Vector3::z() * roll);
            let centre = rot * Vector3::new(0.12, 0.075, 0.0);
            let t = Vector3::new(0.02 * (i as f64 - 2.0), 0.01 * (i % 3) as f64, 0.6) - centre;
            let pose = Isometry3::from_parts(Translation3::from(t), rot);
            let object = b.corners();
            let image = object
                .iter()
                .map(|x| {
                    cam.project(&(pose * Point3::from(*x)).coords).unwrap()
                        + Vector2::new(rng.normal(), rng.normal()) * noise
                })
                .collect();
            CalibView { name: format!("fp{i}"), object, image }
        })
        .collect()
}

#[test]
fn fronto_parallel_views_are_degenerate() {
    let cam = &cameras()[2];
    for noise in [0.0, 0.2] {
        let v = fronto_parallel(cam, 6, noise);
        match calibrate(&v, &CalibOptions::new(cam.model, 640, 480)) {
            Err(e) if e.degenerate_reason().is_some() => {
                let msg = e.degenerate_reason().unwrap_or_default();
                assert!(msg.contains("fronto-parallel") || msg.contains("focal"), "{msg}");
                if let Error::DegenerateSolve { partial, .. } = &e {
                    // The partial result says where the solver stopped and what it could not determine.
                    assert_eq!(partial.params.len(), cam.params.len());
                    assert!(!partial.undetermined.is_empty() && partial.rms_px.is_finite(), "{partial:?}");
                }
            }
            other => panic!("noise {noise}: expected a degenerate-data error, got {other:?}"),
        }
    }
}

#[test]
fn an_unobservable_focal_length_returns_the_partial_result() {
    // Views that determine the principal point poorly and the focal length not at all: a distant, nearly
    // fronto-parallel board with the closed form given as a start.
    let cam = &cameras()[2];
    let v = fronto_parallel(cam, 6, 0.2);
    let mut opts = CalibOptions::new(cam.model, 640, 480);
    opts.initial = Some(cam.params.clone());
    match calibrate(&v, &opts) {
        Err(Error::DegenerateSolve { reason, partial }) => {
            assert!(reason.contains("focal") || reason.contains("determine"), "{reason}");
            assert_eq!(partial.param_names.len(), cam.params.len());
            assert!(!partial.undetermined.is_empty(), "{partial:?}");
            assert!(partial.rms_px < 1.0, "{partial:?}");
        }
        other => panic!("expected DegenerateSolve, got {other:?}"),
    }
}

#[test]
fn a_view_with_corners_in_the_wrong_order_is_flagged() {
    let cam = &cameras()[2];
    let mut v = views(cam, &board(), 10, 21, 0.1);
    // Swap two rows of view 3 (not a rigid reordering of the board), and read view 6 column-major.
    let cols = 10;
    for c in 0..cols {
        v[3].image.swap(2 * cols + c, 5 * cols + c);
    }
    let orig = v[6].image.clone();
    for r in 0..10 {
        for c in 0..10 {
            v[6].image[r * cols + c] = orig[c * cols + ((r + 3) % 10)];
        }
    }
    let cal = calibrate(&v, &CalibOptions::new(cam.model, 640, 480)).unwrap();
    for i in [3, 6] {
        assert!(cal.views[i].outlier && !cal.views[i].used, "view {i}: {:?}", cal.views[i].note);
        assert!(cal.views[i].note.is_some());
    }
    assert_eq!(cal.views_used(), 8);
    assert!((cal.camera.params[0] - cam.params[0]).abs() < 1.0);
    let report = CalibReport::new(&cal, "cam0");
    assert_eq!(report.outliers.views.len(), 2);
}

#[test]
fn a_gross_corner_is_flagged_and_robust_loss_resists_it() {
    let cam = &cameras()[2];
    let mut v = views(cam, &board(), 10, 31, 0.1);
    v[2].image[17] += Vector2::new(9.0, -7.0);
    let cal = calibrate(&v, &CalibOptions::new(cam.model, 640, 480)).unwrap();
    assert_eq!(cal.views[2].outlier_corners, vec![17]);
    assert!(cal.views.iter().enumerate().all(|(i, w)| i == 2 || w.outlier_corners.is_empty()));
    let mut opts = CalibOptions::new(cam.model, 640, 480);
    opts.loss = Loss::Cauchy(1.0);
    let robust = calibrate(&v, &opts).unwrap();
    assert!((robust.camera.params[2] - cam.params[2]).abs() < (cal.camera.params[2] - cam.params[2]).abs() + 0.05);
    opts.loss = Loss::Squared;
    opts.drop_outlier_corners = true;
    let dropped = calibrate(&v, &opts).unwrap();
    assert_eq!(dropped.views[2].dropped_corners, vec![17]);
}
