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

/// The OpenCV stereo sample (`opencv-stereo-9x6`) as rig inputs, made by the pipeline as `rigcal stereo
/// 'images/left*' 'images/right*' --match number` makes them: detected with the precise preset, frames matched by
/// the number in the file name. `None` (with a notice) when the data is absent.
pub fn opencv_stereo_rig_inputs() -> Option<Vec<rigcal::calib::rig::RigCameraInput>> {
    use rigcal::calib::rig::FrameMatch;
    use rigcal::pipeline::rig::{detect, RigCameraPlan, RigPlan};
    let dir = data_dir("opencv-stereo-9x6")?;
    let camera = |side: &str| RigCameraPlan {
        name: side.into(),
        input: dir.join("images").join(format!("{side}*")).to_str().unwrap().to_string(),
        model: rigcal::camera::ModelKind::PinholeRadtan5,
    };
    let plan = RigPlan {
        cameras: vec![camera("left"), camera("right")],
        board: rigcal::board::Board::new("9x6".parse().unwrap(), 0.03).unwrap(),
        frame_match: FrameMatch::Number,
        detect: rigcal::detect::DetectOptions::precise(),
        loss: rigcal::calib::Loss::Squared,
        alpha: 0.0,
    };
    let inputs = detect(&plan).unwrap();
    for c in &inputs.cameras {
        assert_eq!(c.views.len(), 13, "{}", c.name);
        assert_eq!((c.options.width, c.options.height), (640, 480), "{}", c.name);
    }
    Some(inputs.cameras)
}
