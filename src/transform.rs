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

/// A rotation from an axis-angle vector (axis times angle in radians).
pub fn rotation_from_axis_angle(w: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*w)
}
