//! Maximum likelihood on the board poses alone (no corners), in the module's unified form `M_i X C_i = Z`.
//!
//! The measured `C_i = cam_from_board_i` is modelled as the chain's `C_i(X, Z) = inverse(X) inverse(M_i) Z` with
//! its rotation right-multiplied by `exp([w_i])`, `w_i ~ N(0, sigma_r^2 I)`, and `N(0, sigma_t^2 I)` added to its
//! translation (the camera-frame noise of a board pose). The residual of view `i` is therefore
//! ```text
//! r_i = ( log(R_Ci(X, Z)^T R_Ci) / sigma_r ,  (t_Ci - t_Ci(X, Z)) / sigma_t )      (6 values)
//! ```
//! and the estimate minimises `sum |r_i|^2` over `inverse(X)` (`cam_from_gripper` or `cam_from_base`) and `Z`
//! (or over `inverse(X)` alone when `Z` is known: the known-mount chain). Unknowns move by local steps
//! ([`Transform::moved`]: rotations about the camera's axes for `inverse(X)`, about `Z`'s output axes for `Z`).
//! The Jacobian is by central differences (12 columns, six rows a view: cheap and exact enough for a
//! Gauss-Newton step; tested against a finite-difference-free exact recovery).
//!
//! When the noise levels are not given they are estimated from the data: solve with a start ratio, set
//! `sigma_r^2` and `sigma_t^2` to the mean squared rotation and translation residuals (each corrected for its half
//! of the degrees of freedom), solve again, until they settle. The covariance is the inverse of `J^T J` at the
//! end.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::error::{Error, Result};
use crate::transform::{rotation_log, Transform};

/// The noise of a measured board pose: rotation (radians, per axis) and translation (metres, per axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseNoise {
    /// Rotation noise per axis, radians.
    pub rotation_rad: f64,
    /// Translation noise per axis, metres.
    pub translation_m: f64,
}

impl Default for PoseNoise {
    /// 0.5 degrees and 2 mm: a typical board pose at half a metre.
    fn default() -> Self {
        PoseNoise { rotation_rad: 0.5f64.to_radians(), translation_m: 0.002 }
    }
}

/// How far a view's measured board pose is from the chain's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseResidual {
    /// Angle of `R_Ci(X, Z)^T R_Ci`, radians.
    pub rotation_rad: f64,
    /// `|t_Ci - t_Ci(X, Z)|`, metres.
    pub translation_m: f64,
}

/// A pose-only fit.
#[derive(Clone, Debug)]
pub struct PoseFit {
    /// `X`: `gripper_from_cam` (eye-in-hand) or `base_from_cam` (eye-to-hand).
    pub x: Transform,
    /// `Z`: `base_from_board` or `gripper_from_board` (the given one when it was known).
    pub z: Transform,
    /// Standard deviations of `inverse(X)`: rotation about the camera's axes (radians), then translation (m).
    pub x_inverse_std: [f64; 6],
    /// Standard deviations of `Z` (zero when it was known): rotation (radians), then translation (m).
    pub z_std: [f64; 6],
    /// Covariance of `(inverse(X), Z)` steps (12x12; 6x6 when `Z` was known).
    pub covariance: DMatrix<f64>,
    /// The noise the residuals were weighted with (estimated unless given).
    pub noise: PoseNoise,
    /// Per view.
    pub residuals: Vec<PoseResidual>,
    /// Gauss-Newton iterations of the last round.
    pub iterations: usize,
}

/// The chain's `cam_from_board` of a view: `inverse(X) inverse(M) Z`.
pub fn predicted(motion: &Transform, x: &Transform, z: &Transform) -> Transform {
    x.inverse().compose(&motion.inverse()).compose(z)
}

/// Each view's residual with `X` and `Z` (unweighted).
pub fn residuals(
    motions: &[Transform],
    cam_from_board: &[Transform],
    x: &Transform,
    z: &Transform,
) -> Vec<PoseResidual> {
    motions
        .iter()
        .zip(cam_from_board)
        .map(|(m, c)| {
            let p = predicted(m, x, z);
            PoseResidual {
                rotation_rad: rotation_log(&(p.rot.transpose() * c.rot)).norm(),
                translation_m: (c.t - p.t).norm(),
            }
        })
        .collect()
}

/// The raw (unweighted) residual vectors of every view, rotation then translation.
fn raw(
    motions: &[Transform],
    cam_from_board: &[Transform],
    x_inv: &Transform,
    z: &Transform,
) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    motions
        .iter()
        .zip(cam_from_board)
        .map(|(m, c)| {
            let p = x_inv.compose(&m.inverse()).compose(z);
            (rotation_log(&(p.rot.transpose() * c.rot)), c.t - p.t)
        })
        .collect()
}

fn weighted(r: &[(Vector3<f64>, Vector3<f64>)], noise: &PoseNoise) -> DVector<f64> {
    DVector::from_iterator(
        6 * r.len(),
        r.iter().flat_map(|(a, b)| {
            let a = a / noise.rotation_rad;
            let b = b / noise.translation_m;
            [a.x, a.y, a.z, b.x, b.y, b.z]
        }),
    )
}

/// A state: `inverse(X)` and `Z`.
fn step(state: &(Transform, Transform), d: &DVector<f64>) -> (Transform, Transform) {
    let dx = d.rows(0, 6);
    let gx = state.0.moved(dx.as_slice());
    let gz = if d.len() == 12 { state.1.moved(d.rows(6, 6).as_slice()) } else { state.1 };
    (gx, gz)
}

const MAX_ITERATIONS: usize = 100;
const MAX_ROUNDS: usize = 20;
/// Smallest noise level the weights use, so that exact data do not divide by zero.
const NOISE_FLOOR: f64 = 1e-15;

/// Gauss-Newton (with Levenberg damping when a step does not lower the cost) for given noise levels.
fn gauss_newton(
    motions: &[Transform],
    cam_from_board: &[Transform],
    start: (Transform, Transform),
    noise: &PoseNoise,
    free_z: bool,
) -> ((Transform, Transform), DMatrix<f64>, usize) {
    // Returns the state, the weighted Jacobian at the last linearisation, and the iterations.
    let cols = if free_z { 12 } else { 6 };
    let cost = |s: &(Transform, Transform)| weighted(&raw(motions, cam_from_board, &s.0, &s.1), noise).norm_squared();
    let mut state = start;
    let mut lambda = 1e-6;
    let mut iterations = 0;
    let mut jac = DMatrix::zeros(0, cols);
    for it in 0..MAX_ITERATIONS {
        iterations = it + 1;
        let r0 = weighted(&raw(motions, cam_from_board, &state.0, &state.1), noise);
        let mut j = DMatrix::zeros(r0.len(), cols);
        let h = 1e-7;
        for c in 0..cols {
            let mut d = DVector::zeros(cols);
            d[c] = h;
            let plus = step(&state, &d);
            d[c] = -h;
            let minus = step(&state, &d);
            let rp = weighted(&raw(motions, cam_from_board, &plus.0, &plus.1), noise);
            let rm = weighted(&raw(motions, cam_from_board, &minus.0, &minus.1), noise);
            j.set_column(c, &((rp - rm) / (2.0 * h)));
        }
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r0;
        jac = j;
        let c0 = r0.norm_squared();
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for k in 0..cols {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(d) = a.cholesky().map(|ch| ch.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let next = step(&state, &d);
            let c1 = cost(&next);
            if c1 <= c0 {
                state = next;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                if d.norm() < 1e-13 || c0 - c1 <= 1e-14 * c0 {
                    return (state, jac, iterations);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (state, jac, iterations)
}

/// Maximum likelihood on the board poses from a start `(X, Z)` (for example a closed form). `motions` are the
/// setup's `M_i` ([`super::Setup::motion`]). With `z_known`, `Z` stays at the start's value (the known-mount
/// chain). With `noise` `None` the noise levels are estimated from the data.
pub fn refine_poses(
    motions: &[Transform],
    cam_from_board: &[Transform],
    x: &Transform,
    z: &Transform,
    noise: Option<PoseNoise>,
    z_known: bool,
) -> Result<PoseFit> {
    if motions.len() != cam_from_board.len() {
        return Err(Error::InvalidArgument(format!(
            "{} robot poses but {} board poses",
            motions.len(),
            cam_from_board.len()
        )));
    }
    let n = motions.len();
    let unknowns = if z_known { 6 } else { 12 };
    if 6 * n <= unknowns {
        return Err(Error::Degenerate(format!("{n} views cannot determine the hand-eye transforms from poses")));
    }
    let mut w = noise.unwrap_or_default();
    let mut state = (x.inverse(), *z);
    let mut result = None;
    let rounds = if noise.is_some() { 1 } else { MAX_ROUNDS };
    for _ in 0..rounds {
        let (s, jac, iterations) = gauss_newton(motions, cam_from_board, state, &w, !z_known);
        state = s;
        let jtj = jac.transpose() * &jac;
        let inverse = jtj.clone().try_inverse();
        result = Some((jtj, iterations));
        if noise.is_some() {
            break;
        }
        // Variance components (Foerstner): each group's squared residuals over its redundancy, the group's rows
        // less their share of the hat matrix J (J^T J)^-1 J^T; a plain split of the degrees of freedom lets one
        // group's weight run away.
        let Some(inverse) = inverse else { break };
        let r = raw(motions, cam_from_board, &state.0, &state.1);
        let mut redundancy = [3.0 * n as f64; 2];
        for row in 0..jac.nrows() {
            let jr = jac.row(row);
            let h = (jr * &inverse * jr.transpose())[(0, 0)];
            redundancy[(row % 6) / 3] -= h;
        }
        let ss = [
            r.iter().map(|(a, _)| a.norm_squared()).sum::<f64>(),
            r.iter().map(|(_, b)| b.norm_squared()).sum::<f64>(),
        ];
        let sr = (ss[0] / redundancy[0].max(1.0)).sqrt().max(NOISE_FLOOR);
        let st = (ss[1] / redundancy[1].max(1.0)).sqrt().max(NOISE_FLOOR);
        let settled = (sr / w.rotation_rad - 1.0).abs() < 1e-3 && (st / w.translation_m - 1.0).abs() < 1e-3;
        w = PoseNoise { rotation_rad: sr, translation_m: st };
        if settled {
            break;
        }
    }
    let (jtj, iterations) = result.ok_or_else(|| Error::Degenerate("no solve ran".into()))?;
    // J^T J is at the weights of the last solve; the noise levels changed by less than 0.1 % after it.
    let covariance = jtj.try_inverse().ok_or_else(|| {
        Error::Degenerate("the board poses do not determine the hand-eye transforms (singular system)".into())
    })?;
    let std = |k: usize| covariance[(k, k)].max(0.0).sqrt();
    let x_inverse_std = std::array::from_fn(&std);
    let z_std = std::array::from_fn(|k| if z_known { 0.0 } else { std(6 + k) });
    let x = state.0.inverse();
    Ok(PoseFit {
        x,
        z: state.1,
        x_inverse_std,
        z_std,
        covariance,
        noise: w,
        residuals: residuals(motions, cam_from_board, &x, &state.1),
        iterations,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::calib::handeye::closed::{solve, ClosedForm};
    use crate::rng::Rng;
    use nalgebra::Rotation3;

    fn random_rot(rng: &mut Rng, max_angle: f64) -> nalgebra::Matrix3<f64> {
        let axis = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        Rotation3::new(axis * rng.uniform(0.0, max_angle)).into_inner()
    }

    /// X, Z and views (`M_i X C_i = Z`) with the board 0.3-0.6 m in front of the camera, tilted up to 40 degrees,
    /// and the measured poses with `rot_noise` (radians) and `t_noise` (metres).
    pub(crate) fn views(
        seed: u64,
        n: usize,
        rot_noise: f64,
        t_noise: f64,
    ) -> (Transform, Transform, Vec<Transform>, Vec<Transform>) {
        let mut rng = Rng::new(seed);
        let x = Transform::new(random_rot(&mut rng, 3.0), Vector3::new(0.05, -0.1, 0.08));
        let z = Transform::new(random_rot(&mut rng, 3.0), Vector3::new(0.7, -0.2, 0.1));
        let mut motions = Vec::new();
        let mut measured = Vec::new();
        for _ in 0..n {
            let c = Transform::new(
                random_rot(&mut rng, 40f64.to_radians()),
                Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.6)),
            );
            motions.push(z.compose(&c.inverse()).compose(&x.inverse()));
            let w = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * rot_noise;
            let dt = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * t_noise;
            measured.push(Transform::new(c.rot * Rotation3::new(w).into_inner(), c.t + dt));
        }
        (x, z, motions, measured)
    }

    pub(crate) fn errors(a: &Transform, b: &Transform) -> (f64, f64) {
        (rotation_log(&(a.rot * b.rot.transpose())).norm(), (a.t - b.t).norm())
    }

    #[test]
    fn exact_poses_give_the_exact_answer_from_a_distant_start() {
        let (x, z, motions, measured) = views(7, 12, 0.0, 0.0);
        let sx = x.moved(&[0.05, -0.04, 0.03, 0.02, -0.01, 0.03]);
        let sz = z.moved(&[-0.03, 0.02, 0.05, -0.02, 0.03, 0.01]);
        for noise in [None, Some(PoseNoise::default())] {
            let f = refine_poses(&motions, &measured, &sx, &sz, noise, false).unwrap();
            let (dr, dt) = errors(&f.x, &x);
            assert!(dr < 1e-9 && dt < 1e-9, "{noise:?}: {dr:e} rad {dt:e} m");
            let (dr, dt) = errors(&f.z, &z);
            assert!(dr < 1e-9 && dt < 1e-9, "{noise:?}: {dr:e} rad {dt:e} m");
            assert!(f.residuals.iter().all(|r| r.rotation_rad < 1e-9 && r.translation_m < 1e-9));
        }
        // Z known: X alone.
        let f = refine_poses(&motions, &measured, &sx, &z, None, true).unwrap();
        let (dr, dt) = errors(&f.x, &x);
        assert!(dr < 1e-9 && dt < 1e-9, "{dr:e} rad {dt:e} m");
        assert_eq!(f.z, z);
        assert_eq!(f.z_std, [0.0; 6]);
    }

    #[test]
    fn the_pose_likelihood_beats_the_closed_forms_and_its_std_is_honest() {
        let (sr, st) = (0.5f64.to_radians(), 0.002);
        let trials = 30;
        let mut ml = (0.0, 0.0);
        let mut best_closed = [(0.0, 0.0); 5];
        let mut z2 = Vec::new();
        let mut noise_ratio = Vec::new();
        for t in 0..trials {
            let (x, _, motions, measured) = views(100 + t, 20, sr, st);
            for (k, m) in ClosedForm::ALL.iter().enumerate() {
                let (cx, _) = solve(*m, &motions, &measured).unwrap();
                let e = errors(&cx, &x);
                best_closed[k].0 += e.0 / trials as f64;
                best_closed[k].1 += e.1 / trials as f64;
            }
            let (cx, cz) = solve(ClosedForm::Park, &motions, &measured).unwrap();
            let f = refine_poses(&motions, &measured, &cx, &cz, None, false).unwrap();
            let e = errors(&f.x, &x);
            ml.0 += e.0 / trials as f64;
            ml.1 += e.1 / trials as f64;
            noise_ratio.push((f.noise.rotation_rad / sr, f.noise.translation_m / st));
            // z-scores of inverse(X)'s translation.
            let d = x.inverse().t - f.x.inverse().t;
            for k in 0..3 {
                z2.push((d[k] / f.x_inverse_std[3 + k]).powi(2));
            }
        }
        let best_r = best_closed.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        let best_t = best_closed.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
        let z_rms = (z2.iter().sum::<f64>() / z2.len() as f64).sqrt();
        eprintln!(
            "pose ML {:.3} deg {:.2} mm; closed forms (tsai park daniilidis andreff shah) {:?}; z rms {z_rms:.2}",
            ml.0.to_degrees(),
            1e3 * ml.1,
            best_closed.iter().map(|e| (e.0.to_degrees(), 1e3 * e.1)).collect::<Vec<_>>()
        );
        assert!(ml.0 <= best_r * 1.02, "rotation {} vs {}", ml.0, best_r);
        assert!(ml.1 < best_t, "translation {} vs {}", ml.1, best_t);
        assert!((0.7..1.4).contains(&z_rms), "{z_rms}");
        eprintln!("noise ratios {noise_ratio:.2?}");
        // The estimated noise levels: right on average, each within chance of a 54-degree-of-freedom estimate.
        let mean = |f: &dyn Fn(&(f64, f64)) -> f64| noise_ratio.iter().map(f).sum::<f64>() / noise_ratio.len() as f64;
        let (mr, mt) = (mean(&|r| r.0), mean(&|r| r.1));
        assert!((0.9..1.1).contains(&mr) && (0.9..1.1).contains(&mt), "mean noise ratios {mr} {mt}");
        for (a, b) in noise_ratio {
            assert!((0.5..1.6).contains(&a) && (0.5..1.6).contains(&b), "noise ratio {a} {b}");
        }
    }
}
