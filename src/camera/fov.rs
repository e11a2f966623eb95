//! FOV camera model (Devernay and Faugeras 2001, "Straight lines have to be straight"), as Kalibr's `fov`: a
//! pinhole whose radius is compressed by one parameter, the field of view `omega` of an ideal fisheye.
//!
//! ```text
//! x = X / Z,  y = Y / Z,  r_u = sqrt(x^2 + y^2)
//! r_d = atan(2 r_u tan(omega / 2)) / omega
//! (x_d, y_d) = (r_d / r_u) (x, y)          (the factor is 2 tan(omega / 2) / omega at r_u = 0)
//! u = fx x_d + cx,  v = fy y_d + cy
//! ```
//! Parameter order: `fx fy cx cy omega` (omega in radians, in `(0, pi)`).
//!
//! Valid domain: `Z > 0` only. The model is a function of `X / Z`: rays at or beyond 90 degrees from the optical
//! axis are not imaged (a fisheye that sees past 90 degrees cannot be described by it) and `project` returns
//! `None` for them; so it does for `omega` outside `(0, pi)`. The radius `r_d` grows monotonically towards
//! `pi / (2 omega)` as the ray approaches 90 degrees, so the projection is one-to-one over its domain.
//!
//! Unprojection in closed form, valid while `r_d omega < pi / 2` (beyond, no ray in front of the camera):
//! ```text
//! r_u = tan(r_d omega) / (2 tan(omega / 2)),  ray = normalise((r_u / r_d) x_d, (r_u / r_d) y_d, 1)
//! ```
//! Limits: at `r_u -> 0` the factor `r_d / r_u` is evaluated by its series in `a = 2 r_u tan(omega / 2)` (no
//! 0 / 0); as `omega -> 0` the model tends to the pinhole (`2 tan(omega / 2) / omega -> 1`, evaluated by its series
//! for small `omega`, where the derivative in `omega` would otherwise cancel).
//!
//! Near the optical axis the model is the pinhole with focal lengths `fx s`, `fy s`, `s = 2 tan(omega / 2) / omega`.
//! Start (registry hook): `omega = 0.5` (about 29 degrees: the derivative in `omega` vanishes at `omega = 0`, where
//! the model is even in `omega`, so a start there would not move) with `fx`, `fy` scaled by `1 / s` so the model's
//! pinhole near the axis is the start's pinhole.
//! Reference: F. Devernay, O. Faugeras, "Straight lines have to be straight", Machine Vision and Applications 13,
//! 2001, eq. (13)-(14).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix2x3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::{CameraModel, PinholeStart, ProjectJacobians, Ray};

/// The FOV model.
#[derive(Debug)]
pub struct Fov;

/// Index of `omega` in the parameter vector.
const OMEGA: usize = 4;
/// The start's `omega` (radians).
pub const START_OMEGA: f64 = 0.5;
/// Below this `a = 2 r_u tan(omega / 2)` the factor `atan(a) / a` and its derivative are taken from their series.
const SMALL_A: f64 = 1e-2;
/// Below this `omega` the scale `2 tan(omega / 2) / omega` and its derivative are taken from their series.
const SMALL_OMEGA: f64 = 1e-2;

/// `s = 2 tan(omega / 2) / omega = tan(z) / z` with `z = omega / 2`, and `ds / d omega`.
fn scale(omega: f64) -> (f64, f64) {
    if omega.abs() < SMALL_OMEGA {
        // tan z / z = 1 + z^2/3 + 2 z^4/15 + 17 z^6/315 + 62 z^8/2835 + ...
        let z = 0.5 * omega;
        let z2 = z * z;
        let s = 1.0 + z2 * (1.0 / 3.0 + z2 * (2.0 / 15.0 + z2 * (17.0 / 315.0 + z2 * 62.0 / 2835.0)));
        // d/d omega = 1/2 d/dz.
        let ds = 0.5 * z * (2.0 / 3.0 + z2 * (8.0 / 15.0 + z2 * (102.0 / 315.0 + z2 * 496.0 / 2835.0)));
        (s, ds)
    } else {
        let t = (0.5 * omega).tan();
        (2.0 * t / omega, ((1.0 + t * t) * omega - 2.0 * t) / (omega * omega))
    }
}

/// `h(a) = atan(a) / a` and `q(a) = h'(a) / a`, both finite at `a = 0` (`1` and `-2/3`).
fn atan_ratio(a: f64) -> (f64, f64) {
    let a2 = a * a;
    if a.abs() < SMALL_A {
        // h = 1 - a^2/3 + a^4/5 - a^6/7 + a^8/9; h' / a = -2/3 + 4 a^2/5 - 6 a^4/7 + 8 a^6/9.
        let h = 1.0 + a2 * (-1.0 / 3.0 + a2 * (1.0 / 5.0 + a2 * (-1.0 / 7.0 + a2 / 9.0)));
        let q = -2.0 / 3.0 + a2 * (4.0 / 5.0 + a2 * (-6.0 / 7.0 + a2 * 8.0 / 9.0));
        (h, q)
    } else {
        let h = a.atan() / a;
        (h, (1.0 / (1.0 + a2) - h) / a2)
    }
}

/// `tan` over dual numbers.
fn dual_tan(d: Dual) -> Dual {
    let t = d.re.tan();
    Dual { re: t, eps: d.eps * (1.0 + t * t) }
}

impl Fov {
    /// The start from a pinhole (registry row): `omega = START_OMEGA`, focal lengths divided by
    /// `2 tan(omega / 2) / omega` so the pinhole near the axis is the start's. The skew is dropped.
    pub fn start(s: &PinholeStart) -> Option<Vec<f64>> {
        let (k, _) = scale(START_OMEGA);
        Some(vec![s.fx / k, s.fy / k, s.cx, s.cy, START_OMEGA])
    }

    /// The pinhole near the optical axis (registry row): `fx s`, `fy s`, `cx`, `cy`, `s = 2 tan(omega/2) / omega`.
    pub fn pinhole(p: &[f64]) -> PinholeStart {
        let (s, _) = scale(p[OMEGA]);
        PinholeStart { fx: p[0] * s, fy: p[1] * s, cx: p[2], cy: p[3], skew: 0.0 }
    }

    /// The registry's parameter check (run by `Camera::new`, so by every file read): `omega` must lie in
    /// `(0, pi)`; the error names it and its range.
    pub fn check(p: &[f64], _image: (u32, u32)) -> Option<(usize, &'static str)> {
        let omega = p[OMEGA];
        (!(omega > 0.0 && omega < PI)).then_some((OMEGA, "(0, pi)"))
    }
}

impl CameraModel for Fov {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy, omega) = (params[0], params[1], params[2], params[3], params[OMEGA]);
        // Rays at or past 90 degrees, and omega out of range (NaN included), are outside the domain.
        if !(p.z > 0.0 && omega > 0.0 && omega < PI) {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        let r = (x * x + y * y).sqrt();
        let (s, ds) = scale(omega);
        let c = s * omega; // 2 tan(omega / 2)
        let a = c * r;
        let (h, q) = atan_ratio(a);
        let g = s * h; // r_d / r_u
        if !g.is_finite() || !r.is_finite() {
            return None;
        }
        let px = Vector2::new(fx * g * x + cx, fy * g * y + cy);
        if let Some(jac) = jac {
            // dg/dx = s c^2 q x (q = h'(a) / a), likewise y.
            let k = s * c * c * q;
            let (gx, gy) = (k * x, k * y);
            // d(x_d, y_d) / d(x, y).
            let (dxx, dxy) = (g + x * gx, x * gy);
            let (dyx, dyy) = (y * gx, g + y * gy);
            let iz = 1.0 / p.z;
            let du = [fx * dxx * iz, fx * dxy * iz, -fx * (dxx * x + dxy * y) * iz];
            let dv = [fy * dyx * iz, fy * dyy * iz, -fy * (dyx * x + dyy * y) * iz];
            jac.d_point = Matrix2x3::new(du[0], du[1], du[2], dv[0], dv[1], dv[2]);
            // dg/d omega = ds h + s h'(a) r dc/d omega, dc/d omega = 1 + t^2 = 1 + c^2 / 4; h'(a) r = q a r = q c r^2.
            let dg = ds * h + s * q * c * r * r * (1.0 + 0.25 * c * c);
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, 0)] = g * x;
            dp[(1, 1)] = g * y;
            dp[(0, 2)] = 1.0;
            dp[(1, 3)] = 1.0;
            dp[(0, OMEGA)] = fx * x * dg;
            dp[(1, OMEGA)] = fy * y * dg;
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy, omega) = (params[0], params[1], params[2], params[3], params[OMEGA]);
        if fx == 0.0 || fy == 0.0 || !(omega > 0.0 && omega < PI) {
            return None;
        }
        let (xd, yd) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        let rd = (xd * xd + yd * yd).sqrt();
        let w = rd * omega;
        // Beyond r_d omega = pi / 2 no ray in front of the camera projects (NaN fails too).
        if w.is_nan() || w >= FRAC_PI_2 {
            return None;
        }
        // r_u / r_d = tan(w) / (2 tan(omega / 2) r_d) = (tan(w) / w) / s, with tan(w) / w -> 1 at w -> 0.
        let (s, _) = scale(omega);
        let tw = if w < 1e-8 { 1.0 } else { w.tan() / w };
        let f = tw / s;
        let dir = Vector3::new(f * xd, f * yd, 1.0);
        let n = dir.norm();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        Some(Ray::central(dir / n))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let (fx, fy, cx, cy, omega) = (params[0], params[1], params[2], params[3], params[OMEGA]);
        let [x3, y3, z3] = *p;
        let (x, y) = (x3 / z3, y3 / z3);
        let r2 = x * x + y * y;
        let c = 2.0 * dual_tan(omega * 0.5);
        let a2 = c * c * r2;
        // atan(a) / a: its series near a = 0 (where sqrt has no derivative), else the function.
        let h = if a2.re.sqrt() < SMALL_A {
            1.0 + a2 * (Dual::c(-1.0 / 3.0) + a2 * (Dual::c(1.0 / 5.0) + a2 * (Dual::c(-1.0 / 7.0) + a2 * (1.0 / 9.0))))
        } else {
            let a = a2.sqrt();
            a.atan2(Dual::c(1.0)) / a
        };
        let g = c / omega * h;
        Some([fx * g * x + cx, fy * g * y + cy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LENS: [f64; 5] = [262.3, 261.8, 322.1, 238.4, 0.92];

    #[test]
    fn rays_at_or_past_ninety_degrees_are_not_imaged() {
        let at = |deg: f64| {
            let t = deg.to_radians();
            Vector3::new(t.sin(), 0.0, t.cos())
        };
        assert!(Fov.project(&LENS, &at(89.9), None).is_some());
        assert!(Fov.project(&LENS, &Vector3::new(1.0, 0.0, 0.0), None).is_none());
        assert!(Fov.project(&LENS, &at(120.0), None).is_none());
        assert!(Fov.project(&LENS, &Vector3::zeros(), None).is_none());
        // The image of the domain: r_d < pi / (2 omega); beyond, nothing unprojects.
        let edge = FRAC_PI_2 / LENS[OMEGA];
        assert!(Fov.unproject(&LENS, &Vector2::new(LENS[2] + 0.999 * edge * LENS[0], LENS[3])).is_some());
        assert!(Fov.unproject(&LENS, &Vector2::new(LENS[2] + 1.001 * edge * LENS[0], LENS[3])).is_none());
    }

    #[test]
    fn follows_the_papers_formula_and_its_limits() {
        // Off axis: r_d = atan(2 r tan(omega / 2)) / omega along x.
        let px = Fov.project(&LENS, &Vector3::new(0.6, 0.0, 1.0), None).unwrap();
        let rd = (2.0 * 0.6 * (LENS[OMEGA] / 2.0).tan()).atan() / LENS[OMEGA];
        assert!((px.x - (LENS[2] + LENS[0] * rd)).abs() < 1e-12 && (px.y - LENS[3]).abs() < 1e-12, "{px}");
        // On the axis: the principal point, no NaN, and the Jacobian's scale 2 tan(omega/2) / omega.
        let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: nalgebra::Matrix2xX::zeros(5) };
        let c = Fov.project(&LENS, &Vector3::new(0.0, 0.0, 2.0), Some(&mut jac)).unwrap();
        assert!((c - Vector2::new(LENS[2], LENS[3])).norm() < 1e-12);
        let s = 2.0 * (LENS[OMEGA] / 2.0).tan() / LENS[OMEGA];
        assert!((jac.d_point[(0, 0)] - LENS[0] * s / 2.0).abs() < 1e-9, "{}", jac.d_point);
        assert!(jac.d_point.iter().chain(jac.d_params.iter()).all(|v| v.is_finite()));
        // omega -> 0: the pinhole, to the order omega^2.
        let pinhole_like = [500.0, 500.0, 320.0, 240.0, 1e-7];
        let q = Fov.project(&pinhole_like, &Vector3::new(0.3, -0.2, 1.5), None).unwrap();
        assert!((q - Vector2::new(320.0 + 100.0, 240.0 - 500.0 * 0.2 / 1.5)).norm() < 1e-9, "{q}");
        // The series and the closed forms agree where they meet.
        for w in [SMALL_OMEGA * 0.999, SMALL_OMEGA * 1.001] {
            let (s, ds) = scale(w);
            let t = (0.5 * w).tan();
            let closed = ((1.0 + t * t) * w - 2.0 * t) / (w * w);
            assert!((s - 2.0 * t / w).abs() < 1e-15 && (ds - closed).abs() < 1e-12 * ds, "{w}: {s} {ds} {closed}");
        }
        for a in [SMALL_A * 0.999, SMALL_A * 1.001] {
            let (h, q) = atan_ratio(a);
            let closed = (1.0 / (1.0 + a * a) - a.atan() / a) / (a * a);
            assert!((h - a.atan() / a).abs() < 1e-15 && (q - closed).abs() < 1e-11, "{a}: {h} {q} {closed}");
        }
        // Out-of-range omega: nothing projects, the check names omega.
        for w in [0.0, -0.3, PI, f64::NAN] {
            let bad = [500.0, 500.0, 320.0, 240.0, w];
            assert!(Fov.project(&bad, &Vector3::new(0.1, 0.0, 1.0), None).is_none());
            assert!(Fov.unproject(&bad, &Vector2::new(300.0, 200.0)).is_none());
            assert_eq!(Fov::check(&bad, (640, 480)), Some((OMEGA, "(0, pi)")));
            let e =
                crate::camera::Camera::new(crate::camera::ModelKind::from_name("fov").unwrap(), bad.to_vec(), 640, 480)
                    .unwrap_err()
                    .to_string();
            assert!(e.contains("omega"), "{e}");
        }
        assert_eq!(Fov::check(&LENS, (640, 480)), None);
    }
}
