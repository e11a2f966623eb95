//! Synthetic checkerboard views with exact ground truth: the library behind `rigcal synth`.
//!
//! A [`SynthPlan`] (cameras of any model in [`crate::camera`], a rig, a board, its look, the views and the
//! post-processing) is checked with [`SynthPlan::check`] and rendered by [`render_set`] into a folder of images
//! and a `ground_truth.json` ([`truth`]), which [`load_truth`] reads back.
//!
//! The stages are separate so that each can be tested:
//! 1. [`render_view`]: exact area coverage of every pixel by the board's dark squares, light squares, white
//!    margin and background ([`raster`]), on the 0..255 scale.
//! 2. [`post::gaussian_blur`], [`post::apply_gradient`], [`post::add_noise`]: optical blur, an illumination
//!    ramp and sensor noise, seeded by the plan's seed through the project's own generator ([`rng`]), so a seed
//!    gives the same images forever.
//! 3. [`post::encode_image`]: rounding and clamping to 8 or 16 bit, PNG or JPEG.
//!
//! Targets other than the checkerboard (discs, rings: the pose estimators' targets) are drawn by
//! [`render_planar`] from a [`PlanarPattern`], their intensity at each point of their plane.
//!
//! Board appearance (`docs/conventions.md`): the board `cols x rows` (inner corners) has `(cols + 1) x (rows + 1)`
//! squares spanning `x` in `[-s, cols s]`, `y` in `[-s, rows s]` of the board frame; the square `(i, j) =
//! (floor(x / s), floor(y / s))` is dark when `i + j` is even, so the square between corners 0, 1, cols and
//! cols + 1 is dark. Around it a white margin of `margin` squares; beyond, the background.

pub mod handeye;
pub mod planar;
pub mod poses;
pub mod post;
pub mod raster;
pub use crate::rng;
pub mod truth;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector2};

pub use planar::{render_planar, PlanarPattern};
pub use poses::{
    corners_in_view, generate_poses, generate_poses_with, project_corners, simple_rig, tilt_deg, PoseOptions,
};
pub use post::{add_noise, apply_gradient, encode_image, gaussian_blur, quantise_u16, quantise_u8, OutputFormat};
pub use raster::{render_housed_scaled, render_view, render_view_f64, Appearance, MAX_SUBSAMPLES};
pub use truth::{
    load_truth, write_atomic, GroundTruth, TruthBoard, TruthCamera, TruthImage, TruthRender, TruthView, TRUTH_FILE,
};

use crate::board::{Board, MAX_BOARD_SIDE};
use crate::camera::{Camera, ModelKind};
use crate::error::{Error, Result};
use crate::imageio::{GreyImage, MAX_PIXELS, MAX_SIDE};
use crate::transform::RigidFile;

/// Most views a plan may ask for.
pub const MAX_VIEWS: usize = 10_000;
/// Most cameras a plan may have.
pub const MAX_CAMERAS: usize = 64;
/// Largest blur sigma accepted, pixels.
pub const MAX_BLUR: f64 = 100.0;

/// Labels of the random streams (see [`rng::derive_seed`]).
const STREAM_GRADIENT: u64 = 0x4752_4144; // "GRAD"
const STREAM_NOISE: u64 = 0x4e4f_4953; // "NOIS"

/// A camera of the rig and its pose.
#[derive(Clone, Debug, PartialEq)]
pub struct RigCamera {
    /// Model, parameters and image size.
    pub camera: Camera,
    /// Takes rig points into this camera's frame; the identity for camera 0.
    pub cam_from_rig: Isometry3<f64>,
}

/// Where the views' board poses come from.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewSpec {
    /// Poses drawn by [`generate_poses_with`] for camera 0 with the plan's seed.
    Generated {
        /// Number of views.
        count: usize,
        /// Tilt, in-plane rotation, span and corner margin of the draws.
        options: PoseOptions,
    },
    /// Given `rig_from_board` poses, one per view.
    Explicit(Vec<Isometry3<f64>>),
}

/// Everything `rigcal synth` needs to render a set of views. Build it, then [`SynthPlan::check`] it (done again by
/// [`render_set`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SynthPlan {
    /// The cameras, camera 0 first (its `cam_from_rig` must be the identity).
    pub cameras: Vec<RigCamera>,
    /// The board.
    pub board: Board,
    /// Its margin and intensities.
    pub appearance: Appearance,
    /// The views.
    pub views: ViewSpec,
    /// Sub-pixels per pixel side for the area filtering, 1 to 16.
    pub subsamples: u32,
    /// Gaussian blur sigma, pixels (0: none).
    pub blur: f64,
    /// Illumination gradient strength `g` in `[0, 1)`: a ramp from `1 - g` to `1 + g` (0: none).
    pub gradient: f64,
    /// Additive Gaussian noise sigma, grey levels on the 0..255 scale (0: none).
    pub noise: f64,
    /// Bits per sample, 8 or 16 (PNG only).
    pub bit_depth: u8,
    /// PNG or JPEG.
    pub format: OutputFormat,
    /// Seed of the poses, gradient directions and noise.
    pub seed: u64,
    /// A port (flat or dome) every camera looks through (the same in each camera's frame; `None`: in air). The renders
    /// trace each sub-sample's ray through it, and the true corners are the housed projection.
    pub port: Option<crate::camera::housing::Port>,
}

/// Cells per pixel side of the fine grid on which the optical blur is applied before pixel integration.
pub const BLUR_SUPERSAMPLE: usize = 4;

/// The view blurred as optics blur it, before the sensor integrates over its pixels: the exact area average on a
/// grid [`BLUR_SUPERSAMPLE`] times finer than the pixels, a Gaussian of `sigma` pixels there (where even a
/// sub-pixel sigma is well sampled), then the average over each pixel's cells. Blurring at pixel rate instead
/// samples a sub-pixel Gaussian too coarsely, and the blurred edges then move with their sub-pixel phase.
pub fn render_blurred(
    camera: &Camera,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
    sigma: f64,
) -> GreyImage {
    render_blurred_housed(camera, None, cam_from_board, board, appearance, subsamples, sigma)
}

/// [`render_blurred`] through a port (flat or dome; `None`: in air): each sub-sample's ray is traced through the port's
/// two surfaces by Snell's law (issue 11); the true corners are [`crate::camera::housing::HousedCamera::project`]
/// of the board's corners.
pub fn render_blurred_housed(
    camera: &Camera,
    port: Option<crate::camera::housing::Port>,
    cam_from_board: &Isometry3<f64>,
    board: &Board,
    appearance: &Appearance,
    subsamples: u32,
    sigma: f64,
) -> GreyImage {
    let k = BLUR_SUPERSAMPLE;
    let fine = raster::render_housed_scaled(camera, port, cam_from_board, board, appearance, subsamples, k);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let fine = GreyImage { width: w * k, height: h * k, data: fine.into_iter().map(|v| v as f32).collect() };
    let fine = gaussian_blur(&fine, sigma * k as f64);
    let mut out = GreyImage::new(w, h, 0.0);
    let norm = 1.0 / (k * k) as f64;
    for (j, row) in out.data.chunks_mut(w).enumerate() {
        for (i, o) in row.iter_mut().enumerate() {
            let mut acc = 0.0f64;
            for b in 0..k {
                let base = (j * k + b) * w * k + i * k;
                acc += fine.data[base..base + k].iter().map(|&v| v as f64).sum::<f64>();
            }
            *o = (acc * norm) as f32;
        }
    }
    out
}

/// What [`render_set`] wrote.
#[derive(Clone, Debug)]
pub struct SynthSummary {
    /// The output folder.
    pub out_dir: PathBuf,
    /// The ground-truth file.
    pub truth_file: PathBuf,
    /// Every image written, view by view, camera by camera.
    pub image_files: Vec<PathBuf>,
    /// Number of views.
    pub views: usize,
    /// Number of cameras.
    pub cameras: usize,
    /// Images in which every corner projects inside the image.
    pub images_all_corners_visible: usize,
    /// The ground truth as written.
    pub truth: GroundTruth,
}

impl SynthPlan {
    /// The project's default set: one pinhole-radtan5 camera, 640x480, fx = fy = 520, cx = 318.6, cy = 241.3,
    /// k1 = -0.28, k2 = 0.09, p1 = 0.0008, p2 = -0.0005, k3 = 0; a 9x6 board of 30 mm squares with the default
    /// look; 12 generated views (maximum tilt 50 degrees); 4x4 sub-pixels, blur 0.7 px, noise 2 grey levels,
    /// no gradient; 8-bit PNG; seed 1.
    pub fn default_mono() -> SynthPlan {
        let camera = Camera {
            model: ModelKind::PinholeRadtan5,
            params: vec![520.0, 520.0, 318.6, 241.3, -0.28, 0.09, 0.0008, -0.0005, 0.0],
            width: 640,
            height: 480,
        };
        SynthPlan {
            cameras: vec![RigCamera { camera, cam_from_rig: Isometry3::identity() }],
            board: Board { cols: 9, rows: 6, square: 0.03 },
            appearance: Appearance::default(),
            views: ViewSpec::Generated { count: 12, options: PoseOptions::default() },
            subsamples: 4,
            blur: 0.7,
            gradient: 0.0,
            noise: 2.0,
            bit_depth: 8,
            format: OutputFormat::Png,
            seed: 1,
            port: None,
        }
    }

    /// Whether the plan has more than one camera (images then go to `cam0/`, `cam1/`, ...).
    pub fn is_rig(&self) -> bool {
        self.cameras.len() > 1
    }

    /// Number of views.
    pub fn view_count(&self) -> usize {
        match &self.views {
            ViewSpec::Generated { count, .. } => *count,
            ViewSpec::Explicit(p) => p.len(),
        }
    }

    /// Checks every setting, with a message naming the bad one.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidArgument(m));
        if self.cameras.is_empty() {
            return bad("a plan needs at least one camera".into());
        }
        if self.cameras.len() > MAX_CAMERAS {
            return bad(format!("{} cameras is more than the limit of {MAX_CAMERAS}", self.cameras.len()));
        }
        for (i, rc) in self.cameras.iter().enumerate() {
            let c = &rc.camera;
            Camera::new(c.model, c.params.clone(), c.width, c.height)?;
            if c.width == 0 || c.height == 0 {
                return bad(format!("camera {i}: image size {}x{} has no pixels", c.width, c.height));
            }
            if c.width > MAX_SIDE || c.height > MAX_SIDE || c.width as u64 * c.height as u64 > MAX_PIXELS {
                return bad(format!(
                    "camera {i}: image size {}x{} is above the limit of {MAX_SIDE} per side and {MAX_PIXELS} pixels",
                    c.width, c.height
                ));
            }
            let iso = &rc.cam_from_rig;
            if !(iso.translation.vector.iter().all(|v| v.is_finite())
                && iso.rotation.coords.iter().all(|v| v.is_finite()))
            {
                return bad(format!("camera {i}: cam_from_rig is not finite"));
            }
        }
        let first = &self.cameras[0].cam_from_rig;
        if first.translation.vector.norm() > 1e-9 || first.rotation.angle() > 1e-9 {
            return bad("camera 0 defines the rig frame: its cam_from_rig must be the identity".into());
        }
        let b = &self.board;
        if b.cols < 2 || b.rows < 2 || b.cols > MAX_BOARD_SIDE || b.rows > MAX_BOARD_SIDE {
            return bad(format!("board {}x{}: each side needs 2 to {MAX_BOARD_SIDE} inner corners", b.cols, b.rows));
        }
        if !(b.square.is_finite() && b.square > 0.0) {
            return bad(format!("square size {} m must be positive", b.square));
        }
        let a = &self.appearance;
        if !(a.margin.is_finite() && (0.0..=100.0).contains(&a.margin)) {
            return bad(format!("board margin {} squares must be between 0 and 100", a.margin));
        }
        for (name, v) in [("dark", a.dark), ("light", a.light), ("background", a.background)] {
            if !(v.is_finite() && (0.0..=255.0).contains(&v)) {
                return bad(format!("{name} intensity {v} must be between 0 and 255"));
            }
        }
        match &self.views {
            ViewSpec::Generated { count, options } => {
                if *count == 0 {
                    return bad("at least 1 view is needed".into());
                }
                if *count > MAX_VIEWS {
                    return bad(format!("{count} views is more than the limit of {MAX_VIEWS}"));
                }
                options.check()?;
            }
            ViewSpec::Explicit(poses) => {
                if poses.is_empty() {
                    return bad("at least 1 view is needed (no poses given)".into());
                }
                if poses.len() > MAX_VIEWS {
                    return bad(format!("{} views is more than the limit of {MAX_VIEWS}", poses.len()));
                }
                for (i, p) in poses.iter().enumerate() {
                    if !(p.translation.vector.iter().all(|v| v.is_finite())
                        && p.rotation.coords.iter().all(|v| v.is_finite()))
                    {
                        return bad(format!("pose of view {i} is not finite"));
                    }
                }
            }
        }
        if !(1..=MAX_SUBSAMPLES).contains(&self.subsamples) {
            return bad(format!("subsamples {} must be between 1 and {MAX_SUBSAMPLES}", self.subsamples));
        }
        if !(self.blur.is_finite() && (0.0..=MAX_BLUR).contains(&self.blur)) {
            return bad(format!("blur sigma {} px must be between 0 and {MAX_BLUR}", self.blur));
        }
        if !(self.gradient.is_finite() && (0.0..1.0).contains(&self.gradient)) {
            return bad(format!("gradient {} must be at least 0 and below 1", self.gradient));
        }
        if !(self.noise.is_finite() && self.noise >= 0.0 && self.noise <= 255.0) {
            return bad(format!("noise sigma {} grey levels must be between 0 and 255", self.noise));
        }
        match (self.format, self.bit_depth) {
            (OutputFormat::Png, 8 | 16) | (OutputFormat::Jpeg { .. }, 8) => {}
            (OutputFormat::Jpeg { .. }, d) => return bad(format!("JPEG output is 8 bit only, not {d} bit")),
            (_, d) => return bad(format!("bit depth {d} must be 8 or 16")),
        }
        if let OutputFormat::Jpeg { quality } = self.format {
            if !(1..=100).contains(&quality) {
                return bad(format!("JPEG quality {quality} must be between 1 and 100"));
            }
        }
        Ok(())
    }

    /// The views' `rig_from_board` poses: generated for camera 0, or as given.
    pub fn rig_from_board(&self) -> Result<Vec<Isometry3<f64>>> {
        match &self.views {
            ViewSpec::Generated { count, options } => match &self.port {
                None => generate_poses_with(&self.cameras[0].camera, &self.board, *count, options, self.seed),
                Some(port) => {
                    // Behind a flat port the water magnifies about `n_water / n_inside` (a dome near its centre
                    // hardly): the poses are drawn for
                    // that pinhole, so that the boards fill the housed camera's view as they would in air.
                    let c = &self.cameras[0].camera;
                    let k = c.model.pinhole(&c.params);
                    let m = port.magnification();
                    let params = vec![k.fx * m, k.fy * m, k.cx, k.cy, 0.0, 0.0];
                    let wet = Camera::new(ModelKind::PinholeK1k2, params, c.width, c.height)?;
                    generate_poses_with(&wet, &self.board, *count, options, self.seed)
                }
            },
            ViewSpec::Explicit(poses) => Ok(poses.clone()),
        }
    }

    /// The image of view `view` (board pose `rig_from_board`) in camera `camera`, after blur, gradient and noise,
    /// before quantisation. The camera index must be valid.
    pub fn render_image(&self, rig_from_board: &Isometry3<f64>, view: usize, camera: usize) -> GreyImage {
        let rc = &self.cameras[camera];
        let cam_from_board = rc.cam_from_rig * rig_from_board;
        let (b, a) = (&self.board, &self.appearance);
        let img = if self.blur > 0.0 {
            render_blurred_housed(&rc.camera, self.port, &cam_from_board, b, a, self.subsamples, self.blur)
        } else {
            match self.port {
                None => render_view(&rc.camera, &cam_from_board, b, a, self.subsamples),
                port => GreyImage {
                    width: rc.camera.width as usize,
                    height: rc.camera.height as usize,
                    data: raster::render_housed_scaled(&rc.camera, port, &cam_from_board, b, a, self.subsamples, 1)
                        .into_iter()
                        .map(|v| v as f32)
                        .collect(),
                },
            }
        };
        self.light_and_noise(img, view, camera)
    }

    /// Blur, gradient and noise as the plan asks, with the streams of view `view` in camera `camera`, applied to
    /// an image already integrated over its pixels (the blur is then applied at pixel rate; [`SynthPlan::render_image`]
    /// blurs before pixel integration instead).
    pub fn postprocess(&self, img: GreyImage, view: usize, camera: usize) -> GreyImage {
        let img = if self.blur > 0.0 { gaussian_blur(&img, self.blur) } else { img };
        self.light_and_noise(img, view, camera)
    }

    /// Gradient and noise.
    fn light_and_noise(&self, img: GreyImage, view: usize, camera: usize) -> GreyImage {
        let mut img = img;
        if self.gradient > 0.0 {
            let angle =
                post::gradient_angle(rng::derive_seed(self.seed, &[STREAM_GRADIENT, view as u64, camera as u64]));
            apply_gradient(&mut img, self.gradient, angle);
        }
        if self.noise > 0.0 {
            add_noise(&mut img, self.noise, rng::derive_seed(self.seed, &[STREAM_NOISE, view as u64, camera as u64]));
        }
        img
    }

    /// The image's path relative to the output folder: `view_000.png`, or `cam1/view_000.png` in a rig.
    pub fn image_file(&self, view: usize, camera: usize) -> String {
        let name = format!("view_{view:03}.{}", self.format.extension());
        if self.is_rig() {
            format!("cam{camera}/{name}")
        } else {
            name
        }
    }
}

/// Renders the plan into `out_dir` (created if missing): every image, then `ground_truth.json`. Each file is
/// written atomically, so a failure leaves no partial file.
pub fn render_set(plan: &SynthPlan, out_dir: &Path) -> Result<SynthSummary> {
    render_set_with_progress(plan, out_dir, &|_, _| {})
}

/// [`render_set`], calling `progress(done, total)` after each image.
pub fn render_set_with_progress(
    plan: &SynthPlan,
    out_dir: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<SynthSummary> {
    plan.check()?;
    let poses = plan.rig_from_board()?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    if plan.is_rig() {
        for c in 0..plan.cameras.len() {
            let dir = out_dir.join(format!("cam{c}"));
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        }
    }
    let names: Vec<String> = (0..plan.cameras.len()).map(|c| format!("cam{c}")).collect();
    let total = poses.len() * plan.cameras.len();
    let mut image_files = Vec::with_capacity(total);
    let mut views = Vec::with_capacity(poses.len());
    let mut visible = 0;
    for (v, rig_from_board) in poses.iter().enumerate() {
        let mut images = Vec::with_capacity(plan.cameras.len());
        for (c, rc) in plan.cameras.iter().enumerate() {
            let file = plan.image_file(v, c);
            let path = out_dir.join(&file);
            let img = plan.render_image(rig_from_board, v, c);
            let bytes = post::encode_raw(&img, plan.bit_depth, plan.format)
                .map_err(|reason| Error::Image { path: path.clone(), reason })?;
            write_atomic(&path, &bytes)?;
            let cam_from_board = rc.cam_from_rig * rig_from_board;
            let corners: Vec<Option<Vector2<f64>>> = match &plan.port {
                None => project_corners(&rc.camera, &plan.board, &cam_from_board),
                Some(port) => {
                    let housed = crate::camera::housing::HousedCamera { camera: rc.camera.clone(), port: Some(*port) };
                    plan.board
                        .corners()
                        .iter()
                        .map(|o| housed.project(&(cam_from_board * Point3::from(*o)).coords))
                        .collect()
                }
            };
            let all_visible = corners.iter().all(|c| c.is_some_and(|px| rc.camera.contains(&px)));
            visible += all_visible as usize;
            images.push(TruthImage {
                camera: names[c].clone(),
                file,
                corners: corners.iter().map(|c| c.map(|p| [p.x, p.y])).collect(),
                all_corners_visible: all_visible,
            });
            image_files.push(path);
            progress(image_files.len(), total);
        }
        views.push(TruthView { index: v, rig_from_board: RigidFile::from(rig_from_board), images });
    }
    let max_tilt_deg = match &plan.views {
        ViewSpec::Generated { options, .. } => options.max_tilt_deg,
        ViewSpec::Explicit(p) => p.iter().map(tilt_deg).fold(0.0, f64::max),
    };
    let a = &plan.appearance;
    let truth = GroundTruth {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        board: TruthBoard {
            cols: plan.board.cols,
            rows: plan.board.rows,
            square: plan.board.square,
            margin_squares: a.margin,
            dark: a.dark,
            light: a.light,
            background: a.background,
        },
        render: TruthRender {
            subsamples: plan.subsamples,
            blur_px: plan.blur,
            noise_grey: plan.noise,
            gradient: plan.gradient,
            bit_depth: plan.bit_depth,
            format: plan.format.name().to_string(),
            jpeg_quality: match plan.format {
                OutputFormat::Jpeg { quality } => Some(quality),
                OutputFormat::Png => None,
            },
            seed: plan.seed,
            max_tilt_deg,
        },
        cameras: plan
            .cameras
            .iter()
            .zip(&names)
            .map(|(rc, n)| TruthCamera {
                housing: plan.port.as_ref().map(crate::camera::housing::HousingEntry::of),
                ..TruthCamera::from_camera(n, &rc.camera, &rc.cam_from_rig)
            })
            .collect(),
        views,
    };
    let truth_file = out_dir.join(TRUTH_FILE);
    let json = serde_json::to_string_pretty(&truth)
        .map_err(|e| Error::InvalidArgument(format!("cannot write the ground truth: {e}")))?;
    write_atomic(&truth_file, json.as_bytes())?;
    Ok(SynthSummary {
        out_dir: out_dir.to_path_buf(),
        truth_file,
        image_files,
        views: poses.len(),
        cameras: plan.cameras.len(),
        images_all_corners_visible: visible,
        truth,
    })
}

#[cfg(test)]
mod tests;
