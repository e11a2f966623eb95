//! Detections scored against a rendered set's ground truth (`rigcal detect --truth`, and the accuracy tests).

use std::path::{Path, PathBuf};

use crate::board::BoardSize;
use crate::detect::DetectionReport;
use crate::error::{Error, Result};
use crate::synth::GroundTruth;

/// Corner errors of a detection report against ground truth.
#[derive(Clone, Debug, Default)]
pub struct TruthStats {
    /// Images of the report whose ground truth shows every corner.
    pub images_with_board: usize,
    /// Of those, images where the detector found the board.
    pub images_matched: usize,
    /// Images whose detected order differs from the true one although the board's colours fix it.
    pub misordered: usize,
    /// Corners compared.
    pub corners: usize,
    /// Every corner error, pixels, sorted.
    pub errors: Vec<f64>,
    /// Median error, pixels.
    pub median: f64,
    /// Mean error.
    pub mean: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// The orders a board's symmetry allows: index maps from detected to true corner order.
fn symmetric_orders(size: BoardSize) -> Vec<Vec<usize>> {
    let (c, r) = (size.cols as usize, size.rows as usize);
    let mut out = vec![(0..c * r).collect::<Vec<_>>(), (0..c * r).rev().collect()];
    if c == r {
        // Quarter turns: corner (i, j) -> (j, c - 1 - i) and its inverse.
        out.push((0..c * r).map(|k| (k % c) * c + (c - 1 - k / c)).collect());
        out.push((0..c * r).map(|k| (c - 1 - k % c) * c + k / c).collect());
    }
    out
}

/// Matches each detected image to its ground-truth image (by path relative to the truth file's folder, or by
/// file name) and measures the distance of every corner to its true position. Boards whose colours leave the
/// order ambiguous (`cols + rows` even) are compared in the best of their symmetric orders.
pub fn compare_with_truth(report: &DetectionReport, truth: &GroundTruth, truth_path: &Path) -> Result<TruthStats> {
    let size = BoardSize { cols: truth.board.cols, rows: truth.board.rows };
    if size != report.board {
        return Err(Error::InvalidArgument(format!(
            "{}: ground truth is for a {size} board, the detections for {}",
            truth_path.display(),
            report.board
        )));
    }
    let root = truth_path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let truth_images: Vec<(PathBuf, &crate::synth::TruthImage)> =
        truth.views.iter().flat_map(|v| v.images.iter()).map(|im| (canon(&root.join(&im.file)), im)).collect();
    let orders = symmetric_orders(size);
    let fixed_by_colour = (size.cols + size.rows) % 2 == 1;
    let mut stats = TruthStats::default();
    for det in &report.images {
        let p = canon(Path::new(&det.file));
        let Some((_, ti)) = truth_images
            .iter()
            .find(|(tp, _)| *tp == p)
            .or_else(|| truth_images.iter().find(|(tp, _)| tp.file_name() == p.file_name()))
        else {
            continue;
        };
        if !ti.all_corners_visible || ti.corners.iter().any(|c| c.is_none()) {
            continue;
        }
        stats.images_with_board += 1;
        if !det.found {
            continue;
        }
        stats.images_matched += 1;
        let true_pts: Vec<[f64; 2]> = ti.corners.iter().map(|c| c.unwrap_or([f64::NAN; 2])).collect();
        let errs = |order: &Vec<usize>| -> Vec<f64> {
            det.corners
                .iter()
                .zip(order)
                .map(|(d, &k)| ((d[0] - true_pts[k][0]).powi(2) + (d[1] - true_pts[k][1]).powi(2)).sqrt())
                .collect()
        };
        let mut best: Option<(usize, Vec<f64>)> = None;
        for (i, o) in orders.iter().enumerate() {
            let e = errs(o);
            let s: f64 = e.iter().sum();
            if best.as_ref().is_none_or(|b| s < b.1.iter().sum::<f64>()) {
                best = Some((i, e));
            }
        }
        if let Some((i, e)) = best {
            if fixed_by_colour && i != 0 {
                stats.misordered += 1;
            }
            stats.errors.extend(e);
        }
    }
    stats.errors.sort_by(f64::total_cmp);
    stats.corners = stats.errors.len();
    if stats.corners > 0 {
        // Not empty, and no NaN (the true corners are all known, the detected ones finite).
        (stats.median, stats.p95) = crate::stats::median_p95(&stats.errors).unwrap_or((f64::NAN, f64::NAN));
        stats.mean = stats.errors.iter().sum::<f64>() / stats.corners as f64;
        stats.max = stats.errors[stats.corners - 1];
    }
    Ok(stats)
}
