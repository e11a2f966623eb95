//! Seed 003's LED-ring estimator (section 2): the pose of a helicopter from the circle its rotor-tip LEDs trace
//! during one exposure and its tail LED, through any calibrated camera (the paper's is `equiangular`, eq. 3).
//!
//! 0. Colour (the paper's section 2.1): the ring is cyan, the tail LED red. [`colour_scores`] turns the red,
//!    green and blue planes into the paper's cyan score `1.5 b + 0.5 g - 2 r` and red score `2 r - g - b`
//!    (clamped at 0), the images [`estimate`] takes; a grey image serves as both (the tail LED is then the
//!    brightest blob other than the ring, and is lost where it overlaps the ring's trace).
//! 1. Blobs of the ring image ([`crate::edges::find_blobs`]); the ring is the elliptic blob (its boundary pixels
//!    fitted in normalised coordinates, RMS residual below [`LedRingOptions::max_rough_residual`] of the
//!    semi-minor axis) with the longest boundary (not the largest axis: an arc of a broken trace fits a larger
//!    ellipse): the LEDs are the scene's main light sources (the paper's assumption 1).
//! 2. The trace's centre line: at [`LedRingOptions::samples`] points of the ellipse, projected to pixels through
//!    the camera, the ridge's sub-pixel centre across the trace ([`crate::edges::ridge_offset`], along the
//!    normal of the projected ellipse); those points unprojected and fitted again, twice. Fitting the centre
//!    line, not the blob's outline, keeps the trace's width out of the radius.
//! 3. The circle's two poses ([`crate::circle::circle_poses`]) with the ring's radius. Seed 003's eq. 5 (the
//!    cone's coefficients) is replaced by the cone's eigen-decomposition; only its `a` and `g` are right as
//!    printed.
//! 4. The tail LED: the brightest spot of the tail image ([`brightest_spot`]), or with one image for both the
//!    brightest blob other than the ring; its intensity-weighted centroid. For each of the two poses, the yaw
//!    about the normal that puts the tail LED's projection nearest that centroid (a scan in 1-degree steps, then
//!    a golden-section refinement); the pose and yaw with the smaller pixel distance win. This reprojection search
//!    replaces the paper's eqs. 10-12 (inconsistent as printed) and also decides the two-fold ambiguity; when
//!    both planes fit the tail LED, their residuals less than [`AMBIGUOUS_TAIL_PX`] apart (the tail's predicted
//!    paths over the yaw cross where it is seen), the nearer is given with a warning. With no
//!    tail LED, or one farther than [`LedRingOptions::max_tail_px`] from every prediction, the pose is returned
//!    without yaw (`yaw_known: false`, its `x` the camera's `x` projected on the plane, the first of the two
//!    planes) and flagged; temporal continuity (the previous frame's plane) is the caller's to add.

use std::time::Instant;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::camera::Camera;
use rigcal::imageio::GreyImage;

use crate::circle::{circle_poses, normalised_points, CirclePose};
use crate::edges::{find_blobs, ridge_offset, Blob, BlobOptions};
use crate::ellipse::{fit_ellipse, Ellipse};
use crate::target::LedRingTarget;

/// Tuning of [`estimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LedRingOptions {
    /// The blob finder's options (bright LEDs on a darker scene).
    pub blobs: BlobOptions,
    /// Largest RMS residual of the ring's first fit (its boundary pixels), as a fraction of the semi-minor axis.
    pub max_rough_residual: f64,
    /// Largest RMS residual of the centre-line fit, as a fraction of the semi-minor axis.
    pub max_residual: f64,
    /// Smallest semi-minor / semi-major ratio (an edge-on ring does not give its plane).
    pub min_axis_ratio: f64,
    /// Points sampled along the ring for its centre line.
    pub samples: usize,
    /// Half length of the profiles across the trace, pixels.
    pub ridge_half: f64,
    /// Largest distance between the tail LED and its best prediction, pixels, beyond the tail LED's own radius.
    pub max_tail_px: f64,
    /// Least height of the tail LED's peak over its surround in its own image (the red score), grey levels.
    pub min_tail_contrast: f64,
}

impl Default for LedRingOptions {
    fn default() -> Self {
        LedRingOptions {
            blobs: BlobOptions { min_boundary: 8, ..BlobOptions::default() },
            max_rough_residual: 0.12,
            max_residual: 0.03,
            min_axis_ratio: 0.1,
            samples: 180,
            ridge_half: 4.0,
            max_tail_px: 4.0,
            min_tail_contrast: 50.0,
        }
    }
}

/// The estimate for one image.
#[derive(Clone, Debug, PartialEq)]
pub struct LedRingEstimate {
    /// Whether the ring was found.
    pub found: bool,
    /// The pose when found (without a known yaw when `yaw_known` is false).
    pub cam_from_target: Option<Isometry3<f64>>,
    /// Whether the tail LED gave the yaw (and chose between the two planes).
    pub yaw_known: bool,
    /// The ring's two poses, the chosen one first, when found.
    pub ring: Option<[CirclePose; 2]>,
    /// The ring's ellipse (centre line) in normalised coordinates, when found.
    pub ellipse: Option<Ellipse>,
    /// The tail LED's pixel distance to its prediction at the chosen pose, when used (the fit's tolerance is
    /// [`LedRingOptions::max_tail_px`] plus the LED's radius in the image).
    pub tail_px: Option<f64>,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
    /// Time of the estimate, milliseconds (without decoding the image).
    pub ms: f64,
}

/// Two planes whose tail-LED residuals differ by less than this (pixels) are not told apart.
pub const AMBIGUOUS_TAIL_PX: f64 = 1.0;

/// The pose of the ring's frame for a plane pose and a yaw: `z` the normal, `x` the reference direction turned by
/// `yaw` about it.
fn frame(pose: &CirclePose, yaw: f64) -> Isometry3<f64> {
    let n = pose.normal;
    // Reference x: the camera's x projected on the plane (or its y when x is along the normal).
    let mut x0 = Vector3::x() - n * n.x;
    if x0.norm() < 1e-6 {
        x0 = Vector3::y() - n * n.y;
    }
    let x0 = x0.normalize();
    let y0 = n.cross(&x0);
    let x = x0 * yaw.cos() + y0 * yaw.sin();
    let y = n.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, n]));
    Isometry3::from_parts(Translation3::from(pose.centre), UnitQuaternion::from_rotation_matrix(&rot))
}

/// Whether a spot at pixel `c` of radius `r` pixels touches the ring's trace (the circle of `radius` at `pose`,
/// the trace [`TRACE_HALF_WIDTH`] to each side).
fn tail_on_trace(camera: &Camera, pose: &CirclePose, radius: f64, c: &Vector2<f64>, r: f64) -> bool {
    let f = frame(pose, 0.0);
    let half = TRACE_HALF_WIDTH * camera.params.first().copied().unwrap_or(0.0) / pose.centre.norm().max(1e-9);
    (0..180).any(|k| {
        let a = std::f64::consts::TAU * k as f64 / 180.0;
        let p = f * nalgebra::Point3::new(radius * a.cos(), radius * a.sin(), 0.0);
        camera.project(&p.coords).is_some_and(|q| (q - c).norm() <= r + half)
    })
}

/// Half the width of the rotor tips' trace, metres (seed 003's LEDs draw a band about 2 cm wide).
pub const TRACE_HALF_WIDTH: f64 = 0.01;

/// The tail LED's predicted pixel for a plane pose and a yaw.
fn tail_pixel(camera: &Camera, pose: &CirclePose, yaw: f64, tail: &Vector3<f64>) -> Option<Vector2<f64>> {
    camera.project(&(frame(pose, yaw) * nalgebra::Point3::from(*tail)).coords)
}

/// The yaw that brings the tail LED's prediction nearest `observed`, and that distance in pixels.
fn best_yaw(camera: &Camera, pose: &CirclePose, tail: &Vector3<f64>, observed: &Vector2<f64>) -> Option<(f64, f64)> {
    let dist = |yaw: f64| tail_pixel(camera, pose, yaw, tail).map_or(f64::INFINITY, |p| (p - observed).norm());
    let step = 1f64.to_radians();
    let (mut best_yaw, mut best) = (0.0, f64::INFINITY);
    for k in 0..360 {
        let yaw = k as f64 * step;
        let d = dist(yaw);
        if d < best {
            (best_yaw, best) = (yaw, d);
        }
    }
    if !best.is_finite() {
        return None;
    }
    // Golden-section search on [best - step, best + step].
    let (mut a, mut b) = (best_yaw - step, best_yaw + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (dist(c), dist(d));
    for _ in 0..40 {
        if fc < fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - g * (b - a);
            fc = dist(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + g * (b - a);
            fd = dist(d);
        }
    }
    let yaw = 0.5 * (a + b);
    let d = dist(yaw);
    (d <= best).then_some((yaw, d)).or(Some((best_yaw, best)))
}

/// The intensity-weighted centroid of a blob (its boundary's bounding box grown by 2 px, the excess over the
/// box border's lowest value), and the summed excess.
fn blob_centroid(img: &GreyImage, blob: &Blob) -> Option<(Vector2<f64>, f64)> {
    let (w, h) = (img.width as i32, img.height as i32);
    let (mut u0, mut v0, mut u1, mut v1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for p in &blob.boundary {
        (u0, v0, u1, v1) = (u0.min(p[0]), v0.min(p[1]), u1.max(p[0]), v1.max(p[1]));
    }
    let (u0, v0, u1, v1) = ((u0 - 2).max(0), (v0 - 2).max(0), (u1 + 2).min(w - 1), (v1 + 2).min(h - 1));
    if u1 < u0 || v1 < v0 {
        return None;
    }
    let mut base = f64::INFINITY;
    for u in u0..=u1 {
        base = base.min(img.at(u as usize, v0 as usize) as f64).min(img.at(u as usize, v1 as usize) as f64);
    }
    for v in v0..=v1 {
        base = base.min(img.at(u0 as usize, v as usize) as f64).min(img.at(u1 as usize, v as usize) as f64);
    }
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    for v in v0..=v1 {
        for u in u0..=u1 {
            let e = (img.at(u as usize, v as usize) as f64 - base).max(0.0);
            sw += e;
            su += e * u as f64;
            sv += e * v as f64;
        }
    }
    (sw > 0.0 && sw.is_finite()).then(|| (Vector2::new(su / sw, sv / sw), sw))
}

/// The brightest spot of an image: the intensity-weighted centroid of the excess over a quarter of the way from
/// the local base (the lowest value on the border of a 25-pixel box about the brightest pixel) to the peak, over
/// the 8-connected region above that level around the brightest pixel (at most [`MAX_SPOT_PIXELS`]), and that
/// excess's sum and the region's radius (`sqrt(pixels / pi)`); `None` when the peak stands less than
/// `min_contrast` above the base.
pub fn brightest_spot(img: &GreyImage, min_contrast: f64) -> Option<(Vector2<f64>, f64, f64)> {
    let (w, h) = (img.width, img.height);
    let (k, &peak) = img.data.iter().enumerate().filter(|(_, v)| v.is_finite()).max_by(|a, b| a.1.total_cmp(b.1))?;
    let (pu, pv) = ((k % w) as i64, (k / w) as i64);
    let at = |u: i64, v: i64| img.at(u.clamp(0, w as i64 - 1) as usize, v.clamp(0, h as i64 - 1) as usize) as f64;
    let mut base = f64::INFINITY;
    for d in -12..=12 {
        base = base.min(at(pu + d, pv - 12)).min(at(pu + d, pv + 12)).min(at(pu - 12, pv + d)).min(at(pu + 12, pv + d));
    }
    let peak = peak as f64;
    if !(peak - base >= min_contrast) {
        return None;
    }
    let level = base + 0.25 * (peak - base);
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![(pu, pv)];
    seen.insert((pu, pv));
    while let Some((u, v)) = stack.pop() {
        let e = img.at(u as usize, v as usize) as f64 - level;
        sw += e;
        su += e * u as f64;
        sv += e * v as f64;
        for (du, dv) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (nu, nv) = (u + du, v + dv);
            if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 || seen.len() >= MAX_SPOT_PIXELS {
                continue;
            }
            if img.at(nu as usize, nv as usize) as f64 > level && seen.insert((nu, nv)) {
                stack.push((nu, nv));
            }
        }
    }
    let radius = (seen.len() as f64 / std::f64::consts::PI).sqrt();
    (sw > 0.0).then(|| (Vector2::new(su / sw, sv / sw), sw, radius))
}

/// Most pixels of a spot measured by [`brightest_spot`].
pub const MAX_SPOT_PIXELS: usize = 4096;

/// The ring's centre line: ridge centres across the trace at points of `ellipse` (normalised coordinates),
/// unprojected, fitted again.
fn refine_centre_line(camera: &Camera, img: &GreyImage, ellipse: &Ellipse, opts: &LedRingOptions) -> Option<Ellipse> {
    let mut points = Vec::with_capacity(opts.samples);
    let delta = 1e-3;
    let to_pixel = |p: Vector2<f64>| camera.project(&Vector3::new(p.x, p.y, 1.0));
    for k in 0..opts.samples {
        let t = std::f64::consts::TAU * k as f64 / opts.samples as f64;
        let (Some(q), Some(qa), Some(qb)) =
            (to_pixel(ellipse.point(t)), to_pixel(ellipse.point(t - delta)), to_pixel(ellipse.point(t + delta)))
        else {
            continue;
        };
        let tangent = qb - qa;
        if !(tangent.norm() > 0.0) {
            continue;
        }
        let normal = Vector2::new(-tangent.y, tangent.x).normalize();
        if let Some(off) = ridge_offset(img, &q, &normal, opts.ridge_half, opts.blobs.min_contrast) {
            points.push(q + normal * off);
        }
    }
    let (normalised, _) = normalised_points(camera, &points);
    fit_ellipse(&normalised).ok()
}

/// The paper's colour scores of red, green and blue planes: cyan `1.5 b + 0.5 g - 2 r` and red `2 r - g - b`,
/// each clamped at 0 (section 2.1; its thresholds `tau_c`, `tau_r` are Otsu's here, [`crate::edges`]).
pub fn colour_scores(planes: &[GreyImage; 3]) -> (GreyImage, GreyImage) {
    let [r, g, b] = planes;
    let mut cyan = GreyImage::new(r.width, r.height, 0.0);
    let mut red = GreyImage::new(r.width, r.height, 0.0);
    for i in 0..r.data.len().min(g.data.len()).min(b.data.len()) {
        let (rv, gv, bv) = (r.data[i], g.data[i], b.data[i]);
        cyan.data[i] = (1.5 * bv + 0.5 * gv - 2.0 * rv).max(0.0);
        red.data[i] = (2.0 * rv - gv - bv).max(0.0);
    }
    (cyan, red)
}

/// Whether three planes are one grey image.
pub fn is_grey(planes: &[GreyImage; 3]) -> bool {
    planes[0].data == planes[1].data && planes[1].data == planes[2].data
}

/// Estimates the helicopter's pose in one image: `ring` the image in which the ring's LEDs are bright (the cyan
/// score, or a grey image), `tail` the one in which the tail LED is (the red score; `None`: the same image as
/// `ring`). Never fails: no ring, an edge-on ring or a ring cut by the border gives `found: false` and a
/// warning; a missing tail LED gives the pose without yaw, flagged.
pub fn estimate(
    camera: &Camera,
    ring_image: &GreyImage,
    tail_image: Option<&GreyImage>,
    target: &LedRingTarget,
    opts: &LedRingOptions,
) -> LedRingEstimate {
    let image = ring_image;
    let start = Instant::now();
    let mut warnings = Vec::new();
    let not_found = |warnings: Vec<String>| LedRingEstimate {
        found: false,
        cam_from_target: None,
        yaw_known: false,
        ring: None,
        ellipse: None,
        tail_px: None,
        warnings,
        ms: start.elapsed().as_secs_f64() * 1e3,
    };
    let blobs = find_blobs(image, &opts.blobs);
    // The ring: the elliptic blob with the largest axis.
    let mut ring: Option<(usize, Ellipse)> = None;
    let mut cut = false;
    // The boxes (pixels) of every elliptic blob: another one at least half the chosen one's size whose box does not
    // overlap the chosen one's is another ring (an LED or a lamp in view is a far smaller spot; pieces of a ring
    // broken into arcs lie within its box). Pixels, not normalised coordinates, which stretch towards a wide
    // lens's border.
    let mut elliptic = Vec::new();
    let bbox = |b: &Blob| {
        let (mut lo, mut hi) = ([i32::MAX; 2], [i32::MIN; 2]);
        for p in &b.boundary {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    };
    let size = |(lo, hi): ([i32; 2], [i32; 2])| (hi[0] - lo[0]).max(hi[1] - lo[1]);
    for (i, blob) in blobs.iter().enumerate() {
        let pixels: Vec<Vector2<f64>> = blob.boundary.iter().map(|p| Vector2::new(p[0] as f64, p[1] as f64)).collect();
        let (points, _) = normalised_points(camera, &pixels);
        let Ok(e) = fit_ellipse(&points) else { continue };
        if e.rms_residual > opts.max_rough_residual * e.semi_minor {
            continue;
        }
        elliptic.push(bbox(blob));
        if ring.as_ref().is_none_or(|(r, _)| blob.boundary.len() > blobs[*r].boundary.len()) {
            cut = blob.touches_border;
            ring = Some((i, e));
        }
    }
    if let Some((r, _)) = &ring {
        let (lo, hi) = bbox(&blobs[*r]);
        let apart = |(l, h): &([i32; 2], [i32; 2])| (0..2).any(|k| h[k] < lo[k] || l[k] > hi[k]);
        let others = elliptic.iter().filter(|b| 2 * size(**b) >= size((lo, hi)) && apart(b)).count();
        if others > 0 {
            warnings.push(format!(
                "several ring-like traces in view ({} elliptic blobs at least half the ring's size apart from it): \
                 the largest is taken",
                others + 1
            ));
        }
    }
    let Some((ring_index, rough)) = ring else {
        warnings.push("no LED ring found".to_string());
        return not_found(warnings);
    };
    if cut {
        warnings.push("the LED ring is cut by the image border".to_string());
        return not_found(warnings);
    }
    let mut ellipse = rough;
    for _ in 0..2 {
        match refine_centre_line(camera, image, &ellipse, opts) {
            Some(e) => ellipse = e,
            None => {
                warnings.push("the LED ring's trace has no clear centre line".to_string());
                return not_found(warnings);
            }
        }
    }
    if ellipse.rms_residual > opts.max_residual * ellipse.semi_minor {
        warnings.push(format!(
            "the LED ring is not elliptic (residual {:.1} % of its minor axis)",
            100.0 * ellipse.rms_residual / ellipse.semi_minor
        ));
        return not_found(warnings);
    }
    if ellipse.semi_minor < opts.min_axis_ratio * ellipse.semi_major {
        warnings.push("the LED ring is seen nearly edge-on".to_string());
        return not_found(warnings);
    }
    let Ok(poses) = circle_poses(&ellipse.conic, target.radius) else {
        warnings.push("the LED ring's ellipse is not the image of a circle in front of the camera".to_string());
        return not_found(warnings);
    };
    // The tail LED: the brightest other blob away from the ring.
    let tail = Vector3::from(target.tail_led);
    // The tail LED's centroid and radius (pixels): a spot partly covered by the ring's trace (where the colours mix)
    // moves its centroid by up to about its radius, which widens the tolerance of its fit.
    let tail_blob: Option<(Vector2<f64>, f64)> = match tail_image {
        // Its own image: the brightest spot (a global threshold misses an LED of a few pixels in a noisy image).
        Some(t) => brightest_spot(t, opts.min_tail_contrast).map(|(c, _, r)| (c, r)),
        // The ring's image: the brightest blob other than the ring.
        None => blobs
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != ring_index)
            .filter_map(|(_, b)| blob_centroid(image, b))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(c, weight)| (c, (weight / 255.0 / std::f64::consts::PI).sqrt())),
    };
    let tolerance = opts.max_tail_px + tail_blob.map_or(0.0, |t| t.1);
    let mut choice: Option<(usize, f64, f64)> = None;
    let mut residuals = [f64::INFINITY; 2];
    if let Some((observed, _)) = tail_blob {
        for (b, pose) in poses.iter().enumerate() {
            if let Some((yaw, d)) = best_yaw(camera, pose, &tail, &observed) {
                residuals[b] = d;
                if choice.is_none_or(|(_, _, bd)| d < bd) {
                    choice = Some((b, yaw, d));
                }
            }
        }
    }
    // Both planes can put the tail LED where it is seen (its predicted paths over the yaw cross there): then the
    // two residuals differ by less than [`AMBIGUOUS_TAIL_PX`].
    // A tail spot on the ring's trace has its centroid pulled by up to its radius: the two planes are then told
    // apart only by more than that radius.
    let margin = match tail_blob {
        Some((c, r)) if tail_on_trace(camera, &poses[0], target.radius, &c, r) => AMBIGUOUS_TAIL_PX.max(r),
        _ => AMBIGUOUS_TAIL_PX,
    };
    let (lo, hi) = (residuals[0].min(residuals[1]), residuals[0].max(residuals[1]));
    if hi <= tolerance
        && hi - lo < margin
        && crate::circle::angle_between(&poses[0].normal, &poses[1].normal) > 2f64.to_radians()
    {
        warnings.push(
            "both of the ring's planes fit the tail LED: the plane and the yaw are ambiguous (the one nearer is given)"
                .to_string(),
        );
    }
    let (branch, yaw, tail_px, yaw_known) = match (tail_blob, choice) {
        (None, _) => {
            warnings.push("no tail LED: pose without yaw, and the ring's two planes are not told apart".to_string());
            (0, 0.0, None, false)
        }
        (Some(_), Some((b, yaw, d))) if d <= tolerance => (b, yaw, Some(d), true),
        (Some(_), c) => {
            warnings.push(format!(
                "the tail LED fits no pose (nearest prediction {:.1} px away): pose without yaw, the ring's two planes not told apart",
                c.map_or(f64::INFINITY, |c| c.2)
            ));
            (0, 0.0, None, false)
        }
    };
    LedRingEstimate {
        found: true,
        cam_from_target: Some(frame(&poses[branch], yaw)),
        yaw_known,
        ring: Some([poses[branch], poses[1 - branch]]),
        ellipse: Some(ellipse),
        tail_px,
        warnings,
        ms: start.elapsed().as_secs_f64() * 1e3,
    }
}
