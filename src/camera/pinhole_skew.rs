//! Pinhole camera with a skew coefficient between the image axes (Zhang 1998's `gamma`) and the distortion of the
//! radial-tangential family ([`PinholeRadtan`]).
//!
//! ```text
//! (xd, yd) = distort(X / Z, Y / Z)              as in pinhole_radtan.rs
//! u = fx xd + skew yd + cx,   v = fy yd + cy
//! ```
//! Parameter order: `fx fy cx cy skew` then the distortion coefficients of the wrapped variant
//! (`pinhole-k1k2-skew`: `fx fy cx cy skew k1 k2`, Zhang's `alpha beta u0 v0 gamma k1 k2`). Zhang's distortion
//! (seed 001 eq. 3.4, `u~ = u + (u - u0)(k1 r^2 + k2 r^4)`) is this model: `u - u0 = alpha x + gamma y`, so
//! scaling `(x, y)` by the radial factor scales `u - u0` by it.
//!
//! Valid domain: that of the wrapped variant (`Z > 0`, inside the first fold of the distortion).
//! Reference: Zhang, "A flexible new technique for camera calibration", 1998 (eq. 1 and 11).

use nalgebra::{Matrix2x3, Matrix2xX, Vector2, Vector3};

use super::dual::Dual;
use super::{CameraModel, PinholeRadtan, PinholeStart, ProjectJacobians, Ray};

/// Most parameters of a wrapped variant (the rational model has 12).
const MAX_INNER_PARAMS: usize = 12;

/// A radial-tangential variant with a skew coefficient inserted after `cy`.
#[derive(Debug)]
pub struct PinholeSkew {
    inner: &'static PinholeRadtan,
}

impl PinholeSkew {
    /// `fx fy cx cy skew k1 k2`.
    pub const K1K2: PinholeSkew = PinholeSkew { inner: &PinholeRadtan::K1K2 };

    /// The start of `pinhole-k1k2-skew` (registry row): the pinhole with its skew, `k1 = k2 = 0`.
    pub fn start_k1k2(s: &PinholeStart) -> Option<Vec<f64>> {
        Some(vec![s.fx, s.fy, s.cx, s.cy, s.skew, 0.0, 0.0])
    }

    /// The pinhole near the image centre (registry row): `fx fy cx cy skew`.
    pub fn pinhole(p: &[f64]) -> PinholeStart {
        PinholeStart { fx: p[0], fy: p[1], cx: p[2], cy: p[3], skew: p[SKEW] }
    }

    /// The wrapped model's parameters (without the skew) in a stack buffer, and their count.
    fn inner_params(params: &[f64]) -> ([f64; MAX_INNER_PARAMS], usize) {
        let mut buf = [0.0; MAX_INNER_PARAMS];
        let n = (params.len() - 1).min(MAX_INNER_PARAMS);
        buf[..4].copy_from_slice(&params[..4]);
        buf[4..n].copy_from_slice(&params[5..n + 1]);
        (buf, n)
    }
}

/// Index of the skew in the parameter vector.
const SKEW: usize = 4;

impl CameraModel for PinholeSkew {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (buf, n) = Self::inner_params(params);
        let inner = &buf[..n];
        let (fy, cy, skew) = (params[1], params[3], params[SKEW]);
        let Some(jac) = jac else {
            let px = self.inner.project(inner, p, None)?;
            return Some(Vector2::new(px.x + skew * (px.y - cy) / fy, px.y));
        };
        let mut ij = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(n) };
        let px = self.inner.project(inner, p, Some(&mut ij))?;
        // yd = (v - cy) / fy does not depend on fy or cy (v = fy yd + cy); d yd = dv / fy elsewhere.
        let yd = (px.y - cy) / fy;
        let k = skew / fy;
        jac.d_point.set_row(0, &(ij.d_point.row(0) + ij.d_point.row(1) * k));
        jac.d_point.set_row(1, &ij.d_point.row(1));
        let dp = &mut jac.d_params;
        dp.as_mut_slice().fill(0.0);
        for j in 0..n {
            let outer = if j < SKEW { j } else { j + 1 };
            let dv = ij.d_params[(1, j)];
            let dyd = if j == 1 || j == 3 { 0.0 } else { dv / fy };
            dp[(0, outer)] = ij.d_params[(0, j)] + skew * dyd;
            dp[(1, outer)] = dv;
        }
        dp[(0, SKEW)] = yd;
        Some(Vector2::new(px.x + skew * yd, px.y))
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (buf, n) = Self::inner_params(params);
        let (fy, cy, skew) = (params[1], params[3], params[SKEW]);
        if fy == 0.0 {
            return None;
        }
        let yd = (pixel.y - cy) / fy;
        self.inner.unproject(&buf[..n], &Vector2::new(pixel.x - skew * yd, pixel.y))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        let n = params.len() - 1;
        let mut inner = [Dual::c(0.0); MAX_INNER_PARAMS];
        inner[..4].copy_from_slice(&params[..4]);
        inner[4..n].copy_from_slice(&params[5..n + 1]);
        let [u, v] = self.inner.project_dual(&inner[..n], p)?;
        let (fy, cy, skew) = (params[1], params[3], params[SKEW]);
        Some([u + skew * ((v - cy) / fy), v])
    }
}
