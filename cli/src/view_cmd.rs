//! `rigcal view`: a virtual view through a calibrated camera, seed 000's tiled map of it, and images seen
//! through it.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::pipeline::view::{self, ViewPlan, DEFAULT_MAX_ERROR_PX};
use rigcal::rectify::{Projection, TileFit};

use crate::args::{parse_size, start_threads};

/// A virtual view through a camera: `rigcal view camera.yaml --camera cam0 --projection perspective --fov 120
/// --size 1920x1080 --report view.json`.
///
/// The view is a perspective (pinhole), cylindrical or equirectangular camera of the given horizontal field of
/// view and size, turned by --yaw (right), --pitch (up) and --roll (clockwise), degrees. Its map (the source pixel
/// of every output pixel) is built as seed 000's tiles: a low-order polynomial per tile, order and tile size
/// chosen to meet --max-error at every output pixel (measured against the exact model), and as the dense map in
/// the same run. The report gives both (view.json: output, tiles, dense). --map-out writes the map as a float32
/// NumPy array (height, width, 2) of source pixels (u, v), NaN where the ray is not imaged. Images given after the
/// flags are seen through the view into --out-dir (8-bit grey PNG). Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// The calibration file.
    calibration: PathBuf,
    /// The camera's name in the file (default: the file's only camera).
    #[arg(long)]
    camera: Option<String>,
    /// perspective, cylindrical or equirectangular.
    #[arg(long, default_value = "perspective")]
    projection: String,
    /// Horizontal field of view, degrees.
    #[arg(long)]
    fov: f64,
    /// Output size, WIDTHxHEIGHT pixels.
    #[arg(long)]
    size: String,
    /// Turn the view right by this angle, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    yaw: f64,
    /// Turn the view up by this angle, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pitch: f64,
    /// Turn the view clockwise by this angle, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    roll: f64,
    /// Largest error of the tiled map at any output pixel, pixels.
    #[arg(long, default_value_t = DEFAULT_MAX_ERROR_PX)]
    max_error: f64,
    /// The tiles' fit: least-squares (fast) or minimax (clarabel; slower to build).
    #[arg(long, default_value = "least-squares")]
    fit: String,
    /// Use and write the dense map instead of the tiles.
    #[arg(long)]
    dense: bool,
    /// The report (view.json).
    #[arg(long)]
    report: PathBuf,
    /// Write the map as a float32 .npy array (height, width, 2).
    #[arg(long)]
    map_out: Option<PathBuf>,
    /// Images (files or folders) to see through the view.
    images: Vec<PathBuf>,
    /// Folder for the viewed images (needed with images).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Grey level of output pixels that see no source pixel (0..255).
    #[arg(long, default_value_t = 0.0)]
    border: f32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// `rigcal view`.
pub fn run(args: Args) -> Result<ExitCode> {
    start_threads(args.threads)?;
    let (width, height) = parse_size(&args.size, 1)?;
    let fit = match args.fit.as_str() {
        "least-squares" => TileFit::LeastSquares,
        "minimax" => TileFit::Minimax,
        other => bail!("--fit '{other}': expected least-squares or minimax"),
    };
    if !(args.max_error.is_finite() && args.max_error > 0.0) {
        bail!("--max-error {}: must be a positive number of pixels", args.max_error);
    }
    if !args.images.is_empty() && args.out_dir.is_none() {
        bail!("images to view need --out-dir");
    }
    let plan = ViewPlan {
        calibration: args.calibration,
        camera: args.camera,
        projection: Projection::from_name(&args.projection)?,
        fov_deg: args.fov,
        width,
        height,
        yaw_deg: args.yaw,
        pitch_deg: args.pitch,
        roll_deg: args.roll,
        max_error_px: args.max_error,
        fit,
        dense: args.dense,
        map_out: args.map_out,
        images: args.images,
        out_dir: args.out_dir,
        border: args.border,
    };
    let report = view::run(&plan)?;
    report.write(&args.report)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let t = &report.tiles;
    out!(
        "{} view {}x{} of {} deg through {} ({}): tiles {}x{} of {} px, order {}, max error {:.4} px (rms {:.4}), \
         {} bytes ({:.2} % of the dense map), built in {:.2} ms (dense {:.2} ms, exact dense {:.2} ms)",
        report.output.projection,
        report.output.width,
        report.output.height,
        report.output.fov_deg,
        report.camera,
        report.model,
        t.grid[0],
        t.grid[1],
        t.tile_px,
        t.order,
        t.max_error_px,
        t.rms_error_px,
        t.memory_bytes,
        100.0 * t.memory_bytes as f64 / report.dense.memory_bytes as f64,
        t.build_ms,
        report.dense.build_ms,
        report.dense.exact_build_ms
    );
    if !report.images.is_empty() {
        out!("{} image(s) written through the {} map", report.images.len(), report.map);
    }
    Ok(ExitCode::SUCCESS)
}
