//! Render timings of the synthetic renderer (formerly the ignored `timing` test of `tests/synth.rs`, which
//! asserted nothing: speed is measured here, not in tests). Per image size: seconds per view of `render_view`
//! with 4 subsamples on 1 and 2 threads, and one view through `render_set` (blur, noise, PNG).
//!
//! Usage: `cargo run --release --example render_bench`.

use std::time::Instant;

use rigcal::camera::{Camera, ModelKind};
use rigcal::synth::{generate_poses, render_set, render_view, Appearance, SynthPlan, ViewSpec};

fn main() -> rigcal::Result<()> {
    let plan = SynthPlan::default_mono();
    let board = plan.board;
    let look = Appearance::default();
    for (w, h, f) in [(640u32, 480u32, 520.0), (1920, 1200, 1500.0)] {
        let cam = Camera::new(
            ModelKind::PinholeRadtan5,
            vec![f, f, w as f64 / 2.0 - 1.4, h as f64 / 2.0 + 1.3, -0.28, 0.09, 0.0008, -0.0005, 0.0],
            w,
            h,
        )?;
        let poses = generate_poses(&cam, &board, 4, 50.0, 1)?;
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| rigcal::Error::InvalidArgument(format!("thread pool: {e}")))?;
            let t = Instant::now();
            pool.install(|| {
                for p in &poses {
                    std::hint::black_box(render_view(&cam, p, &board, &look, 4));
                }
            });
            let per = t.elapsed().as_secs_f64() / poses.len() as f64;
            println!("{w}x{h} subsamples 4, {threads} thread(s): {per:.3} s per view");
        }
        let t = Instant::now();
        let mut p = plan.clone();
        p.cameras[0].camera = cam.clone();
        p.views = ViewSpec::Explicit(poses[..1].to_vec());
        let dir = std::env::temp_dir().join(format!("rigcal-render-bench-{}", std::process::id()));
        render_set(&p, &dir)?;
        println!("{w}x{h} one view through render_set (blur, noise, PNG): {:.3} s", t.elapsed().as_secs_f64());
        std::fs::remove_dir_all(&dir).ok();
    }
    Ok(())
}
