//! Seed 000's cable tracking (section 4, issue 14): a cable on the sea floor seen from a known height `h`.
//!
//! The paper thresholds the image automatically, tracks 4-connected regions, fits `y = a x + b` by least
//! squares and reports `theta = atan(a)` and the intercept `b' = (b / f) h` (its eq. 4). Here, as the issue's
//! notes ask: the threshold is Otsu's on the image's histogram (`edges::otsu_threshold`), the cable is the largest
//! 4-connected region of dark pixels; every pixel of it is unprojected through the camera model (any central
//! model: no line is fitted on the raw pixels of a distorting lens) and its ray met with the floor plane `z = h`
//! of the camera frame (the camera looks straight down, as in the paper); the line is fitted on those floor
//! points by total least squares (their principal axis, so near-vertical cables fit as well as others).
//!
//! Output: the cable's centre line as a 3-D line in the camera frame on the floor (`point`: the line's point
//! nearest the camera's nadir `(0, 0, h)`, `direction`: a unit vector in the floor plane), `angle_rad`: the
//! direction's angle from the camera's `x` axis towards its `y` axis, in `(-pi/2, pi/2]` (the paper's theta), and
//! `intercept_m`: the signed perpendicular distance from the nadir to the line, positive when the line passes on
//! the side of `+n`, `n = (-sin angle, cos angle)` (the paper's `b'`, measured across the line rather than along
//! `y`).

use std::collections::VecDeque;
use std::time::Instant;

use nalgebra::{Matrix2, Vector2};
use rigcal::camera::Camera;
use rigcal::imageio::GreyImage;
use serde::{Deserialize, Serialize};

use crate::edges::otsu_threshold;

/// Options of [`estimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableOptions {
    /// Fewest pixels of the cable's region.
    pub min_pixels: usize,
    /// Least ratio of the region's length to its width on the floor (principal axes).
    pub min_elongation: f64,
    /// Least contrast (grey levels) between Otsu's two classes for an image to have a cable at all.
    pub min_contrast: f64,
}

impl Default for CableOptions {
    fn default() -> Self {
        CableOptions { min_pixels: 40, min_elongation: 8.0, min_contrast: 15.0 }
    }
}

/// A 3-D line in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Line3 {
    /// A point of it, metres.
    pub point: [f64; 3],
    /// Its unit direction.
    pub direction: [f64; 3],
}

/// What [`estimate`] finds in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct CableEstimate {
    /// Whether a cable was found.
    pub found: bool,
    /// Its centre line on the floor.
    pub line_in_cam: Option<Line3>,
    /// The paper's theta, radians.
    pub angle_rad: Option<f64>,
    /// The perpendicular offset of the line from the nadir, metres.
    pub intercept_m: Option<f64>,
    /// Time of the estimate, milliseconds.
    pub ms: f64,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
}

/// The 4-connected regions of the pixels where `mask` is set, largest first (pixel indices).
pub(crate) fn regions(mask: &[bool], w: usize, h: usize) -> Vec<Vec<usize>> {
    let mut label = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut queue = VecDeque::new();
    for start in 0..mask.len() {
        if !mask[start] || label[start] {
            continue;
        }
        let mut region = Vec::new();
        label[start] = true;
        queue.push_back(start);
        while let Some(k) = queue.pop_front() {
            region.push(k);
            let (u, v) = (k % w, k / w);
            let mut visit = |n: usize| {
                if mask[n] && !label[n] {
                    label[n] = true;
                    queue.push_back(n);
                }
            };
            if u > 0 {
                visit(k - 1);
            }
            if u + 1 < w {
                visit(k + 1);
            }
            if v > 0 {
                visit(k - w);
            }
            if v + 1 < h {
                visit(k + w);
            }
        }
        out.push(region);
    }
    out.sort_by_key(|r| std::cmp::Reverse(r.len()));
    out
}

/// The cable in `img` through `camera` (central), the floor `height` metres below it along its axis.
pub fn estimate(camera: &Camera, img: &GreyImage, height: f64, opts: &CableOptions) -> CableEstimate {
    let t0 = Instant::now();
    let mut out = CableEstimate {
        found: false,
        line_in_cam: None,
        angle_rad: None,
        intercept_m: None,
        ms: 0.0,
        warnings: vec![],
    };
    let done = |mut o: CableEstimate, why: Option<&str>| {
        if let Some(w) = why {
            o.warnings.push(w.to_string());
        }
        o.ms = t0.elapsed().as_secs_f64() * 1e3;
        o
    };
    if !(height.is_finite() && height > 0.0) {
        return done(out, Some("the height is not a positive length"));
    }
    let (w, h) = (img.width, img.height);
    let Some((t, dark, light)) = otsu_threshold(img) else { return done(out, Some("no cable: the image is flat")) };
    if light - dark < opts.min_contrast {
        return done(out, Some("no cable: too little contrast"));
    }
    let t = t as f32;
    let mask: Vec<bool> = img.data.iter().map(|&v| v <= t).collect();
    let found = regions(&mask, w, h);
    let Some(cable) = found.first().filter(|r| r.len() >= opts.min_pixels) else {
        return done(out, Some("no cable: no dark region large enough"));
    };
    if found.get(1).is_some_and(|r| r.len() * 2 > cable.len()) {
        out.warnings.push("several cable-like dark regions: the largest was taken".into());
    }
    // The region's pixels on the floor.
    let mut pts = Vec::with_capacity(cable.len());
    for &k in cable {
        let px = Vector2::new((k % w) as f64, (k / w) as f64);
        let Some(ray) = camera.unproject(&px) else { continue };
        let d = ray.direction;
        if d.z > 1e-6 {
            pts.push(Vector2::new(d.x, d.y) * (height / d.z));
        }
    }
    if pts.len() < opts.min_pixels {
        return done(out, Some("no cable: its pixels do not see the floor"));
    }
    let n = pts.len() as f64;
    let c = pts.iter().sum::<Vector2<f64>>() / n;
    let cov = pts.iter().map(|p| (p - c) * (p - c).transpose()).sum::<Matrix2<f64>>() / n;
    let eig = cov.symmetric_eigen();
    let (i_max, i_min) = if eig.eigenvalues[0] >= eig.eigenvalues[1] { (0, 1) } else { (1, 0) };
    let (long, short) = (eig.eigenvalues[i_max].max(0.0), eig.eigenvalues[i_min].max(0.0));
    if long <= 0.0 || (short > 0.0 && (long / short).sqrt() < opts.min_elongation) {
        return done(out, Some("no cable: the dark region is not elongated"));
    }
    let mut u = eig.eigenvectors.column(i_max).into_owned();
    // The angle in (-pi/2, pi/2]: the direction with x >= 0 (y > 0 when vertical).
    if u.x < 0.0 || (u.x == 0.0 && u.y < 0.0) {
        u = -u;
    }
    let normal = Vector2::new(-u.y, u.x);
    let offset = c.dot(&normal);
    let foot = normal * offset;
    out.found = true;
    out.angle_rad = Some(u.y.atan2(u.x));
    out.intercept_m = Some(offset);
    out.line_in_cam = Some(Line3 { point: [foot.x, foot.y, height], direction: [u.x, u.y, 0.0] });
    done(out, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_four_connected_and_sorted() {
        // (0, 0), (1, 1) and (2, 2) touch only diagonally: three regions; (2, 2) and (3, 2) share a side: one.
        let (w, h) = (4, 3);
        let mut mask = vec![false; w * h];
        for k in [0, 5, 10, 11] {
            mask[k] = true;
        }
        let r = regions(&mask, w, h);
        assert_eq!(r.iter().map(Vec::len).collect::<Vec<_>>(), vec![2, 1, 1]);
        assert_eq!(r[0], vec![10, 11]);
    }
}
