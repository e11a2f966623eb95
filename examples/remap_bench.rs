//! Times the undistortion / rectification map build and the bilinear remap at 640x480 and 1920x1080, for
//! `bench/remap_vs_opencv.py` (which times OpenCV's initUndistortRectifyMap + remap on the same camera in the
//! same run). Prints one JSON object per size: the camera, the rotation and new camera matrix, median times and
//! map samples on a grid (to check that both tools build the same map).
//!
//! Usage: `cargo run --release --example remap_bench -- [REPEATS]`.

use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rectify::{remap, remap_into, UndistortMap};

/// Image sizes timed.
const SIZES: [(u32, u32); 2] = [(640, 480), (1920, 1080)];
/// Focal length as a fraction of the width.
const FOCAL_PER_WIDTH: f64 = 0.84;
/// New focal length relative to the source's.
const NEW_FOCAL_SCALE: f64 = 0.9;
/// Rotation of the new camera (axis-angle, radians), like a rectification's.
const ROTATION: [f64; 3] = [0.01, -0.02, 0.005];
/// Sample grid of the map check, columns x rows.
const SAMPLES: (usize, usize) = (16, 12);

fn median(v: Vec<f64>) -> f64 {
    rigcal::stats::median(&v).unwrap_or(f64::NAN)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(20), |s| s.parse())?;
    // Allocator steady state, as in a long-running process (and in the Python process that times OpenCV): glibc
    // serves blocks above its mmap threshold with fresh pages from the kernel, and page faults then dominate the
    // small sizes (they serialise over threads); freeing one large block raises the threshold (to that size, up to 32 MB),
    // after which image-sized blocks come back from the heap.
    drop(std::hint::black_box(vec![1u8; 24 << 20]));
    for (w, h) in SIZES {
        let f = FOCAL_PER_WIDTH * w as f64;
        let (cx, cy) = (0.5 * (w as f64 - 1.0) + 3.2, 0.5 * (h as f64 - 1.0) - 2.1);
        let params = vec![f, f * 1.001, cx, cy, -0.28, 0.09, 0.0008, -0.0005, 0.01];
        let cam = Camera::new(ModelKind::PinholeRadtan5, params.clone(), w, h)?;
        let rot = Rotation3::from_scaled_axis(Vector3::from(ROTATION)).into_inner();
        let nf = NEW_FOCAL_SCALE * f;
        let k = Matrix3::new(nf, 0.0, 0.5 * (w as f64 - 1.0), 0.0, nf, 0.5 * (h as f64 - 1.0), 0.0, 0.0, 1.0);
        let mut build = Vec::new();
        let mut map = UndistortMap::new(&cam, &k, &rot, w, h)?;
        for _ in 0..repeats {
            let t = Instant::now();
            map = UndistortMap::new(&cam, &k, &rot, w, h)?;
            build.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mut img = GreyImage::new(w as usize, h as usize, 0.0);
        for (i, v) in img.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 251) as f32;
        }
        let mut rm = Vec::new();
        let mut checksum = 0.0f64;
        for _ in 0..repeats {
            let t = Instant::now();
            let out = remap(&img, &map, 0.0);
            rm.push(t.elapsed().as_secs_f64() * 1e3);
            checksum = out.data.iter().map(|&v| v as f64).sum();
        }
        // Into a reused output buffer (no allocation, no page faults), as a video pipeline would.
        let mut reused = remap(&img, &map, 0.0);
        let mut rm_into = Vec::new();
        for _ in 0..repeats {
            let t = Instant::now();
            remap_into(&img, &map, 0.0, &mut reused);
            rm_into.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mut samples = Vec::new();
        for j in 0..SAMPLES.1 {
            for i in 0..SAMPLES.0 {
                let u = i * (w as usize - 1) / (SAMPLES.0 - 1);
                let v = j * (h as usize - 1) / (SAMPLES.1 - 1);
                let idx = v * w as usize + u;
                samples.push([u as f64, v as f64, map.map_x[idx] as f64, map.map_y[idx] as f64]);
            }
        }
        let json = serde_json::json!({
            "width": w, "height": h, "params": params,
            "R": (0..3).map(|r| (0..3).map(|c| rot[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "K": (0..3).map(|r| (0..3).map(|c| k[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "repeats": repeats, "threads": rayon::current_num_threads(),
            "map_ms": median(build), "remap_ms": median(rm), "remap_into_ms": median(rm_into), "remap_checksum": checksum, "samples": samples,
        });
        println!("{json}");
    }
    Ok(())
}
