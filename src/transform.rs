//! Rigid transforms `a_from_b` (see `docs/conventions.md`) and their file form `{R: rows, t: [x, y, z]}`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid transform in its file form: rotation matrix rows and translation in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidFile {
    /// Rotation matrix, rows.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Translation in metres.
    pub t: [f64; 3],
}

impl From<&Isometry3<f64>> for RigidFile {
    fn from(iso: &Isometry3<f64>) -> Self {
        let m = iso.rotation.to_rotation_matrix().into_inner();
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        RigidFile { r, t: [iso.translation.x, iso.translation.y, iso.translation.z] }
    }
}

impl RigidFile {
    /// The transform, with the rotation re-orthonormalised (files carry rounded numbers).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let m = Matrix3::from_fn(|i, j| self.r[i][j]);
        let rot = Rotation3::from_matrix_eps(&m, 1e-12, 50, Rotation3::identity());
        Isometry3::from_parts(
            Translation3::new(self.t[0], self.t[1], self.t[2]),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }
}

/// The rotation vector (axis times angle, radians) of a rotation matrix; robust near the identity and at a half
/// turn (through the quaternion).
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r)).scaled_axis()
}

/// The rotation nearest (Frobenius) to a matrix: `U diag(1, 1, det(U V^T)) V^T` from its SVD; `None` when the
/// SVD fails.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Some(u * d * vt)
}

/// The chordal mean of transforms: the rotation nearest (Frobenius) to the sum of the rotations, and the mean
/// translation; `None` for no transforms.
pub fn chordal_mean(each: &[Transform]) -> Option<Transform> {
    if each.is_empty() {
        return None;
    }
    let rot = nearest_rotation(&each.iter().fold(Matrix3::zeros(), |acc, e| acc + e.rot))?;
    let t = each.iter().fold(Vector3::zeros(), |acc, e| acc + e.t) / each.len() as f64;
    Some(Transform::new(rot, t))
}

/// A rotation from an axis-angle vector (axis times angle in radians).
pub fn rotation_from_axis_angle(w: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*w)
}

/// A rigid transform `a_from_b`: takes points of frame `b` into frame `a` (`x_a = rot x_b + t`). The one pose type
/// of the solvers (board poses, `cam_from_rig`, hand-eye links); name variables after the frames they join
/// (`cam_from_board`, `rig_from_board`). Unknown transforms move by local steps ([`Transform::moved`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation, `b` to `a`.
    pub rot: Matrix3<f64>,
    /// Translation, metres (or the board's unit).
    pub t: Vector3<f64>,
}

impl Transform {
    /// The identity.
    pub fn identity() -> Self {
        Transform { rot: Matrix3::identity(), t: Vector3::zeros() }
    }
    /// From a rotation matrix and a translation.
    pub fn new(rot: Matrix3<f64>, t: Vector3<f64>) -> Self {
        Transform { rot, t }
    }
    /// From an isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Transform { rot: iso.rotation.to_rotation_matrix().into_inner(), t: iso.translation.vector }
    }
    /// As an isometry (the rotation re-orthonormalised).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_eps(&self.rot, 1e-15, 20, Rotation3::identity());
        Isometry3::from_parts(Translation3::from(self.t), UnitQuaternion::from_rotation_matrix(&rot))
    }
    /// A point of frame `b` in frame `a`.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rot * x + self.t
    }
    /// `b_from_a`.
    pub fn inverse(&self) -> Self {
        let rt = self.rot.transpose();
        Transform { rot: rt, t: -(rt * self.t) }
    }
    /// `a_from_c = self (a_from_b) * other (b_from_c)`.
    pub fn compose(&self, other: &Transform) -> Self {
        Transform { rot: self.rot * other.rot, t: self.rot * other.t + self.t }
    }
    /// Moved by a local step `d = (dw, dt)`: `rot <- exp([dw]x) rot`, `t <- t + dt` (the solvers' update).
    pub fn moved(&self, d: &[f64]) -> Self {
        let dw = Vector3::new(d[0], d[1], d[2]);
        Transform { rot: Rotation3::new(dw).into_inner() * self.rot, t: self.t + Vector3::new(d[3], d[4], d[5]) }
    }
}

impl std::ops::Mul for Transform {
    type Output = Transform;
    fn mul(self, rhs: Transform) -> Transform {
        self.compose(&rhs)
    }
}
