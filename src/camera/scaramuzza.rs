//! Scaramuzza's omnidirectional polynomial model, as OCamCalib (Scaramuzza, Martinelli, Siegwart 2006): a pixel's
//! ray is `(x, y, f(rho))` with `(x, y)` its offset from the distortion centre through an affine map and `f` a
//! polynomial in `rho = |(x, y)|` without a linear term.
//!
//! In rigcal's frame (x right, y down, z forward) and with the polynomial scaled by `a0` so that every parameter
//! is of order one:
//! ```text
//! s = rho / a0,  phi(s) = 1 + k2 s^2 + k3 s^3 + k4 s^4,  f(rho) = a0 phi(rho / a0)
//! unprojection:  y = (v - cy) / c,  x = u - cx - e y,  ray = (x, y, f(rho)) / |(x, y, f(rho))|
//! projection:    s solves  r phi(s) = Z s  (r = sqrt(X^2 + Y^2)),  (x, y) = a0 s (X, Y) / r
//!                u = cx + x + e y,  v = cy + c y               (A = [1 e; 0 c] on (x, y))
//! ```
//! Parameter order: `cx cy c e a0 k2 k3 k4`. In OCamCalib's terms `f(rho) = a0 + a2 rho^2 + a3 rho^3 + a4 rho^4`
//! with `a2 = k2 / a0`, `a3 = k3 / a0^2`, `a4 = k4 / a0^3`, its `ss = -[a0, 0, a2, a3, a4]` (OCamCalib's `a1 = 0`),
//! its centre `(xc, yc) = (row, column) = (cy, cx)`, its affine `c d e` = rigcal's `c`, `0`, `e`.
//!
//! OCamCalib's third affine parameter `d` is not a parameter here: OCamCalib's map `[c d; e 1]` (three numbers)
//! and a rotation of the camera frame about the optical axis (the polynomial is symmetric about it) can trade
//! against each other exactly, a one-parameter family of equal fits that a calibration cannot resolve (rigcal's
//! solver reports `d e` undetermined). rigcal keeps the triangular part (an RQ decomposition, like a pinhole's
//! `fx fy skew`); a file with `d != 0` is read as that triangular map with the frame rotated by `atan2(d, c)`
//! about the axis (reported, [`OcamCalibFile::axis_rotation`]), and rigcal writes `d = 0`.
//!
//! Axis conventions: OCamCalib's camera frame has its first axis along the image rows (down), its second along the
//! columns (right) and its third, their cross product, pointing backwards (its `ss0` is negative: the scene is at
//! negative third coordinate); its affine map is `(row - xc, col - yc) = [c d; e 1] (x_o, y_o)`. rigcal's ray is
//! `(x, y, z) = (y_o, x_o, -z_o)` (a rotation: two axes swapped and one negated), which gives the formulas above.
//! OCamCalib's `world2cam` takes `theta = atan(z_o / |(x_o, y_o)|)`, the angle from the axis minus 90 degrees.
//!
//! Valid domain: `a0 > 0`, `c > 0`, and `s` below the first positive root `s_max` of
//! `phi(s) - s phi'(s) = 1 - k2 s^2 - 2 k3 s^3 - 3 k4 s^4`, where the angle from the axis `atan2(s, phi(s))`
//! stops growing with `s` (without a root the angle grows to 180 degrees, or to 90 for a constant `phi`). Rays at
//! a larger angle, and pixels beyond `rho = a0 s_max`, are invalid. The check hook refuses a polynomial that folds
//! before the image's farthest corner, naming its highest non-zero coefficient.
//!
//! Projection: OCamCalib projects with a second polynomial, the inverse `rho(theta)` fitted to the first. Here the
//! projection solves `r phi(s) = Z s` exactly instead (Newton's method on `atan2(s, phi(s)) = theta`, nearly linear
//! in `s`, safeguarded by bisection in the bracket `[0, s_max]`: 2 to 4 steps from the equidistant seed `s = theta`
//! to 4 ulps, at most 5 in the tests), because a fitted inverse is only as good as its tolerance (0.01 px) while
//! the model laws and the solver need projection and unprojection to agree to 1e-8 px and Jacobians consistent with
//! the projection; the Jacobians follow from the implicit function theorem. The inverse polynomial is still fitted,
//! automatically and to a stated tolerance ([`inverse_polynomial`]), for OCamCalib's `calib_results.txt`
//! (`crate::formats::ocamcalib`).
//!
//! Near the axis the model is the pinhole `fx = a0`, `fy = c a0`, skew `e a0`, `cx`, `cy`. It starts from a
//! pinhole with `a0 = fx`, `c = fy / fx`, `e = skew / fx`, `k2 = -1/4`, `k3 = k4 = 0`: the stereographic projection
//! `rho = 2 a0 tan(theta / 2)` (`f = a0 - rho^2 / (4 a0)`), which images every direction but straight back, so a
//! fisheye's widest corners project from the start.
//! Reference: D. Scaramuzza, A. Martinelli, R. Siegwart, "A Toolbox for Easily Calibrating Omnidirectional
//! Cameras", IROS 2006; OCamCalib's C functions `cam2world` / `world2cam` and its `calib_results.txt`.

use std::cell::Cell;
use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{DMatrix, DVector, Matrix2, Matrix2x3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::{Camera, CameraModel, PinholeStart, ProjectJacobians, Ray};
use crate::error::{Error, Result};

/// Scaramuzza's polynomial model (OCamCalib).
#[derive(Debug)]
pub struct Scaramuzza;

/// Parameter indices (registry order `cx cy c e a0 k2 k3 k4`; the file formats use them too).
pub(crate) const CX: usize = 0;
/// Index of `cy`.
pub(crate) const CY: usize = 1;
/// Index of the affine `c`.
pub(crate) const C: usize = 2;
/// Index of the affine `e`.
pub(crate) const E: usize = 3;
/// Index of `a0`.
pub(crate) const A0: usize = 4;
/// Index of `k2`; `k3` and `k4` follow.
pub(crate) const K2: usize = 5;

/// `phi(s)` and `phi'(s)`.
fn phi(k: [f64; 3], s: f64) -> (f64, f64) {
    let s2 = s * s;
    (1.0 + k[0] * s2 + k[1] * s2 * s + k[2] * s2 * s2, 2.0 * k[0] * s + 3.0 * k[1] * s2 + 4.0 * k[2] * s2 * s)
}

fn ks(p: &[f64]) -> [f64; 3] {
    [p[K2], p[K2 + 1], p[K2 + 2]]
}

/// The polynomial's one-to-one range: `s_max` (infinite without a fold) and the largest angle from the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Domain {
    s_max: f64,
    theta_max: f64,
}

/// `g(s) = phi(s) - s phi'(s)`, positive where the angle grows with `s`.
fn g(k: [f64; 3], s: f64) -> f64 {
    let s2 = s * s;
    1.0 - k[0] * s2 - 2.0 * k[1] * s2 * s - 3.0 * k[2] * s2 * s2
}

fn compute_domain(k: [f64; 3]) -> Domain {
    // Coefficients of g: 1, 0, -k2, -2 k3, -3 k4. Fujiwara's bound on the modulus of its roots.
    let c = [1.0, 0.0, -k[0], -2.0 * k[1], -3.0 * k[2]];
    let Some(n) = (1..5).rev().find(|&i| c[i] != 0.0) else {
        return Domain { s_max: f64::INFINITY, theta_max: FRAC_PI_2 };
    };
    let mut bound = 0.0f64;
    for i in 1..=n {
        let ratio = (c[n - i] / c[n]).abs() / if i == n { 2.0 } else { 1.0 };
        bound = bound.max(ratio.powf(1.0 / i as f64));
    }
    let bound = 2.0 * bound;
    // The first sign change of g on (0, bound], refined by bisection.
    let steps = 400;
    let mut lo = 0.0;
    for i in 1..=steps {
        let hi = bound * i as f64 / steps as f64;
        if g(k, hi) <= 0.0 {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if g(k, m) > 0.0 {
                    a = m
                } else {
                    b = m
                }
            }
            let (f, _) = phi(k, a);
            return Domain { s_max: a, theta_max: a.atan2(f) };
        }
        lo = hi;
    }
    // No root: g > 0 for every s > 0, so the leading coefficient of phi is negative (phi -> -infinity).
    Domain { s_max: f64::INFINITY, theta_max: PI }
}

thread_local! {
    /// The domain of the last polynomial asked for on this thread (the solver asks for the same one many times).
    static LAST: Cell<Option<([u64; 3], Domain)>> = const { Cell::new(None) };
}

fn domain(k: [f64; 3]) -> Domain {
    let key = k.map(f64::to_bits);
    if let Some((last, d)) = LAST.get() {
        if last == key {
            return d;
        }
    }
    let d = compute_domain(k);
    LAST.set(Some((key, d)));
    d
}

/// The parameters are in range: `c > 0`, `a0 > 0`, finite.
fn affine_ok(p: &[f64]) -> bool {
    p[C] > 0.0 && p[A0] > 0.0 && p[..K2 + 3].iter().all(|v| v.is_finite())
}

/// The scaled radius `s` of the ray at angle `theta` from the axis (`sin`, `cos` given), `None` beyond the domain.
fn solve_s(k: [f64; 3], dom: Domain, sin_t: f64, cos_t: f64) -> Option<f64> {
    solve_s_steps(k, dom, sin_t, cos_t).1
}

/// [`solve_s`] and the number of Newton (or bisection) steps it took.
fn solve_s_steps(k: [f64; 3], dom: Domain, sin_t: f64, cos_t: f64) -> (usize, Option<f64>) {
    let mut it = 0;
    let theta = sin_t.atan2(cos_t);
    if theta.is_nan() || theta >= dom.theta_max {
        return (it, None);
    }
    // h(s) = theta - atan2(s, phi(s)): positive below the root, negative above it (within the domain), and
    // nearly linear in s for lenses near the equidistant one.
    let h = |s: f64| {
        let (f, df) = phi(k, s);
        (theta - s.atan2(f), -(f - s * df) / (s * s + f * f))
    };
    let mut hi = dom.s_max;
    if hi.is_infinite() {
        hi = 1.0;
        while h(hi).0 > 0.0 {
            hi *= 2.0;
            if hi > 1e12 {
                return (it, None);
            }
        }
    }
    let mut lo = 0.0;
    let mut s = theta.clamp(lo, hi);
    for _ in 0..200 {
        it += 1;
        let (v, dv) = h(s);
        if v == 0.0 {
            return (it, Some(s));
        }
        if v > 0.0 {
            lo = s
        } else {
            hi = s
        }
        let newton = s - v / dv;
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - s).abs() <= 4.0 * f64::EPSILON * s.abs().max(1e-300) || next == lo || next == hi {
            return (it, Some(next));
        }
        s = next;
    }
    (it, Some(s))
}

impl Scaramuzza {
    /// The start from a pinhole (registry row): `a0 = fx`, `c = fy / fx`, `e = skew / fx`, the
    /// stereographic `k2 = -1/4`, `k3 = k4 = 0`.
    pub fn start(s: &PinholeStart) -> Option<Vec<f64>> {
        (s.fx > 0.0 && s.fy > 0.0).then(|| vec![s.cx, s.cy, s.fy / s.fx, s.skew / s.fx, s.fx, -0.25, 0.0, 0.0])
    }

    /// The pinhole near the axis (registry row): `fx = a0`, `fy = c a0`, `skew = e a0`, the centre.
    pub fn pinhole(p: &[f64]) -> PinholeStart {
        PinholeStart { fx: p[A0], fy: p[C] * p[A0], cx: p[CX], cy: p[CY], skew: p[E] * p[A0] }
    }

    /// The parameter check (registry row): `a0 > 0`, `c > 0`, and a polynomial whose angle grows with the radius
    /// out to the image's farthest corner (the outer corners `(-0.5, -0.5)` to `(W - 0.5, H - 0.5)` of the image
    /// `(W, H)`; named by its highest non-zero coefficient).
    pub fn check(p: &[f64], (w, h): (u32, u32)) -> Option<(usize, &'static str)> {
        if p[A0].is_nan() || p[A0] <= 0.0 {
            return Some((A0, "> 0"));
        }
        if p[C].is_nan() || p[C] <= 0.0 {
            return Some((C, "> 0"));
        }
        let (x1, y1) = (w as f64 - 0.5, h as f64 - 0.5);
        let mut s_corner = 0.0f64;
        for (x, y) in [(-0.5, -0.5), (x1, -0.5), (-0.5, y1), (x1, y1)] {
            s_corner = s_corner.max(offset(p, &Vector2::new(x, y))?.norm() / p[A0]);
        }
        if domain(ks(p)).s_max <= s_corner {
            let last = (K2..K2 + 3).rev().find(|&i| p[i] != 0.0).unwrap_or(K2);
            return Some((last, "(the polynomial must stay monotonic out to the farthest image corner)"));
        }
        None
    }

    /// The angle from the axis of the widest ray the polynomial images (radians; `pi` when it images every
    /// direction but straight back).
    pub fn max_angle(params: &[f64]) -> f64 {
        domain(ks(params)).theta_max
    }
}

/// `(x, y) = A^-1 (u - cx, v - cy)`; `None` for a singular affine map.
fn offset(p: &[f64], pixel: &Vector2<f64>) -> Option<Vector2<f64>> {
    if p[C].is_nan() || p[C] <= 0.0 {
        return None;
    }
    let y = (pixel.y - p[CY]) / p[C];
    Some(Vector2::new(pixel.x - p[CX] - p[E] * y, y))
}

impl CameraModel for Scaramuzza {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        if !affine_ok(params) {
            return None;
        }
        let (c, e, a0) = (params[C], params[E], params[A0]);
        let k = ks(params);
        let dom = domain(k);
        let (x, y, z) = (p.x, p.y, p.z);
        let r = (x * x + y * y).sqrt();
        let n = (r * r + z * z).sqrt();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        let s = solve_s(k, dom, r / n, z / n)?;
        let a = Matrix2::new(1.0, e, 0.0, c);
        if r == 0.0 {
            // On the axis (Z > 0): the centre; near it x = a0 X / Z, y = a0 Y / Z.
            if let Some(jac) = jac {
                let dxy = Matrix2x3::new(a0 / z, 0.0, 0.0, 0.0, a0 / z, 0.0);
                jac.d_point = a * dxy;
                jac.d_params.as_mut_slice().fill(0.0);
                jac.d_params[(0, CX)] = 1.0;
                jac.d_params[(1, CY)] = 1.0;
            }
            return Some(Vector2::new(params[CX], params[CY]));
        }
        let (ux, uy) = (x / r, y / r);
        let (ox, oy) = (a0 * s * ux, a0 * s * uy);
        let px = Vector2::new(params[CX] + ox + e * oy, params[CY] + c * oy);
        if let Some(jac) = jac {
            // F(s) = r phi(s) - Z s = 0: ds = -(dF) / F_s.
            let (f, df) = phi(k, s);
            let fs = r * df - z;
            let ds_dp = [-(f * ux) / fs, -(f * uy) / fs, s / fs];
            let r3 = r * r * r;
            // d (x, y) / d (X, Y, Z).
            let dxy = Matrix2x3::new(
                a0 * (ds_dp[0] * ux + s * y * y / r3),
                a0 * (ds_dp[1] * ux - s * x * y / r3),
                a0 * ds_dp[2] * ux,
                a0 * (ds_dp[0] * uy - s * x * y / r3),
                a0 * (ds_dp[1] * uy + s * x * x / r3),
                a0 * ds_dp[2] * uy,
            );
            jac.d_point = a * dxy;
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, CX)] = 1.0;
            dp[(1, CY)] = 1.0;
            dp[(1, C)] = oy;
            dp[(0, E)] = oy;
            dp[(0, A0)] = (ox + e * oy) / a0;
            dp[(1, A0)] = c * oy / a0;
            let mut sj = s * s;
            for j in 0..3 {
                let ds = -r * sj / fs;
                let o = a * Vector2::new(a0 * ds * ux, a0 * ds * uy);
                dp.set_column(K2 + j, &o);
                sj *= s;
            }
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        if !affine_ok(params) {
            return None;
        }
        let k = ks(params);
        let o = offset(params, pixel)?;
        let s = o.norm() / params[A0];
        if s.is_nan() || s >= domain(k).s_max {
            return None;
        }
        let (f, _) = phi(k, s);
        let dir = Vector3::new(o.x / params[A0], o.y / params[A0], f);
        let n = dir.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        Some(Ray::central(dir / n))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        let re = values(params);
        let pr = Vector3::new(p[0].re, p[1].re, p[2].re);
        self.project(&re, &pr, None)?;
        let r_re = (pr.x * pr.x + pr.y * pr.y).sqrt();
        if r_re == 0.0 {
            return None;
        }
        let n = pr.norm();
        let k = ks(&re);
        let s0 = solve_s(k, domain(k), r_re / n, pr.z / n)?;
        let [x, y, z] = *p;
        let r = (x * x + y * y).sqrt();
        // One Newton step from the exact root over dual numbers carries the exact derivative of s.
        let sd = Dual::c(s0);
        let s2 = sd * sd;
        let phi_d = 1.0 + params[K2] * s2 + params[K2 + 1] * s2 * sd + params[K2 + 2] * s2 * s2;
        let big_f = r * phi_d - z * sd;
        let (_, df) = phi(k, s0);
        let fs = r_re * df - pr.z;
        let s = sd - big_f * (1.0 / fs);
        let a0 = params[A0];
        let ox = a0 * s * x / r;
        let oy = a0 * s * y / r;
        Some([params[CX] + ox + params[E] * oy, params[CY] + params[C] * oy])
    }
}

/// OCamCalib's inverse polynomial `invpol` of a camera: `rho = sum invpol[i] t^i` with `t` OCamCalib's angle
/// (the angle from the axis minus 90 degrees), fitted by least squares over the angles the image sees, its degree
/// raised until the largest error over a dense check is below the tolerance.
#[derive(Clone, Debug, PartialEq)]
pub struct InversePolynomial {
    /// Coefficients, constant first.
    pub coeffs: Vec<f64>,
    /// Largest radius error over the check (pixels).
    pub max_error_px: f64,
    /// The largest angle from the axis fitted (radians).
    pub max_angle: f64,
}

/// Fits OCamCalib's inverse polynomial of a Scaramuzza camera to `tolerance_px` over the angles of its image (from
/// the axis to the widest image corner, or the polynomial's fold). Errors for another model or when no degree up
/// to 24 reaches the tolerance.
pub fn inverse_polynomial(cam: &Camera, tolerance_px: f64) -> Result<InversePolynomial> {
    let p = &cam.params;
    if cam.model.name() != "scaramuzza" {
        return Err(Error::InvalidArgument(format!("inverse polynomial of a {} camera (needs scaramuzza)", cam.model)));
    }
    let k = ks(p);
    let dom = domain(k);
    let (w, h) = (cam.width as f64 - 0.5, cam.height as f64 - 0.5);
    let mut s_img = 0.0f64;
    for corner in [(-0.5, -0.5), (w, -0.5), (-0.5, h), (w, h)] {
        let o = offset(p, &Vector2::new(corner.0, corner.1))
            .ok_or_else(|| Error::InvalidArgument("singular affine map".into()))?;
        s_img = s_img.max(o.norm() / p[A0]);
    }
    let s_top = s_img.min(dom.s_max * (1.0 - 1e-9));
    let theta_top = s_top.atan2(phi(k, s_top).0);
    // Samples (t, rho) uniform in the radius and in the angle.
    let m = 2000;
    let mut samples = Vec::with_capacity(2 * m + 2);
    for i in 0..=m {
        let s = s_top * i as f64 / m as f64;
        samples.push((s.atan2(phi(k, s).0) - FRAC_PI_2, p[A0] * s));
        let theta = theta_top * i as f64 / m as f64;
        let s = solve_s(k, dom, theta.sin(), theta.cos()).ok_or_else(|| {
            Error::InvalidArgument("inverse polynomial: an angle of the image does not project".into())
        })?;
        samples.push((theta - FRAC_PI_2, p[A0] * s));
    }
    for degree in 1..=24 {
        let a = DMatrix::from_fn(samples.len(), degree + 1, |i, j| samples[i].0.powi(j as i32));
        let b = DVector::from_iterator(samples.len(), samples.iter().map(|s| s.1));
        let Ok(sol) = a.clone().svd(true, true).solve(&b, 1e-15) else { continue };
        let max = (&a * &sol - &b).amax();
        if max <= tolerance_px {
            return Ok(InversePolynomial {
                coeffs: sol.iter().copied().collect(),
                max_error_px: max,
                max_angle: theta_top,
            });
        }
    }
    Err(Error::InvalidArgument(format!("inverse polynomial: no degree up to 24 fits to {tolerance_px} px")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fish_1 lens as py-OCamCalib fits it, in rigcal's parameters.
    const FISH: [f64; 8] = [543.99, 377.65, 1.0033, 0.00015, 337.72, -0.4133, 0.1574, -0.1159];

    fn at_angle(theta: f64) -> Vector3<f64> {
        Vector3::new(theta.sin(), 0.0, theta.cos())
    }

    #[test]
    fn projection_inverts_the_polynomial_to_the_last_bits() {
        for i in 1..200 {
            let theta = i as f64 / 200.0 * 1.7;
            let px = Scaramuzza.project(&FISH, &at_angle(theta), None).unwrap();
            let ray = Scaramuzza.unproject(&FISH, &px).unwrap();
            assert!((ray.direction - at_angle(theta)).norm() < 1e-13, "{theta}");
        }
        // Stereographic: rho = 2 a0 tan(theta / 2).
        let stereo = [320.0, 240.0, 1.0, 0.0, 300.0, -0.25, 0.0, 0.0];
        for theta in [0.1, 1.0, 2.0, 3.0] {
            let px = Scaramuzza.project(&stereo, &at_angle(theta), None).unwrap();
            assert!((px.x - 320.0 - 600.0 * (theta / 2.0).tan()).abs() < 1e-9 * px.x, "{theta}");
        }
        assert!(Scaramuzza.project(&stereo, &Vector3::new(0.0, 0.0, -1.0), None).is_none());
        assert!(Scaramuzza.project(&stereo, &Vector3::zeros(), None).is_none());
    }

    #[test]
    fn projection_takes_few_newton_steps() {
        for p in [FISH, [322.1, 238.4, 0.998, -0.0004, 250.0, -0.2, 0.02, -0.01]] {
            let (k, dom) = (ks(&p), domain(ks(&p)));
            let mut most = 0;
            for i in 1..2000 {
                let t = i as f64 / 2000.0 * dom.theta_max.min(1.7);
                let (n, s) = solve_s_steps(k, dom, t.sin(), t.cos());
                assert!(s.is_some());
                most = most.max(n);
            }
            assert!(most <= 5, "{most}");
        }
    }

    #[test]
    fn domain_ends_where_the_angle_stops_growing() {
        // phi = 1 + 0.5 s^2: g = 1 - 0.5 s^2 folds at s = sqrt(2), angle atan2(sqrt 2, 2).
        let p = [320.0, 240.0, 1.0, 0.0, 200.0, 0.5, 0.0, 0.0];
        let dom = compute_domain(ks(&p));
        assert!((dom.s_max - 2f64.sqrt()).abs() < 1e-12, "{dom:?}");
        assert!((dom.theta_max - 2f64.sqrt().atan2(2.0)).abs() < 1e-12);
        assert!(Scaramuzza.project(&p, &at_angle(dom.theta_max - 1e-6), None).is_some());
        assert!(Scaramuzza.project(&p, &at_angle(dom.theta_max + 1e-6), None).is_none());
        assert!(Scaramuzza.unproject(&p, &Vector2::new(320.0 + 200.0 * 1.414, 240.0)).is_some());
        assert!(Scaramuzza.unproject(&p, &Vector2::new(320.0 + 200.0 * 1.415, 240.0)).is_none());
        // Within the domain the radius grows with the angle.
        let mut last = -1.0;
        for i in 0..100 {
            let u = Scaramuzza.project(&p, &at_angle(dom.theta_max * i as f64 / 100.0), None).unwrap().x;
            assert!(u > last);
            last = u;
        }
        // A constant phi is the pinhole: up to 90 degrees.
        assert_eq!(compute_domain([0.0; 3]).theta_max, FRAC_PI_2);
        assert!(Scaramuzza.project(&[0.0, 0.0, 1.0, 0.0, 100.0, 0.0, 0.0, 0.0], &at_angle(1.6), None).is_none());
    }

    #[test]
    fn bad_parameters_are_refused_by_the_check() {
        assert_eq!(Scaramuzza::check(&FISH, (1032, 778)), None);
        let mut p = FISH;
        p[A0] = -1.0;
        assert_eq!(Scaramuzza::check(&p, (1032, 778)), Some((A0, "> 0")));
        assert!(Scaramuzza.project(&p, &Vector3::z(), None).is_none());
        let mut p = FISH;
        p[C] = 0.0;
        assert_eq!(Scaramuzza::check(&p, (1032, 778)).map(|c| c.0), Some(C));
        // Folding at 1.41 a0 = 283 px, before the corner at 680 px: named by k2.
        let folds = [543.99, 377.65, 1.0, 0.0, 200.0, 0.5, 0.0, 0.0];
        assert_eq!(Scaramuzza::check(&folds, (1032, 778)).map(|c| c.0), Some(K2));
        // Every image corner counts: a centre near the top-left corner puts the far one at the bottom right. Here
        // the polynomial folds at 1.41 a0 = 283 px, beyond every corner of a 200x200 image (141 px) but before the
        // far corner of a 1032x778 one (1150 px), while the top-left corner is as near in both.
        let off_centre = [100.0, 100.0, 1.0, 0.0, 200.0, 0.5, 0.0, 0.0];
        assert_eq!(Scaramuzza::check(&off_centre, (200, 200)), None);
        assert_eq!(Scaramuzza::check(&off_centre, (1032, 778)).map(|c| c.0), Some(K2));
        let mut p = FISH;
        p[K2 + 2] = 0.3;
        assert_eq!(Scaramuzza::check(&p, (1032, 778)).map(|c| c.0), Some(K2 + 2));
    }

    #[test]
    fn the_inverse_polynomial_meets_its_tolerance() {
        let cam = Camera::new(crate::camera::ModelKind::Scaramuzza, FISH.to_vec(), 1032, 778).unwrap();
        for tol in [0.1, 0.01, 0.001] {
            let inv = inverse_polynomial(&cam, tol).unwrap();
            assert!(inv.max_error_px <= tol);
            // Checked independently, as OCamCalib's world2cam uses it, on angles between the fitted samples.
            for i in 0..1000 {
                let theta = (i as f64 + 0.37) / 1000.0 * inv.max_angle;
                let t = theta - FRAC_PI_2;
                let rho: f64 = inv.coeffs.iter().rev().fold(0.0, |acc, c| acc * t + c);
                let px = Scaramuzza.project(
                    &[0.0, 0.0, 1.0, 0.0, FISH[A0], FISH[5], FISH[6], FISH[7]],
                    &at_angle(theta),
                    None,
                );
                assert!((rho - px.unwrap().x).abs() < 1.5 * tol, "{tol}: {theta}");
            }
            eprintln!("tolerance {tol}: degree {}, max error {:.2e}", inv.coeffs.len() - 1, inv.max_error_px);
        }
    }
}
