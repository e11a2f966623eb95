//! Seed 002's pipe (sections 4.1 to 4.3, issue 14): a cylinder of known colour, radius and length seen by a
//! calibrated stereo rig (or one camera), its axis from the planes back-projected through its contour lines and
//! its centre from a visible end.
//!
//! Per image ([`detect`]):
//! 1. Grey-world colour restoration (the paper's eq. 1): each channel scaled by `max(mean) / mean`, the means
//!    over the unmasked pixels.
//! 2. HSV regions: on a 4x4-block mean image, the pixels whose restored hue, saturation and value are the
//!    pipe's ([`PipeOptions`]); the largest 4-connected region is the region of interest, its moments give the
//!    dominant orientation `a` (the paper matches it with a histogram of edge segments; here the contour lines
//!    themselves are fitted, so the moments' orientation only has to be near).
//! 3. The borders: across `a`, every `station_step` pixels, the profile of an edge channel (the restored
//!    colour projected on the difference between the pipe's mean colour and its surround's, scaled so that the
//!    step is 1) is sampled at full resolution; the steepest rise and fall near the region's extent are the
//!    edge points (sub-pixel by a parabola). A limb in shadow is then found outside them: a step to the dim
//!    limb's own edge where it is 8 grey levels or more, and a step-or-ramp model fitted to each border's mean
//!    profile (`limb_shift`). Each point is unprojected through the camera model and the two lines are fitted
//!    on normalised coordinates (robustly: the least median of squares, then total least squares on the
//!    inliers), never on raw pixels of a distorting lens.
//! 4. The terminal edges: an end is visible when the region does not reach the image border or the mask there;
//!    its outline is sampled along `a` (the outermost fall of the edge channel) and unprojected to rays.
//!
//! The geometry ([`measure`], in the rig frame, the left camera's): each contour line `l` (normalised
//! coordinates, the pipe on its positive side) back-projects to the plane `l . p = 0` of its camera, which is
//! tangent to the cylinder; the axis lies at distance `radius` from each of them, on the pipe's side:
//! `n_i . p - rho = -n_i . t_i` for unit `n_i` in the rig frame (the correction of eqs. 2 and 6, which
//! as printed intersect the tangent planes), `rho` the apparent radius tied to the known one with a weight. The
//! axis direction is the right singular vector of the stacked normals with the smallest singular value (eq. 5),
//! its point the least-squares solution with `d . p = 0`; a single line that disagrees with the others is left
//! out. An
//! end's outline ray grazes the end's rim: it meets the infinite cylinder at the rim and once more beyond the
//! end, so the rim's axial position is the root of the ray-cylinder quadratic on the pipe's side; the roots of
//! all of an end's rays (both cameras) give the end (median, then the mean of the inliers) and the centre is
//! `length / 2` inwards (eqs. 3 and 7). Without a visible end the measurement is the axis only.
//!
//! The pipe frame: origin at the centre, `y` along the axis, `z` the component of gravity ("down") across the
//! axis (the paper's inertial sensor), `x = y x z`; `y` is signed so that it points to the camera's right
//! (`y . x_cam > 0`) or, for an axis across the image's columns, away from the camera.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::camera::Camera;
use rigcal::imageio::GreyImage;

use crate::cable::regions;
use crate::pipe_scene::pipe_rotation;

/// Options of [`detect`] and [`measure`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipeOptions {
    /// The pipe's hue range after restoration, degrees (yellow: 15 to 75; grey world turns a shaded yellow orange);
    /// a range whose first bound is the larger wraps through 0 (red: `(340, 20)`).
    pub hue_deg: (f64, f64),
    /// Least restored saturation, 0..1.
    pub min_saturation: f64,
    /// Least restored value, 0..255.
    pub min_value: f64,
    /// Fewest 4x4 blocks of the region of interest.
    pub min_blocks: usize,
    /// Distance between the border profiles, pixels.
    pub station_step: f64,
    /// Least steepness of an edge point (edge-channel step per pixel; the pipe's step is 1).
    pub min_slope: f64,
    /// Fewest inlier points of a contour line.
    pub min_line_points: usize,
    /// Weight of the known radius against the tangent planes in [`measure`] (metres of plane distance per
    /// metre of radius).
    pub radius_weight: f64,
}

impl Default for PipeOptions {
    fn default() -> Self {
        PipeOptions {
            hue_deg: (15.0, 75.0),
            min_saturation: 0.35,
            min_value: 25.0,
            min_blocks: 30,
            station_step: 4.0,
            min_slope: 0.12,
            min_line_points: 12,
            radius_weight: 0.3,
        }
    }
}

/// A line `n . (x, y, 1) = 0` in normalised image coordinates, `n.x^2 + n.y^2 = 1`, the pipe on its positive
/// side; it is also the normal of its back-projected plane through the camera's centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageLine {
    /// The coefficients.
    pub n: Vector3<f64>,
    /// Inlier points of its fit.
    pub points: usize,
    /// RMS distance of the inliers, normalised units.
    pub rms: f64,
}

impl ImageLine {
    /// Hessian normal form `(theta, rho)`: `x cos theta + y sin theta = rho` (with the pipe on the side of
    /// larger `rho`).
    pub fn hessian(&self) -> (f64, f64) {
        (self.n.y.atan2(self.n.x), -self.n.z)
    }

    /// The line of a Hessian normal form.
    pub fn from_hessian(theta: f64, rho: f64, points: usize, rms: f64) -> Self {
        ImageLine { n: Vector3::new(theta.cos(), theta.sin(), -rho), points, rms }
    }
}

/// One end of the pipe's image.
#[derive(Clone, Debug, PartialEq)]
pub struct EndOutline {
    /// The ray (unit, camera frame) through the region's extreme at this end.
    pub rough: Vector3<f64>,
    /// Whether the end is in view (not at the image border or the mask).
    pub visible: bool,
    /// Rays through the end's outline points (unit, camera frame), when visible.
    pub rays: Vec<Vector3<f64>>,
}

/// What [`detect`] finds in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewLines {
    /// The two contour lines (the pipe's long borders), when found.
    pub borders: Option<[ImageLine; 2]>,
    /// The region's two ends (along its orientation: decreasing, increasing).
    pub ends: Option<[EndOutline; 2]>,
    /// The region's centroid ray (unit, camera frame).
    pub centre_ray: Option<Vector3<f64>>,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

impl ViewLines {
    fn empty(why: &str) -> Self {
        ViewLines { borders: None, ends: None, centre_ray: None, warnings: vec![why.to_string()] }
    }
}

const BLOCK: usize = 4;

/// RGB (0..255) to hue (degrees), saturation (0..1), value (0..255).
fn hsv(c: [f64; 3]) -> (f64, f64, f64) {
    let max = c[0].max(c[1]).max(c[2]);
    let min = c[0].min(c[1]).min(c[2]);
    let delta = max - min;
    if max <= 0.0 || delta <= 0.0 {
        return (0.0, 0.0, max);
    }
    let h = if max == c[0] {
        60.0 * ((c[1] - c[2]) / delta).rem_euclid(6.0)
    } else if max == c[1] {
        60.0 * ((c[2] - c[0]) / delta + 2.0)
    } else {
        60.0 * ((c[0] - c[1]) / delta + 4.0)
    };
    (h, delta / max, max)
}

/// The normalised coordinates of a pixel through the camera (`None` behind it or outside the model).
fn normalised(camera: &Camera, px: Vector2<f64>) -> Option<Vector2<f64>> {
    let d = camera.unproject(&px)?.direction;
    (d.z > 1e-9).then(|| Vector2::new(d.x / d.z, d.y / d.z))
}

/// The unit ray of a pixel (`None` outside the model or not finite).
fn ray(camera: &Camera, px: Vector2<f64>) -> Option<Vector3<f64>> {
    camera.unproject(&px).map(|r| r.direction).filter(|d| d.iter().all(|x| x.is_finite()))
}

/// The total least-squares line of `pts` (`n . (x, y, 1) = 0`, unit normal) and its RMS distance.
fn tls_line(pts: &[Vector2<f64>]) -> Option<(Vector3<f64>, f64)> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let c = pts.iter().sum::<Vector2<f64>>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    // The normal is the eigenvector of the smaller eigenvalue of the scatter matrix.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let normal = Vector2::new(-theta.sin(), theta.cos());
    let line = Vector3::new(normal.x, normal.y, -normal.dot(&c));
    let rms = (pts.iter().map(|p| (normal.dot(p) + line.z).powi(2)).sum::<f64>() / n).sqrt();
    rms.is_finite().then_some((line, rms))
}

/// A robust line through `pts`: the least median of squares over pairs, then total least squares on the points
/// within 3 robust sigmas (at least `floor`), twice.
fn robust_line(pts: &[Vector2<f64>], floor: f64, min_points: usize) -> Option<(Vector3<f64>, usize, f64)> {
    if pts.len() < min_points.max(2) {
        return None;
    }
    let m = pts.len();
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let mut resid = vec![0.0; m];
    let pairs = 60.min(m * (m - 1) / 2);
    for k in 0..pairs {
        // Deterministic pairs spread over the points: one from each half, strides coprime-ish.
        let i = (k * 7) % (m / 2).max(1);
        let j = m / 2 + (k * 13) % (m - m / 2);
        if i == j {
            continue;
        }
        let (p, q) = (pts[i], pts[j]);
        let d = q - p;
        let len = d.norm();
        if len <= 0.0 {
            continue;
        }
        let normal = Vector2::new(-d.y, d.x) / len;
        let line = Vector3::new(normal.x, normal.y, -normal.dot(&p));
        for (r, x) in resid.iter_mut().zip(pts) {
            *r = (normal.dot(x) + line.z).abs();
        }
        resid.select_nth_unstable_by(m / 2, f64::total_cmp);
        let med = resid[m / 2];
        if best.is_none_or(|(b, _)| med < b) {
            best = Some((med, line));
        }
    }
    let (med, mut line) = best?;
    let mut tol = (3.0 * 1.4826 * med).max(floor);
    let mut out = None;
    for _ in 0..2 {
        let inl: Vec<Vector2<f64>> =
            pts.iter().copied().filter(|p| (line.x * p.x + line.y * p.y + line.z).abs() <= tol).collect();
        if inl.len() < min_points {
            return None;
        }
        let (l, rms) = tls_line(&inl)?;
        line = l;
        tol = (3.0 * rms).max(floor);
        out = Some((line, inl.len(), rms));
    }
    out
}

/// The edge channel's value at a pixel: the restored colour projected on `w` (bilinear), `None` outside the
/// image or on a hidden pixel.
struct Channel<'a> {
    planes: &'a [GreyImage; 3],
    w: [f32; 3],
    hidden: Option<&'a [bool]>,
}

impl Channel<'_> {
    /// The three planes at a pixel (bilinear), `None` outside the image or next to a hidden pixel.
    fn colour(&self, u: f64, v: f64) -> Option<[f32; 3]> {
        let p = &self.planes[0];
        let (wd, ht) = (p.width, p.height);
        if !(u >= 0.0 && v >= 0.0 && u <= (wd - 1) as f64 && v <= (ht - 1) as f64) {
            return None;
        }
        let (u0, v0) = ((u as usize).min(wd - 2), (v as usize).min(ht - 2));
        let k = v0 * wd + u0;
        if self.hidden.is_some_and(|h| h[k] || h[k + 1] || h[k + wd] || h[k + wd + 1]) {
            return None;
        }
        let (fu, fv) = ((u - u0 as f64) as f32, (v - v0 as f64) as f32);
        Some(self.planes.each_ref().map(|plane| {
            let d = &plane.data;
            let top = d[k] + fu * (d[k + 1] - d[k]);
            let bot = d[k + wd] + fu * (d[k + wd + 1] - d[k + wd]);
            top + fv * (bot - top)
        }))
    }

    fn at(&self, u: f64, v: f64) -> Option<f64> {
        let c = self.colour(u, v)?;
        Some(c.iter().zip(self.w).map(|(c, w)| c * w).sum::<f32>() as f64)
    }

    /// Samples at `origin + i dir`, `i = 0..n`.
    fn profile(&self, origin: Vector2<f64>, dir: Vector2<f64>, n: usize) -> Vec<Option<f64>> {
        (0..n).map(|i| self.at(origin.x + dir.x * i as f64, origin.y + dir.y * i as f64)).collect()
    }
}

/// The sub-pixel position (samples) of the steepest slope of sign `sign` in `prof[lo..hi]`, and its slope.
fn steepest(prof: &[Option<f64>], lo: usize, hi: usize, sign: f64) -> Option<(f64, f64)> {
    let slope = |i: usize| -> Option<f64> {
        if i == 0 || i + 1 >= prof.len() {
            return None;
        }
        Some(sign * (prof[i + 1]? - prof[i - 1]?) / 2.0)
    };
    let mut best: Option<(usize, f64)> = None;
    for i in lo.max(1)..hi.min(prof.len().saturating_sub(1)) {
        if let Some(s) = slope(i) {
            if best.is_none_or(|(_, b)| s > b) {
                best = Some((i, s));
            }
        }
    }
    let (i, s) = best?;
    let (a, c) = (slope(i - 1)?, slope(i + 1)?);
    let den = a - 2.0 * s + c;
    let off = if den < 0.0 { (0.5 * (a - c) / den).clamp(-0.5, 0.5) } else { 0.0 };
    Some((i as f64 + off, s))
}

/// The pipe's contour lines and ends in one image (`planes`: red, green, blue, 0..255; `hidden`: pixels to ignore,
/// the arm's mask). Never fails: a pipe not seen is returned without borders, with a warning.
pub fn detect(camera: &Camera, planes: &[GreyImage; 3], hidden: Option<&[bool]>, opts: &PipeOptions) -> ViewLines {
    let (w, h) = (planes[0].width, planes[0].height);
    if w < 4 * BLOCK || h < 4 * BLOCK || planes.iter().any(|p| p.width != w || p.height != h) {
        return ViewLines::empty("no pipe: the image is too small or its planes disagree");
    }
    if hidden.is_some_and(|m| m.len() != w * h) {
        return ViewLines::empty("no pipe: the mask is not the image's size");
    }
    // 4x4-block means and their hidden flags.
    let (lw, lh) = (w / BLOCK, h / BLOCK);
    let mut low = vec![[0f64; 3]; lw * lh];
    let mut low_hidden = vec![false; lw * lh];
    for by in 0..lh {
        for bx in 0..lw {
            let mut acc = [0f32; 3];
            let mut hid = false;
            for y in by * BLOCK..(by + 1) * BLOCK {
                let row = y * w + bx * BLOCK;
                for (a, p) in acc.iter_mut().zip(planes.iter()) {
                    *a += p.data[row..row + BLOCK].iter().sum::<f32>();
                }
                if let Some(m) = hidden {
                    hid |= m[row..row + BLOCK].iter().any(|&x| x);
                }
            }
            let k = by * lw + bx;
            low[k] = acc.map(|a| a as f64 / (BLOCK * BLOCK) as f64);
            low_hidden[k] = hid;
        }
    }
    // Grey world (eq. 1).
    let mut mean = [0f64; 3];
    let mut count = 0usize;
    for (c, &hid) in low.iter().zip(&low_hidden) {
        if !hid {
            for k in 0..3 {
                mean[k] += c[k];
            }
            count += 1;
        }
    }
    if count == 0 {
        return ViewLines::empty("no pipe: the whole image is masked");
    }
    let mean = mean.map(|m| m / count as f64);
    let top = mean[0].max(mean[1]).max(mean[2]);
    if !(top > 1.0) {
        return ViewLines::empty("no pipe: the image is black");
    }
    let gain = mean.map(|m| top / m.max(top * 1e-3));
    let restored = |c: &[f64; 3]| [c[0] * gain[0], c[1] * gain[1], c[2] * gain[2]];
    // HSV regions.
    let mask: Vec<bool> = low
        .iter()
        .zip(&low_hidden)
        .map(|(c, &hid)| {
            let (hh, s, v) = hsv(restored(c));
            let (lo, hi) = opts.hue_deg;
            // A range with lo > hi wraps through 0 (red).
            let hue_ok = if lo <= hi { hh >= lo && hh <= hi } else { hh >= lo || hh <= hi };
            !hid && hue_ok && s >= opts.min_saturation && v >= opts.min_value
        })
        .collect();
    let found = regions(&mask, lw, lh);
    let Some(roi) = found.first().filter(|r| r.len() >= opts.min_blocks) else {
        return ViewLines::empty("no pipe: no region of the pipe's colour large enough");
    };
    let mut warnings = vec![];
    if found.get(1).is_some_and(|r| r.len() * 3 > roi.len()) {
        warnings.push("several regions of the pipe's colour: the largest was taken".to_string());
    }
    // Moments in full-resolution pixels.
    let centre_of = |k: usize| {
        let (bx, by) = (k % lw, k / lw);
        Vector2::new((bx * BLOCK) as f64 + 1.5, (by * BLOCK) as f64 + 1.5)
    };
    let n_roi = roi.len() as f64;
    let c = roi.iter().map(|&k| centre_of(k)).sum::<Vector2<f64>>() / n_roi;
    let (mut mxx, mut mxy, mut myy) = (0.0, 0.0, 0.0);
    for &k in roi {
        let d = centre_of(k) - c;
        mxx += d.x * d.x;
        mxy += d.x * d.y;
        myy += d.y * d.y;
    }
    let theta = 0.5 * (2.0 * mxy).atan2(mxx - myy);
    let a = Vector2::new(theta.cos(), theta.sin());
    let nrm = Vector2::new(-a.y, a.x);
    // Extent across `a` in bins along it.
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for &k in roi {
        let t = (centre_of(k) - c).dot(&a);
        tmin = tmin.min(t);
        tmax = tmax.max(t);
    }
    let bin = BLOCK as f64;
    let nbins = (((tmax - tmin) / bin).floor() as usize) + 1;
    let mut across = vec![(f64::INFINITY, f64::NEG_INFINITY); nbins];
    for &k in roi {
        let d = centre_of(k) - c;
        let b = (((d.dot(&a) - tmin) / bin).floor() as usize).min(nbins - 1);
        let o = d.dot(&nrm);
        across[b] = (across[b].0.min(o), across[b].1.max(o));
    }
    // The edge channel: restored colour on (pipe mean - surround mean), the step scaled to 1.
    let mut inside = vec![false; lw * lh];
    for &k in roi {
        inside[k] = true;
    }
    let (mut cp, mut cb, mut nb) = ([0f64; 3], [0f64; 3], 0usize);
    for &k in roi {
        let r = restored(&low[k]);
        for i in 0..3 {
            cp[i] += r[i] / n_roi;
        }
    }
    for &k in roi {
        let (bx, by) = ((k % lw) as isize, (k / lw) as isize);
        for (dx, dy) in [(-3, 0), (3, 0), (0, -3), (0, 3), (-2, -2), (2, 2), (-2, 2), (2, -2)] {
            let (x, y) = (bx + dx, by + dy);
            if x < 0 || y < 0 || x >= lw as isize || y >= lh as isize {
                continue;
            }
            let j = y as usize * lw + x as usize;
            if !inside[j] && !low_hidden[j] {
                let r = restored(&low[j]);
                for i in 0..3 {
                    cb[i] += r[i];
                }
                nb += 1;
            }
        }
    }
    if nb == 0 {
        return ViewLines::empty("no pipe: the region has no surround");
    }
    let diff: Vector3<f64> =
        Vector3::new(cp[0] - cb[0] / nb as f64, cp[1] - cb[1] / nb as f64, cp[2] - cb[2] / nb as f64);
    let contrast = diff.norm_squared();
    if !(contrast > 100.0) {
        return ViewLines::empty("no pipe: too little contrast with its surround");
    }
    let channel_of = |diff: Vector3<f64>| {
        let wv = diff / diff.norm_squared();
        Channel { planes, w: [(wv.x * gain[0]) as f32, (wv.y * gain[1]) as f32, (wv.z * gain[2]) as f32], hidden }
    };
    let channel = channel_of(diff);
    // Each border's own channel: the pipe's colour next to it against the surround's beyond it (by day the
    // underside is dark, by night both limbs fade: one projection for the whole pipe would blur one of them).
    let block_at = |p: Vector2<f64>| -> Option<usize> {
        let (bx, by) = ((p.x + 0.5) / bin - 0.5, (p.y + 0.5) / bin - 0.5);
        if bx < 0.0 || by < 0.0 || bx > (lw - 1) as f64 || by > (lh - 1) as f64 {
            return None;
        }
        let k = by.round() as usize * lw + bx.round() as usize;
        (!low_hidden[k]).then_some(k)
    };
    let side_diff = |side: f64| -> Option<Vector3<f64>> {
        let (mut d, mut n) = (Vector3::zeros(), 0usize);
        for (b, &(lo, hi)) in across.iter().enumerate() {
            if !(lo <= hi) {
                continue;
            }
            let tb = tmin + b as f64 * bin;
            let edge = if side < 0.0 { lo } else { hi };
            let pin = c + a * tb + nrm * (edge - side * bin);
            let pout = c + a * tb + nrm * (edge + side * 2.0 * bin);
            if let (Some(i), Some(o)) = (block_at(pin), block_at(pout)) {
                if inside[i] && !inside[o] {
                    let (ri, ro) = (restored(&low[i]), restored(&low[o]));
                    d += Vector3::new(ri[0] - ro[0], ri[1] - ro[1], ri[2] - ro[2]);
                    n += 1;
                }
            }
        }
        (n >= 3).then(|| d / n as f64).filter(|d| d.norm_squared() > 25.0)
    };
    let side_channels = [channel_of(side_diff(-1.0).unwrap_or(diff)), channel_of(side_diff(1.0).unwrap_or(diff))];
    let centre_ray = ray(camera, c);
    // Border points at the stations: the steepest slope of each side's channel (pixel positions first).
    const MARGIN: f64 = 10.0;
    let mut coarse: [Vec<Vector2<f64>>; 2] = [vec![], vec![]];
    let mut t = tmin + 2.0 * bin;
    while t <= tmax - 2.0 * bin {
        let b = (((t - tmin) / bin).floor() as usize).min(nbins - 1);
        let (lo, hi) = across[b];
        t += opts.station_step;
        if !(lo <= hi) {
            continue;
        }
        let start = lo - MARGIN;
        let n = ((hi - lo) + 2.0 * MARGIN).ceil() as usize + 1;
        let origin = c + a * (t - opts.station_step) + nrm * start;
        let span = (2.0 * MARGIN) as usize;
        for (side, (sign, lo_i)) in [(1.0, 0usize), (-1.0, n.saturating_sub(span + 1))].into_iter().enumerate() {
            let prof = side_channels[side].profile(origin, nrm, n);
            if let Some((i, s)) = steepest(&prof, lo_i, lo_i + span + 1, sign) {
                if s >= opts.min_slope {
                    coarse[side].push(origin + nrm * i);
                }
            }
        }
    }
    // A limb in shadow (by night, the side away from the lamp) fades into the surround: the steepest slope of
    // the pipe's colour is then inside the silhouette, where the lit part begins. The silhouette is the step
    // between the surround and the dim limb: each side's channel is remade from the colour just outside the
    // steepest slope (1 px) against the surround's (4 px), and where that step is real (8 grey levels) the
    // edge is moved to its own steepest slope within 4 px outwards.
    // The restored colour at a pixel.
    let colour_at = |p: Vector2<f64>| -> Option<Vector3<f64>> {
        let c = channel.colour(p.x, p.y)?;
        Some(Vector3::new(c[0] as f64 * gain[0], c[1] as f64 * gain[1], c[2] as f64 * gain[2]))
    };
    let mut pts: [Vec<Vector2<f64>>; 2] = [vec![], vec![]];
    let mut refined: [Vec<Vector2<f64>>; 2] = [vec![], vec![]];
    for side in 0..2 {
        let out_dir = if side == 0 { -nrm } else { nrm };
        let (mut diff, mut count) = (Vector3::zeros(), 0usize);
        for p in &coarse[side] {
            if let (Some(i), Some(o)) = (colour_at(p + out_dir), colour_at(p + out_dir * 4.0)) {
                diff += i - o;
                count += 1;
            }
        }
        let diff = if count > 0 { diff / count as f64 } else { diff };
        let limb = (diff.norm() >= 8.0).then(|| channel_of(diff));
        for p in &coarse[side] {
            let mut px = *p;
            if let Some(ch) = &limb {
                // Samples from 1 px inside to 5 px outside the coarse edge, every half pixel; falling outwards.
                let origin = p - out_dir;
                let prof = ch.profile(origin, out_dir * 0.5, 13);
                if let Some((i, s)) = steepest(&prof, 1, 12, -1.0) {
                    if s * 2.0 >= 0.3 {
                        px = origin + out_dir * (0.5 * i);
                    }
                }
            }
            if let Some(q) = normalised(camera, px) {
                pts[side].push(q);
                refined[side].push(px);
            }
        }
    }
    let [left_pts, right_pts] = pts;
    let shifts = [0, 1].map(|side| {
        let out_dir = if side == 0 { -nrm } else { nrm };
        limb_shift(&side_channels[side], &refined[side], out_dir)
    });
    let shifted = |side: usize, pts: Vec<Vector2<f64>>| -> Vec<Vector2<f64>> {
        if shifts[side] == 0.0 {
            return pts;
        }
        let out_dir = if side == 0 { -nrm } else { nrm };
        refined[side].iter().filter_map(|p| normalised(camera, p + out_dir * shifts[side])).collect()
    };
    let (left_pts, right_pts) = (shifted(0, left_pts), shifted(1, right_pts));
    let f = camera.params.first().copied().filter(|f| *f > 0.0).unwrap_or(1000.0);
    let floor = 0.7 / f;
    let lines =
        [robust_line(&left_pts, floor, opts.min_line_points), robust_line(&right_pts, floor, opts.min_line_points)];
    let inside_n = normalised(camera, c);
    let borders = match (lines, inside_n) {
        ([Some(l0), Some(l1)], Some(q)) => {
            let orient = |(n, pts, rms): (Vector3<f64>, usize, f64)| {
                let n = if n.x * q.x + n.y * q.y + n.z < 0.0 { -n } else { n };
                ImageLine { n, points: pts, rms }
            };
            Some([orient(l0), orient(l1)])
        }
        _ => {
            warnings.push("no pipe: its two contour lines were not both found".to_string());
            None
        }
    };
    // The ends.
    let end = |sign: f64| -> EndOutline {
        let text = if sign < 0.0 { tmin } else { tmax };
        // The width a few blocks in from the end (the last blocks are the cap's, narrower).
        let bins: Vec<usize> =
            if sign < 0.0 { (2..6).collect() } else { (nbins.saturating_sub(6)..nbins.saturating_sub(2)).collect() };
        let (lo, hi) = bins
            .iter()
            .filter_map(|&b| across.get(b).copied().filter(|(l, h)| l <= h))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (bl, bh)| (l.min(bl), h.max(bh)));
        // A short region: the end's own bin (it holds the extreme block, so it is never empty).
        let (lo, hi) = if lo <= hi { (lo, hi) } else { across[if sign < 0.0 { 0 } else { nbins - 1 }] };
        let mid = 0.5 * (lo + hi);
        let rough_px = c + a * text + nrm * mid;
        let rough = ray(camera, rough_px).unwrap_or_else(Vector3::z);
        // Visible when the blocks just beyond the end are in the image and not hidden.
        let mut visible = lo <= hi;
        for f in [-0.8, -0.4, 0.0, 0.4, 0.8] {
            for step in 1..=3 {
                let p = c + a * (text + sign * (step as f64 * bin)) + nrm * (mid + f * 0.5 * (hi - lo));
                let (bx, by) = (p.x / bin, p.y / bin);
                if bx < 0.0
                    || by < 0.0
                    || bx >= lw as f64
                    || by >= lh as f64
                    || low_hidden[by as usize * lw + bx as usize]
                {
                    visible = false;
                }
            }
        }
        let mut rays = vec![];
        if visible {
            for j in 0..9 {
                let f = -0.7 + 1.4 * j as f64 / 8.0;
                let o = mid + f * 0.5 * (hi - lo);
                let origin = c + a * (text - sign * 16.0) + nrm * o;
                let dir = a * sign;
                let prof = channel.profile(origin, dir, 33);
                // The outermost fall through the half level.
                let half = 0.5 + channel_base(&prof);
                // The outermost fall with three samples above the half level inwards (a noise spike beyond the
                // end is not the end).
                let above = |i: usize| prof[i].is_some_and(|v| v >= half);
                let Some(cross) = (3..prof.len())
                    .rev()
                    .find(|&i| prof[i].is_some_and(|q| q < half) && above(i - 1) && above(i - 2) && above(i - 3))
                else {
                    continue;
                };
                if let Some((i, s)) = steepest(&prof, cross.saturating_sub(3), cross + 3, -1.0) {
                    if s >= opts.min_slope {
                        if let Some(r) = ray(camera, origin + dir * i) {
                            rays.push(r);
                        }
                    }
                }
            }
            if rays.len() < 3 {
                visible = false;
                rays.clear();
            }
        }
        EndOutline { rough, visible, rays }
    };
    let ends = [end(-1.0), end(1.0)];
    ViewLines { borders, ends: Some(ends), centre_ray, warnings }
}

/// A border's last correction, from the stations' mean profile of its channel (samples every 0.25 px from 4 px
/// inside to 6 px outside the edge points `pts`, outwards `out_dir`): a limb lit at a grazing angle is not a
/// step but a ramp, its brightness growing as the square root of the distance from the silhouette (a
/// Lambertian cylinder near its contour), and one too faint for the step rule (by night at 3 m) leaves the
/// edge points where the ramp is steep enough, inside. Both models, `B + A step(e - x)` and
/// `B + A sqrt(e - x)` (each box-filtered over a pixel), are fitted by least squares over a grid of `e` every
/// 0.05 px; when the ramp fits at least twice better, with `A > 0` and `e` at least 0.5 px outside, the points
/// move out by `e`. Returns the move, pixels (0: none).
fn limb_shift(ch: &Channel, pts: &[Vector2<f64>], out_dir: Vector2<f64>) -> f64 {
    const N: usize = 41;
    let x = |j: usize| -4.0 + 0.25 * j as f64;
    let (mut sum, mut cnt) = ([0f64; N], [0usize; N]);
    for p in pts {
        let origin = p - out_dir * 4.0;
        for (j, v) in ch.profile(origin, out_dir * 0.25, N).into_iter().enumerate() {
            if let Some(v) = v {
                sum[j] += v;
                cnt[j] += 1;
            }
        }
    }
    if pts.len() < 8 || cnt.iter().any(|&c| c * 2 < pts.len()) {
        return 0.0;
    }
    let y: Vec<f64> = sum.iter().zip(&cnt).map(|(s, &c)| s / c as f64).collect();
    let boxed = |g: &dyn Fn(f64) -> f64, s: f64| (0..11).map(|k| g(s - 0.5 + 0.1 * k as f64)).sum::<f64>() / 11.0;
    let step = |s: f64| if s > 0.0 { 1.0 } else { 0.0 };
    let ramp = |s: f64| s.max(0.0).sqrt();
    // The best e for a model: (sum of squared residuals, e, A).
    let fit = |g: &dyn Fn(f64) -> f64| -> Option<(f64, f64, f64)> {
        let mut best: Option<(f64, f64, f64)> = None;
        for k in 0..=100 {
            let e = -1.0 + 0.05 * k as f64;
            let gs: Vec<f64> = (0..N).map(|j| boxed(g, e - x(j))).collect();
            // Least squares of y = B + A g.
            let n = N as f64;
            let (sg, sy) = (gs.iter().sum::<f64>(), y.iter().sum::<f64>());
            let sgg = gs.iter().map(|g| g * g).sum::<f64>();
            let sgy = gs.iter().zip(&y).map(|(g, y)| g * y).sum::<f64>();
            let den = n * sgg - sg * sg;
            if den.abs() < 1e-12 {
                continue;
            }
            let a = (n * sgy - sg * sy) / den;
            let b = (sy - a * sg) / n;
            let ssr = gs.iter().zip(&y).map(|(g, y)| (b + a * g - y).powi(2)).sum::<f64>();
            if best.is_none_or(|(s, _, _)| ssr < s) {
                best = Some((ssr, e, a));
            }
        }
        best
    };
    match (fit(&step), fit(&ramp)) {
        (Some((s_step, _, _)), Some((s_ramp, e, a))) if s_ramp * 2.0 <= s_step && a > 0.0 && e >= 0.5 => e,
        _ => 0.0,
    }
}

/// The background level of an end profile: its last samples' mean (beyond the end), 0 when hidden.
fn channel_base(prof: &[Option<f64>]) -> f64 {
    let tail: Vec<f64> = prof.iter().rev().take(5).flatten().copied().collect();
    if tail.is_empty() {
        0.0
    } else {
        tail.iter().sum::<f64>() / tail.len() as f64
    }
}

/// A camera of the rig: its model and `cam_from_rig`.
#[derive(Clone, Debug, PartialEq)]
pub struct RigCamera {
    /// The model.
    pub camera: Camera,
    /// Rig points into its frame.
    pub cam_from_rig: Isometry3<f64>,
}

/// One frame's measurement of the pipe (rig frame).
#[derive(Clone, Debug, PartialEq)]
pub struct PipeMeasurement {
    /// A point of the axis (the centre when an end was seen; else the middle of the visible part).
    pub point: Vector3<f64>,
    /// The axis direction (unit, signed by the pipe frame's convention).
    pub direction: Vector3<f64>,
    /// Whether the centre is known (an end seen).
    pub has_centre: bool,
    /// The axial positions of the `-y` and `+y` ends relative to `point`, when seen.
    pub ends: [Option<f64>; 2],
    /// How many cameras' contour lines were used.
    pub cameras: usize,
    /// RMS of the shifted-plane equations, metres.
    pub plane_rms: f64,
    /// The axis's distance from the tangent planes, metres (the radius when the contours are exact).
    pub apparent_radius: f64,
    /// What looks doubtful.
    pub warnings: Vec<String>,
}

impl PipeMeasurement {
    /// The pipe frame in the rig frame (`rig_from_pipe`) with gravity `down` (rig frame): `None` only for a
    /// direction that is not finite.
    pub fn rig_from_pipe(&self, down: &Vector3<f64>) -> Option<Isometry3<f64>> {
        let rot = pipe_rotation(&self.direction, down, &Vector3::z())?;
        Some(Isometry3::from_parts(Translation3::from(self.point), UnitQuaternion::from_rotation_matrix(&rot)))
    }
}

/// Signs an axis direction by the pipe frame's convention: `y . x > 0`, or (across the image's columns) away
/// from the camera.
pub fn sign_axis(d: Vector3<f64>) -> Vector3<f64> {
    let s = if d.x.abs() > 0.2 { d.x } else { d.z + 1e-9 * d.y };
    if s < 0.0 {
        -d
    } else {
        d
    }
}

/// The axis fitted to tangent planes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisFit {
    d: Vector3<f64>,
    p0: Vector3<f64>,
    apparent_radius: f64,
    plane_rms: f64,
    /// The largest `|n_i . d|`: how far a plane is from parallel to the axis.
    worst_parallel: f64,
    /// The largest distance residual, metres.
    worst_distance: f64,
}

impl AxisFit {
    /// Whether every plane agrees with the axis: parallel within 0.004 rad, at the fitted distance within 15 %
    /// of the radius, the apparent radius within 30 % of the known one.
    fn consistent(&self, radius: f64) -> bool {
        self.worst_parallel <= 0.004
            && self.worst_distance <= 0.15 * radius
            && (self.apparent_radius - radius).abs() <= 0.3 * radius
    }
}

/// The axis of the tangent planes `rows` (`n . p = c + rho`, unit `n` in the rig frame).
fn solve_axis(rows: &[(Vector3<f64>, f64)], radius: f64, radius_weight: f64) -> Option<AxisFit> {
    if rows.len() < 2 {
        return None;
    }
    let d = {
        let ata: Matrix3<f64> = rows.iter().map(|(n, _)| n * n.transpose()).sum();
        let eig = ata.symmetric_eigen();
        let k = eig.eigenvalues.imin();
        let d: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
        // The two smallest eigenvalues must be apart (the planes meet in one direction).
        let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        if !(ev[1] > 1e-10) {
            return None;
        }
        sign_axis(d.normalize())
    };
    // Unknowns: the axis point p and the apparent radius rho (the distance of the axis from every tangent
    // plane), `n_i . p - rho = -n_i . t_i`; `w (rho - radius) = 0` ties rho to the known radius with the
    // weight `radius_weight` (alone it fixes the depth when the views do not: one camera, or an axis along
    // the baseline); `d . p = 0` picks the axis point.
    let m = rows.len();
    let mut nm = nalgebra::DMatrix::<f64>::zeros(m + 2, 4);
    let mut rhs = nalgebra::DVector::<f64>::zeros(m + 2);
    for (i, (n, c)) in rows.iter().enumerate() {
        nm.set_row(i, &nalgebra::RowVector4::new(n.x, n.y, n.z, -1.0));
        rhs[i] = *c;
    }
    nm[(m, 3)] = radius_weight;
    rhs[m] = radius_weight * radius;
    nm.set_row(m + 1, &nalgebra::RowVector4::new(d.x, d.y, d.z, 0.0));
    let svd = nm.clone().svd(true, true);
    let x = svd.solve(&rhs, 1e-12).ok()?;
    let p0 = Vector3::new(x[0], x[1], x[2]);
    let apparent_radius = x[3];
    let resid = &nm * &x - &rhs;
    let plane_rms = (resid.rows(0, m).norm_squared() / m as f64).sqrt();
    if !(p0.iter().all(|x| x.is_finite()) && apparent_radius.is_finite()) {
        return None;
    }
    let worst_parallel = rows.iter().map(|(n, _)| n.dot(&d).abs()).fold(0.0, f64::max);
    let worst_distance = resid.rows(0, m).iter().map(|r| r.abs()).fold(0.0, f64::max);
    Some(AxisFit { d, p0, apparent_radius, plane_rms, worst_parallel, worst_distance })
}

/// The pipe's axis and centre from the views' contour lines and ends (`views[i]` seen by `rig[i]`), radius and
/// length in metres. `None` when no camera has both contour lines or the planes do not give one axis.
pub fn measure(
    rig: &[RigCamera],
    views: &[Option<&ViewLines>],
    radius: f64,
    length: f64,
    radius_weight: f64,
) -> Option<PipeMeasurement> {
    let mut rows: Vec<(Vector3<f64>, f64)> = vec![];
    let mut owners = vec![];
    let mut cameras = 0;
    for (i, (cam, v)) in rig.iter().zip(views).enumerate() {
        let Some(b) = v.and_then(|v| v.borders.as_ref()) else { continue };
        cameras += 1;
        let rt = cam.cam_from_rig.rotation.inverse();
        for l in b {
            let n = l.n / l.n.norm();
            rows.push((rt * n, -n.dot(&cam.cam_from_rig.translation.vector)));
            owners.push(i);
        }
    }
    let fit = solve_axis(&rows, radius, radius_weight)?;
    let mut warnings = vec![];
    let fit = if fit.consistent(radius) {
        fit
    } else {
        // One wrong contour line (a reflection, the arm's edge): the fit without it, if that one agrees.
        let best = (0..rows.len())
            .filter(|_| rows.len() >= 3)
            .filter_map(|k| {
                let rest: Vec<_> = rows.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, r)| *r).collect();
                solve_axis(&rest, radius, radius_weight).map(|f| (k, f))
            })
            .filter(|(_, f)| f.consistent(radius))
            .min_by(|a, b| a.1.plane_rms.total_cmp(&b.1.plane_rms));
        match best {
            Some((k, f)) => {
                warnings.push(format!(
                    "contour line {} of camera {} disagrees with the others: left out",
                    k % 2,
                    owners[k]
                ));
                f
            }
            None => return None,
        }
    };
    let AxisFit { d, p0, plane_rms, apparent_radius, .. } = fit;
    // Axial positions: the rough end rays' nearest axis points, and the rim roots of the outline rays.
    let axial_of = |origin: Vector3<f64>, u: Vector3<f64>| -> Option<f64> {
        // Nearest points of the line origin + s u and the axis p0 + t d.
        let w = origin - p0;
        let b = u.dot(&d);
        let den = 1.0 - b * b;
        if den < 1e-9 {
            return None;
        }
        Some((d.dot(&w) - b * u.dot(&w)) / den)
    };
    let rim_roots = |origin: Vector3<f64>, u: Vector3<f64>| -> Option<(f64, f64)> {
        let w = origin - p0;
        let wp = w - d * d.dot(&w);
        let up = u - d * d.dot(&u);
        let (qa, qb, qc) = (up.norm_squared(), 2.0 * wp.dot(&up), wp.norm_squared() - radius * radius);
        if qa < 1e-12 {
            return None;
        }
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let (s1, s2) = ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa));
        if s2 <= 0.0 {
            return None;
        }
        let t = |s: f64| d.dot(&w) + s * d.dot(&u);
        let (t1, t2) = (t(s1), t(s2));
        Some((t1.min(t2), t1.max(t2)))
    };
    let (mut rough, mut rim): (Vec<[f64; 2]>, [Vec<f64>; 2]) = (vec![], [vec![], vec![]]);
    for (cam, v) in rig.iter().zip(views) {
        let Some(ends) = v.and_then(|v| v.ends.as_ref()) else { continue };
        let rt = cam.cam_from_rig.rotation.inverse();
        let origin = -(rt * cam.cam_from_rig.translation.vector);
        let ts: Vec<Option<f64>> = ends.iter().map(|e| axial_of(origin, rt * e.rough)).collect();
        let (Some(t0), Some(t1)) = (ts[0], ts[1]) else { continue };
        // Which image end is the -y end.
        let order = if t0 <= t1 { [0, 1] } else { [1, 0] };
        rough.push([t0.min(t1), t0.max(t1)]);
        for (k, &i) in order.iter().enumerate() {
            let e = &ends[i];
            if !e.visible {
                continue;
            }
            for r in &e.rays {
                if let Some((lo, hi)) = rim_roots(origin, rt * r) {
                    // The -y end's rim is the far root (the other lies beyond the end), the +y end's the near one.
                    rim[k].push(if k == 0 { hi } else { lo });
                }
            }
        }
    }
    let robust_mean = |v: &mut Vec<f64>| -> Option<f64> {
        if v.len() < 3 {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let med = v[v.len() / 2];
        let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let tol = (3.0 * 1.4826 * dev[dev.len() / 2]).max(0.003);
        let inl: Vec<f64> = v.iter().copied().filter(|x| (x - med).abs() <= tol).collect();
        Some(inl.iter().sum::<f64>() / inl.len() as f64)
    };
    let ends = [robust_mean(&mut rim[0]), robust_mean(&mut rim[1])];
    let half = length / 2.0;
    let (t_c, has_centre) = match ends {
        [Some(a), Some(b)] => {
            if ((b - a) - length).abs() > (0.05 * length).max(0.03) {
                warnings.push(format!("the ends are {:.3} m apart, not the pipe's length {length} m", b - a));
            }
            (0.5 * ((a + half) + (b - half)), true)
        }
        [Some(a), None] => (a + half, true),
        [None, Some(b)] => (b - half, true),
        [None, None] => {
            if rough.is_empty() {
                (0.0, false)
            } else {
                let m = rough.iter().map(|r| 0.5 * (r[0] + r[1])).sum::<f64>() / rough.len() as f64;
                (m, false)
            }
        }
    };
    let point = p0 + d * t_c;
    Some(PipeMeasurement {
        point,
        direction: d,
        has_centre,
        ends: [ends[0].map(|t| t - t_c), ends[1].map(|t| t - t_c)],
        cameras,
        plane_rms,
        apparent_radius,
        warnings,
    })
}

/// The rotation between two pipe frames, radians, ignoring the axis's sign (a pipe is symmetric end to end).
pub fn axis_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let c = (a.dot(b) / (a.norm() * b.norm())).abs().min(1.0);
    c.acos()
}

/// One stereo frame's result.
#[derive(Clone, Debug, PartialEq)]
pub struct PipeFrame {
    /// Whether the pipe was measured in this frame.
    pub found: bool,
    /// The pose reported (the tracker's when tracking, else the measurement's), in the rig (left camera) frame.
    pub cam_from_pipe: Option<Isometry3<f64>>,
    /// Whether the measurement gave the axis only (no end seen); without tracking, `cam_from_pipe`'s origin is then
    /// the middle of the pipe's visible part.
    pub axis_only: bool,
    /// Whether `cam_from_pipe` comes from the tracker.
    pub tracked: bool,
    /// Whether the tracker took this frame's measurement (inside its gates).
    pub accepted: bool,
    /// Time of the frame's estimate, milliseconds (without decoding the images).
    pub ms: f64,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

/// Rotation helper for tests and the tracker: the frame turned half a turn about its `z` (the same pipe, `y`
/// reversed).
pub fn flipped(r: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    r * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
}

/// The frame of a measurement made the way `like` is signed (its `y` nearest `like`'s).
pub fn nearest_sign(r: UnitQuaternion<f64>, like: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let f = flipped(&r);
    if r.angle_to(like) <= f.angle_to(like) {
        r
    } else {
        f
    }
}
