//! The detector on renders with exact ground truth (issue 2, items 2 and 5): accuracy with tolerances that
//! OpenCV's findChessboardCorners + cornerSubPix (median 0.031 px, 95th percentile 0.056 px on these renders)
//! would fail, and the canonical corner order.

use std::path::Path;

use rigcal::board::Board;
use rigcal::camera::{Camera, ModelKind};
use rigcal::detect::{detect_files, DetectOptions};
use rigcal::evaluate::{compare_with_truth, TruthStats};
use rigcal::synth::{self, SynthPlan, ViewSpec};

fn render(dir: &Path, board: (u32, u32), views: usize, blur: f64, noise: f64, seed: u64, camera: Option<Camera>) {
    let mut plan = SynthPlan::default_mono();
    plan.board = Board { cols: board.0, rows: board.1, square: 0.03 };
    if let ViewSpec::Generated { count, .. } = &mut plan.views {
        *count = views;
    }
    plan.blur = blur;
    plan.noise = noise;
    plan.seed = seed;
    if let Some(c) = camera {
        plan.cameras[0].camera = c;
    }
    synth::render_set(&plan, dir).expect("render");
}

fn detect_and_score(dir: &Path) -> (TruthStats, usize) {
    let truth_path = dir.join(synth::TRUTH_FILE);
    let truth = synth::load_truth(&truth_path).expect("truth");
    let size = truth.board().size();
    let report = detect_files(&[dir.to_path_buf()], size, &DetectOptions::default(), &|_| {}).expect("detect");
    (compare_with_truth(&report, &truth, &truth_path).expect("compare"), report.images.len())
}

/// The renders: 640x480, 10x10 inner corners, tilt up to 50 degrees, blur 0.7 px, noise 2 grey levels.
#[test]
fn corner_accuracy_beats_opencv_on_sharp_renders() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), (10, 10), 14, 0.7, 2.0, 11, None);
    let (s, n) = detect_and_score(dir.path());
    eprintln!("sharp: {}/{} found, median {:.4} p95 {:.4} max {:.4}", s.images_matched, n, s.median, s.p95, s.max);
    assert!(s.images_matched as f64 >= 0.85 * n as f64, "found {}/{n}", s.images_matched);
    assert!(s.median <= 0.016, "median {:.4} px", s.median);
    assert!(s.p95 <= 0.035, "95th percentile {:.4} px", s.p95);
    assert!(s.max <= 0.2, "max {:.4} px", s.max);
}

/// Noise-free renders: what is left is the detector's own bias. Also the regression test of the renderer's first
/// blur, applied at pixel rate: its edges moved with their sub-pixel phase and this median was 0.0104 px.
#[test]
fn corner_bias_on_noise_free_renders_is_tiny() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), (10, 10), 6, 0.7, 0.0, 12, None);
    let (s, _) = detect_and_score(dir.path());
    eprintln!("noise-free: median {:.4} p95 {:.4}", s.median, s.p95);
    assert!(s.corners >= 500);
    assert!(s.median <= 0.004 && s.p95 <= 0.008, "median {:.4} p95 {:.4}", s.median, s.p95);
}

/// Blur 1.5 px and noise 5: OpenCV classic gives median 0.091 / p95 0.19 px on such renders.
#[test]
fn corner_accuracy_on_blurry_noisy_renders() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), (10, 10), 10, 1.5, 5.0, 13, None);
    let (s, n) = detect_and_score(dir.path());
    eprintln!("blurry: {}/{} found, median {:.4} p95 {:.4}", s.images_matched, n, s.median, s.p95);
    assert!(s.images_matched as f64 >= 0.8 * n as f64);
    assert!(s.median <= 0.07 && s.p95 <= 0.15, "median {:.4} p95 {:.4}", s.median, s.p95);
}

/// A 9x6 board (cols + rows odd) seen at every in-plane rotation: the colours fix the order, which must be the
/// ground truth's in every image.
#[test]
fn corner_order_follows_the_board_colours() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), (9, 6), 12, 0.7, 2.0, 14, None);
    let (s, n) = detect_and_score(dir.path());
    assert_eq!(s.images_matched, n);
    assert_eq!(s.misordered, 0);
    assert!(s.max < 0.1, "max {:.4}", s.max);
}

/// A fisheye (Kannala-Brandt) render: the board is found through strong distortion and refined as accurately.
#[test]
fn fisheye_render() {
    let dir = tempfile::tempdir().unwrap();
    let cam = Camera::new(
        ModelKind::KannalaBrandt,
        vec![232.1, 231.4, 320.0, 243.5, -0.0321, -0.0181, 0.0011, 0.0013],
        640,
        480,
    )
    .unwrap();
    render(dir.path(), (9, 6), 10, 0.7, 2.0, 15, Some(cam));
    let (s, n) = detect_and_score(dir.path());
    eprintln!("fisheye: {}/{} found, median {:.4} p95 {:.4}", s.images_matched, n, s.median, s.p95);
    assert!(s.images_matched * 2 >= n, "found {}/{n}", s.images_matched);
    assert!(s.median <= 0.02 && s.p95 <= 0.05, "median {:.4} p95 {:.4}", s.median, s.p95);
}

/// Issue 3, item 1 (kuka_2): images that hold a coarser sampling lattice than their pixels, here 2x2 averages
/// interpolated back to full size (as a binned or demosaiced capture is). With sharp edges the fit on the raw
/// pixels locks corners where the lines run along the pixel axes onto the 2-px lattice; the precise preset's
/// pre-filter (`DetectOptions::refine_prefilter`) removes much of it. Measured: raw pixels median 0.0315 px /
/// p95 0.119, pre-filtered 0.0233 / 0.083.
#[test]
fn precise_preset_resists_a_coarser_sampling_lattice() {
    let dir = tempfile::tempdir().unwrap();
    render(dir.path(), (10, 10), 12, 0.3, 1.0, 16, None);
    let truth_path = dir.path().join(synth::TRUTH_FILE);
    let truth = synth::load_truth(&truth_path).expect("truth");
    for view in &truth.views {
        for image in &view.images {
            let path = dir.path().join(&image.file);
            let img = rigcal::imageio::load_grey(&path).expect("load");
            rigcal::imageio::save_grey_png(&path, &coarse_lattice(&img)).expect("save");
        }
    }
    let score = |opts: &DetectOptions| {
        let report = detect_files(&[dir.path().to_path_buf()], truth.board().size(), opts, &|_| {}).expect("detect");
        compare_with_truth(&report, &truth, &truth_path).expect("compare")
    };
    let raw = score(&DetectOptions { refine_prefilter: 0.0, ..DetectOptions::precise() });
    let precise = score(&DetectOptions::precise());
    eprintln!(
        "coarse lattice: raw pixels median {:.4} p95 {:.4}; pre-filtered median {:.4} p95 {:.4} ({} images)",
        raw.median, raw.p95, precise.median, precise.p95, precise.images_matched
    );
    assert!(precise.images_matched >= 10, "found {}", precise.images_matched);
    assert!(precise.median <= 0.85 * raw.median, "median {:.4} vs {:.4} on raw pixels", precise.median, raw.median);
    assert!(precise.p95 <= 0.85 * raw.p95, "p95 {:.4} vs {:.4} on raw pixels", precise.p95, raw.p95);
}

/// Means of 2x2 blocks (block `(i, j)` centred at `(2i + 0.5, 2j + 0.5)`) interpolated back to every pixel,
/// bilinearly with the borders clamped.
fn coarse_lattice(img: &rigcal::imageio::GreyImage) -> rigcal::imageio::GreyImage {
    let half = rigcal::detect::filter::downsample2(img);
    let mut out = rigcal::imageio::GreyImage::new(img.width, img.height, 0.0);
    for y in 0..img.height {
        for x in 0..img.width {
            let (u, v) = ((x as f64 - 0.5) / 2.0, (y as f64 - 0.5) / 2.0);
            out.data[y * img.width + x] = half.bilinear(u, v) as f32;
        }
    }
    out
}
