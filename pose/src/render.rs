//! Renders of circular targets with exact ground truth, through any registered camera model.
//!
//! A target is a set of discs on a plane ([`Discs`], a [`rigcal::synth::PlanarPattern`]), drawn by rigcal's
//! planar renderer ([`rigcal::synth::render_planar`]: each pixel the mean over sub-pixel samples unprojected
//! through the camera and intersected with the target's plane), then blurred and given noise by the renderer's
//! own [`rigcal::synth::gaussian_blur`] and [`rigcal::synth::add_noise`]. The ground truth is the pose given.

use nalgebra::{Isometry3, Vector2};
use rigcal::camera::Camera;
use rigcal::imageio::GreyImage;
use rigcal::synth::{add_noise, gaussian_blur, render_planar, PlanarPattern};

use crate::error::{PoseError, Result};
use crate::target::{CodedTarget, TwoCirclesTarget};

/// Discs on a plane: each `(centre, radius, intensity)` in the target frame (metres), over a plane of
/// intensity `plane` that extends `extent` metres from the origin (beyond it, the background).
#[derive(Clone, Debug, PartialEq)]
pub struct Discs {
    /// The discs; a point in several takes the first's intensity.
    pub discs: Vec<(Vector2<f64>, f64, f64)>,
    /// The plane's intensity.
    pub plane: f64,
    /// The plane's half width, metres (a square about the origin).
    pub extent: f64,
    /// Intensity beyond the plane.
    pub background: f64,
}

impl PlanarPattern for Discs {
    fn value(&self, x: f64, y: f64) -> f64 {
        for (c, r, v) in &self.discs {
            let (dx, dy) = (x - c.x, y - c.y);
            if dx * dx + dy * dy <= r * r {
                return *v;
            }
        }
        if x.abs() <= self.extent && y.abs() <= self.extent {
            self.plane
        } else {
            self.background
        }
    }
}

impl Discs {
    /// Seed 000's two circles in their target frame (big at the origin, small on `+x`), bright on a dark plane.
    pub fn two_circles(target: &TwoCirclesTarget, circles: f64, plane: f64, extent: f64, background: f64) -> Self {
        Discs {
            discs: vec![
                (Vector2::zeros(), target.big_radius, circles),
                (Vector2::new(target.spacing, 0.0), target.small_radius, circles),
            ],
            plane,
            extent,
            background,
        }
    }
}

impl Discs {
    /// Seed 001's coded target in its frame: the white inner disc and the white code dots (`white`) on the black
    /// disc (`black`), on a white sheet (`white`) of half width `extent` metres, `background` beyond.
    pub fn coded_target(target: &CodedTarget, black: f64, white: f64, extent: f64, background: f64) -> Self {
        let mut discs = vec![(Vector2::zeros(), target.inner_radius, white)];
        for k in target.dots() {
            let c = target.slot_centre(k);
            discs.push((Vector2::new(c[0], c[1]), target.dot_radius, white));
        }
        discs.push((Vector2::zeros(), target.outer_radius, black));
        Discs { discs, plane: white, extent, background }
    }
}

/// The image after an 8-bit JPEG encoding at `quality` (1 to 100) and its decoding, through rigcal's encoder
/// ([`rigcal::synth::encode_image`], the one `rigcal synth` writes with); values rounded and clamped to 0..255.
pub fn jpeg_roundtrip(img: &GreyImage, quality: u8) -> Result<GreyImage> {
    let bytes = rigcal::synth::encode_image(img, 8, rigcal::synth::OutputFormat::Jpeg { quality })?;
    let decoded = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .map_err(|e| PoseError::Rigcal(rigcal::Error::InvalidArgument(format!("cannot decode the JPEG: {e}"))))?;
    Ok(rigcal::imageio::to_grey(&decoded))
}

/// How a render looks after the geometry: sub-pixel samples, blur, noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Samples per pixel side on pixels cut by an edge.
    pub subsamples: u32,
    /// Gaussian blur sigma, pixels (0: none).
    pub blur: f64,
    /// Gaussian noise sigma, grey levels (0: none).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// Renders a planar pattern through the camera at `cam_from_target`, then blur and noise.
pub fn render(
    camera: &Camera,
    cam_from_target: &Isometry3<f64>,
    pattern: &dyn PlanarPattern,
    background: f64,
    look: &Look,
) -> GreyImage {
    let img = render_planar(camera, cam_from_target, pattern, background, look.subsamples);
    let mut img = if look.blur > 0.0 { gaussian_blur(&img, look.blur) } else { img };
    add_noise(&mut img, look.noise, look.seed);
    img
}
