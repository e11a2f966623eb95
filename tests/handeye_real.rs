//! Eye-in-hand calibration on the real KUKA set (`kuka-handeye/kuka_2`: 28 images of a 24x17 board of 15 mm
//! squares, `RobotPosesVec.txt` line i the robot's base_from_gripper for image i): the closed form and the
//! corner-based refinement against OpenCV's calibrateHandEye (Tsai, Park, Horaud and Daniilidis agree within
//! 0.8 mm: camera in gripper t = (0.0144, -0.1079, -0.0819) m, the data's README). Skips when the data is absent.

mod common;

use rigcal::board::Board;
use rigcal::calib::handeye::{closed_form, refine, HandEyeView, Setup};
use rigcal::calib::{calibrate, CalibOptions};
use rigcal::camera::ModelKind;
use rigcal::detect::DetectOptions;
use rigcal::pipeline::mono::{load_views, MonoPlan, MonoSource};
use rigcal::pipeline::robot_poses::read_matrix_rows;
use rigcal::transform::Transform;

/// OpenCV's `gripper_from_cam` translation on this set, metres.
const OPENCV_T: [f64; 3] = [0.0144, -0.1079, -0.0819];
/// OpenCV 5.1's `calibrateHandEye` (Park) rotation on this set (rows), from findChessboardCornersSB corners,
/// calibrateCamera and its per-view poses; Tsai, Horaud and Daniilidis are within 0.05 degrees of it.
const OPENCV_PARK_R: [[f64; 3]; 3] = [
    [-0.030635625, -0.049772809, 0.998290602],
    [-0.999018313, 0.033498023, -0.028987811],
    [-0.031997957, -0.998198653, -0.050750181],
];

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
    let (closed, z) = closed_form(Setup::EyeInHand, &grippers, &boards).unwrap();
    let refined = refine(Setup::EyeInHand, &cal.camera, &he_views, &closed, &z, 100).unwrap();
    let dist = |t: &nalgebra::Vector3<f64>| (t - nalgebra::Vector3::from(OPENCV_T)).norm();
    eprintln!(
        "kuka_2 gripper_from_cam t: closed form {:?} ({:.2} mm from OpenCV), refined {:?} ({:.2} mm, std {:?} m, \
         through-chain RMS {:.4} px over {} views, {} iterations); board in base {:?}",
        closed.t.as_slice(),
        1e3 * dist(&closed.t),
        refined.x.t.as_slice(),
        1e3 * dist(&refined.x.t),
        &refined.x_inverse_std[3..],
        refined.rms_px,
        he_views.len(),
        refined.iterations,
        refined.z.t.as_slice()
    );
    assert!(dist(&closed.t) < 2e-3, "closed form {:?}", closed.t);
    assert!(dist(&refined.x.t) < 1e-3, "refined {:?}", refined.x.t);
    // Rotations against OpenCV's: the closed form (from the board poses, as OpenCV) agrees to a tenth of a
    // degree; the refinement (from the corners, through the robot's poses, whose errors it weighs differently:
    // the chain's RMS is about 1 px against 0.08 px with free board poses) moves by about half a degree.
    let opencv = nalgebra::Matrix3::from_fn(|i, j| OPENCV_PARK_R[i][j]);
    let angle = |r: &nalgebra::Matrix3<f64>| {
        (((r.transpose() * opencv).trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
    };
    let (a_closed, a_refined) = (angle(&closed.rot), angle(&refined.x.rot));
    eprintln!("rotation from OpenCV's Park: closed form {a_closed:.3} deg, refined {a_refined:.3} deg");
    assert!(a_closed < 0.1, "{a_closed} deg");
    assert!(a_refined < 1.0, "{a_refined} deg");
    assert!(refined.converged);
}
