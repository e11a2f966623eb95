//! Times seed 000's tiled maps against the dense maps for one view, for `bench/tiles_vs_opencv.py` (which times
//! OpenCV's `fisheye.initUndistortRectifyMap` + `remap` on the same camera and view in the same run).
//!
//! Usage: `cargo run --release --example tiles_bench -- CALIB.yaml CAMERA FOV_DEG WxH MAX_ERROR_PX [REPEATS]`
//! (a Kannala-Brandt camera for the comparison with OpenCV). Prints one JSON object: the camera, the view's `K`
//! and `R`, the tiles' grid, order, errors and memory, and median times (one thread and every thread) of the exact
//! dense build, the fast dense build (the models' `f32` row paths), the tiled build, and remap of an 8-bit-valued
//! image through the dense and the tiled map, as `f32` and as `u8`.

use std::time::Instant;

use rigcal::calibfile::CalibrationFile;
use rigcal::imageio::{GreyImage, GreyImage8};
use rigcal::rectify::{
    remap_into, remap_tiled_into, remap_tiled_u8_into, remap_u8_into, Projection, TileFit, TiledMap, UndistortMap, View,
};

fn median_ms(repeats: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 6 {
        return Err("usage: tiles_bench CALIB CAMERA FOV_DEG WxH MAX_ERROR_PX [REPEATS]".into());
    }
    let file = CalibrationFile::load(std::path::Path::new(&a[1]))?;
    let cam = file.camera(&a[2])?;
    let fov: f64 = a[3].parse()?;
    let (w, h) = a[4].split_once('x').ok_or("size WxH")?;
    let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
    let bound: f64 = a[5].parse()?;
    let repeats: usize = a.get(6).map_or(Ok(11), |s| s.parse())?;
    drop(std::hint::black_box(vec![1u8; 24 << 20]));
    let view = View::new(Projection::Perspective, fov, w, h, 0.0, 0.0, 0.0)?;
    let src = GreyImage {
        width: cam.width as usize,
        height: cam.height as usize,
        data: (0..(cam.width * cam.height) as usize).map(|i| ((i * 7919) % 251) as f32).collect(),
    };
    let mut rows = Vec::new();
    for threads in [1usize, 0] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let r = pool.install(|| -> Result<serde_json::Value, Box<dyn std::error::Error + Send + Sync>> {
            let exact_ms = median_ms(repeats.min(5), || drop(UndistortMap::exact(&cam, &view)));
            let fast_ms = median_ms(repeats, || drop(UndistortMap::for_rays(&cam, &view)));
            let (mut tiled, _, select_ms) = TiledMap::build_auto(&cam, &view, TileFit::LeastSquares, bound)?;
            let (order, tile) = (tiled.order, tiled.tile);
            let build_ms =
                median_ms(repeats, || drop(TiledMap::build(&cam, &view, order, tile, TileFit::LeastSquares, bound / 2.0)));
            let minimax_ms = median_ms(repeats.min(3), || drop(TiledMap::build(&cam, &view, order, tile, TileFit::Minimax, bound / 2.0)));
            let exact = UndistortMap::exact(&cam, &view)?;
            let fast = UndistortMap::for_rays(&cam, &view)?;
            let errors = tiled.verify(&exact, bound)?;
            let (mm, _) = TiledMap::build(&cam, &view, order, tile, TileFit::Minimax, bound / 2.0)?;
            let mm_errors = mm.errors(&exact)?;
            let mut out = GreyImage { width: 0, height: 0, data: Vec::new() };
            remap_into(&src, &fast, 0.0, &mut out);
            let remap_dense_ms = median_ms(repeats, || remap_into(&src, &fast, 0.0, &mut out));
            remap_tiled_into(&src, &tiled, 0.0, &mut out);
            let remap_tiled_ms = median_ms(repeats, || remap_tiled_into(&src, &tiled, 0.0, &mut out));
            let eval_ms = median_ms(repeats, || drop(std::hint::black_box(tiled.to_dense())));
            let (mut ex, mut ey) = (vec![0f32; w as usize], vec![0f32; w as usize]);
            let eval_rows_ms = median_ms(repeats, || {
                for row in 0..h as usize {
                    tiled.eval_row(row, &mut ex, &mut ey);
                    std::hint::black_box((&ex, &ey));
                }
            });
            let src8 = GreyImage8 { width: src.width, height: src.height, data: src.data.iter().map(|&v| v as u8).collect() };
            let mut out8 = GreyImage8::new(0, 0, 0);
            remap_u8_into(&src8, &fast, 0, &mut out8);
            let remap_dense_u8_ms = median_ms(repeats, || remap_u8_into(&src8, &fast, 0, &mut out8));
            remap_tiled_u8_into(&src8, &tiled, 0, &mut out8);
            let remap_tiled_u8_ms = median_ms(repeats, || remap_tiled_u8_into(&src8, &tiled, 0, &mut out8));
            Ok(serde_json::json!({
                "remap_dense_u8_ms": remap_dense_u8_ms, "remap_tiled_u8_ms": remap_tiled_u8_ms,
                "tiled_eval_ms": eval_ms, "tiled_eval_rows_1thread_ms": eval_rows_ms,
                "threads": rayon::current_num_threads(),
                "exact_dense_build_ms": exact_ms, "fast_dense_build_ms": fast_ms,
                "tiled_build_ms": build_ms, "tiled_select_ms": select_ms, "minimax_build_ms": minimax_ms,
                "remap_dense_ms": remap_dense_ms, "remap_tiled_ms": remap_tiled_ms,
                "grid": tiled.grid, "order": tiled.order, "tile": tiled.tile, "fallback_tiles": tiled.fallback_tiles(),
                "max_error_px": errors.max_px, "rms_error_px": errors.rms_px,
                "minimax_max_error_px": mm_errors.max_px, "minimax_rms_error_px": mm_errors.rms_px,
                "memory_bytes": tiled.memory_bytes(), "dense_memory_bytes": exact.memory_bytes(),
            }))
        })
        .map_err(|e| e.to_string())?;
        rows.push(r);
    }
    let k = view.k().ok_or("perspective view")?;
    let r = view.rect_from_cam();
    let json = serde_json::json!({
        "model": cam.model.name(), "params": cam.params, "width": cam.width, "height": cam.height,
        "view": {"width": w, "height": h, "K": (0..3).map(|i| (0..3).map(|j| k[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
                 "R": (0..3).map(|i| (0..3).map(|j| r[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "runs": rows,
    });
    println!("{json}");
    Ok(())
}
