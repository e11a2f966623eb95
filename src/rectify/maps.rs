//! Undistortion and rectification maps: for every pixel of a new pinhole camera, the source pixel it sees.
//!
//! The map asks the model's registry row for its fast `f32` projection ([`crate::camera::FastProjection`]),
//! which decides most pixels of an output row in one vectorised pass; the pixels it leaves (near the edge of the
//! model's one-to-one domain), and every pixel of a model without a fast path, go through [`Camera::project`].

use nalgebra::{Matrix3, Vector3};

use super::stereo::require_central;
use super::view::OutputRays;
use crate::camera::Camera;
use crate::error::{Error, Result};

/// For every output pixel, the source pixel to sample (row-major); NaN where the output ray does not project
/// into the source model.
#[derive(Clone, Debug, PartialEq)]
pub struct UndistortMap {
    /// Output width, pixels.
    pub width: usize,
    /// Output height, pixels.
    pub height: usize,
    /// Source column of each output pixel.
    pub map_x: Vec<f32>,
    /// Source row of each output pixel.
    pub map_y: Vec<f32>,
}

impl UndistortMap {
    /// The map of a source camera seen through a new pinhole `new_k` (3x3, no skew needed but allowed) rotated by
    /// `new_from_cam`: output pixel `p` samples `project(new_from_cam^T K^-1 (p, 1))`. Built in parallel over rows.
    /// The source model must be central ([`Error::NotCentral`] otherwise): a pinhole's ray is a direction from
    /// one centre.
    pub fn new(
        source: &Camera,
        new_k: &Matrix3<f64>,
        new_from_cam: &Matrix3<f64>,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let k_inv = new_k
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .ok_or_else(|| Error::InvalidArgument("the new camera matrix is not invertible".into()))?;
        // Output pixel -> ray in the source camera: one matrix.
        Self::for_rays(source, &Pinhole { m: new_from_cam.transpose() * k_inv, width, height })
    }

    /// The map of any output of rays (a [`crate::rectify::View`], a rectified camera): output pixel `(u, v)`
    /// samples `project(rays.ray(u, v))`. Pinhole outputs ([`OutputRays::linear`]) use the model's fast `f32` row
    /// path; the others project every pixel through the model. Parallel over rows.
    pub fn for_rays(source: &Camera, rays: &dyn OutputRays) -> Result<Self> {
        Self::build(source, rays, true)
    }

    /// The exact map: every output pixel projected through [`Camera::project`] in `f64` (rounded to `f32` when
    /// stored), without the fast paths. The reference the tiled maps are measured against. Parallel over rows.
    pub fn exact(source: &Camera, rays: &dyn OutputRays) -> Result<Self> {
        Self::build(source, rays, false)
    }

    fn build(source: &Camera, rays: &dyn OutputRays, fast_paths: bool) -> Result<Self> {
        require_central(source, "source", "an undistortion map")?;
        let (width, height) = rays.size();
        if width == 0 || height == 0 {
            return Err(Error::InvalidArgument(format!("map size {width}x{height} has no pixels")));
        }
        let (w, h) = (width as usize, height as usize);
        if w.checked_mul(h).is_none_or(|n| n > isize::MAX as usize / 4) {
            return Err(Error::InvalidArgument(format!("map size {width}x{height} is too large")));
        }
        let linear = rays.linear();
        let fast = if fast_paths && linear.is_some() { source.fast_f32() } else { None };
        let project = |r: Option<Vector3<f64>>| {
            r.and_then(|r| source.project(&r)).map_or((f32::NAN, f32::NAN), |p| (p.x as f32, p.y as f32))
        };
        let (mut map_x, mut map_y) = (Vec::new(), Vec::new());
        crate::simd::par_rows([&mut map_x, &mut map_y], w, h, |row, [mx, my]| {
            let Some(m) = linear else {
                for (col, (x, y)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
                    (*x, *y) = project(rays.ray(col as f64, row as f64));
                }
                return;
            };
            let base = m * Vector3::new(0.0, row as f64, 1.0);
            let step = m.column(0).into_owned();
            // The fast path decides most pixels in one pass the compiler can vectorise; the rest (near the edge
            // of the model's one-to-one domain, or another model) go through the model.
            let undecided = match fast.as_deref() {
                Some(f) => f.project_row(&base, &step, mx, my),
                None => true,
            };
            if undecided {
                for (col, (x, y)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
                    if fast.is_some() && !x.is_nan() {
                        continue;
                    }
                    let r = base + step * col as f64;
                    if fast.as_ref().is_some_and(|f| f.decided_none(&r)) {
                        continue;
                    }
                    (*x, *y) = project(Some(r));
                }
            }
        });
        Ok(Self { width: w, height: h, map_x, map_y })
    }

    /// Bytes held by the two arrays.
    pub fn memory_bytes(&self) -> usize {
        (self.map_x.len() + self.map_y.len()) * std::mem::size_of::<f32>()
    }
}

/// A pinhole output: rays `m (u, v, 1)`.
struct Pinhole {
    m: Matrix3<f64>,
    width: u32,
    height: u32,
}

impl OutputRays for Pinhole {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn ray(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        Some(self.m * Vector3::new(u, v, 1.0))
    }
    fn linear(&self) -> Option<Matrix3<f64>> {
        Some(self.m)
    }
}
