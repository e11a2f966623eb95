//! Calibration views from a detection report (`rigcal detect`'s JSON, or [`crate::detect::detect_files`]): the
//! one conversion every caller (the `calibrate` and `rig` commands, tests) uses.

use super::CalibView;
use crate::board::Board;
use crate::detect::DetectionReport;
use crate::error::{Error, Result};

/// The views of the images where the whole board was found, and what happened to the others.
#[derive(Clone, Debug)]
pub struct DetectedViews {
    /// One view per image with the whole board, in the report's order.
    pub views: Vec<CalibView>,
    /// The other images: (file, why no board).
    pub missing: Vec<(String, String)>,
    /// Image width of the views, pixels.
    pub width: u32,
    /// Image height of the views, pixels.
    pub height: u32,
}

/// The views of `report`'s images that show all of `board`'s corners. Images of different sizes are refused
/// (one calibration is for one camera), and so is a report where no image shows the board.
pub fn views_from_detections(report: &DetectionReport, board: &Board) -> Result<DetectedViews> {
    let mut views = Vec::new();
    let mut missing = Vec::new();
    let mut size = None;
    for img in &report.images {
        if !img.found || img.corners.len() != board.size().count() {
            let why = img.error.clone().or_else(|| img.note.clone()).unwrap_or_else(|| "board not found".into());
            missing.push((img.file.clone(), format!("board not found: {why}")));
            continue;
        }
        let s = (img.width as u32, img.height as u32);
        match size {
            None => size = Some(s),
            Some(t) if t != s => {
                return Err(Error::Image {
                    path: img.file.clone().into(),
                    reason: format!(
                        "image size {}x{} differs from the first image's {}x{}: one calibration is for one camera",
                        s.0, s.1, t.0, t.1
                    ),
                })
            }
            _ => {}
        }
        views.push(CalibView {
            name: img.file.clone(),
            object: board.corners(),
            image: img.corners.iter().map(|c| nalgebra::Vector2::new(c[0], c[1])).collect(),
        });
    }
    let (width, height) = size.ok_or_else(|| {
        Error::InvalidArgument(format!(
            "the board {} was found in none of the {} images",
            board.size(),
            report.images.len()
        ))
    })?;
    Ok(DetectedViews { views, missing, width, height })
}
