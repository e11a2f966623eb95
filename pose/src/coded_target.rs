//! Seed 001's coded concentric target (chapter 4): the 6-DoF pose of a black disc with a concentric white inner
//! disc and white code dots on a ring between them, seen through any calibrated central camera.
//!
//! 1. **Contours**: the dark blobs of the image and their holes ([`crate::edges::find_blobs`] with
//!    [`BlobOptions::holes`]: Suzuki-Abe's two-level hierarchy, the seed's "hierarchy tree"), each border's
//!    pixels moved to the sub-pixel edge along the gradient. A blob cut by the image border is not used.
//! 2. **The ellipse classifier** ([`classify`]), on the sub-pixel edge points in pixels: seed 001's comparison of
//!    the contour's area `A_c` (the polygon of its points) with the area `A_e` of the ellipse inscribed in the
//!    contour's rotated rectangle of least area, `|A_c - A_e| / A_e < e_max = 0.11` (eq. 4.1 is printed signed,
//!    which accepts any contour smaller than its rectangle's ellipse: a star, a cross; the absolute value refuses
//!    them), plus the direct least-squares ellipse fit's RMS residual below [`CodedTargetOptions::max_residual`]
//!    of its semi-minor axis, and the seed's size check (a border of 30 pixels at least).
//! 3. **Pairing**: an elliptic blob (the outer circle) and a hole of it (the inner circle) near its centre whose
//!    area is `(inner_radius / outer_radius)^2` of the blob's within a factor of 2, elliptic (the fit's residual)
//!    once the edge points farther than three robust deviations are left out
//!    ([`crate::ellipse::fit_ellipse_robust`]: near a code dot, an edge profile may find the dot's edge). Both
//!    fitted again, robustly, in normalised image coordinates through the camera model
//!    ([`crate::circle::normalised_points`]), where a circle's image is exactly a conic whatever the lens.
//! 4. **The projected centre**, Kim et al.'s method (seed 001, section 4.7.1, eqs. 4.14-4.15): with the conics
//!    `Q_o`, `Q_i`, the eigenvalues of `H1 = Q_o^-1 Q_i` are proportional to `(1, 1, (r_i / r_o)^2)`, and for
//!    the **repeated** one `lambda`, `H2 = Q_o^-1 - lambda Q_i^-1` has rank one, proportional to `c c^T` with `c`
//!    the image of the centre ([`kim_centre`]; the seed's "closest to zero" is the single one, `(r_i / r_o)^2`,
//!    which does not give the centre; and `c` is `H2`'s dominant eigenvector, i.e. its third column normalised,
//!    not the means of its columns). The polar line of `c` with respect to `Q_o` is
//!    the target plane's vanishing line, so `Q_o c` is the plane's normal: of the outer circle's two poses
//!    ([`crate::circle::circle_poses`], the two-fold ambiguity), the one whose normal is nearer it is tried first.
//! 5. **The code and the roll** ([`read_code`]): for each of the two poses, the image sampled along the code ring
//!    (the circle of `code_radius` in that plane, projected through the camera) is correlated with the target's
//!    code (the seed's circular cross-correlation); the peak gives the roll, and the bits read at the slots'
//!    centres must be the target's code exactly, so a target of another code is never given the identity.
//! 6. **Refinement** ([`refine`]): Levenberg-Marquardt over the 6 parameters of `cam_from_target` (a planar PnP
//!    on conics): the Sampson distances (in normalised coordinates) of the outer and inner edge points to the
//!    images of the two circles under the pose, and the centres of the code dots' images (each dot's hole fitted
//!    with an ellipse) against the centres of the dots' projected conics. Both poses of step 4 are refined; the
//!    one with the smaller cost wins (the code dots' positions and the inner circle decide the ambiguity), and
//!    the code is read again on it. This replaces the seed's planar P3P (eqs. 4.3-4.13, which uses two opposite
//!    points of the outer contour) and its centre search by the spread of P3P distances (section 4.7.2).
//!
//! When no blob gives a pair, each elliptic hole of any blob is tried as the inner circle, the outer circle's edge
//! sought about its image scaled by `outer_radius / inner_radius` (`outer_from_inner`): at a global threshold
//! the black disc can merge with a dark surround through a thin margin of paper, or its ring break at blurred
//! gaps beside the dots, while the inner disc stays a hole.
//!
//! Several regions matching the target's code: not found (several targets). The target frame: origin at the
//! centre, `z` along the normal away from the camera's side, `x` towards code slot 0, `y = z x x`.

use std::time::Instant;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::camera::Camera;
use rigcal::geometry::{convex_hull, polygon_area};
use rigcal::imageio::GreyImage;

use crate::circle::{angle_between, circle_poses, normalised_points};
use crate::edges::{find_blobs, Blob, BlobOptions, Polarity};
use crate::ellipse::{fit_ellipse, fit_ellipse_robust, Ellipse};
use crate::target::CodedTarget;

/// The least fraction of a circle's edge points kept by the robust fits ([`fit_ellipse_robust`]).
pub const MIN_KEPT: f64 = 0.8;

/// Tuning of [`estimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CodedTargetOptions {
    /// The blob finder's options (dark blobs with their holes).
    pub blobs: BlobOptions,
    /// The classifier's tolerance on the relative area difference (seed 001: 0.11).
    pub e_max: f64,
    /// The classifier's largest RMS ellipse-fit residual, as a fraction of the semi-minor axis.
    pub max_residual: f64,
    /// Fewest border pixels of the outer contour (seed 001: 30).
    pub min_perimeter: usize,
    /// Smallest semi-minor / semi-major ratio of the outer ellipse (flatter: edge-on, refused).
    pub min_axis_ratio: f64,
    /// Samples along the code ring.
    pub code_samples: usize,
    /// Most code bits read wrong for the target to be taken (0: the code exactly).
    pub max_code_errors: usize,
    /// Least contrast along the code ring (grey levels) for it to be read.
    pub min_code_contrast: f64,
    /// Largest RMS residual of the refined pose, pixels (the normalised one times the image's scale at the target).
    pub max_rms_px: f64,
}

impl Default for CodedTargetOptions {
    fn default() -> Self {
        CodedTargetOptions {
            blobs: BlobOptions { polarity: Polarity::Dark, holes: true, min_boundary: 6, ..BlobOptions::default() },
            e_max: 0.11,
            max_residual: 0.08,
            min_perimeter: 30,
            min_axis_ratio: 0.15,
            code_samples: 360,
            max_code_errors: 0,
            min_code_contrast: 20.0,
            max_rms_px: 1.0,
        }
    }
}

/// The ellipse classifier's measures of one contour.
#[derive(Clone, Debug, PartialEq)]
pub struct EllipseTest {
    /// `|A_c - A_e| / A_e`: the contour's area against the area of the ellipse inscribed in its rotated rectangle
    /// of least area.
    pub area_error: f64,
    /// The ellipse fit's RMS residual over its semi-minor axis (infinite when no ellipse fits).
    pub residual: f64,
    /// The fitted ellipse (in the points' units), when one fits.
    pub ellipse: Option<Ellipse>,
    /// Whether both measures are within the tolerances.
    pub elliptic: bool,
}

/// Seed 001's ellipse classifier (section 4.4) on a closed contour's points, in order around it (see the
/// module's page): the absolute relative area difference below `e_max` and the fit residual below
/// `max_residual` of the semi-minor axis.
pub fn classify(points: &[Vector2<f64>], e_max: f64, max_residual: f64) -> EllipseTest {
    let refused = |area_error: f64| EllipseTest { area_error, residual: f64::INFINITY, ellipse: None, elliptic: false };
    if points.len() < 6 {
        return refused(f64::INFINITY);
    }
    let area = polygon_area(points).abs();
    let hull = convex_hull(points);
    let Some((w, h)) = min_area_rectangle(&hull) else { return refused(f64::INFINITY) };
    let ellipse_area = std::f64::consts::FRAC_PI_4 * w * h;
    let area_error = if ellipse_area > 0.0 { (area - ellipse_area).abs() / ellipse_area } else { f64::INFINITY };
    let Ok(ellipse) = fit_ellipse(points) else { return refused(area_error) };
    let residual = ellipse.rms_residual / ellipse.semi_minor;
    let elliptic = area_error < e_max && residual < max_residual;
    EllipseTest { area_error, residual, ellipse: Some(ellipse), elliptic }
}

/// The sides of the rotated rectangle of least area that holds a convex polygon (one side on one of its
/// edges); `None` for fewer than 3 vertices.
fn min_area_rectangle(hull: &[Vector2<f64>]) -> Option<(f64, f64)> {
    if hull.len() < 3 {
        return None;
    }
    let mut best: Option<(f64, f64, f64)> = None;
    for k in 0..hull.len() {
        let e = hull[(k + 1) % hull.len()] - hull[k];
        let len = e.norm();
        if !(len > 0.0) {
            continue;
        }
        let u = e / len;
        let v = Vector2::new(-u.y, u.x);
        let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for q in hull {
            let (a, b) = (q.dot(&u), q.dot(&v));
            umin = umin.min(a);
            umax = umax.max(a);
            vmin = vmin.min(b);
            vmax = vmax.max(b);
        }
        let (w, h) = (umax - umin, vmax - vmin);
        if best.is_none_or(|(area, ..)| w * h < area) {
            best = Some((w * h, w, h));
        }
    }
    best.map(|(_, w, h)| (w, h))
}

/// Kim et al.'s projected centre of two concentric circles from their images' conics (symmetric matrices, any
/// scale and sign, in the same image coordinates), as a point of those coordinates: the dominant eigenvector of
/// `Q_o^-1 - lambda Q_i^-1` for the repeated eigenvalue `lambda` of `Q_o^-1 Q_i` (the two nearest eigenvalues'
/// mean; see the module's page). `None` for singular conics, complex eigenvalues or a centre at infinity.
pub fn kim_centre(q_outer: &Matrix3<f64>, q_inner: &Matrix3<f64>) -> Option<Vector2<f64>> {
    let (qo, qi) = (q_outer / q_outer.norm(), q_inner / q_inner.norm());
    let (qo_inv, qi_inv) = (qo.try_inverse()?, qi.try_inverse()?);
    let ev = (qo_inv * qi).complex_eigenvalues();
    let lambda = repeated_eigenvalue(&[ev[0], ev[1], ev[2]])?;
    let h2 = qo_inv - qi_inv * lambda;
    let sym = (h2 + h2.transpose()) * 0.5;
    let eig = nalgebra::SymmetricEigen::new(sym);
    let k = (0..3).max_by(|&a, &b| eig.eigenvalues[a].abs().total_cmp(&eig.eigenvalues[b].abs()))?;
    let c = eig.eigenvectors.column(k);
    (c[2].abs() > 1e-12 * c.norm()).then(|| Vector2::new(c[0] / c[2], c[1] / c[2]))
}

/// The mean of the two nearest of three eigenvalues, when they are real (to a relative tolerance: noise splits
/// the repeated pair, possibly into a complex pair with a small imaginary part).
fn repeated_eigenvalue(ev: &[nalgebra::Complex<f64>; 3]) -> Option<f64> {
    let scale = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let &(a, b) = pairs.iter().min_by(|x, y| (ev[x.0] - ev[x.1]).norm().total_cmp(&(ev[y.0] - ev[y.1]).norm()))?;
    let mean = (ev[a] + ev[b]) * 0.5;
    (mean.im.abs() < 0.05 * scale).then_some(mean.re)
}

/// The code read along the code ring of a plane pose.
#[derive(Clone, Debug, PartialEq)]
pub struct CodeReading {
    /// The angle from the provisional `x0` towards `normal x x0` to the target's `x` (code slot 0), radians.
    pub roll: f64,
    /// The bits read at the slots' centres, slot 0 first.
    pub bits: Vec<u8>,
    /// How many differ from the target's code.
    pub errors: usize,
    /// The 90th minus the 10th percentile of the samples, grey levels.
    pub contrast: f64,
}

/// Reads the code of a target whose centre is `centre` and plane normal `normal` (camera frame): the image
/// sampled (bilinear) at `samples` points of the code ring, projected through the camera, correlated circularly
/// with the code's white dots, the roll at the peak (refined by a parabola), then each slot's bit: its samples'
/// mean within half a dot of its centre above the middle of the 10th and 90th percentiles. `x0` is any unit
/// vector in the plane (the roll is measured from it). `None` when the ring leaves the image or a point has no
/// projection.
pub fn read_code(
    camera: &Camera,
    image: &GreyImage,
    target: &CodedTarget,
    centre: &Vector3<f64>,
    normal: &Vector3<f64>,
    x0: &Vector3<f64>,
    samples: usize,
) -> Option<CodeReading> {
    let m = samples.max(4 * target.code.len());
    let y0 = normal.cross(x0);
    let (w, h) = (image.width as f64, image.height as f64);
    let mut values = Vec::with_capacity(m);
    for j in 0..m {
        let a = std::f64::consts::TAU * j as f64 / m as f64;
        let p = centre + (x0 * a.cos() + y0 * a.sin()) * target.code_radius;
        let px = camera.project(&p)?;
        if !(px.x >= 0.0 && px.y >= 0.0 && px.x <= w - 1.0 && px.y <= h - 1.0) {
            return None;
        }
        let v = image.bilinear(px.x, px.y);
        if !v.is_finite() {
            return None;
        }
        values.push(v);
    }
    let mut sorted = values.clone();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = (sorted[m / 10], sorted[(9 * m) / 10]);
    let contrast = hi - lo;
    let mid = 0.5 * (lo + hi);
    let s: Vec<f64> = values
        .iter()
        .map(|v| if contrast > 0.0 { ((v - mid) / (0.5 * contrast)).clamp(-1.5, 1.5) } else { 0.0 })
        .collect();
    // The code's reference signal at roll 0: +1 on a dot, -1 elsewhere; slot k at the angle -2 pi k / n.
    let n = target.code.len();
    let half = (target.dot_radius / target.code_radius).asin();
    let reference: Vec<f64> = (0..m)
        .map(|j| {
            let a = std::f64::consts::TAU * j as f64 / m as f64;
            let on_dot = target.dots().any(|k| {
                let d = a + std::f64::consts::TAU * k as f64 / n as f64;
                let d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                d.abs() <= half
            });
            if on_dot {
                1.0
            } else {
                -1.0
            }
        })
        .collect();
    // score[i]: the signal against the reference turned by i samples.
    let score: Vec<f64> = (0..m).map(|i| (0..m).map(|j| s[j] * reference[(j + m - i) % m]).sum()).collect();
    let peak = (0..m).max_by(|&a, &b| score[a].total_cmp(&score[b]))?;
    let (l, c, r) = (score[(peak + m - 1) % m], score[peak], score[(peak + 1) % m]);
    let denom = l - 2.0 * c + r;
    let offset = if denom < 0.0 { (0.5 * (l - r) / denom).clamp(-0.5, 0.5) } else { 0.0 };
    let roll = std::f64::consts::TAU * (peak as f64 + offset) / m as f64;
    let window = (0.5 * half * m as f64 / std::f64::consts::TAU).floor() as isize;
    let bits: Vec<u8> = (0..n)
        .map(|k| {
            let a = roll - std::f64::consts::TAU * k as f64 / n as f64;
            let j0 = (a / std::f64::consts::TAU * m as f64).round() as isize;
            let mean = (-window..=window).map(|d| s[(j0 + d).rem_euclid(m as isize) as usize]).sum::<f64>()
                / (2 * window + 1) as f64;
            u8::from(mean > 0.0)
        })
        .collect();
    let errors = bits.iter().zip(&target.code).filter(|(a, b)| a != b).count();
    Some(CodeReading { roll, bits, errors, contrast })
}

/// The measurements the refinement fits: edge points of the two circles and the code dots' centres, in
/// normalised image coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measurements {
    /// The outer circle's edge points.
    pub outer: Vec<Vector2<f64>>,
    /// The inner circle's edge points.
    pub inner: Vec<Vector2<f64>>,
    /// Code dots: the slot, the centre of the dot's fitted ellipse, and its weight (the square root of half its
    /// edge points: a centre counts as that many edge points).
    pub dots: Vec<(usize, Vector2<f64>, f64)>,
}

/// The residuals of a pose: the signed Sampson distances of the edge points to the circles' images, then the
/// weighted offsets of the dots' image centres (normalised coordinates). `None` when the plane passes through the
/// camera centre.
pub fn residuals(target: &CodedTarget, meas: &Measurements, pose: &Isometry3<f64>) -> Option<Vec<f64>> {
    let r = pose.rotation.to_rotation_matrix();
    let hmat = Matrix3::from_columns(&[
        r.matrix().column(0).into_owned(),
        r.matrix().column(1).into_owned(),
        pose.translation.vector,
    ]);
    let hinv = hmat.try_inverse()?;
    let circle = |radius: f64, at: [f64; 2]| -> Matrix3<f64> {
        let shift = Matrix3::new(1.0, 0.0, -at[0], 0.0, 1.0, -at[1], 0.0, 0.0, 1.0);
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -radius * radius));
        let m = shift * hinv;
        m.transpose() * c * m
    };
    let mut out = Vec::with_capacity(meas.outer.len() + meas.inner.len() + 2 * meas.dots.len());
    for (radius, points) in [(target.outer_radius, &meas.outer), (target.inner_radius, &meas.inner)] {
        let q = circle(radius, [0.0, 0.0]);
        for p in points {
            let x = Vector3::new(p.x, p.y, 1.0);
            let qx = q * x;
            let g = 2.0 * Vector2::new(qx.x, qx.y).norm();
            out.push(if g > 0.0 { x.dot(&qx) / g } else { 0.0 });
        }
    }
    for (slot, centre, weight) in &meas.dots {
        let q = circle(target.dot_radius, target.slot_centre(*slot));
        let a = q.fixed_view::<2, 2>(0, 0).into_owned();
        let c = a.try_inverse()? * -Vector2::new(q[(0, 2)], q[(1, 2)]);
        out.push(weight * (c.x - centre.x));
        out.push(weight * (c.y - centre.y));
    }
    Some(out)
}

/// Levenberg-Marquardt on [`residuals`] over the pose's 6 parameters (a rotation vector applied on the left and
/// the translation; forward-difference Jacobian), from `start`. Returns the pose and its cost (the residuals'
/// sum of squares); `None` when the start has no residuals.
pub fn refine(target: &CodedTarget, meas: &Measurements, start: &Isometry3<f64>) -> Option<(Isometry3<f64>, f64)> {
    let apply = |base: &Isometry3<f64>, d: &[f64; 6]| -> Isometry3<f64> {
        let rot = UnitQuaternion::from_scaled_axis(Vector3::new(d[0], d[1], d[2])) * base.rotation;
        Isometry3::from_parts(Translation3::from(base.translation.vector + Vector3::new(d[3], d[4], d[5])), rot)
    };
    let cost_of = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut pose = *start;
    let mut r = residuals(target, meas, &pose)?;
    let mut cost = cost_of(&r);
    let mut lambda = 1e-3;
    for _ in 0..30 {
        let scale = pose.translation.vector.norm().max(1e-3);
        let steps = [1e-7, 1e-7, 1e-7, 1e-7 * scale, 1e-7 * scale, 1e-7 * scale];
        let mut jac = vec![[0.0f64; 6]; r.len()];
        for (k, &h) in steps.iter().enumerate() {
            let mut d = [0.0; 6];
            d[k] = h;
            let rk = residuals(target, meas, &apply(&pose, &d))?;
            for (row, (a, b)) in jac.iter_mut().zip(rk.iter().zip(&r)) {
                row[k] = (a - b) / h;
            }
        }
        let mut jtj = nalgebra::Matrix6::<f64>::zeros();
        let mut jtr = nalgebra::Vector6::<f64>::zeros();
        for (row, res) in jac.iter().zip(&r) {
            let j = nalgebra::Vector6::from_row_slice(row);
            jtj += j * j.transpose();
            jtr += j * *res;
        }
        let mut improved = false;
        while lambda < 1e10 {
            let mut a = jtj;
            for k in 0..6 {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(delta) = a.cholesky().map(|c| c.solve(&-jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let d = [delta[0], delta[1], delta[2], delta[3], delta[4], delta[5]];
            let candidate = apply(&pose, &d);
            match residuals(target, meas, &candidate) {
                Some(rn) if cost_of(&rn) < cost => {
                    let new_cost = cost_of(&rn);
                    let small = cost - new_cost < 1e-12 * cost.max(1e-300);
                    pose = candidate;
                    r = rn;
                    cost = new_cost;
                    lambda = (lambda * 0.1).max(1e-9);
                    improved = !small;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    Some((pose, cost))
}

/// The estimate for one image.
#[derive(Clone, Debug, PartialEq)]
pub struct CodedTargetEstimate {
    /// Whether the target (with its code) was found.
    pub found: bool,
    /// The pose when found: takes target points into the camera frame.
    pub cam_from_target: Option<Isometry3<f64>>,
    /// Kim's projected centre, pixels (before the refinement).
    pub kim_centre_px: Option<Vector2<f64>>,
    /// The refined pose's image of the target's centre, pixels.
    pub centre_px: Option<Vector2<f64>>,
    /// The code read on the refined pose, slot 0 first.
    pub code: Option<Vec<u8>>,
    /// The refined pose's RMS residual, pixels (the normalised one times the image's scale at the target).
    pub rms_px: Option<f64>,
    /// The cost of the other branch of the two-fold ambiguity over the chosen one's, after both were refined
    /// (`None` when the other branch did not read the code).
    pub other_branch_cost_ratio: Option<f64>,
    /// How many code dots went into the refinement.
    pub dots_used: usize,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
    /// Time of the estimate, milliseconds (not counting the image's decoding).
    pub ms: f64,
}

impl CodedTargetEstimate {
    fn not_found(warnings: Vec<String>, start: Instant) -> Self {
        CodedTargetEstimate {
            found: false,
            cam_from_target: None,
            kim_centre_px: None,
            centre_px: None,
            code: None,
            rms_px: None,
            other_branch_cost_ratio: None,
            dots_used: 0,
            warnings,
            ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// A target found in one pair of contours.
struct Solution {
    pose: Isometry3<f64>,
    kim_px: Option<Vector2<f64>>,
    code: Vec<u8>,
    rms_px: f64,
    other_ratio: Option<f64>,
    dots: usize,
    warnings: Vec<String>,
}

/// Why a pair of contours is not the target.
enum Refusal {
    /// Its geometry does not give a pose (the fits, the conics).
    Geometry,
    /// A code was read but it is not the target's.
    WrongCode(Vec<u8>),
    /// No code could be read (too little contrast, the ring out of the image).
    NoCode,
    /// The refined pose does not fit the contours.
    Residual(f64),
}

/// Estimates the target's pose in one image. Never fails: a missing, cut, edge-on target or one of another code
/// gives `found: false` and a warning.
pub fn estimate(
    camera: &Camera,
    image: &GreyImage,
    target: &CodedTarget,
    opts: &CodedTargetOptions,
) -> CodedTargetEstimate {
    let start = Instant::now();
    let blobs = find_blobs(image, &opts.blobs);
    let ratio = (target.inner_radius / target.outer_radius).powi(2);
    let (mut cut, mut edge_on, mut pairs) = (0usize, 0usize, 0usize);
    let mut solutions: Vec<Solution> = Vec::new();
    let mut wrong_codes: Vec<Vec<u8>> = Vec::new();
    let (mut no_code, mut bad_fit) = (0usize, Vec::new());
    for blob in &blobs {
        if blob.boundary.len() < opts.min_perimeter || blob.holes.is_empty() {
            continue;
        }
        let test = classify(&blob.edges, opts.e_max, opts.max_residual);
        let Some(outer_px) = test.ellipse.filter(|_| test.elliptic) else { continue };
        if blob.touches_border {
            cut += 1;
            continue;
        }
        if outer_px.semi_minor < opts.min_axis_ratio * outer_px.semi_major {
            edge_on += 1;
            continue;
        }
        let outer_area = std::f64::consts::PI * outer_px.semi_major * outer_px.semi_minor;
        // The inner circle: the hole nearest the outer's centre with about the expected area, elliptic once the
        // edge points that found a code dot's edge instead are left out (the code and the fit check it further).
        let inner = blob
            .holes
            .iter()
            .enumerate()
            .filter_map(|(k, hole)| {
                let (e, _) = fit_ellipse_robust(&hole.edges, MIN_KEPT)?;
                let area = std::f64::consts::PI * e.semi_major * e.semi_minor / outer_area;
                let offset = (e.centre - outer_px.centre).norm();
                (e.rms_residual < opts.max_residual * e.semi_minor
                    && offset < 0.25 * outer_px.semi_minor
                    && area > 0.5 * ratio
                    && area < 2.0 * ratio)
                    .then_some((k, offset))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((inner_k, _)) = inner else { continue };
        pairs += 1;
        match solve(camera, image, target, blob, inner_k, opts) {
            Ok(s) => solutions.push(s),
            Err(Refusal::WrongCode(bits)) => wrong_codes.push(bits),
            Err(Refusal::NoCode) => no_code += 1,
            Err(Refusal::Residual(rms)) => bad_fit.push(rms),
            Err(Refusal::Geometry) => {}
        }
    }
    // No pair: the outer contour may be lost at every threshold (the disc merged with a dark surround through a
    // thin margin, or its ring broken by blurred gaps beside the dots) while the inner disc is still a hole.
    if solutions.is_empty() && wrong_codes.is_empty() {
        for blob in &blobs {
            for (k, hole) in blob.holes.iter().enumerate() {
                let Some(outer) = outer_from_inner(image, target, hole, opts) else { continue };
                let seeded =
                    Blob { boundary: Vec::new(), edges: outer, touches_border: false, holes: blob.holes.clone() };
                pairs += 1;
                match solve(camera, image, target, &seeded, k, opts) {
                    Ok(s) => solutions.push(s),
                    Err(Refusal::WrongCode(bits)) => wrong_codes.push(bits),
                    Err(Refusal::NoCode) => no_code += 1,
                    Err(Refusal::Residual(rms)) => bad_fit.push(rms),
                    Err(Refusal::Geometry) => {}
                }
            }
        }
    }
    let mut warnings = Vec::new();
    if cut > 0 {
        warnings.push(format!("{cut} elliptic contour(s) with holes cut by the image border left out"));
    }
    if edge_on > 0 {
        warnings.push(format!("{edge_on} elliptic contour(s) too flat (seen nearly edge-on) left out"));
    }
    for bits in &wrong_codes {
        warnings.push(format!("a coded target with code {bits:?}, not the target's {:?}: left out", target.code));
    }
    if no_code > 0 {
        warnings.push(format!("{no_code} pair(s) of concentric ellipses whose code could not be read"));
    }
    for rms in &bad_fit {
        warnings.push(format!("a pair of concentric ellipses with the code, whose pose fits them to {rms:.2} px only"));
    }
    if solutions.len() > 1 {
        warnings.push(format!("{} targets with the code in view", solutions.len()));
        return CodedTargetEstimate::not_found(warnings, start);
    }
    let Some(s) = solutions.pop() else {
        if pairs == 0 {
            warnings.push("no pair of concentric ellipses (the target's outer and inner circles) found".into());
        }
        return CodedTargetEstimate::not_found(warnings, start);
    };
    warnings.extend(s.warnings);
    let centre_px = camera.project(&s.pose.translation.vector);
    CodedTargetEstimate {
        found: true,
        cam_from_target: Some(s.pose),
        kim_centre_px: s.kim_px,
        centre_px,
        code: Some(s.code),
        rms_px: Some(s.rms_px),
        other_branch_cost_ratio: s.other_ratio,
        dots_used: s.dots,
        warnings,
        ms: start.elapsed().as_secs_f64() * 1e3,
    }
}

/// The outer circle's edge points found from an inner circle's hole: the hole (elliptic once its outliers are
/// left out, a semi-minor axis of 3 px at least and not edge-on) scaled about its centre by `outer_radius /
/// inner_radius` predicts the outer edge at 72 points (the perspective moves it by a fraction of a pixel at the
/// target's sizes), and each point's sub-pixel edge ([`crate::edges::subpixel_edge`]) within 2 px of the
/// prediction is kept. `None` when a prediction leaves the image (a cut target) or fewer than 80 % are found.
fn outer_from_inner(
    image: &GreyImage,
    target: &CodedTarget,
    hole: &Blob,
    opts: &CodedTargetOptions,
) -> Option<Vec<Vector2<f64>>> {
    if hole.edges.len() < 12 {
        return None;
    }
    let (e, _) = fit_ellipse_robust(&hole.edges, MIN_KEPT)?;
    if !(e.semi_minor >= 3.0
        && e.semi_minor >= opts.min_axis_ratio * e.semi_major
        && e.rms_residual < opts.max_residual * e.semi_minor)
    {
        return None;
    }
    let scale = target.outer_radius / target.inner_radius;
    let (w, h) = (image.width as f64, image.height as f64);
    let n = 72;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let q = e.point(std::f64::consts::TAU * i as f64 / n as f64);
        let p = e.centre + (q - e.centre) * scale;
        if !(p.x >= 4.0 && p.y >= 4.0 && p.x <= w - 5.0 && p.y <= h - 5.0) {
            return None;
        }
        let found = crate::edges::subpixel_edge(image, p.x.round() as i32, p.y.round() as i32, opts.blobs.min_contrast);
        if let Some(edge) = found.filter(|edge| (edge - p).norm() <= 2.0) {
            out.push(edge);
        }
    }
    (out.len() * 5 >= n * 4).then_some(out)
}

/// The image's scale at a point of the camera frame: pixels per unit of normalised coordinates (`fx` for a
/// pinhole at the image's centre), from the projections of the point and of a point beside it; 1 when either has
/// no projection.
fn pixels_per_normalised(camera: &Camera, point: &Vector3<f64>) -> f64 {
    let step = 1e-4;
    match (camera.project(point), camera.project(&(point + Vector3::new(step * point.z, 0.0, 0.0)))) {
        (Some(a), Some(b)) if (b - a).norm().is_finite() && (b - a).norm() > 0.0 => (b - a).norm() / step,
        _ => 1.0,
    }
}

/// The pose from one pair of contours (steps 3 to 6 of the module's page).
fn solve(
    camera: &Camera,
    image: &GreyImage,
    target: &CodedTarget,
    blob: &Blob,
    inner_k: usize,
    opts: &CodedTargetOptions,
) -> Result<Solution, Refusal> {
    let hole = &blob.holes[inner_k];
    let (outer_pts, _) = normalised_points(camera, &blob.edges);
    let (inner_pts, _) = normalised_points(camera, &hole.edges);
    let (outer, outer_pts) = fit_ellipse_robust(&outer_pts, MIN_KEPT).ok_or(Refusal::Geometry)?;
    let (inner, inner_pts) = fit_ellipse_robust(&inner_pts, MIN_KEPT).ok_or(Refusal::Geometry)?;
    let kim = kim_centre(&outer.conic, &inner.conic);
    let kim_px = kim.and_then(|c| camera.project(&Vector3::new(c.x, c.y, 1.0)));
    let branches = circle_poses(&outer.conic, target.outer_radius).map_err(|_| Refusal::Geometry)?;
    // The vanishing line of the plane is the polar of the centre: its normal is Q_o c.
    let kim_normal = kim.map(|c| {
        let n = outer.conic * Vector3::new(c.x, c.y, 1.0);
        if n.dot(&Vector3::new(c.x, c.y, 1.0)) < 0.0 {
            -n.normalize()
        } else {
            n.normalize()
        }
    });
    let mut order = [0usize, 1];
    if let Some(n) = kim_normal {
        if angle_between(&branches[1].normal, &n) < angle_between(&branches[0].normal, &n) {
            order = [1, 0];
        }
    }
    let mut meas = Measurements { outer: outer_pts, inner: inner_pts, dots: Vec::new() };
    let mut refined: Vec<(Isometry3<f64>, f64, usize)> = Vec::new();
    let mut wrong: Option<Vec<u8>> = None;
    for &b in &order {
        let c = branches[b];
        let start = match plane_pose(camera, image, target, &c.centre, &c.normal, opts) {
            Ok(p) => p,
            Err(bits) => {
                if wrong.is_none() {
                    wrong = bits;
                }
                continue;
            }
        };
        meas.dots = dot_measurements(camera, target, blob, inner_k, &start);
        let Some((pose, cost)) = refine(target, &meas, &start) else { continue };
        refined.push((pose, cost, meas.dots.len()));
    }
    refined.sort_by(|a, b| a.1.total_cmp(&b.1));
    let Some(&(pose, cost, dots)) = refined.first() else {
        return Err(wrong.map_or(Refusal::NoCode, Refusal::WrongCode));
    };
    let other_ratio = refined.get(1).map(|o| o.1 / cost.max(1e-300));
    let count = meas.outer.len() + meas.inner.len() + 2 * dots;
    let rms_px = (cost / count.max(1) as f64).sqrt() * pixels_per_normalised(camera, &pose.translation.vector);
    if !(rms_px <= opts.max_rms_px) {
        return Err(Refusal::Residual(rms_px));
    }
    // The code again on the refined pose: its roll must agree and its bits be the target's.
    let n: Vector3<f64> = pose.rotation * Vector3::z();
    let x: Vector3<f64> = pose.rotation * Vector3::x();
    let check =
        read_code(camera, image, target, &pose.translation.vector, &n, &x, opts.code_samples).ok_or(Refusal::NoCode)?;
    if check.errors > opts.max_code_errors {
        return Err(Refusal::WrongCode(check.bits));
    }
    let mut warnings = Vec::new();
    let wrapped = (check.roll + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if wrapped.abs() > std::f64::consts::PI / target.code.len() as f64 {
        warnings.push(format!(
            "the code read on the refined pose is turned by {:.1} degrees from its x axis",
            wrapped.to_degrees()
        ));
    }
    if let Some(r) = other_ratio {
        if r < 1.5 {
            let other_n: Vector3<f64> = refined[1].0.rotation * Vector3::z();
            if angle_between(&n, &other_n) > 2f64.to_radians() {
                warnings.push(format!(
                    "the two planes of the circle's ambiguity fit nearly as well (cost ratio {r:.2}); the better one is given"
                ));
            }
        }
    }
    Ok(Solution { pose, kim_px, code: check.bits, rms_px, other_ratio, dots, warnings })
}

/// A plane pose (centre, normal) completed by the roll the code gives: the pose, or the bits read when they are
/// not the target's code (`None`: no code read).
fn plane_pose(
    camera: &Camera,
    image: &GreyImage,
    target: &CodedTarget,
    centre: &Vector3<f64>,
    normal: &Vector3<f64>,
    opts: &CodedTargetOptions,
) -> Result<Isometry3<f64>, Option<Vec<u8>>> {
    // The camera's x projected on the plane (or its y, for a plane seen along x).
    let helper = if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let x0 = (helper - normal * normal.dot(&helper)).normalize();
    let reading = read_code(camera, image, target, centre, normal, &x0, opts.code_samples).ok_or(None)?;
    // A ring of one colour (all dots or none: no target's code, which needs both) is no code read.
    if reading.contrast < opts.min_code_contrast || reading.bits.iter().all(|&b| b == reading.bits[0]) {
        return Err(None);
    }
    if reading.errors > opts.max_code_errors {
        return Err(Some(reading.bits));
    }
    let y0 = normal.cross(&x0);
    let x = x0 * reading.roll.cos() + y0 * reading.roll.sin();
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, normal.cross(&x), *normal]));
    Ok(Isometry3::from_parts(Translation3::from(*centre), UnitQuaternion::from_rotation_matrix(&rot)))
}

/// The code dots seen as holes of the blob: each dot slot's projected centre under `pose`, matched with the
/// nearest hole (not the inner circle's) within a third of the slots' spacing in the image, the hole's edge
/// points fitted with an ellipse in normalised coordinates.
fn dot_measurements(
    camera: &Camera,
    target: &CodedTarget,
    blob: &Blob,
    inner_k: usize,
    pose: &Isometry3<f64>,
) -> Vec<(usize, Vector2<f64>, f64)> {
    let project = |xy: [f64; 2]| camera.project(&(pose * Point3::new(xy[0], xy[1], 0.0)).coords);
    let spacing = match (project(target.slot_centre(0)), project(target.slot_centre(1))) {
        (Some(a), Some(b)) => (a - b).norm(),
        _ => return Vec::new(),
    };
    let centroids: Vec<Option<Vector2<f64>>> = blob
        .holes
        .iter()
        .map(|h| {
            (h.edges.len() >= 6).then(|| h.edges.iter().fold(Vector2::zeros(), |a, p| a + p) / h.edges.len() as f64)
        })
        .collect();
    let mut out = Vec::new();
    for slot in target.dots() {
        let Some(predicted) = project(target.slot_centre(slot)) else { continue };
        let best = centroids
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != inner_k)
            .filter_map(|(k, c)| c.map(|c| (k, (c - predicted).norm())))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, d)) = best else { continue };
        if d > spacing / 3.0 {
            continue;
        }
        let (pts, _) = normalised_points(camera, &blob.holes[k].edges);
        let Ok(e) = fit_ellipse(&pts) else { continue };
        if e.rms_residual > 0.1 * e.semi_minor {
            continue;
        }
        out.push((slot, e.centre, (pts.len() as f64 / 2.0).sqrt()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_conic(radius: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -radius * radius))
    }

    /// Concentric circles seen through a homography: Kim's centre with the repeated eigenvalue is the image of
    /// the centre to rounding; the eigenvalues are proportional to (1, 1, (r_i / r_o)^2), so the seed's "closest
    /// to zero" is the wrong one; the seed's "means of the columns" of H2 is not the centre either.
    #[test]
    fn kim_centre_is_the_image_of_the_centre() {
        let pose = crate::scene::target_pose(0.6, -0.4, 1.1, Vector3::new(0.3, -0.2, 2.0));
        let r = pose.rotation.to_rotation_matrix();
        let h = Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            pose.translation.vector,
        ]);
        let hinv = h.try_inverse().unwrap();
        let image = |c: Matrix3<f64>| hinv.transpose() * c * hinv;
        let (qo, qi) = (image(circle_conic(0.14)) * 3.7, image(circle_conic(0.07)) * -0.2);
        let c = kim_centre(&qo, &qi).unwrap();
        let truth = pose.translation.vector / pose.translation.vector.z;
        assert!((c - truth.xy()).norm() < 1e-9, "{c:?} vs {truth:?}");
        // The eigenvalues of Q_o^-1 Q_i: two equal, the third (r_i / r_o)^2 = 1/4 of them: the one closest to zero
        // is the single one, and it does not give the centre.
        let mut ev: Vec<f64> = (qo.try_inverse().unwrap() * qi).complex_eigenvalues().iter().map(|l| l.re).collect();
        ev.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        assert!((ev[1] - ev[2]).abs() < 1e-9 * ev[1].abs(), "{ev:?}");
        assert!((ev[0] / ev[1] - 0.25).abs() < 1e-9, "{ev:?}");
        let closest = qo.try_inverse().unwrap() - qi.try_inverse().unwrap() * ev[0];
        let eig = nalgebra::SymmetricEigen::new(closest);
        let k = (0..3).max_by(|&a, &b| eig.eigenvalues[a].abs().total_cmp(&eig.eigenvalues[b].abs())).unwrap();
        let v = eig.eigenvectors.column(k);
        assert!((Vector2::new(v[0] / v[2], v[1] / v[2]) - truth.xy()).norm() > 1e-2, "closest to zero works?");
        let ev = [ev[1], ev[1], ev[0]];
        // H2's column means (the seed's "first guess") are not the centre.
        let h2 = qo.try_inverse().unwrap() - qi.try_inverse().unwrap() * ev[0];
        let mean_x = h2.column(0).sum() / 3.0;
        assert!((mean_x - truth.x).abs() > 1e-3, "column mean {mean_x} vs {}", truth.x);
        // The third column normalised is.
        assert!((h2[(0, 2)] / h2[(2, 2)] - truth.x).abs() < 1e-9);
    }

    /// Seed 001's eq. 3.15 as printed: its F lacks a final -1. With the -1 the conic vanishes on the ellipse and is
    /// proportional to the fit's conic.
    #[test]
    fn eq_3_15_needs_minus_one() {
        let (a, b, x0, y0, th) = (40.0f64, 15.0f64, 120.0f64, -35.0f64, 0.4f64);
        let (c, s) = (th.cos(), th.sin());
        let ca = (c / a).powi(2) + (s / b).powi(2);
        let cb = 2.0 * c * s * (1.0 / (a * a) - 1.0 / (b * b));
        let cc = (c / b).powi(2) + (s / a).powi(2);
        let cd = 2.0 * s * (y0 * c - x0 * s) / (b * b) - 2.0 * c * (x0 * c + y0 * s) / (a * a);
        let ce = -2.0 * c * (y0 * c - x0 * s) / (b * b) - 2.0 * s * (x0 * c + y0 * s) / (a * a);
        let f_printed = ((x0 * c + y0 * s) / a).powi(2) + ((y0 * c - x0 * s) / b).powi(2);
        let e = Ellipse {
            centre: Vector2::new(x0, y0),
            semi_major: a,
            semi_minor: b,
            angle: th,
            conic: Matrix3::zeros(),
            rms_residual: 0.0,
        };
        let points: Vec<Vector2<f64>> = (0..12).map(|k| e.point(k as f64 * 0.5)).collect();
        let value =
            |f: f64, p: &Vector2<f64>| ca * p.x * p.x + cb * p.x * p.y + cc * p.y * p.y + cd * p.x + ce * p.y + f;
        for p in &points {
            assert!(value(f_printed - 1.0, p).abs() < 1e-9, "{}", value(f_printed - 1.0, p));
            assert!((value(f_printed, p) - 1.0).abs() < 1e-9);
        }
        let fit = fit_ellipse(&points).unwrap();
        let m = Matrix3::new(ca, cb / 2.0, cd / 2.0, cb / 2.0, cc, ce / 2.0, cd / 2.0, ce / 2.0, f_printed - 1.0);
        let m = m / m.norm();
        assert!((m - fit.conic).norm() < 1e-6 || (m + fit.conic).norm() < 1e-6);
    }

    #[test]
    fn area_classifier_on_exact_shapes() {
        let ellipse: Vec<Vector2<f64>> = (0..200)
            .map(|k| k as f64 * std::f64::consts::TAU / 200.0)
            .map(|t| Vector2::new(30.0 * t.cos(), 9.0 * t.sin()))
            .collect();
        let t = classify(&ellipse, 0.11, 0.05);
        assert!(t.elliptic && t.area_error < 0.01, "{t:?}");
        let mut square = Vec::new();
        for k in 0..50 {
            let s = k as f64 / 50.0;
            square.extend([
                Vector2::new(s, 0.0),
                Vector2::new(1.0, s),
                Vector2::new(1.0 - s, 1.0),
                Vector2::new(0.0, 1.0 - s),
            ]);
        }
        // Ordered around the square.
        let mut sq: Vec<Vector2<f64>> = Vec::new();
        for side in 0..4 {
            sq.extend(square.iter().skip(side).step_by(4));
        }
        let t = classify(&sq, 0.11, 0.05);
        assert!(!t.elliptic && (t.area_error - (4.0 / std::f64::consts::PI - 1.0)).abs() < 0.01, "{t:?}");
        // A star (smaller than its rectangle's ellipse): eq. 4.1 signed would accept it.
        let star: Vec<Vector2<f64>> = (0..400)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 400.0;
                let r = 20.0 * (1.0 + 0.3 * (5.0 * t).cos());
                Vector2::new(r * t.cos(), r * t.sin())
            })
            .collect();
        let t = classify(&star, 0.11, 0.05);
        assert!(!t.elliptic, "{t:?}");
    }
}
