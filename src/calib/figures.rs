//! The data behind a calibration's figures (`report.json`'s `figures`, drawn by `plot` into the HTML report):
//! the residual field, the coverage of the image by the used corners and the distortion's magnitude, each on a grid
//! of cells over the image, and each used view's outline.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::{CalibView, Calibration};
use crate::camera::Camera;

/// Columns of the figures' grids (rows follow the image's aspect ratio).
pub const FIGURE_COLUMNS: usize = 24;

/// A grid of cells over the image, row-major.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CellGrid {
    /// Columns.
    pub cols: usize,
    /// Rows.
    pub rows: usize,
    /// Cell width and height, pixels.
    pub cell_px: [f64; 2],
}

impl CellGrid {
    /// The grid of `cols` columns over a `width x height` image.
    pub fn over(width: u32, height: u32, cols: usize) -> Self {
        let cols = cols.max(1);
        let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
        let rows = ((cols as f64 * h / w).round() as usize).max(1);
        CellGrid { cols, rows, cell_px: [w / cols as f64, h / rows as f64] }
    }

    /// The cell of a pixel, `None` outside the image.
    pub fn cell(&self, p: &Vector2<f64>) -> Option<usize> {
        let (c, r) = ((p.x + 0.5) / self.cell_px[0], (p.y + 0.5) / self.cell_px[1]);
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then(|| r as usize * self.cols + c as usize)
    }

    /// The centre of cell `k`, pixels.
    pub fn centre(&self, k: usize) -> Vector2<f64> {
        let (c, r) = (k % self.cols, k / self.cols);
        Vector2::new((c as f64 + 0.5) * self.cell_px[0] - 0.5, (r as f64 + 0.5) * self.cell_px[1] - 0.5)
    }
}

/// The figures' data.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReportFigures {
    /// The grid of the three maps below.
    pub grid: CellGrid,
    /// Per cell, the mean residual `[du, dv]` of the used corners measured in it (null: none there), pixels.
    pub residual_mean_px: Vec<Option<[f64; 2]>>,
    /// Per cell, the RMS residual of those corners (null: none), pixels.
    pub residual_rms_px: Vec<Option<f64>>,
    /// Per cell, the number of used corners measured in it.
    pub coverage: Vec<usize>,
    /// Per cell centre, how far the distortion moves the pixel from where the model's pinhole part would put
    /// its ray, pixels (null where the pixel does not unproject or its ray is behind the pinhole).
    pub distortion_px: Vec<Option<f64>>,
    /// Per used view, its file and the convex hull of its measured corners (`[u, v]` pixels).
    pub outlines: Vec<ViewOutline>,
}

/// One view's outline in the image.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ViewOutline {
    /// The view's file.
    pub file: String,
    /// The convex hull of its measured corners, counter-clockwise in pixel coordinates.
    pub hull_px: Vec<[f64; 2]>,
}

/// One view's corners for [`camera_figures`]: its file, its measured corners and their residuals (projected minus
/// measured, `None` where a corner does not project or was left out).
pub struct FigureView<'a> {
    /// The view's file.
    pub file: &'a str,
    /// Measured corners, pixels.
    pub image: &'a [Vector2<f64>],
    /// Per corner, projected minus measured `[du, dv]` pixels.
    pub residuals: Vec<Option<[f64; 2]>>,
}

/// The figures of a calibration of `views` (the views it was given, in order).
pub fn figures(cal: &Calibration, views: &[CalibView]) -> ReportFigures {
    let used = views.iter().zip(&cal.views).filter(|(_, r)| r.used).map(|(view, result)| FigureView {
        file: &result.name,
        image: &view.image,
        residuals: result
            .residuals
            .iter()
            .enumerate()
            .map(|(k, r)| r.filter(|_| !result.dropped_corners.contains(&k)))
            .collect(),
    });
    camera_figures(&cal.camera, used)
}

/// The figures of one camera from the corners of its views (those of a calibration, a rig's camera under the
/// joint solve, or a validation with the calibration held).
pub fn camera_figures<'a>(cam: &Camera, views: impl IntoIterator<Item = FigureView<'a>>) -> ReportFigures {
    let grid = CellGrid::over(cam.width, cam.height, FIGURE_COLUMNS);
    let n = grid.cols * grid.rows;
    let (mut sum, mut sq, mut coverage) = (vec![[0.0; 2]; n], vec![0.0; n], vec![0usize; n]);
    let mut outlines = Vec::new();
    for view in views {
        for (p, r) in view.image.iter().zip(&view.residuals) {
            let (Some(r), Some(cell)) = (r, grid.cell(p)) else { continue };
            sum[cell][0] += r[0];
            sum[cell][1] += r[1];
            sq[cell] += r[0] * r[0] + r[1] * r[1];
            coverage[cell] += 1;
        }
        outlines.push(ViewOutline {
            file: view.file.to_string(),
            hull_px: convex_hull(view.image).into_iter().map(|p| [p.x, p.y]).collect(),
        });
    }
    let residual_mean_px = (0..n)
        .map(|k| (coverage[k] > 0).then(|| [sum[k][0] / coverage[k] as f64, sum[k][1] / coverage[k] as f64]))
        .collect();
    let residual_rms_px = (0..n).map(|k| (coverage[k] > 0).then(|| (sq[k] / coverage[k] as f64).sqrt())).collect();
    let distortion_px = (0..n).map(|k| distortion_at(cam, &grid.centre(k))).collect();
    ReportFigures { grid, residual_mean_px, residual_rms_px, coverage, distortion_px, outlines }
}

/// How far the distortion moves `pixel` from the pinhole projection of its ray.
pub fn distortion_at(cam: &Camera, pixel: &Vector2<f64>) -> Option<f64> {
    let ray = cam.unproject(pixel)?;
    let d = ray.direction;
    if d.z <= 1e-9 {
        return None;
    }
    let k = cam.model.pinhole(&cam.params);
    let q = Vector2::new(k.fx * d.x / d.z + k.skew * d.y / d.z + k.cx, k.fy * d.y / d.z + k.cy);
    let m = (q - pixel).norm();
    m.is_finite().then_some(m)
}

pub use crate::geometry::convex_hull;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_cover_the_image_and_pixels_fall_in_their_cell() {
        let g = CellGrid::over(640, 480, 24);
        assert_eq!((g.cols, g.rows), (24, 18));
        assert_eq!(g.cell(&Vector2::new(-0.5, -0.5)), Some(0));
        assert_eq!(g.cell(&Vector2::new(639.4, 479.4)), Some(24 * 18 - 1));
        assert_eq!(g.cell(&Vector2::new(640.0, 10.0)), None);
        for k in [0, 5, 100, 431] {
            assert_eq!(g.cell(&g.centre(k)), Some(k));
        }
    }
}
