//! Times the detector's stages on one image, the best of `N` runs each (robust to a shared machine):
//! `cargo run --release --example time_stages -- image 24x17 [N] [--precise]`
use nalgebra::Vector2;
use rigcal::detect::{candidates::ResponseMap, filter, refine::CornerFitter, DetectOptions};
use std::time::Instant;

fn best<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::MAX;
    let mut out = None;
    for _ in 0..n {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        out = Some(v);
    }
    (best, out.expect("n > 0"))
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let img = rigcal::imageio::load_grey(std::path::Path::new(&a[1])).expect("image");
    let size: rigcal::board::BoardSize = a[2].parse().expect("board");
    let n: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(20);
    let opts = if a.iter().any(|s| s == "--precise") { DetectOptions::precise() } else { DetectOptions::default() };
    let half = img.width.min(img.height) >= opts.half_resolution_from;
    let (t_down, work) = best(n, || if half { filter::downsample2(&img) } else { img.clone() });
    let (t_blur, smooth) = best(n, || filter::gaussian_blur(&work, opts.sigma));
    let (t_resp, map) = best(n, || ResponseMap::new(&smooth));
    let peak = map.resp.iter().copied().fold(0.0f32, f32::max);
    let above = map.resp.iter().filter(|&&v| v >= (0.005 * peak).max(0.05)).count();
    println!("pixels above the floor: {above} of {}", map.resp.len());
    let (t_nms, maxima) = best(n, || map.local_maxima((0.005 * peak).max(0.05)));
    let k = (size.count() / 3).clamp(1, maxima.len()) - 1;
    let thr = (0.01 * maxima[k].2).max(0.05);
    let (t_cands, cands) = best(n, || {
        maxima
            .iter()
            .take_while(|m| m.2 >= thr)
            .take(5 * size.count() + 200)
            .filter_map(|&(x, y, _)| map.candidate_at(Vector2::new(x as f64, y as f64), opts.ring_radius))
            .count()
    });
    let (t_all, d) = best(n, || rigcal::detect::detect_board(&img, size, &opts));
    // The refinement alone, from the found corners moved by (0.4, -0.3) px, with the detector's window radii.
    let (w, h) = (size.cols as usize, size.rows as usize);
    let (t_refine, refined) = best(n, || {
        if !d.found() {
            return 0;
        }
        let g = |r: usize, c: usize| d.corners[r * w + c];
        let mut f = CornerFitter::with_prefilter(opts.refine_prefilter);
        let mut ok = 0;
        for r in 0..h {
            for c in 0..w {
                let rd = (g(r, (c + 1).min(w - 1)) - g(r, c.saturating_sub(1))).normalize();
                let cd = (g((r + 1).min(h - 1), c) - g(r.saturating_sub(1), c)).normalize();
                let near = (g(r, (c + 1).min(w - 1)) - g(r, c)).norm().max((g((r + 1).min(h - 1), c) - g(r, c)).norm());
                let radius = (0.5 * near).clamp(2.5, opts.refine_radius);
                ok += f.fit(&img, g(r, c) + Vector2::new(0.4, -0.3), [rd, cd], radius).is_some() as usize;
            }
        }
        ok
    });
    println!(
        "best of {n} (ms): down {t_down:.3} blur {t_blur:.3} resp {t_resp:.3} nms {t_nms:.3} ({} maxima) cands {t_cands:.3} ({cands}) \
         | detect_board {t_all:.3} (found {}) | refine alone {t_refine:.3} ({refined} corners)",
        maxima.len(),
        d.found()
    );
}
