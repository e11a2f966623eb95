//! Post-processing of a rendered view, in the order applied: blur, illumination gradient, noise, quantisation,
//! encoding. Every stage works on the 0..255 scale; 16-bit output multiplies by 257 (as `imageio` divides).

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
use rayon::prelude::*;

use super::rng::Rng;
use crate::error::{Error, Result};
use crate::imageio::GreyImage;

/// The image file format written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// PNG, lossless, 8 or 16 bit grey.
    Png,
    /// JPEG, 8 bit grey, at a quality of 1 to 100.
    Jpeg {
        /// Encoder quality, 1..=100.
        quality: u8,
    },
}

impl OutputFormat {
    /// The name used in files and on the command line (`png`, `jpeg`).
    pub fn name(&self) -> &'static str {
        match self {
            OutputFormat::Png => "png",
            OutputFormat::Jpeg { .. } => "jpeg",
        }
    }
    /// The file extension (`png`, `jpg`).
    pub fn extension(&self) -> &'static str {
        match self {
            OutputFormat::Png => "png",
            OutputFormat::Jpeg { .. } => "jpg",
        }
    }
}

/// Gaussian blur of standard deviation `sigma` pixels: separable, kernel radius `ceil(4 sigma)`, normalised
/// weights sampled from the Gaussian, borders clamped. `sigma <= 0` returns the image unchanged.
pub fn gaussian_blur(img: &GreyImage, sigma: f64) -> GreyImage {
    crate::imgproc::gaussian_blur_radius(img, sigma as f32, BLUR_RADIUS_SIGMAS)
}

/// Kernel radius of the renderer's blur, in standard deviations.
const BLUR_RADIUS_SIGMAS: f32 = 4.0;

/// Multiplies the image by a linear illumination ramp: along the direction `angle` (radians from the `u` axis
/// towards `v`), the factor grows from `1 - strength` at the image's first extreme corner to `1 + strength` at
/// the opposite one, and is 1 at the image centre.
pub fn apply_gradient(img: &mut GreyImage, strength: f64, angle: f64) {
    let (w, h) = (img.width, img.height);
    if strength == 0.0 || w == 0 || h == 0 {
        return;
    }
    let (c, s) = (angle.cos(), angle.sin());
    let (cu, cv) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let half = (c.abs() * cu + s.abs() * cv).max(f64::MIN_POSITIVE);
    img.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, v) in row.iter_mut().enumerate() {
            let t = ((x as f64 - cu) * c + (y as f64 - cv) * s) / half;
            *v = (*v as f64 * (1.0 + strength * t)) as f32;
        }
    });
}

/// A random direction for [`apply_gradient`] from a seed.
pub fn gradient_angle(seed: u64) -> f64 {
    Rng::new(seed).uniform(0.0, std::f64::consts::TAU)
}

/// Adds Gaussian noise of standard deviation `sigma` grey levels, from the generator seeded with `seed`
/// (pixels in row-major order, so the result depends only on the seed and the image size).
pub fn add_noise(img: &mut GreyImage, sigma: f64, seed: u64) {
    if sigma <= 0.0 {
        return;
    }
    let mut rng = Rng::new(seed);
    for v in img.data.iter_mut() {
        *v = (*v as f64 + sigma * rng.normal()) as f32;
    }
}

/// Rounds to 8 bit, clamping to 0..=255.
pub fn quantise_u8(img: &GreyImage) -> Vec<u8> {
    img.data.iter().map(|&v| v.round().clamp(0.0, 255.0) as u8).collect()
}

/// Rounds to 16 bit on the 0..=65535 scale (value times 257), clamping.
pub fn quantise_u16(img: &GreyImage) -> Vec<u16> {
    img.data.iter().map(|&v| (v as f64 * 257.0).round().clamp(0.0, 65535.0) as u16).collect()
}

/// Encodes the image (0..255 scale) as a file's bytes: quantised to `bit_depth` (8 or 16; JPEG takes 8 only).
pub fn encode_image(img: &GreyImage, bit_depth: u8, format: OutputFormat) -> Result<Vec<u8>> {
    encode_raw(img, bit_depth, format).map_err(Error::InvalidArgument)
}

/// [`encode_image`] with the reason as a string, for callers that name the file.
pub(crate) fn encode_raw(img: &GreyImage, bit_depth: u8, format: OutputFormat) -> std::result::Result<Vec<u8>, String> {
    let (w, h) =
        (u32::try_from(img.width).map_err(|e| e.to_string())?, u32::try_from(img.height).map_err(|e| e.to_string())?);
    let mut buf = Vec::new();
    match (format, bit_depth) {
        (OutputFormat::Png, 8) => PngEncoder::new(&mut buf)
            .write_image(&quantise_u8(img), w, h, ExtendedColorType::L8)
            .map_err(|e| format!("cannot encode PNG: {e}"))?,
        (OutputFormat::Png, 16) => {
            // The encoder takes native-endian 16-bit samples and writes them big-endian.
            let bytes: Vec<u8> = quantise_u16(img).iter().flat_map(|v| v.to_ne_bytes()).collect();
            PngEncoder::new(&mut buf)
                .write_image(&bytes, w, h, ExtendedColorType::L16)
                .map_err(|e| format!("cannot encode PNG: {e}"))?
        }
        (OutputFormat::Jpeg { quality }, 8) => JpegEncoder::new_with_quality(&mut buf, quality.clamp(1, 100))
            .write_image(&quantise_u8(img), w, h, ExtendedColorType::L8)
            .map_err(|e| format!("cannot encode JPEG: {e}"))?,
        (OutputFormat::Jpeg { .. }, d) => return Err(format!("JPEG output is 8 bit only, not {d} bit")),
        (_, d) => return Err(format!("bit depth {d} is not supported (8 or 16)")),
    }
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_spans_the_requested_factors() {
        let mut img = GreyImage::new(31, 21, 100.0);
        apply_gradient(&mut img, 0.2, 0.0);
        assert!((img.at(0, 5) - 80.0).abs() < 1e-4);
        assert!((img.at(30, 5) - 120.0).abs() < 1e-4);
        assert!((img.at(15, 0) - 100.0).abs() < 1e-4);
        let mut img = GreyImage::new(31, 21, 100.0);
        apply_gradient(&mut img, 0.2, 0.7);
        let (lo, hi) = img.data.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((lo - 80.0).abs() < 1e-3 && (hi - 120.0).abs() < 1e-3, "{lo} {hi}");
    }

    #[test]
    fn quantisation_rounds_and_clamps() {
        let img = GreyImage { width: 4, height: 1, data: vec![-3.0, 12.49, 12.5, 300.0] };
        assert_eq!(quantise_u8(&img), vec![0, 12, 13, 255]);
        assert_eq!(quantise_u16(&img), vec![0, 3210, 3213, 65535]);
    }

    #[test]
    fn encodings_decode_back() {
        let img = GreyImage { width: 3, height: 2, data: vec![0.0, 40.0, 110.0, 210.0, 255.0, 7.6] };
        for depth in [8u8, 16] {
            let bytes = encode_image(&img, depth, OutputFormat::Png).unwrap();
            let back = crate::imageio::to_grey(&image::load_from_memory(&bytes).unwrap());
            for (a, b) in img.data.iter().zip(&back.data) {
                assert!((a - b).abs() <= if depth == 8 { 0.5 } else { 0.002 }, "{depth}: {a} {b}");
            }
        }
        assert!(encode_image(&img, 8, OutputFormat::Jpeg { quality: 95 }).is_ok());
        assert!(encode_image(&img, 16, OutputFormat::Jpeg { quality: 95 }).is_err());
        assert!(encode_image(&img, 12, OutputFormat::Png).is_err());
    }
}
