//! Equiangular camera model, seed 003's pixel model (`../shared/seeds/003_b672de6f69f9552c.txt`, eq. 3): each
//! image axis is linear in the angle of the ray's projection onto that axis's plane.
//!
//! ```text
//! u = cx + fx atan(X / Z),  v = cy + fy atan(Y / Z)
//! ```
//! Parameter order: `fx fy cx cy` (pixels per radian). The seed writes the inverse, from pixel `(i, j)` to its
//! point on an image plane at focal length `f`: `f tan((i - w/2) eps / w)`, `f tan((j - h/2) eps / w)`, with `eps`
//! the horizontal field of view: here `fx = fy = w / eps`, `cx = w / 2`, `cy = h / 2`.
//!
//! Valid domain: `Z > 0` (rays at or past 90 degrees from the optical axis are not imaged; `project` returns
//! `None` for them). Unprojection in closed form while `|u - cx| / fx < pi / 2` and `|v - cy| / fy < pi / 2`:
//! ```text
//! ray = normalise(tan((u - cx) / fx), tan((v - cy) / fy), 1)
//! ```
//! Near the optical axis it is the pinhole with the same `fx fy cx cy`; it starts from a pinhole with those
//! values (the registry hook).

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix2x3, Vector2, Vector3};

use super::dual::Dual;
use super::{CameraModel, ProjectJacobians, Ray};

/// The equiangular model.
#[derive(Debug)]
pub struct Equiangular;

impl CameraModel for Equiangular {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if p.z.is_nan() || p.z <= 0.0 {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (ax, ay) = (x.atan(), y.atan());
        let px = Vector2::new(cx + fx * ax, cy + fy * ay);
        if let Some(jac) = jac {
            // d atan(X / Z) / d(X, Z) = (Z, -X) / (X^2 + Z^2).
            let dx = 1.0 / (p.z * (1.0 + x * x));
            let dy = 1.0 / (p.z * (1.0 + y * y));
            jac.d_point = Matrix2x3::new(fx * dx, 0.0, -fx * dx * x, 0.0, fy * dy, -fy * dy * y);
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, 0)] = ax;
            dp[(1, 1)] = ay;
            dp[(0, 2)] = 1.0;
            dp[(1, 3)] = 1.0;
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let (ax, ay) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        // Angles of +-90 degrees and beyond are not in front of the camera (NaN fails too).
        if !(ax.abs() < FRAC_PI_2 && ay.abs() < FRAC_PI_2) {
            return None;
        }
        let dir = Vector3::new(ax.tan(), ay.tan(), 1.0);
        let n = dir.norm();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        Some(Ray::central(dir / n))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        if p[2].re.is_nan() || p[2].re <= 0.0 {
            return None;
        }
        // atan(X / Z) = atan2(X, Z) for Z > 0.
        Some([params[2] + params[0] * p[0].atan2(p[2]), params[3] + params[1] * p[1].atan2(p[2])])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_the_seeds_equation_three() {
        // The seed's camera: w x h = 640 x 480, horizontal field of view eps = 100 degrees, fx = fy = w / eps.
        let (w, h, eps) = (640.0, 480.0, 100f64.to_radians());
        let p = [w / eps, w / eps, w / 2.0, h / 2.0];
        // Its eq. 3: pixel (i, j) sees the image-plane point f (tan((i - w/2) eps / w), tan((j - h/2) eps / w)).
        let f = 2.0;
        for (i, j) in [(10.0, 470.0), (600.0, 30.0), (320.0, 240.0), (1.0, 1.0)] {
            let point = Vector3::new(f * ((i - w / 2.0) * eps / w).tan(), f * ((j - h / 2.0) * eps / w).tan(), f);
            let px = Equiangular.project(&p, &point, None).unwrap();
            assert!((px - Vector2::new(i, j)).norm() < 1e-9, "{px} vs ({i}, {j})");
        }
        // The whole horizontal field: the image edges are at +-eps / 2.
        let edge = Vector3::new((eps / 2.0).tan(), 0.0, 1.0);
        assert!((Equiangular.project(&p, &edge, None).unwrap().x - w).abs() < 1e-9);
    }

    #[test]
    fn nothing_at_or_past_ninety_degrees() {
        let p = [200.0, 201.0, 320.0, 240.0];
        assert!(Equiangular.project(&p, &Vector3::new(1.0, 0.0, 0.0), None).is_none());
        assert!(Equiangular.project(&p, &Vector3::new(0.0, 1.0, -0.1), None).is_none());
        assert!(Equiangular.project(&p, &Vector3::new(1.0, 0.0, 1e-9), None).is_some());
        // Pixels at angles of 90 degrees and beyond along either axis do not unproject.
        assert!(Equiangular.unproject(&p, &Vector2::new(320.0 + 200.0 * FRAC_PI_2 * 0.9999, 240.0)).is_some());
        assert!(Equiangular.unproject(&p, &Vector2::new(320.0 + 200.0 * FRAC_PI_2 * 1.0001, 240.0)).is_none());
        assert!(Equiangular.unproject(&p, &Vector2::new(320.0, 240.0 - 201.0 * FRAC_PI_2 * 1.0001)).is_none());
        assert!(Equiangular.unproject(&[0.0, 201.0, 320.0, 240.0], &Vector2::new(1.0, 1.0)).is_none());
    }
}
