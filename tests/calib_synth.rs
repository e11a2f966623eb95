//! Detect and calibrate the bundled rendered set `calib_sets/default` and compare with its ground truth (the
//! README's main command, issue 3 item 3 in small).

use std::path::Path;

use rigcal::board::Board;
use rigcal::calib::{calibrate, views_from_detections, CalibOptions};
use rigcal::detect::{detect_files, DetectOptions};
use rigcal::evaluate::calibration as truth;
use rigcal::synth::load_truth;

#[test]
fn default_set_calibrates_close_to_its_truth() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib_sets/default");
    let gt = load_truth(&dir.join("ground_truth.json")).unwrap();
    let true_cam = gt.cameras[0].camera().unwrap();
    let board: Board = gt.board();
    let report = detect_files(std::slice::from_ref(&dir), board.size(), &DetectOptions::default(), &|_| {}).unwrap();
    let views = views_from_detections(&report, &board).unwrap().views;
    assert_eq!(views.len(), gt.views.len());
    let cal = calibrate(&views, &CalibOptions::new(true_cam.model, true_cam.width, true_cam.height)).unwrap();
    let c = truth::compare(&cal, &true_cam);
    eprintln!("default set: RMS {:.4} px, mean projection error {:.4} px, {:?}", cal.rms_px, c.mean_px, c.params);
    assert!(cal.rms_px < 0.05, "RMS {}", cal.rms_px);
    assert!(c.mean_px < 0.2, "mean projection error {} px", c.mean_px);
    // The reported standard deviations describe the errors (a detector bias would show as large ratios).
    for (name, _, z) in &c.params {
        if let Some(z) = z {
            assert!(z.abs() < 4.0, "{name}: error of {z:.1} standard deviations");
        }
    }
}
