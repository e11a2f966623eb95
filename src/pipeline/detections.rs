//! Detection JSON files (`rigcal detect --json`, `bench/opencv_detect.py`): read leniently (only the fields a
//! calibration needs; timings may be absent) and written.

use std::path::Path;

use crate::board::BoardSize;
use crate::detect::{DetectionReport, ImageDetection};
use crate::error::{DetectionsFileError, Error, Result};

/// The fields of a detection JSON that calibration needs.
#[derive(serde::Deserialize)]
struct DetectionsFile {
    board: BoardSize,
    images: Vec<DetectedImage>,
}

#[derive(serde::Deserialize)]
struct DetectedImage {
    file: String,
    #[serde(default)]
    width: usize,
    #[serde(default)]
    height: usize,
    found: bool,
    #[serde(default)]
    corners: Vec<[f64; 2]>,
    #[serde(default)]
    note: Option<String>,
    #[serde(default)]
    error: Option<String>,
}

impl DetectionsFile {
    fn into_report(self) -> DetectionReport {
        DetectionReport {
            board: self.board,
            images: self
                .images
                .into_iter()
                .map(|i| ImageDetection {
                    file: i.file,
                    width: i.width,
                    height: i.height,
                    found: i.found,
                    corners: i.corners,
                    ms: 0.0,
                    load_ms: 0.0,
                    note: i.note,
                    error: i.error,
                })
                .collect(),
        }
    }
}

/// Reads a detection JSON; with `board`, refuses detections of another board. Errors name the file
/// ([`Error::DetectionsFile`], or [`Error::Io`] when it cannot be read).
pub fn read_detections(path: &Path, board: Option<BoardSize>) -> Result<DetectionReport> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |source| Error::DetectionsFile { path: path.to_path_buf(), source };
    let file: DetectionsFile =
        serde_json::from_str(&text).map_err(|e| bad(DetectionsFileError::Syntax(e.to_string())))?;
    let report = file.into_report();
    if let Some(size) = board {
        if report.board != size {
            return Err(bad(DetectionsFileError::OtherBoard {
                found: report.board.to_string(),
                expected: size.to_string(),
            }));
        }
    }
    Ok(report)
}

/// Writes a detection report as JSON, atomically.
pub fn write_detections(path: &Path, report: &DetectionReport) -> Result<()> {
    super::write_json(path, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lenient_reader_takes_minimal_files_and_names_bad_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("det.json");
        std::fs::write(
            &path,
            r#"{"board": {"cols": 3, "rows": 2}, "images": [{"file": "a.png", "width": 64, "height": 48, "found": true,
                "corners": [[1,2],[3,4],[5,6],[7,8],[9,10],[11,12]]}, {"file": "b.png", "found": false}]}"#,
        )
        .unwrap();
        let r = read_detections(&path, Some("3x2".parse().unwrap())).unwrap();
        assert_eq!(r.images.len(), 2);
        assert_eq!(r.images[0].corners[5], [11.0, 12.0]);
        assert!(!r.images[1].found);
        let err = read_detections(&path, Some("9x6".parse().unwrap())).unwrap_err();
        assert!(matches!(&err, Error::DetectionsFile { source: DetectionsFileError::OtherBoard { .. }, .. }));
        assert!(err.to_string().contains("det.json"), "{err}");
        std::fs::write(&path, "{").unwrap();
        let err = read_detections(&path, None).unwrap_err();
        assert!(err.to_string().contains("not a detection JSON"), "{err}");
        // What is written reads back.
        let out = dir.path().join("out.json");
        write_detections(&out, &r).unwrap();
        assert_eq!(read_detections(&out, None).unwrap().images[0].corners, r.images[0].corners);
    }
}
