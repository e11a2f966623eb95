//! A non-central model for tests (not in the registry): the `pinhole-k1k2` model whose rays all start at
//! [`OFFSET`] in the camera frame instead of its origin. It is the pinhole of a camera frame shifted by `OFFSET`,
//! so anything computed with it can be checked against the central model and a shifted pose.

use nalgebra::{Vector2, Vector3};

use super::{CameraModel, ModelExample, ModelInfo, PinholeRadtan, PinholeStart, ProjectJacobians, Ray};

/// Where every ray starts, camera frame (metres).
pub(crate) const OFFSET: [f64; 3] = [0.013, -0.007, 0.004];

/// The offset pinhole.
pub(crate) struct OffsetPinhole;

fn offset() -> Vector3<f64> {
    Vector3::from(OFFSET)
}

impl CameraModel for OffsetPinhole {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        PinholeRadtan::K1K2.project(params, &(p - offset()), jac)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let r = PinholeRadtan::K1K2.unproject(params, pixel)?;
        Some(Ray { origin: offset(), direction: r.direction })
    }
}

fn start(s: &PinholeStart) -> Option<Vec<f64>> {
    Some(vec![s.fx, s.fy, s.cx, s.cy, 0.0, 0.0])
}

fn pinhole(p: &[f64]) -> PinholeStart {
    PinholeStart { fx: p[0], fy: p[1], cx: p[2], cy: p[3], skew: 0.0 }
}

/// Its row (outside [`super::MODELS`]: `ModelKind::from_name` does not find it).
pub(crate) static OFFSET_PINHOLE: ModelInfo = ModelInfo {
    name: "test-offset-pinhole",
    params: &["fx", "fy", "cx", "cy", "k1", "k2"],
    description: "pinhole k1 k2 with every ray starting at OFFSET (tests only)",
    model: &OffsetPinhole,
    central: false,
    examples: &[ModelExample { params: &[500.0, 502.0, 319.5, 239.5, -0.1, 0.02], width: 640, height: 480 }],
    start,
    alternative_starts: super::no_alternative_starts,
    pinhole,
    linear_start: &[],
    fast_f32: None,
    check: None,
};

/// Asserts that `model`'s Jacobians at `params` match central differences (a forward difference where the step
/// back leaves the model's domain, such as `n_inside` below 1) at every point, each to `rel_tol` of `1 + |J|`;
/// `names` names the parameters in the messages.
pub(crate) fn assert_jacobians_match_differences(
    model: &dyn CameraModel,
    params: &[f64],
    points: &[Vector3<f64>],
    names: &[&str],
    rel_tol: f64,
) {
    let n = params.len();
    for x in points {
        let mut jac =
            ProjectJacobians { d_point: nalgebra::Matrix2x3::zeros(), d_params: nalgebra::Matrix2xX::zeros(n) };
        let px = model.project(params, x, Some(&mut jac)).expect("the point projects");
        for k in 0..3 + n {
            let val = if k < 3 { x[k] } else { params[k - 3] };
            let h = 1e-6 * (1.0 + val.abs());
            let at = |s: f64| {
                let (mut xx, mut pp) = (*x, params.to_vec());
                if k < 3 {
                    xx[k] += s;
                } else {
                    pp[k - 3] += s;
                }
                model.project(&pp, &xx, None)
            };
            let forward = at(h).expect("the point projects a step on");
            let numeric = match at(-h) {
                Some(back) => (forward - back) / (2.0 * h),
                None => (forward - px) / h,
            };
            for r in 0..2 {
                let an = if k < 3 { jac.d_point[(r, k)] } else { jac.d_params[(r, k - 3)] };
                let what = if k < 3 { ["X", "Y", "Z"][k] } else { names[k - 3] };
                assert!(
                    (an - numeric[r]).abs() < rel_tol * (1.0 + an.abs()),
                    "d pixel {r} / d {what} at {x:?}: Jacobian {an}, differences {}",
                    numeric[r]
                );
            }
        }
    }
}
