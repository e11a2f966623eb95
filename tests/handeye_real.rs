//! Eye-in-hand calibration on the real KUKA set (`kuka-handeye/kuka_2`: 28 images of a 24x17 board of 15 mm
//! squares, `RobotPosesVec.txt` line i the robot's base_from_gripper for image i) against OpenCV 5.1's
//! `calibrateHandEye` (`bench/handeye_kuka_opencv.py`: findChessboardCornersSB corners, calibrateCamera, its
//! per-view poses). Skips when the data is absent.

mod common;

use nalgebra::{Matrix3, Vector3};
use rigcal::board::Board;
use rigcal::calib::handeye::estimate::CERTIFIED_AVAILABLE;
use rigcal::calib::handeye::poses::refine_poses;
use rigcal::calib::handeye::{closed_form, refine, refine_with, ClosedForm, HandEyeView, RefineOptions, Setup};
use rigcal::calib::handeye::{estimate, EstimateInput, Method};
use rigcal::calib::{calibrate, CalibOptions};
use rigcal::camera::ModelKind;
use rigcal::detect::DetectOptions;
use rigcal::pipeline::mono::{load_views, MonoPlan, MonoSource};
use rigcal::pipeline::robot_poses::read_matrix_rows;
use rigcal::transform::Transform;

/// OpenCV 5.1's `gripper_from_cam` on this set (rotation rows, translation in metres), by method, from
/// `bench/handeye_kuka_opencv.py`.
/// A method's name, rotation rows and translation.
type Named = (&'static str, [[f64; 3]; 3], [f64; 3]);

const OPENCV: [Named; 4] = [
    (
        "tsai",
        [
            [-0.030658259, -0.049129149, 0.998321791],
            [-0.999037447, 0.032855758, -0.029063348],
            [-0.031372762, -0.998251885, -0.050089159],
        ],
        [0.014468, -0.107963, -0.082022],
    ),
    (
        "park",
        [
            [-0.030774587, -0.049746551, 0.998287637],
            [-0.999015897, 0.033446391, -0.029130341],
            [-0.031939985, -0.998201693, -0.050726895],
        ],
        [0.014392, -0.107898, -0.081875],
    ),
    (
        "horaud",
        [
            [-0.030774288, -0.049741232, 0.998287911],
            [-0.999015988, 0.033443662, -0.029130351],
            [-0.031937424, -0.998202049, -0.050721490],
        ],
        [0.014392, -0.107898, -0.081877],
    ),
    (
        "daniilidis",
        [
            [-0.030581913, -0.049147382, 0.998323235],
            [-0.999046907, 0.032625082, -0.028997951],
            [-0.031145204, -0.998258553, -0.050098278],
        ],
        [0.013945, -0.108674, -0.081944],
    ),
];

fn opencv(k: usize) -> Transform {
    let (_, r, t) = OPENCV[k];
    Transform::new(Matrix3::from_fn(|i, j| r[i][j]), Vector3::from(t))
}

/// Rotation (degrees) and translation (mm) between two transforms.
fn diff(a: &Transform, b: &Transform) -> (f64, f64) {
    let angle = (((a.rot.transpose() * b.rot).trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    (angle, 1e3 * (a.t - b.t).norm())
}

#[test]
fn kuka_2_eye_in_hand_agrees_with_opencv() {
    let Some(dir) = common::data_dir("kuka-handeye/kuka_2") else { return };
    let board = Board::new("24x17".parse().unwrap(), 0.015).unwrap();
    let source = MonoSource::Images { inputs: vec![dir.clone()], board, detect: DetectOptions::precise() };
    let plan = MonoPlan::new(source, ModelKind::PinholeRadtan5);
    let (views, missing, (w, h), _) = load_views(&plan).unwrap();
    assert!(missing.is_empty(), "{missing:?}");
    let cal = calibrate(&views, &CalibOptions::new(ModelKind::PinholeRadtan5, w, h)).unwrap();
    let robot = read_matrix_rows(&dir.join("RobotPosesVec.txt")).unwrap();
    assert_eq!(robot.len(), 28);
    // Images im_NN.png match line NN.
    let mut grippers = Vec::new();
    let mut boards = Vec::new();
    let mut he_views = Vec::new();
    for (v, r) in views.iter().zip(&cal.views) {
        let stem = std::path::Path::new(&v.name).file_stem().unwrap().to_str().unwrap();
        let index: usize = stem.trim_start_matches("im_").parse().unwrap();
        let g = robot[index - 1];
        grippers.push(g);
        boards.push(Transform::from_isometry(r.cam_from_board.as_ref().unwrap()));
        he_views.push(HandEyeView { base_from_gripper: g, object: &v.object, image: &v.image });
    }
    // Every closed form, against OpenCV's same method (Tsai, Park, Daniilidis) and against all four.
    let mut closed = Vec::new();
    for m in ClosedForm::ALL {
        let (x, z) = closed_form(Setup::EyeInHand, m, &grippers, &boards).unwrap();
        let worst = (0..4).map(|k| diff(&x, &opencv(k))).fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        eprintln!(
            "{:11} t {:?}: worst of OpenCV's four {:.3} deg {:.2} mm",
            m.name(),
            x.t.as_slice(),
            worst.0,
            worst.1
        );
        if let Some(k) = OPENCV.iter().position(|o| o.0 == m.name()) {
            let (dr, dt) = diff(&x, &opencv(k));
            eprintln!("            against OpenCV's own {}: {dr:.3} deg {dt:.2} mm", m.name());
            assert!(dr < 0.1 && dt < 1.0, "{}: {dr} deg {dt} mm", m.name());
        }
        closed.push((m, x, z));
    }
    // Maximum likelihood on the poses (noise levels estimated): within 1 mm and 0.1 degrees of all four.
    let (_, px, pz) = closed[1];
    let fit = refine_poses(&grippers, &boards, &px, &pz, None, false).unwrap();
    let worst = (0..4).map(|k| diff(&fit.x, &opencv(k))).fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    eprintln!(
        "pose ML     t {:?}: worst of OpenCV's four {:.3} deg {:.2} mm; noise {:.3} deg {:.2} mm",
        fit.x.t.as_slice(),
        worst.0,
        worst.1,
        fit.noise.rotation_rad.to_degrees(),
        1e3 * fit.noise.translation_m
    );
    assert!(worst.0 < 0.1 && worst.1 < 1.0, "{worst:?}");
    // The certified solve (with the `certified` feature): tight, and near the pose fit.
    let input = EstimateInput {
        setup: Setup::EyeInHand,
        base_from_gripper: grippers.clone(),
        cam_from_board: boards.clone(),
        corners: None,
        mount: None,
        method: Method::Certified,
        intrinsics: false,
        robot_noise: None,
    };
    match estimate(&input) {
        Ok(e) => {
            let c = e.certificate.expect("a certificate");
            let (dr, dt) = diff(&e.x, &fit.x);
            eprintln!("certified: {c:?}; {dr:.3} deg {dt:.2} mm from the pose fit");
            assert!(c.tight, "{c:?}");
            assert!(dr < 0.1 && dt < 1.0, "{dr} deg {dt} mm");
        }
        Err(e) => {
            if CERTIFIED_AVAILABLE {
                panic!("the certified solve failed: {e}");
            }
            eprintln!("certified solve not built (feature `certified`): {e}");
        }
    }
    // On the corners: a lower reprojection error through the chain than any of OpenCV's X (each with the board
    // pose in the base that suits it best).
    let refined = refine(Setup::EyeInHand, &cal.camera, &he_views, &fit.x, &fit.z, 100).unwrap();
    assert!(refined.converged);
    let worst =
        (0..4).map(|k| diff(&refined.x, &opencv(k))).fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    eprintln!(
        "corner ML   t {:?}: worst of OpenCV's four {:.3} deg {:.2} mm; chain RMS {:.4} px, std {:?}",
        refined.x.t.as_slice(),
        worst.0,
        worst.1,
        refined.rms_px,
        refined.x_inverse_std
    );
    assert!(worst.1 < 1.0, "{worst:?}");
    let known_x = RefineOptions { x_known: true, ..Default::default() };
    // The corners with a noise model of the robot's poses (at the pose fit's estimate): the pixels fit to their own
    // noise (0.079 px) and the robot's poses take the rest, so X lands with the pose-based estimates.
    let rn = RefineOptions { robot_noise: Some(fit.noise), ..Default::default() };
    let r = refine_with(Setup::EyeInHand, &cal.camera, &he_views, &fit.x, &fit.z, &rn).unwrap();
    let w = (0..4).map(|k| diff(&r.x, &opencv(k))).fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    let c = refine_with(Setup::EyeInHand, &cal.camera, &he_views, &r.x, &r.z, &known_x).unwrap();
    eprintln!(
        "corner ML with robot noise: worst of OpenCV's four {:.3} deg {:.2} mm; pixels {:.4} px; chain RMS with the \
         measured robot poses {:.4} px",
        w.0, w.1, r.rms_px, c.rms_px
    );
    assert!(w.0 < 0.1 && r.rms_px < 0.1, "{w:?} {}", r.rms_px);
    // The pose fit's X (within 0.1 degrees and 1 mm of OpenCV's four) also fits the corners better than theirs.
    let pose_x = refine_with(Setup::EyeInHand, &cal.camera, &he_views, &fit.x, &fit.z, &known_x).unwrap();
    eprintln!("pose ML X  chain RMS {:.4} px (its best board)", pose_x.rms_px);
    for (k, (name, _, _)) in OPENCV.iter().enumerate() {
        let theirs = refine_with(Setup::EyeInHand, &cal.camera, &he_views, &opencv(k), &refined.z, &known_x).unwrap();
        eprintln!("OpenCV {name:11} chain RMS {:.4} px (its best board)", theirs.rms_px);
        assert!(refined.rms_px < theirs.rms_px, "{name}: {} >= {}", refined.rms_px, theirs.rms_px);
        assert!(pose_x.rms_px < theirs.rms_px, "{name}: {} >= {}", pose_x.rms_px, theirs.rms_px);
    }
}
