//! # rigcal: camera calibration from folders of checkerboard images
//!
//! ## Entry points
//! - [`calib`]: mono calibration ([`calib::calibrate`]: Zhang's closed form, then Levenberg-Marquardt).
//! - [`pipeline`]: what the `rigcal` commands do, as a library: inputs, mono and rig calibration with their
//!   reports and files, rectified images ([`pipeline::mono::run`], [`pipeline::rig::run`]).
//! - [`calibfile`]: the calibration file (YAML) for every consumer:
//!   `CalibrationFile::load(path)?.camera("cam0")?` ([`calibfile::CalibrationFile::load`]).
//! - [`camera`]: the model registry ([`camera::MODELS`]) and [`camera::Camera`] (project, unproject, Jacobians).
//! - [`board`]: checkerboard geometry ([`board::Board`]).
//! - [`detect`]: the checkerboard corner detector ([`detect::detect_board`], [`detect::detect_files`]).
//! - [`synth`]: the renderer of synthetic views with exact ground truth ([`synth::render_set`]).
//! - [`rectify`]: stereo rectification ([`rectify::stereo_rectify`]), undistortion maps ([`rectify::UndistortMap`])
//!   and bilinear [`rectify::remap`], for any camera model.
//! - [`formats`]: other tools' calibration files (OpenCV, ROS, Kalibr, mrcal, COLMAP, OCamCalib), read and written.
//! - [`evaluate`]: detections and calibrations compared with ground truth (rendered sets).
//! - [`stats`]: median and percentiles, one definition for the crate.
//! - [`imageio`]: image loading with checks (any bit depth and format to grey `f32`).
//!
//! ## Conventions
//! Pixel centres at integer coordinates with the top-left pixel's centre at (0, 0); camera frame x right, y down,
//! z forward; transforms named `a_from_b`; metres and radians. The full page is `docs/conventions.md`.
#![deny(missing_docs)]

#[macro_use]
mod simd;

pub mod board;
pub mod calib;
pub mod calibfile;
pub mod camera;
pub mod detect;
pub mod error;
pub mod evaluate;
pub mod formats;
pub mod fsutil;
pub mod geometry;
pub mod imageio;
pub mod imgproc;
pub mod pipeline;
pub mod plot;
pub mod rectify;
pub mod rng;
pub mod stats;
pub mod synth;
pub mod transform;

pub use error::{Error, Result};
