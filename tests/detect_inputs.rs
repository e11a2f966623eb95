//! The detector on every input kind the issue lists: PNG, JPEG, GIF, BMP and TIFF; grey and colour; 8 and 16 bit;
//! dark and low-contrast boards.

use std::path::Path;

use image::{DynamicImage, ImageBuffer, Luma, Rgb};
use rigcal::board::BoardSize;
use rigcal::detect::{detect_path, DetectOptions};
use rigcal::synth::{self, SynthPlan, ViewSpec};

fn one_view_plan() -> SynthPlan {
    let mut plan = SynthPlan::default_mono();
    if let ViewSpec::Generated { count, .. } = &mut plan.views {
        *count = 1;
    }
    plan
}

fn corners(path: &Path) -> Vec<[f64; 2]> {
    let size: BoardSize = "9x6".parse().unwrap();
    let d = detect_path(path, size, &DetectOptions::default());
    assert!(d.error.is_none(), "{}: {:?}", path.display(), d.error);
    assert!(d.found, "{}: {:?}", path.display(), d.note);
    d.corners
}

fn max_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()).fold(0.0, f64::max)
}

#[test]
fn every_format_bit_depth_and_colour_gives_the_same_corners() {
    let plan = one_view_plan();
    let poses = plan.rig_from_board().unwrap();
    let grey = plan.render_image(&poses[0], 0, 0);
    let (w, h) = (grey.width as u32, grey.height as u32);
    let g8: Vec<u8> = grey.data.iter().map(|v| v.round().clamp(0.0, 255.0) as u8).collect();
    let g16: Vec<u16> = grey.data.iter().map(|v| (v * 257.0).round().clamp(0.0, 65535.0) as u16).collect();
    let luma8 = ImageBuffer::<Luma<u8>, _>::from_raw(w, h, g8.clone()).unwrap();
    let luma16 = ImageBuffer::<Luma<u16>, _>::from_raw(w, h, g16).unwrap();
    let rgb8 = ImageBuffer::<Rgb<u8>, _>::from_fn(w, h, |x, y| {
        let v = g8[(y * w + x) as usize];
        Rgb([v, v, v])
    });
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("ref.png");
    luma8.save(&reference).unwrap();
    let base = corners(&reference);
    let cases: Vec<(&str, DynamicImage, f64)> = vec![
        ("grey16.png", DynamicImage::ImageLuma16(luma16.clone()), 0.01),
        ("grey16.tif", DynamicImage::ImageLuma16(luma16), 0.01),
        ("rgb.png", DynamicImage::ImageRgb8(rgb8.clone()), 0.002),
        ("rgb.bmp", DynamicImage::ImageRgb8(rgb8.clone()), 0.002),
        ("grey.tiff", DynamicImage::ImageLuma8(luma8.clone()), 1e-9),
        ("rgb.gif", DynamicImage::ImageRgb8(rgb8.clone()), 0.01),
        ("grey.jpg", DynamicImage::ImageLuma8(luma8.clone()), 0.05),
        ("rgb.JPEG", DynamicImage::ImageRgb8(rgb8), 0.05),
    ];
    for (name, img, tol) in cases {
        let p = dir.path().join(name);
        img.save(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = corners(&p);
        let d = max_diff(&base, &c);
        assert!(d <= tol, "{name}: corners differ by {d:.4} px from the 8-bit PNG");
    }
}

#[test]
fn dark_and_low_contrast_boards_are_found() {
    for (dark, light, background, noise) in [(4.0, 22.0, 10.0, 1.0), (100.0, 125.0, 110.0, 2.0), (2.0, 9.0, 5.0, 0.5)] {
        let mut plan = SynthPlan::default_mono();
        if let ViewSpec::Generated { count, .. } = &mut plan.views {
            *count = 4;
        }
        plan.appearance.dark = dark;
        plan.appearance.light = light;
        plan.appearance.background = background;
        plan.noise = noise;
        let dir = tempfile::tempdir().unwrap();
        let summary = synth::render_set(&plan, dir.path()).unwrap();
        let truth = summary.truth;
        let report = rigcal::detect::detect_files(
            &[dir.path().to_path_buf()],
            "9x6".parse().unwrap(),
            &DetectOptions::default(),
            &|_| {},
        )
        .unwrap();
        let stats = rigcal::evaluate::compare_with_truth(&report, &truth, &dir.path().join(synth::TRUTH_FILE)).unwrap();
        assert_eq!(stats.images_matched, 4, "dark {dark} light {light}: found {}", stats.images_matched);
        assert!(stats.median < 0.1, "dark {dark} light {light}: median {:.3}", stats.median);
    }
}
