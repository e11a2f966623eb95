//! Plane-to-image homographies by the normalised direct linear transform (Hartley 1997).
//!
//! ```text
//! s [u v 1]^T = H [X Y 1]^T          (board points (X, Y, 0), pixels (u, v))
//! ```
//! Both point sets are moved to their centroid and scaled to a mean distance of sqrt(2); every correspondence
//! gives two rows of `A h = 0`; `h` is the eigenvector of `A^T A` (9x9, accumulated point by point, so memory
//! does not grow with the point count) with the smallest eigenvalue; then `H = T_img^-1 H_n T_board`, scaled to
//! `H[2][2] = 1` where possible. Reference: Hartley, "In defense of the eight-point algorithm", 1997; Zhang 1998,
//! appendix A.

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector2, Vector3};

/// A fitted homography and how well it fits.
#[derive(Clone, Debug)]
pub struct Homography {
    /// Maps board `(X, Y, 1)` to homogeneous pixels.
    pub h: Matrix3<f64>,
    /// RMS distance between the pixels and the mapped board points, pixels.
    pub rms_px: f64,
}

/// Smallest number of correspondences for a homography.
pub const MIN_POINTS: usize = 4;
/// Below this spread (relative to the point scale) the points are collinear or coincident.
const MIN_SPREAD: f64 = 1e-9;

/// The similarity taking points to centroid 0 and mean distance sqrt(2); `None` for coincident points.
fn normaliser(points: impl Iterator<Item = Vector2<f64>> + Clone) -> Option<Matrix3<f64>> {
    let n = points.clone().count() as f64;
    let c = points.clone().fold(Vector2::zeros(), |a, p| a + p) / n;
    let mean = points.clone().map(|p| (p - c).norm()).sum::<f64>() / n;
    if !(mean.is_finite() && mean > MIN_SPREAD * (1.0 + c.norm())) {
        return None;
    }
    // Collinear points: the second moments have (almost) rank one.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points.clone() {
        let d = (p - c) / mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    if sxx * syy - sxy * sxy < MIN_SPREAD * (sxx + syy).powi(2) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean;
    Some(Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0))
}

/// Applies a homography to a plane point.
pub fn apply(h: &Matrix3<f64>, p: &Vector2<f64>) -> Option<Vector2<f64>> {
    let q = h * Vector3::new(p.x, p.y, 1.0);
    if q.z.abs() < f64::EPSILON * (q.x.abs() + q.y.abs()) {
        return None;
    }
    Some(Vector2::new(q.x / q.z, q.y / q.z))
}

/// Fits the homography from board points `(X, Y)` to pixels; `None` with fewer than [`MIN_POINTS`] points,
/// collinear points or a degenerate solution.
pub fn fit_homography(board: &[Vector2<f64>], pixels: &[Vector2<f64>]) -> Option<Homography> {
    if board.len() != pixels.len() || board.len() < MIN_POINTS {
        return None;
    }
    let tb = normaliser(board.iter().copied())?;
    let ti = normaliser(pixels.iter().copied())?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (b, p) in board.iter().zip(pixels) {
        let x = tb * Vector3::new(b.x, b.y, 1.0);
        let u = ti * Vector3::new(p.x, p.y, 1.0);
        // Rows of A: [x^T 0 -u x^T] and [0 x^T -v x^T] (x, u normalised, third coordinates 1).
        let r1 = [x.x, x.y, 1.0, 0.0, 0.0, 0.0, -u.x * x.x, -u.x * x.y, -u.x];
        let r2 = [0.0, 0.0, 0.0, x.x, x.y, 1.0, -u.y * x.x, -u.y * x.y, -u.y];
        for i in 0..9 {
            for j in i..9 {
                ata[(i, j)] += r1[i] * r1[j] + r2[i] * r2[j];
            }
        }
    }
    for i in 0..9 {
        for j in 0..i {
            ata[(i, j)] = ata[(j, i)];
        }
    }
    let eig = SymmetricEigen::new(ata);
    let (imin, _) = eig.eigenvalues.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    let v = eig.eigenvectors.column(imin);
    let hn = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    let mut h = ti.try_inverse()? * hn * tb;
    let scale = if h[(2, 2)].abs() > 1e-12 * h.norm() { h[(2, 2)] } else { h.norm() };
    h /= scale;
    if !h.iter().all(|v| v.is_finite()) || h.determinant().abs() < 1e-300 {
        return None;
    }
    let mut sum = 0.0;
    for (b, p) in board.iter().zip(pixels) {
        sum += (apply(&h, b)? - p).norm_squared();
    }
    Some(Homography { h, rms_px: (sum / board.len() as f64).sqrt() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_homography() {
        let h0 = Matrix3::new(520.0, 12.0, 300.0, -8.0, 515.0, 230.0, 0.05, -0.02, 1.0);
        let board: Vec<Vector2<f64>> =
            (0..20).map(|k| Vector2::new((k % 5) as f64 * 0.03, (k / 5) as f64 * 0.03)).collect();
        let pixels: Vec<Vector2<f64>> = board.iter().map(|b| apply(&h0, b).unwrap()).collect();
        let h = fit_homography(&board, &pixels).unwrap();
        assert!(h.rms_px < 1e-9, "rms {}", h.rms_px);
        assert!((h.h - h0).norm() / h0.norm() < 1e-9);
    }

    #[test]
    fn refuses_collinear_and_too_few_points() {
        let line: Vec<Vector2<f64>> = (0..6).map(|k| Vector2::new(k as f64, 0.0)).collect();
        let px: Vec<Vector2<f64>> = (0..6).map(|k| Vector2::new(k as f64 * 3.0, 1.0 + k as f64)).collect();
        assert!(fit_homography(&line, &px).is_none());
        assert!(fit_homography(&line[..3], &px[..3]).is_none());
    }
}
