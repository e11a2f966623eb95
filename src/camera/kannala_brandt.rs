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

use super::{CameraModel, ProjectJacobians};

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
            dp.fill(0.0);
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

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Vector3<f64>> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let k = &params[4..8];
        let (x, y) = ((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        let theta_d = (x * x + y * y).sqrt();
        if theta_d < AXIS_EPS {
            return Some(Vector3::new(0.0, 0.0, 1.0));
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
        Some(Vector3::new(sin * x / theta_d, sin * y / theta_d, cos))
    }
}
