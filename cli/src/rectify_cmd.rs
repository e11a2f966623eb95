//! `rigcal rectify`: stereo-rectified images of a pair of a rig file's cameras.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::pipeline::rectify::{self, RectifyPlan};

/// Rectify images of a stereo pair: `rigcal rectify rig.yaml cam0=left/ cam1=right/ -o out`.
///
/// Each input is PREFIX=PATH, PATH an image file or a folder of images; PREFIX is `cam0` or `cam1` (the pair's
/// first or second camera) or the camera's name in the file. Writes OUT/NAME/STEM.png (8-bit grey, atomically)
/// for each image, NAME the camera's name. The rectification is the file's (the first pair, or --pair), or is
/// computed from the cameras' cam_from_rig when the file has none or --alpha is given. Exit status 0 on success,
/// 2 on an error.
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
    /// Recompute the rectification with this field of view in [0, 1] (0: only valid pixels, 1: every source pixel).
    #[arg(long)]
    alpha: Option<f64>,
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
    let plan = RectifyPlan {
        calibration: args.calibration.clone(),
        inputs,
        pair,
        alpha: args.alpha,
        border: args.border,
        out: args.out.clone(),
    };
    let outcome = rectify::run(&plan)?;
    for c in &outcome.cameras {
        out!("{}: {} image(s) rectified to {} (map built in {:.1} ms)", c.name, c.images, c.dir.display(), c.map_ms);
    }
    let rect = &outcome.pair.rectification;
    out!(
        "rectified {} image(s), {}x{}, f {:.2} px, valid regions {:?} {:?}",
        outcome.written,
        rect.width,
        rect.height,
        rect.p1[(0, 0)],
        rect.valid1,
        rect.valid2
    );
    Ok(ExitCode::SUCCESS)
}
