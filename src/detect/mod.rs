//! The checkerboard detector.
//!
//! Pipeline, per image:
//! 1. a working image (the input, or the input halved when it is large) smoothed by a Gaussian;
//! 2. corner candidates: local maxima of the saddle response (minus the Hessian determinant), refined to the
//!    saddle point of the smoothed image and kept when a ring around them shows an X-junction, which also gives
//!    the directions of the two grid lines through the corner ([`candidates`]);
//! 3. a grid grown from seed corners, row by row, predicting each corner quadratically from the previous ones
//!    and searching again for corners the candidate list missed ([`grid`]);
//! 4. when a grid of exactly the board's size is found: every corner refined by fitting a blurred X-junction
//!    model ([`refine`]) to the raw pixels, or (the precise preset) to the pixels pre-filtered by a small Gaussian;
//!    where the grid lines are visibly curved (a fisheye), refined again with the model's lines bent by the
//!    curvature of the refined grid through the corner and its neighbours; then put in the canonical order
//!    ([`order`]).
//!
//! Time is bounded: a fixed number of seeds is tried, and a second scale only when the first found part of a board.

pub mod candidates;
pub mod filter;
pub mod grid;
pub mod order;
pub mod refine;
mod report;

pub use report::{detect_files, detect_path, DetectionReport, ImageDetection};

use nalgebra::Vector2;

use crate::board::BoardSize;
use crate::imageio::GreyImage;
use candidates::{Candidate, ResponseMap, RELATIVE_THRESHOLD, RESPONSE_FLOOR};
use grid::{GridFinder, MAX_SEEDS};

/// Settings of the detector; the defaults suit all the data sets we test on.
#[derive(Clone, Debug)]
pub struct DetectOptions {
    /// Standard deviation of the smoothing at the working scale, pixels.
    pub sigma: f32,
    /// Images whose smaller side is at least this are searched at half resolution first, and at full resolution
    /// only when the first search found part of a board (corners are always refined at full resolution).
    pub half_resolution_from: usize,
    /// Radius of the ring test, pixels at the working scale.
    pub ring_radius: f64,
    /// Largest radius of the refinement window, pixels.
    pub refine_radius: f64,
    /// Standard deviation of a Gaussian that smooths the full-resolution pixels the refinement fits (computed for
    /// each window only; at most a quarter of the window's radius), pixels; 0: the fit sees the raw pixels. The
    /// model stays exact, since a Gaussian-blurred X-junction blurred again is one with edge width
    /// `sqrt(s^2 + 2 sigma^2)`, while what real cameras add at the pixel scale (a coarser sampling lattice behind
    /// the delivered pixels: binning, demosaicing, resampling; compression) is smoothed away instead of pulling
    /// sharp edges towards that lattice. See [`PRECISE_REFINE_PREFILTER`].
    pub refine_prefilter: f32,
    /// After the fit, correct every corner for the curvature of its grid lines (a fisheye's, strong distortion's)
    /// from its refined neighbours (`docs/detect.md`, step 4): the straight-line fit puts such corners towards the lines'
    /// concave side, by up to 0.02 px on a fisheye. Costs 10 to 60 % more refinement time, less on near-straight
    /// grids.
    pub bent_lines: bool,
}

impl Default for DetectOptions {
    /// The detector's defaults: refinement windows of at most [`FAST_REFINE_RADIUS`] px (as fast as OpenCV's
    /// classic detector with `cornerSubPix`).
    fn default() -> Self {
        Self {
            sigma: 1.5,
            half_resolution_from: 400,
            ring_radius: 3.5,
            refine_radius: FAST_REFINE_RADIUS,
            refine_prefilter: 0.0,
            bent_lines: false,
        }
    }
}

impl DetectOptions {
    /// The settings `rigcal calibrate` uses: refinement windows of up to [`PRECISE_REFINE_RADIUS`] px where the
    /// squares allow, on the image pre-filtered by a Gaussian of [`PRECISE_REFINE_PREFILTER`] px. Larger windows
    /// average out what real images add to the ideal corner (print texture, sharpening halos, noise): on kuka_2
    /// the calibration RMS goes from 0.146 px to 0.103 px, on the underwater air set from 0.265 to 0.233, at about
    /// twice the detection time; the pre-filter takes kuka_2 on to 0.079 px (below). Corners are corrected for
    /// curved grid lines ([`DetectOptions::bent_lines`]).
    pub fn precise() -> Self {
        Self {
            refine_radius: PRECISE_REFINE_RADIUS,
            refine_prefilter: PRECISE_REFINE_PREFILTER,
            bent_lines: true,
            ..Self::default()
        }
    }
}

/// Largest refinement radius of [`DetectOptions::default`], pixels.
pub const FAST_REFINE_RADIUS: f64 = 6.0;
/// Largest refinement radius of [`DetectOptions::precise`], pixels.
pub const PRECISE_REFINE_RADIUS: f64 = 12.0;
/// Pre-filter of [`DetectOptions::precise`]: Gaussian sigma in pixels (issue 3, item 1).
///
/// The fit assumes pixels that sample a Gaussian-blurred junction. Real images often hold a coarser lattice: on
/// kuka_2 (1920x1200) grey-level steps between pixels `2k+1` and `2k+2` are on average 1.8 times those between
/// `2k` and `2k+1`, in both axes, as in a binned or demosaiced capture interpolated to full size. Where the grid
/// lines run along the pixel axes the fitted corners then lock onto that 2-px lattice: the error is a function of
/// the corner's position modulo 2 px with an amplitude of 0.13 px, and the views with axis-aligned lines had twice
/// the calibration residual of the others. A Gaussian of 1 px leaves the blurred-junction model exact and halves
/// that amplitude: kuka_2 RMS 0.103 -> 0.079 px (OpenCV SB 0.082); on renders (blur 0.7, noise 2, radius 12)
/// the median error goes 0.0081 -> 0.0087 px (the fast preset's is 0.0100), on JPEG renders (quality 75) it
/// improves, 0.0128 -> 0.0113 px. 1.5 px gives kuka_2 0.076 but costs more on ideal renders. Figures and the
/// diagnosis: `docs/detect.md`, step 4.
pub const PRECISE_REFINE_PREFILTER: f32 = 1.0;

/// Most candidates kept per corner of the board (plus a fixed allowance).
const CANDIDATES_PER_CORNER: usize = 5;
const CANDIDATES_EXTRA: usize = 200;
/// Responses below this multiple of the typical (median absolute) response are texture or noise.
const NOISE_MULTIPLE: f32 = 10.0;
/// X-junctions a half-resolution search must see, without a grid, for the full-resolution search to follow.
const MIN_JUNCTIONS_FOR_FULL_RESOLUTION: usize = 4;
/// Fraction of the strongest response below which pixels are not considered for maxima at all.
const PREFILTER_FRACTION: f32 = 0.005;
/// Corners looked for again at a predicted place may be this much weaker than the candidate threshold.
const RESCUE_FRACTION: f32 = 0.25;
/// Smallest refinement window radius, pixels.
const MIN_REFINE_RADIUS: f64 = 2.5;
/// Fraction of the distance to the nearest neighbouring corner that the refinement window may reach.
const REFINE_RADIUS_FRACTION: f64 = 0.5;
/// A corner is corrected for its grid lines' curvature where a line's sagitta over the refinement window exceeds
/// this, pixels (the refinement with [`DetectOptions::bent_lines`]): the straight fit's bias is about a sixth of the sagitta.
pub const BENT_SAGITTA_PX: f64 = 1e-3;
/// ... and fitted again, its window centred on it, where the sagitta exceeds this (a fisheye's grid lines; the
/// lines of a pinhole lens with moderate distortion stay below it but near its border).
pub const BENT_REFIT_SAGITTA_PX: f64 = 0.02;

/// What the detector found in one image.
#[derive(Clone, Debug)]
pub struct BoardDetection {
    /// The board's inner corners in canonical order, or empty when not found.
    pub corners: Vec<Vector2<f64>>,
    /// Why the board was not found (the largest partial grid), when it was not.
    pub note: Option<String>,
    /// How many corners kept their coarse position because the model fit failed.
    pub unrefined: usize,
}

impl BoardDetection {
    /// Whether the whole board was found.
    pub fn found(&self) -> bool {
        !self.corners.is_empty()
    }
}

/// Finds a `size` board in a grey image.
pub fn detect_board(img: &GreyImage, size: BoardSize, opts: &DetectOptions) -> BoardDetection {
    let first_level = if img.width.min(img.height) >= opts.half_resolution_from { 1 } else { 0 };
    let mut best_partial = (0usize, 0usize);
    let mut junctions = 0;
    let levels: &[u32] = if first_level == 1 { &[1, 0] } else { &[0, 1] };
    for (attempt, &level) in levels.iter().enumerate() {
        // After a half-resolution search, the full-resolution one follows when the first saw part of a board or
        // at least a few X-junctions (boards with small squares show little at half resolution), and never after
        // a grid larger than the board. After a full-resolution search, the half-resolution one only follows when
        // part of a board was seen (heavy blur). So an image without a board costs little more than one scale.
        let larger = !fits(best_partial, size);
        let saw_part = best_partial.0 * best_partial.1 >= 9;
        let promising = saw_part || junctions >= MIN_JUNCTIONS_FOR_FULL_RESOLUTION;
        if attempt > 0 && (larger || (level == 1 && !saw_part) || (level == 0 && !promising)) {
            break;
        }
        if level == 1 && img.width.min(img.height) < 200 {
            continue;
        }
        match detect_at_level(img, size, opts, level) {
            Ok(corners) => {
                let (corners, unrefined) = refine_all(img, &corners, opts);
                let ordered = order::canonical_order(&corners, size, img);
                if let Some(c) = ordered {
                    return BoardDetection { corners: c, note: None, unrefined };
                }
            }
            Err(miss) => {
                junctions = junctions.max(miss.junctions);
                let partial = miss.partial;
                if !fits(partial, size) || partial.0 * partial.1 > best_partial.0 * best_partial.1 {
                    best_partial = partial;
                }
            }
        }
    }
    let note = if !fits(best_partial, size) {
        format!(
            "no {size} board: found a grid of corners larger than the board ({}x{} and growing); is the board size right?",
            best_partial.0, best_partial.1
        )
    } else if best_partial.0 * best_partial.1 >= 4 {
        format!("no {size} board: the largest grid of corners found is {}x{}", best_partial.0, best_partial.1)
    } else {
        format!("no {size} board: no grid of corners found")
    };
    BoardDetection { corners: Vec::new(), note: Some(note), unrefined: 0 }
}

/// Whether a `w x h` grid fits inside the board in one of its two orientations.
fn fits(g: (usize, usize), size: BoardSize) -> bool {
    let (c, r) = (size.cols as usize, size.rows as usize);
    (g.0 <= c && g.1 <= r) || (g.0 <= r && g.1 <= c)
}

/// What a search at one scale saw when it did not find the board.
struct LevelMiss {
    /// The largest partial grid, or the grid larger than the board that ended the search.
    partial: (usize, usize),
    /// X-junction candidates (ring test passed).
    junctions: usize,
}

/// Finds the grid at one scale; returns the grid (full-resolution coarse positions, `[row][col]`) or what it saw.
fn detect_at_level(
    img: &GreyImage,
    size: BoardSize,
    opts: &DetectOptions,
    level: u32,
) -> Result<Vec<Vec<Vector2<f64>>>, LevelMiss> {
    let mut buffers = Buffers::take();
    let result = search_level(img, size, opts, level, &mut buffers);
    buffers.put_back();
    result
}

/// The working images' pixel buffers, kept per thread between images: the images of a folder have one size, so
/// after the first the searches allocate none (a fresh multi-megabyte buffer costs its page faults, more than
/// the filter that fills it: 2 ms of a 1920x1200 search).
#[derive(Default)]
struct Buffers {
    half: Vec<f32>,
    tmp: Vec<f32>,
    smooth: Vec<f32>,
    resp: Vec<f32>,
}

thread_local! {
    static BUFFERS: std::cell::Cell<Buffers> = std::cell::Cell::new(Buffers::default());
}

impl Buffers {
    /// This thread's buffers (empty ones for a search inside a search).
    fn take() -> Self {
        BUFFERS.take()
    }

    /// Keeps the buffers for this thread's next search.
    fn put_back(self) {
        BUFFERS.set(self);
    }
}

/// [`detect_at_level`] with its working images in `buffers` (given back there).
fn search_level(
    img: &GreyImage,
    size: BoardSize,
    opts: &DetectOptions,
    level: u32,
    buffers: &mut Buffers,
) -> Result<Vec<Vec<Vector2<f64>>>, LevelMiss> {
    let blur = |src: &GreyImage, buffers: &mut Buffers| {
        let out = std::mem::take(&mut buffers.smooth);
        crate::imgproc::gaussian_blur_into(src, opts.sigma, crate::imgproc::DETECT_RADIUS_SIGMAS, &mut buffers.tmp, out)
    };
    let smooth = if level == 1 {
        let half = filter::downsample2_into(img, std::mem::take(&mut buffers.half));
        let smooth = blur(&half, buffers);
        buffers.half = half.data;
        smooth
    } else {
        blur(img, buffers)
    };
    let map = ResponseMap::with_buffer(&smooth, std::mem::take(&mut buffers.resp));
    let result = grid_at_level(&map, size, opts, level);
    buffers.resp = map.resp;
    buffers.smooth = smooth.data;
    result
}

/// The corner candidates of a level's response map and the grid grown from them.
fn grid_at_level(
    map: &ResponseMap,
    size: BoardSize,
    opts: &DetectOptions,
    level: u32,
) -> Result<Vec<Vec<Vector2<f64>>>, LevelMiss> {
    // Responses far below the strongest cannot be corners of a visible board: skipping them makes the
    // non-maximum suppression cheap. The final threshold is set from the maxima below.
    let peak = map.peak;
    let noise = map.typical_response();
    let maxima = map.local_maxima((PREFILTER_FRACTION * peak).max(NOISE_MULTIPLE * noise).max(RESPONSE_FLOOR));
    if maxima.is_empty() {
        return Err(LevelMiss { partial: (0, 0), junctions: 0 });
    }
    // Reference level: a response typical of the board's corners if there is a board.
    let k = (size.count() / 3).clamp(1, maxima.len()) - 1;
    let reference = maxima[k].2;
    let threshold = (RELATIVE_THRESHOLD * reference).max(RESPONSE_FLOOR);
    let cap = CANDIDATES_PER_CORNER * size.count() + CANDIDATES_EXTRA;
    let cands: Vec<Candidate> = maxima
        .iter()
        .take_while(|m| m.2 >= threshold)
        .take(cap)
        .filter_map(|&(x, y, _)| map.candidate_at(Vector2::new(x as f64, y as f64), opts.ring_radius))
        .collect();
    let n0 = cands.len();
    let mut finder = GridFinder::new(cands, map, opts.ring_radius, (RESCUE_FRACTION * threshold).max(RESPONSE_FLOOR));
    let max_side = size.cols.max(size.rows) as usize;
    let mut best = (0, 0);
    for seed in 0..n0.min(MAX_SEEDS) {
        let Some(g) = finder.grow(seed, max_side) else { continue };
        let (w, h) = g.dims();
        if (w, h) == (size.cols as usize, size.rows as usize) || (w, h) == (size.rows as usize, size.cols as usize) {
            let scale = (1u32 << level) as f64;
            let offset = (scale - 1.0) / 2.0;
            return Ok(g
                .rows
                .iter()
                .map(|r| r.iter().map(|&i| finder.cands[i].p * scale + Vector2::new(offset, offset)).collect())
                .collect());
        }
        if !fits((w, h), size) {
            // Every seed on this grid would grow the same grid: stop here.
            return Err(LevelMiss { partial: (w, h), junctions: n0 });
        }
        if w * h > best.0 * best.1 {
            best = (w, h);
        }
    }
    Err(LevelMiss { partial: best, junctions: n0 })
}

/// Refines every corner of a grid on the raw image (pre-filtered by `opts.refine_prefilter` in each window).
/// Returns the refined grid and how many kept their coarse place.
///
/// Then, with [`DetectOptions::bent_lines`] (the precise preset), the grid lines' curvature: each corner's two
/// lines get curvature vectors `B` from the circle through the
/// refined corner and its two neighbours along the line ([`refine::bend_at`]; at the grid's border, the next
/// two). Where a line's sagitta over the window, `|B| r^2 / 2`, exceeds [`BENT_SAGITTA_PX`], the corner is
/// corrected for the bend by one Gauss-Newton step on its window ([`refine::CornerFitter::refit_bent`]); past
/// [`BENT_REFIT_SAGITTA_PX`] it is fitted again from its refined place, the window centred there, with both lines
/// bent ([`refine::CornerFitter::fit_bent`]). On noise-free fisheye renders (Mei, 800x503, blur 0.7) this takes
/// the mean error at 70 to 80 degrees off the axis from 0.019 px, nearly all of it towards the image centre, to
/// 0.004 px (`docs/detect.md`, step 4).
fn refine_all(img: &GreyImage, grid: &[Vec<Vector2<f64>>], opts: &DetectOptions) -> (Vec<Vec<Vector2<f64>>>, usize) {
    let h = grid.len();
    let w = grid[0].len();
    let mut out = grid.to_vec();
    let mut kept: Vec<Vec<Option<(refine::KeptFit, f64)>>> = (0..h).map(|_| (0..w).map(|_| None).collect()).collect();
    let mut unrefined = 0;
    let mut fitter = refine::CornerFitter::with_prefilter(opts.refine_prefilter);
    for r in 0..h {
        for c in 0..w {
            let p = grid[r][c];
            // The next corner's pixels, fetched while this one is fitted.
            let next = if c + 1 < w { Some(grid[r][c + 1]) } else { grid.get(r + 1).map(|row| row[0]) };
            if let Some(n) = next {
                refine::prefetch_window(img, n, opts.refine_radius);
            }
            let along = |a: Vector2<f64>, b: Vector2<f64>| (b - a).normalize();
            let row_dir = along(grid[r][c.saturating_sub(1)], grid[r][(c + 1).min(w - 1)]);
            let col_dir = along(grid[r.saturating_sub(1)][c], grid[(r + 1).min(h - 1)][c]);
            let mut nearest = f64::MAX;
            for (dr, dc) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
                let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                if rr >= 0 && cc >= 0 && (rr as usize) < h && (cc as usize) < w {
                    nearest = nearest.min((grid[rr as usize][cc as usize] - p).norm());
                }
            }
            let radius = (REFINE_RADIUS_FRACTION * nearest).clamp(MIN_REFINE_RADIUS, opts.refine_radius);
            // The fit's window and unknowns are kept only for the curvature correction below.
            let fitted = if opts.bent_lines {
                fitter.fit_kept(img, p, [row_dir, col_dir], radius).map(|(f, k)| (f, Some(k)))
            } else {
                fitter.fit(img, p, [row_dir, col_dir], radius).map(|f| (f, None))
            };
            match fitted {
                Some((f, k)) => {
                    out[r][c] = f.c;
                    kept[r][c] = k.map(|k| (k, radius));
                }
                None => unrefined += 1,
            }
        }
    }
    // Three consecutive indices of a line of `n >= 3` corners around index `i` (the first or last three at its
    // ends).
    let triple = |i: usize, n: usize| {
        let lo = i.saturating_sub(1).min(n - 3);
        [lo, lo + 1, lo + 2]
    };
    if !opts.bent_lines {
        return (out, unrefined);
    }
    let first = out.clone();
    for r in 0..h {
        for c in 0..w {
            let Some((k, radius)) = &mut kept[r][c] else { continue };
            let p = first[r][c];
            let bend = |line: Option<[Vector2<f64>; 3]>| line.map_or(Vector2::zeros(), |l| refine::bend_at(p, l));
            let bends = [
                bend((w >= 3).then(|| triple(c, w).map(|i| first[r][i]))),
                bend((h >= 3).then(|| triple(r, h).map(|i| first[i][c]))),
            ];
            let sagitta = 0.5 * *radius * *radius * bends[0].norm().max(bends[1].norm());
            if sagitta > BENT_REFIT_SAGITTA_PX {
                let along = |a: Vector2<f64>, b: Vector2<f64>| (b - a).normalize();
                let dirs = [
                    along(first[r][c.saturating_sub(1)], first[r][(c + 1).min(w - 1)]),
                    along(first[r.saturating_sub(1)][c], first[(r + 1).min(h - 1)][c]),
                ];
                if let Some(f) = fitter.fit_bent(img, p, dirs, bends, *radius) {
                    out[r][c] = f.c;
                }
            } else if sagitta > BENT_SAGITTA_PX {
                if let Some(f) = fitter.refit_bent(k, bends) {
                    out[r][c] = f.c;
                }
            }
        }
    }
    (out, unrefined)
}
