//! # rigcal-pose: pose estimators that read rigcal calibration files
//!
//! A consumer of rigcal (`docs/architecture.md`): it uses only rigcal's public API, the calibration file
//! ([`rigcal::calibfile`]), the camera models ([`rigcal::camera`]: project and unproject through any registered
//! model), image loading ([`rigcal::imageio`]), rigid transforms in their file form ([`rigcal::transform`]),
//! atomic writes ([`rigcal::fsutil`]) and, for renders with ground truth, the renderer's planar targets, blur and
//! noise ([`rigcal::synth`]). `docs/pose.md` is the user's page.
//!
//! The shared machinery, one copy each:
//! - [`edges`]: blobs of a thresholded image and their sub-pixel edge points;
//! - [`ellipse`]: the direct least-squares ellipse fit (Fitzgibbon in Halir and Flusser's stable form);
//! - [`circle`]: a circle's image as a conic in normalised coordinates through the camera model, and the two
//!   poses of a circle of known radius from it;
//! - [`render`]: renders of circular targets through any camera model, with exact ground truth; [`scene`]:
//!   the seeds' scenes (seed 000's 180-degree fisheye looking down at the two circles, seed 003's
//!   equiangular camera and LED ring, seed 001's cameras and coded target).
//!
//! The estimators: [`coded_target`] (seed 001, chapter 4), [`two_circles`] (seed 000, section 5), [`led_ring`]
//! (seed 003, section 2). [`target`] reads target files, [`run`] runs an estimator over images and writes
//! `poses.json`.
#![deny(missing_docs)]
// `if !(x > 0.0)` is deliberate throughout: a NaN falls on the refusing side.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cable;
pub mod circle;
pub mod coded_target;
pub mod edges;
pub mod ellipse;
pub mod error;
pub mod led_ring;
pub mod pipe;
pub mod pipe_scene;
pub mod pipe_track;
pub mod render;
pub mod run;
pub mod scene;
pub mod target;
pub mod two_circles;

pub use error::{PoseError, Result};
