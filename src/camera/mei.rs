//! Mei's unified omnidirectional model with radial-tangential distortion (Mei, Rives 2007), as OpenCV's
//! `omnidir` (without its skew `s`) and Kalibr's `omni-radtan`: the point is projected onto the unit sphere, then
//! through a pinhole shifted by `xi` behind the sphere's centre, distorted, and mapped to pixels.
//!
//! ```text
//! n = sqrt(X^2 + Y^2 + Z^2),  (Xs, Ys, Zs) = (X, Y, Z) / n
//! x = Xs / (Zs + xi),  y = Ys / (Zs + xi)
//! r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2
//! xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2),  yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//! u = fx xd + cx,  v = fy yd + cy
//! ```
//! Parameter order: `xi fx fy cx cy k1 k2 p1 p2` (OpenCV `omnidir`'s `xi`, `K` without skew, `D`), with
//! `xi >= 0` (checked when a camera is built). The distortion is `pinhole-radtan4`'s, applied to `(x, y)`.
//!
//! Valid domain: `Zs + xi > 0`, and where the map from the angle off the axis to `(x, y)` is one-to-one, which
//! for `xi > 1` ends earlier: together `Z > -min(xi, 1 / xi) n`; and `(x, y)` below the first fold of the
//! distortion (as `pinhole-radtan4`). For `xi > 1` the image of the domain is the disc `r2 < 1 / (xi^2 - 1)` of
//! undistorted points.
//!
//! Unprojection: the distortion is undone iteratively (`pinhole-radtan4`'s Newton iteration, to `1e-14`), then the
//! undistorted point is lifted to the sphere in closed form:
//! ```text
//! lambda = (xi + sqrt(1 + (1 - xi^2) r2)) / (1 + r2),  ray = (lambda x, lambda y, lambda - xi)
//! ```
//! Near the optical axis the model is the pinhole `fx / (1 + xi)`, `fy / (1 + xi)`, `cx`, `cy`. It starts from a
//! pinhole with `xi = 1` and the pinhole's focal lengths doubled (so that its pinhole near the axis is the
//! start's), distortion 0: then `x = tan(theta / 2)`, a stereographic projection in which every direction but
//! straight back projects, so a fisheye's widest corners (beyond 90 degrees) project from the start; `xi = 0`
//! would be the plain pinhole, which images nothing at or beyond 90 degrees.
//! Reference: C. Mei, P. Rives, "Single View Point Omnidirectional Camera Calibration from Planar Grids", ICRA
//! 2007; OpenCV `cv::omnidir`; Kalibr's `omni-radtan`.

use nalgebra::{Matrix2, Matrix2x3, Matrix2xX, RowVector3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::{CameraModel, PinholeRadtan, PinholeStart, ProjectJacobians, Ray};

/// The unified model with radial-tangential distortion.
#[derive(Debug)]
pub struct Mei;

/// Index of `xi` in the parameter vector; the other eight are `pinhole-radtan4`'s, in its order.
const XI: usize = 0;

/// The distortion and intrinsics after the unified projection.
const RADTAN: PinholeRadtan = PinholeRadtan::RADTAN4;

impl Mei {
    /// The start from a pinhole (registry row): `xi = 1`, the focal lengths doubled, the principal point, no
    /// distortion (the model's pinhole near the axis is then the start's). The skew is dropped.
    pub fn start(s: &PinholeStart) -> Option<Vec<f64>> {
        Some(vec![1.0, 2.0 * s.fx, 2.0 * s.fy, s.cx, s.cy, 0.0, 0.0, 0.0, 0.0])
    }

    /// Further starts (registry row): `xi = 0.5` and `xi = 2`, the focal lengths times `1 + xi` so that the
    /// pinhole near the axis is the start's. A subset of a very wide fisheye's views can lead the solve from
    /// `xi = 1` into a minimum with a bent principal point and distortion (fish_1 without 3 of its 15 views: 11.8 px
    /// against 0.37).
    pub fn alternative_starts(s: &PinholeStart) -> Vec<Vec<f64>> {
        [0.5, 2.0]
            .iter()
            .map(|xi| vec![*xi, s.fx * (1.0 + xi), s.fy * (1.0 + xi), s.cx, s.cy, 0.0, 0.0, 0.0, 0.0])
            .collect()
    }

    /// The pinhole near the optical axis (registry row): `fx / (1 + xi)`, `fy / (1 + xi)`, `cx`, `cy`.
    pub fn pinhole(p: &[f64]) -> PinholeStart {
        let s = 1.0 / (1.0 + p[XI]);
        PinholeStart { fx: p[1] * s, fy: p[2] * s, cx: p[3], cy: p[4], skew: 0.0 }
    }

    /// The parameter check (registry row): `xi >= 0`. The index of the bad parameter and its allowed range.
    pub fn check(p: &[f64], _image: (u32, u32)) -> Option<(usize, &'static str)> {
        (p[XI].is_nan() || p[XI] < 0.0).then_some((XI, ">= 0"))
    }
}

/// `w` of the validity condition `Z > -w n`: `min(xi, 1 / xi)`; `None` for `xi < 0`.
fn w(xi: f64) -> Option<f64> {
    (xi >= 0.0).then(|| if xi <= 1.0 { xi } else { 1.0 / xi })
}

impl CameraModel for Mei {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let xi = params[XI];
        let w = w(xi)?;
        let n = p.norm();
        if !(n > 0.0 && p.z > -w * n) {
            return None;
        }
        let den = p.z + xi * n;
        if den.is_nan() || den <= 0.0 {
            return None;
        }
        let inv = 1.0 / den;
        let (x, y) = (p.x * inv, p.y * inv);
        let q = Vector3::new(x, y, 1.0);
        let Some(jac) = jac else {
            return RADTAN.project(&params[1..], &q, None);
        };
        let mut inner = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(8) };
        let px = RADTAN.project(&params[1..], &q, Some(&mut inner))?;
        // d pixel / d (x, y): the radtan model's point Jacobian at Z = 1 (its X and Y columns).
        let dxy =
            Matrix2::new(inner.d_point[(0, 0)], inner.d_point[(0, 1)], inner.d_point[(1, 0)], inner.d_point[(1, 1)]);
        // d den / dp = e_z + xi p / n; d x / dp = (e_x den - X d den) / den^2, likewise y.
        let dden = RowVector3::new(xi * p.x / n, xi * p.y / n, 1.0 + xi * p.z / n);
        let inv2 = inv * inv;
        let dx = (RowVector3::new(den, 0.0, 0.0) - dden * p.x) * inv2;
        let dy = (RowVector3::new(0.0, den, 0.0) - dden * p.y) * inv2;
        jac.d_point = dxy * Matrix2x3::from_rows(&[dx, dy]);
        // d (x, y) / d xi = -(X, Y) n / den^2.
        let dxi = dxy * Vector2::new(-p.x * n * inv2, -p.y * n * inv2);
        let dp = &mut jac.d_params;
        dp.as_mut_slice().fill(0.0);
        dp.set_column(XI, &dxi);
        for k in 0..8 {
            dp.set_column(1 + k, &inner.d_params.column(k));
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let xi = params[XI];
        let w = w(xi)?;
        // Undistorted point (x, y, 1), as pinhole-radtan4 unprojects it.
        let d = RADTAN.unproject(&params[1..], pixel)?.direction;
        let (x, y) = (d.x / d.z, d.y / d.z);
        let r2 = x * x + y * y;
        let disc = 1.0 + (1.0 - xi * xi) * r2;
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let lambda = (xi + disc.sqrt()) / (1.0 + r2);
        let dir = Vector3::new(lambda * x, lambda * y, lambda - xi);
        let n = dir.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        let dir = dir / n;
        (dir.z > -w).then(|| Ray::central(dir))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let xi = params[XI];
        let [x, y, z] = *p;
        let n = (x * x + y * y + z * z).sqrt();
        let den = z + xi * n;
        RADTAN.project_dual(&params[1..], &[x / den, y / den, Dual::c(1.0)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fisheye (xi > 1) and a wide-angle lens (xi < 1).
    const FISHEYE: [f64; 9] = [1.6, 754.0, 752.0, 400.0, 274.0, -0.05, 0.01, 0.0005, -0.0003];
    const WIDE: [f64; 9] = [0.9, 560.0, 561.0, 320.0, 240.0, -0.2, 0.05, 0.001, -0.001];

    fn at_angle(theta: f64) -> Vector3<f64> {
        Vector3::new(theta.sin(), 0.0, theta.cos())
    }

    #[test]
    fn domain_ends_where_the_unified_projection_stops_being_one_to_one() {
        // Without distortion the edge is at cos(theta) = -min(xi, 1 / xi).
        for xi in [0.0, 0.4, 1.0, 1.6, 3.0] {
            let p = [xi, 500.0, 500.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0];
            let edge = (-w(xi).unwrap()).acos();
            assert!(Mei.project(&p, &at_angle(edge - 1e-6), None).is_some(), "xi {xi}");
            // (For xi = 1 the edge is straight back.)
            let beyond = if xi == 1.0 { Vector3::new(0.0, 0.0, -1.0) } else { at_angle(edge + 1e-6) };
            assert!(Mei.project(&p, &beyond, None).is_none(), "xi {xi}");
            // Inside, the image radius grows with the angle.
            let mut last = f64::NEG_INFINITY;
            for i in 0..=100 {
                let u = Mei.project(&p, &at_angle((edge - 1e-6) * i as f64 / 100.0), None).unwrap().x;
                assert!(u > last, "xi {xi}: step {i}");
                last = u;
            }
        }
        // xi = 0 is the pinhole.
        let pinhole = [0.0, 300.0, 310.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0];
        let px = Mei.project(&pinhole, &Vector3::new(0.2, -0.1, 2.0), None).unwrap();
        assert!((px - Vector2::new(350.0, 224.5)).norm() < 1e-12, "{px}");
        assert!(Mei.project(&FISHEYE, &Vector3::zeros(), None).is_none());
        // The distortion's fold bounds the domain too: k1 = -0.5 folds at r2 = 2/3 (undistorted, xi = 0).
        let folded = [0.0, 300.0, 300.0, 320.0, 240.0, -0.5, 0.0, 0.0, 0.0];
        assert!(Mei.project(&folded, &Vector3::new(0.7, 0.0, 1.0), None).is_some());
        assert!(Mei.project(&folded, &Vector3::new(0.9, 0.0, 1.0), None).is_none());
    }

    #[test]
    fn unprojects_inside_the_image_of_the_domain() {
        // xi > 1: undistorted points beyond r2 = 1 / (xi^2 - 1) are images of no ray.
        let p = [1.6, 754.0, 752.0, 400.0, 274.0, 0.0, 0.0, 0.0, 0.0];
        let r_max = (1.0 / (p[0] * p[0] - 1.0f64)).sqrt();
        let inside = Vector2::new(p[3] + 0.999 * r_max * p[1], p[4]);
        let ray = Mei.unproject(&p, &inside).expect("inside unprojects");
        assert!((Mei.project(&p, &ray.direction, None).unwrap() - inside).norm() < 1e-6);
        assert!(Mei.unproject(&p, &Vector2::new(p[3], p[4] + 1.001 * r_max * p[2])).is_none());
        for lens in [FISHEYE, WIDE] {
            let axis = Mei.unproject(&lens, &Vector2::new(lens[3], lens[4])).unwrap();
            assert!((axis.direction - Vector3::z()).norm() < 1e-12 && axis.origin == Vector3::zeros());
            // A ray beyond 90 degrees comes back.
            let dir = at_angle(100f64.to_radians());
            let px = Mei.project(&lens, &dir, None).unwrap();
            assert!((Mei.unproject(&lens, &px).unwrap().direction - dir).norm() < 1e-9);
        }
    }

    #[test]
    fn negative_xi_is_refused() {
        let mut p = FISHEYE;
        assert_eq!(Mei::check(&p, (640, 480)), None);
        p[XI] = -0.1;
        assert_eq!(Mei::check(&p, (640, 480)), Some((XI, ">= 0")));
        assert!(Mei.project(&p, &Vector3::new(0.0, 0.0, 1.0), None).is_none());
        assert!(Mei.unproject(&p, &Vector2::new(400.0, 274.0)).is_none());
    }
}
