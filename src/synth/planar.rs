//! Rendering of any planar target given by its intensity at each point of its plane, through any camera model.
//!
//! The checkerboard renderer ([`super::raster`]) integrates pixels exactly over polygons; a target made of curves
//! (discs, rings, dots: the pose estimators' targets) is given instead by a [`PlanarPattern`], its intensity at
//! each point `(x, y, 0)` of the target frame, and each pixel is the average of the pattern over a regular grid
//! of `n x n` sub-pixel samples, each unprojected through the camera model and intersected with the plane `z = 0`.
//! The geometry is exact (the camera's own `unproject`); the area integral is the sample mean, whose error on a
//! pixel cut by an edge is at most `1 / n` of the contrast and averages out along an edge.
//!
//! Speed: the pixel-corner lattice is cast once; a pixel whose four corners and centre see the same value takes
//! it without sub-sampling. So a pattern detail that fits between a pixel's corners and centre (smaller than
//! about half a pixel) can be missed: the patterns rendered this way must have details larger than a pixel.
//! Rows are rendered in parallel. Blur and noise are the renderer's own ([`super::post::gaussian_blur`],
//! [`super::post::add_noise`]), applied to the result.

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::raster::{RayCaster, MAX_SUBSAMPLES};
use crate::camera::Camera;
use crate::imageio::GreyImage;

/// A planar target: its intensity (on the 0..255 scale) at each point of its plane.
pub trait PlanarPattern: Sync {
    /// The intensity at the point `(x, y, 0)` of the target frame, metres.
    fn value(&self, x: f64, y: f64) -> f64;
}

impl<F: Fn(f64, f64) -> f64 + Sync> PlanarPattern for F {
    fn value(&self, x: f64, y: f64) -> f64 {
        self(x, y)
    }
}

/// Renders a planar target as the camera sees it, before blur and noise.
///
/// `cam_from_target` takes target points into the camera frame; the target lies in its plane `z = 0`. Pixels
/// (or sub-pixel samples) whose rays miss the plane in front of the camera, or where the model has no inverse,
/// get `background`. `subsamples` (samples per pixel side on the pixels cut by an edge) is clamped to `1..=16`.
/// The image has the camera's size.
pub fn render_planar(
    camera: &Camera,
    cam_from_target: &Isometry3<f64>,
    pattern: &dyn PlanarPattern,
    background: f64,
    subsamples: u32,
) -> GreyImage {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut out = GreyImage::new(w, h, background as f32);
    if w == 0 || h == 0 {
        return out;
    }
    let n = subsamples.clamp(1, MAX_SUBSAMPLES) as usize;
    let caster = RayCaster::new(camera, cam_from_target);
    let value_at = |u: f64, v: f64| -> f64 {
        let p = caster.hit(u, v);
        if p[0].is_finite() {
            pattern.value(p[0], p[1])
        } else {
            background
        }
    };
    // Values at the pixel corners.
    let lw = w + 1;
    let mut lattice = vec![0.0f64; lw * (h + 1)];
    lattice.par_chunks_mut(lw).enumerate().for_each(|(j, row)| {
        for (i, p) in row.iter_mut().enumerate() {
            *p = value_at(i as f64 - 0.5, j as f64 - 0.5);
        }
    });
    let lattice = &lattice;
    out.data.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        for (i, o) in row.iter_mut().enumerate() {
            let c = [
                lattice[j * lw + i],
                lattice[j * lw + i + 1],
                lattice[(j + 1) * lw + i],
                lattice[(j + 1) * lw + i + 1],
            ];
            let centre = value_at(i as f64, j as f64);
            if c.iter().all(|&x| x == centre) {
                *o = centre as f32;
                continue;
            }
            let mut acc = 0.0;
            for b in 0..n {
                let v = j as f64 - 0.5 + (b as f64 + 0.5) / n as f64;
                for a in 0..n {
                    let u = i as f64 - 0.5 + (a as f64 + 0.5) / n as f64;
                    acc += value_at(u, v);
                }
            }
            *o = (acc / (n * n) as f64) as f32;
        }
    });
    out
}
