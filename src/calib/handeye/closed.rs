//! Closed forms of the hand-eye problem, in the module's unified form `M_i X C_i = Z` (`M_i` the robot's motion,
//! [`super::Setup::motion`]; `C_i = cam_from_board_i`).
//!
//! Pair methods ([`ClosedForm::Tsai`], [`ClosedForm::Park`], [`ClosedForm::Daniilidis`], [`ClosedForm::Andreff`])
//! solve `A X = X B` over pairs of views `(i, j)`: `A = inverse(M_i) M_j` (the robot's motion between them) and
//! `B = C_i inverse(C_j)` (the camera's), every pair whose robot motion rotates by at least [`MIN_MOTION_RAD`] (all
//! pairs, as OpenCV's `calibrateHandEye`), then `Z` as the mean of `M_i X C_i`. [`ClosedForm::Shah`] solves
//! `M_i X = Z inverse(C_i)` for `X` and `Z` together (Kronecker product, no pairs).
//!
//! - Tsai and Lenz (1989): modified Rodrigues vectors `p = 2 sin(theta / 2) axis`; `[p_A + p_B]x p' = p_B - p_A`
//!   by least squares with `p' = p_X / sqrt(4 - |p_X|^2)`, re-solved in the frame of the previous estimate while
//!   it moves by more than half a degree (the parametrisation is singular at half a turn); then
//!   `(R_A - I) t_X = R_X t_B - t_A`.
//! - Park and Martin (1994): the rotation vectors satisfy `a = R_X b`; `R_X` from the SVD of `sum a b^T`; the same
//!   translation step.
//! - Daniilidis (1999): unit dual quaternions `q + e q'` (`q' = t q / 2`); each pair gives six linear equations in
//!   the eight unknowns, `[a - b, [a + b]x, 0, 0; a' - b', [a' + b']x, a - b, [a + b]x] (q, q') = 0` (vector parts,
//!   the signs of `A` and `B` made to agree), and the two smallest right singular vectors of the stack are
//!   combined so that `|q| = 1` and `q . q' = 0`; re-solved in the frame of the previous rotation while it moves by
//!   more than half a degree, where the signs are unambiguous even for motions of half a turn.
//! - Andreff et al. (2001): `(I - R_B kron R_A) vec(R_X) = 0` stacked, its null vector scaled to a unit
//!   determinant and projected on the rotations; the same translation step.
//! - Shah (2013): `(I kron R_M) vec(R_X) - (R_C^-T kron I) vec(R_Z) = 0` stacked, the null vector split, scaled
//!   and projected; the translations from `R_M t_X - t_Z = R_Z t_{C^-1} - t_M` by least squares.
//!
//! Every method refuses motions that cannot determine `X` ([`motion_pairs`]).

use nalgebra::{DMatrix, DVector, Matrix3, Quaternion, UnitQuaternion, Vector3, Vector4};

use crate::error::{Error, Result};
use crate::transform::{chordal_mean, nearest_rotation, rotation_log, Transform};

/// A motion between two views whose rotation is below this (radians) carries no rotation axis.
pub const MIN_MOTION_RAD: f64 = 0.02;
/// Rotation axes whose spread (second over first singular value of `sum a a^T` over the motions' rotation
/// vectors) is below this are one axis.
pub const MIN_AXIS_SPREAD: f64 = 1e-3;

/// A closed-form method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClosedForm {
    /// Tsai and Lenz (1989).
    Tsai,
    /// Park and Martin (1994).
    Park,
    /// Daniilidis (1999), dual quaternions.
    Daniilidis,
    /// Andreff, Horaud and Espiau (2001), the linear form.
    Andreff,
    /// Shah (2013), `AX = ZB` with the Kronecker product.
    Shah,
}

impl ClosedForm {
    /// Every method.
    pub const ALL: [ClosedForm; 5] =
        [ClosedForm::Tsai, ClosedForm::Park, ClosedForm::Daniilidis, ClosedForm::Andreff, ClosedForm::Shah];

    /// Its name in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ClosedForm::Tsai => "tsai",
            ClosedForm::Park => "park",
            ClosedForm::Daniilidis => "daniilidis",
            ClosedForm::Andreff => "andreff",
            ClosedForm::Shah => "shah",
        }
    }
}

/// One pair of views: the robot's motion `A` and the camera's `B` between them (`A X = X B`).
#[derive(Clone, Copy, Debug)]
pub struct MotionPair {
    /// `inverse(M_i) M_j`.
    pub a: Transform,
    /// `C_i inverse(C_j)`.
    pub b: Transform,
}

fn check_lengths(motions: &[Transform], cam_from_board: &[Transform]) -> Result<()> {
    if motions.len() != cam_from_board.len() {
        return Err(Error::InvalidArgument(format!(
            "{} robot poses but {} board poses",
            motions.len(),
            cam_from_board.len()
        )));
    }
    Ok(())
}

/// The pairs of views whose robot motion rotates, after checking that the motions determine `X`: at least two
/// such pairs, and rotation axes not all parallel. The errors name what is undetermined.
pub fn motion_pairs(motions: &[Transform], cam_from_board: &[Transform]) -> Result<Vec<MotionPair>> {
    check_lengths(motions, cam_from_board)?;
    let n = motions.len();
    let mut pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let a = motions[i].inverse().compose(&motions[j]);
            if rotation_log(&a.rot).norm() >= MIN_MOTION_RAD {
                pairs.push(MotionPair { a, b: cam_from_board[i].compose(&cam_from_board[j].inverse()) });
            }
        }
    }
    if pairs.len() < 2 {
        return Err(Error::Degenerate(format!(
            "the robot's motions rotate the gripper by less than {MIN_MOTION_RAD} rad between all but {} pair(s) of \
             {n} views (pure translations): the camera's position on the gripper is not determined and its \
             orientation only weakly, from the translations' directions (rotate the gripper between views, about \
             at least two different axes)",
            pairs.len()
        )));
    }
    let spread = pairs.iter().fold(Matrix3::zeros(), |acc, p| {
        let a = rotation_log(&p.a.rot);
        acc + a * a.transpose()
    });
    let mut s: Vec<f64> = spread.symmetric_eigenvalues().iter().copied().collect();
    s.sort_by(|x, y| y.total_cmp(x));
    if s[1] < MIN_AXIS_SPREAD * s[0] {
        return Err(Error::Degenerate(
            "the robot's motions all rotate about one axis: the camera's position along that axis is not \
             determined (rotate the gripper about at least two different axes)"
                .into(),
        ));
    }
    Ok(pairs)
}

/// `t_X` from `(R_A - I) t_X = R_X t_B - t_A` over the pairs, by least squares.
fn pair_translation(pairs: &[MotionPair], rot: &Matrix3<f64>) -> Result<Vector3<f64>> {
    let mut lhs = DMatrix::zeros(3 * pairs.len(), 3);
    let mut rhs = DVector::zeros(3 * pairs.len());
    for (k, p) in pairs.iter().enumerate() {
        let ra = p.a.rot - Matrix3::identity();
        let r = rot * p.b.t - p.a.t;
        for i in 0..3 {
            for j in 0..3 {
                lhs[(3 * k + i, j)] = ra[(i, j)];
            }
            rhs[3 * k + i] = r[i];
        }
    }
    let t = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| Error::Degenerate(format!("the camera's position on the gripper is not determined ({e})")))?;
    Ok(Vector3::new(t[0], t[1], t[2]))
}

fn no_rotation() -> Error {
    Error::Degenerate("no rotation fits the motions".into())
}

/// The right singular vectors of a tall matrix, by the smallest singular values first (through `M^T M`'s
/// eigen-decomposition, which nalgebra sorts no better than the SVD; the matrices here are at most 9 columns).
fn smallest_right_vectors(m: &DMatrix<f64>) -> Vec<(f64, DVector<f64>)> {
    let eig = (m.transpose() * m).symmetric_eigen();
    let mut v: Vec<(f64, DVector<f64>)> =
        (0..eig.eigenvalues.len()).map(|k| (eig.eigenvalues[k], eig.eigenvectors.column(k).into_owned())).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Modified Rodrigues vector `2 sin(theta / 2) axis`.
fn modified_rodrigues(r: &Matrix3<f64>) -> Vector3<f64> {
    let w = rotation_log(r);
    let theta = w.norm();
    if theta < 1e-300 {
        return Vector3::zeros();
    }
    w * (2.0 * (theta / 2.0).sin() / theta)
}

/// Tsai and Lenz's rotation: one least-squares solve in the modified Rodrigues parameters.
fn tsai_once(pairs: &[MotionPair], frame: &Matrix3<f64>) -> Result<Matrix3<f64>> {
    let mut lhs = DMatrix::zeros(3 * pairs.len(), 3);
    let mut rhs = DVector::zeros(3 * pairs.len());
    for (k, p) in pairs.iter().enumerate() {
        let pa = modified_rodrigues(&p.a.rot);
        let pb = modified_rodrigues(&(frame * p.b.rot * frame.transpose()));
        let s = skew(&(pa + pb));
        let d = pb - pa;
        for i in 0..3 {
            for j in 0..3 {
                lhs[(3 * k + i, j)] = s[(i, j)];
            }
            rhs[3 * k + i] = d[i];
        }
    }
    let p = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| Error::Degenerate(format!("the camera's orientation on the gripper is not determined ({e})")))?;
    let p = Vector3::new(p[0], p[1], p[2]);
    // p_X = 2 p' / sqrt(1 + |p'|^2), then the rotation of angle 2 asin(|p_X| / 2) about it.
    let px = 2.0 * p / (1.0 + p.norm_squared()).sqrt();
    let s = (px.norm() / 2.0).min(1.0);
    if s < 1e-300 {
        return Ok(Matrix3::identity());
    }
    let w = px.normalize() * (2.0 * s.asin());
    Ok(nalgebra::Rotation3::new(w).into_inner())
}

/// Tsai and Lenz's rotation, re-solved in the frame of its previous estimate while that fits the rotations better
/// and the correction is not small:
/// `p' = p_X / sqrt(4 - |p_X|^2)` is singular for a rotation of half a turn, so a camera mounted about 180
/// degrees from the flange (seen on synthetic sets: errors of tens of degrees at 0.5 degree noise) is solved as
/// `X = X' R_0` with `A X' = X' (R_0 B R_0^T)` and `X'` near the identity. On the first pass `R_0 = I` (the
/// original method); exact data give the exact answer on every pass.
fn tsai(pairs: &[MotionPair]) -> Result<Matrix3<f64>> {
    let mut r = tsai_once(pairs, &Matrix3::identity())?;
    let mut cost = rotation_cost(pairs, &r);
    for _ in 0..3 {
        let Ok(correction) = tsai_once(pairs, &r) else { break };
        let next = correction * r;
        let c = rotation_cost(pairs, &next);
        if c >= cost {
            break;
        }
        r = next;
        cost = c;
        if rotation_log(&correction).norm() < 0.5f64.to_radians() {
            break;
        }
    }
    Ok(r)
}

fn park(pairs: &[MotionPair]) -> Result<Matrix3<f64>> {
    let m =
        pairs.iter().fold(Matrix3::zeros(), |acc, p| acc + rotation_log(&p.a.rot) * rotation_log(&p.b.rot).transpose());
    nearest_rotation(&m).ok_or_else(no_rotation)
}

/// The unit quaternion of a rotation as (w, x, y, z) with a non-negative real part.
fn quat(r: &Matrix3<f64>) -> Vector4<f64> {
    let q = UnitQuaternion::from_matrix(r);
    let v = Vector4::new(q.w, q.i, q.j, q.k);
    if v[0] < 0.0 {
        -v
    } else {
        v
    }
}

/// The dual part `t q / 2` of a unit dual quaternion (w, x, y, z).
fn dual_part(q: &Vector4<f64>, t: &Vector3<f64>) -> Vector4<f64> {
    let qq = Quaternion::new(q[0], q[1], q[2], q[3]);
    let d = Quaternion::new(0.0, t.x, t.y, t.z) * qq * 0.5;
    Vector4::new(d.w, d.i, d.j, d.k)
}

/// Daniilidis's solve with the camera's motions seen in a rotated frame: `B' = T_0 B inverse(T_0)` for
/// `T_0 = (frame, 0)`, so that the answer is `X = X' T_0`. The quaternions of `A` and `B'` take non-negative real
/// parts (the original rule: their real parts are equal), or with `by_dot` the signs that make their 4-vector dot
/// product non-negative: right when `X'` is near the identity, where the original rule fails for motions near half
/// a turn (real parts near zero).
fn daniilidis_once(pairs: &[MotionPair], frame: &Matrix3<f64>, by_dot: bool) -> Result<Transform> {
    let mut t = DMatrix::zeros(6 * pairs.len(), 8);
    for (k, p) in pairs.iter().enumerate() {
        let t0 = Transform::new(*frame, Vector3::zeros());
        let b = t0.compose(&p.b).compose(&t0.inverse());
        let qa = quat(&p.a.rot);
        let mut qb = quat(&b.rot);
        if by_dot && qa.dot(&qb) < 0.0 {
            qb = -qb;
        }
        let p = MotionPair { a: p.a, b };
        let (da, db) = (dual_part(&qa, &p.a.t), dual_part(&qb, &p.b.t));
        let v = |q: &Vector4<f64>| Vector3::new(q[1], q[2], q[3]);
        let (a, b, a1, b1) = (v(&qa), v(&qb), v(&da), v(&db));
        let (sab, sab1) = (skew(&(a + b)), skew(&(a1 + b1)));
        for i in 0..3 {
            let (r0, r1) = (6 * k + i, 6 * k + 3 + i);
            t[(r0, 0)] = a[i] - b[i];
            t[(r1, 0)] = a1[i] - b1[i];
            t[(r1, 4)] = a[i] - b[i];
            for j in 0..3 {
                t[(r0, 1 + j)] = sab[(i, j)];
                t[(r1, 1 + j)] = sab1[(i, j)];
                t[(r1, 5 + j)] = sab[(i, j)];
            }
        }
    }
    let v = smallest_right_vectors(&t);
    let (v1, v2) = (&v[0].1, &v[1].1);
    let (u1, w1) = (v1.rows(0, 4).into_owned(), v1.rows(4, 4).into_owned());
    let (u2, w2) = (v2.rows(0, 4).into_owned(), v2.rows(4, 4).into_owned());
    // q = l1 u1 + l2 u2 with q . q' = 0: s^2 u1.w1 + s (u1.w2 + u2.w1) + u2.w2 = 0 for s = l1 / l2.
    let (qa, qb, qc) = (u1.dot(&w1), u1.dot(&w2) + u2.dot(&w1), u2.dot(&w2));
    let candidates: Vec<f64> = if qa.abs() < 1e-14 {
        if qb.abs() < 1e-300 {
            return Err(Error::Degenerate("the dual-quaternion equations have no unit solution".into()));
        }
        vec![-qc / qb]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return Err(Error::Degenerate("the dual-quaternion equations have no real solution".into()));
        }
        vec![(-qb + disc.sqrt()) / (2.0 * qa), (-qb - disc.sqrt()) / (2.0 * qa)]
    };
    // Of the roots, the one with the larger |q| before scaling (s^2 u1.u1 + 2 s u1.u2 + u2.u2, Daniilidis).
    let (s, norm2) = candidates
        .iter()
        .map(|&s| (s, s * s * u1.dot(&u1) + 2.0 * s * u1.dot(&u2) + u2.dot(&u2)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(no_rotation)?;
    if norm2 <= 0.0 {
        return Err(no_rotation());
    }
    let l2 = 1.0 / norm2.sqrt();
    let l1 = s * l2;
    let q = &u1 * l1 + &u2 * l2;
    let qd = &w1 * l1 + &w2 * l2;
    let rq = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    // t = 2 q' q*.
    let tq = Quaternion::new(qd[0], qd[1], qd[2], qd[3]) * Quaternion::new(q[0], -q[1], -q[2], -q[3]) * 2.0;
    Ok(Transform::new(rq.to_rotation_matrix().into_inner(), Vector3::new(tq.i, tq.j, tq.k)))
}

/// Daniilidis's dual-quaternion solve, re-solved in the frame of its previous rotation while that moves by more
/// than half a degree (see [`daniilidis_once`]; the first pass is in the original frame).
fn daniilidis(pairs: &[MotionPair]) -> Result<Transform> {
    let mut x = daniilidis_once(pairs, &Matrix3::identity(), false)?;
    let mut cost = rotation_cost(pairs, &x.rot);
    for _ in 0..3 {
        let Ok(xp) = daniilidis_once(pairs, &x.rot, true) else { break };
        let next = xp.compose(&Transform::new(x.rot, Vector3::zeros()));
        let c = rotation_cost(pairs, &next.rot);
        // A pass is kept only when it fits the rotations better (a wrong root of the quadratic does not).
        if c >= cost {
            break;
        }
        x = next;
        cost = c;
        if rotation_log(&xp.rot).norm() < 0.5f64.to_radians() {
            break;
        }
    }
    Ok(x)
}

/// `sum |R_A R_X - R_X R_B|_F^2` over the pairs: how well a rotation fits the motions.
fn rotation_cost(pairs: &[MotionPair], rot: &Matrix3<f64>) -> f64 {
    pairs.iter().map(|p| (p.a.rot * rot - rot * p.b.rot).norm_squared()).sum()
}

/// A 9-vector (column-major `vec`) scaled to a unit determinant and projected on the rotations.
fn rotation_from_vec(v: &[f64]) -> Result<Matrix3<f64>> {
    let m = Matrix3::from_column_slice(v);
    let det = m.determinant();
    if det.abs() < 1e-300 {
        return Err(no_rotation());
    }
    let m = m * (det.signum() / det.abs().cbrt());
    nearest_rotation(&m).ok_or_else(no_rotation)
}

fn kron(a: &Matrix3<f64>, b: &Matrix3<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(9, 9, |r, c| a[(r / 3, c / 3)] * b[(r % 3, c % 3)])
}

fn andreff(pairs: &[MotionPair]) -> Result<Matrix3<f64>> {
    // vec(R_A R_X R_B^T) = (R_B kron R_A) vec(R_X) = vec(R_X).
    let mut m = DMatrix::zeros(9 * pairs.len(), 9);
    for (k, p) in pairs.iter().enumerate() {
        let block = DMatrix::identity(9, 9) - kron(&p.b.rot, &p.a.rot);
        m.view_mut((9 * k, 0), (9, 9)).copy_from(&block);
    }
    let v = smallest_right_vectors(&m);
    rotation_from_vec(v[0].1.as_slice())
}

fn shah(motions: &[Transform], cam_from_board: &[Transform]) -> Result<(Transform, Transform)> {
    // M_i X = Z D_i with D_i = inverse(C_i): R_M R_X = R_Z R_D, i.e. (I kron R_M) vec R_X - (R_D^T kron I) vec R_Z = 0.
    let n = motions.len();
    let d: Vec<Transform> = cam_from_board.iter().map(Transform::inverse).collect();
    let mut m = DMatrix::zeros(9 * n, 18);
    for (k, (mi, di)) in motions.iter().zip(&d).enumerate() {
        let left = kron(&Matrix3::identity(), &mi.rot);
        let right = kron(&di.rot.transpose(), &Matrix3::identity());
        m.view_mut((9 * k, 0), (9, 9)).copy_from(&left);
        m.view_mut((9 * k, 9), (9, 9)).copy_from(&(-right));
    }
    let v = smallest_right_vectors(&m);
    let v = &v[0].1;
    let rx = rotation_from_vec(&v.as_slice()[..9])?;
    let rz = rotation_from_vec(&v.as_slice()[9..])?;
    // R_M t_X - t_Z = R_Z t_D - t_M.
    let mut lhs = DMatrix::zeros(3 * n, 6);
    let mut rhs = DVector::zeros(3 * n);
    for (k, (mi, di)) in motions.iter().zip(&d).enumerate() {
        let r = rz * di.t - mi.t;
        for i in 0..3 {
            for j in 0..3 {
                lhs[(3 * k + i, j)] = mi.rot[(i, j)];
            }
            lhs[(3 * k + i, 3 + i)] = -1.0;
            rhs[3 * k + i] = r[i];
        }
    }
    let t = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| Error::Degenerate(format!("the translations are not determined ({e})")))?;
    Ok((Transform::new(rx, Vector3::new(t[0], t[1], t[2])), Transform::new(rz, Vector3::new(t[3], t[4], t[5]))))
}

/// `Z` from `X` and the views: the mean of `M_i X C_i` (chordal mean of the rotations).
pub fn mean_z(motions: &[Transform], cam_from_board: &[Transform], x: &Transform) -> Option<Transform> {
    let each: Vec<Transform> = motions.iter().zip(cam_from_board).map(|(g, c)| g.compose(x).compose(c)).collect();
    chordal_mean(&each)
}

/// `(X, Z)` by a closed form from the motions `M_i` and the camera's `C_i = cam_from_board_i` (`M_i X C_i = Z`).
pub fn solve(
    method: ClosedForm,
    motions: &[Transform],
    cam_from_board: &[Transform],
) -> Result<(Transform, Transform)> {
    let pairs = motion_pairs(motions, cam_from_board)?;
    solve_with_pairs(method, motions, cam_from_board, &pairs)
}

/// One method's `(X, Z)`, or why it failed.
pub type Solved = Result<(Transform, Transform)>;

/// Every closed form ([`ClosedForm::ALL`] order) on the same motions, the pairs checked and formed once: the
/// motion checks ([`motion_pairs`]) fail them all alike, so their error is the whole result's; a method can still
/// fail alone.
pub fn solve_all(motions: &[Transform], cam_from_board: &[Transform]) -> Result<Vec<(ClosedForm, Solved)>> {
    let pairs = motion_pairs(motions, cam_from_board)?;
    Ok(ClosedForm::ALL.iter().map(|&m| (m, solve_with_pairs(m, motions, cam_from_board, &pairs))).collect())
}

fn solve_with_pairs(
    method: ClosedForm,
    motions: &[Transform],
    cam_from_board: &[Transform],
    pairs: &[MotionPair],
) -> Result<(Transform, Transform)> {
    if method == ClosedForm::Shah {
        return shah(motions, cam_from_board);
    }
    let x = match method {
        ClosedForm::Daniilidis => daniilidis(pairs)?,
        _ => {
            let rot = match method {
                ClosedForm::Tsai => tsai(pairs)?,
                ClosedForm::Andreff => andreff(pairs)?,
                _ => park(pairs)?,
            };
            Transform::new(rot, pair_translation(pairs, &rot)?)
        }
    };
    let z =
        mean_z(motions, cam_from_board, &x).ok_or_else(|| Error::Degenerate("no view to place the board".into()))?;
    Ok((x, z))
}
