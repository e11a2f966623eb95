//! `rigcal convert`: calibration files to and from other tools' formats.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::pipeline::convert::{self, ConvertPlan, Format};

/// Convert calibration files: `rigcal convert camera.yaml --to opencv -o camera.yml` or `rigcal convert
/// camera.yml --from opencv -o camera.yaml`.
///
/// Formats (docs/formats.md): opencv (OpenCV FileStorage YAML: one camera, or a pair with R T and its
/// rectification), opencv-xml (the same in XML), ros (ROS CameraInfo YAML, one camera), kalibr (Kalibr camchain,
/// any number of cameras), mrcal (.cameramodel, one camera), colmap (COLMAP cameras.txt), ocamcalib (OCamCalib's
/// calib_results.txt, the Scaramuzza model), colmap-rig (COLMAP rig_config.json: the cameras and the poses between
/// them; read with --size, as it holds no image size). A camera of a model the format does not hold exactly is refitted to
/// the format's nearest model over the field of view its image sees, and the fit's RMS and largest pixel
/// difference are printed. Output files are written atomically. Exit status 0 on success, 2 on an error.
#[derive(Parser, Debug)]
pub struct Args {
    /// The input file: a rigcal calibration file (with --to) or a file of another format (with --from).
    input: PathBuf,
    /// Write this format from a rigcal file.
    #[arg(long, conflicts_with = "from")]
    to: Option<String>,
    /// Read this format into a rigcal file.
    #[arg(long)]
    from: Option<String>,
    /// The output file.
    #[arg(short, long)]
    out: PathBuf,
    /// The camera: which one to convert (with --to; default: every camera of the file, when the format holds
    /// that many), or its name in the written rigcal file for a one-camera format (with --from; default: the
    /// file's camera name, else cam0).
    #[arg(long)]
    camera: Option<String>,
    /// The cameras' image size WIDTHxHEIGHT, with --from colmap-rig (COLMAP's rig_config.json holds no image
    /// size; refused for the other formats, whose files hold theirs).
    #[arg(long, requires = "from")]
    size: Option<String>,
}

/// `rigcal convert`.
pub fn run(args: Args) -> Result<ExitCode> {
    let plan = match (&args.to, &args.from) {
        (Some(to), None) => ConvertPlan::To {
            input: args.input.clone(),
            camera: args.camera.clone(),
            format: Format::from_name(to)?,
            output: args.out.clone(),
        },
        (None, Some(from)) => ConvertPlan::From {
            input: args.input.clone(),
            format: Format::from_name(from)?,
            camera: args.camera.clone(),
            size: args.size.as_deref().map(|s| crate::args::parse_size(s, 1)).transpose()?,
            output: args.out.clone(),
        },
        _ => bail!("give --to FORMAT (from a rigcal file) or --from FORMAT (to a rigcal file)"),
    };
    let done = convert::convert(&plan)?;
    for n in &done.notes {
        eprintln!("note: {n}");
    }
    for r in &done.refits {
        out!(
            "refitted {} as {} (camera {}) over {:.1} degrees from the axis: RMS {:.4} px, max {:.4} px",
            r.from,
            r.to,
            r.camera,
            r.fov_half_deg,
            r.rms_px,
            r.max_px
        );
    }
    let cams = done
        .cameras
        .iter()
        .map(|(n, c)| format!("{n}: {}, {}x{}", c.model.name(), c.width, c.height))
        .collect::<Vec<_>>()
        .join("; ");
    out!("wrote {} ({cams})", args.out.display());
    Ok(ExitCode::SUCCESS)
}
