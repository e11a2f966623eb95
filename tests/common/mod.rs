//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The real data sets: `$RIGCAL_DATA` or `../shared/data` beside the repository. `None` (with a notice on
/// stderr) when absent, so the tests that need them skip.
pub fn data_dir(set: &str) -> Option<PathBuf> {
    let root = std::env::var_os("RIGCAL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let dir = root.join(set);
    if dir.exists() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: real data set {} not found (set RIGCAL_DATA or provide ../shared/data)", dir.display());
        None
    }
}

/// The OpenCV stereo sample (`opencv-stereo-9x6`) as rig inputs: `left*` and `right*` detected with the precise
/// preset, frames matched by the number in the file name. `None` (with a notice) when the data is absent.
pub fn opencv_stereo_rig_inputs() -> Option<Vec<rigcal::calib::rig::RigCameraInput>> {
    use rigcal::calib::rig::{frame_id, FrameMatch, RigCameraInput, RigView};
    use rigcal::calib::{views_from_detections, CalibOptions};
    use rigcal::detect::{detect_files, DetectOptions};
    let dir = data_dir("opencv-stereo-9x6")?;
    let board = rigcal::board::Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let mut inputs = Vec::new();
    for side in ["left", "right"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("images"))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(side)))
            .collect();
        files.sort();
        let report = detect_files(&files, board.size(), &DetectOptions::precise(), &|_| {}).unwrap();
        let views: Vec<RigView> = views_from_detections(&report, &board)
            .unwrap()
            .views
            .into_iter()
            .map(|view| RigView { frame: frame_id(&view.name, FrameMatch::Number).unwrap(), view })
            .collect();
        assert_eq!(views.len(), 13, "{side}");
        inputs.push(RigCameraInput {
            name: side.into(),
            options: CalibOptions::new(rigcal::camera::ModelKind::PinholeRadtan5, 640, 480),
            views,
        });
    }
    Some(inputs)
}
