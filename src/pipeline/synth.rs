//! Inputs of the renderer (`rigcal synth`): lists of transforms from JSON, the default camera of a model.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3};

use crate::camera::{Camera, ModelKind, PinholeStart};
use crate::error::{Error, Result};
use crate::synth::SynthPlan;
use crate::transform::RigidFile;

/// How far a file's R may be from a rotation (|R^T R - I|): rounded numbers are fine, and are re-orthonormalised.
pub const ROTATION_TOL: f64 = 1e-3;

/// Reads a JSON list of transforms in file form (`[{"R": rows, "t": [x, y, z]}, ...]`): not empty, finite, each R
/// a rotation to within [`ROTATION_TOL`]. Errors name the file ([`Error::Parse`]).
pub fn read_transforms(path: &Path) -> Result<Vec<Isometry3<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |reason: String| Error::Parse { path: path.to_path_buf(), reason };
    let list: Vec<RigidFile> = serde_json::from_str(&text)
        .map_err(|e| bad(format!("expected a JSON list of {{\"R\": 3x3 rows, \"t\": [x, y, z]}}: {e}")))?;
    if list.is_empty() {
        return Err(bad("the list of transforms is empty".into()));
    }
    for (i, t) in list.iter().enumerate() {
        if t.r.iter().flatten().chain(&t.t).any(|v| !v.is_finite()) {
            return Err(bad(format!("transform {i} holds a value that is not a finite number")));
        }
        let m = Matrix3::from_fn(|a, b| t.r[a][b]);
        if (m.transpose() * m - Matrix3::identity()).norm() > ROTATION_TOL || m.determinant() < 0.0 {
            return Err(bad(format!("transform {i} has an R that is not a rotation matrix")));
        }
    }
    Ok(list.iter().map(RigidFile::to_isometry).collect())
}

/// The default parameters of `model` at `width x height`: the default set's camera (calib_sets/default) scaled
/// to the size, as the model's start from that pinhole (its registry hook: `xi = 1` and the focal lengths doubled
/// for Mei, `alpha = 1/2, beta = 1` for EUCM, ...), its distortion where the model has the same names; for
/// Kannala-Brandt the fisheye of the ros-fisheye-8x6 data set (OpenCV fisheye fit, 800x503), scaled.
pub fn default_params(model: ModelKind, width: u32, height: u32) -> Vec<f64> {
    let (w, h) = (f64::from(width), f64::from(height));
    if model == ModelKind::KannalaBrandt {
        let (sx, sy) = (w / 800.0, h / 503.0);
        return vec![290.11 * sx, 289.29 * sx, 400.01 * sx, 274.07 * sy, -0.0321, -0.0181, 0.0011, 0.0013];
    }
    let plan = SynthPlan::default_mono();
    let d: &Camera = &plan.cameras[0].camera;
    let (sx, sy) = (w / f64::from(d.width), h / f64::from(d.height));
    let pinhole = [d.params[0] * sx, d.params[1] * sx, d.params[2] * sx, d.params[3] * sy];
    let start = PinholeStart { fx: pinhole[0], fy: pinhole[1], cx: pinhole[2], cy: pinhole[3], skew: 0.0 };
    let mut p = model.start(&start).unwrap_or_else(|| {
        let mut p = vec![0.0; model.num_params()];
        p[..4].copy_from_slice(&pinhole);
        p
    });
    for (name, v) in model.param_names().iter().zip(p.iter_mut()) {
        if !["fx", "fy", "cx", "cy"].contains(name) {
            if let Some(x) = d.param(name) {
                *v = x;
            }
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_lists_are_checked_and_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("poses.json");
        std::fs::write(&path, r#"[{"R": [[1,0,0],[0,1,0],[0,0,1]], "t": [0, 0, 0.5]}]"#).unwrap();
        assert_eq!(read_transforms(&path).unwrap()[0].translation.vector.z, 0.5);
        for (text, needle) in [
            ("[]", "empty"),
            (r#"[{"R": [[2,0,0],[0,1,0],[0,0,1]], "t": [0, 0, 0.5]}]"#, "not a rotation"),
            ("{", "expected a JSON list"),
        ] {
            std::fs::write(&path, text).unwrap();
            let err = read_transforms(&path).unwrap_err().to_string();
            assert!(err.contains("poses.json") && err.contains(needle), "{err}");
        }
    }

    #[test]
    fn default_camera_scales_with_the_size() {
        let p = default_params(ModelKind::PinholeRadtan5, 640, 480);
        assert_eq!(p, SynthPlan::default_mono().cameras[0].camera.params);
        let p = default_params(ModelKind::PinholeK1k2, 1280, 960);
        assert_eq!(p.len(), ModelKind::PinholeK1k2.num_params());
        assert!((p[0] - 1040.0).abs() < 1e-9 && p[4] == -0.28);
        // Every model's default is a camera of that model, imaging the optical axis at the image centre.
        for model in ModelKind::all() {
            let cam = Camera::new(model, default_params(model, 800, 600), 800, 600).unwrap();
            let c = cam.project(&nalgebra::Vector3::z()).unwrap();
            assert!((c.x - 400.0).abs() < 40.0 && (c.y - 300.0).abs() < 30.0, "{model}: {c}");
        }
    }
}
