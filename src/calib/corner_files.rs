//! Corner files: measured pixels, or board points, as plain text (Zhang's `data1.txt` ... and `Model.txt`).
//!
//! ```text
//! # comment lines and blank lines are ignored
//! u0 v0 u1 v1 ...        one or more (u, v) pairs per line, separated by spaces, tabs or commas
//! ```
//! Points are read in file order, pairs never split across lines. A model file holds the board points `(X, Y)`
//! (any unit; `Z = 0`) in the same layout. Errors name the file and, for a bad number, the line.

use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};

use super::CalibView;
use crate::error::{Error, Result};

/// Most points read from one file.
pub const MAX_POINTS: usize = 1_000_000;

/// Reads the points of a corner or model file.
pub fn read_points(path: &Path) -> Result<Vec<Vector2<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, reason: String| Error::Parse {
        path: path.to_path_buf(),
        reason: format!("line {line}: {reason}"),
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let body = line.trim();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        let mut values = Vec::new();
        for tok in body.split(|c: char| c.is_whitespace() || c == ',').filter(|t| !t.is_empty()) {
            let v: f64 = tok.parse().map_err(|_| bad(line_no, format!("'{tok}' is not a number")))?;
            if !v.is_finite() {
                return Err(bad(line_no, format!("'{tok}' is not a finite number")));
            }
            values.push(v);
        }
        if values.len() % 2 != 0 {
            return Err(bad(
                line_no,
                format!("{} numbers: expected pairs of coordinates (a number is missing?)", values.len()),
            ));
        }
        out.extend(values.chunks(2).map(|c| Vector2::new(c[0], c[1])));
        if out.len() > MAX_POINTS {
            return Err(bad(line_no, format!("more than {MAX_POINTS} points")));
        }
    }
    if out.is_empty() {
        return Err(Error::Parse { path: path.to_path_buf(), reason: "no points in the file".into() });
    }
    Ok(out)
}

/// Views from corner files and one model file: every corner file must have as many points as the model.
pub fn load_corner_views(corner_files: &[PathBuf], model_file: &Path) -> Result<Vec<CalibView>> {
    let model: Vec<Vector3<f64>> = read_points(model_file)?.iter().map(|p| Vector3::new(p.x, p.y, 0.0)).collect();
    corner_files
        .iter()
        .map(|f| {
            let image = read_points(f)?;
            if image.len() != model.len() {
                return Err(Error::Parse {
                    path: f.clone(),
                    reason: format!(
                        "{} points, but the model file {} has {}",
                        image.len(),
                        model_file.display(),
                        model.len()
                    ),
                });
            }
            Ok(CalibView { name: f.display().to_string(), object: model.clone(), image })
        })
        .collect()
}
