//! `rigcal view`: a virtual view through a calibration file's camera ([`crate::rectify::View`]), its tiled map
//! (seed 000's tiles, [`crate::rectify::TiledMap`]) measured against the exact model at every output pixel and
//! against the dense map in the same run, the map as a NumPy file, and images seen through the view.
//!
//! The report (`view.json`, [`ViewReport`]) and the map (`--map-out`, [`write_npy_map`]) are written atomically;
//! so is every image (`OUT_DIR/STEM.png`, 8-bit grey).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::calibfile::CalibrationFile;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::fsutil::write_atomic;
use crate::imageio::{
    collect_image_files, load_grey_any, save_grey8_png, save_grey_png, AnyGrey, GreyImage, GreyImage8,
};
use crate::rectify::{
    remap_into, remap_tiled_into, remap_tiled_u8_into, remap_u8_into, OutputRays, Projection, TileFit, TiledMap,
    UndistortMap, View,
};

/// Default largest tile error, pixels.
pub const DEFAULT_MAX_ERROR_PX: f64 = 0.05;

/// What `rigcal view` does.
#[derive(Clone, Debug)]
pub struct ViewPlan {
    /// The calibration file.
    pub calibration: PathBuf,
    /// The camera's name (`None`: the file's only camera).
    pub camera: Option<String>,
    /// The projection.
    pub projection: Projection,
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Output size, pixels.
    pub width: u32,
    /// Output size, pixels.
    pub height: u32,
    /// Direction: yaw, pitch, roll, degrees (`crate::rectify::View`).
    pub yaw_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
    /// Largest tile error at any output pixel, pixels.
    pub max_error_px: f64,
    /// The tiles' fit.
    pub fit: TileFit,
    /// Use (and write) the dense map instead of the tiles.
    pub dense: bool,
    /// Where to write the map as `.npy`.
    pub map_out: Option<PathBuf>,
    /// Images to see through the view.
    pub images: Vec<PathBuf>,
    /// Where the viewed images go.
    pub out_dir: Option<PathBuf>,
    /// Grey level of output pixels that see no source pixel.
    pub border: f32,
}

/// `view.json`'s `output`.
#[derive(Clone, Debug, Serialize)]
pub struct ViewOutput {
    /// `perspective`, `cylindrical` or `equirectangular`.
    pub projection: &'static str,
    /// Output size, pixels.
    pub width: u32,
    /// Output size, pixels.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Pixel scale `f` (pixels; pixels per radian for cylindrical and equirectangular).
    pub f: f64,
    /// The centre `(c_x, c_y)`, pixels.
    pub c: [f64; 2],
    /// The pinhole matrix (perspective only).
    #[serde(rename = "K", skip_serializing_if = "Option::is_none")]
    pub k: Option<[[f64; 3]; 3]>,
    /// `rectified_from_cam`.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Output pixels whose ray the camera images inside its image (of all output pixels).
    pub seen_fraction: f64,
}

/// `view.json`'s `tiles`.
#[derive(Clone, Debug, Serialize)]
pub struct TilesReport {
    /// Tiles across and down.
    pub grid: [usize; 2],
    /// Tile side, pixels.
    pub tile_px: usize,
    /// Polynomial order.
    pub order: usize,
    /// `least-squares` or `minimax`.
    pub fit: &'static str,
    /// The requested bound, pixels.
    pub requested_max_error_px: f64,
    /// Largest distance from the exact model over every output pixel, pixels.
    pub max_error_px: f64,
    /// RMS distance from the exact model over every output pixel, pixels.
    pub rms_error_px: f64,
    /// Bytes held by the tiled map.
    pub memory_bytes: usize,
    /// Tiles holding exact values (near the edge of the model's domain).
    pub fallback_tiles: usize,
    /// Points projected through the model by the build.
    pub projections: usize,
    /// The build at the chosen grid and order, milliseconds.
    pub build_ms: f64,
    /// The automatic choice of grid and order, milliseconds (once per camera, view size and bound).
    pub select_ms: f64,
}

/// `view.json`'s `dense`.
#[derive(Clone, Debug, Serialize)]
pub struct DenseReport {
    /// Bytes of the dense `f32` map (two arrays).
    pub memory_bytes: usize,
    /// The dense build as `rigcal rectify` does it (the models' fast `f32` paths where they have one),
    /// milliseconds.
    pub build_ms: f64,
    /// The exact dense build (every pixel through the model in `f64`), milliseconds.
    pub exact_build_ms: f64,
}

/// One image seen through the view.
#[derive(Clone, Debug, Serialize)]
pub struct ViewImage {
    /// The input.
    pub file: PathBuf,
    /// The output.
    pub output: PathBuf,
    /// Remap time, milliseconds.
    pub remap_ms: f64,
}

/// `view.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ViewReport {
    /// The calibration file.
    pub calibration: PathBuf,
    /// The camera's name.
    pub camera: String,
    /// Its model.
    pub model: &'static str,
    /// Worker threads used.
    pub threads: usize,
    /// The view.
    pub output: ViewOutput,
    /// The tiled map.
    pub tiles: TilesReport,
    /// The dense map, measured in the same run.
    pub dense: DenseReport,
    /// `tiles` or `dense`: the map written and used for the images.
    pub map: &'static str,
    /// The images.
    pub images: Vec<ViewImage>,
    /// Warnings (also printed).
    pub warnings: Vec<String>,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn rows3(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// The camera named in the plan, or the file's only one.
pub fn load_camera(path: &Path, name: Option<&str>) -> Result<(String, Camera)> {
    super::file_camera(&CalibrationFile::load(path)?, path, name)
}

/// Runs the plan: builds both maps, measures the tiles at every pixel, writes the map and the images. The report
/// is returned, not written ([`ViewReport::write`]).
pub fn run(plan: &ViewPlan) -> Result<ViewReport> {
    let (name, camera) = load_camera(&plan.calibration, plan.camera.as_deref())?;
    let view =
        View::new(plan.projection, plan.fov_deg, plan.width, plan.height, plan.yaw_deg, plan.pitch_deg, plan.roll_deg)?;
    // The view must look at what the camera sees: its axis inside the image.
    let axis = view.ray(view.c.x, view.c.y);
    if !axis.and_then(|r| camera.project(&r)).is_some_and(|p| camera.contains(&p)) {
        return Err(Error::InvalidArgument(format!(
            "{}: camera {name} ({}) does not see the view's axis (yaw {}, pitch {} deg): the view looks outside \
             the camera's field of view",
            plan.calibration.display(),
            camera.model.name(),
            plan.yaw_deg,
            plan.pitch_deg
        )));
    }
    let mut warnings = Vec::new();
    let started = Instant::now();
    let dense = UndistortMap::for_rays(&camera, &view)?;
    let dense_ms = ms(started);
    let started = Instant::now();
    let exact = UndistortMap::exact(&camera, &view)?;
    let exact_ms = ms(started);
    let (mut tiled, stats, select_ms) = TiledMap::build_auto(&camera, &view, plan.fit, plan.max_error_px)?;
    let errors = tiled.verify(&exact, plan.max_error_px)?;
    if errors.mismatched > 0 {
        return Err(Error::Solver(format!(
            "the tiled map disagrees with the exact one on {} pixel(s) (a bug: please report it)",
            errors.mismatched
        )));
    }
    let repaired = tiled.fallback_tiles() - stats.fallback_tiles;
    if repaired > 0 {
        warnings.push(format!(
            "{repaired} tile(s) met the bound at their check points but not at every pixel; they hold exact values"
        ));
    }
    let seen = exact
        .map_x
        .iter()
        .zip(&exact.map_y)
        .filter(|(x, y)| camera.contains(&nalgebra::Vector2::new(**x as f64, **y as f64)))
        .count();
    let seen_fraction = seen as f64 / exact.map_x.len() as f64;
    if seen_fraction < 1.0 {
        warnings.push(format!(
            "{:.1} % of the view sees no pixel of camera {name} (outside its image or its model's domain): those \
             pixels get the border",
            100.0 * (1.0 - seen_fraction)
        ));
    }
    if let Some(path) = &plan.map_out {
        let map = if plan.dense { dense.clone() } else { tiled.to_dense() };
        write_npy_map(path, &map)?;
    }
    let mut images = Vec::new();
    if !plan.images.is_empty() {
        let dir = plan
            .out_dir
            .as_ref()
            .ok_or_else(|| Error::InvalidArgument("images to view need an output folder (--out-dir)".into()))?;
        let files = collect_image_files(&plan.images)?;
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        // 8-bit grey files are remapped as bytes (the value the f32 path would write, faster), others as f32.
        let mut out = GreyImage::new(0, 0, 0.0);
        let mut out8 = GreyImage8::new(0, 0, 0);
        let border8 = GreyImage8::from_f32(&GreyImage::new(1, 1, plan.border)).data[0];
        for f in files {
            let img = load_grey_any(&f)?;
            let size = match &img {
                AnyGrey::U8(g) => (g.width, g.height),
                AnyGrey::F32(g) => (g.width, g.height),
            };
            if size != (camera.width as usize, camera.height as usize) {
                return Err(Error::Image {
                    path: f.clone(),
                    reason: format!(
                        "image is {}x{} but camera {name} is {}x{}",
                        size.0, size.1, camera.width, camera.height
                    ),
                });
            }
            let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
            let output = dir.join(format!("{stem}.png"));
            let started = Instant::now();
            match (&img, plan.dense) {
                (AnyGrey::U8(g), true) => remap_u8_into(g, &dense, border8, &mut out8),
                (AnyGrey::U8(g), false) => remap_tiled_u8_into(g, &tiled, border8, &mut out8),
                (AnyGrey::F32(g), true) => remap_into(g, &dense, plan.border, &mut out),
                (AnyGrey::F32(g), false) => remap_tiled_into(g, &tiled, plan.border, &mut out),
            }
            let remap_ms = ms(started);
            match img {
                AnyGrey::U8(_) => save_grey8_png(&output, &out8)?,
                AnyGrey::F32(_) => save_grey_png(&output, &out)?,
            }
            images.push(ViewImage { file: f, output, remap_ms });
        }
    }
    let (w, h) = view.size();
    Ok(ViewReport {
        calibration: plan.calibration.clone(),
        camera: name,
        model: camera.model.name(),
        threads: rayon::current_num_threads(),
        output: ViewOutput {
            projection: view.projection.name(),
            width: w,
            height: h,
            fov_deg: plan.fov_deg,
            f: view.f,
            c: [view.c.x, view.c.y],
            k: view.k().map(|k| rows3(&k)),
            r: rows3(&view.rect_from_cam()),
            seen_fraction,
        },
        tiles: TilesReport {
            grid: tiled.grid,
            tile_px: tiled.tile,
            order: tiled.order,
            fit: match tiled.fit {
                TileFit::LeastSquares => "least-squares",
                TileFit::Minimax => "minimax",
            },
            requested_max_error_px: plan.max_error_px,
            max_error_px: errors.max_px,
            rms_error_px: errors.rms_px,
            memory_bytes: tiled.memory_bytes(),
            fallback_tiles: tiled.fallback_tiles(),
            projections: stats.projections,
            build_ms: stats.build_ms,
            select_ms,
        },
        dense: DenseReport { memory_bytes: dense.memory_bytes(), build_ms: dense_ms, exact_build_ms: exact_ms },
        map: if plan.dense { "dense" } else { "tiles" },
        images,
        warnings,
    })
}

impl ViewReport {
    /// Writes the report atomically as pretty JSON.
    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_json(path, self)
    }
}

/// Writes a map as a NumPy `.npy` file (format 1.0, little-endian `float32`, C order) of shape `(height, width, 2)`:
/// the source pixel `(u, v)` of every output pixel, NaN where the ray is not imaged. Atomic.
pub fn write_npy_map(path: &Path, map: &UndistortMap) -> Result<()> {
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, 2), }}", map.height, map.width);
    // Magic, version 1.0, header length; the header is padded with spaces and ends in a newline so that the data
    // starts at a multiple of 64 bytes.
    let unpadded = 10 + header.len() + 1;
    let pad = unpadded.div_ceil(64) * 64 - unpadded;
    let header_len = header.len() + pad + 1;
    let header_len = u16::try_from(header_len)
        .map_err(|_| Error::InvalidArgument(format!("{}: .npy header too long", path.display())))?;
    let mut bytes = Vec::with_capacity(10 + header_len as usize + map.map_x.len() * 8);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&header_len.to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend(std::iter::repeat_n(b' ', pad));
    bytes.push(b'\n');
    for (x, y) in map.map_x.iter().zip(&map.map_y) {
        bytes.extend_from_slice(&x.to_le_bytes());
        bytes.extend_from_slice(&y.to_le_bytes());
    }
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_npy_header_is_aligned_and_the_values_follow_in_c_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npy");
        let map = UndistortMap { width: 3, height: 2, map_x: vec![0., 1., 2., 3., 4., f32::NAN], map_y: vec![10.; 6] };
        write_npy_map(&path, &map).unwrap();
        let b = std::fs::read(&path).unwrap();
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + hl]).unwrap();
        assert!(header.contains("'shape': (2, 3, 2)") && header.ends_with('\n'), "{header}");
        let data: Vec<f32> = b[10 + hl..].chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        assert_eq!(data.len(), 12);
        assert_eq!(&data[..4], &[0.0, 10.0, 1.0, 10.0]);
        assert!(data[10].is_nan() && data[11] == 10.0);
    }
}
