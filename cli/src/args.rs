//! Flag parsers and checks shared by the commands.

use anyhow::{bail, Context, Result};
use rigcal::board::BoardSize;
use rigcal::calib::Loss;
use rigcal::detect::DetectOptions;

/// `--board COLSxROWS` (inner corners).
pub fn parse_board(s: &str) -> Result<BoardSize, String> {
    s.parse::<BoardSize>().map_err(|e| e.to_string())
}

/// `--size WIDTHxHEIGHT`, each side at least `min`.
pub fn parse_size(s: &str, min: u32) -> Result<(u32, u32)> {
    let bad = || format!("invalid --size '{s}': expected WIDTHxHEIGHT, for example 640x480");
    let (w, h) = s.split_once(['x', 'X']).with_context(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().with_context(bad)?, h.trim().parse().with_context(bad)?);
    if w < min.max(1) || h < min.max(1) {
        bail!("invalid --size '{s}': each side must be at least {}", min.max(1));
    }
    Ok((w, h))
}

/// Smallest and largest `--refine-radius`, pixels.
const REFINE_RADIUS_RANGE: std::ops::RangeInclusive<f64> = 2.5..=30.0;

/// Detector settings with the refinement radius a user asked for, checked.
pub fn refine_options(base: DetectOptions, radius: Option<f64>) -> Result<DetectOptions> {
    match radius {
        None => Ok(base),
        Some(r) if r.is_finite() && REFINE_RADIUS_RANGE.contains(&r) => Ok(DetectOptions { refine_radius: r, ..base }),
        Some(r) => bail!(
            "--refine-radius {r}: must be between {} and {} pixels",
            REFINE_RADIUS_RANGE.start(),
            REFINE_RADIUS_RANGE.end()
        ),
    }
}

/// A robust loss, `huber:SCALE_PX` or `cauchy:SCALE_PX` (`--loss` of `calibrate`, `rig` and `stereo`).
pub fn parse_loss(s: &str) -> Result<Loss> {
    let bad = || format!("invalid --loss '{s}': expected huber:SCALE_PX or cauchy:SCALE_PX, for example huber:1.0");
    let (kind, scale) = s.split_once(':').with_context(bad)?;
    let scale: f64 = scale.trim().parse().with_context(bad)?;
    let loss = match kind {
        "huber" => Loss::Huber(scale),
        "cauchy" => Loss::Cauchy(scale),
        _ => bail!(bad()),
    };
    loss.check()?;
    Ok(loss)
}

/// Starts the worker threads of `--threads` (default: all cores).
pub fn start_threads(threads: Option<usize>) -> Result<()> {
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("cannot start the worker threads")?;
    }
    Ok(())
}

/// The number of images the inputs name (files, folders, patterns with `*`), for a progress bar; 0 when they
/// cannot be listed (the command then reports the error itself).
pub fn count_images<P: AsRef<std::path::Path>>(inputs: &[P]) -> usize {
    let files = rigcal::pipeline::inputs::expand_inputs(inputs).unwrap_or_default();
    rigcal::imageio::collect_image_files(&files).map_or(0, |f| f.len())
}

/// The progress bar of a detection over `total` images: hidden when asked, for fewer than 2 images, and (indicatif's
/// rule) when stderr is not a terminal.
pub fn image_bar(total: usize, hidden: bool) -> indicatif::ProgressBar {
    if hidden || total < 2 {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(total as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images, {elapsed} elapsed, ~{eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// A port's flags (`rigcal synth --housing flat`: the port rendered; `rigcal refit-water --housing flat|dome`,
/// `rigcal calibrate --housing flat|dome`: the start of a flat port's normal and distance or a dome's centre, and
/// the thickness, radius and indices, held).
#[derive(clap::Args, Debug, Clone)]
pub struct PortArgs {
    /// Flat port: distance from the camera's centre to the port's inner surface, metres (a calibration's start;
    /// it also tries 2, 5, 10 and 20 cm).
    #[arg(long, default_value_t = 0.08)]
    pub port_distance: f64,
    /// Flat port: glass thickness, metres (held by a calibration).
    #[arg(long, default_value_t = 0.01)]
    pub port_thickness: f64,
    /// Flat port: its normal X,Y,Z in the camera frame, out of the housing (a calibration's start).
    #[arg(long, default_value = "0,0,1", allow_hyphen_values = true)]
    pub port_normal: String,
    /// Dome port: the dome's centre of curvature X,Y,Z in the camera frame, metres (a calibration's start).
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub dome_centre: String,
    /// Dome port: inner radius, metres (held by a calibration).
    #[arg(long, default_value_t = 0.05)]
    pub dome_radius: f64,
    /// Dome port: glass thickness, metres (held by a calibration).
    #[arg(long, default_value_t = 0.005)]
    pub dome_thickness: f64,
    /// Flat or dome port: refractive index of the glass (held by a calibration).
    #[arg(long, default_value_t = 1.49)]
    pub n_glass: f64,
    /// Flat or dome port: refractive index of the water, for its salinity and temperature (held by a
    /// calibration).
    #[arg(long, default_value_t = rigcal::camera::housing::N_WATER)]
    pub n_water: f64,
}

/// `X,Y,Z` of a flag.
fn parse_xyz(flag: &str, s: &str) -> Result<nalgebra::Vector3<f64>> {
    let n: Vec<f64> = s
        .split(',')
        .map(|v| v.trim().parse::<f64>().with_context(|| format!("{flag}: '{v}' is not a number")))
        .collect::<Result<_>>()?;
    let [x, y, z] = n.as_slice() else { bail!("{flag}: expected X,Y,Z, got {} numbers", n.len()) };
    Ok(nalgebra::Vector3::new(*x, *y, *z))
}

/// The housing a calibration models (`--housing`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HousingKind {
    /// None: a camera in air, or a central model that absorbs the water.
    None,
    /// A flat port modelled explicitly (the --port-* and --n-* flags).
    Flat,
    /// A dome port modelled explicitly (the --dome-* and --n-* flags).
    Dome,
}

impl PortArgs {
    /// The dome (air inside), checked.
    pub fn dome(&self) -> Result<rigcal::camera::DomePort> {
        Ok(rigcal::camera::DomePort::new(
            parse_xyz("--dome-centre", &self.dome_centre)?,
            self.dome_radius,
            self.dome_thickness,
            1.0,
            self.n_glass,
            self.n_water,
        )?)
    }

    /// The flat port (air inside), checked.
    pub fn port(&self) -> Result<rigcal::camera::housing::FlatPort> {
        Ok(rigcal::camera::housing::FlatPort::new(
            parse_xyz("--port-normal", &self.port_normal)?,
            self.port_distance,
            self.port_thickness,
            1.0,
            self.n_glass,
            self.n_water,
        )?)
    }
}
