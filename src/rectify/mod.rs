//! Stereo rectification, undistortion / rectification maps and bilinear remap, for cameras of any central model
//! of the registry.
//!
//! - [`stereo`]: the rectification of a pair (Bouguet-style; the `alpha` control, valid regions, `Q`);
//! - [`maps`]: [`UndistortMap`], the source pixel of every pixel of a new pinhole camera (fast `f32` paths of the
//!   models' registry rows, the model's own projection elsewhere);
//! - [`remap`](mod@remap): bilinear sampling through a map.
//!
//! Conventions (`docs/conventions.md`): pixel centres at integers, the top-left pixel's centre at (0, 0);
//! transforms named `a_from_b`. This module imports nothing from the solvers (`calib`).

pub mod maps;
pub mod remap;
pub mod stereo;

pub use maps::UndistortMap;
pub use remap::{remap, remap_into};
pub use stereo::{stereo_rectify, Layout, PixelRect, StereoRectification, BORDER_SAMPLES, MIN_BASELINE_M, MIN_RAY_Z};
