//! `rigcal rectify`: stereo-rectified images of a pair of a rig file's cameras.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::pipeline::rectify::{self, RectifyPlan};
use rigcal::rectify::{Field, StereoProjection};

/// Rectify images of a stereo pair: `rigcal rectify rig.yaml cam0=left/ cam1=right/ -o out`.
///
/// Each input is PREFIX=PATH, PATH an image file or a folder of images; PREFIX is `cam0` or `cam1` (the pair's
/// first or second camera) or the camera's name in the file. Writes OUT/NAME/STEM.png (8-bit grey, atomically)
/// for each image, NAME the camera's name (8-bit grey inputs are remapped as 8-bit, others as float). The
/// rectification is the file's (the first pair, or --pair), or is computed from the cameras' cam_from_rig when
/// the file has none or --projection, --alpha, --fov or --size is given. Fisheye pairs: --projection
/// equirectangular keeps epipolar lines on rows over the whole field of view; a perspective rectification whose
/// image borders do not unproject in front (where alpha does not apply) takes --fov, default 120 degrees. Exit
/// status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// The rig calibration file (from `rigcal rig` or `rigcal stereo`).
    calibration: PathBuf,
    /// The images: cam0=FILE_OR_FOLDER, cam1=FILE_OR_FOLDER (or NAME=... with a camera name of the file).
    #[arg(required = true)]
    inputs: Vec<String>,
    /// Output folder (created if missing); images go to OUT/CAMERA_NAME/.
    #[arg(short, long)]
    out: PathBuf,
    /// The pair, CAM0,CAM1 by camera names (default: the file's first rectified pair, else its first two cameras).
    #[arg(long)]
    pair: Option<String>,
    /// Recompute the rectification with this projection: perspective (a pinhole) or equirectangular
    /// (longitude-latitude about the baseline: rows are epipolar lines over the whole sphere; columns are the angle
    /// out of the plane perpendicular to the baseline). Default: the file's, else perspective.
    #[arg(long, value_parser = ["perspective", "equirectangular"])]
    projection: Option<String>,
    /// Recompute a perspective rectification with this alpha in [0, 1] (0: only valid pixels, 1: every source
    /// pixel; needs each image border to unproject in front of the rectified cameras, which fisheyes do not).
    /// Default: alpha 0 where it applies, else a field of view of 120 degrees.
    #[arg(long, conflicts_with = "fov")]
    alpha: Option<f64>,
    /// Recompute the rectification with this horizontal field of view across the output's width, degrees,
    /// centred (perspective: below 180; equirectangular: at most 180 for a horizontal pair, 360 for a vertical
    /// one). Default for equirectangular: the field that covers every pixel of both images in front of the pair.
    #[arg(long)]
    fov: Option<f64>,
    /// Recompute the rectification with this output size WIDTHxHEIGHT (default: camera 0's image size).
    #[arg(long)]
    size: Option<String>,
    /// Grey level of output pixels that see no source pixel (0..255).
    #[arg(long, default_value_t = 0.0)]
    border: f32,
}

/// `rigcal rectify`.
pub fn run(args: Args) -> Result<ExitCode> {
    let pair = match &args.pair {
        Some(p) => {
            let Some((a, b)) = p.split_once(',') else { bail!("--pair '{p}': expected CAM0,CAM1 (camera names)") };
            Some([a.trim().to_string(), b.trim().to_string()])
        }
        None => None,
    };
    let mut inputs = Vec::new();
    for item in &args.inputs {
        let Some((prefix, path)) = item.split_once('=') else {
            bail!("'{item}': expected cam0=PATH or cam1=PATH (or NAME=PATH with a camera name of the pair)");
        };
        inputs.push((prefix.to_string(), PathBuf::from(path)));
    }
    let projection = args.projection.as_deref().map(StereoProjection::from_name).transpose()?;
    let size = args.size.as_deref().map(|s| crate::args::parse_size(s, 1)).transpose()?;
    let plan = RectifyPlan {
        calibration: args.calibration.clone(),
        inputs,
        pair,
        alpha: args.alpha,
        fov_deg: args.fov,
        projection,
        size,
        border: args.border,
        out: args.out.clone(),
    };
    let outcome = rectify::run(&plan)?;
    for c in &outcome.cameras {
        out!(
            "{}: {} image(s) rectified to {} (map built in {:.1} ms, remap {:.1} ms in all, {} as 8-bit)",
            c.name,
            c.images,
            c.dir.display(),
            c.map_ms,
            c.remap_ms,
            c.images_u8
        );
    }
    let rect = &outcome.pair.rectification;
    let field = match rect.field {
        Field::Alpha(a) => format!("alpha {a}"),
        Field::FovRad(f) => format!("field of view {:.2} deg", f.to_degrees()),
    };
    if let Some(n) = &outcome.pair.notice {
        out!("note: {n}");
    }
    let unit = match rect.projection {
        StereoProjection::Perspective => "px",
        StereoProjection::Equirectangular => "px per radian",
    };
    out!(
        "rectified {} image(s), {}x{}, {}, {field}, f {:.2} {unit}, valid regions {:?} {:?}",
        outcome.written,
        rect.width,
        rect.height,
        rect.projection.name(),
        rect.p1[(0, 0)],
        rect.valid1,
        rect.valid2
    );
    Ok(ExitCode::SUCCESS)
}
