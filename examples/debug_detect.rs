//! Debug view of the detector: draws candidates (red), the largest grid (green, with row order) on the image.
//! `cargo run --release --example debug_detect -- image.png 9x6 out.png [level]`
use nalgebra::Vector2;
use rigcal::detect::{candidates::ResponseMap, filter, grid::GridFinder, DetectOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let img = rigcal::imageio::load_grey(std::path::Path::new(&a[1])).expect("image");
    let size: rigcal::board::BoardSize = a[2].parse().expect("board");
    let level: u32 = a.get(4).map(|s| s.parse().unwrap()).unwrap_or(0);
    let opts = DetectOptions::default();
    let work = if level == 1 { filter::downsample2(&img) } else { img.clone() };
    let smooth = filter::gaussian_blur(&work, opts.sigma);
    let map = ResponseMap::new(&smooth);
    let maxima = map.local_maxima(0.05);
    let k = (size.count() / 3).clamp(1, maxima.len()) - 1;
    let thr = (0.01 * maxima[k].2).max(0.05);
    let n_above = maxima.iter().filter(|m| m.2 >= thr).count();
    let cands: Vec<_> = maxima
        .iter()
        .take_while(|m| m.2 >= thr)
        .take(5 * size.count() + 200)
        .filter_map(|&(x, y, _)| map.candidate_at(Vector2::new(x as f64, y as f64), opts.ring_radius))
        .collect();
    eprintln!("maxima {} above threshold {} ({thr}), candidates {}", maxima.len(), n_above, cands.len());
    let n0 = cands.len();
    let mut f = GridFinder::new(cands, &map, opts.ring_radius, thr * 0.25);
    let mut best: Option<rigcal::detect::grid::Grid> = None;
    for s in 0..n0.min(60) {
        if let Some(g) = f.grow(s, size.cols.max(size.rows) as usize) {
            let (w, h) = g.dims();
            eprintln!("seed {s} at {:.1},{:.1}: grid {w}x{h}", f.cands[s].p.x, f.cands[s].p.y);
            if best.as_ref().is_none_or(|b| b.dims().0 * b.dims().1 < w * h) {
                best = Some(g);
            }
        }
    }
    if let Some(g) = &best {
        for r in &g.rows {
            eprintln!(
                "{}",
                r.iter()
                    .map(|&i| format!("({:.0},{:.0})", f.cands[i].p.x, f.cands[i].p.y))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
    let scale = (1 << level) as f64;
    let mut out = image::RgbImage::from_fn(img.width as u32, img.height as u32, |x, y| {
        let v = img.at(x as usize, y as usize) as u8;
        image::Rgb([v, v, v])
    });
    let mut dot = |p: Vector2<f64>, c: [u8; 3], r: i32| {
        let (x, y) =
            ((p.x * scale + (scale - 1.0) / 2.0).round() as i32, (p.y * scale + (scale - 1.0) / 2.0).round() as i32);
        for dy in -r..=r {
            for dx in -r..=r {
                let (xx, yy) = (x + dx, y + dy);
                if xx >= 0 && yy >= 0 && (xx as u32) < out.width() && (yy as u32) < out.height() {
                    out.put_pixel(xx as u32, yy as u32, image::Rgb(c));
                }
            }
        }
    };
    for c in &f.cands {
        dot(c.p, [255, 0, 0], 1);
    }
    if let Some(g) = &best {
        for (ri, r) in g.rows.iter().enumerate() {
            for &i in r {
                dot(f.cands[i].p, [0, (100 + 30 * ri).min(255) as u8, 0], 3);
            }
        }
    }
    out.save(&a[3]).expect("save");
}
