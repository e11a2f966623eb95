//! `rigcal rectify`: stereo-rectified images of a pair of a rig file's cameras.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::Parser;
use rigcal::calibfile;
use rigcal::camera::Camera;
use rigcal::imageio::{collect_image_files, load_grey, save_grey_png, GreyImage};
use rigcal::rectify::{remap_into, stereo_rectify, StereoRectification};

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

/// `println!` that ignores a closed stdout.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// The pair's camera names, cameras and rectification.
fn pair(file: &calibfile::CalibrationFile, args: &Args) -> Result<([String; 2], [Camera; 2], StereoRectification)> {
    let names: [String; 2] = match &args.pair {
        Some(p) => {
            let Some((a, b)) = p.split_once(',') else { bail!("--pair '{p}': expected CAM0,CAM1 (camera names)") };
            [a.trim().to_string(), b.trim().to_string()]
        }
        None => match (file.rectification.first(), file.cameras.get(1)) {
            (Some(r), _) => [r.cam0.clone(), r.cam1.clone()],
            (None, Some(c1)) => [file.cameras[0].name.clone(), c1.name.clone()],
            (None, None) => bail!("{}: one camera only; rectification needs a pair", args.calibration.display()),
        },
    };
    let cams = [file.camera(&names[0])?, file.camera(&names[1])?];
    let stored = file.rectification.iter().find(|r| r.cam0 == names[0] && r.cam1 == names[1]);
    let rect = match (stored, args.alpha) {
        (Some(r), None) => r.rectification(),
        (_, alpha) => {
            let pose = |n: &str| {
                file.cameras
                    .iter()
                    .find(|c| c.name == n)
                    .and_then(|c| c.cam_from_rig.as_ref())
                    .map(|r| r.to_isometry())
                    .with_context(|| format!("camera {n} has no cam_from_rig in {}", args.calibration.display()))
            };
            let cam1_from_cam0 = pose(&names[1])? * pose(&names[0])?.inverse();
            stereo_rectify(&cams[0], &cams[1], &cam1_from_cam0, alpha.unwrap_or(0.0), None)?
        }
    };
    Ok((names, cams, rect))
}

/// `rigcal rectify`.
pub fn run(args: Args) -> Result<ExitCode> {
    let file = calibfile::load(&args.calibration)?;
    let (names, cams, rect) = pair(&file, &args)?;
    let mut jobs: [Vec<PathBuf>; 2] = [Vec::new(), Vec::new()];
    for item in &args.inputs {
        let Some((prefix, path)) = item.split_once('=') else {
            bail!("'{item}': expected cam0=PATH or cam1=PATH (or NAME=PATH with a camera name of the pair)");
        };
        let index = match prefix {
            "cam0" if names[1] != "cam0" => 0,
            "cam1" if names[0] != "cam1" => 1,
            p if p == names[0] => 0,
            p if p == names[1] => 1,
            p => bail!("'{item}': '{p}' is neither cam0, cam1 nor a camera of the pair ({}, {})", names[0], names[1]),
        };
        jobs[index].extend(collect_image_files(&[PathBuf::from(path)])?);
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut written = 0;
    for (i, files) in jobs.iter().enumerate() {
        if files.is_empty() {
            continue;
        }
        let started = std::time::Instant::now();
        let map = rect.map(&cams[i], i)?;
        let map_ms = started.elapsed().as_secs_f64() * 1e3;
        let dir = args.out.join(&names[i]);
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        // One output buffer for all of the camera's images.
        let mut out = GreyImage::new(0, 0, 0.0);
        for f in files {
            let img = load_grey(f)?;
            if (img.width, img.height) != (cams[i].width as usize, cams[i].height as usize) {
                bail!(
                    "{}: image is {}x{} but camera {} is {}x{}",
                    f.display(),
                    img.width,
                    img.height,
                    names[i],
                    cams[i].width,
                    cams[i].height
                );
            }
            remap_into(&img, &map, args.border, &mut out);
            let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
            let target = dir.join(format!("{stem}.png"));
            save_grey_png(&target, &out)?;
            written += 1;
        }
        out!("{}: {} image(s) rectified to {} (map built in {map_ms:.1} ms)", names[i], files.len(), dir.display());
    }
    out!(
        "rectified {written} image(s), {}x{}, f {:.2} px, valid regions {:?} {:?}",
        rect.width,
        rect.height,
        rect.p1[(0, 0)],
        rect.valid1,
        rect.valid2
    );
    Ok(ExitCode::SUCCESS)
}
