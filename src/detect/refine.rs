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
//!
//! Lines that are curved in the image (a fisheye's, or strong barrel distortion) make the junction lose that
//! symmetry: fitted with straight lines, the corner moves towards the lines' concave side. [`CornerFitter::fit_bent`]
//! takes each line's curvature as known (from the neighbouring corners, [`bend_at`]) and bends the model's
//! lines by it, the unknowns unchanged:
//!
//! ```text
//! dk = nk . (p - c) - 1/2 (nk . Bk) (lk . (p - c))^2,   lk = (-sin tk, cos tk)
//! ```
//! `Bk` the line's curvature vector (towards its centre of curvature, of length 1 / radius), `lk` its direction.
//! Fitting the curvatures as two more unknowns removes the bias as well but makes every corner noisier (on
//! renders with noise 2 the median error rose from 0.0103 to 0.0138 px); curvatures taken from corners 20 px or
//! more apart are nearly exact and cost nothing in noise.
//!
//! Optionally ([`CornerFitter::with_prefilter`]) the window's pixels are those of the image smoothed by a Gaussian
//! of `sigma` px (computed for the window only, with the borders clamped as in [`gaussian_blur`]): a blurred
//! junction blurred again is the same model with `s' = sqrt(s^2 + 2 sigma^2)`, while pixel-scale artefacts of real
//! cameras that the model cannot describe (a coarser sampling lattice behind the pixels, from binning,
//! demosaicing or resampling) are smoothed instead of pulling sharp edges onto that lattice. Why and how much:
//! [`crate::detect::PRECISE_REFINE_PREFILTER`].
//!
//! [`gaussian_blur`]: crate::imgproc::gaussian_blur

use nalgebra::{SMatrix, SVector, Vector2};

use crate::imageio::GreyImage;
use crate::imgproc::{gaussian_kernel, DETECT_RADIUS_SIGMAS};

type V9 = SVector<f64, 9>;
type M9 = SMatrix<f64, 9, 9>;

/// Iterations of the fit.
const MAX_ITER: usize = 10;
/// Convergence on the corner's step, pixels.
const STEP_TOL: f64 = 3e-3;
/// Largest distance the fit may move a corner from its start, pixels.
const MAX_MOVE: f64 = 2.0;
/// Fewest pixels a window may hold.
const MIN_WINDOW_PIXELS: usize = 12;
/// Rounds of re-centring the window on the fitted corner.
const MAX_ROUNDS: usize = 1;
/// The window is re-centred while the fitted corner is farther than this from its centre, pixels.
const RECENTRE_TOL: f64 = 0.02;
/// Initial edge width s (sqrt 2 times a blur of about 1 px).
const S_INIT: f64 = 1.5;
/// The pre-filter's sigma is at most this fraction of the window's radius.
pub const PREFILTER_RADIUS_FRACTION: f64 = 0.25;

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
#[cfg(test)]
fn erf_with_exp(x: f64, exp_mx2: f64) -> f64 {
    const P: f64 = 0.327_591_1;
    const A: [f64; 5] = [0.254_829_592, -0.284_496_736, 1.421_413_741, -1.453_152_027, 1.061_405_429];
    let ax = x.abs();
    let t = 1.0 / (1.0 + P * ax);
    let poly = t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * A[4]))));
    let y = 1.0 - poly * exp_mx2;
    if x < 0.0 {
        -y
    } else {
        y
    }
}

#[cfg(test)]
fn erf(x: f64) -> f64 {
    erf_with_exp(x, exp_neg(x * x))
}

/// Fits the model in a window of `radius` around `start`, with the lines initially along `dirs`.
pub fn fit_corner(img: &GreyImage, start: Vector2<f64>, dirs: [Vector2<f64>; 2], radius: f64) -> Option<Refined> {
    CornerFitter::default().fit(img, start, dirs, radius)
}

/// Asks the CPU to bring the pixel rows of the window of `radius` around `centre` into its cache, ahead of the
/// window's fit (a hint: no result changes). A grid's corners are fitted along its rows, each window in pixel rows
/// of a large image that the previous fits did not touch; fetched while the previous corner is fitted, they are
/// there when needed.
pub fn prefetch_window(img: &GreyImage, centre: Vector2<f64>, radius: f64) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let r = radius.ceil() as isize;
        let (cx, cy) = (centre.x.round() as isize, centre.y.round() as isize);
        if !(cx - r >= 0 && cy - r >= 0 && cx + r < img.width as isize && cy + r < img.height as isize) {
            return;
        }
        for y in cy - r..=cy + r {
            let row = &img.data[y as usize * img.width + (cx - r) as usize..][..(2 * r + 1) as usize];
            // A window's row spans at most a few cache lines of 16 floats: its first, every 16th, and last value.
            for p in row.iter().step_by(16).chain(row.last()) {
                // SAFETY: SSE is part of the x86-64 baseline; a prefetch reads nothing and cannot fault.
                unsafe { _mm_prefetch::<_MM_HINT_T0>((p as *const f32).cast::<i8>()) };
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (img, centre, radius);
}

/// Reusable buffers for fitting many corners without allocating for each.
#[derive(Default)]
pub struct CornerFitter {
    win: Window,
    scratch: Scratch,
    prefilter: Option<Prefilter>,
}

impl CornerFitter {
    /// A fitter that fits the model to the image smoothed by a Gaussian of `sigma` pixels (see the module
    /// documentation); `sigma <= 0` (or not finite) fits the raw pixels, as [`CornerFitter::default`].
    ///
    /// The Gaussian is narrowed to [`PREFILTER_RADIUS_FRACTION`] of the window's radius in small windows (small
    /// squares), so that it does not carry the neighbouring squares' edges into the window.
    pub fn with_prefilter(sigma: f32) -> Self {
        let prefilter = (sigma > 0.0 && sigma.is_finite()).then(|| Prefilter::new(sigma));
        Self { prefilter, ..Self::default() }
    }

    /// Fits the model in a window of `radius` around `start`, with the lines initially along `dirs`.
    pub fn fit(
        &mut self,
        img: &GreyImage,
        start: Vector2<f64>,
        dirs: [Vector2<f64>; 2],
        radius: f64,
    ) -> Option<Refined> {
        self.fit_bent(img, start, dirs, [Vector2::zeros(); 2], radius)
    }

    /// [`CornerFitter::fit`] with the lines bent by the curvature vectors `bends` (pixels^-1, each towards its
    /// line's centre of curvature; zero for straight lines), held fixed: see the module documentation.
    pub fn fit_bent(
        &mut self,
        img: &GreyImage,
        start: Vector2<f64>,
        dirs: [Vector2<f64>; 2],
        bends: [Vector2<f64>; 2],
        radius: f64,
    ) -> Option<Refined> {
        let (q, cost) = self.fit_unknowns(img, Seed { start, dirs, bends, radius })?;
        finish(&q, &start, cost, &self.win)
    }

    /// [`CornerFitter::fit`], keeping the window's pixels and the fitted unknowns for
    /// [`CornerFitter::refit_bent`].
    pub fn fit_kept(
        &mut self,
        img: &GreyImage,
        start: Vector2<f64>,
        dirs: [Vector2<f64>; 2],
        radius: f64,
    ) -> Option<(Refined, KeptFit)> {
        let (q, cost) = self.fit_unknowns(img, Seed { start, dirs, bends: [Vector2::zeros(); 2], radius })?;
        let refined = finish(&q, &start, cost, &self.win)?;
        Some((refined, KeptFit { win: self.win.clone(), q, start }))
    }

    /// Corrects a kept corner for its lines' bends `bends` (as [`CornerFitter::fit_bent`] would fit it, but on the
    /// same pixels): one Gauss-Newton step from its fitted unknowns, a tenth of a fit's cost. Slightly bent lines
    /// move the corner by a few thousandths of a pixel, where the model is close to linear in the unknowns; more
    /// bent ones want [`CornerFitter::fit_bent`], whose window is centred on the corner.
    pub fn refit_bent(&mut self, kept: &mut KeptFit, bends: [Vector2<f64>; 2]) -> Option<Refined> {
        kept.win.bends = bends;
        let (cost, jtj, jtr) = normal_equations(&kept.win, &kept.q);
        let mut a = jtj;
        for k in 0..9 {
            a[(k, k)] += 1e-9 * (jtj[(k, k)] + 1e-9);
        }
        let step = cholesky_solve(&a, &jtr)?;
        let q = kept.q - step;
        finish(&q, &kept.start, cost, &kept.win)
    }

    /// The fitted unknowns and the cost, the lines bent by `bends`: compiled for AVX2 when the CPU has it
    /// (`crate::simd`: the window's pre-filter and fill vectorise 8 floats wide; no FMA contraction, so the same
    /// values).
    fn fit_unknowns(&mut self, img: &GreyImage, seed: Seed) -> Option<(V9, f64)> {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2,fma")]
            fn avx2(f: &mut CornerFitter, img: &GreyImage, seed: Seed) -> Option<(V9, f64)> {
                f.fit_unknowns_body(img, seed)
            }
            if crate::simd::has_avx2_fma() {
                // SAFETY: the CPU has the features `avx2` is compiled for.
                return unsafe { avx2(self, img, seed) };
            }
        }
        self.fit_unknowns_body(img, seed)
    }

    /// [`CornerFitter::fit_unknowns`], as built.
    #[inline(always)]
    fn fit_unknowns_body(&mut self, img: &GreyImage, seed: Seed) -> Option<(V9, f64)> {
        let Seed { start, dirs, bends, radius } = seed;
        self.win.bends = bends;
        // Normals of the lines.
        let t1 = dirs[0].y.atan2(dirs[0].x) + std::f64::consts::FRAC_PI_2;
        let t2 = dirs[1].y.atan2(dirs[1].x) + std::f64::consts::FRAC_PI_2;
        let mut q = V9::from_column_slice(&[start.x, start.y, t1, t2, S_INIT, 0.0, 0.0, 0.0, 0.0]);
        if let Some(p) = self.prefilter.as_mut() {
            p.set_sigma(p.max_sigma.min((PREFILTER_RADIUS_FRACTION * radius) as f32));
        }
        // The window may be re-centred on the fitted corner and the fit repeated (MAX_ROUNDS): the model and the
        // image are both point-symmetric about the true corner, so a window symmetric about it leaves no bias.
        let mut centre = start;
        let mut cost = f64::NAN;
        for round in 0..MAX_ROUNDS {
            if !self.win.fill(img, centre, radius, self.prefilter.as_mut()) {
                return None;
            }
            self.scratch.resize(self.win.padded_len());
            if round == 0 {
                // Linear parameters (mu, A, gx, gy) by weighted least squares with the geometry fixed.
                linear_init(&self.win, &mut q, &mut self.scratch)?;
            }
            cost = levenberg_marquardt(&self.win, &mut q);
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
        Some((q, cost))
    }
}

/// Where a corner's fit starts: its place, its lines' directions and bends, the window's radius.
#[derive(Clone, Copy)]
struct Seed {
    start: Vector2<f64>,
    dirs: [Vector2<f64>; 2],
    bends: [Vector2<f64>; 2],
    radius: f64,
}

/// A fitted corner's pixels and unknowns ([`CornerFitter::fit_kept`]).
#[derive(Clone)]
pub struct KeptFit {
    win: Window,
    q: V9,
    start: Vector2<f64>,
}

/// Window pixels in structure-of-arrays form (so that the model vectorises over pixels), coordinates relative to
/// an integer origin so that `f32` keeps full sub-pixel precision. Padded to a multiple of [`LANES`] pixels with
/// weight zero.
#[derive(Clone, Default)]
struct Window {
    ox: f64,
    oy: f64,
    /// The lines' curvature vectors ([`CornerFitter::fit_bent`]).
    bends: [Vector2<f64>; 2],
    /// Pixels in the window (the arrays hold as many again as the padding needs).
    n: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    v: Vec<f32>,
    w: Vec<f32>,
    /// The weighted moments `sum w`, `sum w x`, `sum w y`, `sum w x^2`, `sum w x y`, `sum w y^2` (coordinates
    /// about the origin): the products with each other of the Jacobian's columns that do not depend on the state
    /// (see [`STATE_COLUMNS`]).
    moments: [f64; 6],
}

impl Window {
    /// Pixels in the window.
    fn len(&self) -> usize {
        self.n
    }

    /// The moments about `(cx, cy)` (window coordinates): `sum w`, `sum w dx`, `sum w dy`, `sum w dx^2`,
    /// `sum w dx dy`, `sum w dy^2` with `dx = x - cx`, `dy = y - cy`.
    fn moments_about(&self, cx: f64, cy: f64) -> [f64; 6] {
        let [m0, mx, my, mxx, mxy, myy] = self.moments;
        [
            m0,
            mx - cx * m0,
            my - cy * m0,
            mxx - 2.0 * cx * mx + cx * cx * m0,
            mxy - cx * my - cy * mx + cx * cy * m0,
            myy - 2.0 * cy * my + cy * cy * m0,
        ]
    }

    /// Pixels in the arrays, padding included.
    fn padded_len(&self) -> usize {
        self.x.len()
    }

    /// Takes the pixels within `radius` of `centre` (of the image smoothed by `prefilter`, when given), with
    /// weights tapering to zero at the edge. False when the window leaves the image or holds too few pixels.
    #[inline(always)]
    fn fill(&mut self, img: &GreyImage, centre: Vector2<f64>, radius: f64, prefilter: Option<&mut Prefilter>) -> bool {
        let r = radius.ceil() as isize;
        let (cx, cy) = (centre.x.round() as isize, centre.y.round() as isize);
        if cx - r < 0 || cy - r < 0 || cx + r >= img.width as isize || cy + r >= img.height as isize {
            return false;
        }
        let side = (2 * r + 1) as usize;
        let patch = prefilter.map(|p| p.smooth(img, cx - r, cy - r, side));
        self.ox = cx as f64;
        self.oy = cy as f64;
        // Written by index into arrays sized for the whole square (no per-pixel capacity checks), row by row over
        // the span the circle can reach.
        let cap = side * side + LANES;
        for a in [&mut self.x, &mut self.y, &mut self.v, &mut self.w] {
            // Grown, not cleared: what is past the pixels written below is cut or zeroed at the end.
            a.resize(cap, 0.0);
        }
        let inv_r2 = 1.0 / (radius * radius);
        let mut n = 0;
        let mut m = [0.0f64; 6];
        for y in cy - r..=cy + r {
            let dy = y as f64 - centre.y;
            let reach = (radius * radius - dy * dy).max(0.0).sqrt();
            let (x0, x1) =
                (((centre.x - reach).floor() as isize).max(cx - r), ((centre.x + reach).ceil() as isize).min(cx + r));
            let row = &img.data[y as usize * img.width..];
            let prow = patch.map(|p| &p[(y - (cy - r)) as usize * side..]);
            let yo = (y - cy) as f32;
            for x in x0..=x1 {
                let dx = x as f64 - centre.x;
                let rho2 = (dx * dx + dy * dy) * inv_r2;
                if rho2 >= 1.0 {
                    continue;
                }
                let (xo, w) = ((x - cx) as f32, (1.0 - rho2) as f32);
                self.x[n] = xo;
                self.y[n] = yo;
                self.v[n] = match prow {
                    Some(p) => p[(x - (cx - r)) as usize],
                    None => row[x as usize],
                };
                self.w[n] = w;
                n += 1;
                let (xo, yo, w) = (xo as f64, yo as f64, w as f64);
                let (wx, wy) = (w * xo, w * yo);
                m[0] += w;
                m[1] += wx;
                m[2] += wy;
                m[3] += wx * xo;
                m[4] += wx * yo;
                m[5] += wy * yo;
            }
        }
        self.n = n;
        self.moments = m;
        let padded = n.div_ceil(LANES) * LANES;
        for a in [&mut self.x, &mut self.y, &mut self.v, &mut self.w] {
            a.truncate(padded);
            a[n..].fill(0.0);
        }
        self.len() >= MIN_WINDOW_PIXELS
    }
}

/// Gaussian smoothing of square patches: the same kernel and clamped borders as [`gaussian_blur`], so a patch
/// equals the same pixels of the whole image blurred, at the cost of the patch only.
///
/// [`gaussian_blur`]: crate::imgproc::gaussian_blur
struct Prefilter {
    /// The sigma asked for; windows too small for it get less ([`PREFILTER_RADIUS_FRACTION`]).
    max_sigma: f32,
    /// The sigma of `kernel`.
    sigma: f32,
    kernel: Vec<f32>,
    /// Horizontal pass: `side + 2 k` rows of `side` values.
    rows: Vec<f32>,
    /// The smoothed patch, `side` x `side`.
    out: Vec<f32>,
}

impl Prefilter {
    fn new(sigma: f32) -> Self {
        let kernel = gaussian_kernel(sigma, DETECT_RADIUS_SIGMAS);
        Self { max_sigma: sigma, sigma, kernel, rows: Vec::new(), out: Vec::new() }
    }

    fn set_sigma(&mut self, sigma: f32) {
        if sigma != self.sigma {
            self.sigma = sigma;
            self.kernel = gaussian_kernel(sigma, DETECT_RADIUS_SIGMAS);
        }
    }

    /// The smoothed image on the `side` x `side` patch whose top-left pixel is `(x0, y0)` (inside the image).
    #[inline(always)]
    fn smooth(&mut self, img: &GreyImage, x0: isize, y0: isize, side: usize) -> &[f32] {
        let k = (self.kernel.len() / 2) as isize;
        let (w, h) = (img.width as isize, img.height as isize);
        let n_rows = side + 2 * k as usize;
        self.rows.clear();
        self.rows.resize(n_rows * side, 0.0);
        let inside = x0 - k >= 0 && x0 + side as isize + k <= w;
        for (j, row) in self.rows.chunks_exact_mut(side).enumerate() {
            let y = (y0 - k + j as isize).clamp(0, h - 1) as usize;
            let src = &img.data[y * img.width..(y + 1) * img.width];
            if inside {
                // No clamping: tap by tap along the row (the same sums in the same order), which vectorises.
                let first = (x0 - k) as usize;
                for (t, kv) in self.kernel.iter().enumerate() {
                    for (o, s) in row.iter_mut().zip(&src[first + t..first + t + side]) {
                        *o += kv * s;
                    }
                }
                continue;
            }
            for (i, o) in row.iter_mut().enumerate() {
                let x = x0 + i as isize;
                let mut acc = 0.0f32;
                for (t, kv) in self.kernel.iter().enumerate() {
                    acc += kv * src[(x + t as isize - k).clamp(0, w - 1) as usize];
                }
                *o = acc;
            }
        }
        self.out.clear();
        self.out.resize(side * side, 0.0);
        for (j, out) in self.out.chunks_exact_mut(side).enumerate() {
            for (t, kv) in self.kernel.iter().enumerate() {
                let src = &self.rows[(j + t) * side..(j + t + 1) * side];
                for (o, s) in out.iter_mut().zip(src) {
                    *o += kv * s;
                }
            }
        }
        &self.out
    }
}

/// The curvature vector at `p` of the circle through the three points `line` (consecutive corners of a grid
/// line, `p` among them or next to them): towards the circle's centre, of length 1 / radius; zero when the points
/// are collinear (or coincide).
pub fn bend_at(p: Vector2<f64>, line: [Vector2<f64>; 3]) -> Vector2<f64> {
    let [a, b, c] = line;
    let (u, w) = (a - b, c - b);
    // The centre is b + n / d; the vector from p to it, times d (finite for collinear points).
    let d = 2.0 * (u.x * w.y - u.y * w.x);
    let n =
        Vector2::new(w.y * u.norm_squared() - u.y * w.norm_squared(), u.x * w.norm_squared() - w.x * u.norm_squared());
    let to_centre = n + d * (b - p);
    let len2 = to_centre.norm_squared();
    if len2 > 0.0 && len2.is_finite() {
        d * to_centre / len2
    } else {
        Vector2::zeros()
    }
}

/// Levenberg-Marquardt from `q`; each pass computes cost and normal equations together. Returns the cost.
fn levenberg_marquardt(px: &Window, q: &mut V9) -> f64 {
    let (mut cost, mut jtj, mut jtr) = normal_equations(px, q);
    let mut lambda = 1e-6;
    for _ in 0..MAX_ITER {
        let mut accepted = None;
        for attempt in 0..6 {
            let mut a = jtj;
            for k in 0..9 {
                a[(k, k)] += lambda * (jtj[(k, k)] + 1e-9);
            }
            let Some(step) = cholesky_solve(&a, &jtr) else {
                lambda *= 10.0;
                continue;
            };
            let cand = *q - step;
            // A first, undamped-enough proposal that moves the corner less than the tolerance is where the fit
            // would stop after evaluating it: take it without the evaluation (the cost returned is the one
            // before it, which it changes by far less than the noise).
            if attempt == 0 && Vector2::new(step[0], step[1]).norm() < STEP_TOL {
                *q = cand;
                return cost;
            }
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

/// Solves `a x = b` for a symmetric positive definite 9x9 `a` by Cholesky (`a = L L^T`, in place on a copy of
/// the lower triangle), or `None` when `a` is not positive definite (a pivot not above zero, or not finite). The
/// fit's normal equations are this small and solved this often that a fixed-size loop beats a general one.
fn cholesky_solve(a: &M9, b: &V9) -> Option<V9> {
    let mut l = [[0.0f64; 9]; 9];
    for i in 0..9 {
        for j in 0..=i {
            let mut sum = a[(i, j)];
            for (lik, ljk) in l[i][..j].iter().zip(&l[j][..j]) {
                sum -= lik * ljk;
            }
            if i == j {
                if !(sum > 0.0 && sum.is_finite()) {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    // L y = b, then L^T x = y.
    let mut y = [0.0f64; 9];
    for i in 0..9 {
        let mut sum = b[i];
        for k in 0..i {
            sum -= l[i][k] * y[k];
        }
        y[i] = sum / l[i][i];
    }
    let mut x = V9::zeros();
    for i in (0..9).rev() {
        let mut sum = y[i];
        for k in i + 1..9 {
            sum -= l[k][i] * x[k];
        }
        x[i] = sum / l[i][i];
    }
    Some(x)
}

/// Per-pass buffers of [`linear_init`].
#[derive(Default)]
struct Scratch {
    r: Vec<f32>,
}

impl Scratch {
    fn resize(&mut self, n: usize) {
        self.r.resize(n, 0.0);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Weighted cost, J^T W J and J^T W r of the model at `q` over the window: with AVX2 and FMA intrinsics where the
/// CPU has them ([`avx2`]), else [`normal_equations_portable`].
fn normal_equations(win: &Window, q: &V9) -> (f64, M9, V9) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::has_avx2_fma() {
        // SAFETY: the CPU has the features the function is compiled for.
        return unsafe { avx2::normal_equations(win, q) };
    }
    normal_equations_portable(win, q)
}

/// Lanes of a block of pixels: the window is padded to a multiple of this with pixels of weight zero.
const LANES: usize = 8;

/// The unknowns whose Jacobian columns change with the model's state; the others' columns are 1 (`mu`, 5), dx
/// (`gx`, 7) and dy (`gy`, 8), and their products with each other are the window's weighted moments
/// ([`Window::moments`]), not summed per pass.
const STATE_COLUMNS: [usize; 6] = [0, 1, 2, 3, 4, 6];

/// [`normal_equations`] without intrinsics, over blocks of [`LANES`] pixels: per block the model and its gradient,
/// then per-lane `f32` sums of the products of the state-dependent columns with each other (21) and with 1, dx, dy
/// (18), of J^T W r and of the cost; [`assemble`] sums the lanes in `f64`.
fn normal_equations_portable(win: &Window, q: &V9) -> (f64, M9, V9) {
    let m = ModelF32::new(q, win.ox, win.oy, &win.bends);
    let mut vv = [[0.0f32; LANES]; 21];
    let mut vc = [[0.0f32; LANES]; 18];
    let mut jr = [[0.0f32; LANES]; 9];
    let mut cost = [0.0f32; LANES];
    let blocks = win.x.chunks_exact(LANES).zip(win.y.chunks_exact(LANES));
    let blocks = blocks.zip(win.v.chunks_exact(LANES)).zip(win.w.chunks_exact(LANES));
    for (((xs, ys), vs), ws) in blocks {
        for l in 0..LANES {
            let (f, j) = m.eval(xs[l], ys[l]);
            let r = f - vs[l];
            let wr = ws[l] * r;
            cost[l] += wr * r;
            for (o, jk) in jr.iter_mut().zip(j) {
                o[l] += jk * wr;
            }
            let mut p = 0;
            for (ia, &a) in STATE_COLUMNS.iter().enumerate() {
                let wa = ws[l] * j[a];
                for &b in &STATE_COLUMNS[ia..] {
                    vv[p][l] += wa * j[b];
                    p += 1;
                }
                vc[3 * ia][l] += wa;
                vc[3 * ia + 1][l] += wa * j[7];
                vc[3 * ia + 2][l] += wa * j[8];
            }
        }
    }
    let sum = |v: &[f32; LANES]| v.iter().map(|&x| x as f64).sum::<f64>();
    assemble(win, q, &vv.each_ref().map(sum), &vc.each_ref().map(sum), &jr.each_ref().map(sum), sum(&cost))
}

/// The normal equations from the sums of [`normal_equations_portable`] (the products of the state-dependent
/// columns with each other `vv` and with 1, dx, dy `vc`, J^T W r `jr`, the cost) and the window's moments.
fn assemble(win: &Window, q: &V9, vv: &[f64; 21], vc: &[f64; 18], jr: &[f64; 9], cost: f64) -> (f64, M9, V9) {
    let mut jtj = M9::zeros();
    let mut set = |a: usize, b: usize, v: f64| {
        jtj[(a, b)] = v;
        jtj[(b, a)] = v;
    };
    let mut p = 0;
    for (ia, &a) in STATE_COLUMNS.iter().enumerate() {
        for &b in &STATE_COLUMNS[ia..] {
            set(a, b, vv[p]);
            p += 1;
        }
        set(a, 5, vc[3 * ia]);
        set(a, 7, vc[3 * ia + 1]);
        set(a, 8, vc[3 * ia + 2]);
    }
    // 1, dx = x - cx, dy = y - cy against each other, from the moments.
    let [m0, sx, sy, sxx, sxy, syy] = win.moments_about(q[0] - win.ox, q[1] - win.oy);
    set(5, 5, m0);
    set(5, 7, sx);
    set(5, 8, sy);
    set(7, 7, sxx);
    set(7, 8, sxy);
    set(8, 8, syy);
    (cost, jtj, V9::from_column_slice(jr))
}

/// The model in `f32` with coordinates relative to the window origin (see [`Model`] for the formula).
struct ModelF32 {
    cx: f32,
    cy: f32,
    s1: f32,
    c1: f32,
    s2: f32,
    c2: f32,
    inv_s: f32,
    mu: f32,
    a: f32,
    gx: f32,
    gy: f32,
    /// Per line: the curvature across it `nk . Bk` and its derivative in `tk`, `lk . Bk`.
    k1: f32,
    k1t: f32,
    k2: f32,
    k2t: f32,
}

impl ModelF32 {
    fn new(q: &V9, ox: f64, oy: f64, bends: &[Vector2<f64>; 2]) -> Self {
        let (s1, c1) = q[2].sin_cos();
        let (s2, c2) = q[3].sin_cos();
        let [b1, b2] = bends;
        ModelF32 {
            k1: (c1 * b1.x + s1 * b1.y) as f32,
            k1t: (-s1 * b1.x + c1 * b1.y) as f32,
            k2: (c2 * b2.x + s2 * b2.y) as f32,
            k2t: (-s2 * b2.x + c2 * b2.y) as f32,
            cx: (q[0] - ox) as f32,
            cy: (q[1] - oy) as f32,
            s1: s1 as f32,
            c1: c1 as f32,
            s2: s2 as f32,
            c2: c2 as f32,
            inv_s: (1.0 / q[4]) as f32,
            mu: q[5] as f32,
            a: q[6] as f32,
            gx: q[7] as f32,
            gy: q[8] as f32,
        }
    }

    #[inline(always)]
    fn eval(&self, x: f32, y: f32) -> (f32, [f32; 9]) {
        let (dx, dy) = (x - self.cx, y - self.cy);
        // Offsets across (n) and along (t) each line; the lines bent by their curvatures.
        let (n1, t1) = (self.c1 * dx + self.s1 * dy, -self.s1 * dx + self.c1 * dy);
        let (n2, t2) = (self.c2 * dx + self.s2 * dy, -self.s2 * dx + self.c2 * dy);
        let (h1, h2) = (0.5 * t1 * t1, 0.5 * t2 * t2);
        let d1 = n1 - self.k1 * h1;
        let d2 = n2 - self.k2 * h2;
        let (u1, u2) = (d1 * self.inv_s, d2 * self.inv_s);
        let (x1, x2) = (exp_neg_f32(u1 * u1), exp_neg_f32(u2 * u2));
        let (e1, e2) = (erf_with_exp_f32(u1, x1), erf_with_exp_f32(u2, x2));
        const TWO_OVER_SQRT_PI: f32 = std::f32::consts::FRAC_2_SQRT_PI;
        let g1 = TWO_OVER_SQRT_PI * x1 * self.inv_s;
        let g2 = TWO_OVER_SQRT_PI * x2 * self.inv_s;
        let a = self.a;
        let f = self.mu + a * e1 * e2 + self.gx * dx + self.gy * dy;
        let ag1e2 = a * g1 * e2;
        let ae1g2 = a * e1 * g2;
        let (kt1, kt2) = (self.k1 * t1, self.k2 * t2);
        (
            f,
            [
                -(ag1e2 * (self.c1 + kt1 * self.s1) + ae1g2 * (self.c2 + kt2 * self.s2)) - self.gx,
                -(ag1e2 * (self.s1 - kt1 * self.c1) + ae1g2 * (self.s2 - kt2 * self.c2)) - self.gy,
                ag1e2 * (t1 * (1.0 + self.k1 * n1) - self.k1t * h1),
                ae1g2 * (t2 * (1.0 + self.k2 * n2) - self.k2t * h2),
                -(ag1e2 * u1 + ae1g2 * u2),
                1.0,
                e1 * e2,
                dx,
                dy,
            ],
        )
    }
}

/// `1.5 * 2^23`: added to `x log2(e)`, it rounds to the nearest integer k, which then sits in the sum's low bits.
const EXP_SHIFTER: f32 = 12_582_912.0;
/// The bits of `EXP_SHIFTER` less the exponent bias: subtracted from the sum's bits, it leaves `k + 127`.
const EXP_BIAS_BITS: u32 = 0x4B40_0000 - 127;
/// Cody-Waite reduction: ln 2 split into a part exact in few bits and the rest.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;

/// `exp(-t)` for `t >= 0` in `f32`, branch-free (relative error below 3e-7; `t` clamped at 80). Integer
/// operations only on bits, no float-to-integer conversion, so that it vectorises.
#[inline(always)]
fn exp_neg_f32(t: f32) -> f32 {
    let x = -t.min(80.0);
    let shifted = x * std::f32::consts::LOG2_E + EXP_SHIFTER;
    let kf = shifted - EXP_SHIFTER;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2^k: the exponent field k + 127.
    p * f32::from_bits(shifted.to_bits().wrapping_sub(EXP_BIAS_BITS) << 23)
}

/// Abramowitz and Stegun 7.1.26: `erf x = 1 - t (A0 + t (A1 + ...)) exp(-x^2)`, `t = 1 / (1 + P |x|)`.
const ERF_P: f32 = 0.327_591_1;
const ERF_A: [f32; 5] = [0.254_829_6, -0.284_496_74, 1.421_413_8, -1.453_152, 1.061_405_4];

/// erf from exp(-x^2) in `f32`, branch-free (Abramowitz and Stegun 7.1.26).
#[inline(always)]
fn erf_with_exp_f32(x: f32, exp_mx2: f32) -> f32 {
    let a = ERF_A;
    let t = 1.0 / (1.0 + ERF_P * x.abs());
    let poly = t * (a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4]))));
    (1.0 - poly * exp_mx2).copysign(x)
}

fn finish(q: &V9, start: &Vector2<f64>, cost: f64, px: &Window) -> Option<Refined> {
    let c = Vector2::new(q[0], q[1]);
    let s = q[4].abs();
    if !(c.x.is_finite() && c.y.is_finite()) || (c - start).norm() > MAX_MOVE || !(0.2..20.0).contains(&s) {
        return None;
    }
    let wsum: f64 = px.w.iter().map(|&w| w as f64).sum();
    Some(Refined { c, s, contrast: q[6], rms: (cost / wsum).sqrt() })
}

/// Solves for mu, A, gx, gy with the geometry of `q` fixed: the model is linear in them, with columns
/// 1, E1 E2, dx and dy; only E1 E2 is computed per pixel, the products of 1, dx and dy come from the window's
/// moments.
#[inline(always)]
fn linear_init(px: &Window, q: &mut V9, sc: &mut Scratch) -> Option<()> {
    let n = px.len();
    let m = ModelF32::new(q, px.ox, px.oy, &px.bends);
    let e = &mut sc.r[..n];
    for ((e, &x), &y) in e.iter_mut().zip(&px.x[..n]).zip(&px.y[..n]) {
        let (dx, dy) = (x - m.cx, y - m.cy);
        let (t1, t2) = (-m.s1 * dx + m.c1 * dy, -m.s2 * dx + m.c2 * dy);
        let u1 = (m.c1 * dx + m.s1 * dy - 0.5 * m.k1 * t1 * t1) * m.inv_s;
        let u2 = (m.c2 * dx + m.s2 * dy - 0.5 * m.k2 * t2 * t2) * m.inv_s;
        *e = erf_with_exp_f32(u1, exp_neg_f32(u1 * u1)) * erf_with_exp_f32(u2, exp_neg_f32(u2 * u2));
    }
    // sum w e, w e^2, w e dx, w e dy; sum w v, w v e, w v dx, w v dy.
    let mut s = [0.0f64; 8];
    for i in 0..n {
        let (dx, dy) = ((px.x[i] - m.cx) as f64, (px.y[i] - m.cy) as f64);
        let (w, e, v) = (px.w[i] as f64, sc.r[i] as f64, px.v[i] as f64);
        let (we, wv) = (w * e, w * v);
        for (acc, t) in s.iter_mut().zip([we, we * e, we * dx, we * dy, wv, wv * e, wv * dx, wv * dy]) {
            *acc += t;
        }
    }
    let [m0, sx, sy, sxx, sxy, syy] = px.moments_about(m.cx as f64, m.cy as f64);
    let [se, see, sex, sey, sv, sve, svx, svy] = s;
    #[rustfmt::skip]
    let ata = SMatrix::<f64, 4, 4>::new(
        m0, se, sx, sy,
        se, see, sex, sey,
        sx, sex, sxx, sxy,
        sy, sey, sxy, syy,
    );
    let atb = SVector::<f64, 4>::new(sv, sve, svx, svy);
    let sol = ata.cholesky()?.solve(&atb);
    q[5] = sol[0];
    q[6] = sol[1];
    q[7] = sol[2];
    q[8] = sol[3];
    Some(())
}

/// The model in `f64`: the reference the vectorised [`ModelF32`] is tested against.
#[cfg(test)]
struct Model {
    cx: f64,
    cy: f64,
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    inv_s: f64,
    mu: f64,
    a: f64,
    gx: f64,
    gy: f64,
    bends: [Vector2<f64>; 2],
}

#[cfg(test)]
impl Model {
    fn new(q: &V9, bends: [Vector2<f64>; 2]) -> Self {
        let (s1, c1) = q[2].sin_cos();
        let (s2, c2) = q[3].sin_cos();
        let inv_s = 1.0 / q[4];
        Model { cx: q[0], cy: q[1], s1, c1, s2, c2, inv_s, mu: q[5], a: q[6], gx: q[7], gy: q[8], bends }
    }

    /// The value and gradient with respect to q = (cx, cy, t1, t2, s, mu, A, gx, gy) at pixel (x, y), written
    /// directly from the formula (the normals and directions as vectors).
    fn eval(&self, x: f64, y: f64) -> (f64, [f64; 9]) {
        let d = Vector2::new(x - self.cx, y - self.cy);
        let n = [Vector2::new(self.c1, self.s1), Vector2::new(self.c2, self.s2)];
        let l = [Vector2::new(-self.s1, self.c1), Vector2::new(-self.s2, self.c2)];
        let mut e = [0.0; 2];
        let mut de = [0.0; 2]; // d e_k / d d_k
        let mut dist = [0.0; 2];
        let mut dd_dc = [Vector2::zeros(); 2];
        let mut dd_dt = [0.0; 2];
        for k in 0..2 {
            let (nu, tau) = (n[k].dot(&d), l[k].dot(&d));
            let kk = n[k].dot(&self.bends[k]);
            let kt = l[k].dot(&self.bends[k]);
            dist[k] = nu - 0.5 * kk * tau * tau;
            dd_dc[k] = -n[k] + kk * tau * l[k];
            dd_dt[k] = tau + kk * tau * nu - 0.5 * kt * tau * tau;
            let u = dist[k] * self.inv_s;
            e[k] = erf_with_exp(u, exp_neg(u * u));
            de[k] = std::f64::consts::FRAC_2_SQRT_PI * exp_neg(u * u) * self.inv_s;
        }
        let a = self.a;
        let f = self.mu + a * e[0] * e[1] + self.gx * d.x + self.gy * d.y;
        let (w1, w2) = (a * de[0] * e[1], a * e[0] * de[1]);
        let dc = w1 * dd_dc[0] + w2 * dd_dc[1];
        let j = [
            dc.x - self.gx,
            dc.y - self.gy,
            w1 * dd_dt[0],
            w2 * dd_dt[1],
            -(w1 * dist[0] + w2 * dist[1]) * self.inv_s,
            1.0,
            e[0] * e[1],
            d.x,
            d.y,
        ];
        (f, j)
    }
}

/// The model's value and gradient with respect to q = (cx, cy, t1, t2, s, mu, A, gx, gy), the lines bent by
/// `bends`.
#[cfg(test)]
fn model(q: &V9, bends: [Vector2<f64>; 2], x: f64, y: f64) -> (f64, V9) {
    let (f, j) = Model::new(q, bends).eval(x, y);
    (f, V9::from_column_slice(&j))
}

/// `exp(-t)` for `t >= 0`, relative error below 1e-8: range reduction by powers of two and a degree-7 Taylor
/// polynomial on `|r| <= ln 2 / 2`. Zero beyond `t = 700`.
#[cfg(test)]
fn exp_neg(t: f64) -> f64 {
    if t > 700.0 {
        return 0.0;
    }
    let x = -t;
    // Round to nearest by truncating x log2(e) - 1/2 (x <= 0): a plain conversion, where `round` is a libm call
    // on the baseline x86-64 target.
    let k = (x * std::f64::consts::LOG2_E - 0.5) as i64 as f64;
    let r = x - k * std::f64::consts::LN_2;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    p * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Curvature vectors of the tests: straight lines, and lines bent with radii of 400 and 250 px.
    fn test_bends() -> [[Vector2<f64>; 2]; 2] {
        [[Vector2::zeros(); 2], [Vector2::new(0.002, -0.0015), Vector2::new(-0.003, 0.0025)]]
    }

    #[test]
    fn f32_model_matches_the_f64_reference() {
        let q = V9::from_column_slice(&[1000.3, 700.7, 0.3, 1.9, 1.4, 120.0, 80.0, 0.5, -0.3]);
        for bends in test_bends() {
            let m = ModelF32::new(&q, 1000.0, 701.0, &bends);
            for &(x, y) in &[(1001.0, 699.0), (998.0, 703.0), (1000.0, 701.0), (1005.0, 706.0)] {
                let (f, j) = model(&q, bends, x, y);
                let (f32v, j32) = m.eval((x - 1000.0) as f32, (y - 701.0) as f32);
                assert!((f - f32v as f64).abs() < 1e-3, "{f} vs {f32v}");
                for k in 0..9 {
                    assert!((j[k] - j32[k] as f64).abs() < 1e-4 * (1.0 + j[k].abs()), "{k}: {} vs {}", j[k], j32[k]);
                }
            }
        }
    }

    #[test]
    fn bend_of_three_points_on_a_circle() {
        let on =
            |deg: f64| Vector2::new(300.0 + 100.0 * deg.to_radians().cos(), 200.0 + 100.0 * deg.to_radians().sin());
        let centre = Vector2::new(300.0, 200.0);
        for p in [on(30.0), on(42.0), on(50.0)] {
            let b = bend_at(p, [on(30.0), on(42.0), on(55.0)]);
            assert!((b - (centre - p) / 1e4).norm() < 1e-12, "{b:?}");
        }
        let line = [Vector2::new(0.0, 1.0), Vector2::new(10.0, 3.0), Vector2::new(20.0, 5.0)];
        assert_eq!(bend_at(line[0], line), Vector2::zeros());
        assert_eq!(bend_at(line[0], [line[0]; 3]), Vector2::zeros());
    }

    #[test]
    fn fast_exp_is_accurate() {
        for i in 0..=8000 {
            let t = i as f32 / 100.0;
            let (a, b) = (exp_neg_f32(t) as f64, (-(t as f64)).exp());
            assert!((a - b).abs() <= 3e-7 * b + 1e-37, "{t}: {a} vs {b}");
        }
        for i in 0..=70000 {
            let t = i as f64 / 100.0;
            let (a, b) = (exp_neg(t), (-t).exp());
            assert!((a - b).abs() <= 1e-8 * b + 1e-300, "{t}: {a} vs {b}");
        }
    }

    #[test]
    fn f32_erf_is_accurate() {
        for i in -400..=400 {
            let x = i as f32 / 100.0;
            let e = erf_with_exp_f32(x, exp_neg_f32(x * x)) as f64;
            assert!((e - libm::erf(x as f64)).abs() < 5e-7, "{x}");
        }
    }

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
        for bends in test_bends() {
            for &(x, y) in &[(11.0, 9.0), (8.0, 12.0), (10.0, 10.0), (15.0, 4.0)] {
                let (_, j) = model(&q, bends, x, y);
                for k in 0..9 {
                    let h = 1e-6;
                    let (mut a, mut b) = (q, q);
                    a[k] += h;
                    b[k] -= h;
                    let num = (model(&a, bends, x, y).0 - model(&b, bends, x, y).0) / (2.0 * h);
                    assert!((num - j[k]).abs() < 1e-5 * (1.0 + num.abs()), "param {k}: {} vs {num}", j[k]);
                }
            }
        }
    }

    #[test]
    fn prefilter_patches_equal_the_blurred_image() {
        let (w, h) = (37usize, 29usize);
        let data = (0..w * h).map(|i| ((i * 7919) % 251) as f32).collect();
        let img = GreyImage { width: w, height: h, data };
        let full = crate::imgproc::gaussian_blur(&img, 1.0);
        let mut pf = Prefilter::new(1.0);
        // Inside, and touching every border (where the kernel reaches past the image and is clamped).
        let (xe, ye) = (w as isize - 11, h as isize - 11);
        for &(x0, y0, side) in &[(10isize, 8isize, 9usize), (0, 0, 7), (xe, ye, 11), (0, 15, 5)] {
            let p = pf.smooth(&img, x0, y0, side).to_vec();
            for j in 0..side {
                for i in 0..side {
                    let want = full.at(x0 as usize + i, y0 as usize + j);
                    let got = p[j * side + i];
                    assert!((got - want).abs() < 1e-3, "({x0},{y0}) {i},{j}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn recovers_a_sampled_model_corner() {
        let truth = V9::from_column_slice(&[20.37, 19.81, 0.2, 1.5, 1.3, 120.0, 80.0, 0.3, 0.1]);
        let (w, h) = (41, 41);
        let d0 = Vector2::new((0.2f64 + 1.4).cos(), (0.2f64 + 1.4).sin());
        let d1 = Vector2::new((1.5f64 - 1.4).cos(), (1.5f64 - 1.4).sin());
        let [straight, bent] = test_bends();
        for bends in [straight, bent] {
            let data = (0..w * h).map(|i| model(&truth, bends, (i % w) as f64, (i / w) as f64).0 as f32).collect();
            let img = GreyImage { width: w, height: h, data };
            let r =
                CornerFitter::default().fit_bent(&img, Vector2::new(20.0, 20.2), [d0, d1], bends, 12.0).expect("fit");
            assert!((r.c - Vector2::new(20.37, 19.81)).norm() < 1e-4, "{:?}", r.c);
            if bends == bent {
                // Fitted with straight lines, the bent junction's corner moves towards the lines' concave side.
                let r = fit_corner(&img, Vector2::new(20.0, 20.2), [d0, d1], 12.0).expect("fit");
                let err = r.c - Vector2::new(20.37, 19.81);
                eprintln!("straight fit of a bent junction: error {err:?}");
                assert!(err.norm() > 0.01, "{err:?}");
            }
        }
    }

    /// The blocked normal equations (constant columns from the window's moments, padding of weight zero) against
    /// sums in `f64` over the window's pixels of the reference model, on windows whose pixel counts are and are
    /// not multiples of the lanes, with straight and bent lines.
    #[test]
    fn normal_equations_match_the_f64_sums() {
        let q = V9::from_column_slice(&[20.37, 19.81, 0.2, 1.5, 1.3, 120.0, 80.0, 0.3, 0.1]);
        let (w, h) = (41, 41);
        let truth = V9::from_column_slice(&[20.2, 19.9, 0.25, 1.45, 1.1, 118.0, 83.0, 0.2, 0.15]);
        for bends in test_bends() {
            let data = (0..w * h).map(|i| model(&truth, bends, (i % w) as f64, (i / w) as f64).0 as f32).collect();
            let img = GreyImage { width: w, height: h, data };
            for radius in [5.0, 6.3, 9.0, 12.0] {
                let mut win = Window { bends, ..Window::default() };
                assert!(win.fill(&img, Vector2::new(20.3, 19.6), radius, None));
                for (path, (cost, jtj, jtr)) in
                    [("dispatched", normal_equations(&win, &q)), ("portable", normal_equations_portable(&win, &q))]
                {
                    let reference = Model::new(&q, bends);
                    let (mut c64, mut a64, mut b64) = (0.0, M9::zeros(), V9::zeros());
                    for i in 0..win.len() {
                        let (x, y) = (win.x[i] as f64 + win.ox, win.y[i] as f64 + win.oy);
                        let (f, g) = reference.eval(x, y);
                        let jv = V9::from_column_slice(&g);
                        let r = f - win.v[i] as f64;
                        let wt = win.w[i] as f64;
                        c64 += wt * r * r;
                        a64 += wt * jv * jv.transpose();
                        b64 += wt * r * jv;
                    }
                    let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale;
                    assert!(rel(cost, c64, c64.abs().max(1.0)) < 1e-4, "{path}, radius {radius}: cost {cost} vs {c64}");
                    let scale = a64.abs().max();
                    for (a, b) in jtj.iter().zip(a64.iter()) {
                        assert!(rel(*a, *b, scale) < 1e-5, "{path}, radius {radius}: J^T W J {a} vs {b}");
                    }
                    let scale = b64.abs().max();
                    for (a, b) in jtr.iter().zip(b64.iter()) {
                        assert!(rel(*a, *b, scale) < 1e-4, "{path}, radius {radius}: J^T W r {a} vs {b}");
                    }
                }
            }
        }
    }

    /// The fixed-size Cholesky solve against nalgebra's on a random positive definite system, and its refusal of
    /// an indefinite one.
    #[test]
    fn cholesky_solve_matches_nalgebra() {
        let mut rng = crate::rng::Rng::new(7);
        let g = M9::from_fn(|_, _| rng.normal());
        let a = g * g.transpose() + M9::identity() * 0.1;
        let b = V9::from_fn(|_, _| rng.normal());
        let x = cholesky_solve(&a, &b).expect("positive definite");
        let reference = a.cholesky().expect("positive definite").solve(&b);
        assert!((x - reference).norm() < 1e-10 * reference.norm(), "{x} vs {reference}");
        let mut indefinite = a;
        indefinite[(4, 4)] = -1.0;
        assert!(cholesky_solve(&indefinite, &b).is_none());
    }
}
