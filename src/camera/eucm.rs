//! Extended unified camera model, EUCM (Khomutenko, Garcia, Martinet 2016): the unified model's sphere replaced by
//! an ellipsoid of shape `beta`, written as in Usenko et al.'s double sphere paper (section on EUCM):
//!
//! ```text
//! d = sqrt(beta (X^2 + Y^2) + Z^2)
//! D = alpha d + (1 - alpha) Z
//! u = fx X / D + cx,  v = fy Y / D + cy
//! ```
//! Parameter order: `fx fy cx cy alpha beta` (the paper's `i = [fx, fy, cx, cy, alpha, beta]`), with
//! `alpha` in `[0, 1]` and `beta > 0` (checked when a camera is built). `alpha = 0` is the pinhole; `beta = 1` is
//! the unified model (Mei without distortion) with `xi = alpha / (1 - alpha)`.
//!
//! Valid domain: `Z > -w d` with `w = alpha / (1 - alpha)` if `alpha <= 1/2` (where `D > 0`), else
//! `(1 - alpha) / alpha` (where the image radius stops growing with the angle from the axis).
//!
//! Unprojection in closed form, for `r2 <= 1 / (beta (2 alpha - 1))` when `alpha > 1/2`:
//! ```text
//! mx = (u - cx) / fx,  my = (v - cy) / fy,  r2 = mx^2 + my^2
//! mz = (1 - beta alpha^2 r2) / (alpha sqrt(1 - (2 alpha - 1) beta r2) + 1 - alpha)
//! ray = (mx, my, mz) / |(mx, my, mz)|
//! ```
//! Near the optical axis `d = Z` and `D = Z`: the model is the pinhole `fx fy cx cy` for every `alpha`, `beta`.
//! It starts from a pinhole with those focal lengths (no scaling is needed), `alpha = 1/2`, `beta = 1` (the
//! stereographic projection `r = 2 f tan(theta / 2)`: every direction but straight back is in the domain, so a
//! fisheye's widest corners project from the start).
//! Reference: B. Khomutenko, G. Garcia, P. Martinet, "An Enhanced Unified Camera Model", IEEE RA-L 2016;
//! V. Usenko, N. Demmel, D. Cremers, "The Double Sphere Camera Model", 3DV 2018.

use nalgebra::{Matrix2x3, RowVector3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::{CameraModel, PinholeStart, ProjectJacobians, Ray};

/// The extended unified camera model.
#[derive(Debug)]
pub struct Eucm;

/// Index of `alpha` in the parameter vector.
const ALPHA: usize = 4;
/// Index of `beta` in the parameter vector.
const BETA: usize = 5;

impl Eucm {
    /// The start from a pinhole (registry row): its focal lengths and principal point (the model's pinhole near
    /// the axis is `fx fy cx cy` whatever `alpha` and `beta`), `alpha = 1/2`, `beta = 1`. The skew is dropped.
    pub fn start(s: &PinholeStart) -> Option<Vec<f64>> {
        Some(vec![s.fx, s.fy, s.cx, s.cy, 0.5, 1.0])
    }

    /// The parameter check (registry row): `alpha` in `[0, 1]`, `beta > 0`. The index of the first bad parameter
    /// and its allowed range.
    pub fn check(p: &[f64], _image: (u32, u32)) -> Option<(usize, &'static str)> {
        if !(0.0..=1.0).contains(&p[ALPHA]) {
            return Some((ALPHA, "[0, 1]"));
        }
        if p[BETA].is_nan() || p[BETA] <= 0.0 {
            return Some((BETA, "> 0"));
        }
        None
    }
}

/// `w` of the validity condition `Z > -w d`; `None` for parameters outside their range.
fn w(alpha: f64, beta: f64) -> Option<f64> {
    if !((0.0..=1.0).contains(&alpha) && beta > 0.0) {
        return None;
    }
    Some(if alpha <= 0.5 { alpha / (1.0 - alpha) } else { (1.0 - alpha) / alpha })
}

impl CameraModel for Eucm {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy, alpha, beta) = (params[0], params[1], params[2], params[3], params[ALPHA], params[BETA]);
        let w = w(alpha, beta)?;
        let (x, y, z) = (p.x, p.y, p.z);
        let rho2 = x * x + y * y;
        let d = (beta * rho2 + z * z).sqrt();
        // Not a number fails the comparisons too.
        if !(d > 0.0 && z > -w * d) {
            return None;
        }
        let den = alpha * d + (1.0 - alpha) * z;
        if den.is_nan() || den <= 0.0 {
            return None;
        }
        let inv = 1.0 / den;
        let px = Vector2::new(fx * x * inv + cx, fy * y * inv + cy);
        if let Some(jac) = jac {
            // d d / dp = (beta x, beta y, z) / d; d D / dp = alpha d d/dp + (1 - alpha) e_z.
            let dd = RowVector3::new(beta * x, beta * y, z) / d;
            let dden = dd * alpha + RowVector3::new(0.0, 0.0, 1.0 - alpha);
            let inv2 = inv * inv;
            let du = (RowVector3::new(den, 0.0, 0.0) - dden * x) * (fx * inv2);
            let dv = (RowVector3::new(0.0, den, 0.0) - dden * y) * (fy * inv2);
            jac.d_point = Matrix2x3::from_rows(&[du, dv]);
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, 0)] = x * inv;
            dp[(1, 1)] = y * inv;
            dp[(0, 2)] = 1.0;
            dp[(1, 3)] = 1.0;
            // d D / d alpha = d - Z; d D / d beta = alpha rho2 / (2 d).
            let dden_alpha = d - z;
            let dden_beta = alpha * rho2 / (2.0 * d);
            dp[(0, ALPHA)] = -fx * x * inv2 * dden_alpha;
            dp[(1, ALPHA)] = -fy * y * inv2 * dden_alpha;
            dp[(0, BETA)] = -fx * x * inv2 * dden_beta;
            dp[(1, BETA)] = -fy * y * inv2 * dden_beta;
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy, alpha, beta) = (params[0], params[1], params[2], params[3], params[ALPHA], params[BETA]);
        let w = w(alpha, beta)?;
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let (mx, my) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        let r2 = mx * mx + my * my;
        // alpha > 1/2: the image of the domain is the disc r2 <= 1 / (beta (2 alpha - 1)).
        let disc = 1.0 - (2.0 * alpha - 1.0) * beta * r2;
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let mz = (1.0 - beta * alpha * alpha * r2) / (alpha * disc.sqrt() + 1.0 - alpha);
        let dir = Vector3::new(mx, my, mz);
        let n = dir.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        let dir = dir / n;
        let d = (beta * (dir.x * dir.x + dir.y * dir.y) + dir.z * dir.z).sqrt();
        (dir.z > -w * d).then(|| Ray::central(dir))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let (fx, fy, cx, cy, alpha, beta) = (params[0], params[1], params[2], params[3], params[ALPHA], params[BETA]);
        let [x, y, z] = *p;
        let d = (beta * (x * x + y * y) + z * z).sqrt();
        let den = alpha * d + (1.0 - alpha) * z;
        Some([fx * x / den + cx, fy * y / den + cy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fisheye lens (alpha > 1/2) and a wide-angle one (alpha < 1/2).
    const FISHEYE: [f64; 6] = [380.0, 381.0, 320.0, 240.0, 0.63, 1.1];
    const WIDE: [f64; 6] = [300.0, 301.0, 320.0, 240.0, 0.3, 0.9];

    fn at_angle(theta: f64) -> Vector3<f64> {
        Vector3::new(theta.sin(), 0.0, theta.cos())
    }

    /// The image radius (pixels from the principal point) of the direction at `theta` in the x-z plane.
    fn radius(p: &[f64], theta: f64) -> Option<f64> {
        Eucm.project(p, &at_angle(theta), None).map(|px| px.x - p[2])
    }

    /// The angle of the domain's edge in the x-z plane: `Z = -w d` with `d = sqrt(beta sin^2 + cos^2)`.
    fn edge(p: &[f64]) -> f64 {
        let w = w(p[ALPHA], p[BETA]).unwrap();
        // Bisection on f(theta) = cos + w d, positive inside.
        let f = |t: f64| t.cos() + w * (p[BETA] * t.sin().powi(2) + t.cos().powi(2)).sqrt();
        let (mut a, mut b) = (0.0, std::f64::consts::PI);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if f(m) > 0.0 {
                a = m
            } else {
                b = m
            }
        }
        a
    }

    #[test]
    fn domain_is_where_the_radius_grows_with_the_angle() {
        for p in [FISHEYE, WIDE] {
            let e = edge(&p);
            assert!(e > std::f64::consts::FRAC_PI_2, "{e}");
            assert!(Eucm.project(&p, &at_angle(e - 1e-6), None).is_some());
            assert!(Eucm.project(&p, &at_angle(e + 1e-6), None).is_none());
            // Inside, the radius increases with the angle (one-to-one); for alpha > 1/2 it turns back beyond.
            let mut last = 0.0;
            for i in 1..=200 {
                let r = radius(&p, e * i as f64 / 200.0 - 1e-9).unwrap();
                assert!(r > last, "{p:?}: radius stops growing at step {i}");
                last = r;
            }
        }
        // alpha > 1/2: past the edge the formula's radius shrinks (the fold the domain excludes).
        let e = edge(&FISHEYE);
        let fold = |t: f64| {
            let (s, c) = (t.sin(), t.cos());
            let d = (FISHEYE[BETA] * s * s + c * c).sqrt();
            s / (FISHEYE[ALPHA] * d + (1.0 - FISHEYE[ALPHA]) * c)
        };
        assert!(fold(e + 0.05) < fold(e) && fold(e - 0.05) < fold(e));
        // The origin and straight back are never imaged.
        assert!(Eucm.project(&FISHEYE, &Vector3::zeros(), None).is_none());
        assert!(Eucm.project(&WIDE, &Vector3::new(0.0, 0.0, -1.0), None).is_none());
        // alpha = 0: the pinhole.
        let pinhole = [300.0, 310.0, 320.0, 240.0, 0.0, 1.0];
        assert!(Eucm.project(&pinhole, &Vector3::new(1.0, 0.0, 0.0), None).is_none());
        let px = Eucm.project(&pinhole, &Vector3::new(0.2, -0.1, 2.0), None).unwrap();
        assert!((px - Vector2::new(350.0, 224.5)).norm() < 1e-12, "{px}");
    }

    #[test]
    fn unprojects_in_closed_form_inside_the_image_of_the_domain() {
        let p = FISHEYE;
        let r_max = (1.0 / (p[BETA] * (2.0 * p[ALPHA] - 1.0))).sqrt();
        let inside = Vector2::new(p[2] + 0.999 * r_max * p[0], p[3]);
        let ray = Eucm.unproject(&p, &inside).expect("inside unprojects");
        assert!((Eucm.project(&p, &ray.direction, None).unwrap() - inside).norm() < 1e-6);
        assert!(Eucm.unproject(&p, &Vector2::new(p[2], p[3] + 1.001 * r_max * p[1])).is_none());
        let axis = Eucm.unproject(&p, &Vector2::new(p[2], p[3])).unwrap();
        assert!((axis.direction - Vector3::z()).norm() < 1e-15 && axis.origin == Vector3::zeros());
        // alpha < 1/2 images the whole plane: a pixel far out is a ray close to the domain's edge.
        let far = Eucm.unproject(&WIDE, &Vector2::new(320.0 + 1e5, 240.0)).unwrap();
        assert!((far.direction.x.atan2(far.direction.z) - edge(&WIDE)).abs() < 1e-2);
    }

    #[test]
    fn parameters_outside_their_range_are_refused() {
        let mut p = FISHEYE;
        assert_eq!(Eucm::check(&p, (640, 480)), None);
        p[ALPHA] = 1.2;
        assert_eq!(Eucm::check(&p, (640, 480)), Some((ALPHA, "[0, 1]")));
        assert!(Eucm.project(&p, &Vector3::new(0.0, 0.0, 1.0), None).is_none());
        p[ALPHA] = 0.5;
        p[BETA] = 0.0;
        assert_eq!(Eucm::check(&p, (640, 480)), Some((BETA, "> 0")));
        assert!(Eucm.unproject(&p, &Vector2::new(320.0, 240.0)).is_none());
    }
}
