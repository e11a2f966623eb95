//! The direct least-squares ellipse fit: Fitzgibbon, Pilu and Fisher's ellipse-specific fit (1999) in Halir and
//! Flusser's numerically stable form (1998), which never returns a hyperbola.
//!
//! The conic `a x^2 + b x y + c y^2 + d x + e y + f = 0` minimises the algebraic distance `sum F(p)^2` subject to
//! `4 a c - b^2 = 1`. Halir and Flusser split the design matrix into its quadratic part `D1 = [x^2, xy, y^2]` and
//! its linear part `D2 = [x, y, 1]`, eliminate the linear coefficients (`a2 = T a1`, `T = -S3^-1 S2^T`) and solve
//! the 3x3 eigenproblem `C1^-1 (S1 + S2 T) a1 = lambda a1`, whose one eigenvector with `4 a c - b^2 > 0` is the
//! ellipse. The points are centred and scaled first (mean distance `sqrt 2`), which keeps the scatter matrices
//! well conditioned whatever the points' units (pixels or normalised image coordinates).

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::error::{PoseError, Result};

/// A fitted ellipse.
#[derive(Clone, Debug, PartialEq)]
pub struct Ellipse {
    /// The centre, in the points' units.
    pub centre: Vector2<f64>,
    /// The semi-major axis.
    pub semi_major: f64,
    /// The semi-minor axis.
    pub semi_minor: f64,
    /// The major axis's angle from `+x` towards `+y`, radians, in `(-pi/2, pi/2]`.
    pub angle: f64,
    /// The conic matrix `C` (`[x y 1] C [x y 1]^T = 0` on the ellipse): symmetric, unit Frobenius norm, negative
    /// inside the ellipse.
    pub conic: Matrix3<f64>,
    /// The RMS of the points' Sampson distances to the conic (first-order geometric distances), in the points'
    /// units.
    pub rms_residual: f64,
}

impl Ellipse {
    /// The conic's value at a point (negative inside), with the conic's unit-norm scale.
    pub fn value(&self, p: &Vector2<f64>) -> f64 {
        let h = Vector3::new(p.x, p.y, 1.0);
        h.dot(&(self.conic * h))
    }

    /// The point of the ellipse at parameter `t` (radians from the major axis).
    pub fn point(&self, t: f64) -> Vector2<f64> {
        let (c, s) = (self.angle.cos(), self.angle.sin());
        let (x, y) = (self.semi_major * t.cos(), self.semi_minor * t.sin());
        self.centre + Vector2::new(c * x - s * y, s * x + c * y)
    }
}

/// The ellipse of a symmetric conic matrix, or `None` if it is not a real ellipse.
pub fn ellipse_of_conic(conic: &Matrix3<f64>) -> Option<Ellipse> {
    let mut m = *conic;
    let norm = m.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    m /= norm;
    if m[(0, 0)] + m[(1, 1)] < 0.0 {
        m = -m;
    }
    let (a, b2, c) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
    let det2 = a * c - b2 * b2;
    if !(det2 > 0.0) {
        return None;
    }
    let xc = (-m[(0, 2)] * c + m[(1, 2)] * b2) / det2;
    let yc = (-m[(1, 2)] * a + m[(0, 2)] * b2) / det2;
    let f0 = m[(2, 2)] + m[(0, 2)] * xc + m[(1, 2)] * yc;
    if !(f0 < 0.0) {
        return None;
    }
    // Eigenvalues of the quadratic part, l_small <= l_big; the major axis goes with the smaller one.
    let mean = 0.5 * (a + c);
    let diff = (0.25 * (a - c) * (a - c) + b2 * b2).sqrt();
    let (l_small, l_big) = (mean - diff, mean + diff);
    if !(l_small > 0.0) {
        return None;
    }
    let semi_major = (-f0 / l_small).sqrt();
    let semi_minor = (-f0 / l_big).sqrt();
    // Eigenvector of l_small: (b2, l_small - a) or (l_small - c, b2).
    let (vx, vy) = if (l_small - a).abs() + b2.abs() > (l_small - c).abs() + b2.abs() {
        (b2, l_small - a)
    } else {
        (l_small - c, b2)
    };
    let mut angle = if vx == 0.0 && vy == 0.0 { 0.0 } else { vy.atan2(vx) };
    if angle <= -std::f64::consts::FRAC_PI_2 {
        angle += std::f64::consts::PI;
    } else if angle > std::f64::consts::FRAC_PI_2 {
        angle -= std::f64::consts::PI;
    }
    Some(Ellipse { centre: Vector2::new(xc, yc), semi_major, semi_minor, angle, conic: m, rms_residual: 0.0 })
}

/// The Sampson distance of a point to a conic: `|F(p)| / |grad F(p)|`.
pub fn sampson_distance(conic: &Matrix3<f64>, p: &Vector2<f64>) -> f64 {
    let h = Vector3::new(p.x, p.y, 1.0);
    let ch = conic * h;
    let f = h.dot(&ch);
    let g = 2.0 * Vector2::new(ch.x, ch.y).norm();
    if g > 0.0 {
        f.abs() / g
    } else {
        f64::INFINITY
    }
}

/// Fits an ellipse to at least 6 points (5 determine a conic; one more is needed for a residual).
///
/// Errors: [`PoseError::TooFewPoints`]; [`PoseError::NotAnEllipse`] when the points (collinear, or too few
/// distinct ones) determine no ellipse.
pub fn fit_ellipse(points: &[Vector2<f64>]) -> Result<Ellipse> {
    if points.len() < 6 {
        return Err(PoseError::TooFewPoints(points.len()));
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector2::zeros(), |acc, p| acc + p) / n;
    let spread = points.iter().map(|p| (p - mean).norm()).sum::<f64>() / n;
    if !(spread > 0.0 && spread.is_finite()) {
        return Err(PoseError::NotAnEllipse);
    }
    let s = std::f64::consts::SQRT_2 / spread;
    let (mut s1, mut s2, mut s3) = (Matrix3::<f64>::zeros(), Matrix3::<f64>::zeros(), Matrix3::<f64>::zeros());
    for p in points {
        let (x, y) = ((p.x - mean.x) * s, (p.y - mean.y) * s);
        let d1 = Vector3::new(x * x, x * y, y * y);
        let d2 = Vector3::new(x, y, 1.0);
        s1 += d1 * d1.transpose();
        s2 += d1 * d2.transpose();
        s3 += d2 * d2.transpose();
    }
    let s3_inv = s3.try_inverse().ok_or(PoseError::NotAnEllipse)?;
    let t = -s3_inv * s2.transpose();
    let m = s1 + s2 * t;
    // C1^-1 M with C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]].
    let reduced = Matrix3::from_rows(&[m.row(2) / 2.0, -m.row(1), m.row(0) / 2.0]);
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for lambda in reduced.complex_eigenvalues().iter() {
        if lambda.im.abs() > 1e-9 * (1.0 + lambda.re.abs()) {
            continue;
        }
        let Some(a1) = null_vector(&(reduced - Matrix3::identity() * lambda.re)) else { continue };
        let constraint = 4.0 * a1[0] * a1[2] - a1[1] * a1[1];
        if !(constraint > 0.0) {
            continue;
        }
        // The fit's cost for this eigenvector at unit constraint.
        let cost = a1.dot(&(m * a1)) / constraint;
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, a1));
        }
    }
    let (_, a1) = best.ok_or(PoseError::NotAnEllipse)?;
    let a2 = t * a1;
    let normalised =
        Matrix3::new(a1[0], a1[1] / 2.0, a2[0] / 2.0, a1[1] / 2.0, a1[2], a2[1] / 2.0, a2[0] / 2.0, a2[1] / 2.0, a2[2]);
    // Back to the points' coordinates: [p'; 1] = N [p; 1].
    let nmat = Matrix3::new(s, 0.0, -s * mean.x, 0.0, s, -s * mean.y, 0.0, 0.0, 1.0);
    let conic = nmat.transpose() * normalised * nmat;
    let mut ellipse = ellipse_of_conic(&conic).ok_or(PoseError::NotAnEllipse)?;
    let sum2: f64 = points.iter().map(|p| sampson_distance(&ellipse.conic, p).powi(2)).sum();
    ellipse.rms_residual = (sum2 / n).sqrt();
    Ok(ellipse)
}

/// [`fit_ellipse`] with outliers left out: the points farther from the first fit than three robust standard
/// deviations of the Sampson distances (1.4826 times their median) are dropped and the rest fitted again, once.
/// Returns the fit and the points kept; `None` when fewer than `min_kept` of the points (a fraction) are kept or
/// either fit fails. For edge points near other edges (a dot beside the circle), whose profiles found the other
/// edge's crossing. (Iterating the rejection was tried: on seed 001's renders it dropped good points of tilted
/// circles and did worse.)
pub fn fit_ellipse_robust(points: &[Vector2<f64>], min_kept: f64) -> Option<(Ellipse, Vec<Vector2<f64>>)> {
    let first = fit_ellipse(points).ok()?;
    let d: Vec<f64> = points.iter().map(|p| sampson_distance(&first.conic, p)).collect();
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    let limit = 3.0 * 1.4826 * sorted[sorted.len() / 2];
    let kept: Vec<Vector2<f64>> = points.iter().zip(&d).filter(|(_, &di)| di <= limit).map(|(p, _)| *p).collect();
    if (kept.len() as f64) < min_kept * points.len() as f64 {
        return None;
    }
    if kept.len() == points.len() {
        return Some((first, kept));
    }
    let second = fit_ellipse(&kept).ok()?;
    Some((second, kept))
}

/// A unit vector of the null space of a rank-2 3x3 matrix: the largest cross product of two of its rows.
fn null_vector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let rows = [a.row(0).transpose(), a.row(1).transpose(), a.row(2).transpose()];
    let candidates = [rows[0].cross(&rows[1]), rows[0].cross(&rows[2]), rows[1].cross(&rows[2])];
    let best = candidates.iter().max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let norm = best.norm();
    (norm > 0.0 && norm.is_finite()).then(|| best / norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigcal::rng::Rng;

    fn sample(e: &Ellipse, n: usize, from: f64, to: f64) -> Vec<Vector2<f64>> {
        (0..n).map(|i| e.point(from + (to - from) * i as f64 / n as f64)).collect()
    }

    fn truth(cx: f64, cy: f64, a: f64, b: f64, angle: f64) -> Ellipse {
        Ellipse {
            centre: Vector2::new(cx, cy),
            semi_major: a,
            semi_minor: b,
            angle,
            conic: Matrix3::zeros(),
            rms_residual: 0.0,
        }
    }

    #[test]
    fn exact_points_give_the_ellipse() {
        for (k, e) in [
            truth(312.4, -87.1, 40.0, 12.5, 0.7),
            truth(0.01, 0.02, 0.05, 0.049, -1.2),
            truth(-5.0, 3.0, 9.0, 1.0, 1.5),
        ]
        .iter()
        .enumerate()
        {
            let fit = fit_ellipse(&sample(e, 40, 0.0, std::f64::consts::TAU)).unwrap();
            let scale = e.semi_major;
            assert!((fit.centre - e.centre).norm() < 1e-9 * scale, "{k}: centre {:?}", fit.centre);
            assert!((fit.semi_major - e.semi_major).abs() < 1e-9 * scale, "{k}: a {}", fit.semi_major);
            assert!((fit.semi_minor - e.semi_minor).abs() < 1e-9 * scale, "{k}: b {}", fit.semi_minor);
            assert!((fit.angle - e.angle).abs() < 1e-7, "{k}: angle {}", fit.angle);
            assert!(fit.rms_residual < 1e-9 * scale, "{k}: residual {}", fit.rms_residual);
            assert!(fit.value(&e.centre) < 0.0);
        }
    }

    /// Noisy points on a quarter of an ellipse, far from elliptic: the fit is still an ellipse (never a
    /// hyperbola), and on a full ellipse with noise it stays near the truth with a residual of the noise's size.
    #[test]
    fn noisy_and_partial_points_still_give_an_ellipse() {
        let e = truth(100.0, 50.0, 30.0, 20.0, 0.3);
        let mut rng = Rng::new(7);
        let noisy: Vec<_> = sample(&e, 200, 0.0, std::f64::consts::TAU)
            .iter()
            .map(|p| p + Vector2::new(rng.normal(), rng.normal()) * 0.1)
            .collect();
        let fit = fit_ellipse(&noisy).unwrap();
        assert!((fit.centre - e.centre).norm() < 0.05, "centre {:?}", fit.centre);
        assert!((fit.semi_major - 30.0).abs() < 0.05 && (fit.semi_minor - 20.0).abs() < 0.05);
        assert!(fit.rms_residual > 0.05 && fit.rms_residual < 0.15, "residual {}", fit.rms_residual);
        // A hyperbola-like arc: points of y = 1 / x, where an unconstrained conic fit returns the hyperbola.
        let arc: Vec<_> = (1..30).map(|i| Vector2::new(i as f64 * 0.2, 1.0 / (i as f64 * 0.2))).collect();
        let fit = fit_ellipse(&arc).unwrap();
        assert!(fit.semi_major > 0.0 && fit.semi_minor > 0.0 && fit.semi_minor <= fit.semi_major);
        let c = fit.conic;
        assert!(c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(0, 1)] > 0.0);
    }

    /// One point in eight moved 2 units outwards (another edge's crossing): the robust fit leaves them out and
    /// finds the ellipse; the plain fit does not.
    #[test]
    fn robust_fit_leaves_outliers_out() {
        let e = truth(50.0, 40.0, 20.0, 12.0, 0.4);
        let mut rng = Rng::new(3);
        let mut points: Vec<_> = sample(&e, 120, 0.0, std::f64::consts::TAU)
            .iter()
            .map(|p| p + Vector2::new(rng.normal(), rng.normal()) * 0.05)
            .collect();
        for p in points.iter_mut().step_by(8) {
            let out = (*p - e.centre).normalize();
            *p += out * 2.0;
        }
        let plain = fit_ellipse(&points).unwrap();
        let (robust, kept) = fit_ellipse_robust(&points, 0.8).unwrap();
        assert_eq!(kept.len(), 105, "kept {}", kept.len());
        assert!((robust.centre - e.centre).norm() < 0.03, "robust centre {:?}", robust.centre);
        assert!((robust.semi_major - 20.0).abs() < 0.03 && (robust.semi_minor - 12.0).abs() < 0.03);
        assert!((plain.semi_major - 20.0).abs() + (plain.semi_minor - 12.0).abs() > 0.2, "{plain:?}");
        assert!(fit_ellipse_robust(&points[..100], 0.8).is_some());
        assert!(fit_ellipse_robust(&points, 0.9).is_none());
    }

    #[test]
    fn degenerate_points_are_refused() {
        let line: Vec<_> = (0..10).map(|i| Vector2::new(i as f64, 2.0 * i as f64)).collect();
        assert!(matches!(fit_ellipse(&line), Err(PoseError::NotAnEllipse)));
        assert!(matches!(fit_ellipse(&line[..5]), Err(PoseError::TooFewPoints(5))));
        let same = vec![Vector2::new(1.0, 1.0); 8];
        assert!(matches!(fit_ellipse(&same), Err(PoseError::NotAnEllipse)));
    }
}
