//! Times the bilinear remap of 8-bit and `f32` images through one dense map, with one thread and with every
//! thread, for `bench/remap_u8_vs_opencv.py` (which times OpenCV's `cv2.remap` on `uint8` and `float32` images with
//! `float32` maps on the same camera in the same run). The map is `examples/remap_bench.rs`'s: pinhole-radtan5, a
//! small rotation and a new camera matrix.
//!
//! Usage: `cargo run --release --example remap_u8_bench -- WxH REPEATS OUT.u8`. Prints one JSON object (the
//! camera, the rotation and new camera matrix, median times) and writes the `u8` remap's output to `OUT.u8` (raw
//! bytes, row-major) so that the script can compare it with OpenCV's.

use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::{GreyImage, GreyImage8};
use rigcal::rectify::{remap, remap_into, remap_u8, remap_u8_into, UndistortMap};

/// As `examples/remap_bench.rs`.
const FOCAL_PER_WIDTH: f64 = 0.84;
const NEW_FOCAL_SCALE: f64 = 0.9;
const ROTATION: [f64; 3] = [0.01, -0.02, 0.005];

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
    if a.len() < 4 {
        return Err("usage: remap_u8_bench WxH REPEATS OUT.u8".into());
    }
    let (w, h) = a[1].split_once('x').ok_or("size WxH")?;
    let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
    let repeats: usize = a[2].parse()?;
    // Allocator steady state, as in remap_bench (see there).
    drop(std::hint::black_box(vec![1u8; 24 << 20]));
    let f = FOCAL_PER_WIDTH * w as f64;
    let (cx, cy) = (0.5 * (w as f64 - 1.0) + 3.2, 0.5 * (h as f64 - 1.0) - 2.1);
    let params = vec![f, f * 1.001, cx, cy, -0.28, 0.09, 0.0008, -0.0005, 0.01];
    let cam = Camera::new(ModelKind::PinholeRadtan5, params.clone(), w, h)?;
    let rot = Rotation3::from_scaled_axis(Vector3::from(ROTATION)).into_inner();
    let nf = NEW_FOCAL_SCALE * f;
    let k = Matrix3::new(nf, 0.0, 0.5 * (w as f64 - 1.0), 0.0, nf, 0.5 * (h as f64 - 1.0), 0.0, 0.0, 1.0);
    let map = UndistortMap::new(&cam, &k, &rot, w, h)?;
    let (wu, hu) = (w as usize, h as usize);
    let img8 = GreyImage8 { width: wu, height: hu, data: (0..wu * hu).map(|i| ((i * 7919) % 251) as u8).collect() };
    let img32: GreyImage = img8.to_f32();
    let mut times = serde_json::Map::new();
    let all = rayon::current_num_threads();
    for threads in [1, all] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        pool.install(|| {
            let mut out8 = remap_u8(&img8, &map, 0);
            let mut out32 = remap(&img32, &map, 0.0);
            let t = |name: &str| format!("{name}_{}t_ms", if threads == 1 { "1".to_string() } else { "all".into() });
            times.insert(
                t("u8_new"),
                median_ms(repeats, || drop(std::hint::black_box(remap_u8(&img8, &map, 0)))).into(),
            );
            times.insert(t("u8_into"), median_ms(repeats, || remap_u8_into(&img8, &map, 0, &mut out8)).into());
            times.insert(
                t("f32_new"),
                median_ms(repeats, || drop(std::hint::black_box(remap(&img32, &map, 0.0)))).into(),
            );
            times.insert(t("f32_into"), median_ms(repeats, || remap_into(&img32, &map, 0.0, &mut out32)).into());
        });
    }
    let out8 = remap_u8(&img8, &map, 0);
    std::fs::write(&a[3], &out8.data)?;
    let json = serde_json::json!({
        "width": w, "height": h, "params": params,
        "R": (0..3).map(|r| (0..3).map(|c| rot[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "K": (0..3).map(|r| (0..3).map(|c| k[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "repeats": repeats, "threads": all, "times": times,
    });
    println!("{json}");
    Ok(())
}
