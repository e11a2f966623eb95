//! Blobs and their sub-pixel edge points.
//!
//! 1. Global thresholds ([`thresholds`]: Otsu's on a 1024-bin histogram, then Otsu's again on the blobs' side
//!    of it) separate the blobs from their surround; [`Polarity`] says whether the blobs are the bright or the dark
//!    side.
//! 2. The outer contours of the thresholded image (kornia-imgproc's Suzuki-Abe border following,
//!    `find_contours` with `RetrievalMode::External`) give each blob's boundary pixels. A blob whose boundary
//!    touches the image border is kept but marked ([`Blob::touches_border`]): its outline is cut.
//! 3. Each boundary pixel is moved to the sub-pixel edge along the image gradient (Sobel at the pixel): the
//!    intensity profile is sampled (bilinear) every half pixel over `+-PROFILE_HALF` pixels, and the edge is the
//!    crossing of the level halfway between the profile's two ends (the local inside and outside levels) nearest
//!    the pixel. A symmetric blur moves a straight edge's half level nowhere; on a curved edge of radius `R`
//!    it moves it by about `sigma^2 / (2 R)` towards the convex side's inside (0.03 px for a 1 px blur and
//!    a 20 px radius), which is left uncorrected.

use kornia_image::{Image, ImageSize};
use kornia_imgproc::contours::{find_contours, ContourApproximationMode, RetrievalMode};
use nalgebra::Vector2;
use rigcal::imageio::GreyImage;

/// Which side of the threshold the blobs are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Polarity {
    /// Bright blobs on a darker surround.
    Bright,
    /// Dark blobs on a brighter surround.
    Dark,
}

/// Options of [`find_blobs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlobOptions {
    /// Bright or dark blobs.
    pub polarity: Polarity,
    /// Fewest boundary pixels for a blob to be kept.
    pub min_boundary: usize,
    /// Most boundary pixels for a blob to be kept (larger ones are background regions).
    pub max_boundary: usize,
    /// Least contrast (grey levels) between a profile's two ends for an edge point.
    pub min_contrast: f64,
    /// Least contrast between the threshold's two classes' means for the image to have blobs at all.
    pub min_image_contrast: f64,
    /// Whether to find each blob's holes too ([`Blob::holes`]: the borders of the other side's regions inside
    /// it, Suzuki-Abe's two-level hierarchy, `RetrievalMode::CComp`); seed 001's target is a dark disc whose
    /// holes are its white inner disc and code dots.
    pub holes: bool,
}

impl Default for BlobOptions {
    fn default() -> Self {
        BlobOptions {
            polarity: Polarity::Bright,
            min_boundary: 12,
            max_boundary: 20_000,
            min_contrast: 8.0,
            min_image_contrast: 15.0,
            holes: false,
        }
    }
}

/// A blob of the thresholded image.
#[derive(Clone, Debug, PartialEq)]
pub struct Blob {
    /// Its boundary pixels `(u, v)`, in order around it.
    pub boundary: Vec<[i32; 2]>,
    /// The sub-pixel edge points (fewer than the boundary pixels where a profile had no clear crossing).
    pub edges: Vec<Vector2<f64>>,
    /// Whether the boundary touches the image's outermost pixels (the blob may be cut by the border).
    pub touches_border: bool,
    /// The blob's holes (regions of the other side inside it), each with its boundary (the blob's pixels along
    /// the hole) and sub-pixel edge points; empty unless [`BlobOptions::holes`]. A hole's holes are blobs of their
    /// own. Holes of fewer than [`BlobOptions::min_boundary`] boundary pixels are left out; a hole's
    /// `touches_border` is its blob's.
    pub holes: Vec<Blob>,
}

/// Half length of the sampled intensity profile, pixels.
pub const PROFILE_HALF: f64 = 3.0;

/// Bins of the histogram the thresholds are chosen on.
pub const HISTOGRAM_BINS: usize = 1024;

/// A histogram of an image's finite values, [`HISTOGRAM_BINS`] bins between its extremes, over every second pixel
/// of every second row of images of more than 256x256 pixels (a quarter of the pixels: the thresholds barely
/// move, and the two passes over a megapixel cost a quarter).
struct Histogram {
    lo: f64,
    width: f64,
    counts: Vec<u64>,
}

impl Histogram {
    /// `None` for an image without two distinct finite values.
    fn of(img: &GreyImage) -> Option<Histogram> {
        let step = if img.width * img.height > 256 * 256 { 2 } else { 1 };
        let sample =
            || img.data.chunks(img.width.max(1)).step_by(step).flat_map(move |row| row.iter().step_by(step).copied());
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for v in sample() {
            // NaN and infinities fail both comparisons' purpose: skip them explicitly.
            if v.is_finite() {
                if v < lo {
                    lo = v;
                }
                if v > hi {
                    hi = v;
                }
            }
        }
        if !(hi > lo) {
            return None;
        }
        let scale = (HISTOGRAM_BINS as f32 - 1.0) / (hi - lo);
        let mut counts = vec![0u64; HISTOGRAM_BINS];
        for v in sample() {
            if v.is_finite() {
                counts[(((v - lo) * scale) as usize).min(HISTOGRAM_BINS - 1)] += 1;
            }
        }
        Some(Histogram { lo: lo as f64, width: 1.0 / scale as f64, counts })
    }

    fn centre(&self, b: usize) -> f64 {
        self.lo + (b as f64 + 0.5) * self.width
    }

    /// Otsu's split of the bins `range`: the threshold (the upper edge of the last bin of the lower class), the
    /// index of that bin and the two classes' means.
    fn otsu(&self, range: std::ops::Range<usize>) -> Option<(f64, usize, f64, f64)> {
        let counts = &self.counts[range.clone()];
        let total: u64 = counts.iter().sum();
        let sum_all: f64 = counts.iter().enumerate().map(|(k, &c)| c as f64 * self.centre(range.start + k)).sum();
        let (mut w0, mut sum0) = (0u64, 0.0f64);
        let mut best: Option<(f64, usize, f64, f64)> = None;
        for (k, &count) in counts.iter().enumerate().take(counts.len().saturating_sub(1)) {
            w0 += count;
            sum0 += count as f64 * self.centre(range.start + k);
            let w1 = total - w0;
            if w0 == 0 || w1 == 0 {
                continue;
            }
            let (m0, m1) = (sum0 / w0 as f64, (sum_all - sum0) / w1 as f64);
            let between = w0 as f64 * w1 as f64 * (m0 - m1) * (m0 - m1);
            if best.is_none_or(|(bv, ..)| between > bv) {
                best = Some((between, range.start + k, m0, m1));
            }
        }
        let (_, b, m0, m1) = best?;
        Some((self.lo + (b as f64 + 1.0) * self.width, b, m0, m1))
    }
}

/// Otsu's threshold of an image (on a [`HISTOGRAM_BINS`]-bin histogram between its extremes, of a quarter of the
/// pixels of a large image) and the means of its two classes, or `None` for a flat or non-finite image.
pub fn otsu_threshold(img: &GreyImage) -> Option<(f64, f64, f64)> {
    Histogram::of(img)?.otsu(0..HISTOGRAM_BINS).map(|(t, _, m0, m1)| (t, m0, m1))
}

/// The thresholds tried: Otsu's of the image, then Otsu's of the blobs' side of it (bright blobs: the bins above
/// the first threshold), each kept when its two classes' means differ by at least `min_contrast`. A scene of
/// three levels (a dark surround, a grey plane, bright discs) needs the second: the first separates the surround
/// from the plane and the discs together. One histogram serves both.
pub fn thresholds(img: &GreyImage, polarity: Polarity, min_contrast: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let Some(hist) = Histogram::of(img) else { return out };
    let Some((t1, b1, m0, m1)) = hist.otsu(0..HISTOGRAM_BINS) else { return out };
    if m1 - m0 >= min_contrast {
        out.push(t1);
    }
    let second = match polarity {
        Polarity::Bright => hist.otsu(b1 + 1..HISTOGRAM_BINS),
        Polarity::Dark => hist.otsu(0..b1 + 1),
    };
    if let Some((t2, _, n0, n1)) = second {
        if n1 - n0 >= min_contrast {
            out.push(t2);
        }
    }
    out
}

/// The blobs of an image and their sub-pixel edge points, at each of [`thresholds`]; a blob found again at
/// another threshold (bounding boxes overlapping by 80 % of their union) is kept once. Empty when the image has
/// no contrast.
pub fn find_blobs(img: &GreyImage, opts: &BlobOptions) -> Vec<Blob> {
    let (w, h) = (img.width, img.height);
    if w < 3 || h < 3 {
        return Vec::new();
    }
    let mut blobs: Vec<Blob> = Vec::new();
    let mut boxes: Vec<[i32; 4]> = Vec::new();
    for threshold in thresholds(img, opts.polarity, opts.min_image_contrast) {
        let t = threshold as f32;
        let binary: Vec<u8> = match opts.polarity {
            Polarity::Bright => img.data.iter().map(|&v| u8::from(v > t)).collect(),
            Polarity::Dark => img.data.iter().map(|&v| u8::from(v <= t)).collect(),
        };
        let Ok(bin) = Image::<u8, 1>::new(ImageSize { width: w, height: h }, binary) else { continue };
        let mode = if opts.holes { RetrievalMode::CComp } else { RetrievalMode::External };
        let Ok(found) = find_contours(&bin, mode, ContourApproximationMode::None) else {
            continue;
        };
        // With holes, the hierarchy's parent (its fourth entry) links each hole to its blob; without, every contour
        // is a blob's outer border.
        let parent = |i: usize| if opts.holes { found.hierarchy.get(i).map_or(-1, |h| h[3]) } else { -1 };
        let edges_of = |boundary: &[[i32; 2]]| -> Vec<Vector2<f64>> {
            boundary.iter().filter_map(|p| subpixel_edge(img, p[0], p[1], opts.min_contrast)).collect()
        };
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); found.contours.len()];
        for k in 0..found.contours.len() {
            if let Ok(p) = usize::try_from(parent(k)) {
                if p < children.len() {
                    children[p].push(k);
                }
            }
        }
        for (i, boundary) in found.contours.iter().enumerate() {
            if parent(i) >= 0 || boundary.len() < opts.min_boundary || boundary.len() > opts.max_boundary {
                continue;
            }
            let bbox = bounding_box(boundary);
            if boxes.iter().any(|b| overlap_ratio(b, &bbox) > 0.8) {
                continue;
            }
            let touches_border = bbox[0] <= 0 || bbox[1] <= 0 || bbox[2] >= w as i32 - 1 || bbox[3] >= h as i32 - 1;
            let holes = children[i]
                .iter()
                .filter(|&&k| found.contours[k].len() >= opts.min_boundary)
                .map(|&k| Blob {
                    boundary: found.contours[k].clone(),
                    edges: edges_of(&found.contours[k]),
                    touches_border,
                    holes: Vec::new(),
                })
                .collect();
            boxes.push(bbox);
            blobs.push(Blob { boundary: boundary.clone(), edges: edges_of(boundary), touches_border, holes });
        }
    }
    blobs
}

/// `[u_min, v_min, u_max, v_max]` of pixels.
fn bounding_box(points: &[[i32; 2]]) -> [i32; 4] {
    points.iter().fold([i32::MAX, i32::MAX, i32::MIN, i32::MIN], |b, p| {
        [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
    })
}

/// Intersection over union of two pixel boxes.
fn overlap_ratio(a: &[i32; 4], b: &[i32; 4]) -> f64 {
    let area = |x: &[i32; 4]| ((x[2] - x[0] + 1).max(0) as f64) * ((x[3] - x[1] + 1).max(0) as f64);
    let inter = [a[0].max(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].min(b[3])];
    let i = if inter[2] >= inter[0] && inter[3] >= inter[1] { area(&inter) } else { 0.0 };
    i / (area(a) + area(b) - i)
}

/// The sub-pixel edge near pixel `(u, v)`: the crossing, along the gradient, of the level halfway between the
/// ends of the intensity profile (see the module's page). `None` at the border, on a flat profile or without a
/// crossing.
pub fn subpixel_edge(img: &GreyImage, u: i32, v: i32, min_contrast: f64) -> Option<Vector2<f64>> {
    let (w, h) = (img.width as i32, img.height as i32);
    if u < 1 || v < 1 || u >= w - 1 || v >= h - 1 {
        return None;
    }
    let at = |du: i32, dv: i32| img.at((u + du) as usize, (v + dv) as usize) as f64;
    let gx = (at(1, -1) + 2.0 * at(1, 0) + at(1, 1)) - (at(-1, -1) + 2.0 * at(-1, 0) + at(-1, 1));
    let gy = (at(-1, 1) + 2.0 * at(0, 1) + at(1, 1)) - (at(-1, -1) + 2.0 * at(0, -1) + at(1, -1));
    let g = (gx * gx + gy * gy).sqrt();
    if !(g > 0.0) {
        return None;
    }
    let dir = Vector2::new(gx / g, gy / g);
    let p0 = Vector2::new(u as f64, v as f64);
    const STEPS: usize = (2.0 * PROFILE_HALF / 0.5) as usize;
    let mut profile = [0.0f64; STEPS + 1];
    for (k, s) in profile.iter_mut().enumerate() {
        let t = -PROFILE_HALF + 0.5 * k as f64;
        let q = p0 + dir * t;
        if q.x < 0.0 || q.y < 0.0 || q.x > (w - 1) as f64 || q.y > (h - 1) as f64 {
            return None;
        }
        *s = img.bilinear(q.x, q.y);
    }
    let (first, last) = (profile[0], profile[STEPS]);
    if !(last - first >= min_contrast) {
        return None;
    }
    let mid = 0.5 * (first + last);
    let mut best: Option<f64> = None;
    for k in 0..STEPS {
        let (a, b) = (profile[k] - mid, profile[k + 1] - mid);
        if (a < 0.0) != (b < 0.0) && a != b {
            let t = -PROFILE_HALF + 0.5 * (k as f64 + a / (a - b));
            if best.is_none_or(|bt| t.abs() < bt.abs()) {
                best = Some(t);
            }
        }
    }
    best.map(|t| p0 + dir * t)
}

/// The sub-pixel centre of a bright ridge (a thin line, an LED's trace) crossing the line `p + t dir`: the
/// centroid of the intensity profile's excess over its lower end, the profile sampled (bilinear) every quarter
/// pixel over a window of `+-half` pixels, recentred on the estimate three times (so the window ends up
/// symmetric about the ridge and the centroid is unbiased). Returns `t`, or `None` when the profile leaves the
/// image, has less than `min_contrast` of peak over its ends, or the estimate runs out of `+-half`.
pub fn ridge_offset(
    img: &GreyImage,
    p: &Vector2<f64>,
    dir: &Vector2<f64>,
    half: f64,
    min_contrast: f64,
) -> Option<f64> {
    let steps = (2.0 * half / 0.25).round() as usize;
    if steps < 4 {
        return None;
    }
    let (w, h) = (img.width as f64, img.height as f64);
    let mut centre = 0.0;
    let mut profile = vec![(0.0, 0.0); steps + 1];
    for _ in 0..3 {
        for (k, s) in profile.iter_mut().enumerate() {
            let t = centre - half + 0.25 * k as f64;
            let q = p + dir * t;
            if !(q.x >= 0.0 && q.y >= 0.0 && q.x <= w - 1.0 && q.y <= h - 1.0) {
                return None;
            }
            *s = (t, img.bilinear(q.x, q.y));
        }
        let base = profile[0].1.min(profile[steps].1);
        let peak = profile.iter().fold(f64::NEG_INFINITY, |m, s| m.max(s.1));
        if !(peak - base >= min_contrast) {
            return None;
        }
        let (mut sw, mut st) = (0.0, 0.0);
        for &(t, v) in &profile {
            let e = (v - base).max(0.0);
            sw += e;
            st += t * e;
        }
        centre = st / sw;
        if !(centre.abs() < half) {
            return None;
        }
    }
    Some(centre)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bright disc of radius 12.3 px, area-sampled and blurred: the edge points lie on the circle to a few
    /// hundredths of a pixel (the blur's curvature bias).
    #[test]
    fn edges_of_a_blurred_disc_lie_on_its_circle() {
        let (w, h) = (64usize, 60usize);
        let (cx, cy, r) = (30.37, 28.81, 12.3);
        let n = 16;
        let mut img = GreyImage::new(w, h, 0.0);
        for j in 0..h {
            for i in 0..w {
                let mut acc = 0.0;
                for b in 0..n {
                    for a in 0..n {
                        let x = i as f64 - 0.5 + (a as f64 + 0.5) / n as f64 - cx;
                        let y = j as f64 - 0.5 + (b as f64 + 0.5) / n as f64 - cy;
                        acc += if x * x + y * y <= r * r { 200.0 } else { 40.0 };
                    }
                }
                img.data[j * w + i] = (acc / (n * n) as f64) as f32;
            }
        }
        let img = rigcal::synth::gaussian_blur(&img, 1.0);
        let blobs = find_blobs(&img, &BlobOptions::default());
        assert_eq!(blobs.len(), 1);
        let blob = &blobs[0];
        assert!(!blob.touches_border);
        assert!(blob.edges.len() + 2 >= blob.boundary.len(), "{} of {}", blob.edges.len(), blob.boundary.len());
        let dists: Vec<f64> = blob.edges.iter().map(|p| ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt() - r).collect();
        let mean = dists.iter().sum::<f64>() / dists.len() as f64;
        let worst = dists.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        eprintln!("mean radial offset {mean}");
        assert!(mean.abs() < 0.06, "mean radial offset {mean}");
        assert!(worst < 0.15, "worst radial offset {worst}");
        // Dark polarity finds the surround, not the disc (it touches the border).
        let dark = find_blobs(&img, &BlobOptions { polarity: Polarity::Dark, ..BlobOptions::default() });
        assert!(dark.iter().all(|b| b.touches_border));
    }

    /// A bright line 1.5 px wide, blurred by a Gaussian of 0.8 px before pixel integration (as optics do; blurring
    /// after integration would keep the integration's aliasing, which moves a line's centroid by up to 0.07 px):
    /// its centre to a few hundredths of a pixel, from either side.
    #[test]
    fn ridge_centre_of_a_blurred_line() {
        let (w, h) = (40usize, 30usize);
        let (x0, width, sigma) = (17.3, 1.5, 0.8);
        // One row on a grid 32 times finer: the box, the Gaussian, then each pixel's mean.
        let k = 32usize;
        let fine: Vec<f64> = (0..w * k)
            .map(|f| {
                let x = (f as f64 + 0.5) / k as f64 - 0.5;
                if (x - x0).abs() <= width / 2.0 {
                    200.0
                } else {
                    0.0
                }
            })
            .collect();
        let s = sigma * k as f64;
        let radius = (4.0 * s).ceil() as isize;
        let kernel: Vec<f64> = (-radius..=radius).map(|d| (-(d as f64).powi(2) / (2.0 * s * s)).exp()).collect();
        let norm: f64 = kernel.iter().sum();
        let blurred: Vec<f64> = (0..fine.len() as isize)
            .map(|f| {
                let mut acc = 0.0;
                for (j, kv) in kernel.iter().enumerate() {
                    let g = (f + j as isize - radius).clamp(0, fine.len() as isize - 1) as usize;
                    acc += kv * fine[g];
                }
                acc / norm
            })
            .collect();
        let row: Vec<f32> =
            (0..w).map(|i| (20.0 + blurred[i * k..(i + 1) * k].iter().sum::<f64>() / k as f64) as f32).collect();
        let mut img = GreyImage::new(w, h, 0.0);
        for j in 0..h {
            img.data[j * w..(j + 1) * w].copy_from_slice(&row);
        }
        for start in [15.0, 17.0, 19.6] {
            let t = ridge_offset(&img, &Vector2::new(start, 12.0), &Vector2::new(1.0, 0.0), 4.0, 10.0).unwrap();
            assert!((start + t - x0).abs() < 0.03, "from {start}: {}", start + t);
        }
        assert!(ridge_offset(
            &GreyImage::new(w, h, 5.0),
            &Vector2::new(10.0, 10.0),
            &Vector2::new(1.0, 0.0),
            4.0,
            10.0
        )
        .is_none());
    }

    #[test]
    fn flat_images_have_no_blobs() {
        assert!(find_blobs(&GreyImage::new(32, 32, 80.0), &BlobOptions::default()).is_empty());
        let mut noise = GreyImage::new(32, 32, 80.0);
        rigcal::synth::add_noise(&mut noise, 2.0, 3);
        assert!(find_blobs(&noise, &BlobOptions::default()).is_empty());
        let nan = GreyImage::new(16, 16, f32::NAN);
        assert!(find_blobs(&nan, &BlobOptions::default()).is_empty());
    }
}
