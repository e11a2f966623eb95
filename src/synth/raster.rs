//! Exact area rendering of a checkerboard through any camera model.
//!
//! A pixel `(i, j)` covers `[i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]`; its value is the average of the board's
//! intensity over that square. The pixel (or each of its `n x n` sub-pixels) is unprojected at its corners and
//! the rays are intersected with the board plane `z = 0`, giving a quadrilateral in board coordinates. The
//! quadrilateral is clipped (Sutherland-Hodgman) against the paper outline, the pattern outline and the square
//! cells, and each clipped piece's share of the sub-pixel's *image* area is measured through the projective map
//! that takes the sub-pixel square onto the quadrilateral (the map defined by the four corner correspondences).
//!
//! For a camera without distortion the map from image to board plane is a homography, the quadrilateral is the
//! exact preimage of the sub-pixel and the local projective map is the exact map: the render is then exact (to
//! rounding) for any number of sub-pixels. With distortion, the straight edges of each sub-pixel's preimage are
//! an approximation of curves, which subdivision makes as small as needed.
//!
//! Speed: the pixel-corner lattice (`(W + 1) x (H + 1)` points) is unprojected once and shared between
//! neighbouring pixels; a pixel whose quadrilateral lies in one cell (or wholly outside the paper) takes that
//! cell's value without subdivision. Rows are rendered in parallel.

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};
use rayon::prelude::*;

use crate::board::Board;
use crate::camera::housing::Port;
use crate::camera::Camera;
use crate::imageio::GreyImage;

/// Largest number of sub-pixels per pixel side.
pub const MAX_SUBSAMPLES: u32 = 16;

/// How the board looks: its white margin and its intensities on the 0..255 scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Appearance {
    /// Width of the white margin around the pattern, in squares (default 1).
    pub margin: f64,
    /// Intensity of the dark squares (default 40).
    pub dark: f64,
    /// Intensity of the light squares and of the margin (default 210).
    pub light: f64,
    /// Intensity outside the board (default 110).
    pub background: f64,
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance { margin: 1.0, dark: 40.0, light: 210.0, background: 110.0 }
    }
}

/// An axis-aligned rectangle in board coordinates.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn of(points: &[[f64; 2]]) -> Rect {
        let mut r = Rect { x0: f64::INFINITY, x1: f64::NEG_INFINITY, y0: f64::INFINITY, y1: f64::NEG_INFINITY };
        for p in points {
            r.x0 = r.x0.min(p[0]);
            r.x1 = r.x1.max(p[0]);
            r.y0 = r.y0.min(p[1]);
            r.y1 = r.y1.max(p[1]);
        }
        r
    }
    /// Grown on each side by `frac` of its extent.
    fn grown(&self, frac: f64) -> Rect {
        let dx = (self.x1 - self.x0) * frac;
        let dy = (self.y1 - self.y0) * frac;
        Rect { x0: self.x0 - dx, x1: self.x1 + dx, y0: self.y0 - dy, y1: self.y1 + dy }
    }
    /// Whether the two share no area.
    fn disjoint(&self, o: &Rect) -> bool {
        self.x1 <= o.x0 || self.x0 >= o.x1 || self.y1 <= o.y0 || self.y0 >= o.y1
    }
    /// Whether `o` lies inside this rectangle.
    fn contains(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }
}

/// The board's layout on its plane: pattern cells, paper outline and intensities.
#[derive(Clone, Copy, Debug)]
struct Layout {
    square: f64,
    /// Cell column indices run over `-1..=cols - 1`, rows over `-1..=rows - 1`.
    cols: i64,
    rows: i64,
    pattern: Rect,
    paper: Rect,
    dark: f64,
    light: f64,
    background: f64,
}

/// What a bounding box alone tells about the region it holds.
enum Class {
    /// One intensity everywhere.
    Constant(f64),
    /// Needs clipping.
    Mixed,
}

impl Layout {
    fn new(board: &Board, look: &Appearance) -> Layout {
        let s = board.square;
        let (cols, rows) = (board.cols as i64, board.rows as i64);
        let pattern = Rect { x0: -s, x1: cols as f64 * s, y0: -s, y1: rows as f64 * s };
        let m = look.margin.max(0.0) * s;
        let paper = Rect { x0: pattern.x0 - m, x1: pattern.x1 + m, y0: pattern.y0 - m, y1: pattern.y1 + m };
        Layout {
            square: s,
            cols,
            rows,
            pattern,
            paper,
            dark: look.dark,
            light: look.light,
            background: look.background,
        }
    }

    /// The cell index of a coordinate (may lie outside the pattern).
    #[inline]
    fn cell(&self, x: f64) -> i64 {
        (x / self.square).floor() as i64
    }

    #[inline]
    fn cell_value(&self, i: i64, j: i64) -> f64 {
        if (i + j).rem_euclid(2) == 0 {
            self.dark
        } else {
            self.light
        }
    }

    /// The intensity at one point of the board plane.
    fn value_at(&self, x: f64, y: f64) -> f64 {
        let p = Rect { x0: x, x1: x, y0: y, y1: y };
        if !self.paper.contains(&p) {
            self.background
        } else if !self.pattern.contains(&p) {
            self.light
        } else {
            let i = self.cell(x).clamp(-1, self.cols - 1);
            let j = self.cell(y).clamp(-1, self.rows - 1);
            self.cell_value(i, j)
        }
    }

    fn classify(&self, bb: &Rect) -> Class {
        if bb.disjoint(&self.paper) {
            return Class::Constant(self.background);
        }
        if !self.paper.contains(bb) {
            return Class::Mixed;
        }
        if bb.disjoint(&self.pattern) {
            return Class::Constant(self.light);
        }
        if !self.pattern.contains(bb) {
            return Class::Mixed;
        }
        let (i0, i1) = (self.cell(bb.x0), self.cell(bb.x1));
        let (j0, j1) = (self.cell(bb.y0), self.cell(bb.y1));
        if i0 == i1 && j0 == j1 {
            Class::Constant(self.cell_value(i0.clamp(-1, self.cols - 1), j0.clamp(-1, self.rows - 1)))
        } else {
            Class::Mixed
        }
    }

    /// The average intensity over the image area of a (sub-)pixel whose corners land at `quad` on the board
    /// (in the order top-left, top-right, bottom-right, bottom-left of the pixel).
    fn quad_value(&self, quad: &[[f64; 2]; 4]) -> f64 {
        let bb = Rect::of(quad);
        match self.classify(&bb) {
            Class::Constant(v) => v,
            Class::Mixed => self.clipped_value(quad, &bb),
        }
    }

    fn clipped_value(&self, quad: &[[f64; 2]; 4], bb: &Rect) -> f64 {
        let centre = [
            0.25 * (quad[0][0] + quad[1][0] + quad[2][0] + quad[3][0]),
            0.25 * (quad[0][1] + quad[1][1] + quad[2][1] + quad[3][1]),
        ];
        // A folded or degenerate quadrilateral (only where the camera model itself degenerates): point sample.
        let Some(map) = LocalMap::new(quad) else {
            return self.value_at(centre[0], centre[1]);
        };
        let poly = Poly::from_quad(quad);
        let total = map.area(&poly);
        if !(total.is_finite() && total > 0.0) {
            return self.value_at(centre[0], centre[1]);
        }
        let on_paper = if self.paper.contains(bb) { total } else { map.area(&poly.clip_rect(&self.paper)) };
        let mut on_dark = 0.0;
        if !bb.disjoint(&self.pattern) {
            let inside = if self.pattern.contains(bb) { poly } else { poly.clip_rect(&self.pattern) };
            if inside.n >= 3 {
                on_dark = self.dark_area(&inside, &map);
            }
        }
        (self.background * (total - on_paper) + self.light * (on_paper - on_dark) + self.dark * on_dark) / total
    }

    /// The mapped area of the dark cells within a polygon that lies inside the pattern.
    fn dark_area(&self, poly: &Poly, map: &LocalMap) -> f64 {
        let s = self.square;
        let bb = Rect::of(&poly.p[..poly.n]);
        let i0 = self.cell(bb.x0).clamp(-1, self.cols - 1);
        let i1 = self.cell(bb.x1).clamp(-1, self.cols - 1);
        let j0 = self.cell(bb.y0).clamp(-1, self.rows - 1);
        let j1 = self.cell(bb.y1).clamp(-1, self.rows - 1);
        let mut area = 0.0;
        for i in i0..=i1 {
            let strip =
                if i0 == i1 { *poly } else { poly.clip(0, i as f64 * s, true).clip(0, (i + 1) as f64 * s, false) };
            if strip.n < 3 {
                continue;
            }
            for j in j0..=j1 {
                if (i + j).rem_euclid(2) != 0 {
                    continue;
                }
                let cell =
                    if j0 == j1 { strip } else { strip.clip(1, j as f64 * s, true).clip(1, (j + 1) as f64 * s, false) };
                if cell.n >= 3 {
                    area += map.area(&cell);
                }
            }
        }
        area
    }
}

/// Vertex capacity of a clipped polygon. A convex quadrilateral clipped by eight half-planes has at most 12.
const POLY_CAP: usize = 24;

/// A small polygon on the stack.
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    p: [[f64; 2]; POLY_CAP],
}

impl Poly {
    fn from_quad(q: &[[f64; 2]; 4]) -> Poly {
        let mut p = [[0.0; 2]; POLY_CAP];
        p[..4].copy_from_slice(q);
        Poly { n: 4, p }
    }

    #[inline]
    fn push(&mut self, v: [f64; 2]) {
        // Rounding can make a clipped polygon very slightly non-convex; never overflow.
        if self.n < POLY_CAP {
            self.p[self.n] = v;
            self.n += 1;
        }
    }

    /// Sutherland-Hodgman against the half-plane `p[axis] >= bound` (`keep_above`) or `p[axis] <= bound`.
    fn clip(&self, axis: usize, bound: f64, keep_above: bool) -> Poly {
        let mut out = Poly { n: 0, p: [[0.0; 2]; POLY_CAP] };
        if self.n == 0 {
            return out;
        }
        let inside = |v: &[f64; 2]| if keep_above { v[axis] >= bound } else { v[axis] <= bound };
        let mut prev = self.p[self.n - 1];
        let mut prev_in = inside(&prev);
        for &cur in &self.p[..self.n] {
            let cur_in = inside(&cur);
            if cur_in != prev_in {
                // The two differ on the side of the bound, so their coordinates differ: no division by zero.
                let t = (bound - prev[axis]) / (cur[axis] - prev[axis]);
                let mut q = [prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])];
                q[axis] = bound;
                out.push(q);
            }
            if cur_in {
                out.push(cur);
            }
            prev = cur;
            prev_in = cur_in;
        }
        out
    }

    fn clip_rect(&self, r: &Rect) -> Poly {
        let a = self.clip(0, r.x0, true);
        if a.n == 0 {
            return a;
        }
        let a = a.clip(0, r.x1, false);
        if a.n == 0 {
            return a;
        }
        let a = a.clip(1, r.y0, true);
        if a.n == 0 {
            return a;
        }
        a.clip(1, r.y1, false)
    }
}

/// The projective map from the board plane to the unit square of a (sub-)pixel, defined by the four corner
/// correspondences (Heckbert's square-to-quadrilateral mapping, inverted). Works in coordinates relative to the
/// quadrilateral's first corner so that the tiny quadrilateral far from the board origin stays well conditioned.
struct LocalMap {
    origin: [f64; 2],
    /// Rows of the adjugate of the square-to-quad matrix (board -> square, up to scale).
    g: Matrix3<f64>,
}

impl LocalMap {
    /// `None` when the quadrilateral is not strictly convex (then no projective map without a singularity in
    /// the square exists).
    fn new(quad: &[[f64; 2]; 4]) -> Option<LocalMap> {
        let o = quad[0];
        let q: [[f64; 2]; 4] = std::array::from_fn(|k| [quad[k][0] - o[0], quad[k][1] - o[1]]);
        // Strict convexity: the turns at the four corners share one sign.
        let mut sign = 0.0;
        for k in 0..4 {
            let a = q[k];
            let b = q[(k + 1) % 4];
            let c = q[(k + 2) % 4];
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if !(cross.is_finite() && cross != 0.0) {
                return None;
            }
            if sign == 0.0 {
                sign = cross.signum();
            } else if cross.signum() != sign {
                return None;
            }
        }
        // Square (0,0),(1,0),(1,1),(0,1) -> q0 (origin), q1, q2, q3.
        let sx = -q[1][0] + q[2][0] - q[3][0];
        let sy = -q[1][1] + q[2][1] - q[3][1];
        let (dx1, dy1) = (q[1][0] - q[2][0], q[1][1] - q[2][1]);
        let (dx2, dy2) = (q[3][0] - q[2][0], q[3][1] - q[2][1]);
        let den = dx1 * dy2 - dx2 * dy1;
        if !(den.is_finite() && den != 0.0) {
            return None;
        }
        let gh = (sx * dy2 - dx2 * sy) / den;
        let hh = (dx1 * sy - sx * dy1) / den;
        let a = q[1][0] + gh * q[1][0];
        let b = q[3][0] + hh * q[3][0];
        let d = q[1][1] + gh * q[1][1];
        let e = q[3][1] + hh * q[3][1];
        // H = [[a, b, 0], [d, e, 0], [gh, hh, 1]]; its adjugate maps board points to the square.
        let g = Matrix3::new(e, -b, 0.0, -d, a, 0.0, d * hh - e * gh, b * gh - a * hh, a * e - b * d);
        if !g.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(LocalMap { origin: o, g })
    }

    #[inline]
    fn map(&self, p: &[f64; 2]) -> [f64; 2] {
        let x = p[0] - self.origin[0];
        let y = p[1] - self.origin[1];
        let g = &self.g;
        let w = g[(2, 0)] * x + g[(2, 1)] * y + g[(2, 2)];
        [(g[(0, 0)] * x + g[(0, 1)] * y) / w, (g[(1, 0)] * x + g[(1, 1)] * y) / w]
    }

    /// The signed area, in the unit square's coordinates, of the polygon's image (positive for pieces of the
    /// quadrilateral, whatever the board's orientation).
    fn area(&self, poly: &Poly) -> f64 {
        if poly.n < 3 {
            return 0.0;
        }
        let mut acc = 0.0;
        let mut prev = self.map(&poly.p[poly.n - 1]);
        for v in &poly.p[..poly.n] {
            let cur = self.map(v);
            acc += prev[0] * cur[1] - cur[0] * prev[1];
            prev = cur;
        }
        0.5 * acc
    }
}

/// Casts pixel rays onto the board plane (also the plane of [`super::planar`]'s targets).
pub(crate) struct RayCaster<'a> {
    camera: &'a Camera,
    /// board_from_cam rotation.
    rot: Matrix3<f64>,
    /// The camera frame's origin in the board frame.
    origin: Vector3<f64>,
    /// Whether every ray starts at that origin (then the rays' origins, zero, are not added).
    central: bool,
    /// A port (flat or dome) the rays refract through (their origins then lie on its outer surface).
    port: Option<Port>,
}

impl<'a> RayCaster<'a> {
    pub(crate) fn new(camera: &'a Camera, cam_from_board: &Isometry3<f64>) -> Self {
        Self::housed(camera, None, cam_from_board)
    }

    /// The caster of a camera behind a port (`None`: in air): each ray is traced through the port's two surfaces by
    /// Snell's law ([`Port::ray_in_water`]) before it meets the plane.
    pub(crate) fn housed(camera: &'a Camera, port: Option<Port>, cam_from_board: &Isometry3<f64>) -> Self {
        let board_from_cam = cam_from_board.inverse();
        RayCaster {
            camera,
            rot: board_from_cam.rotation.to_rotation_matrix().into_inner(),
            origin: board_from_cam.translation.vector,
            central: camera.is_central() && port.is_none(),
            port,
        }
    }

    /// The board-plane point seen at pixel coordinate `(u, v)`, or NaNs where the ray does not meet the plane
    /// in front of the camera (or the model has no inverse there).
    #[inline]
    pub(crate) fn hit(&self, u: f64, v: f64) -> [f64; 2] {
        const MISS: [f64; 2] = [f64::NAN, f64::NAN];
        let Some(mut ray) = self.camera.unproject(&Vector2::new(u, v)) else {
            return MISS;
        };
        if let Some(port) = &self.port {
            let Some(wet) = port.ray_in_water(&ray.direction) else { return MISS };
            ray = wet;
        }
        let dir = self.rot * ray.direction;
        // The ray's start in the board frame (the camera centre for a central model).
        let start = if self.central { self.origin } else { self.origin + self.rot * ray.origin };
        let lambda = -start.z / dir.z;
        if !(lambda > 0.0 && lambda.is_finite()) {
            return MISS;
        }
        let x = start.x + lambda * dir.x;
        let y = start.y + lambda * dir.y;
        if x.is_finite() && y.is_finite() {
            [x, y]
        } else {
            MISS
        }
    }
}

#[inline]
fn valid(p: &[f64; 2]) -> bool {
    p[0].is_finite()
}

/// Renders the board as the camera sees it, with exact area filtering, before blur and noise.
///
/// `cam_from_board` takes board points into the camera frame. Values are on the 0..255 scale (the appearance's
/// intensities); pixels whose rays miss the board plane, or where the model has no inverse, get the background.
/// `subsamples` (sub-pixels per pixel side) is clamped to `1..=16`. The camera must be valid (as checked by
/// [`Camera::new`]); the image has the camera's size.
pub fn render_view(
    camera: &Camera,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
) -> GreyImage {
    let data = render_view_f64(camera, cam_from_board, board, appearance, subsamples);
    GreyImage {
        width: camera.width as usize,
        height: camera.height as usize,
        data: data.into_iter().map(|v| v as f32).collect(),
    }
}

/// [`render_view`] in double precision: the row-major pixel values (`width * height` of them).
pub fn render_view_f64(
    camera: &Camera,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
) -> Vec<f64> {
    render_view_scaled(camera, cam_from_board, board, appearance, subsamples, 1)
}

/// The view on a grid `scale` times finer than the camera's pixels: `(width * scale) x (height * scale)` values,
/// cell `(I, J)` covering `[I / scale - 0.5, (I + 1) / scale - 0.5]` (and likewise in `v`) in the camera's pixel
/// coordinates, each the exact area average of the board over the cell (with `subsamples / scale` sub-cells per
/// side, at least one). Averaging `scale x scale` blocks gives [`render_view_f64`]; blurring before averaging gives
/// blur before pixel integration, as optics do.
pub fn render_view_scaled(
    camera: &Camera,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
    scale: usize,
) -> Vec<f64> {
    render_housed_scaled(camera, None, cam_from_board, board, appearance, subsamples, scale)
}

/// [`render_view_scaled`] through a port (flat or dome; `None`: in air): every sub-sample's ray is traced through
/// the port's surfaces by Snell's law.
pub fn render_housed_scaled(
    camera: &Camera,
    port: Option<Port>,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
    scale: usize,
) -> Vec<f64> {
    let k = scale.max(1);
    let n_pixel = subsamples.clamp(1, MAX_SUBSAMPLES) as usize;
    let n = n_pixel.div_ceil(k).max(1);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let (fw, fh) = (w * k, h * k);
    let mut out = vec![appearance.background; fw * fh];
    if w == 0 || h == 0 {
        return out;
    }
    let layout = Layout::new(board, appearance);
    let caster = RayCaster::housed(camera, port, cam_from_board);
    // Board points of the pixel corners.
    let lw = w + 1;
    let mut lattice = vec![[f64::NAN; 2]; lw * (h + 1)];
    lattice.par_chunks_mut(lw).enumerate().for_each(|(j, row)| {
        for (i, p) in row.iter_mut().enumerate() {
            *p = caster.hit(i as f64 - 0.5, j as f64 - 0.5);
        }
    });
    let lattice = &lattice;
    let cell = 1.0 / k as f64;
    // One band of k fine rows per pixel row. A pixel that lies wholly in one region fills its cells with that
    // region's value; only pixels that straddle an edge are cut into cells and unprojected again.
    out.par_chunks_mut(fw * k).enumerate().for_each(|(j, band)| {
        let mut sub = vec![[f64::NAN; 2]; (k + 1) * (k + 1)];
        for i in 0..w {
            let quad = [
                lattice[j * lw + i],
                lattice[j * lw + i + 1],
                lattice[(j + 1) * lw + i + 1],
                lattice[(j + 1) * lw + i],
            ];
            let (u0, v0) = (i as f64 - 0.5, j as f64 - 0.5);
            if k == 1 {
                band[i] = pixel_value(&layout, &caster, &quad, (u0, v0), 1.0, n);
                continue;
            }
            if quad.iter().all(valid) {
                if let Class::Constant(v) = layout.classify(&Rect::of(&quad).grown(0.02)) {
                    for b in 0..k {
                        band[b * fw + i * k..b * fw + (i + 1) * k].fill(v);
                    }
                    continue;
                }
            } else if !quad.iter().any(valid) {
                // No corner's ray meets the board plane: background, as `pixel_value` makes such a pixel (its
                // cells are already). Beyond the plane's horizon, which a fisheye sees, this is most of the image.
                continue;
            }
            for b in 0..=k {
                for a in 0..=k {
                    sub[b * (k + 1) + a] = match (a, b) {
                        (0, 0) => quad[0],
                        (a, 0) if a == k => quad[1],
                        (a, b) if a == k && b == k => quad[2],
                        (0, b) if b == k => quad[3],
                        _ => caster.hit(u0 + a as f64 * cell, v0 + b as f64 * cell),
                    };
                }
            }
            for b in 0..k {
                for a in 0..k {
                    let q = [
                        sub[b * (k + 1) + a],
                        sub[b * (k + 1) + a + 1],
                        sub[(b + 1) * (k + 1) + a + 1],
                        sub[(b + 1) * (k + 1) + a],
                    ];
                    let origin = (u0 + a as f64 * cell, v0 + b as f64 * cell);
                    band[b * fw + i * k + a] = pixel_value(&layout, &caster, &q, origin, cell, n);
                }
            }
        }
    });
    out
}

/// One pixel: its corners' board points are `quad` (top-left, top-right, bottom-right, bottom-left).
/// `origin` is the cell's top-left corner in pixel coordinates and `size` its side.
fn pixel_value(
    layout: &Layout,
    caster: &RayCaster,
    quad: &[[f64; 2]; 4],
    origin: (f64, f64),
    size: f64,
    n: usize,
) -> f64 {
    let valid_count = quad.iter().filter(|p| valid(p)).count();
    if valid_count == 0 {
        return layout.background;
    }
    if valid_count == 4 {
        // A small growth covers the slight bulge of a distorted pixel's true preimage beyond its corners' box.
        if let Class::Constant(v) = layout.classify(&Rect::of(quad).grown(0.02)) {
            return v;
        }
        if n == 1 {
            return layout.quad_value(quad);
        }
    }
    // Subdivide: the sub-pixel lattice, reusing the pixel's own corners.
    let m = n + 1;
    let mut sub = [[f64::NAN; 2]; (MAX_SUBSAMPLES as usize + 1) * (MAX_SUBSAMPLES as usize + 1)];
    let (u0, v0) = origin;
    let step = size / n as f64;
    for b in 0..m {
        for a in 0..m {
            sub[b * m + a] = match (a == 0 || a == n, b == 0 || b == n) {
                (true, true) => {
                    let k = match (a == 0, b == 0) {
                        (true, true) => 0,
                        (false, true) => 1,
                        (false, false) => 2,
                        (true, false) => 3,
                    };
                    quad[k]
                }
                _ => caster.hit(u0 + a as f64 * step, v0 + b as f64 * step),
            };
        }
    }
    let mut acc = 0.0;
    for b in 0..n {
        for a in 0..n {
            let q = [sub[b * m + a], sub[b * m + a + 1], sub[(b + 1) * m + a + 1], sub[(b + 1) * m + a]];
            acc += if q.iter().all(valid) { layout.quad_value(&q) } else { layout.background };
        }
    }
    acc / (n * n) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> Layout {
        let board = Board { cols: 4, rows: 3, square: 1.0 };
        Layout::new(&board, &Appearance::default())
    }

    #[test]
    fn board_colours_follow_the_convention() {
        let l = layout();
        // Square between corners 0, 1, cols, cols + 1 is dark; its neighbours light.
        assert_eq!(l.value_at(0.5, 0.5), 40.0);
        assert_eq!(l.value_at(1.5, 0.5), 210.0);
        assert_eq!(l.value_at(-0.5, -0.5), 40.0);
        assert_eq!(l.value_at(3.5, 2.5), 210.0); // i = 3, j = 2: the last square, light
        assert_eq!(l.value_at(2.5, 2.5), 40.0);
        assert_eq!(l.value_at(-1.5, 0.5), 210.0); // margin
        assert_eq!(l.value_at(-2.5, 0.5), 110.0); // background
    }

    #[test]
    fn clipping_measures_areas() {
        let l = layout();
        // An axis-aligned unit square centred on corner 0: a quarter in each of four cells (two dark).
        let q = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
        assert!((l.quad_value(&q) - 125.0).abs() < 1e-12);
        // Same square with reversed orientation (board seen from behind) gives the same value.
        let r = [q[1], q[0], q[3], q[2]];
        assert!((l.quad_value(&r) - 125.0).abs() < 1e-12);
        // Straddling the paper's edge: half background, half margin.
        let e = [[-3.0, 0.25], [-1.0, 0.25], [-1.0, 0.75], [-3.0, 0.75]];
        assert!((l.quad_value(&e) - 160.0).abs() < 1e-12);
    }

    #[test]
    fn local_map_is_projective() {
        // A trapezoid: the square's centre maps to the intersection of the diagonals, not the centroid.
        let q = [[0.0, 0.0], [4.0, 0.0], [3.0, 1.0], [1.0, 1.0]];
        let m = LocalMap::new(&q).unwrap();
        for (k, c) in [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].iter().enumerate() {
            let p = m.map(&q[k]);
            assert!((p[0] - c[0]).abs() < 1e-12 && (p[1] - c[1]).abs() < 1e-12, "{k}: {p:?}");
        }
        let centre = m.map(&[2.0, 2.0 / 3.0]);
        assert!((centre[0] - 0.5).abs() < 1e-12 && (centre[1] - 0.5).abs() < 1e-12, "{centre:?}");
        assert!((m.area(&Poly::from_quad(&q)) - 1.0).abs() < 1e-12);
        assert!(LocalMap::new(&[[0.0, 0.0], [1.0, 0.0], [0.2, 0.2], [0.0, 1.0]]).is_none());
    }
}
