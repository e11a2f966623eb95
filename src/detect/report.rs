//! Detection over files and folders, and the JSON report (`docs/detect.md` documents its fields).

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{detect_board, DetectOptions};
use crate::board::BoardSize;
use crate::error::Result;
use crate::imageio::{collect_image_files, load_grey};

/// The JSON report of `rigcal detect`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DetectionReport {
    /// The board searched for.
    pub board: BoardSize,
    /// One entry per input file, in input order.
    pub images: Vec<ImageDetection>,
}

/// The detection in one file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ImageDetection {
    /// The file as given (folder joined with the file name).
    pub file: String,
    /// Image width in pixels (0 when the file could not be read).
    pub width: usize,
    /// Image height in pixels (0 when the file could not be read).
    pub height: usize,
    /// Whether the whole board was found.
    pub found: bool,
    /// The inner corners `[u, v]` in board order (pixel centres at integers, top-left pixel at (0, 0)); empty when
    /// not found.
    pub corners: Vec<[f64; 2]>,
    /// Detection time in milliseconds, decoding excluded.
    pub ms: f64,
    /// Decoding time in milliseconds.
    pub load_ms: f64,
    /// Why the board was not found, or why the file could not be used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Set when the file could not be read or decoded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl DetectionReport {
    /// Number of images where the board was found.
    pub fn found_count(&self) -> usize {
        self.images.iter().filter(|i| i.found).count()
    }
}

/// Detects the board in one file; a file that cannot be used gives an entry with `error` set. A panic in a
/// decoder (a bug, never seen in fuzzing, but a third-party decoder on hostile bytes) becomes an error entry for
/// that file instead of ending the whole run.
pub fn detect_path(path: &Path, size: BoardSize, opts: &DetectOptions) -> ImageDetection {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| detect_path_inner(path, size, opts))) {
        Ok(d) => d,
        Err(_) => ImageDetection {
            file: path.display().to_string(),
            width: 0,
            height: 0,
            found: false,
            corners: Vec::new(),
            ms: 0.0,
            load_ms: 0.0,
            note: None,
            error: Some(format!(
                "{}: internal error while reading or searching this file (please report it)",
                path.display()
            )),
        },
    }
}

fn detect_path_inner(path: &Path, size: BoardSize, opts: &DetectOptions) -> ImageDetection {
    let file = path.display().to_string();
    let t0 = Instant::now();
    let img = match load_grey(path) {
        Ok(img) => img,
        Err(e) => {
            return ImageDetection {
                file,
                width: 0,
                height: 0,
                found: false,
                corners: Vec::new(),
                ms: 0.0,
                load_ms: t0.elapsed().as_secs_f64() * 1e3,
                note: None,
                error: Some(e.to_string()),
            }
        }
    };
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    let det = detect_board(&img, size, opts);
    let ms = t1.elapsed().as_secs_f64() * 1e3;
    ImageDetection {
        file,
        width: img.width,
        height: img.height,
        found: det.found(),
        corners: det.corners.iter().map(|p| [p.x, p.y]).collect(),
        ms,
        load_ms,
        note: det.note,
        error: None,
    }
}

/// Detects the board in every image named by `inputs` (files, or folders scanned for images), in parallel on
/// the current rayon pool; `on_done` is called as each file finishes (for progress display).
pub fn detect_files(
    inputs: &[PathBuf],
    size: BoardSize,
    opts: &DetectOptions,
    on_done: &(dyn Fn(&ImageDetection) + Sync),
) -> Result<DetectionReport> {
    let files = collect_image_files(inputs)?;
    let images = files
        .par_iter()
        .map(|f| {
            let d = detect_path(f, size, opts);
            on_done(&d);
            d
        })
        .collect();
    Ok(DetectionReport { board: size, images })
}
