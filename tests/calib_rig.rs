//! Rig calibration on the renderer's ground truth: 3- and 4-camera rigs, exact and noisy corners, and bad inputs.

use nalgebra::{Isometry3, Vector2, Vector3};
use rigcal::board::Board;
use rigcal::calib::rig::{calibrate_rig, RigCameraInput, RigOptions, RigView};
use rigcal::calib::{CalibOptions, CalibView};
use rigcal::camera::{Camera, ModelKind};
use rigcal::error::Error;
use rigcal::synth::rng::Rng;
use rigcal::synth::{project_corners, simple_rig, RigCamera, SynthPlan, ViewSpec};

/// Baseline of the test rigs, metres.
const BASELINE: f64 = 0.08;
/// Toe-in of each camera relative to the previous one, degrees.
const TOE_IN_DEG: f64 = 4.0;
/// Largest error allowed, in reported standard deviations (norm over the three axes).
const STD_FACTOR: f64 = 4.0;
/// Frames drawn.
const FRAMES: usize = 14;

/// A rig plan of `count` cameras with slightly different intrinsics.
fn plan(count: usize, seed: u64) -> SynthPlan {
    let mut plan = SynthPlan::default_mono();
    let rig = simple_rig(count, BASELINE, TOE_IN_DEG).unwrap();
    plan.cameras = rig
        .into_iter()
        .enumerate()
        .map(|(i, cam_from_rig)| {
            let d = i as f64;
            let camera = Camera::new(
                ModelKind::PinholeRadtan5,
                vec![520.0 + 3.0 * d, 519.0 + 3.0 * d, 318.6 + d, 241.3 - d, -0.28, 0.09, 0.0008, -0.0005, 0.0],
                640,
                480,
            )
            .unwrap();
            RigCamera { camera, cam_from_rig }
        })
        .collect();
    if let ViewSpec::Generated { count, .. } = &mut plan.views {
        *count = FRAMES;
    }
    plan.seed = seed;
    plan
}

/// The cameras' inputs from the true corners: a view where every corner lands in the image; `noise_px`
/// Gaussian noise (seeded); `skip(camera, frame)` leaves views out.
fn inputs(plan: &SynthPlan, noise_px: f64, skip: &dyn Fn(usize, usize) -> bool) -> Vec<RigCameraInput> {
    let board: Board = plan.board;
    let frames = plan.rig_from_board().unwrap();
    let mut rng = Rng::new(plan.seed ^ 0x5eed);
    plan.cameras
        .iter()
        .enumerate()
        .map(|(ci, rc)| {
            let mut views = Vec::new();
            for (f, rig_from_board) in frames.iter().enumerate() {
                let corners = project_corners(&rc.camera, &board, &(rc.cam_from_rig * rig_from_board));
                if skip(ci, f) || !corners.iter().all(|c| c.is_some_and(|p| rc.camera.contains(&p))) {
                    continue;
                }
                let image: Vec<Vector2<f64>> = corners
                    .into_iter()
                    .flatten()
                    .map(|p| p + Vector2::new(noise_px * rng.normal(), noise_px * rng.normal()))
                    .collect();
                views.push(RigView {
                    frame: format!("frame{f:03}"),
                    view: CalibView { name: format!("cam{ci}/frame{f:03}.png"), object: board.corners(), image },
                });
            }
            RigCameraInput {
                name: format!("cam{ci}"),
                options: CalibOptions::new(rc.camera.model, rc.camera.width, rc.camera.height),
                views,
            }
        })
        .collect()
}

/// Rotation (radians) and translation (metres) errors of an estimated `cam_from_rig`.
fn pose_error(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let d = est.inverse() * truth;
    (d.rotation.angle(), (est.translation.vector - truth.translation.vector).norm())
}

/// Per camera: rotation and translation errors, and the norms of their reported standard deviations.
type PoseErrors = Vec<(f64, f64, f64, f64)>;

fn run(count: usize, noise: f64, seed: u64, skip: &dyn Fn(usize, usize) -> bool) -> (PoseErrors, f64) {
    let plan = plan(count, seed);
    let inp = inputs(&plan, noise, skip);
    for c in &inp {
        eprintln!("{}: {} views", c.name, c.views.len());
    }
    let cal = calibrate_rig(&inp, &RigOptions::default()).unwrap();
    let mut errors = Vec::new();
    for (c, rc) in cal.cameras.iter().zip(&plan.cameras) {
        let (er, et) = pose_error(&c.cam_from_rig, &rc.cam_from_rig);
        let fx_err = (c.camera.params[0] - rc.camera.params[0]).abs();
        eprintln!(
            "{count} cameras, noise {noise}: {} rms {:.4} px, rotation error {er:.3e} rad, translation error \
             {et:.3e} m (std {:.2e} rad, {:.2e} m), fx error {fx_err:.3e} (mono {:.3e})",
            c.name,
            c.rms_px,
            c.cam_from_rig_std[1],
            c.cam_from_rig_std[3],
            (c.mono.camera.params[0] - rc.camera.params[0]).abs()
        );
        let s = &c.cam_from_rig_std;
        let (sr, st) = (Vector3::new(s[0], s[1], s[2]).norm(), Vector3::new(s[3], s[4], s[5]).norm());
        errors.push((er, et, sr, st));
    }
    for p in &cal.pairs {
        eprintln!("  pair {}-{}: {} common frames, rms {:.4} px", p.a, p.b, p.common_frames, p.rms_px);
    }
    eprintln!(
        "  joint solve: {} iterations, {} ({:.1} ms), initial rms {:.4}, final {:.4}",
        cal.iterations, cal.reason, cal.ms, cal.initial_rms_px, cal.rms_px
    );
    (errors, cal.rms_px)
}

#[test]
fn exact_corners_recover_three_and_four_camera_rigs() {
    for count in [3, 4] {
        let (errors, rms) = run(count, 0.0, 3, &|_, _| false);
        assert!(rms < 1e-6, "rms {rms}");
        for (i, (er, et, _, _)) in errors.iter().enumerate() {
            assert!(*er < 1e-6 && *et < 1e-6, "{count} cameras, camera {i}: errors {er:e} rad, {et:e} m");
        }
    }
}

#[test]
fn noisy_corners_give_small_errors() {
    // Some frames are seen by one camera only (they still serve its intrinsics).
    let skip = |c: usize, f: usize| c > 0 && (f + c).is_multiple_of(5);
    for (count, seed) in [(3, 5), (4, 7)] {
        let (errors, rms) = run(count, 0.1, seed, &skip);
        assert!(rms > 0.05 && rms < 0.15, "rms {rms}");
        for (i, (er, et, sr, st)) in errors.iter().enumerate() {
            assert!(*er < 3e-3 && *et < 1e-3, "{count} cameras, camera {i}: errors {er:e} rad, {et:e} m");
            // The standard deviations describe the errors (camera 0 is the reference: no error, no std).
            if i > 0 {
                assert!(
                    *er < STD_FACTOR * sr && *et < STD_FACTOR * st,
                    "camera {i}: {er:e} vs {sr:e}, {et:e} vs {st:e}"
                );
            }
        }
    }
}

/// Moves the board in camera `cam`'s view of frame `frame` by `shift` (metres, board frame), as if the board had
/// moved between the cameras' exposures.
fn desynchronise(plan: &SynthPlan, inputs: &mut [RigCameraInput], cam: usize, frame: usize, shift: Vector3<f64>) {
    let board: Board = plan.board;
    let frames = plan.rig_from_board().unwrap();
    let rc = &plan.cameras[cam];
    let moved = frames[frame] * Isometry3::translation(shift.x, shift.y, shift.z);
    let corners = project_corners(&rc.camera, &board, &(rc.cam_from_rig * moved));
    let id = format!("frame{frame:03}");
    let view = inputs[cam].views.iter_mut().find(|v| v.frame == id).expect("the camera sees the frame");
    view.view.image = corners.into_iter().map(|p| p.expect("the moved board stays in view")).collect();
}

#[test]
fn a_desynchronised_view_is_left_out_and_reported() {
    // Camera 2's view of frame 6 shows the board 4 mm away from where cameras 0 and 1 saw it: each view alone is
    // a perfect board view (the mono calibration keeps it), only the rig sees the disagreement.
    let plan = plan(3, 5);
    let mut inp = inputs(&plan, 0.1, &|_, _| false);
    desynchronise(&plan, &mut inp, 2, 6, Vector3::new(0.004, -0.002, 0.0));
    let cal = calibrate_rig(&inp, &RigOptions::default()).unwrap();
    for v in &cal.inconsistent_views {
        eprintln!("left out: camera {} frame {} rms {:.3} px (median {:.3})", v.camera, v.frame, v.rms_px, v.median_px);
    }
    assert_eq!(cal.inconsistent_views.len(), 1, "{:?}", cal.inconsistent_views);
    assert_eq!((cal.inconsistent_views[0].camera, cal.inconsistent_views[0].frame.as_str()), (2, "frame006"));
    assert!(cal.warnings.iter().any(|w| w.contains("cam2") && w.contains("frame006")), "{:?}", cal.warnings);
    let f6 = cal.frames.iter().find(|f| f.id == "frame006").unwrap();
    assert_eq!(f6.cameras, vec![0, 1]);
    // The result is as good as without the bad view: errors within the reported uncertainty.
    for (c, rc) in cal.cameras.iter().zip(&plan.cameras).skip(1) {
        let (er, et) = pose_error(&c.cam_from_rig, &rc.cam_from_rig);
        let s = &c.cam_from_rig_std;
        let (sr, st) = (Vector3::new(s[0], s[1], s[2]).norm(), Vector3::new(s[3], s[4], s[5]).norm());
        eprintln!("{}: errors {er:.2e} rad {et:.2e} m, std {sr:.2e} {st:.2e}", c.name);
        assert!(er < STD_FACTOR * sr && et < STD_FACTOR * st, "{}: {er:e} vs {sr:e}, {et:e} vs {st:e}", c.name);
    }
    // Clean data: nothing is left out.
    let clean = calibrate_rig(&inputs(&plan, 0.1, &|_, _| false), &RigOptions::default()).unwrap();
    assert!(clean.inconsistent_views.is_empty(), "{:?}", clean.inconsistent_views);
}

#[test]
fn a_view_a_camera_cannot_spare_is_kept_with_a_warning() {
    // Camera 2 sees 3 frames only (the mono minimum): its desynchronised view of frame 6 stays in, with a warning.
    let plan = plan(3, 5);
    let mut inp = inputs(&plan, 0.1, &|c, f| c == 2 && ![2, 6, 9].contains(&f));
    assert_eq!(inp[2].views.len(), 3);
    // With three views the camera absorbs much of a small shift; 15 mm stands out.
    desynchronise(&plan, &mut inp, 2, 6, Vector3::new(0.015, -0.008, 0.0));
    let cal = calibrate_rig(&inp, &RigOptions::default()).unwrap();
    for c in &cal.cameras {
        eprintln!("{}: rms {:.3} px, mono {:.3} px", c.name, c.rms_px, c.mono.rms_px);
    }
    assert!(cal.inconsistent_views.is_empty(), "{:?}", cal.inconsistent_views);
    assert!(
        cal.warnings.iter().any(|w| w.contains("cam2") && w.contains("frame006") && w.contains("is kept")),
        "{:?}",
        cal.warnings
    );
}

#[test]
fn robust_loss_in_the_joint_solve() {
    use rigcal::calib::Loss;
    let plan = plan(3, 5);
    let inp = inputs(&plan, 0.1, &|_, _| false);
    let plain = calibrate_rig(&inp, &RigOptions::default()).unwrap();
    // Huber with a scale well above the noise changes almost nothing on clean data.
    let huber = calibrate_rig(&inp, &RigOptions { loss: Loss::Huber(1.0), ..RigOptions::default() }).unwrap();
    assert_eq!(huber.loss.name(), "huber(1 px)");
    for (a, b) in plain.cameras.iter().zip(&huber.cameras).skip(1) {
        let (er, et) = pose_error(&a.cam_from_rig, &b.cam_from_rig);
        assert!(er < 1e-6 && et < 1e-7, "{er:e} {et:e}");
    }
    // Cauchy with a scale at the noise level down-weights every corner a little: still close.
    let cauchy = calibrate_rig(&inp, &RigOptions { loss: Loss::Cauchy(0.1), ..RigOptions::default() }).unwrap();
    for (c, rc) in cauchy.cameras.iter().zip(&plan.cameras).skip(1) {
        let (er, et) = pose_error(&c.cam_from_rig, &rc.cam_from_rig);
        assert!(er < 3e-3 && et < 1e-3, "{er:e} {et:e}");
    }
    let bad = calibrate_rig(&inp, &RigOptions { loss: Loss::Huber(-1.0), ..RigOptions::default() });
    assert!(matches!(bad, Err(Error::InvalidArgument(_))), "{bad:?}");
}

#[test]
fn disconnected_rig_names_the_cameras() {
    let plan = plan(3, 3);
    let mut inp = inputs(&plan, 0.0, &|_, _| false);
    for v in &mut inp[2].views {
        v.frame = format!("other_{}", v.frame);
    }
    let err = calibrate_rig(&inp, &RigOptions::default()).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    match &err {
        Error::RigDisconnected { disconnected, .. } => assert_eq!(disconnected, "cam2"),
        e => panic!("unexpected error {e}"),
    }
    assert!(msg.contains("cam2") && msg.contains("not connected"));
}

#[test]
fn camera_without_detections_is_named() {
    let plan = plan(3, 3);
    let mut inp = inputs(&plan, 0.0, &|_, _| false);
    inp[1].views.clear();
    let err = calibrate_rig(&inp, &RigOptions::default()).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(&err, Error::RigCamera { camera, .. } if camera == "cam1"), "{msg}");
    // Too few views is named too.
    let mut inp = inputs(&plan, 0.0, &|_, _| false);
    inp[2].views.truncate(2);
    let msg = calibrate_rig(&inp, &RigOptions::default()).unwrap_err().to_string();
    assert!(msg.starts_with("camera cam2:") && msg.contains("usable view"), "{msg}");
}

mod common;

/// Bouguet's baseline of the OpenCV stereo sample (his 14 pairs), millimetres.
const BOUGUET_BASELINE_MM: f64 = 99.80;
/// Allowed distance from it, millimetres (issue 4).
const BASELINE_TOLERANCE_MM: f64 = 0.5;
/// OpenCV stereoCalibrate's RMS on these pairs with free intrinsics, pixels.
const OPENCV_STEREO_RMS_PX: f64 = 0.444;

#[test]
fn opencv_stereo_sample_baseline() {
    let Some(inputs) = common::opencv_stereo_rig_inputs() else { return };
    let cal = calibrate_rig(&inputs, &RigOptions::default()).unwrap();
    let baseline_mm = 1e3 * cal.cameras[1].cam_from_rig.translation.vector.norm();
    eprintln!(
        "opencv-stereo-9x6: baseline {baseline_mm:.3} mm (Bouguet {BOUGUET_BASELINE_MM}), stereo RMS {:.4} px, \
         {} common frames",
        cal.rms_px, cal.pairs[0].common_frames
    );
    assert_eq!(cal.pairs[0].common_frames, 13);
    assert!((baseline_mm - BOUGUET_BASELINE_MM).abs() < BASELINE_TOLERANCE_MM, "baseline {baseline_mm} mm");
    assert!(cal.rms_px <= OPENCV_STEREO_RMS_PX, "RMS {}", cal.rms_px);
}
