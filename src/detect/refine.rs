//! Sub-pixel corner refinement by fitting a blurred X-junction model to the raw pixels.
//!
//! ```text
//! I(p) = mu + A erf(d1 / s) erf(d2 / s) + g . (p - c),   dk = nk . (p - c),   nk = (cos tk, sin tk)
//! ```
//! `c` is the corner, `t1 t2` the angles of the normals of its two lines, `s` the edge width (sqrt(2) times the
//! blur's standard deviation, pixel integration included), `mu A` the mean and contrast, `g` a linear illumination
//! gradient. An ideal X-junction blurred by an isotropic kernel is point-symmetric about its corner, and so is the
//! model, which keeps the fit unbiased where the lines are not orthogonal; pixels are used at their centres with
//! no interpolation. Gauss-Newton with Levenberg damping, weights tapering to zero at the window's edge.

use nalgebra::{SMatrix, SVector, Vector2};

use crate::imageio::GreyImage;

type V9 = SVector<f64, 9>;
type M9 = SMatrix<f64, 9, 9>;

/// Iterations of the fit.
const MAX_ITER: usize = 10;
/// Convergence on the corner's step, pixels.
const STEP_TOL: f64 = 1e-4;
/// Largest distance the fit may move a corner from its start, pixels.
const MAX_MOVE: f64 = 2.0;
/// Rounds of re-centring the window on the fitted corner.
const MAX_ROUNDS: usize = 3;
/// The window is re-centred while the fitted corner is farther than this from its centre, pixels.
const RECENTRE_TOL: f64 = 0.02;
/// Initial edge width s (sqrt 2 times a blur of about 1 px).
const S_INIT: f64 = 1.5;

/// Result of the fit.
#[derive(Clone, Copy, Debug)]
pub struct Refined {
    /// The corner.
    pub c: Vector2<f64>,
    /// Fitted edge width s.
    pub s: f64,
    /// Fitted contrast A (sign tells which diagonal pair is bright).
    pub contrast: f64,
    /// RMS residual of the fit, grey levels.
    pub rms: f64,
}

/// erf(x) from exp(-x^2), which the model needs anyway for the derivative: Abramowitz and Stegun 7.1.26,
/// absolute error below 1.5e-7 (2.5e-5 grey levels at a contrast of 170, far below the noise).
#[inline]
fn erf_with_exp(x: f64, exp_mx2: f64) -> f64 {
    const P: f64 = 0.327_591_1;
    const A: [f64; 5] = [0.254_829_592, -0.284_496_736, 1.421_413_741, -1.453_152_027, 1.061_405_429];
    let ax = x.abs();
    let t = 1.0 / (1.0 + P * ax);
    let poly = t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * A[4]))));
    let y = 1.0 - poly * exp_mx2;
    if x < 0.0 { -y } else { y }
}

#[inline]
fn erf(x: f64) -> f64 {
    erf_with_exp(x, (-x * x).exp())
}

/// Fits the model in a window of `radius` around `start`, with the lines initially along `dirs`.
pub fn fit_corner(img: &GreyImage, start: Vector2<f64>, dirs: [Vector2<f64>; 2], radius: f64) -> Option<Refined> {
    // Normals of the lines.
    let t1 = dirs[0].y.atan2(dirs[0].x) + std::f64::consts::FRAC_PI_2;
    let t2 = dirs[1].y.atan2(dirs[1].x) + std::f64::consts::FRAC_PI_2;
    let mut q = V9::from_column_slice(&[start.x, start.y, t1, t2, S_INIT, 0.0, 0.0, 0.0, 0.0]);
    // The window is centred on the current estimate and the fit repeated until the two agree: the model and
    // the image are both point-symmetric about the true corner, so a window symmetric about it leaves no bias.
    let mut centre = start;
    let mut cost = f64::NAN;
    let mut px = Vec::new();
    for round in 0..MAX_ROUNDS {
        px = window(img, centre, radius)?;
        if round == 0 {
            // Linear parameters (mu, A, gx, gy) by weighted least squares with the geometry fixed.
            linear_init(&px, &mut q)?;
        }
        cost = levenberg_marquardt(&px, &mut q);
        let c = Vector2::new(q[0], q[1]);
        if !(c.x.is_finite() && c.y.is_finite()) || (c - start).norm() > MAX_MOVE {
            return None;
        }
        let shift = (c - centre).norm();
        centre = c;
        if shift < RECENTRE_TOL {
            break;
        }
    }
    finish(&q, &start, cost, &px)
}

/// The pixels within `radius` of `centre`: position, value and a weight tapering to zero at the edge.
fn window(img: &GreyImage, centre: Vector2<f64>, radius: f64) -> Option<Vec<(f64, f64, f64, f64)>> {
    let r = radius.ceil() as isize;
    let (cx, cy) = (centre.x.round() as isize, centre.y.round() as isize);
    if cx - r < 0 || cy - r < 0 || cx + r >= img.width as isize || cy + r >= img.height as isize {
        return None;
    }
    let mut px = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            let (dx, dy) = (x as f64 - centre.x, y as f64 - centre.y);
            let rho2 = (dx * dx + dy * dy) / (radius * radius);
            if rho2 >= 1.0 {
                continue;
            }
            let w = (1.0 - rho2) * (1.0 - rho2);
            px.push((x as f64, y as f64, img.at(x as usize, y as usize) as f64, w));
        }
    }
    if px.len() < 12 {
        return None;
    }
    Some(px)
}

/// Levenberg-Marquardt from `q`; each pass computes cost and normal equations together. Returns the cost.
fn levenberg_marquardt(px: &[(f64, f64, f64, f64)], q: &mut V9) -> f64 {
    let (mut cost, mut jtj, mut jtr) = normal_equations(px, q);
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITER {
        let mut accepted = None;
        for _ in 0..6 {
            let mut a = jtj;
            for k in 0..9 {
                a[(k, k)] += lambda * (jtj[(k, k)] + 1e-9);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let cand = *q - step;
            let (c, ja, jb) = normal_equations(px, &cand);
            if c.is_finite() && c <= cost {
                accepted = Some((cand, c, ja, jb, Vector2::new(step[0], step[1]).norm()));
                break;
            }
            lambda *= 10.0;
        }
        let Some((cand, c, ja, jb, moved)) = accepted else { break };
        *q = cand;
        cost = c;
        jtj = ja;
        jtr = jb;
        lambda = (lambda * 0.3).max(1e-7);
        if moved < STEP_TOL {
            break;
        }
    }
    cost
}

/// Weighted cost, J^T J and J^T r of the model at `q` over the window.
fn normal_equations(px: &[(f64, f64, f64, f64)], q: &V9) -> (f64, M9, V9) {
    let mut jtj = M9::zeros();
    let mut jtr = V9::zeros();
    let mut cost = 0.0;
    for &(x, y, v, w) in px {
        let (f, j) = model(q, x, y);
        let res = f - v;
        cost += w * res * res;
        let wj = w * j;
        // Upper triangle only; mirrored below.
        for c in 0..9 {
            for r in 0..=c {
                jtj[(r, c)] += wj[r] * j[c];
            }
        }
        jtr += res * wj;
    }
    for c in 0..9 {
        for r in c + 1..9 {
            jtj[(r, c)] = jtj[(c, r)];
        }
    }
    (cost, jtj, jtr)
}

fn finish(q: &V9, start: &Vector2<f64>, cost: f64, px: &[(f64, f64, f64, f64)]) -> Option<Refined> {
    let c = Vector2::new(q[0], q[1]);
    let s = q[4].abs();
    if !(c.x.is_finite() && c.y.is_finite()) || (c - start).norm() > MAX_MOVE || !(0.2..20.0).contains(&s) {
        return None;
    }
    let wsum: f64 = px.iter().map(|p| p.3).sum();
    Some(Refined { c, s, contrast: q[6], rms: (cost / wsum).sqrt() })
}

/// Solves for mu, A, gx, gy with the geometry of `q` fixed.
fn linear_init(px: &[(f64, f64, f64, f64)], q: &mut V9) -> Option<()> {
    let mut ata = SMatrix::<f64, 4, 4>::zeros();
    let mut atb = SVector::<f64, 4>::zeros();
    let (n1, n2) = (Vector2::new(q[2].cos(), q[2].sin()), Vector2::new(q[3].cos(), q[3].sin()));
    for &(x, y, v, w) in px {
        let d = Vector2::new(x - q[0], y - q[1]);
        let e = erf(n1.dot(&d) / q[4]) * erf(n2.dot(&d) / q[4]);
        let a = SVector::<f64, 4>::new(1.0, e, d.x, d.y);
        ata += w * a * a.transpose();
        atb += w * v * a;
    }
    let sol = ata.cholesky()?.solve(&atb);
    q[5] = sol[0];
    q[6] = sol[1];
    q[7] = sol[2];
    q[8] = sol[3];
    Some(())
}

/// The model's value and gradient with respect to q = (cx, cy, t1, t2, s, mu, A, gx, gy).
#[inline]
fn model(q: &V9, x: f64, y: f64) -> (f64, V9) {
    let (dx, dy) = (x - q[0], y - q[1]);
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    let s = q[4];
    let d1 = c1 * dx + s1 * dy;
    let d2 = c2 * dx + s2 * dy;
    let (u1, u2) = (d1 / s, d2 / s);
    let (x1, x2) = ((-u1 * u1).exp(), (-u2 * u2).exp());
    let (e1, e2) = (erf_with_exp(u1, x1), erf_with_exp(u2, x2));
    const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;
    let g1 = TWO_OVER_SQRT_PI * x1 / s; // d e1 / d d1
    let g2 = TWO_OVER_SQRT_PI * x2 / s;
    let a = q[6];
    let f = q[5] + a * e1 * e2 + q[7] * dx + q[8] * dy;
    let mut j = V9::zeros();
    j[0] = -a * (g1 * e2 * c1 + e1 * g2 * c2) - q[7];
    j[1] = -a * (g1 * e2 * s1 + e1 * g2 * s2) - q[8];
    j[2] = a * g1 * e2 * (-s1 * dx + c1 * dy);
    j[3] = a * e1 * g2 * (-s2 * dx + c2 * dy);
    j[4] = -a * (g1 * u1 * e2 + e1 * g2 * u2);
    j[5] = 1.0;
    j[6] = e1 * e2;
    j[7] = dx;
    j[8] = dy;
    (f, j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_erf_is_accurate() {
        for i in -400..=400 {
            let x = i as f64 / 100.0;
            assert!((erf(x) - libm::erf(x)).abs() < 2e-7, "{x}");
        }
    }

    #[test]
    fn model_gradient_matches_central_differences() {
        let q = V9::from_column_slice(&[10.3, 9.7, 0.3, 1.9, 1.4, 120.0, 80.0, 0.5, -0.3]);
        for &(x, y) in &[(11.0, 9.0), (8.0, 12.0), (10.0, 10.0)] {
            let (_, j) = model(&q, x, y);
            for k in 0..9 {
                let h = 1e-6;
                let (mut a, mut b) = (q, q);
                a[k] += h;
                b[k] -= h;
                let num = (model(&a, x, y).0 - model(&b, x, y).0) / (2.0 * h);
                assert!((num - j[k]).abs() < 1e-5 * (1.0 + num.abs()), "param {k}: {} vs {num}", j[k]);
            }
        }
    }

    #[test]
    fn recovers_a_sampled_model_corner() {
        let truth = V9::from_column_slice(&[20.37, 19.81, 0.2, 1.5, 1.3, 120.0, 80.0, 0.3, 0.1]);
        let (w, h) = (41, 41);
        let data = (0..w * h).map(|i| model(&truth, (i % w) as f64, (i / w) as f64).0 as f32).collect();
        let img = GreyImage { width: w, height: h, data };
        let d0 = Vector2::new((0.2f64 + 1.4).cos(), (0.2f64 + 1.4).sin());
        let d1 = Vector2::new((1.5f64 - 1.4).cos(), (1.5f64 - 1.4).sin());
        let r = fit_corner(&img, Vector2::new(20.0, 20.2), [d0, d1], 7.0).expect("fit");
        assert!((r.c - Vector2::new(20.37, 19.81)).norm() < 1e-4, "{:?}", r.c);
    }
}
