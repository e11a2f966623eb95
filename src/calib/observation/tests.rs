//! The observation model's generic checks: the normal equations of any chain against central differences, and
//! a hand-eye chain recovered from exact corners.

use nalgebra::{DMatrix, DVector, Point3, Rotation3, Vector2, Vector3, Vector6};

use super::*;
use crate::board::Board;
use crate::camera::{Camera, ModelKind};
use crate::synth::generate_poses;

fn rot(x: f64, y: f64, z: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(x, y, z).into_inner()
}

fn tr(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Transform {
    Transform::new(rot(rx, ry, rz), Vector3::from(t))
}

fn block(kind: ModelKind) -> CameraBlock {
    CameraBlock { model: kind.model(), layout: ParamLayout::new(kind, &[], None).unwrap() }
}

/// Residual vector of every active corner of every observation (2 rows per corner).
fn residual_vector(p: &Problem, s: &State) -> DVector<f64> {
    let mut out = Vec::new();
    for (k, o) in p.observations().iter().enumerate() {
        for (r, &on) in p.residuals(s, k).iter().zip(&o.active) {
            if on {
                let r = r.expect("projects");
                out.extend([r.x, r.y]);
            }
        }
    }
    DVector::from_vec(out)
}

/// Columns of the numeric Jacobian: every reduced global unknown, then 6 per frame.
fn numeric_jacobian(p: &Problem, s: &State) -> DMatrix<f64> {
    let m = p.num_global_unknowns();
    let nf = p.num_frames();
    let rows = residual_vector(p, s).len();
    let mut j = DMatrix::zeros(rows, m + 6 * nf);
    for col in 0..m + 6 * nf {
        let step = |h: f64| {
            let mut g = DVector::zeros(m);
            let mut l = vec![Vector6::zeros(); nf];
            if col < m {
                g[col] = h;
            } else {
                l[(col - m) / 6][(col - m) % 6] = h;
            }
            p.moved(s, &g, &l)
        };
        let h = 1e-6;
        let d = (residual_vector(p, &step(h)) - residual_vector(p, &step(-h))) / (2.0 * h);
        j.set_column(col, &d);
    }
    j
}

#[test]
fn normal_equations_match_central_differences_for_any_chain() {
    let board = Board { cols: 5, rows: 4, square: 0.05 };
    let object = board.corners();
    let cams = [
        Camera::new(
            ModelKind::PinholeRadtan5,
            vec![520.0, 518.0, 320.0, 240.0, -0.2, 0.05, 0.001, -0.0005, 0.01],
            640,
            480,
        )
        .unwrap(),
        Camera::new(ModelKind::KannalaBrandt, vec![380.0, 381.0, 320.0, 240.0, 0.01, -0.02, 0.003, -0.001], 640, 480)
            .unwrap(),
    ];
    let globals = vec![tr(0.02, -0.1, 0.03, [0.1, 0.0, 0.01]), tr(-0.05, 0.02, 0.1, [0.0, 0.05, 0.02])];
    let frames = vec![
        tr(0.3, -0.2, 0.1, [-0.1, -0.08, 0.9]),
        tr(-0.25, 0.3, -0.2, [-0.12, -0.05, 1.0]),
        tr(0.1, 0.35, 0.4, [-0.05, -0.1, 0.8]),
    ];
    let known = tr(0.05, 0.04, -0.03, [0.02, -0.01, 0.03]);
    let chains: Vec<(usize, Vec<Link>)> = vec![
        (0, vec![Link::Frame(0)]),
        (1, vec![Link::Global(0), Link::Frame(1)]),
        (0, vec![Link::Global(0), Link::Known(known), Link::Global(1), Link::Known(frames[2])]),
        (1, vec![Link::Known(known), Link::Global(1), Link::Frame(2), Link::Known(known.inverse())]),
        (0, vec![Link::Frame(1), Link::Global(0)]),
    ];
    let state = State {
        params: cams.iter().map(|c| c.params.clone()).collect(),
        globals: globals.clone(),
        frames: frames.clone(),
    };
    // Measured pixels: the projections at a slightly different state, so the residuals are not zero.
    let truth = State {
        params: state.params.iter().map(|p| p.iter().map(|v| v * 1.001 + 1e-4).collect()).collect(),
        globals: globals.iter().map(|g| g.moved(&[0.002, -0.001, 0.003, 0.001, 0.002, -0.001])).collect(),
        frames: frames.iter().map(|f| f.moved(&[-0.002, 0.001, 0.002, 0.002, -0.001, 0.001])).collect(),
    };
    let blocks = vec![block(cams[0].model), block(cams[1].model)];
    let zeros = vec![Vector2::zeros(); object.len()];
    let images: Vec<Vec<Vector2<f64>>> = {
        chains
            .iter()
            .map(|(c, chain)| {
                let p = Problem::new(
                    blocks.clone(),
                    vec![Observation {
                        camera: *c,
                        chain: chain.clone(),
                        object: &object,
                        image: &zeros,
                        active: vec![true; object.len()],
                    }],
                    2,
                    3,
                    Loss::Squared,
                )
                .unwrap();
                p.residuals(&truth, 0).iter().map(|r| r.expect("projects")).collect()
            })
            .collect()
    };
    for loss in [Loss::Squared, Loss::Huber(0.5), Loss::Cauchy(0.7)] {
        let obs: Vec<Observation> = chains
            .iter()
            .zip(&images)
            .map(|((c, chain), img)| Observation {
                camera: *c,
                chain: chain.clone(),
                object: &object,
                image: img,
                active: (0..object.len()).map(|k| k % 7 != 3).collect(),
            })
            .collect();
        let priors = vec![
            Prior::Param { camera: 1, index: 4, value: 0.02, sigma: 0.01 },
            Prior::Global {
                global: 1,
                value: globals[1].moved(&[0.01, 0.02, -0.01, 0.0, 0.0, 0.0]),
                sigma_rot: 0.01,
                sigma_t: 0.005,
            },
        ];
        let p = Problem::new(blocks.clone(), obs, 2, 3, loss).unwrap().with_priors(priors).unwrap();
        let sys = p.normal_equations(&state).unwrap();
        let m = p.num_global_unknowns();
        // The gradient against central differences of the cost (any loss, priors included).
        for col in 0..m + 18 {
            let h = 1e-6;
            let at = |h: f64| {
                let mut g = DVector::zeros(m);
                let mut l = vec![Vector6::zeros(); 3];
                if col < m {
                    g[col] = h;
                } else {
                    l[(col - m) / 6][(col - m) % 6] = h;
                }
                p.cost(&p.moved(&state, &g, &l)).unwrap()
            };
            let num = (at(h) - at(-h)) / (2.0 * h);
            let ana = if col < m { sys.g[col] } else { sys.gp[(col - m) / 6][(col - m) % 6] };
            assert!((num - ana).abs() <= 1e-5 * (1.0 + num.abs()), "{loss:?} column {col}: gradient {ana} vs {num}");
        }
        if loss != Loss::Squared {
            continue;
        }
        // Gauss-Newton blocks against J^T J of the numeric Jacobian (pixels only: without the priors).
        let p = Problem::new(blocks.clone(), p.observations().to_vec(), 2, 3, loss).unwrap();
        let sys = p.normal_equations(&state).unwrap();
        let j = numeric_jacobian(&p, &state);
        let jtj = j.transpose() * &j;
        let scale = jtj.amax();
        let close = |a: f64, b: f64, what: &str| {
            assert!((a - b).abs() <= 1e-6 * scale.max(1.0) + 1e-5 * b.abs(), "{what}: {a} vs {b}");
        };
        for a in 0..m {
            for b in 0..m {
                close(sys.u[(a, b)], jtj[(a, b)], &format!("U[{a},{b}]"));
            }
            for f in 0..3 {
                for d in 0..6 {
                    close(sys.w[f][(a, d)], jtj[(a, m + 6 * f + d)], &format!("W{f}[{a},{d}]"));
                }
            }
        }
        for f in 0..3 {
            for a in 0..6 {
                for b in 0..6 {
                    close(sys.v[f][(a, b)], jtj[(m + 6 * f + a, m + 6 * f + b)], &format!("V{f}[{a},{b}]"));
                }
            }
        }
    }
}

#[test]
fn a_hand_eye_chain_is_recovered_from_exact_corners() {
    // Eye-in-hand: cam_from_board = cam_from_gripper * gripper_from_base (known, the robot) * base_from_board.
    let cam = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![600.0, 601.0, 322.0, 238.0, -0.15, 0.04, 0.0007, -0.0004, 0.0],
        640,
        480,
    )
    .unwrap();
    let board = Board { cols: 8, rows: 6, square: 0.04 };
    let object = board.corners();
    let cam_from_gripper = tr(0.1, -0.05, 1.5, [0.03, -0.05, 0.1]);
    let base_from_board = tr(0.02, 0.01, -0.4, [0.6, -0.2, 0.05]);
    let views = generate_poses(&cam, &board, 15, 45.0, 5).unwrap();
    let mut robot = Vec::new();
    let mut images = Vec::new();
    for cam_from_board in &views {
        let cam_from_board = Transform::from_isometry(cam_from_board);
        // gripper_from_base = gripper_from_cam * cam_from_board * board_from_base
        robot.push(cam_from_gripper.inverse().compose(&cam_from_board).compose(&base_from_board.inverse()));
        images.push(
            object
                .iter()
                .map(|x| cam.project(&cam_from_board.apply(&Point3::from(*x).coords)).expect("projects"))
                .collect::<Vec<_>>(),
        );
    }
    let obs: Vec<Observation> = robot
        .iter()
        .zip(&images)
        .map(|(gripper_from_base, img)| Observation {
            camera: 0,
            chain: vec![Link::Global(0), Link::Known(*gripper_from_base), Link::Global(1)],
            object: &object,
            image: img,
            active: vec![true; object.len()],
        })
        .collect();
    let layout = ParamLayout::new(cam.model, &[super::super::FixedParam::new("k3")], None).unwrap();
    let p = Problem::new(vec![CameraBlock { model: cam.model.model(), layout }], obs, 2, 0, Loss::Squared).unwrap();
    let mut start_params = cam.params.clone();
    for (k, v) in start_params.iter_mut().enumerate().take(4) {
        *v *= 1.0 + 0.01 * (k as f64 - 1.5);
    }
    start_params[4] = -0.1;
    let start = State {
        params: vec![start_params],
        globals: vec![
            cam_from_gripper.moved(&[0.04, -0.03, 0.05, 0.02, 0.01, -0.015]),
            base_from_board.moved(&[-0.03, 0.05, 0.02, -0.02, 0.03, 0.01]),
        ],
        frames: Vec::new(),
    };
    let sol = p.solve(start, 100).unwrap();
    assert!(sol.converged, "{}", sol.reason);
    let angle = |a: &Transform, b: &Transform| crate::transform::rotation_log(&(a.rot * b.rot.transpose())).norm();
    let (x, z) = (&sol.state.globals[0], &sol.state.globals[1]);
    assert!(angle(x, &cam_from_gripper) < 1e-9, "cam_from_gripper rotation {:e}", angle(x, &cam_from_gripper));
    assert!((x.t - cam_from_gripper.t).norm() < 1e-9, "cam_from_gripper t {:e}", (x.t - cam_from_gripper.t).norm());
    assert!(angle(z, &base_from_board) < 1e-9, "base_from_board rotation {:e}", angle(z, &base_from_board));
    assert!((z.t - base_from_board.t).norm() < 1e-9, "base_from_board t {:e}", (z.t - base_from_board.t).norm());
    for (e, t) in sol.state.params[0].iter().zip(&cam.params) {
        assert!((e - t).abs() <= 1e-9 * t.abs().max(1.0), "{e} vs {t}");
    }
    // The uncertainty of both transforms is determined (the robot's rotations span more than one axis).
    assert!(sol.null_directions.is_empty());
}

#[test]
fn a_strong_prior_holds_its_parameter() {
    let cam = Camera::new(ModelKind::PinholeK1k2, vec![500.0, 500.0, 320.0, 240.0, -0.1, 0.02], 640, 480).unwrap();
    let board = Board { cols: 8, rows: 6, square: 0.04 };
    let object = board.corners();
    let poses: Vec<Transform> =
        generate_poses(&cam, &board, 6, 45.0, 2).unwrap().iter().map(Transform::from_isometry).collect();
    let images: Vec<Vec<Vector2<f64>>> =
        poses.iter().map(|p| object.iter().map(|x| cam.project(&p.apply(x)).expect("projects")).collect()).collect();
    let observations: Vec<Observation> = images
        .iter()
        .enumerate()
        .map(|(f, img)| Observation {
            camera: 0,
            chain: vec![Link::Frame(f)],
            object: &object,
            image: img,
            active: vec![true; object.len()],
        })
        .collect();
    let prior = Prior::Param { camera: 0, index: 0, value: 510.0, sigma: 1e-6 };
    let p = Problem::new(vec![block(cam.model)], observations, 0, poses.len(), Loss::Squared)
        .unwrap()
        .with_priors(vec![prior])
        .unwrap();
    let sol = p.solve(State { params: vec![cam.params.clone()], globals: Vec::new(), frames: poses }, 100).unwrap();
    assert!((sol.state.params[0][0] - 510.0).abs() < 1e-3, "fx {}", sol.state.params[0][0]);
    assert!(Problem::new(vec![block(cam.model)], Vec::new(), 0, 0, Loss::Squared)
        .unwrap()
        .with_priors(vec![Prior::Param { camera: 0, index: 9, value: 1.0, sigma: 1.0 }])
        .is_err());
}
