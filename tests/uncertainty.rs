//! The projection uncertainty (`calib::uncertainty`, issue 12 item 2): the predicted standard deviation of a
//! projection agrees with the scatter of the projections over repeated calibrations with new corner noise.

use nalgebra::{Isometry3, Matrix2, Vector2, Vector3};
use rigcal::board::Board;
use rigcal::calib::uncertainty::semi_major;
use rigcal::calib::{calibrate, CalibOptions, CalibView, Calibration};
use rigcal::camera::{Camera, ModelKind};
use rigcal::rng::Rng;
use rigcal::synth::{generate_poses, project_corners};

const DRAWS: usize = 50;
const NOISE_PX: f64 = 0.3;

/// The point `distance` along `pixel`'s true ray, carried into each view's board frame by the true poses and back
/// by the estimated ones (their mean, as the prediction models it), projected by the estimated camera.
fn reprojected(
    truth: &Camera,
    poses: &[Isometry3<f64>],
    cal: &Calibration,
    pixel: &Vector2<f64>,
    distance: Option<f64>,
) -> Vector2<f64> {
    let u = truth.unproject(pixel).expect("pixel unprojects").direction;
    let x = distance.map_or(u, |d| u * d);
    let mut mean = Vector3::zeros();
    for (truth_pose, view) in poses.iter().zip(&cal.views) {
        let est = view.cam_from_board.expect("every view posed");
        mean += match distance {
            Some(_) => (est * (truth_pose.inverse() * nalgebra::Point3::from(x))).coords,
            None => est.rotation * (truth_pose.rotation.inverse() * x),
        };
    }
    mean /= poses.len() as f64;
    cal.camera.project(&mean).expect("point projects")
}

/// The mean of the predicted standard deviations over the semi-major axis of the projections' sample covariance.
fn predicted_over_scatter(q: &[Vector2<f64>], predicted: impl Iterator<Item = f64>) -> f64 {
    let n = q.len() as f64;
    let mean = q.iter().sum::<Vector2<f64>>() / n;
    let scatter = q.iter().map(|v| (v - mean) * (v - mean).transpose()).sum::<Matrix2<f64>>() / (n - 1.0);
    predicted.sum::<f64>() / n / semi_major(&scatter)
}

#[test]
fn predicted_projection_uncertainty_matches_the_scatter_of_noisy_calibrations() {
    let model = ModelKind::from_name("pinhole-radtan5").unwrap();
    let truth =
        Camera::new(model, vec![620.0, 615.0, 322.0, 238.0, -0.28, 0.11, 0.0008, -0.0005, -0.02], 640, 480).unwrap();
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let poses = generate_poses(&truth, &board, 16, 45.0, 7).unwrap();
    let exact: Vec<Vec<Vector2<f64>>> = poses
        .iter()
        .map(|p| project_corners(&truth, &board, p).into_iter().map(|q| q.expect("corner projects")).collect())
        .collect();
    let mut opts = CalibOptions::new(model, 640, 480);
    opts.drop_outlier_views = false;
    opts.drop_outlier_corners = false;
    let mut rng = Rng::new(12);
    let cals: Vec<Calibration> = (0..DRAWS)
        .map(|k| {
            let views: Vec<CalibView> = exact
                .iter()
                .enumerate()
                .map(|(i, px)| CalibView {
                    name: format!("draw {k} view {i}"),
                    object: board.corners(),
                    image: px.iter().map(|p| p + Vector2::new(rng.normal(), rng.normal()) * NOISE_PX).collect(),
                })
                .collect();
            calibrate(&views, &opts).unwrap()
        })
        .collect();
    let distance = {
        let mut d: Vec<f64> = poses.iter().map(|p| p.translation.vector.norm()).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    // A 6x4 grid over the image (cell centres), at the boards' median distance, a third of it, and at infinity.
    let pixels: Vec<Vector2<f64>> = (0..4)
        .flat_map(|r| (0..6).map(move |c| Vector2::new((c as f64 + 0.5) * 640.0 / 6.0, (r as f64 + 0.5) * 120.0)))
        .collect();
    for dist in [Some(distance), Some(distance / 3.0), None] {
        let mut ratios = Vec::new();
        for p in &pixels {
            let q: Vec<Vector2<f64>> = cals.iter().map(|c| reprojected(&truth, &poses, c, p, dist)).collect();
            let predicted =
                cals.iter().map(|c| c.projection.as_ref().unwrap().projection_std(&c.camera, p, dist).unwrap());
            ratios.push(predicted_over_scatter(&q, predicted));
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        let rms = (ratios.iter().map(|r| r * r).sum::<f64>() / ratios.len() as f64).sqrt();
        eprintln!(
            "distance {dist:?}: predicted / scatter over {} pixels: min {:.3}, median {median:.3}, max {:.3}",
            ratios.len(),
            ratios[0],
            ratios[ratios.len() - 1]
        );
        assert!((median - 1.0).abs() < 0.2 && (rms - 1.0).abs() < 0.2, "median {median}, rms {rms}");
    }
}

#[test]
fn the_uncertainty_grows_towards_the_image_border_and_is_reported_per_cell() {
    let model = ModelKind::from_name("pinhole-radtan5").unwrap();
    let truth =
        Camera::new(model, vec![620.0, 615.0, 322.0, 238.0, -0.28, 0.11, 0.0008, -0.0005, -0.02], 640, 480).unwrap();
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let poses = generate_poses(&truth, &board, 12, 45.0, 3).unwrap();
    let mut rng = Rng::new(5);
    let views: Vec<CalibView> = poses
        .iter()
        .enumerate()
        .map(|(i, pose)| CalibView {
            name: format!("view {i}"),
            object: board.corners(),
            image: project_corners(&truth, &board, pose)
                .into_iter()
                .map(|q| q.unwrap() + Vector2::new(rng.normal(), rng.normal()) * NOISE_PX)
                .collect(),
        })
        .collect();
    let cal = calibrate(&views, &CalibOptions::new(model, 640, 480)).unwrap();
    let map = cal.projection.as_ref().unwrap().map(&cal.camera, None, 8, 6);
    assert_eq!(map.std_px.len(), 48);
    let centre = map.centre_px.unwrap();
    let corners: Vec<f64> = map.corners_px.iter().map(|c| c.unwrap()).collect();
    eprintln!(
        "centre {centre:.4} px, corners {corners:.4?}, mean {:.4}, max {:.4}",
        map.mean_px.unwrap(),
        map.max_px.unwrap()
    );
    assert!(corners.iter().all(|&c| c > centre), "{centre} vs {corners:?}");
    assert!(map.max_px.unwrap() >= map.mean_px.unwrap() && centre > 0.0);
}

/// Noise draws of the render test: 50 as the issue asks leave the scatter's own sampling error at about 10 % (one
/// sigma, shared by every pixel: the same draws), so a 20 % bound would fail about one seed in twenty (seed 99
/// with 50 draws: 1.27, inside the 99 % interval of a 50-draw estimate, 0.79 to 1.34); 150 draws bring it to 6 %.
const RENDER_DRAWS: usize = 150;

/// The same comparison on rendered images (issue 12 item 2 "on renders"): 12 views rendered once (blur 0.7 px),
/// then 150 draws of the renderer's noise (2 grey levels, 8-bit), each detected (the precise preset, as `rigcal
/// calibrate`) and calibrated.
#[test]
fn on_renders_the_predicted_uncertainty_matches_the_scatter_of_noise_draws() {
    use rayon::prelude::*;
    use rigcal::detect::{detect_board, DetectOptions};
    use rigcal::imageio::GreyImage;
    use rigcal::synth::{add_noise, quantise_u8, render_blurred, Appearance};
    let model = ModelKind::from_name("pinhole-radtan5").unwrap();
    let truth =
        Camera::new(model, vec![620.0, 615.0, 322.0, 238.0, -0.28, 0.11, 0.0008, -0.0005, -0.02], 640, 480).unwrap();
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let poses = generate_poses(&truth, &board, 12, 45.0, 7).unwrap();
    let clean: Vec<GreyImage> =
        poses.iter().map(|p| render_blurred(&truth, p, &board, &Appearance::default(), 8, 0.7)).collect();
    let detect = DetectOptions::precise();
    let cals: Vec<Calibration> = (0..RENDER_DRAWS)
        .into_par_iter()
        .map(|k| {
            let views: Vec<CalibView> = clean
                .iter()
                .enumerate()
                .map(|(i, img)| {
                    let mut noisy = img.clone();
                    add_noise(&mut noisy, 2.0, rigcal::rng::derive_seed(99, &[k as u64, i as u64]));
                    let bytes = quantise_u8(&noisy);
                    let img = GreyImage { data: bytes.into_iter().map(f32::from).collect(), ..noisy };
                    let found = detect_board(&img, board.size(), &detect);
                    assert!(found.found(), "draw {k} view {i}: {:?}", found.note);
                    CalibView { name: format!("draw {k} view {i}"), object: board.corners(), image: found.corners }
                })
                .collect();
            let mut opts = CalibOptions::new(model, 640, 480);
            opts.drop_outlier_views = false;
            opts.drop_outlier_corners = false;
            calibrate(&views, &opts).unwrap()
        })
        .collect();
    // The noise-free renders' own residuals: the detector's error that every draw shares (it moves no estimate
    // between draws, but counts in each draw's residual variance).
    let clean_views: Vec<CalibView> = clean
        .iter()
        .enumerate()
        .map(|(i, img)| {
            let img = GreyImage { data: quantise_u8(img).into_iter().map(f32::from).collect(), ..img.clone() };
            CalibView {
                name: format!("clean {i}"),
                object: board.corners(),
                image: detect_board(&img, board.size(), &detect).corners,
            }
        })
        .collect();
    let mut opts = CalibOptions::new(model, 640, 480);
    opts.drop_outlier_views = false;
    opts.drop_outlier_corners = false;
    let clean_sigma = calibrate(&clean_views, &opts).unwrap().sigma_px;
    eprintln!("noise-free renders: sigma {clean_sigma:.4} px");
    let pixels: Vec<Vector2<f64>> = (0..4)
        .flat_map(|r| (0..6).map(move |c| Vector2::new((c as f64 + 0.5) * 640.0 / 6.0, (r as f64 + 0.5) * 120.0)))
        .collect();
    let mut ratios = Vec::new();
    for p in &pixels {
        let q: Vec<Vector2<f64>> = cals.iter().map(|c| reprojected(&truth, &poses, c, p, None)).collect();
        let predicted = cals.iter().map(|c| c.projection.as_ref().unwrap().projection_std(&c.camera, p, None).unwrap());
        ratios.push(predicted_over_scatter(&q, predicted));
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    eprintln!(
        "renders, at infinity: predicted / scatter over {} pixels: min {:.3}, median {median:.3}, max {:.3}; sigma {:.4} px",
        ratios.len(),
        ratios[0],
        ratios[ratios.len() - 1],
        cals[0].sigma_px
    );
    assert!((median - 1.0).abs() < 0.2, "median {median}");
    // The error every draw shares is small beside the noise (it would inflate the prediction, which counts it).
    assert!(clean_sigma < 0.3 * cals[0].sigma_px, "{clean_sigma} vs {}", cals[0].sigma_px);
}

/// A rig's cameras (issue 12 item 2 for `rigcal rig`): two cameras 0.12 m apart, 16 frames seen by both, corners
/// with Gaussian noise; over 100 draws the predicted projection uncertainty of each camera in the joint solve
/// agrees with the scatter of its projections within 20 % (median over a 6x4 grid), at the boards' median
/// distance and at infinity. The point is carried as the prediction models it: the true point in the camera into
/// each frame's board by the true poses, back by the estimated `rig_from_board` and `cam_from_rig`.
#[test]
fn a_rig_cameras_predicted_uncertainty_matches_the_scatter_of_noisy_joint_calibrations() {
    use rayon::prelude::*;
    use rigcal::calib::rig::{calibrate_rig, RigCameraInput, RigOptions, RigView};
    const RIG_DRAWS: usize = 100;
    let model = ModelKind::from_name("pinhole-radtan5").unwrap();
    let truth =
        Camera::new(model, vec![620.0, 615.0, 322.0, 238.0, -0.28, 0.11, 0.0008, -0.0005, -0.02], 640, 480).unwrap();
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let cam_from_rig = [
        Isometry3::identity(),
        Isometry3::from_parts(
            nalgebra::Translation3::new(-0.12, 0.002, 0.001),
            nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.03, 0.005)),
        ),
    ];
    // Frames whose whole board both cameras see.
    let inside = |q: &Option<Vector2<f64>>| q.is_some_and(|q| q.x > 2.0 && q.y > 2.0 && q.x < 637.0 && q.y < 477.0);
    // Each frame's rig_from_board and both cameras' exact corners.
    type Frame = (Isometry3<f64>, [Vec<Vector2<f64>>; 2]);
    let frames: Vec<Frame> = generate_poses(&truth, &board, 40, 40.0, 21)
        .unwrap()
        .into_iter()
        .filter_map(|rig_from_board| {
            let seen = cam_from_rig.map(|c| project_corners(&truth, &board, &(c * rig_from_board)));
            seen.iter()
                .all(|s| s.iter().all(inside))
                .then(|| (rig_from_board, seen.map(|s| s.into_iter().flatten().collect())))
        })
        .take(16)
        .collect();
    assert_eq!(frames.len(), 16);
    let mut opts = CalibOptions::new(model, 640, 480);
    opts.drop_outlier_views = false;
    opts.drop_outlier_corners = false;
    let cals: Vec<_> = (0..RIG_DRAWS)
        .into_par_iter()
        .map(|k| {
            let mut rng = Rng::new(rigcal::rng::derive_seed(31, &[k as u64]));
            let inputs: Vec<RigCameraInput> = (0..2)
                .map(|c| RigCameraInput {
                    name: format!("cam{c}"),
                    options: opts.clone(),
                    views: frames
                        .iter()
                        .enumerate()
                        .map(|(f, (_, px))| RigView {
                            frame: f.to_string(),
                            view: CalibView {
                                name: format!("draw {k} cam{c} frame {f}"),
                                object: board.corners(),
                                image: px[c]
                                    .iter()
                                    .map(|p| p + Vector2::new(rng.normal(), rng.normal()) * NOISE_PX)
                                    .collect(),
                            },
                        })
                        .collect(),
                })
                .collect();
            calibrate_rig(&inputs, &RigOptions::default()).unwrap()
        })
        .collect();
    let distance = {
        let mut d: Vec<f64> = frames.iter().map(|(p, _)| (cam_from_rig[1] * p).translation.vector.norm()).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    let pixels: Vec<Vector2<f64>> = (0..4)
        .flat_map(|r| (0..6).map(move |c| Vector2::new((c as f64 + 0.5) * 640.0 / 6.0, (r as f64 + 0.5) * 120.0)))
        .collect();
    for (ci, truth_cam_from_rig) in cam_from_rig.iter().enumerate() {
        for dist in [Some(distance), None] {
            let mut ratios = Vec::new();
            for p in &pixels {
                let u = truth.unproject(p).unwrap().direction;
                let x = dist.map_or(u, |d| u * d);
                let q: Vec<Vector2<f64>> = cals
                    .iter()
                    .map(|cal| {
                        let cam = &cal.cameras[ci];
                        let mut mean = Vector3::zeros();
                        for (f, (truth_frame, _)) in frames.iter().enumerate() {
                            let est = cal.frames.iter().find(|e| e.id == f.to_string()).unwrap().rig_from_board;
                            let cam_from_board = truth_cam_from_rig * truth_frame;
                            mean += match dist {
                                Some(_) => {
                                    (cam.cam_from_rig * (est * (cam_from_board.inverse() * nalgebra::Point3::from(x))))
                                        .coords
                                }
                                None => {
                                    cam.cam_from_rig.rotation * (est.rotation * (cam_from_board.rotation.inverse() * x))
                                }
                            };
                        }
                        cam.camera.project(&(mean / frames.len() as f64)).unwrap()
                    })
                    .collect();
                let predicted = cals.iter().map(|c| {
                    let cam = &c.cameras[ci];
                    cam.projection.as_ref().unwrap().projection_std(&cam.camera, p, dist).unwrap()
                });
                ratios.push(predicted_over_scatter(&q, predicted));
            }
            ratios.sort_by(f64::total_cmp);
            let median = ratios[ratios.len() / 2];
            eprintln!(
                "rig camera {ci}, distance {dist:?}: predicted / scatter over {} pixels: min {:.3}, median {median:.3}, \
                 max {:.3}",
                ratios.len(),
                ratios[0],
                ratios[ratios.len() - 1]
            );
            assert!((median - 1.0).abs() < 0.2, "camera {ci}, {dist:?}: median {median}");
        }
    }
}
