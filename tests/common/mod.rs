//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

pub mod renders;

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
        culprits: false,
        port: None,
        air: None,
    };
    let inputs = detect(&plan).unwrap();
    for c in &inputs.cameras {
        assert_eq!(c.views.len(), 13, "{}", c.name);
        assert_eq!((c.options.width, c.options.height), (640, 480), "{}", c.name);
    }
    Some(inputs.cameras)
}

/// The views of a real data set: the board (`COLSxROWS`, squares of `square` metres) detected with the precise
/// preset in every image of the set's folder (sorted), with the image size and the number of images. `None`
/// (with a notice) when the data is absent.
pub fn detected_views(set: &str, board: &str, square: f64) -> Option<(Vec<rigcal::calib::CalibView>, u32, u32, usize)> {
    use rigcal::detect::{detect_files, DetectOptions};
    let dir = data_dir(set)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("read data dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| rigcal::imageio::has_image_extension(p))
        .collect();
    files.sort();
    let size: rigcal::board::BoardSize = board.parse().unwrap();
    let b = rigcal::board::Board::new(size, square).unwrap();
    let report = detect_files(&files, size, &DetectOptions::precise(), &|_| {}).expect("detect");
    let d = rigcal::calib::views_from_detections(&report, &b).expect("boards found");
    Some((d.views, d.width, d.height, files.len()))
}

/// Each model calibrated from the closed form on the same detected views of an 8x6 real set ([`detected_views`]),
/// printed: (name, calibration, number of images) per model, and the views.
pub type ModelCalibrations = (Vec<(String, rigcal::calib::Calibration, usize)>, Vec<rigcal::calib::CalibView>);

/// See [`ModelCalibrations`].
pub fn calibrate_models(set: &str, square: f64, models: &[&str]) -> Option<ModelCalibrations> {
    use rigcal::calib::{calibrate, CalibOptions};
    let (views, width, height, images) = detected_views(set, "8x6", square)?;
    let mut out = Vec::new();
    for name in models {
        let kind = rigcal::camera::ModelKind::from_name(name).unwrap();
        let cal =
            calibrate(&views, &CalibOptions::new(kind, width, height)).unwrap_or_else(|e| panic!("{set}: {name}: {e}"));
        eprintln!(
            "{set}: {name}: {}/{images} views used, RMS {:.4} px, {} iterations, converged {}, params {:?}, warnings {:?}",
            cal.views_used(),
            cal.rms_px,
            cal.solver.iterations,
            cal.solver.converged,
            cal.camera.params,
            cal.warnings
        );
        out.push((name.to_string(), cal, images));
    }
    Some((out, views))
}

/// The numbers of every `<data>` block inside `<tag> ... </tag>` of an OpenCV FileStorage XML text, one list per
/// block.
fn xml_blocks(text: &str, tag: &str) -> Vec<Vec<f64>> {
    let (open, close) = (format!("<{tag}>"), format!("</{tag}>"));
    let start = text.find(&open).unwrap_or_else(|| panic!("no <{tag}>")) + open.len();
    let end = start + text[start..].find(&close).unwrap_or_else(|| panic!("no </{tag}>"));
    let mut out = Vec::new();
    let mut rest = &text[start..end];
    while let Some(i) = rest.find("<data>") {
        let body = &rest[i + 6..];
        let j = body.find("</data>").expect("closed <data>");
        out.push(body[..j].split_whitespace().map(|t| t.parse().unwrap()).collect());
        rest = &body[j..];
    }
    out
}

/// OpenCV's omnidirectional stereo corners (`opencv-omnidir-points/omni_stereocalib_data.xml`, opencv_contrib's
/// omnidir test data: 39 stereo views of 48 board points, two 704x576 cameras, no images) as rig inputs of `model`,
/// frames matched by view. The file's board points are `(80 r, 80 c, 0)` (corner `k = 6 r + c`), taken as
/// millimetres. `None` (with a notice) when the data is absent.
pub fn opencv_omnidir_stereo_rig_inputs(
    model: rigcal::camera::ModelKind,
) -> Option<Vec<rigcal::calib::rig::RigCameraInput>> {
    use nalgebra::{Vector2, Vector3};
    use rigcal::calib::rig::{RigCameraInput, RigView};
    use rigcal::calib::{CalibOptions, CalibView};
    let text = std::fs::read_to_string(data_dir("opencv-omnidir-points")?.join("omni_stereocalib_data.xml")).unwrap();
    let size = |tag: &str| -> (u32, u32) {
        let body = text.split(&format!("<{tag}>")).nth(1).unwrap().split(&format!("</{tag}>")).next().unwrap();
        let v: Vec<u32> = body.split_whitespace().map(|t| t.parse().unwrap()).collect();
        (v[0], v[1])
    };
    let objects = xml_blocks(&text, "objectPoints");
    let cameras = ["imagePoints1", "imagePoints2"]
        .iter()
        .zip(["imageSize1", "imageSize2"])
        .enumerate()
        .map(|(i, (points, size_tag))| {
            let (w, h) = size(size_tag);
            let images = xml_blocks(&text, points);
            assert_eq!(images.len(), objects.len());
            RigCameraInput {
                name: format!("cam{i}"),
                options: CalibOptions::new(model, w, h),
                views: objects
                    .iter()
                    .zip(&images)
                    .enumerate()
                    .map(|(v, (o, p))| RigView {
                        frame: format!("{v:03}"),
                        view: CalibView {
                            name: format!("view {v:03}"),
                            object: o.chunks(3).map(|c| Vector3::new(c[0], c[1], c[2]) * 1e-3).collect(),
                            image: p.chunks(2).map(|c| Vector2::new(c[0], c[1])).collect(),
                        },
                    })
                    .collect(),
            }
        })
        .collect();
    Some(cameras)
}
