//! Image filters shared by the detector and the renderer.

use crate::imageio::GreyImage;

/// Kernel radius of the detector's Gaussian, in standard deviations.
pub const DETECT_RADIUS_SIGMAS: f32 = 3.0;

/// A normalised 1-D Gaussian kernel of standard deviation `sigma`, sampled out to `radius_sigmas` deviations.
pub fn gaussian_kernel(sigma: f32, radius_sigmas: f32) -> Vec<f32> {
    let r = (radius_sigmas * sigma).ceil().max(1.0) as i32;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Separable Gaussian smoothing with clamped borders, kernel out to [`DETECT_RADIUS_SIGMAS`]. `sigma <= 0`
/// returns a copy.
pub fn gaussian_blur(img: &GreyImage, sigma: f32) -> GreyImage {
    gaussian_blur_radius(img, sigma, DETECT_RADIUS_SIGMAS)
}

simd_dispatch!(
    /// Separable Gaussian smoothing with clamped borders and a kernel out to `radius_sigmas` deviations (compiled
    /// for AVX2 too, chosen at run time; the same operations, so the same result to the bit).
    pub fn gaussian_blur_radius(img: &GreyImage, sigma: f32, radius_sigmas: f32) -> GreyImage = gaussian_blur_body
);

/// [`gaussian_blur_radius`].
#[inline(always)]
fn gaussian_blur_body(img: &GreyImage, sigma: f32, radius_sigmas: f32) -> GreyImage {
    if !(sigma > 0.0 && sigma.is_finite()) || img.width == 0 || img.height == 0 {
        return img.clone();
    }
    let k = gaussian_kernel(sigma, radius_sigmas);
    let r = (k.len() / 2) as isize;
    let (w, h) = (img.width, img.height);
    let mut tmp = vec![0.0f32; w * h];
    // Horizontal pass.
    let ru = r as usize;
    let mut padded = vec![0.0f32; w + 2 * ru];
    for y in 0..h {
        let row = &img.data[y * w..(y + 1) * w];
        padded[ru..ru + w].copy_from_slice(row);
        let (first, last) = (row[0], row[w - 1]);
        padded[..ru].fill(first);
        padded[ru + w..].fill(last);
        // Tap by tap, so that the inner loop runs along memory and vectorises.
        let out = &mut tmp[y * w..(y + 1) * w];
        for (i, kv) in k.iter().enumerate() {
            for (o, s) in out.iter_mut().zip(&padded[i..i + w]) {
                *o += kv * s;
            }
        }
    }
    // Vertical pass, row by row so the inner loop runs along memory.
    let mut data = vec![0.0f32; w * h];
    for y in 0..h {
        let out = &mut data[y * w..(y + 1) * w];
        for (i, kv) in k.iter().enumerate() {
            let yy = (y as isize + i as isize - r).clamp(0, h as isize - 1) as usize;
            let src = &tmp[yy * w..(yy + 1) * w];
            for (o, s) in out.iter_mut().zip(src) {
                *o += kv * s;
            }
        }
    }
    GreyImage { width: w, height: h, data }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_blur_equals_the_portable_one_to_the_bit() {
        let mut img = GreyImage::new(101, 37, 0.0);
        for (i, v) in img.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 251) as f32 * 0.73;
        }
        for sigma in [0.4, 1.0, 1.5, 3.7] {
            let a = gaussian_blur_radius(&img, sigma, DETECT_RADIUS_SIGMAS);
            let b = gaussian_blur_body(&img, sigma, DETECT_RADIUS_SIGMAS);
            assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.to_bits() == y.to_bits()), "sigma {sigma}");
        }
    }
}
