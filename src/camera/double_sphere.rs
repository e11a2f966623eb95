//! Double sphere camera model (Usenko, Demmel, Cremers 2018): a point is projected onto a unit sphere, then onto a
//! second unit sphere shifted by `xi` along the axis, then through a pinhole shifted by `alpha / (1 - alpha)`.
//!
//! ```text
//! d1 = sqrt(X^2 + Y^2 + Z^2)
//! d2 = sqrt(X^2 + Y^2 + (xi d1 + Z)^2)
//! D  = alpha d2 + (1 - alpha) (xi d1 + Z)
//! u = fx X / D + cx,  v = fy Y / D + cy
//! ```
//! Parameter order: `fx fy cx cy xi alpha` (the paper's `i = [fx, fy, cx, cy, xi, alpha]`).
//!
//! Valid domain (paper eq. 43-45): `Z > -w2 d1` with
//! `w1 = alpha / (1 - alpha)` if `alpha <= 1/2`, else `(1 - alpha) / alpha`, and
//! `w2 = (w1 + xi) / sqrt(2 w1 xi + xi^2 + 1)`; also `D > 0`.
//!
//! Unprojection in closed form (paper eq. 46-50), for `r2 <= 1 / (2 alpha - 1)` when `alpha > 1/2`:
//! ```text
//! mx = (u - cx) / fx,  my = (v - cy) / fy,  r2 = mx^2 + my^2
//! mz = (1 - alpha^2 r2) / (alpha sqrt(1 - (2 alpha - 1) r2) + 1 - alpha)
//! ray = (mz xi + sqrt(mz^2 + (1 - xi^2) r2)) / (mz^2 + r2) (mx, my, mz) - (0, 0, xi)
//! ```
//! Near the optical axis the model is the pinhole with focal lengths `fx / (1 + xi)`, `fy / (1 + xi)`. It starts
//! from a pinhole with `xi = 0, alpha = 1/2` (a stereographic projection: every direction but straight back is in
//! the domain, so a fisheye's widest corners project from the start), and the mono solver also tries `xi = -0.3`
//! and `xi = 0.3` (the focal lengths scaled to keep the pinhole): the cost can have a valley on either side of
//! `xi = 0` (below).
//!
//! Two valleys: for the TUM-VI lens (Basalt's calibration, 512x512, `xi = -0.175, alpha = 0.591`) seen by 20 boards
//! reaching 83 degrees off the axis, exact corners fitted with `xi` held at a value and the rest free give an RMS
//! of 0.038 px at `xi = 0`, falling to 0 at `xi = -0.175` on one side and to a second minimum of 0.0045 px at
//! `xi = 0.277` (`alpha = 0.709`, focal lengths 55 % larger) on the other, where the solver from `xi = 0` stopped
//! (`tests/omni_renders_a.rs`). The two describe nearly the same projection over the views (0.03 px apart) but
//! differ beyond them (0.09 px over the whole image).
//! Reference: V. Usenko, N. Demmel, D. Cremers, "The Double Sphere Camera Model", 3DV 2018.

use nalgebra::{Matrix2x3, RowVector3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::{CameraModel, PinholeStart, ProjectJacobians, Ray};

/// The double sphere model.
#[derive(Debug)]
pub struct DoubleSphere;

/// Index of `xi` in the parameter vector.
const XI: usize = 4;
/// Index of `alpha` in the parameter vector.
const ALPHA: usize = 5;

impl DoubleSphere {
    /// The start from a pinhole (registry row): `xi = 0`, `alpha = 1/2`, the focal lengths and principal point
    /// of the pinhole (the model's pinhole near the axis is then the start's). The skew is dropped.
    pub fn start(s: &PinholeStart) -> Option<Vec<f64>> {
        Some(vec![s.fx, s.fy, s.cx, s.cy, 0.0, 0.5])
    }

    /// Further starts (registry row): `xi = -0.3` and `xi = 0.3` with `alpha = 1/2`, the focal lengths times
    /// `1 + xi` so that the pinhole near the axis is the start's.
    pub fn alternative_starts(s: &PinholeStart) -> Vec<Vec<f64>> {
        [-0.3, 0.3].iter().map(|xi| vec![s.fx * (1.0 + xi), s.fy * (1.0 + xi), s.cx, s.cy, *xi, 0.5]).collect()
    }

    /// The parameter check (registry row): `alpha` in `[0, 1]` (the paper's range; outside it the model is not a
    /// projection through the second sphere). The index of the bad parameter and its allowed range.
    pub fn check(p: &[f64], _image: (u32, u32)) -> Option<(usize, &'static str)> {
        (!(0.0..=1.0).contains(&p[ALPHA])).then_some((ALPHA, "[0, 1]"))
    }

    /// The pinhole near the optical axis (registry row): `fx / (1 + xi)`, `fy / (1 + xi)`, `cx`, `cy`.
    pub fn pinhole(p: &[f64]) -> PinholeStart {
        let s = 1.0 / (1.0 + p[XI]);
        PinholeStart { fx: p[0] * s, fy: p[1] * s, cx: p[2], cy: p[3], skew: 0.0 }
    }
}

/// `w2` of the validity condition `Z > -w2 d1`.
fn w2(xi: f64, alpha: f64) -> f64 {
    let w1 = if alpha <= 0.5 { alpha / (1.0 - alpha) } else { (1.0 - alpha) / alpha };
    (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt()
}

impl CameraModel for DoubleSphere {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy, xi, alpha) = (params[0], params[1], params[2], params[3], params[XI], params[ALPHA]);
        let (x, y, z) = (p.x, p.y, p.z);
        let r2 = x * x + y * y;
        let d1 = (r2 + z * z).sqrt();
        // Not a number (alpha or xi out of range) fails the comparison too.
        if !(d1 > 0.0 && z > -w2(xi, alpha) * d1) {
            return None;
        }
        let k = xi * d1 + z;
        let d2 = (r2 + k * k).sqrt();
        let den = alpha * d2 + (1.0 - alpha) * k;
        if den.is_nan() || den <= 0.0 {
            return None;
        }
        let inv = 1.0 / den;
        let px = Vector2::new(fx * x * inv + cx, fy * y * inv + cy);
        if let Some(jac) = jac {
            // d d1 / dp = p / d1; d k / dp = xi p / d1 + e_z; d d2 / dp = ((x, y, 0) + k dk/dp) / d2.
            let dd1 = RowVector3::new(x, y, z) / d1;
            let dk = dd1 * xi + RowVector3::new(0.0, 0.0, 1.0);
            let dd2 = (RowVector3::new(x, y, 0.0) + dk * k) / d2;
            let dden = dd2 * alpha + dk * (1.0 - alpha);
            let inv2 = inv * inv;
            // d (x / D) = (e_x D - x dD) / D^2, likewise for y.
            let du = (RowVector3::new(den, 0.0, 0.0) - dden * x) * (fx * inv2);
            let dv = (RowVector3::new(0.0, den, 0.0) - dden * y) * (fy * inv2);
            jac.d_point = Matrix2x3::from_rows(&[du, dv]);
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, 0)] = x * inv;
            dp[(1, 1)] = y * inv;
            dp[(0, 2)] = 1.0;
            dp[(1, 3)] = 1.0;
            // d D / d xi = alpha k d1 / d2 + (1 - alpha) d1; d D / d alpha = d2 - k.
            let dden_xi = alpha * k * d1 / d2 + (1.0 - alpha) * d1;
            let dden_alpha = d2 - k;
            dp[(0, XI)] = -fx * x * inv2 * dden_xi;
            dp[(1, XI)] = -fy * y * inv2 * dden_xi;
            dp[(0, ALPHA)] = -fx * x * inv2 * dden_alpha;
            dp[(1, ALPHA)] = -fy * y * inv2 * dden_alpha;
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy, xi, alpha) = (params[0], params[1], params[2], params[3], params[XI], params[ALPHA]);
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let (mx, my) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        let r2 = mx * mx + my * my;
        let disc = 1.0 - (2.0 * alpha - 1.0) * r2;
        // alpha > 1/2: the image of the domain is the disc r2 <= 1 / (2 alpha - 1).
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let mz = (1.0 - alpha * alpha * r2) / (alpha * disc.sqrt() + 1.0 - alpha);
        let inner = mz * mz + (1.0 - xi * xi) * r2;
        let norm2 = mz * mz + r2;
        if !(inner >= 0.0 && norm2 > 0.0) {
            return None;
        }
        let s = (mz * xi + inner.sqrt()) / norm2;
        let dir = Vector3::new(s * mx, s * my, s * mz - xi);
        let n = dir.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        let dir = dir / n;
        // The point must be in the projection's domain (the other root of the sphere intersection is not).
        (dir.z > -w2(xi, alpha)).then(|| Ray::central(dir))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let (fx, fy, cx, cy, xi, alpha) = (params[0], params[1], params[2], params[3], params[XI], params[ALPHA]);
        let [x, y, z] = *p;
        let r2 = x * x + y * y;
        let d1 = (r2 + z * z).sqrt();
        let k = xi * d1 + z;
        let d2 = (r2 + k * k).sqrt();
        let den = alpha * d2 + (1.0 - alpha) * k;
        Some([fx * x / den + cx, fy * y / den + cy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LENS: [f64; 6] = [156.82, 156.75, 254.93, 256.9, -0.175, 0.5907];

    /// A unit direction at angle `theta` from the optical axis.
    fn at_angle(theta: f64) -> Vector3<f64> {
        Vector3::new(theta.sin(), 0.0, theta.cos())
    }

    #[test]
    fn projects_exactly_inside_the_papers_domain() {
        let (xi, alpha) = (LENS[XI], LENS[ALPHA]);
        // The domain's edge: z = -w2 d1, at the angle acos(-w2) from the axis (beyond 90 degrees for this lens).
        let edge = (-w2(xi, alpha)).acos();
        assert!(edge > std::f64::consts::FRAC_PI_2, "{edge}");
        assert!(DoubleSphere.project(&LENS, &at_angle(edge - 1e-6), None).is_some());
        assert!(DoubleSphere.project(&LENS, &at_angle(edge + 1e-6), None).is_none());
        assert!(DoubleSphere.project(&LENS, &Vector3::zeros(), None).is_none());
        // With alpha = 0 and xi = 0 the model is the pinhole: nothing at or behind z = 0, and u = fx X / Z + cx.
        let pinhole = [300.0, 310.0, 320.0, 240.0, 0.0, 0.0];
        assert!(DoubleSphere.project(&pinhole, &Vector3::new(1.0, 0.0, 0.0), None).is_none());
        let px = DoubleSphere.project(&pinhole, &Vector3::new(0.2, -0.1, 2.0), None).unwrap();
        assert!((px - Vector2::new(320.0 + 30.0, 240.0 - 15.5)).norm() < 1e-12, "{px}");
    }

    #[test]
    fn alpha_outside_zero_one_is_refused_by_name() {
        let kind = crate::camera::ModelKind::from_name("double-sphere").unwrap();
        for alpha in [-0.1, 1.2, f64::NAN] {
            let e = crate::camera::Camera::new(kind, vec![300.0, 300.0, 320.0, 240.0, -0.2, alpha], 640, 480)
                .unwrap_err()
                .to_string();
            assert!(e.contains("alpha") && (alpha.is_nan() || e.contains("[0, 1]")), "{e}");
        }
        assert!(crate::camera::Camera::new(kind, vec![300.0, 300.0, 320.0, 240.0, -0.2, 0.6], 640, 480).is_ok());
    }

    #[test]
    fn unprojects_in_closed_form_inside_the_image_of_the_domain() {
        let (fx, fy, cx, cy, alpha) = (LENS[0], LENS[1], LENS[2], LENS[3], LENS[ALPHA]);
        // alpha > 1/2: pixels beyond r^2 = 1 / (2 alpha - 1) are not images of any point.
        let r_max = (1.0 / (2.0 * alpha - 1.0)).sqrt();
        let inside = Vector2::new(cx + 0.999 * r_max * fx, cy);
        let outside = Vector2::new(cx, cy + 1.001 * r_max * fy);
        let ray = DoubleSphere.unproject(&LENS, &inside).expect("inside unprojects");
        let back = DoubleSphere.project(&LENS, &ray.direction, None).unwrap();
        assert!((back - inside).norm() < 1e-6, "{back} vs {inside}");
        assert!(DoubleSphere.unproject(&LENS, &outside).is_none());
        // The principal point is the optical axis.
        let axis = DoubleSphere.unproject(&LENS, &Vector2::new(cx, cy)).unwrap();
        assert!((axis.direction - Vector3::z()).norm() < 1e-15 && axis.origin == Vector3::zeros());
    }
}
