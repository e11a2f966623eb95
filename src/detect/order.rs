//! Canonical corner order (`docs/conventions.md`): right-handed in the image; when `cols + rows` is odd the
//! square between corners 0, 1, cols, cols + 1 is dark; otherwise corner 0 is the candidate nearest the top.

use nalgebra::Vector2;

use crate::board::BoardSize;
use crate::imageio::GreyImage;

/// Orders a `w x h` grid of points (`grid[row][col]`) as a `cols x rows` board, or `None` if the size differs.
pub fn canonical_order(grid: &[Vec<Vector2<f64>>], size: BoardSize, img: &GreyImage) -> Option<Vec<Vector2<f64>>> {
    let h = grid.len();
    let w = grid.first()?.len();
    let (c, r) = (size.cols as usize, size.rows as usize);
    let mut options: Vec<Vec<Vector2<f64>>> = Vec::new();
    for transpose in [false, true] {
        let (need_w, need_h) = if transpose { (r, c) } else { (c, r) };
        if (w, h) != (need_w, need_h) {
            continue;
        }
        for flip_a in [false, true] {
            for flip_b in [false, true] {
                let mut out = Vec::with_capacity(c * r);
                for j in 0..r {
                    for i in 0..c {
                        let (a, b) = if flip_a { (c - 1 - i, j) } else { (i, j) };
                        let (a, b) = if flip_b { (a, r - 1 - b) } else { (a, b) };
                        let (col, row) = if transpose { (b, a) } else { (a, b) };
                        out.push(grid[row][col]);
                    }
                }
                options.push(out);
            }
        }
    }
    // Right-handed in the image (v down): corner 1 - corner 0 turns clockwise onto corner cols - corner 0.
    let handed = |o: &Vec<Vector2<f64>>| -> f64 {
        let mut s = 0.0;
        for j in 0..r - 1 {
            for i in 0..c - 1 {
                let p = o[j * c + i];
                let a = o[j * c + i + 1] - p;
                let b = o[(j + 1) * c + i] - p;
                s += a.x * b.y - a.y * b.x;
            }
        }
        s
    };
    options.retain(|o| handed(o) > 0.0);
    if options.is_empty() {
        return None;
    }
    if (c + r) % 2 == 1 {
        // The colour of square (0, 0) decides between the two half-turns.
        options.sort_by(|a, b| parity_contrast(a, c, r, img).total_cmp(&parity_contrast(b, c, r, img)));
    } else {
        options.sort_by(|a, b| (a[0].y, a[0].x).partial_cmp(&(b[0].y, b[0].x)).unwrap_or(std::cmp::Ordering::Equal));
    }
    options.into_iter().next()
}

/// Sum over the squares between inner corners of (-1)^(i+j) times the square's brightness: negative when the
/// square between corners 0, 1, cols, cols + 1 (and every square of even parity) is dark.
fn parity_contrast(o: &[Vector2<f64>], c: usize, r: usize, img: &GreyImage) -> f64 {
    let mut s = 0.0;
    for j in 0..r - 1 {
        for i in 0..c - 1 {
            let q = [o[j * c + i], o[j * c + i + 1], o[(j + 1) * c + i + 1], o[(j + 1) * c + i]];
            let centre = (q[0] + q[1] + q[2] + q[3]) / 4.0;
            // Mean of the centre and points halfway to the corners.
            let mut v = img.bilinear(centre.x, centre.y);
            for k in &q {
                let m = (centre + k) / 2.0;
                v += img.bilinear(m.x, m.y);
            }
            s += if (i + j) % 2 == 0 { v } else { -v };
        }
    }
    s
}
