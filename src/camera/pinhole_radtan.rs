//! Pinhole camera with OpenCV-compatible radial-tangential (and rational) distortion.
//!
//! ```text
//! x = X / Z,  y = Y / Z,  r2 = x^2 + y^2
//! radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
//! xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//! yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//! u = fx xd + cx,  v = fy yd + cy
//! ```
//! Parameter order: `fx fy cx cy k1 k2 [p1 p2 [k3 [k4 k5 k6]]]` as in OpenCV's distortion vector
//! (`pinhole-k1k2` has only `k1 k2`: Zhang 1998, seed 001 eq. 3.4). Absent coefficients are zero.
//!
//! Valid domain: `Z > 0` and the normalised radius below the first fold of the distortion, where the Jacobian
//! of `(x, y) -> (xd, yd)` stops being positive definite in determinant (beyond it the model is not one-to-one).
//! Reference: OpenCV calib3d `projectPoints`; Brown 1966; Zhang, "A flexible new technique for camera
//! calibration", 1998.

use nalgebra::{Matrix2, Vector2, Vector3};

use super::dual::{values, Dual};
use super::fast::{ray_f32, FastProjection};
use super::{CameraModel, ProjectJacobians, Ray};

/// Which coefficients a variant of the family has: indices into the full `[k1 k2 p1 p2 k3 k4 k5 k6]`.
#[derive(Debug)]
pub struct PinholeRadtan {
    /// For each distortion parameter of the variant (in order), its slot in the full 8-coefficient vector.
    slots: &'static [usize],
}

/// Slots in the full coefficient vector.
const K1: usize = 0;
const K2: usize = 1;
const P1: usize = 2;
const P2: usize = 3;
const K3: usize = 4;
const K4: usize = 5;
const K5: usize = 6;
const K6: usize = 7;

/// Convergence of the undistortion iteration, in normalised image units.
const UNDISTORT_TOL: f64 = 1e-14;
const UNDISTORT_MAX_ITER: usize = 30;

impl PinholeRadtan {
    /// k1 k2 only.
    pub const K1K2: PinholeRadtan = PinholeRadtan { slots: &[K1, K2] };
    /// k1 k2 p1 p2.
    pub const RADTAN4: PinholeRadtan = PinholeRadtan { slots: &[K1, K2, P1, P2] };
    /// k1 k2 p1 p2 k3.
    pub const RADTAN5: PinholeRadtan = PinholeRadtan { slots: &[K1, K2, P1, P2, K3] };
    /// k1 k2 p1 p2 k3 k4 k5 k6.
    pub const RATIONAL8: PinholeRadtan = PinholeRadtan { slots: &[K1, K2, P1, P2, K3, K4, K5, K6] };

    /// The fast `f32` map projection of `pinhole-k1k2` (registry row).
    pub fn fast_k1k2(params: &[f64]) -> Option<Box<dyn FastProjection>> {
        Self::K1K2.fast_f32(params)
    }
    /// The fast `f32` map projection of `pinhole-radtan4` (registry row).
    pub fn fast_radtan4(params: &[f64]) -> Option<Box<dyn FastProjection>> {
        Self::RADTAN4.fast_f32(params)
    }
    /// The fast `f32` map projection of `pinhole-radtan5` (registry row).
    pub fn fast_radtan5(params: &[f64]) -> Option<Box<dyn FastProjection>> {
        Self::RADTAN5.fast_f32(params)
    }
    /// The fast `f32` map projection of `pinhole-rational8` (registry row): only without a denominator
    /// (`k4 = k5 = k6 = 0`).
    pub fn fast_rational8(params: &[f64]) -> Option<Box<dyn FastProjection>> {
        Self::RATIONAL8.fast_f32(params)
    }

    /// The fast path of this variant: the polynomial distortion only (no rational denominator).
    fn fast_f32(&self, params: &[f64]) -> Option<Box<dyn FastProjection>> {
        if params.len() != 4 + self.slots.len() {
            return None;
        }
        let d = self.coeffs(params);
        if d[K4] != 0.0 || d[K5] != 0.0 || d[K6] != 0.0 {
            return None;
        }
        let f = [params[0], params[1], params[2], params[3]];
        Some(Box::new(FastRadtan { f, k: [d[K1], d[K2], d[K3], d[P1], d[P2]] }))
    }

    fn coeffs(&self, params: &[f64]) -> [f64; 8] {
        let mut d = [0.0; 8];
        for (i, &slot) in self.slots.iter().enumerate() {
            d[slot] = params[4 + i];
        }
        d
    }
}

/// The distortion of a normalised point, with its 2x2 Jacobian and the partials needed for the parameters.
struct Distorted {
    pd: Vector2<f64>,
    /// d (xd, yd) / d (x, y)
    j: Matrix2<f64>,
    /// numerator and denominator of the radial factor, and r2
    num: f64,
    den: f64,
    r2: f64,
}

fn distort(d: &[f64; 8], x: f64, y: f64) -> Distorted {
    let r2 = x * x + y * y;
    let r4 = r2 * r2;
    let r6 = r4 * r2;
    let num = 1.0 + d[K1] * r2 + d[K2] * r4 + d[K3] * r6;
    let dnum = d[K1] + 2.0 * d[K2] * r2 + 3.0 * d[K3] * r4;
    // Without a denominator (every variant but a rational one in use) the two divisions are by one: skipped,
    // with the same values to the bit.
    let (den, rad, drad) = if d[K4] == 0.0 && d[K5] == 0.0 && d[K6] == 0.0 {
        (1.0, num, dnum)
    } else {
        let den = 1.0 + d[K4] * r2 + d[K5] * r4 + d[K6] * r6;
        let dden = d[K4] + 2.0 * d[K5] * r2 + 3.0 * d[K6] * r4;
        (den, num / den, (dnum * den - num * dden) / (den * den)) // d radial / d r2
    };
    let (p1, p2) = (d[P1], d[P2]);
    let xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    let yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    let cross = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
    let j = Matrix2::new(
        rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x,
        cross,
        cross,
        rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x,
    );
    Distorted { pd: Vector2::new(xd, yd), j, num, den, r2 }
}

/// Whether a normalised point is inside the domain where the distortion is one-to-one: along the ray through
/// the point, the distorted radius must grow with the undistorted one at every radius up to this one.
fn in_domain(d: &[f64; 8], dist: &Distorted) -> bool {
    if dist.den <= 0.0 || dist.j.determinant() <= 0.0 {
        return false;
    }
    // The radial factor times r must be increasing in r on [0, r]. Without a denominator its slope is
    // 1 + 3 k1 r2 + 5 k2 r2^2 + 7 k3 r2^3, which stays positive on [0, r2] when even the worst case of every term
    // does (a decreasing lower bound): the common case, decided without the scan below.
    let r2 = dist.r2;
    if d[K4] == 0.0 && d[K5] == 0.0 && d[K6] == 0.0 {
        let bound = 1.0 - r2 * (3.0 * d[K1].abs() + r2 * (5.0 * d[K2].abs() + r2 * 7.0 * d[K3].abs()));
        if bound > 0.0 {
            return true;
        }
    }
    // Otherwise check d(r*radial)/dr > 0 at a few radii.
    const STEPS: usize = 8;
    for s in 1..=STEPS {
        let q2 = r2 * (s as f64 / STEPS as f64).powi(2);
        let q4 = q2 * q2;
        let num = 1.0 + d[K1] * q2 + d[K2] * q4 + d[K3] * q4 * q2;
        let den = 1.0 + d[K4] * q2 + d[K5] * q4 + d[K6] * q4 * q2;
        let dnum = d[K1] + 2.0 * d[K2] * q2 + 3.0 * d[K3] * q4;
        let dden = d[K4] + 2.0 * d[K5] * q2 + 3.0 * d[K6] * q4;
        // d(r * N/D)/dr = N/D + 2 r2 (N' D - N D') / D^2
        let slope = num / den + 2.0 * q2 * (dnum * den - num * dden) / (den * den);
        if den <= 0.0 || slope <= 0.0 {
            return false;
        }
    }
    true
}

impl CameraModel for PinholeRadtan {
    fn project(&self, params: &[f64], p: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if p.z <= 0.0 {
            return None;
        }
        let d = self.coeffs(params);
        let iz = 1.0 / p.z;
        let (x, y) = (p.x * iz, p.y * iz);
        let dist = distort(&d, x, y);
        if !in_domain(&d, &dist) {
            return None;
        }
        let px = Vector2::new(fx * dist.pd.x + cx, fy * dist.pd.y + cy);
        if let Some(jac) = jac {
            // d pixel / d (x, y) = diag(fx, fy) J, then chained through x = X/Z, y = Y/Z.
            let j = &dist.j;
            let (a00, a01, a10, a11) = (fx * j[(0, 0)], fx * j[(0, 1)], fy * j[(1, 0)], fy * j[(1, 1)]);
            jac.d_point = nalgebra::Matrix2x3::new(
                a00 * iz,
                a01 * iz,
                a00 * (-x * iz) + a01 * (-y * iz),
                a10 * iz,
                a11 * iz,
                a10 * (-x * iz) + a11 * (-y * iz),
            );
            // Column-major 2 x n: entry (row, col) at 2 col + row.
            let dp = jac.d_params.as_mut_slice();
            dp[..8].copy_from_slice(&[dist.pd.x, 0.0, 0.0, dist.pd.y, 1.0, 0.0, 0.0, 1.0]);
            let r2 = dist.r2;
            let powers = [r2, r2 * r2, r2 * r2 * r2];
            for (&slot, out) in self.slots.iter().zip(dp[8..].chunks_exact_mut(2)) {
                let (gx, gy) = match slot {
                    K1 | K2 | K3 => {
                        let pw = powers[match slot {
                            K1 => 0,
                            K2 => 1,
                            _ => 2,
                        }];
                        if dist.den == 1.0 {
                            (x * pw, y * pw)
                        } else {
                            (x * pw / dist.den, y * pw / dist.den)
                        }
                    }
                    K4 | K5 | K6 => {
                        let pw = powers[slot - K4];
                        let g = -dist.num / (dist.den * dist.den) * pw;
                        (x * g, y * g)
                    }
                    P1 => (2.0 * x * y, r2 + 2.0 * y * y),
                    _ => (r2 + 2.0 * x * x, 2.0 * x * y), // P2
                };
                out[0] = fx * gx;
                out[1] = fy * gy;
            }
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        if fx == 0.0 || fy == 0.0 {
            return None;
        }
        let d = self.coeffs(params);
        let target = Vector2::new((pixel.x - cx) / fx, (pixel.y - cy) / fy);
        // Newton's method on distort(x) = target, started where the radial factor at the target would put it
        // (one step of the fixed-point iteration x = target / radial(x), a few Newton steps closer than the
        // target itself), else at the target.
        let at_target = distort(&d, target.x, target.y);
        let rad = at_target.num / at_target.den;
        let mut q = if rad > 0.0 && rad.is_finite() { target / rad } else { target };
        let mut last = None;
        for _ in 0..UNDISTORT_MAX_ITER {
            let dist = distort(&d, q.x, q.y);
            let r = dist.pd - target;
            if r.norm() < UNDISTORT_TOL {
                last = Some(dist);
                break;
            }
            let step = dist.j.try_inverse()? * r;
            // Damp steps that would jump far (strong distortion far from the centre).
            let max_step = 0.5 * (1.0 + q.norm());
            let step = if step.norm() > max_step { step * (max_step / step.norm()) } else { step };
            q -= step;
            if !q.x.is_finite() || !q.y.is_finite() {
                return None;
            }
        }
        let dist = match last {
            Some(dist) => dist,
            None => {
                let dist = distort(&d, q.x, q.y);
                if (dist.pd - target).norm() > 1e-9 {
                    return None;
                }
                dist
            }
        };
        if !in_domain(&d, &dist) {
            return None;
        }
        Some(Ray::central(Vector3::new(q.x, q.y, 1.0).normalize()))
    }

    fn project_dual(&self, params: &[Dual], p: &[Dual; 3]) -> Option<[Dual; 2]> {
        self.project(&values(params), &Vector3::new(p[0].re, p[1].re, p[2].re), None)?;
        let (fx, fy, cx, cy) = (params[0], params[1], params[2], params[3]);
        let mut d = [Dual::c(0.0); 8];
        for (i, &slot) in self.slots.iter().enumerate() {
            d[slot] = params[4 + i];
        }
        let (x, y) = (p[0] / p[2], p[1] / p[2]);
        let r2 = x * x + y * y;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        let num = 1.0 + d[K1] * r2 + d[K2] * r4 + d[K3] * r6;
        let den = 1.0 + d[K4] * r2 + d[K5] * r4 + d[K6] * r6;
        let rad = num / den;
        let xd = x * rad + 2.0 * d[P1] * x * y + d[P2] * (r2 + 2.0 * x * x);
        let yd = y * rad + d[P1] * (r2 + 2.0 * y * y) + 2.0 * d[P2] * x * y;
        Some([fx * xd + cx, fy * yd + cy])
    }
}

/// The pinhole models with polynomial radial and tangential distortion (no rational denominator), projected
/// without Jacobians for the map build. Gives the same pixel as [`CameraModel::project`] where it decides, and
/// defers to it near the edge of the model's one-to-one domain.
struct FastRadtan {
    f: [f64; 4],
    /// k1 k2 k3 p1 p2.
    k: [f64; 5],
}

impl FastProjection for FastRadtan {
    /// Projects the rays `base + col * step` of one output row into `mx`, `my`. A pixel whose ray is behind the
    /// camera gets NaN (no pinhole image); a pixel outside the radius where the radial slope's lower bound stays
    /// positive (the model's own fast test) or where the distortion's Jacobian is not positive also gets NaN but
    /// is left to the model: returns whether there is any such pixel. Straight-line code with selects only, so
    /// that the loop vectorises.
    fn project_row(&self, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
        project_row(self, base, step, mx, my)
    }

    /// The pinhole models see nothing at or behind z = 0.
    fn decided_none(&self, ray: &Vector3<f64>) -> bool {
        ray.z <= 0.0
    }
}

simd_dispatch!(
    /// [`project_row_body`], vectorised where the CPU allows.
    fn project_row(f: &FastRadtan, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool = project_row_body
);

/// [`FastRadtan::project_row`].
#[inline(always)]
fn project_row_body(f: &FastRadtan, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
    let [k1, k2, k3, p1, p2] = f.k.map(|v| v as f32);
    let [fx, fy, cx, cy] = f.f.map(|v| v as f32);
    let (ak1, ak2, ak3) = (3.0 * k1.abs(), 5.0 * k2.abs(), 7.0 * k3.abs());
    let mut undecided = false;
    for (col, (ox, oy)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
        let (rx, ry, rz) = ray_f32(base, step, col);
        let iz = 1.0 / rz;
        let (x, y) = (rx * iz, ry * iz);
        let r2 = x * x + y * y;
        let bound = 1.0 - r2 * (ak1 + r2 * (ak2 + r2 * ak3));
        let r4 = r2 * r2;
        let rad = 1.0 + k1 * r2 + k2 * r4 + k3 * r4 * r2;
        let drad = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
        let cross = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        let jxx = rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
        let jyy = rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
        let det = jxx * jyy - cross * cross;
        let xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let front = rz > 0.0;
        let ok = front & (bound > 1e-4) & (det > 1e-4);
        undecided |= front & !ok;
        *ox = if ok { fx * xd + cx } else { f32::NAN };
        *oy = if ok { fy * yd + cy } else { f32::NAN };
    }
    undecided
}
