//! The detector on the real calibration sets of `../shared/data`: every board OpenCV's classic detector finds,
//! rigcal must find (issue 2, item 1). Skips with a notice when the data is absent.

mod common;

use std::path::PathBuf;

use rigcal::board::BoardSize;
use rigcal::detect::{detect_files, DetectOptions};

fn count(set: &str, pattern: Option<&str>, board: &str) -> Option<(usize, usize)> {
    let dir = common::data_dir(set)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("read data dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| rigcal::imageio::has_image_extension(p))
        .filter(|p| pattern.is_none_or(|pat| p.file_name().unwrap().to_string_lossy().starts_with(pat)))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no images in {}", dir.display());
    let size: BoardSize = board.parse().unwrap();
    let report = detect_files(&files, size, &DetectOptions::default(), &|_| {}).expect("detect");
    for img in &report.images {
        assert!(img.error.is_none(), "{}: {:?}", img.file, img.error);
        if img.found {
            assert_eq!(img.corners.len(), size.count());
            assert!(img
                .corners
                .iter()
                .all(|c| c[0] >= -0.5 && c[1] >= -0.5 && c[0] < img.width as f64 && c[1] < img.height as f64));
        } else {
            eprintln!("not found: {} ({:?})", img.file, img.note);
        }
    }
    Some((report.found_count(), report.images.len()))
}

macro_rules! real_set {
    ($name:ident, $set:expr, $pat:expr, $board:expr, $expected:expr) => {
        #[test]
        fn $name() {
            let Some((found, total)) = count($set, $pat, $board) else { return };
            assert_eq!(total, $expected, "images in {}", $set);
            assert_eq!(found, $expected, "boards found in {}", $set);
        }
    };
}

real_set!(opencv_stereo_left_13_of_13, "opencv-stereo-9x6/images", Some("left"), "9x6", 13);
real_set!(opencv_stereo_right_13_of_13, "opencv-stereo-9x6/images", Some("right"), "9x6", 13);
real_set!(ros_fisheye_24_of_24, "ros-fisheye-8x6/mono", None, "8x6", 24);
real_set!(ocamcalib_fisheye_15_of_15, "ocamcalib-fisheye/fish_1", None, "8x6", 15);
real_set!(kuka_24x17_28_of_28, "kuka-handeye/kuka_2", None, "24x17", 28);
real_set!(underwater_air_37_of_37, "underwater-dome-8x6/air", None, "8x6", 37);
real_set!(underwater_water_37_of_37, "underwater-dome-8x6/underwater", None, "8x6", 37);

/// Wrong board sizes are not "found" on real images: a 9x6 board is not a 8x6 or a 10x6 one.
#[test]
fn wrong_board_size_is_not_found() {
    let Some(dir) = common::data_dir("opencv-stereo-9x6/images") else { return };
    let files = vec![dir.join("left01.jpg"), dir.join("right05.jpg")];
    for board in ["8x6", "10x6", "9x5", "9x7"] {
        let report = detect_files(&files, board.parse().unwrap(), &DetectOptions::default(), &|_| {}).unwrap();
        assert_eq!(report.found_count(), 0, "board {board} reported found");
    }
}

/// The corner order agrees between the two cameras of the stereo pair (same board, seen from nearby cameras):
/// corner 0 of the left and right views is the same physical corner, so the horizontal disparity of every corner
/// is positive and similar.
#[test]
fn stereo_corner_order_is_consistent() {
    let Some(dir) = common::data_dir("opencv-stereo-9x6/images") else { return };
    let opts = DetectOptions::default();
    let size: BoardSize = "9x6".parse().unwrap();
    for n in ["01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"] {
        let l = rigcal::detect::detect_path(&dir.join(format!("left{n}.jpg")), size, &opts);
        let r = rigcal::detect::detect_path(&dir.join(format!("right{n}.jpg")), size, &opts);
        assert!(l.found && r.found);
        let disp: Vec<f64> = l.corners.iter().zip(&r.corners).map(|(a, b)| a[0] - b[0]).collect();
        let dv: Vec<f64> = l.corners.iter().zip(&r.corners).map(|(a, b)| (a[1] - b[1]).abs()).collect();
        assert!(disp.iter().all(|d| *d > 0.0), "pair {n}: non-positive disparity {disp:?}");
        assert!(dv.iter().all(|d| *d < 40.0), "pair {n}: rows differ by {dv:?}");
    }
}
