//! Corner candidates: local maxima of the saddle response, refined to the saddle point of the smoothed image and
//! checked with a ring test that also yields the two grid-line directions through the corner.

use nalgebra::{Matrix2, Vector2};

use super::filter::saddle_response_into;
use crate::imageio::GreyImage;

/// A candidate X-junction at the working scale.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Position (pixel convention of the image it was found in).
    pub p: Vector2<f64>,
    /// Unit directions of the two lines through the corner (each up to sign).
    pub dirs: [Vector2<f64>; 2],
    /// Saddle response at the corner.
    pub strength: f64,
}

/// Half-width of the non-maximum suppression window.
const NMS_RADIUS: usize = 2;
/// Responses below this are noise whatever the image (grey levels squared per pixel to the fourth).
pub const RESPONSE_FLOOR: f32 = 0.05;
/// Candidates weaker than this fraction of the reference response are dropped.
pub const RELATIVE_THRESHOLD: f32 = 0.01;
/// Number of samples on the ring.
const RING_SAMPLES: usize = 32;
/// Ring radii tried, as fractions of the nominal one.
const RING_SCALES: [f64; 3] = [1.0, 0.7, 0.5];
/// Smallest ring radius, pixels.
const MIN_RING_RADIUS: f64 = 1.6;
/// Largest move of the saddle refinement from its start, in pixels.
const MAX_SADDLE_MOVE: f64 = 2.0;

/// The smoothed image and its saddle response at one scale, with the reference response level.
pub struct ResponseMap<'a> {
    /// The smoothed image.
    pub smooth: &'a GreyImage,
    /// The saddle response, same size.
    pub resp: Vec<f32>,
    /// The largest response (0 when none is positive).
    pub peak: f32,
}

impl<'a> ResponseMap<'a> {
    /// Computes the response of a smoothed image.
    pub fn new(smooth: &'a GreyImage) -> Self {
        Self::with_buffer(smooth, Vec::new())
    }

    /// [`ResponseMap::new`], the response written into `buffer` (whatever it held; see
    /// [`saddle_response_into`]).
    pub fn with_buffer(smooth: &'a GreyImage, buffer: Vec<f32>) -> Self {
        let resp = saddle_response_into(smooth, buffer);
        // Eight running maxima by select rather than `f32::max` (no NaN handling; the response has none), so
        // that it vectorises.
        let mut lanes = [0.0f32; 8];
        let chunks = resp.chunks_exact(8);
        let tail = chunks.remainder().iter().fold(0.0f32, |m, &v| if v > m { v } else { m });
        for c in chunks {
            for (m, &v) in lanes.iter_mut().zip(c) {
                *m = if v > *m { v } else { *m };
            }
        }
        let peak = lanes.iter().fold(tail, |m, &v| if v > m { v } else { m });
        Self { resp, peak, smooth }
    }

    /// The median absolute response over a sparse sample of pixels: the level of texture and noise (a board's
    /// corners cover far too few pixels to move it).
    pub fn typical_response(&self) -> f32 {
        const STRIDE: usize = 61;
        let mut sample: Vec<f32> = self.resp.iter().step_by(STRIDE).map(|v| v.abs()).collect();
        if sample.is_empty() {
            return 0.0;
        }
        let mid = sample.len() / 2;
        *sample.select_nth_unstable_by(mid, f32::total_cmp).1
    }

    /// Local maxima above `floor`, strongest first.
    pub fn local_maxima(&self, floor: f32) -> Vec<(usize, usize, f32)> {
        let (w, h) = (self.smooth.width, self.smooth.height);
        let r = &self.resp;
        let mut out = Vec::new();
        let b = NMS_RADIUS + 2;
        if w <= 2 * b || h <= 2 * b {
            return out;
        }
        /// Pixels whose largest value is compared with the floor at once (most of an image is below it).
        const SPAN: usize = 16;
        for y in b..h - b {
            let row = &r[y * w..(y + 1) * w];
            for x0 in (b..w - b).step_by(SPAN) {
                let x1 = (x0 + SPAN).min(w - b);
                // A branch-free test over the span (it vectorises), most spans failing it.
                if !row[x0..x1].iter().fold(false, |any, &v| any | (v >= floor)) {
                    continue;
                }
                for (x, &v) in row.iter().enumerate().take(x1).skip(x0) {
                    if v < floor {
                        continue;
                    }
                    // Most pixels above the floor lie on the slope of a maximum: the nearest neighbours first.
                    let near = [r[(y - 1) * w + x], r[(y + 1) * w + x], row[x - 1], row[x + 1]];
                    if near.iter().any(|&o| o > v) {
                        continue;
                    }
                    let mut is_max = true;
                    'win: for yy in y - NMS_RADIUS..=y + NMS_RADIUS {
                        for xx in x - NMS_RADIUS..=x + NMS_RADIUS {
                            let o = r[yy * w + xx];
                            // Ties are broken by position so that a plateau yields one maximum.
                            if o > v || (o == v && (yy, xx) < (y, x)) {
                                is_max = false;
                                break 'win;
                            }
                        }
                    }
                    if is_max {
                        out.push((x, y, v));
                    }
                }
            }
        }
        out.sort_by(|a, b| b.2.total_cmp(&a.2));
        out
    }

    /// The response at a pixel coordinate (nearest pixel), zero outside.
    pub fn response_at(&self, p: &Vector2<f64>) -> f32 {
        let (x, y) = (p.x.round(), p.y.round());
        if x < 0.0 || y < 0.0 || x >= self.smooth.width as f64 || y >= self.smooth.height as f64 {
            return 0.0;
        }
        self.resp[y as usize * self.smooth.width + x as usize]
    }

    /// The pixel of largest response within `radius` of `p`.
    pub fn max_near(&self, p: &Vector2<f64>, radius: f64) -> Option<(Vector2<f64>, f32)> {
        let (w, h) = (self.smooth.width as isize, self.smooth.height as isize);
        let r = radius.ceil() as isize;
        let (cx, cy) = (p.x.round() as isize, p.y.round() as isize);
        let mut best: Option<(Vector2<f64>, f32)> = None;
        for y in (cy - r).max(2)..=(cy + r).min(h - 3) {
            for x in (cx - r).max(2)..=(cx + r).min(w - 3) {
                let q = Vector2::new(x as f64, y as f64);
                if (q - p).norm() > radius {
                    continue;
                }
                let v = self.resp[y as usize * w as usize + x as usize];
                if best.as_ref().is_none_or(|b| v > b.1) {
                    best = Some((q, v));
                }
            }
        }
        best
    }

    /// Refines a start point to the saddle of the smoothed image and ring-tests it, with smaller rings when the
    /// first fails (squares seen at a grazing angle or compressed by the lens are narrower than the ring).
    pub fn candidate_at(&self, start: Vector2<f64>, ring_radius: f64) -> Option<Candidate> {
        let p = saddle_point(self.smooth, start)?;
        for f in RING_SCALES {
            match ring_test(self.smooth, &p, (f * ring_radius).max(MIN_RING_RADIUS)) {
                Ok(dirs) => return Some(Candidate { p, dirs, strength: self.response_at(&p) as f64 }),
                // Only a ring that crossed more edges than an X-junction has may fit inside smaller squares.
                Err(RingFailure::TooManyCrossings) => continue,
                Err(RingFailure::NotAJunction) => return None,
            }
        }
        None
    }
}

/// Gradient and Hessian of the smoothed image at a sub-pixel point (central differences on bilinear samples).
fn derivatives(s: &GreyImage, p: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
    let f = |dx: f64, dy: f64| s.bilinear(p.x + dx, p.y + dy);
    let c = f(0.0, 0.0);
    let (xp, xm, yp, ym) = (f(1.0, 0.0), f(-1.0, 0.0), f(0.0, 1.0), f(0.0, -1.0));
    let g = Vector2::new(0.5 * (xp - xm), 0.5 * (yp - ym));
    let ixx = xp - 2.0 * c + xm;
    let iyy = yp - 2.0 * c + ym;
    let ixy = 0.25 * (f(1.0, 1.0) - f(-1.0, 1.0) - f(1.0, -1.0) + f(-1.0, -1.0));
    (g, Matrix2::new(ixx, ixy, ixy, iyy))
}

/// Newton's method for the saddle point (zero gradient, indefinite Hessian) of the smoothed image near `start`.
pub fn saddle_point(s: &GreyImage, start: Vector2<f64>) -> Option<Vector2<f64>> {
    let mut p = start;
    for _ in 0..6 {
        let (g, h) = derivatives(s, &p);
        if h.determinant() >= 0.0 {
            return None;
        }
        let step = h.try_inverse()? * g;
        let step = if step.norm() > 1.0 { step / step.norm() } else { step };
        p -= step;
        if (p - start).norm() > MAX_SADDLE_MOVE {
            return None;
        }
        if step.norm() < 1e-3 {
            break;
        }
    }
    let margin = 2.0;
    if p.x < margin || p.y < margin || p.x > s.width as f64 - 1.0 - margin || p.y > s.height as f64 - 1.0 - margin {
        return None;
    }
    Some(p)
}

/// Why a ring test failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RingFailure {
    /// The ring crossed more than four edges: squares smaller than the ring, or clutter.
    TooManyCrossings,
    /// No X-junction pattern at all.
    NotAJunction,
}

/// `(cos a, sin a, cos 2a, sin 2a)` of the ring's sample angles `a = 2 pi k / RING_SAMPLES`, computed once.
fn ring_angles() -> &'static [[f64; 4]; RING_SAMPLES] {
    static TABLE: std::sync::OnceLock<[[f64; 4]; RING_SAMPLES]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let a = k as f64 * std::f64::consts::TAU / RING_SAMPLES as f64;
            [a.cos(), a.sin(), (2.0 * a).cos(), (2.0 * a).sin()]
        })
    })
}

/// Samples a ring around `p` and checks for the X-junction pattern: four alternating sectors, point-symmetric,
/// dominated by the second harmonic. Returns the directions of the two lines through the corner.
pub fn ring_test(s: &GreyImage, p: &Vector2<f64>, radius: f64) -> Result<[Vector2<f64>; 2], RingFailure> {
    use RingFailure::{NotAJunction, TooManyCrossings};
    let n = RING_SAMPLES;
    let angles = ring_angles();
    let mut v = [0.0f64; RING_SAMPLES];
    for (val, [cos, sin, ..]) in v.iter_mut().zip(angles) {
        *val = s.bilinear(p.x + radius * cos, p.y + radius * sin);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for &x in &v {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let amp = hi - lo;
    if amp <= 1e-6 {
        return Err(NotAJunction);
    }
    // Harmonics 1 and 2.
    let (mut c1, mut s1, mut c2, mut s2) = (0.0, 0.0, 0.0, 0.0);
    for (&x, [cos, sin, cos2, sin2]) in v.iter().zip(angles) {
        c1 += (x - mean) * cos;
        s1 += (x - mean) * sin;
        c2 += (x - mean) * cos2;
        s2 += (x - mean) * sin2;
    }
    let h1 = (c1 * c1 + s1 * s1).sqrt();
    let h2 = (c2 * c2 + s2 * s2).sqrt();
    // Count the crossings of the mean first: too many means the ring is too big for the squares.
    let mut cross = Vec::with_capacity(8);
    for k in 0..n {
        let (a, b) = (v[k] - mean, v[(k + 1) % n] - mean);
        if (a < 0.0) != (b < 0.0) {
            let t = a / (a - b);
            cross.push((k as f64 + t) * std::f64::consts::TAU / n as f64);
        }
    }
    if cross.len() > 4 {
        return Err(TooManyCrossings);
    }
    if h2 < 1.5 * h1 {
        return Err(NotAJunction);
    }
    // Point symmetry: opposite samples agree.
    let asym = (0..n / 2).map(|k| (v[k] - v[k + n / 2]).abs()).sum::<f64>() / (n / 2) as f64;
    if asym > 0.3 * amp {
        return Err(NotAJunction);
    }
    // Exactly four crossings of the mean.
    if cross.len() != 4 {
        return Err(NotAJunction);
    }
    // Lines through crossings 0 and 2, and 1 and 3: average the doubled angles.
    let line = |a: f64, b: f64| {
        let ang = 0.5 * ((2.0 * a).sin() + (2.0 * b).sin()).atan2((2.0 * a).cos() + (2.0 * b).cos());
        Vector2::new(ang.cos(), ang.sin())
    };
    let d0 = line(cross[0], cross[2]);
    let d1 = line(cross[1], cross[3]);
    // The two lines must be clearly distinct.
    if d0.dot(&d1).abs() > 0.97 {
        return Err(NotAJunction);
    }
    Ok([d0, d1])
}
