//! Given corners as CSV: one corner per line, `frame_id,corner_id,u,v`.
//!
//! ```text
//! frame_id,corner_id,u,v
//! im_01,0,412.31,288.07
//! im_01,1,431.96,287.52
//! ```
//! - The header line is optional (as for the pose CSV, [`super::csv`]); blank lines and `#` comments are skipped.
//! - `corner_id` is the board corner's index (a non-negative integer, row-major from the board's first corner as
//!   [`crate::board::Board::corners`] lists them); `u, v` are pixels.
//! - Corners are grouped by frame in the order frames first appear; a frame's corners may be on any lines.
//! - A (frame, corner) pair given twice, a corner id that is negative or not an integer, or a pixel coordinate
//!   that is not a finite number is an error naming the file and the line.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector2;

use super::csv::{csv_rows, frame_field};
use super::{number, pose_file_error, Bad};
use crate::error::{Error, Result};

/// The column names of a corner CSV.
pub const CORNER_HEADER: [&str; 4] = ["frame_id", "corner_id", "u", "v"];

/// The corners of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCorners {
    /// The frame id.
    pub frame: String,
    /// The board corners' indices, in file order.
    pub ids: Vec<usize>,
    /// Their pixels.
    pub pixels: Vec<Vector2<f64>>,
    /// Their lines in the file (from 1).
    pub lines: Vec<usize>,
}

/// Reads a corner CSV.
pub fn read_corners(path: &Path) -> Result<Vec<FrameCorners>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_corners(&text).map_err(|b| pose_file_error(path, b))
}

/// The corners of a corner CSV's text (see [`read_corners`]).
pub fn parse_corners(text: &str) -> std::result::Result<Vec<FrameCorners>, Bad> {
    let mut frames: Vec<FrameCorners> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut seen: HashMap<(usize, usize), usize> = HashMap::new();
    for (line, fields) in csv_rows(text, &CORNER_HEADER)? {
        let frame = frame_field(fields[0], line)?;
        let id: usize = match fields[1].parse::<i64>() {
            Ok(v) if v < 0 => return Err((Some(line), format!("corner_id {v} is negative"))),
            Ok(v) => usize::try_from(v).map_err(|_| (Some(line), format!("corner_id {v} is too large")))?,
            Err(_) => return Err((Some(line), format!("corner_id '{}' is not a non-negative integer", fields[1]))),
        };
        let u = number(fields[2]).map_err(|r| (Some(line), format!("u: {r}")))?;
        let v = number(fields[3]).map_err(|r| (Some(line), format!("v: {r}")))?;
        let k = *index.entry(frame.clone()).or_insert_with(|| {
            frames.push(FrameCorners { frame, ids: Vec::new(), pixels: Vec::new(), lines: Vec::new() });
            frames.len() - 1
        });
        if let Some(first) = seen.insert((k, id), line) {
            return Err((
                Some(line),
                format!("corner {id} of frame '{}' again (first on line {first})", frames[k].frame),
            ));
        }
        let f = &mut frames[k];
        f.ids.push(id);
        f.pixels.push(Vector2::new(u, v));
        f.lines.push(line);
    }
    if frames.is_empty() {
        return Err((None, "no corners in the file".into()));
    }
    Ok(frames)
}

/// Checks that every corner id is one of a board's `count` corners (an error naming the file and the line).
pub fn check_corner_ids(corners: &[FrameCorners], count: usize, path: &Path) -> Result<()> {
    for f in corners {
        if let Some((id, line)) = f.ids.iter().zip(&f.lines).find(|(id, _)| **id >= count) {
            return Err(pose_file_error(
                path,
                (
                    Some(*line),
                    format!(
                        "corner_id {id} of frame '{}', but the board has {count} corners (0 to {})",
                        f.frame,
                        count.saturating_sub(1)
                    ),
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_are_grouped_and_bad_lines_named() {
        let text = "frame_id, corner_id, u, v\nb,0,1.5,2.5\na,3,10,20\nb,1,3.5,4.5\n# c\na,0,30,40\n";
        let c = parse_corners(text).unwrap();
        assert_eq!(c.iter().map(|f| f.frame.as_str()).collect::<Vec<_>>(), ["b", "a"]);
        assert_eq!((c[0].ids.clone(), c[0].lines.clone(), c[1].ids.clone()), (vec![0, 1], vec![2, 4], vec![3, 0]));
        assert_eq!(c[1].pixels[1], Vector2::new(30.0, 40.0));
        assert!(check_corner_ids(&c, 4, Path::new("c.csv")).is_ok());
        let e = check_corner_ids(&c, 3, Path::new("c.csv")).unwrap_err().to_string();
        assert!(e.starts_with("c.csv: line 3: corner_id 3 of frame 'a'"), "{e}");
        for (bad, line, why) in [
            ("a,0,1,2\na,0,3,4\n", 2, "corner 0 of frame 'a' again (first on line 1)"),
            ("a,-1,1,2\n", 1, "negative"),
            ("a,1.5,1,2\n", 1, "not a non-negative integer"),
            ("a,1,NaN,2\n", 1, "u: 'NaN' is not a finite"),
            ("a,1,1\n", 1, "3 fields"),
            ("frame,corner,u,v\n", 1, "neither the header"),
        ] {
            let (l, reason) = parse_corners(bad).unwrap_err();
            assert_eq!(l, Some(line), "{bad}: {reason}");
            assert!(reason.contains(why), "{bad}: {reason}");
        }
        assert_eq!(parse_corners("frame_id,corner_id,u,v\n").unwrap_err().1, "no corners in the file");
    }
}
