//! `rigcal convert`: calibration files to and from other tools' formats.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use clap::Parser;
use rigcal::pipeline::convert::{self, ConvertPlan, Format};

/// Convert calibration files: `rigcal convert camera.yaml --to ocamcalib -o calib_results.txt` or `rigcal convert
/// calib_results.txt --from ocamcalib -o camera.yaml`.
///
/// Formats: ocamcalib (OCamCalib's calib_results.txt, the Scaramuzza model). A camera of another model is refitted
/// to the target's model over the field of view its image sees, and the fit's RMS and largest pixel difference are
/// printed. Output files are written atomically. Exit status 0 on success, 2 on an error.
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
    /// The camera: which one to convert (with --to; default: the file's only camera), or its name in the written
    /// rigcal file (with --from; default cam0).
    #[arg(long)]
    camera: Option<String>,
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
            camera: args.camera.clone().unwrap_or_else(|| "cam0".into()),
            output: args.out.clone(),
        },
        _ => bail!("give --to FORMAT (from a rigcal file) or --from FORMAT (to a rigcal file)"),
    };
    let done = convert::convert(&plan)?;
    for n in &done.notes {
        eprintln!("note: {n}");
    }
    if let Some(r) = &done.refit {
        out!(
            "refitted {} as {} over {:.1} degrees from the axis: RMS {:.4} px, max {:.4} px",
            r.from,
            done.camera.model.name(),
            r.fov_half_deg,
            r.rms_px,
            r.max_px
        );
    }
    out!("wrote {} ({}, {}x{})", args.out.display(), done.camera.model.name(), done.camera.width, done.camera.height);
    Ok(ExitCode::SUCCESS)
}
