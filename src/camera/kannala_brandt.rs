//! Kannala-Brandt fisheye model (OpenCV `cv::fisheye`, Kalibr `equidistant`).
//!
//! ```text
//! r = sqrt(X^2 + Y^2),  theta = atan2(r, Z)            (angle from the optical axis, may exceed 90 degrees)
//! theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
//! x = theta_d X / r,  y = theta_d Y / r
//! u = fx x + cx,  v = fy y + cy
//! ```
//! Parameter order: `fx fy cx cy k1 k2 k3 k4` (OpenCV's `K` and `D`; OpenCV's skew `alpha` is taken as zero).
//!
//! Valid domain: `theta < pi` and below the first angle where `d theta_d / d theta` stops being positive (beyond
//! it the model folds back and is not one-to-one).
//! Reference: J. Kannala and S. Brandt, "A generic camera model and calibration method for conventional,
//! wide-angle, and fish-eye lenses", IEEE TPAMI 28(8), 2006.

use nalgebra::{Matrix2x3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::fast::{ray_f32, FastProjection};
use super::{CameraModel, ProjectJacobians, Ray};

/// The Kannala-Brandt model with four coefficients.
#[derive(Debug)]
pub struct KannalaBrandt;

/// Below this radius (relative to |Z|) a point is treated as on the optical axis.
const AXIS_EPS: f64 = 1e-12;
const SOLVE_TOL: f64 = 1e-14;
const SOLVE_MAX_ITER: usize = 30;
/// Angles checked for monotonicity between the axis and a point's angle.
const DOMAIN_STEPS: usize = 8;

/// theta_d and its derivative d theta_d / d theta.
fn distort(k: &[f64], theta: f64) -> (f64, f64) {
    let t2 = theta * theta;
    let poly = 1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])));
    let dpoly = 1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
    (theta * poly, dpoly)
}

/// Whether theta_d grows with theta on [0, theta] and theta < pi.
fn in_domain(k: &[f64], theta: f64) -> bool {
    if !(0.0..std::f64::consts::PI).contains(&theta) {
        return false;
    }
    (1..=DOMAIN_STEPS).all(|s| distort(k, theta * s as f64 / DOMAIN_STEPS as f64).1 > 0.0)
}

impl CameraModel for KannalaBrandt {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        let k = &params[4..8];
        let r2 = p.x * p.x + p.y * p.y;
        let r = r2.sqrt();
        let norm2 = r2 + p.z * p.z;
        if norm2 == 0.0 {
            return None;
        }
        let theta = r.atan2(p.z);
        if !in_domain(k, theta) {
            return None;
        }
        let (theta_d, dtheta_d) = distort(k, theta);
        let on_axis = r <= AXIS_EPS * p.z.abs().max(1e-300);
        if on_axis && p.z <= 0.0 {
            return None;
        }
        // s = theta_d / r, with its limit 1 / Z on the axis.
        let s = if on_axis { 1.0 / p.z } else { theta_d / r };
        let (x, y) = (s * p.x, s * p.y);
        let px = Vector2::new(fx * x + cx, fy * y + cy);
        if let Some(jac) = jac {
            let dxy = if on_axis {
                Matrix2x3::new(1.0 / p.z, 0.0, -p.x / (p.z * p.z), 0.0, 1.0 / p.z, -p.y / (p.z * p.z))
            } else {
                // d theta / d (X, Y, Z), then d s = dtheta_d / r - theta_d dr / r^2.
                let dth = Vector3::new(p.x / r * p.z / norm2, p.y / r * p.z / norm2, -r / norm2);
                let dr = Vector3::new(p.x / r, p.y / r, 0.0);
                let ds = dth * (dtheta_d / r) - dr * (theta_d / r2);
                Matrix2x3::new(s + p.x * ds.x, p.x * ds.y, p.x * ds.z, p.y * ds.x, s + p.y * ds.y, p.y * ds.z)
            };
            jac.d_point = Matrix2x3::new(fx, 0.0, 0.0, 0.0, fy, 0.0).fixed_view::<2, 2>(0, 0) * dxy;
            let dp = &mut jac.d_params;
            dp.as_mut_slice().fill(0.0);
            dp[(0, 0)] = x;
            dp[(1, 1)] = y;
            dp[(0, 2)] = 1.0;
            dp[(1, 3)] = 1.0;
            if !on_axis {
                let (ux, uy) = (p.x / r, p.y / r);
                let mut th_pow = theta * theta * theta;
                for i in 0..4 {
                    dp[(0, 4 + i)] = fx * ux * th_pow;
                    dp[(1, 4 + i)] = fy * uy * th_pow;
                    th_pow *= theta * theta;
                }
            }
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let k = &params[4..8];
        let (x, y) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        let theta_d = (x * x + y * y).sqrt();
        if theta_d < AXIS_EPS {
            return Some(Ray::central(Vector3::new(0.0, 0.0, 1.0)));
        }
        // Newton's method on distort(theta) = theta_d, from theta = theta_d.
        let mut theta = theta_d;
        let mut converged = false;
        for _ in 0..SOLVE_MAX_ITER {
            let (f, df) = distort(k, theta);
            if df <= 0.0 {
                return None;
            }
            let step = (f - theta_d) / df;
            theta -= step;
            if !theta.is_finite() || theta < 0.0 {
                return None;
            }
            if step.abs() < SOLVE_TOL {
                converged = true;
                break;
            }
        }
        if !converged && (distort(k, theta).0 - theta_d).abs() > 1e-9 || !in_domain(k, theta) {
            return None;
        }
        let (sin, cos) = theta.sin_cos();
        Some(Ray::central(Vector3::new(sin * x / theta_d, sin * y / theta_d, cos)))
    }

    /// Off the optical axis only (where `r` has a derivative).
    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        let [x, y, z] = *p;
        let r = (x * x + y * y).sqrt();
        if r.re <= AXIS_EPS * z.re.abs() {
            return None;
        }
        let theta = r.atan2(z);
        let t2 = theta * theta;
        let theta_d = theta * (1.0 + t2 * (params[4] + t2 * (params[5] + t2 * (params[6] + t2 * params[7]))));
        Some([fx * (theta_d * x / r) + cx, fy * (theta_d * y / r) + cy])
    }
}

/// Angles of the Kannala-Brandt domain scan, between the axis and pi.
const KB_DOMAIN_SCAN: usize = 4096;
/// The fast Kannala-Brandt path decides rays up to this fraction of the first angle where the model stops being
/// one-to-one (or pi), and rays at least this far off the axis (relative to their length).
const KB_DOMAIN_MARGIN: f64 = 1e-3;

/// The Kannala-Brandt model in `f32` for the map build: `theta = atan2(r, Z)`
/// from a polynomial arctangent (error below 2e-7 rad), `theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)`.
/// It decides rays whose angle is below the first angle where `d theta_d / d theta` stops being positive (found
/// once by a fine scan, with a margin), where the model's own domain test passes too; rays near the axis or that
/// angle are left to the model.
struct FastKb {
    f: [f32; 4],
    k: [f32; 4],
    theta_max: f32,
}

impl KannalaBrandt {
    /// The fast `f32` map projection (registry row).
    pub fn fast_f32(params: &[f64]) -> Option<Box<dyn FastProjection>> {
        FastKb::of(params).map(|f| Box::new(f) as Box<dyn FastProjection>)
    }
}

impl FastKb {
    fn of(p: &[f64]) -> Option<Self> {
        if p.len() != 8 {
            return None;
        }
        let k = [p[4], p[5], p[6], p[7]];
        let slope = |t: f64| {
            let t2 = t * t;
            1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
        };
        let pi = std::f64::consts::PI;
        let first_fold = (1..=KB_DOMAIN_SCAN).map(|i| pi * i as f64 / KB_DOMAIN_SCAN as f64).find(|&t| slope(t) <= 0.0);
        // The scan's step is pi / 4096: the fold lies after the last positive sample.
        let theta_max = first_fold.map_or(pi, |t| t - pi / KB_DOMAIN_SCAN as f64) * (1.0 - KB_DOMAIN_MARGIN);
        Some(Self {
            f: [p[0], p[1], p[2], p[3]].map(|v| v as f32),
            k: k.map(|v| v as f32),
            theta_max: theta_max as f32,
        })
    }
}

impl FastProjection for FastKb {
    fn project_row(&self, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
        project_row_kb(self, base, step, mx, my)
    }

    /// Every NaN is left to the model.
    fn decided_none(&self, _ray: &Vector3<f64>) -> bool {
        false
    }
}

simd_dispatch!(
    /// [`project_row_kb_body`], vectorised where the CPU allows.
    fn project_row_kb(f: &FastKb, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool = project_row_kb_body
);

/// `atan(a)` for `a` in `[0, 1]`: an odd polynomial of degree 15 fitted to the arctangent (least squares on
/// Chebyshev nodes; error below 5e-8 in exact arithmetic, 1.5e-7 in `f32`).
#[inline(always)]
fn atan_unit_f32(a: f32) -> f32 {
    const C: [f32; 8] = [
        9.999_994e-1,
        -3.333_010_6e-1,
        1.994_850_5e-1,
        -1.391_578e-1,
        9.656_195e-2,
        -5.606_228e-2,
        2.194_596e-2,
        -4.073_121e-3,
    ];
    let t = a * a;
    let p = C[0] + t * (C[1] + t * (C[2] + t * (C[3] + t * (C[4] + t * (C[5] + t * (C[6] + t * C[7]))))));
    a * p
}

/// [`FastProjection::project_row`] for Kannala-Brandt: branch-free, so that the loop vectorises.
#[inline(always)]
fn project_row_kb_body(f: &FastKb, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
    let [k1, k2, k3, k4] = f.k;
    let [fx, fy, cx, cy] = f.f;
    let margin = KB_DOMAIN_MARGIN as f32;
    let mut undecided = false;
    for (col, (ox, oy)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
        let (rx, ry, rz) = ray_f32(base, step, col);
        let r = (rx * rx + ry * ry).sqrt();
        let az = rz.abs();
        // theta = atan2(r, z) in [0, pi].
        let (lo, hi) = (r.min(az), r.max(az));
        let a = atan_unit_f32(lo / hi);
        let a = if r > az { std::f32::consts::FRAC_PI_2 - a } else { a };
        let theta = if rz < 0.0 { std::f32::consts::PI - a } else { a };
        let t2 = theta * theta;
        let theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
        let s = theta_d / r;
        let ok = (theta < f.theta_max) & (r > margin * hi);
        undecided |= !ok;
        *ox = if ok { fx * (s * rx) + cx } else { f32::NAN };
        *oy = if ok { fy * (s * ry) + cy } else { f32::NAN };
    }
    undecided
}
