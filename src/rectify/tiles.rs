//! Tiled polynomial maps: seed 000's fast omnidirectional-to-pinhole mapping (its eq. 1 per tile).
//!
//! The output image is split into square tiles of `T x T` pixels (the last column and row of tiles may be
//! narrower). In tile-local coordinates `s = (x - x_c) / h_x`, `t = (y - y_c) / h_y` in `[-1, 1]` (`x_c`, `y_c` the
//! tile's centre, `h_x`, `h_y` half its extent between the outer pixel centres), the source pixel is the
//! tensor-product polynomial of order `n`
//!
//! ```text
//! u(s, t) = sum_{i, j <= n} a_ij s^i t^j,    v(s, t) = sum_{i, j <= n} b_ij s^i t^j
//! ```
//!
//! fitted to the exact map at `m x m` Chebyshev-Lobatto nodes of the tile (`s_k = -cos(pi k / (m - 1))`, which
//! include the tile's corners): with `m = n + 1` the polynomial interpolates the nodes; with `m = n + 2` (the
//! default, [`TileFit::LeastSquares`]) it is their least-squares fit; [`TileFit::Minimax`] minimises the largest
//! distance over the nodes and the check points instead (a second-order cone program solved by clarabel, pure
//! Rust). Each fit is checked at the `(2m - 1) x (2m - 1)` grid of the nodes and the midpoints between them; a
//! tile whose check error exceeds the bound, or with a node the model cannot project, keeps its exact values
//! instead (a *fallback tile*, `T x T x 8` bytes).
//!
//! Evaluation is per output row: for every tile the row's polynomial in `s` (`n + 1` coefficients per coordinate,
//! summed in `f64`), then Horner's rule in `f32` per pixel, which vectorises. [`remap_tiled`] samples an image
//! through the tiles without ever holding the dense map.
//!
//! [`TiledMap::build_auto`] chooses the order and the tile size: among orders 2 to 5 and tile sizes 8 to 256 the
//! smallest memory (coefficients plus fallback tiles) whose check errors meet half the requested bound. The
//! bound is then verified at every output pixel against the exact map ([`TiledMap::verify`]), and tiles that miss
//! it become fallback tiles, so the stated maximum error holds at every pixel.

use std::time::Instant;

use nalgebra::DMatrix;

use super::maps::UndistortMap;
use super::remap::{remap_rows_with, Sample};
use super::stereo::require_central;
use super::view::OutputRays;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::imageio::{GreyImage, GreyImage8};

/// Lowest and highest polynomial order [`TiledMap::build_auto`] tries.
pub const ORDERS: std::ops::RangeInclusive<usize> = 2..=5;
/// Tile sizes [`TiledMap::build_auto`] tries, pixels.
pub const TILE_SIZES: &[usize] = &[256, 192, 128, 96, 80, 64, 48, 40, 32, 24, 16, 8];
/// Highest polynomial order a tiled map may have.
pub const MAX_ORDER: usize = 7;

/// How each tile's polynomial is fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileFit {
    /// Least squares at `(n + 2)^2` Chebyshev-Lobatto nodes (a fixed linear map of the node values: the same for
    /// every tile, so a fit costs a few hundred flops).
    LeastSquares,
    /// Minimise the largest distance over the nodes and the check points (clarabel, a second-order cone
    /// program per tile). Slower to build; compare with least squares in `bench/tiles_vs_opencv.py`.
    Minimax,
}

/// What a tiled build reports.
#[derive(Clone, Debug, PartialEq)]
pub struct TileStats {
    /// Largest check-point error over the polynomial tiles, pixels (not the per-pixel figure; see
    /// [`TiledMap::verify`]).
    pub check_max_px: f64,
    /// Tiles that keep their exact values.
    pub fallback_tiles: usize,
    /// Points projected through the model.
    pub projections: usize,
    /// Wall time of the build, milliseconds.
    pub build_ms: f64,
}

/// The error of a tiled map against the exact map at every output pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TileErrors {
    /// Largest distance, pixels.
    pub max_px: f64,
    /// Root mean square distance, pixels.
    pub rms_px: f64,
    /// Pixels compared (both maps finite).
    pub pixels: usize,
    /// Pixels finite in one map only (must be 0).
    pub mismatched: usize,
}

/// A tiled polynomial map (see the module's documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct TiledMap {
    /// Output width, pixels.
    pub width: usize,
    /// Output height, pixels.
    pub height: usize,
    /// Tile side, pixels.
    pub tile: usize,
    /// Tiles across and down.
    pub grid: [usize; 2],
    /// Polynomial order `n`.
    pub order: usize,
    /// The fit used.
    pub fit: TileFit,
    /// Per tile (row-major), `2 (n + 1)^2` coefficients: `a_ij` at `i * (n + 1) + j`, then the `b_ij`.
    coeffs: Vec<f32>,
    /// Per tile: `None` for a polynomial tile, else the offset of its exact values in `exact` (x, y interleaved,
    /// row-major within the tile).
    fallback: Vec<Option<u32>>,
    exact: Vec<f32>,
    /// Values of fallback tiles counted but not filled (the automatic choice's trial builds).
    unfilled: usize,
}

/// A tile's pixel extent.
#[derive(Clone, Copy, Debug)]
struct Extent {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
}

impl Extent {
    fn centre_half(start: usize, len: usize) -> (f64, f64) {
        let half = (len as f64 - 1.0) / 2.0;
        (start as f64 + half, half.max(0.5))
    }
    /// Pixel position of local coordinate `(s, t)`.
    fn pixel(&self, s: f64, t: f64) -> (f64, f64) {
        let (xc, hx) = Self::centre_half(self.x0, self.w);
        let (yc, hy) = Self::centre_half(self.y0, self.h);
        (xc + hx * s, yc + hy * t)
    }
}

/// The fixed linear algebra of one `(order, nodes)` pair.
struct Basis {
    n1: usize,
    /// The `m` Chebyshev-Lobatto nodes.
    nodes: Vec<f64>,
    /// The `2m - 1` check coordinates (nodes and midpoints).
    checks: Vec<f64>,
    /// `(n + 1) x m` least-squares solution operator of the 1-D monomial Vandermonde at the nodes.
    pinv: DMatrix<f64>,
}

impl Basis {
    fn new(order: usize, m: usize) -> Result<Self> {
        let nodes: Vec<f64> = if m == 1 {
            vec![0.0]
        } else {
            (0..m).map(|k| -(std::f64::consts::PI * k as f64 / (m - 1) as f64).cos()).collect()
        };
        let mut checks = Vec::with_capacity(2 * m - 1);
        for (k, &s) in nodes.iter().enumerate() {
            if k > 0 {
                checks.push(-(std::f64::consts::PI * (k as f64 - 0.5) / (m - 1) as f64).cos());
            }
            checks.push(s);
        }
        let n1 = order + 1;
        let v = DMatrix::from_fn(m, n1, |r, c| nodes[r].powi(c as i32));
        let pinv =
            v.pseudo_inverse(1e-12).map_err(|e| Error::InvalidArgument(format!("tile basis of order {order}: {e}")))?;
        Ok(Self { n1, nodes, checks, pinv })
    }

    /// Tensor least squares: `C = P F P^T` for node values `F` (`m x m`, row = t index, column = s index); the
    /// result is indexed `[i (power of s)][j (power of t)]` as `i * n1 + j`.
    fn fit(&self, f: &DMatrix<f64>, out: &mut [f64]) {
        // F is indexed (t_k, s_l); C[i][j] = sum_{k,l} P[i][l] P[j][k] F[k][l].
        let tmp = &self.pinv * f.transpose(); // (n1 x m): index (i, k) over s-power i and t node k
        let c = tmp * self.pinv.transpose(); // (n1 x n1): (i, j)
        for i in 0..self.n1 {
            for j in 0..self.n1 {
                out[i * self.n1 + j] = c[(i, j)];
            }
        }
    }
}

/// Evaluates `sum a_ij s^i t^j` (`a` as in [`TiledMap`]'s layout).
fn eval(a: &[f64], n1: usize, s: f64, t: f64) -> f64 {
    let mut acc = 0.0;
    for i in (0..n1).rev() {
        let mut row = 0.0;
        for j in (0..n1).rev() {
            row = row * t + a[i * n1 + j];
        }
        acc = acc * s + row;
    }
    acc
}

impl TiledMap {
    /// Bytes held: the coefficients and the exact values of the fallback tiles (the per-tile index counts too).
    pub fn memory_bytes(&self) -> usize {
        (self.coeffs.len() + self.exact.len() + self.unfilled) * 4
            + self.fallback.len() * std::mem::size_of::<Option<u32>>()
    }

    /// Tiles that keep their exact values.
    pub fn fallback_tiles(&self) -> usize {
        self.fallback.iter().filter(|f| f.is_some()).count()
    }

    fn extent(&self, tx: usize, ty: usize) -> Extent {
        extent(self.width, self.height, self.tile, tx, ty)
    }

    /// Builds the tiled map of `rays` through `source` with a given order and tile size. Tiles whose check
    /// points miss `max_error_px` (or have a node the model cannot project) keep their exact values.
    pub fn build(
        source: &Camera,
        rays: &dyn OutputRays,
        order: usize,
        tile: usize,
        fit: TileFit,
        max_error_px: f64,
    ) -> Result<(Self, TileStats)> {
        Self::build_with(source, rays, order, tile, fit, max_error_px, true)
    }

    /// [`TiledMap::build`]; without `fill`, fallback tiles are only counted (their values left empty; the map is
    /// then for [`TiledMap::memory_bytes`] only), as the automatic choice needs.
    fn build_with(
        source: &Camera,
        rays: &dyn OutputRays,
        order: usize,
        tile: usize,
        fit: TileFit,
        max_error_px: f64,
        fill: bool,
    ) -> Result<(Self, TileStats)> {
        require_central(source, "source", "a tiled map")?;
        if !(1..=MAX_ORDER).contains(&order) {
            return Err(Error::InvalidArgument(format!("tile polynomial order {order}: must be 1 to {MAX_ORDER}")));
        }
        if !(2..=4096).contains(&tile) {
            return Err(Error::InvalidArgument(format!("tile size {tile}: must be 2 to 4096 pixels")));
        }
        if !(max_error_px.is_finite() && max_error_px > 0.0) {
            return Err(Error::InvalidArgument(format!("maximum tile error {max_error_px} px: must be positive")));
        }
        let (w, h) = rays.size();
        let (width, height) = (w as usize, h as usize);
        if width == 0 || height == 0 {
            return Err(Error::InvalidArgument(format!("map size {w}x{h} has no pixels")));
        }
        let start = Instant::now();
        let basis = Basis::new(order, order + 2)?;
        let grid = [width.div_ceil(tile), height.div_ceil(tile)];
        let n1 = order + 1;
        let project = |x: f64, y: f64| rays.ray(x, y).and_then(|r| source.project(&r)).map(|p| (p.x, p.y));
        use rayon::prelude::*;
        struct Fitted {
            coeffs: Vec<f64>,
            err: f64,
            ok: bool,
            projections: usize,
        }
        let fitted: Vec<Fitted> = (0..grid[0] * grid[1])
            .into_par_iter()
            .map(|index| {
                let e = extent(width, height, tile, index % grid[0], index / grid[0]);
                fit_tile(&basis, &e, fit, max_error_px, &project)
            })
            .map(|(coeffs, err, ok, projections)| Fitted { coeffs, err, ok, projections })
            .collect();
        let mut coeffs = Vec::with_capacity(fitted.len() * 2 * n1 * n1);
        let mut fallback = Vec::with_capacity(fitted.len());
        let mut exact = Vec::new();
        let (mut check_max, mut projections, mut unfilled) = (0.0f64, 0usize, 0usize);
        for (index, f) in fitted.iter().enumerate() {
            coeffs.extend(f.coeffs.iter().map(|&c| c as f32));
            projections += f.projections;
            if f.ok {
                check_max = check_max.max(f.err);
                fallback.push(None);
            } else {
                let e = extent(width, height, tile, index % grid[0], index / grid[0]);
                fallback.push(Some(offset(exact.len())?));
                if !fill {
                    unfilled += 2 * e.w * e.h;
                    continue;
                }
                for y in e.y0..e.y0 + e.h {
                    for x in e.x0..e.x0 + e.w {
                        let (u, v) =
                            project(x as f64, y as f64).map_or((f32::NAN, f32::NAN), |(u, v)| (u as f32, v as f32));
                        exact.extend([u, v]);
                    }
                }
                projections += e.w * e.h;
            }
        }
        let map = Self { width, height, tile, grid, order, fit, coeffs, fallback, exact, unfilled };
        let stats = TileStats {
            check_max_px: check_max,
            fallback_tiles: map.fallback_tiles(),
            projections,
            build_ms: start.elapsed().as_secs_f64() * 1e3,
        };
        Ok((map, stats))
    }

    /// Chooses the order and the tile size (see the module's documentation) and builds the map. Returns the map,
    /// the stats of its final build (timed alone) and the time the whole choice took, milliseconds.
    pub fn build_auto(
        source: &Camera,
        rays: &dyn OutputRays,
        fit: TileFit,
        max_error_px: f64,
    ) -> Result<(Self, TileStats, f64)> {
        let start = Instant::now();
        let mut best: Option<(usize, usize, usize)> = None; // (memory, order, tile)
        for order in ORDERS {
            let mut last_memory = usize::MAX;
            for &tile in TILE_SIZES {
                // The choice uses least squares: a minimax fit is at least as good at the check points.
                let (map, _) =
                    Self::build_with(source, rays, order, tile, TileFit::LeastSquares, max_error_px / 2.0, false)?;
                let memory = map.memory_bytes();
                if best.is_none_or(|b| memory < b.0) {
                    best = Some((memory, order, tile));
                }
                // Smaller tiles only help while they remove fallback tiles faster than they add coefficients.
                if map.fallback_tiles() == 0 || memory > last_memory {
                    break;
                }
                last_memory = memory;
            }
        }
        let (_, order, tile) = best.ok_or_else(|| Error::InvalidArgument("no tile configuration to try".into()))?;
        let select_ms = start.elapsed().as_secs_f64() * 1e3;
        let (map, stats) = Self::build(source, rays, order, tile, fit, max_error_px / 2.0)?;
        Ok((map, stats, select_ms))
    }

    /// Evaluates output row `row` into `mx`, `my` (each `width` long).
    pub fn eval_row(&self, row: usize, mx: &mut [f32], my: &mut [f32]) {
        let ty = row / self.tile;
        let n1 = self.order + 1;
        let per_tile = 2 * n1 * n1;
        for tx in 0..self.grid[0] {
            let index = ty * self.grid[0] + tx;
            let e = self.extent(tx, ty);
            let (ox, oy) = (&mut mx[e.x0..e.x0 + e.w], &mut my[e.x0..e.x0 + e.w]);
            if let Some(off) = self.fallback[index] {
                let start = off as usize + (row - e.y0) * e.w * 2;
                for (k, (x, y)) in ox.iter_mut().zip(oy.iter_mut()).enumerate() {
                    *x = self.exact[start + 2 * k];
                    *y = self.exact[start + 2 * k + 1];
                }
                continue;
            }
            let c = &self.coeffs[index * per_tile..(index + 1) * per_tile];
            let (yc, hy) = Extent::centre_half(e.y0, e.h);
            let t = (row as f64 - yc) / hy;
            // The row's polynomials in s, f64 sums, then f32 per pixel.
            let mut pu = [0f32; MAX_ORDER + 1];
            let mut pv = [0f32; MAX_ORDER + 1];
            for i in 0..n1 {
                let (mut a, mut b) = (0.0f64, 0.0f64);
                for j in (0..n1).rev() {
                    a = a * t + c[i * n1 + j] as f64;
                    b = b * t + c[n1 * n1 + i * n1 + j] as f64;
                }
                pu[i] = a as f32;
                pv[i] = b as f32;
            }
            let (xc, hx) = Extent::centre_half(e.x0, e.w);
            let (s0, ds) = ((-xc / hx) as f32, (1.0 / hx) as f32);
            tile_row(&[pu, pv], n1, s0, ds, e.x0 as f32, ox, oy);
        }
    }

    /// The dense map the tiles evaluate to.
    pub fn to_dense(&self) -> UndistortMap {
        let (mut map_x, mut map_y) = (Vec::new(), Vec::new());
        crate::simd::par_rows([&mut map_x, &mut map_y], self.width, self.height, |row, [mx, my]| {
            self.eval_row(row, mx, my)
        });
        UndistortMap { width: self.width, height: self.height, map_x, map_y }
    }

    /// The error against the exact map at every output pixel.
    pub fn errors(&self, exact: &UndistortMap) -> Result<TileErrors> {
        self.check_size(exact)?;
        let per_row = self.row_errors(exact);
        let mut out = TileErrors { max_px: 0.0, rms_px: 0.0, pixels: 0, mismatched: 0 };
        let mut sum = 0.0;
        for (max, sq, n, bad) in per_row.into_iter().flatten() {
            out.max_px = out.max_px.max(max);
            sum += sq;
            out.pixels += n;
            out.mismatched += bad;
        }
        out.rms_px = if out.pixels > 0 { (sum / out.pixels as f64).sqrt() } else { 0.0 };
        Ok(out)
    }

    /// Per output row of tiles' rows, per tile: (max, sum of squares, pixels, mismatched).
    fn row_errors(&self, exact: &UndistortMap) -> Vec<Vec<(f64, f64, usize, usize)>> {
        use rayon::prelude::*;
        (0..self.height)
            .into_par_iter()
            .map_init(
                || (vec![0f32; self.width], vec![0f32; self.width]),
                |(mx, my), row| {
                    self.eval_row(row, mx, my);
                    (0..self.grid[0])
                        .map(|tx| {
                            let e = self.extent(tx, row / self.tile);
                            let mut acc = (0.0f64, 0.0f64, 0usize, 0usize);
                            for x in e.x0..e.x0 + e.w {
                                let (ex, ey) = (exact.map_x[row * self.width + x], exact.map_y[row * self.width + x]);
                                match (mx[x].is_finite() && my[x].is_finite(), ex.is_finite() && ey.is_finite()) {
                                    (true, true) => {
                                        let d = ((mx[x] - ex) as f64).hypot((my[x] - ey) as f64);
                                        acc.0 = acc.0.max(d);
                                        acc.1 += d * d;
                                        acc.2 += 1;
                                    }
                                    (false, false) => {}
                                    _ => acc.3 += 1,
                                }
                            }
                            acc
                        })
                        .collect()
                },
            )
            .collect()
    }

    fn check_size(&self, exact: &UndistortMap) -> Result<()> {
        if exact.width != self.width || exact.height != self.height || exact.map_x.len() != self.width * self.height {
            return Err(Error::InvalidArgument(format!(
                "exact map {}x{} does not match the tiled map {}x{}",
                exact.width, exact.height, self.width, self.height
            )));
        }
        Ok(())
    }

    /// Measures the error at every output pixel against `exact` and turns every polynomial tile that misses
    /// `max_error_px` (or disagrees on which pixels are imaged) into a fallback tile holding `exact`'s values.
    /// Returns the errors after the repair.
    pub fn verify(&mut self, exact: &UndistortMap, max_error_px: f64) -> Result<TileErrors> {
        self.check_size(exact)?;
        let per_row = self.row_errors(exact);
        let mut bad = vec![false; self.fallback.len()];
        for (row, tiles) in per_row.iter().enumerate() {
            for (tx, &(max, _, _, mismatched)) in tiles.iter().enumerate() {
                if max > max_error_px || mismatched > 0 {
                    bad[(row / self.tile) * self.grid[0] + tx] = true;
                }
            }
        }
        for (index, bad) in bad.into_iter().enumerate() {
            if !bad || self.fallback[index].is_some() {
                continue;
            }
            let e = self.extent(index % self.grid[0], index / self.grid[0]);
            self.fallback[index] = Some(offset(self.exact.len())?);
            for y in e.y0..e.y0 + e.h {
                for x in e.x0..e.x0 + e.w {
                    self.exact.extend([exact.map_x[y * self.width + x], exact.map_y[y * self.width + x]]);
                }
            }
        }
        self.errors(exact)
    }
}

fn offset(len: usize) -> Result<u32> {
    u32::try_from(len).map_err(|_| Error::InvalidArgument("tiled map: too many fallback tiles".into()))
}

fn extent(width: usize, height: usize, tile: usize, tx: usize, ty: usize) -> Extent {
    let (x0, y0) = (tx * tile, ty * tile);
    Extent { x0, y0, w: tile.min(width - x0), h: tile.min(height - y0) }
}

simd_dispatch!(
    /// [`tile_row_body`], vectorised 8 wide where the CPU has AVX2.
    fn tile_row(p: &[[f32; MAX_ORDER + 1]; 2], n1: usize, s0: f32, ds: f32, x0: f32, ox: &mut [f32], oy: &mut [f32]) -> () = tile_row_body
);

/// One tile's part of an output row: Horner's rule of the row's polynomials (`n1` coefficients each) per pixel.
#[inline(always)]
fn tile_row_body(p: &[[f32; MAX_ORDER + 1]; 2], n1: usize, s0: f32, ds: f32, x0: f32, ox: &mut [f32], oy: &mut [f32]) {
    let (pu, pv) = (&p[0], &p[1]);
    match n1 {
        2 => horner::<2>(pu, pv, s0, ds, x0, ox, oy),
        3 => horner::<3>(pu, pv, s0, ds, x0, ox, oy),
        4 => horner::<4>(pu, pv, s0, ds, x0, ox, oy),
        5 => horner::<5>(pu, pv, s0, ds, x0, ox, oy),
        6 => horner::<6>(pu, pv, s0, ds, x0, ox, oy),
        7 => horner::<7>(pu, pv, s0, ds, x0, ox, oy),
        _ => horner::<8>(pu, pv, s0, ds, x0, ox, oy),
    }
}

/// `u = sum pu[i] s^i`, `v = sum pv[i] s^i` for the pixels `x0 + k` of a tile row, `s = s0 + ds x`.
#[inline(always)]
fn horner<const N: usize>(pu: &[f32], pv: &[f32], s0: f32, ds: f32, x0: f32, ox: &mut [f32], oy: &mut [f32]) {
    let pu: [f32; N] = std::array::from_fn(|i| pu[i]);
    let pv: [f32; N] = std::array::from_fn(|i| pv[i]);
    for (k, (x, y)) in ox.iter_mut().zip(oy.iter_mut()).enumerate() {
        let s = s0 + ds * (x0 + k as i32 as f32);
        let (mut a, mut b) = (pu[N - 1], pv[N - 1]);
        for i in (0..N - 1).rev() {
            a = a * s + pu[i];
            b = b * s + pv[i];
        }
        *x = a;
        *y = b;
    }
}

/// Fits one tile: its coefficients (`2 (n + 1)^2`), the largest check error, whether it is usable and the number of
/// projections made.
fn fit_tile(
    basis: &Basis,
    e: &Extent,
    fit: TileFit,
    max_error_px: f64,
    project: &(dyn Fn(f64, f64) -> Option<(f64, f64)> + Sync),
) -> (Vec<f64>, f64, bool, usize) {
    let n1 = basis.n1;
    let m = basis.nodes.len();
    let mut coeffs = vec![0.0; 2 * n1 * n1];
    // Values at the check grid (nodes at even indices).
    let c = basis.checks.len();
    let mut values = Vec::with_capacity(c * c);
    for &t in &basis.checks {
        for &s in &basis.checks {
            let (x, y) = e.pixel(s, t);
            match project(x, y) {
                Some(p) => values.push(p),
                None => return (coeffs, f64::INFINITY, false, values.len() + 1),
            }
        }
    }
    let fu = DMatrix::from_fn(m, m, |k, l| values[2 * k * c + 2 * l].0);
    let fv = DMatrix::from_fn(m, m, |k, l| values[2 * k * c + 2 * l].1);
    basis.fit(&fu, &mut coeffs[..n1 * n1]);
    basis.fit(&fv, &mut coeffs[n1 * n1..]);
    if fit == TileFit::Minimax {
        if let Some(better) = super::minimax::fit(basis.n1, &basis.checks, &values, &coeffs) {
            coeffs = better;
        }
    }
    let (a, b) = coeffs.split_at(n1 * n1);
    let mut err = 0.0f64;
    for (k, &t) in basis.checks.iter().enumerate() {
        for (l, &s) in basis.checks.iter().enumerate() {
            let (u, v) = values[k * c + l];
            err = err.max((eval(a, n1, s, t) - u).hypot(eval(b, n1, s, t) - v));
        }
    }
    // Coefficients are stored in f32: a tile whose values do not fit is no polynomial tile.
    let finite = coeffs.iter().all(|v| v.is_finite() && v.abs() < 1e30);
    (coeffs, err, finite && err <= max_error_px, values.len())
}

/// Samples `src` through a tiled map (bilinear, as [`super::remap`]) without holding the dense map: each output
/// row's map is evaluated into a scratch row and sampled at once. Parallel over rows.
pub fn remap_tiled(src: &GreyImage, map: &TiledMap, border: f32) -> GreyImage {
    let mut out = GreyImage { width: 0, height: 0, data: Vec::new() };
    remap_tiled_into(src, map, border, &mut out);
    out
}

/// [`remap_tiled`] into a reused output image.
pub fn remap_tiled_into(src: &GreyImage, map: &TiledMap, border: f32, out: &mut GreyImage) {
    (out.width, out.height) = (map.width, map.height);
    tiled_rows(&src.data, src.width, src.height, map, border, &mut out.data);
}

/// [`remap_tiled`] of an 8-bit image (the interpolation and rounding of [`super::remap_u8`]).
pub fn remap_tiled_u8(src: &GreyImage8, map: &TiledMap, border: u8) -> GreyImage8 {
    let mut out = GreyImage8 { width: 0, height: 0, data: Vec::new() };
    remap_tiled_u8_into(src, map, border, &mut out);
    out
}

/// [`remap_tiled_u8`] into a reused output image.
pub fn remap_tiled_u8_into(src: &GreyImage8, map: &TiledMap, border: u8, out: &mut GreyImage8) {
    (out.width, out.height) = (map.width, map.height);
    tiled_rows(&src.data, src.width, src.height, map, border, &mut out.data);
}

fn tiled_rows<P: Sample>(src: &[P], sw: usize, sh: usize, map: &TiledMap, border: P, out: &mut Vec<P>) {
    remap_rows_with(src, sw, sh, map.width, map.height, border, out, |row, mx, my| {
        map.eval_row(row, mx, my);
        None
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rectify::{remap, remap_u8, Projection, View};

    /// The ros-fisheye-8x6 lens (Kannala-Brandt, 800x503), the registry's second example.
    fn fisheye() -> Camera {
        let ex = crate::camera::ModelKind::KannalaBrandt.info().examples[1];
        Camera::new(crate::camera::ModelKind::KannalaBrandt, ex.params.to_vec(), ex.width, ex.height).unwrap()
    }

    #[test]
    fn the_automatic_choice_meets_the_bound_at_every_pixel_in_a_small_fraction_of_the_dense_memory() {
        let cam = fisheye();
        let view = View::new(Projection::Perspective, 120.0, 640, 360, 10.0, -5.0, 0.0).unwrap();
        let (mut tiled, stats, _) = TiledMap::build_auto(&cam, &view, TileFit::LeastSquares, 0.05).unwrap();
        let exact = UndistortMap::exact(&cam, &view).unwrap();
        let before = tiled.errors(&exact).unwrap();
        let after = tiled.verify(&exact, 0.05).unwrap();
        assert!(after.max_px <= 0.05 && after.mismatched == 0, "{after:?}");
        assert_eq!(after.pixels, 640 * 360);
        // The check points already found the error: verifying changed nothing.
        assert_eq!(before, after, "{stats:?}");
        assert!(
            tiled.memory_bytes() * 50 < exact.memory_bytes(),
            "{} of {}",
            tiled.memory_bytes(),
            exact.memory_bytes()
        );
        // Far fewer projections than pixels.
        assert!(stats.projections * 20 < 640 * 360, "{stats:?}");
        // The dense map of the tiles and the row evaluation agree; remap through either gives one image.
        let dense = tiled.to_dense();
        let img = GreyImage {
            width: 800,
            height: 503,
            data: (0usize..800 * 503).map(|i| ((i * 7919) % 251) as f32).collect(),
        };
        assert_eq!(remap_tiled(&img, &tiled, 0.0), remap(&img, &dense, 0.0));
        let img8 = GreyImage8::from_f32(&img);
        assert_eq!(remap_tiled_u8(&img8, &tiled, 0), remap_u8(&img8, &dense, 0));
    }

    #[test]
    fn a_tight_bound_gets_a_higher_order_or_smaller_tiles_and_the_error_follows() {
        let cam = fisheye();
        let view = View::new(Projection::Perspective, 120.0, 320, 180, 0.0, 0.0, 0.0).unwrap();
        let exact = UndistortMap::exact(&cam, &view).unwrap();
        let mut last = usize::MAX;
        for bound in [0.001, 0.01, 0.1] {
            let (mut tiled, _, _) = TiledMap::build_auto(&cam, &view, TileFit::LeastSquares, bound).unwrap();
            let e = tiled.verify(&exact, bound).unwrap();
            assert!(e.max_px <= bound, "{bound}: {e:?}");
            assert!(tiled.memory_bytes() <= last, "{bound}: a looser bound needs no more memory");
            last = tiled.memory_bytes();
        }
    }

    #[test]
    fn rays_the_model_cannot_project_fall_back_to_exact_tiles_and_stay_invalid() {
        // The whole sphere through a pinhole: the tiles behind it keep NaN, those across the edge of its domain their
        // exact values.
        let ex = crate::camera::ModelKind::PinholeK1k2.info().examples[0];
        let cam = Camera::new(crate::camera::ModelKind::PinholeK1k2, ex.params.to_vec(), ex.width, ex.height).unwrap();
        let view = View::new(Projection::Equirectangular, 360.0, 360, 180, 0.0, 0.0, 0.0).unwrap();
        let (mut tiled, stats, _) = TiledMap::build_auto(&cam, &view, TileFit::LeastSquares, 0.05).unwrap();
        assert!(stats.fallback_tiles > 0, "{stats:?}");
        let exact = UndistortMap::exact(&cam, &view).unwrap();
        let e = tiled.verify(&exact, 0.05).unwrap();
        assert!(e.max_px <= 0.05 && e.mismatched == 0, "{e:?}");
        let dense = tiled.to_dense();
        let invalid = dense.map_x.iter().filter(|x| x.is_nan()).count();
        assert_eq!(invalid, exact.map_x.iter().filter(|x| x.is_nan()).count());
        assert!(invalid > 0);
    }

    #[test]
    fn the_minimax_fit_lowers_the_largest_check_error_of_least_squares() {
        let cam = fisheye();
        let view = View::new(Projection::Perspective, 120.0, 256, 128, 0.0, 0.0, 0.0).unwrap();
        let (_, ls) = TiledMap::build(&cam, &view, 2, 64, TileFit::LeastSquares, 100.0).unwrap();
        let (_, mm) = TiledMap::build(&cam, &view, 2, 64, TileFit::Minimax, 100.0).unwrap();
        assert!(
            mm.check_max_px < 0.9 * ls.check_max_px,
            "minimax {} vs least squares {}",
            mm.check_max_px,
            ls.check_max_px
        );
    }

    #[test]
    fn bad_settings_are_refused() {
        let cam = fisheye();
        let view = View::new(Projection::Perspective, 90.0, 64, 64, 0.0, 0.0, 0.0).unwrap();
        assert!(TiledMap::build(&cam, &view, 0, 16, TileFit::LeastSquares, 0.05).is_err());
        assert!(TiledMap::build(&cam, &view, 3, 1, TileFit::LeastSquares, 0.05).is_err());
        assert!(TiledMap::build(&cam, &view, 3, 16, TileFit::LeastSquares, 0.0).is_err());
        let (mut tiled, _) = TiledMap::build(&cam, &view, 3, 16, TileFit::LeastSquares, 0.05).unwrap();
        let other =
            UndistortMap::exact(&cam, &View::new(Projection::Perspective, 90.0, 32, 64, 0.0, 0.0, 0.0).unwrap())
                .unwrap();
        assert!(tiled.verify(&other, 0.05).is_err());
    }
}
