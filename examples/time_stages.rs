//! Times the detector's stages on one image: `cargo run --release --example time_stages -- image 24x17`
use nalgebra::Vector2;
use rigcal::detect::{candidates::ResponseMap, filter, DetectOptions};
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let img = rigcal::imageio::load_grey(std::path::Path::new(&a[1])).expect("image");
    let size: rigcal::board::BoardSize = a[2].parse().expect("board");
    let opts = DetectOptions::default();
    for _ in 0..3 {
        let t = Instant::now();
        let work = if img.width.min(img.height) >= opts.half_resolution_from {
            filter::downsample2(&img)
        } else {
            img.clone()
        };
        let t1 = t.elapsed().as_secs_f64() * 1e3;
        let smooth = filter::gaussian_blur(&work, opts.sigma);
        let t2 = t.elapsed().as_secs_f64() * 1e3;
        let map = ResponseMap::new(&smooth);
        let t3 = t.elapsed().as_secs_f64() * 1e3;
        let peak = map.resp.iter().copied().fold(0.0f32, f32::max);
        let maxima = map.local_maxima((0.005 * peak).max(0.05));
        let t4 = t.elapsed().as_secs_f64() * 1e3;
        let k = (size.count() / 3).clamp(1, maxima.len()) - 1;
        let thr = (0.01 * maxima[k].2).max(0.05);
        let cands: Vec<_> = maxima
            .iter()
            .take_while(|m| m.2 >= thr)
            .take(5 * size.count() + 200)
            .filter_map(|&(x, y, _)| map.candidate_at(Vector2::new(x as f64, y as f64), opts.ring_radius))
            .collect();
        let t5 = t.elapsed().as_secs_f64() * 1e3;
        let d = rigcal::detect::detect_board(&img, size, &opts);
        let t6 = t.elapsed().as_secs_f64() * 1e3 - t5;
        println!("copy/down {t1:.2} blur {:.2} resp {:.2} nms {:.2} ({} maxima) cands {:.2} ({}) | full detect {t6:.2} found {}", t2 - t1, t3 - t2, t4 - t3, maxima.len(), t5 - t4, cands.len(), d.found());
    }
}
