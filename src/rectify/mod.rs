//! Stereo rectification, undistortion / rectification maps and bilinear remap, for cameras of any central model
//! of the registry.
//!
//! - `stereo.rs`: [`stereo_rectify`] and [`stereo_rectify_with`], the rectification of a pair (Bouguet-style; the
//!   `alpha` control or a field of view, valid regions, `Q`; defined below and in `docs/rectify.md`);
//! - `rectified.rs`: [`StereoProjection`] (perspective or longitude-latitude) and [`RectifiedRays`], the rays of a
//!   rectified camera (an [`OutputRays`]), their inverse and the point of a disparity;
//! - `maps.rs`: [`UndistortMap`], the source pixel of every pixel of a new pinhole camera (fast `f32` paths of the
//!   models' registry rows, the model's own projection elsewhere);
//! - `remap.rs`: [`remap`] and [`remap_into`] (`f32` images), [`remap_u8`] and [`remap_u8_into`] (`u8` images),
//!   bilinear sampling through a map;
//! - `view.rs`: [`View`], a virtual camera looking through a real one (perspective, cylindrical,
//!   equirectangular), and [`OutputRays`], what every map is built from;
//! - `tiles.rs`: [`TiledMap`], seed 000's tiled polynomial maps, and [`remap_tiled`] (and [`remap_tiled_u8`]);
//!   `minimax.rs`, their minimax fit (clarabel).
//!
//! This module imports nothing from the solvers (`calib`).
//!
//! Conventions (`docs/conventions.md`): pixel centres at integers, the top-left pixel's centre at (0, 0);
//! transforms named `a_from_b`. The rectified frame of a pair is named `rect`: [`StereoRectification::r1`] is the
//! rotation `rect_from_cam0`, [`StereoRectification::r2`] the rotation `rect_from_cam1` (OpenCV's R1, R2).
//!
//! ## The rectification
//! Given `cam1_from_cam0 = (R, t)` with `R = exp([w]x)`:
//! 1. both cameras are turned by half of the relative rotation into a common middle frame:
//!    `mid_from_cam0 = exp([w/2]x)`, `mid_from_cam1 = exp([-w/2]x)`;
//! 2. the baseline `b` (camera 1's centre seen from camera 0, in the middle frame) is turned onto the nearest of
//!    `+-x` (horizontal pair) or `+-y` (vertical pair) by the smallest rotation `W`;
//! 3. `R1 = W mid_from_cam0`, `R2 = W mid_from_cam1`. Then the two rectified cameras differ by a translation
//!    along one axis only and corresponding points have equal rows (horizontal pair) or columns (vertical pair).
//!
//! Both rectified cameras share one projection, one scale `f` and one centre `c` in
//! `K = [[f, 0, cx], [0, f, cy], [0, 0, 1]]` (square pixels, equal principal points, as OpenCV's
//! `CALIB_ZERO_DISPARITY`): `P1 = K [I | 0]`, `P2 = K [I | -|b| e]` with `e` the baseline axis.
//! - **perspective**: `K` is the pinhole of both, and `Q` maps `(u, v, d, 1)` to homogeneous coordinates of the
//!   point in camera 0's rectified frame, `d = u0 - u1` (horizontal) or `v0 - v1` (vertical);
//! - **equirectangular** (longitude-latitude about the baseline): a row (a column for a vertical pair) is the angle
//!   about the baseline axis, so corresponding points share it over the whole sphere, fisheyes of 180 degrees and
//!   more included; `f` is in pixels per radian, `P1`, `P2` carry `f`, `c` and the baseline as for perspective but
//!   are no projection matrices, and there is no `Q`: the disparity is an angle (`rectified.rs` gives the
//!   definitions and the point of a disparity, [`StereoRectification::reproject`]).
//!
//! The field of view ([`FieldChoice`]): `alpha` (perspective, below), a horizontal field of view in degrees
//! (centred), or, for equirectangular, the field that covers both images. `alpha`'s definition needs each image
//! border to unproject in front of the rectified cameras, which fails for fisheyes: the default of the pipeline
//! ([`FieldChoice::AlphaOrFovDeg`]) then takes [`DEFAULT_PERSPECTIVE_FOV_DEG`]. The valid regions of a rectification
//! chosen by a field of view are sampled ([`VALID_SAMPLES`]): the largest rectangle of output pixels whose rays
//! project into the source image.
//!
//! ## The `alpha` control (exact definition)
//! Each camera's image border (pixel centres `0..W-1`, `0..H-1`, [`BORDER_SAMPLES`] points per side) is
//! unprojected, rotated into `rect` and put on the plane `z = 1`. Its *outer* rectangle is the bounding box of
//! those points; its *inner* rectangle is bounded by the innermost point of each side (largest `x` of the left
//! side, smallest `x` of the right side, likewise for top and bottom). Over the two cameras, `I` is the
//! intersection of the inner rectangles and `O` the union of the outer ones. With an output of `Wo x Ho` pixels:
//! - `alpha = 0`: `f0 = max(Wo / width(I), Ho / height(I))`, centred on `I`'s centre: every output pixel of
//!   both images sees a source pixel (only valid pixels);
//! - `alpha = 1`: `f1 = min(Wo / width(O), Ho / height(O))`, centred on `O`'s centre: every source pixel of both
//!   images is in the output (all source pixels);
//! - in between, `f = (1 - alpha) f0 + alpha f1` and the centre `m = (1 - alpha) centre(I) + alpha centre(O)`;
//!   then `cx = (Wo - 1) / 2 - f m.x`, `cy = (Ho - 1) / 2 - f m.y`.
//!
//! The valid-region rectangles are each camera's inner rectangle in output pixels, clipped to the image.
//!
//! Rectification needs one centre of projection per camera: a camera whose model is not central is refused with
//! [`Error::NotCentral`](crate::Error::NotCentral).

mod maps;
mod minimax;
mod rectified;
mod remap;
mod stereo;
mod tiles;
mod view;

pub use maps::UndistortMap;
pub use rectified::{RectifiedRays, StereoProjection};
pub use remap::{remap, remap_into, remap_u8, remap_u8_into};
pub use stereo::{
    stereo_rectify, stereo_rectify_with, Field, FieldChoice, Layout, PixelRect, RectifyOptions, StereoRectification,
    BORDER_SAMPLES, COVER_SAMPLES, DEFAULT_PERSPECTIVE_FOV_DEG, MIN_BASELINE_M, MIN_RAY_Z, VALID_SAMPLES,
};
pub use tiles::{
    remap_tiled, remap_tiled_into, remap_tiled_u8, remap_tiled_u8_into, TileErrors, TileFit, TileStats, TiledMap,
    MAX_ORDER, ORDERS, TILE_SIZES,
};
pub use view::{OutputRays, Projection, View, MAX_VIEW_SIDE};
