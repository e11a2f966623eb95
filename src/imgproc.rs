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

/// Separable Gaussian smoothing with clamped borders and a kernel out to `radius_sigmas` deviations (compiled
/// for AVX2 too, chosen at run time; the same operations, so the same result to the bit).
pub fn gaussian_blur_radius(img: &GreyImage, sigma: f32, radius_sigmas: f32) -> GreyImage {
    gaussian_blur_into(img, sigma, radius_sigmas, &mut Vec::new(), Vec::new())
}

simd_dispatch!(
    /// [`gaussian_blur_radius`] into the buffers `tmp` (the horizontal pass) and `out` (the result's pixels),
    /// whatever they held: a caller that filters many images of one size reuses them and allocates nothing.
    pub fn gaussian_blur_into(img: &GreyImage, sigma: f32, radius_sigmas: f32, tmp: &mut Vec<f32>, out: Vec<f32>) -> GreyImage = gaussian_blur_body
);

/// [`gaussian_blur_into`].
#[inline(always)]
fn gaussian_blur_body(img: &GreyImage, sigma: f32, radius_sigmas: f32, tmp: &mut Vec<f32>, out: Vec<f32>) -> GreyImage {
    let (w, h) = (img.width, img.height);
    let mut data = out;
    data.clear();
    if !(sigma > 0.0 && sigma.is_finite()) || w == 0 || h == 0 {
        data.extend_from_slice(&img.data);
        return GreyImage { width: w, height: h, data };
    }
    let k = gaussian_kernel(sigma, radius_sigmas);
    let r = (k.len() / 2) as isize;
    tmp.clear();
    tmp.resize(w * h, 0.0);
    // Horizontal pass, on a copy of each row padded by its border values.
    let ru = r as usize;
    let mut padded = vec![0.0f32; w + 2 * ru];
    for (row, out) in img.data.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
        padded[ru..ru + w].copy_from_slice(row);
        let (first, last) = (row[0], row[w - 1]);
        padded[..ru].fill(first);
        padded[ru + w..].fill(last);
        convolve(&k, |t, x| &padded[x + t..], out);
    }
    // Vertical pass: output row y from rows y - r ..= y + r (clamped).
    data.resize(w * h, 0.0);
    for (y, out) in data.chunks_exact_mut(w).enumerate() {
        let row = |t: usize| (y as isize + t as isize - r).clamp(0, h as isize - 1) as usize * w;
        convolve(&k, |t, x| &tmp[row(t) + x..], out);
    }
    GreyImage { width: w, height: h, data }
}

/// Outputs of [`convolve`] computed together, in registers: eight vectors of eight, so that eight independent
/// sums hide the latency of the additions.
const BLOCK: usize = 64;

/// `out[x] = sum_t k[t] src(t, x)[0]`, where `src(t, x)` is the input tap `t` of output `x` followed by those of
/// the outputs after it; the taps added in order from 0, so the result is the same to the bit whatever the block
/// size or the instruction set. Blocks of [`BLOCK`] outputs are summed in registers and written once.
#[inline(always)]
fn convolve<'a>(k: &[f32], src: impl Fn(usize, usize) -> &'a [f32], out: &mut [f32]) {
    let mut x = 0;
    let mut blocks = out.chunks_exact_mut(BLOCK);
    for o in &mut blocks {
        let mut acc = [0.0f32; BLOCK];
        for (t, &kv) in k.iter().enumerate() {
            // A fixed-size array, so that the lanes' sums vectorise.
            if let Some(s) = src(t, x).first_chunk::<BLOCK>() {
                for (a, v) in acc.iter_mut().zip(s) {
                    *a += kv * v;
                }
            }
        }
        o.copy_from_slice(&acc);
        x += BLOCK;
    }
    for (i, o) in blocks.into_remainder().iter_mut().enumerate() {
        let mut acc = 0.0f32;
        for (t, &kv) in k.iter().enumerate() {
            acc += kv * src(t, x + i)[0];
        }
        *o = acc;
    }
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
            let b = gaussian_blur_body(&img, sigma, DETECT_RADIUS_SIGMAS, &mut Vec::new(), vec![1.0; 3]);
            assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.to_bits() == y.to_bits()), "sigma {sigma}");
        }
    }

    /// The blocked convolution against the plain sum, tap by tap in the same order (as the filter was first
    /// written): equal to the bit, borders included, on widths with and without a remainder of blocks.
    #[test]
    fn blur_equals_the_tap_by_tap_sum_to_the_bit() {
        for (w, h) in [(101, 37), (32, 5), (7, 40)] {
            let mut img = GreyImage::new(w, h, 0.0);
            for (i, v) in img.data.iter_mut().enumerate() {
                *v = ((i * 7919) % 251) as f32 * 0.73;
            }
            for sigma in [0.4f32, 1.5, 3.7] {
                let k = gaussian_kernel(sigma, DETECT_RADIUS_SIGMAS);
                let r = (k.len() / 2) as isize;
                let at = |d: &[f32], x: isize, y: isize| {
                    d[y.clamp(0, h as isize - 1) as usize * w + x.clamp(0, w as isize - 1) as usize]
                };
                let mut tmp = vec![0.0f32; w * h];
                for y in 0..h as isize {
                    for x in 0..w as isize {
                        let mut acc = 0.0f32;
                        for (t, kv) in k.iter().enumerate() {
                            acc += kv * at(&img.data, x + t as isize - r, y);
                        }
                        tmp[y as usize * w + x as usize] = acc;
                    }
                }
                let b = gaussian_blur(&img, sigma);
                for y in 0..h as isize {
                    for x in 0..w as isize {
                        let mut acc = 0.0f32;
                        for (t, kv) in k.iter().enumerate() {
                            acc += kv * at(&tmp, x, y + t as isize - r);
                        }
                        assert_eq!(
                            acc.to_bits(),
                            b.data[y as usize * w + x as usize].to_bits(),
                            "{w}x{h} sigma {sigma}"
                        );
                    }
                }
            }
        }
    }
}
