//! What `rigcal rectify` does per 8-bit image, timed both ways: read an 8-bit grey PNG, remap, write an 8-bit PNG,
//! through the `f32` path (`load_grey`, `remap_into`, `save_grey_png`) and the `u8` path (`load_grey_any`,
//! `remap_u8_into`, `save_grey8_png`), on the map of `examples/remap_bench.rs` at 1920x1080 and a smooth synthetic
//! image (which compresses like a photograph more than noise does). Prints per round the medians of each stage and
//! whether the two paths wrote the same bytes.
//!
//! Usage: `RAYON_NUM_THREADS=1 cargo run --release --example rectify_io_bench -- [ROUNDS] [REPEATS]`.

use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::{load_grey, load_grey_any, save_grey8_png, save_grey_png, AnyGrey, GreyImage, GreyImage8};
use rigcal::rectify::{remap_into, remap_u8_into, UndistortMap};

fn median(v: &[f64]) -> f64 {
    rigcal::stats::median(v).unwrap_or(f64::NAN)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let rounds: usize = a.get(1).map_or(Ok(3), |s| s.parse())?;
    let repeats: usize = a.get(2).map_or(Ok(10), |s| s.parse())?;
    let (w, h) = (1920u32, 1080u32);
    let f = 0.84 * w as f64;
    let params = vec![f, f * 1.001, 962.7, 537.4, -0.28, 0.09, 0.0008, -0.0005, 0.01];
    let cam = Camera::new(ModelKind::PinholeRadtan5, params, w, h)?;
    let rot = Rotation3::from_scaled_axis(Vector3::new(0.01, -0.02, 0.005)).into_inner();
    let k = Matrix3::new(0.9 * f, 0.0, 959.5, 0.0, 0.9 * f, 539.5, 0.0, 0.0, 1.0);
    let map = UndistortMap::new(&cam, &k, &rot, w, h)?;
    let (wu, hu) = (w as usize, h as usize);
    let data = (0..wu * hu).map(|i| (((i % wu / 7 + i / wu / 5) % 64) * 3 + (i % wu * (i / wu)) % 7) as u8).collect();
    let dir = tempfile_dir()?;
    let src = dir.join("source.png");
    save_grey8_png(&src, &GreyImage8 { width: wu, height: hu, data })?;
    let (mut out32, mut out8) = (GreyImage::new(0, 0, 0.0), GreyImage8::new(0, 0, 0));
    for round in 0..rounds {
        let mut t = [(); 8].map(|_| Vec::new()); // f32: all, load, remap, save; u8: the same
        for _ in 0..repeats {
            let s = Instant::now();
            let img = load_grey(&src)?;
            t[1].push(ms(s));
            let r = Instant::now();
            remap_into(&img, &map, 0.0, &mut out32);
            t[2].push(ms(r));
            let w = Instant::now();
            save_grey_png(&dir.join("f32.png"), &out32)?;
            t[3].push(ms(w));
            t[0].push(ms(s));
            let s = Instant::now();
            let AnyGrey::U8(img) = load_grey_any(&src)? else { return Err("not read as 8-bit".into()) };
            t[5].push(ms(s));
            let r = Instant::now();
            remap_u8_into(&img, &map, 0, &mut out8);
            t[6].push(ms(r));
            let w = Instant::now();
            save_grey8_png(&dir.join("u8.png"), &out8)?;
            t[7].push(ms(w));
            t[4].push(ms(s));
        }
        let same = std::fs::read(dir.join("f32.png"))? == std::fs::read(dir.join("u8.png"))?;
        let m: Vec<f64> = t.iter().map(|v| median(v)).collect();
        println!(
            "round {round}: f32 path {:.2} ms (read {:.2}, remap {:.2}, write {:.2}); u8 path {:.2} ms (read {:.2}, \
             remap {:.2}, write {:.2}); same PNG bytes: {same}",
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]
        );
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

/// A fresh folder under the system's temporary folder.
fn tempfile_dir() -> std::io::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("rigcal-rectify-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
