//! The pose of a circle of known radius from its image, and the image's conic through any camera model.
//!
//! **The conic through the camera model.** The edge points of a circle's image are unprojected through the
//! calibrated camera ([`rigcal::camera::Camera::unproject`]) to rays, and the rays to normalised image
//! coordinates `(x / z, y / z)`: the image the circle would have in a distortion-free pinhole camera of focal
//! length 1 with the same centre. There the circle's image is exactly a conic, whatever the lens (so the fit is
//! never made on the raw pixels of a distorting lens), and [`crate::ellipse::fit_ellipse`] fits it. Rays within
//! [`MAX_RAY_ANGLE`] of the axis are used (the normalised plane stretches without bound towards 90 degrees).
//!
//! **The cone and its circular sections.** The conic matrix `C` in normalised coordinates is also the cone
//! `X^T C X = 0` of the camera-frame points `X` whose rays meet the circle. Its eigenvalues, signed so that two
//! are positive, are `l1 >= l2 > 0 > l3` with unit eigenvectors `e1, e2, e3` (`e3` the cone's axis, oriented
//! forward). `C - l2 I` has rank 2 and is indefinite, so it is the product of two planes' equations: the
//! planes with normals `n = +-sqrt(l1 - l2) e1 + sqrt(l2 - l3) e3` (normalised) cut the cone in circles, and a
//! circle of radius `r` in such a plane gives the pose. These are the **two solutions**: a single circle's image
//! does not tell which of the two planes holds it (they coincide when `l1 = l2`, the circle seen along its
//! axis). [`circle_poses`] returns both; a second circle in the same plane, a known side or temporal continuity
//! chooses. Seed 000 (section 5, eqs. 6-13) finds the same planes from the same eigen-decomposition in the frame
//! of its eqs. 9-11: with `|c| = 1`, its `lambda1 = d^2` is our `l2` (the eigenvalue whose eigenvector is normal to
//! the plane of the circle's axis and the camera centre) and `lambda2 lambda3 = -d^2 k^2`, so the square root of
//! its eqs. 10-11 reads `tau2^2 + 4 d^2 k^2` (printed with a minus; `tests::seed000_eigenvalues`).
//!
//! In each plane the distance follows from the radius: the cone's section with the plane `n . X = 1` is a
//! circle of radius `rho` about `c1`; the circle of radius `r` is that section scaled by `r / rho`, centre
//! `c1 r / rho`, at the distance `r / rho` from the camera centre.

use nalgebra::{Matrix3, SymmetricEigen, Vector2, Vector3};
use rigcal::camera::Camera;

use crate::error::{PoseError, Result};

/// Largest angle between a ray and the optical axis for a point to be used in normalised coordinates (radians;
/// 75 degrees).
pub const MAX_RAY_ANGLE: f64 = 75.0 * std::f64::consts::PI / 180.0;

/// One of the two poses of a circle that explain its image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CirclePose {
    /// The circle's centre in the camera frame, metres.
    pub centre: Vector3<f64>,
    /// The unit normal of the circle's plane pointing away from the camera (`normal . centre > 0`): the target
    /// frame's `z`.
    pub normal: Vector3<f64>,
    /// The distance of the plane from the camera centre, metres (`normal . centre`).
    pub distance: f64,
}

/// The normalised image coordinates `(x / z, y / z)` of pixels, through the camera model (a central one: the
/// rays' origins are not used): pixels whose ray does
/// not exist or lies more than [`MAX_RAY_ANGLE`] off the axis are left out. The second value counts them.
pub fn normalised_points(camera: &Camera, pixels: &[Vector2<f64>]) -> (Vec<Vector2<f64>>, usize) {
    let min_z = MAX_RAY_ANGLE.cos();
    let mut out = Vec::with_capacity(pixels.len());
    let mut dropped = 0;
    for p in pixels {
        match camera.unproject(p) {
            Some(ray) if ray.direction.z >= min_z * ray.direction.norm() => {
                out.push(Vector2::new(ray.direction.x / ray.direction.z, ray.direction.y / ray.direction.z))
            }
            _ => dropped += 1,
        }
    }
    (out, dropped)
}

/// The two poses of a circle of radius `radius` whose image is the conic `conic` (a symmetric matrix in
/// normalised image coordinates, any scale and sign). The first has `+sqrt(l1 - l2) e1` (see the module's page);
/// which of the two is the circle's is for the caller to decide.
///
/// Errors: [`PoseError::NotACircleImage`] when the conic is not a real ellipse's cone (eigenvalues not of
/// signature (2, 1), or not an ellipse in the normalised image) or the radius is not positive.
pub fn circle_poses(conic: &Matrix3<f64>, radius: f64) -> Result<[CirclePose; 2]> {
    if !(radius > 0.0 && radius.is_finite()) {
        return Err(PoseError::NotACircleImage);
    }
    let norm = conic.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(PoseError::NotACircleImage);
    }
    let q = (conic + conic.transpose()) / (2.0 * norm);
    // The image must be a real ellipse (a cone around a forward axis, not a hyperbola's or an empty conic's).
    if crate::ellipse::ellipse_of_conic(&q).is_none() {
        return Err(PoseError::NotACircleImage);
    }
    let eig = SymmetricEigen::new(q);
    let positives = eig.eigenvalues.iter().filter(|&&l| l > 0.0).count();
    let sign = match positives {
        2 => 1.0,
        1 => -1.0,
        _ => return Err(PoseError::NotACircleImage),
    };
    let mut order: Vec<(f64, Vector3<f64>)> =
        (0..3).map(|i| (sign * eig.eigenvalues[i], eig.eigenvectors.column(i).into_owned())).collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (l1, l2, l3) = (order[0].0, order[1].0, order[2].0);
    if !(l2 > 0.0 && l3 < 0.0) {
        return Err(PoseError::NotACircleImage);
    }
    let e1 = order[0].1;
    let mut e3 = order[2].1;
    if e3.z < 0.0 {
        e3 = -e3;
    }
    let (p, q3) = ((l1 - l2).max(0.0).sqrt(), (l2 - l3).sqrt());
    let mut out = [CirclePose { centre: Vector3::zeros(), normal: Vector3::zeros(), distance: 0.0 }; 2];
    for (k, s) in [1.0, -1.0].into_iter().enumerate() {
        let n = (e1 * (s * p) + e3 * q3).normalize();
        out[k] = section(&q, &n, radius)?;
    }
    Ok(out)
}

/// The circle of radius `radius` in the cone's section by a plane of normal `n`.
fn section(q: &Matrix3<f64>, n: &Vector3<f64>, radius: f64) -> Result<CirclePose> {
    // An orthonormal basis (a, b) of the plane.
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let a = n.cross(&helper).normalize();
    let b = n.cross(&a);
    let basis = Matrix3::from_columns(&[a, b, *n]);
    let m = basis.transpose() * q * basis;
    let alpha = 0.5 * (m[(0, 0)] + m[(1, 1)]);
    let a2 = m.fixed_view::<2, 2>(0, 0).into_owned();
    let g = Vector2::new(m[(0, 2)], m[(1, 2)]);
    let a2_inv = a2.try_inverse().ok_or(PoseError::NotACircleImage)?;
    let uv = -a2_inv * g;
    let value = m[(2, 2)] + g.dot(&uv);
    let rho2 = -value / alpha;
    if !(rho2 > 0.0 && rho2.is_finite()) {
        return Err(PoseError::NotACircleImage);
    }
    let scale = radius / rho2.sqrt();
    let centre = (a * uv.x + b * uv.y + n) * scale;
    Ok(CirclePose { centre, normal: *n, distance: scale })
}

/// The angle between two unit vectors, radians.
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ellipse::fit_ellipse;
    use nalgebra::{Rotation3, Unit};

    /// Normalised image points of a circle of radius r about `centre` with normal `normal`.
    fn circle_image(centre: &Vector3<f64>, normal: &Vector3<f64>, r: f64, n: usize) -> Vec<Vector2<f64>> {
        let helper = if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let a = normal.cross(&helper).normalize();
        let b = normal.cross(&a);
        (0..n)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / n as f64;
                let p = centre + (a * t.cos() + b * t.sin()) * r;
                Vector2::new(p.x / p.z, p.y / p.z)
            })
            .collect()
    }

    fn tilted(axis: Vector3<f64>, deg: f64) -> Vector3<f64> {
        Rotation3::from_axis_angle(&Unit::new_normalize(axis), deg.to_radians()) * Vector3::z()
    }

    /// One of the two poses is the circle's, to rounding; the other is a different plane at a similar distance.
    #[test]
    fn one_of_the_two_poses_is_the_truth() {
        for (centre, normal, r) in [
            (Vector3::new(0.3, -0.2, 5.0), tilted(Vector3::new(1.0, 0.3, 0.0), 20.0), 0.3),
            (Vector3::new(-1.0, 0.5, 2.0), tilted(Vector3::new(-0.2, 1.0, 0.0), 50.0), 0.15),
            (Vector3::new(0.0, 0.0, 3.0), tilted(Vector3::new(0.0, 1.0, 0.0), 8.0), 0.1),
        ] {
            let fit = fit_ellipse(&circle_image(&centre, &normal, r, 60)).unwrap();
            let poses = circle_poses(&fit.conic, r).unwrap();
            let errs: Vec<f64> = poses.iter().map(|p| angle_between(&p.normal, &normal)).collect();
            let k = if errs[0] < errs[1] { 0 } else { 1 };
            assert!(errs[k] < 1e-7, "normal error {}", errs[k]);
            assert!((poses[k].centre - centre).norm() < 1e-7 * centre.norm(), "centre {:?}", poses[k].centre);
            assert!((poses[k].distance - normal.dot(&centre)).abs() < 1e-7);
            // The other branch: a plane facing away from the camera too, but another one.
            assert!(errs[1 - k] > 1e-3, "branches coincide: {errs:?}");
            assert!(poses[1 - k].normal.dot(&poses[1 - k].centre) > 0.0);
        }
    }

    /// Seen along its axis, the two branches coincide.
    #[test]
    fn frontal_circle_has_one_branch() {
        let centre = Vector3::new(0.0, 0.0, 4.0);
        let fit = fit_ellipse(&circle_image(&centre, &Vector3::z(), 0.5, 30)).unwrap();
        let poses = circle_poses(&fit.conic, 0.5).unwrap();
        for p in poses {
            assert!(angle_between(&p.normal, &Vector3::z()) < 1e-6);
            assert!((p.centre - centre).norm() < 1e-8);
        }
    }

    /// Seed 000's eqs. 9-12 on the cone of a circle: with the cone scaled so that its middle eigenvalue is `d^2`
    /// (|c| = 1), the other two are the roots of `x^2 - tau2 x - d^2 k^2` (the square root of eqs. 10-11 is
    /// `tau2^2 + 4 d^2 k^2`), and the paper's `d^2 = 1 / (r1 + r2 - r1 r2 - 1)`, `k^2 = -r1 r2 d^2` hold.
    #[test]
    fn seed000_eigenvalues() {
        let centre = Vector3::new(0.4, -0.3, 5.0);
        let normal = tilted(Vector3::new(1.0, 0.5, 0.0), 25.0);
        let r = 0.3;
        let fit = fit_ellipse(&circle_image(&centre, &normal, r, 50)).unwrap();
        // The paper's frame: M the foot of the perpendicular from the camera centre to the circle's axis.
        let m = centre - normal * normal.dot(&centre);
        let scale = m.norm();
        let (d, k) = (normal.dot(&centre).abs() / scale, r / scale);
        let mut ev: Vec<f64> = SymmetricEigen::new(fit.conic).eigenvalues.iter().copied().collect();
        if ev.iter().filter(|&&l| l > 0.0).count() == 1 {
            ev.iter_mut().for_each(|l| *l = -*l);
        }
        ev.sort_by(|a, b| b.total_cmp(a));
        let delta = ev[1] / (d * d);
        let (l2, l3) = (ev[0] / delta, ev[2] / delta);
        let tau2 = 1.0 + d * d - k * k;
        let root = (tau2 * tau2 + 4.0 * d * d * k * k).sqrt();
        assert!((l2 - 0.5 * (tau2 + root)).abs() < 1e-6, "{l2} vs {}", 0.5 * (tau2 + root));
        assert!((l3 - 0.5 * (tau2 - root)).abs() < 1e-6, "{l3} vs {}", 0.5 * (tau2 - root));
        let (r1, r2) = (ev[0] / ev[1], ev[2] / ev[1]);
        let d2 = 1.0 / (r1 + r2 - r1 * r2 - 1.0);
        assert!((d2 - d * d).abs() < 1e-6 * d * d);
        assert!((-r1 * r2 * d2 - k * k).abs() < 1e-6 * k * k);
    }

    #[test]
    fn not_a_circle_image_is_refused() {
        // A hyperbola's matrix and an imaginary ellipse's.
        let hyperbola = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        assert!(matches!(circle_poses(&hyperbola, 1.0), Err(PoseError::NotACircleImage)));
        let imaginary = Matrix3::identity();
        assert!(matches!(circle_poses(&imaginary, 1.0), Err(PoseError::NotACircleImage)));
        assert!(matches!(circle_poses(&Matrix3::zeros(), 1.0), Err(PoseError::NotACircleImage)));
        let ellipse = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -0.01);
        assert!(matches!(circle_poses(&ellipse, -1.0), Err(PoseError::NotACircleImage)));
        assert!(circle_poses(&ellipse, 1.0).is_ok());
    }
}
