//! Grid growth: from a seed corner and its four neighbours along its two lines, grow a rectangle of corners
//! row by row and column by column, predicting each new corner from the two or three before it (quadratic
//! extrapolation follows perspective and lens curvature), accepting a new row only when every one of its corners
//! is found. Corners the candidate list missed are looked for again at the predicted place.

use nalgebra::Vector2;

use super::candidates::{Candidate, ResponseMap};

/// Largest angle between a line direction and the direction to a neighbour (cosine).
const DIR_COS: f64 = 0.93; // about 21.5 degrees
/// Loosest agreement between a corner's line and the chord to its neighbour on that line (cosine): lens
/// curvature turns the chord away from the tangent.
const LINE_COS: f64 = 0.906; // about 25 degrees
/// Search radius around a predicted corner, as a fraction of the local spacing.
const PREDICT_RADIUS: f64 = 0.35;
/// A candidate this close to a prediction (as a fraction of the step) is taken without checking line directions.
const EXACT_PREDICTION: f64 = 0.12;
/// Range of a step along a grid line, relative to the predicted step.
const MIN_STEP: f64 = 0.35;
const MAX_STEP: f64 = 1.5;
/// Closest two distinct corners can be, in pixels at the working scale.
const MIN_SPACING: f64 = 2.5;
/// Largest ratio between the spacings on the two sides of a seed.
const MAX_SPACING_RATIO: f64 = 2.2;
/// Number of seeds tried before giving up.
pub const MAX_SEEDS: usize = 60;
/// Bucket side of the spatial index, in pixels.
const BUCKET: f64 = 24.0;

/// The next corner along a line after `p3, p2, p1`: quadratic extrapolation, which follows perspective and lens
/// curvature, unless the steps shrink so fast that it would turn back (a board seen at a grazing angle at the edge
/// of a fisheye); then the last step scaled by the last ratio of steps.
fn predict(p1: Vector2<f64>, p2: Vector2<f64>, p3: Vector2<f64>) -> Vector2<f64> {
    let quad = 3.0 * p1 - 3.0 * p2 + p3;
    let last = p1 - p2;
    let l2 = last.norm_squared();
    if (quad - p1).dot(&last) >= MIN_STEP * l2 {
        return quad;
    }
    let ratio = (last.norm() / (p2 - p3).norm().max(1e-9)).clamp(MIN_STEP, 1.0);
    p1 + last * ratio
}

/// A rectangle of corners, `pts[row][col]` indexing the candidate list.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Rows of candidate indices.
    pub rows: Vec<Vec<usize>>,
}

impl Grid {
    /// Width (columns) and height (rows).
    pub fn dims(&self) -> (usize, usize) {
        (self.rows.first().map_or(0, |r| r.len()), self.rows.len())
    }
}

/// Finds grids among candidates, rescuing missed corners from the response map.
pub struct GridFinder<'m, 'a> {
    /// The candidates, including those found by rescue.
    pub cands: Vec<Candidate>,
    map: &'m ResponseMap<'a>,
    ring_radius: f64,
    rescue_floor: f32,
    max_dist: f64,
    buckets: Vec<Vec<usize>>,
    bw: usize,
    bh: usize,
}

impl<'m, 'a> GridFinder<'m, 'a> {
    /// A finder over the given candidates.
    pub fn new(cands: Vec<Candidate>, map: &'m ResponseMap<'a>, ring_radius: f64, rescue_floor: f32) -> Self {
        let bw = (map.smooth.width as f64 / BUCKET).ceil() as usize + 1;
        let bh = (map.smooth.height as f64 / BUCKET).ceil() as usize + 1;
        let max_dist = 0.45 * map.smooth.width.max(map.smooth.height) as f64;
        let mut f = Self {
            cands: Vec::new(),
            map,
            ring_radius,
            rescue_floor,
            max_dist,
            buckets: vec![Vec::new(); bw * bh],
            bw,
            bh,
        };
        for c in cands {
            f.push(c);
        }
        f
    }

    fn bucket_of(&self, p: &Vector2<f64>) -> (usize, usize) {
        let bx = (p.x / BUCKET).floor().clamp(0.0, (self.bw - 1) as f64) as usize;
        let by = (p.y / BUCKET).floor().clamp(0.0, (self.bh - 1) as f64) as usize;
        (bx, by)
    }

    fn push(&mut self, c: Candidate) -> usize {
        let (bx, by) = self.bucket_of(&c.p);
        let i = self.cands.len();
        self.buckets[by * self.bw + bx].push(i);
        self.cands.push(c);
        i
    }

    /// Candidate indices within `radius` of `p`.
    fn near(&self, p: &Vector2<f64>, radius: f64, mut f: impl FnMut(usize)) {
        let r = (radius / BUCKET).ceil() as isize;
        let (bx, by) = self.bucket_of(p);
        for y in (by as isize - r).max(0)..=(by as isize + r).min(self.bh as isize - 1) {
            for x in (bx as isize - r).max(0)..=(bx as isize + r).min(self.bw as isize - 1) {
                for &i in &self.buckets[y as usize * self.bw + x as usize] {
                    if (self.cands[i].p - p).norm() <= radius {
                        f(i);
                    }
                }
            }
        }
    }

    /// The nearest candidate from `i` along `dir` whose own lines include the line joining them.
    fn neighbour(&self, i: usize, dir: Vector2<f64>, taken: &[bool]) -> Option<usize> {
        // Search discs of doubling radius: a hit within one is the nearest of all.
        let mut radius = 4.0 * BUCKET;
        loop {
            let r = radius.min(self.max_dist);
            if let Some(j) = self.neighbour_within(i, dir, taken, r) {
                return Some(j);
            }
            if r >= self.max_dist {
                return None;
            }
            radius *= 2.0;
        }
    }

    fn neighbour_within(&self, i: usize, dir: Vector2<f64>, taken: &[bool], radius: f64) -> Option<usize> {
        let p = self.cands[i].p;
        let mut best: Option<(usize, f64)> = None;
        self.near(&p, radius, |j| {
            if j == i || taken.get(j).copied().unwrap_or(false) {
                return;
            }
            let v = self.cands[j].p - p;
            let d = v.norm();
            if d < MIN_SPACING || v.dot(&dir) < DIR_COS * d {
                return;
            }
            let u = v / d;
            if !self.cands[j].dirs.iter().any(|e| e.dot(&u).abs() > DIR_COS) {
                return;
            }
            if best.is_none_or(|b| d < b.1) {
                best = Some((j, d));
            }
        });
        best.map(|b| b.0)
    }

    /// Whether the line from `from` to candidate `j` is one of the lines of both corners.
    fn on_common_line(&self, from: Option<usize>, c: &Candidate) -> bool {
        let Some(i) = from else { return true };
        let v = c.p - self.cands[i].p;
        let d = v.norm();
        if d < MIN_SPACING {
            return false;
        }
        let u = v / d;
        let has = |dirs: &[Vector2<f64>; 2]| dirs.iter().any(|e| e.dot(&u).abs() > LINE_COS);
        has(&self.cands[i].dirs) && has(&c.dirs)
    }

    /// The candidate nearest to a predicted position within `radius`, or one rescued from the response map.
    /// `from` is the corner the prediction continues from: the new corner must lie on one of its lines.
    fn find_at(&mut self, q: Vector2<f64>, spacing: f64, taken: &[bool], from: Option<usize>) -> Option<usize> {
        let radius = PREDICT_RADIUS * spacing;
        let mut best: Option<(usize, f64)> = None;
        self.near(&q, radius, |j| {
            if taken.get(j).copied().unwrap_or(false) || !self.on_common_line(from, &self.cands[j]) {
                return;
            }
            let d = (self.cands[j].p - q).norm();
            if best.is_none_or(|b| d < b.1) {
                best = Some((j, d));
            }
        });
        if let Some((j, _)) = best {
            return Some(j);
        }
        // Rescue: the strongest response near the prediction, refined and ring-tested with a ring that fits
        // between the neighbouring corners.
        let (m, v) = self.map.max_near(&q, radius)?;
        if v < self.rescue_floor {
            return None;
        }
        let ring = self.ring_radius.min((0.3 * spacing).max(2.0));
        let c = self.map.candidate_at(m, ring)?;
        if (c.p - q).norm() > radius {
            return None;
        }
        if !self.on_common_line(from, &c) {
            return None;
        }
        // The refined point may coincide with a taken candidate.
        let mut dup = false;
        self.near(&c.p, 0.5, |_| dup = true);
        if dup {
            return None;
        }
        Some(self.push(c))
    }

    /// The next corner along a grid line from corner `from`, the prediction `q` giving the direction and the
    /// expected step: the nearest candidate on the line, between [`MIN_STEP`] and [`MAX_STEP`] times the predicted
    /// step (lens compression can shrink steps much faster than any extrapolation foresees), or one rescued near
    /// the prediction.
    fn find_next(&mut self, from: usize, q: Vector2<f64>, taken: &[bool]) -> Option<usize> {
        let p = self.cands[from].p;
        let step = (q - p).norm();
        if step < MIN_SPACING {
            return None;
        }
        let dir = (q - p) / step;
        let mut best: Option<(usize, f64)> = None;
        self.near(&p, MAX_STEP * step, |j| {
            if taken.get(j).copied().unwrap_or(false) {
                return;
            }
            let v = self.cands[j].p - p;
            let d = v.norm();
            if d < MIN_STEP * step || d > MAX_STEP * step || v.dot(&dir) < DIR_COS * d {
                return;
            }
            // A candidate right at the prediction needs no agreement of line directions (which rings too big
            // for compressed squares measure badly); others must lie on a line of both corners.
            let at_prediction = (self.cands[j].p - q).norm() <= EXACT_PREDICTION * step;
            if !at_prediction && !self.on_common_line(Some(from), &self.cands[j]) {
                return;
            }
            if best.is_none_or(|b| d < b.1) {
                best = Some((j, d));
            }
        });
        if let Some((j, _)) = best {
            return Some(j);
        }
        self.find_at(q, step, taken, Some(from))
    }

    /// Tries to grow a grid from seed `i`; returns it with whatever size it reached.
    pub fn grow(&mut self, seed: usize, max_side: usize) -> Option<Grid> {
        let mut taken = vec![false; self.cands.len()];
        let mark = |taken: &mut Vec<bool>, j: usize| {
            if taken.len() <= j {
                taken.resize(j + 1, false);
            }
            taken[j] = true;
        };
        mark(&mut taken, seed);
        let [d0, d1] = self.cands[seed].dirs;
        let p = self.cands[seed].p;
        let right = self.neighbour(seed, d0, &taken)?;
        let left = self.neighbour(seed, -d0, &taken)?;
        let down = self.neighbour(seed, d1, &taken)?;
        let up = self.neighbour(seed, -d1, &taken)?;
        if [right, left, down, up].iter().enumerate().any(|(k, a)| [right, left, down, up][k + 1..].contains(a)) {
            return None;
        }
        let (pr, pl, pd, pu) = (self.cands[right].p, self.cands[left].p, self.cands[down].p, self.cands[up].p);
        let ok = |a: Vector2<f64>, b: Vector2<f64>| {
            let (na, nb) = (a.norm(), b.norm());
            na / nb < MAX_SPACING_RATIO && nb / na < MAX_SPACING_RATIO && a.dot(&b) > DIR_COS * na * nb
        };
        if !ok(pr - p, p - pl) || !ok(pd - p, p - pu) {
            return None;
        }
        for j in [right, left, down, up] {
            mark(&mut taken, j);
        }
        let spacing = (pr - p).norm().min((p - pl).norm()).min((pd - p).norm()).min((p - pu).norm());
        let mut corners = [[None; 3]; 3];
        corners[1] = [Some(left), Some(seed), Some(right)];
        corners[0][1] = Some(up);
        corners[2][1] = Some(down);
        for (r, c, a, b) in [(0, 0, up, left), (0, 2, up, right), (2, 0, down, left), (2, 2, down, right)] {
            let q = self.cands[a].p + self.cands[b].p - p;
            let j = self.find_at(q, spacing, &taken, Some(a))?;
            mark(&mut taken, j);
            corners[r][c] = Some(j);
        }
        let mut grid = Grid { rows: corners.iter().map(|r| r.iter().map(|c| c.unwrap_or(0)).collect()).collect() };
        // Sides: 0 right, 1 left, 2 down, 3 up.
        let mut open = [true; 4];
        while open.iter().any(|&o| o) {
            // `side` is also the direction handed to `extend`, and `open[side]` is written inside the loop.
            #[allow(clippy::needless_range_loop)]
            for side in 0..4 {
                if !open[side] {
                    continue;
                }
                let (w, h) = grid.dims();
                if (side < 2 && w > max_side) || (side >= 2 && h > max_side) {
                    open[side] = false;
                    continue;
                }
                match self.extend(&grid, side, &taken) {
                    Some(new) => {
                        for &j in &new {
                            mark(&mut taken, j);
                        }
                        match side {
                            0 => grid.rows.iter_mut().zip(&new).for_each(|(r, &j)| r.push(j)),
                            1 => grid.rows.iter_mut().zip(&new).for_each(|(r, &j)| r.insert(0, j)),
                            2 => grid.rows.push(new),
                            _ => grid.rows.insert(0, new),
                        }
                    }
                    None => open[side] = false,
                }
            }
        }
        Some(grid)
    }

    /// The corners of a new column (side 0 right, 1 left) or row (2 down, 3 up), all found, or `None`.
    fn extend(&mut self, grid: &Grid, side: usize, taken: &[bool]) -> Option<Vec<usize>> {
        let (w, h) = grid.dims();
        let lines: Vec<Vec<usize>> = match side {
            0 => grid.rows.iter().map(|r| r.iter().rev().take(3).copied().collect()).collect(),
            1 => grid.rows.iter().map(|r| r.iter().take(3).copied().collect()).collect(),
            2 => (0..w).map(|c| (0..h).rev().take(3).map(|r| grid.rows[r][c]).collect()).collect(),
            _ => (0..w).map(|c| (0..h).take(3).map(|r| grid.rows[r][c]).collect()).collect(),
        };
        let mut taken = taken.to_vec();
        let mut new = Vec::with_capacity(lines.len());
        for line in lines {
            let p1 = self.cands[line[0]].p;
            let p2 = self.cands[line[1]].p;
            let q = if line.len() >= 3 { predict(p1, p2, self.cands[line[2]].p) } else { 2.0 * p1 - p2 };
            let spacing = (p1 - p2).norm().min((q - p1).norm());
            if spacing < MIN_SPACING {
                return None;
            }
            let m = self.map.smooth;
            if q.x < 0.0 || q.y < 0.0 || q.x > (m.width - 1) as f64 || q.y > (m.height - 1) as f64 {
                return None;
            }
            let j = self.find_next(line[0], q, &taken)?;
            if taken.len() <= j {
                taken.resize(j + 1, false);
            }
            taken[j] = true;
            new.push(j);
        }
        Some(new)
    }
}
