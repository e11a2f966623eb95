//! Image filters used by the detector: separable Gaussian smoothing, 2x downsampling and the saddle response.

use crate::imageio::GreyImage;
pub use crate::imgproc::gaussian_blur;

/// Halves the image by averaging 2x2 blocks. Pixel `i` of the result has its centre at `2 i + 0.5` in the input.
pub fn downsample2(img: &GreyImage) -> GreyImage {
    downsample2_into(img, Vec::new())
}

simd_dispatch!(
    /// [`downsample2`] into the buffer `out`, whatever it held.
    pub fn downsample2_into(img: &GreyImage, out: Vec<f32>) -> GreyImage = downsample2_body
);

/// [`downsample2`]: the two rows' pairs summed first (as the first version did), so the result is the same to the
/// bit with or without AVX2.
#[inline(always)]
fn downsample2_body(img: &GreyImage, out: Vec<f32>) -> GreyImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut data = out;
    data.clear();
    data.resize(w * h, 0.0);
    for (y, out) in data.chunks_exact_mut(w.max(1)).enumerate().take(h) {
        let r0 = &img.data[2 * y * img.width..][..2 * w];
        let r1 = &img.data[(2 * y + 1) * img.width..][..2 * w];
        for (i, o) in out.iter_mut().enumerate() {
            *o = 0.25 * (r0[2 * i] + r0[2 * i + 1] + r1[2 * i] + r1[2 * i + 1]);
        }
    }
    GreyImage { width: w, height: h, data }
}

/// The saddle response `Ixy^2 - Ixx Iyy` (minus the Hessian determinant) of a smoothed image: large and positive
/// at X-junctions (for `I = k (n1.p)(n2.p)` it is `k^2 sin^2` of the angle between the lines), near zero on edges and
/// flat areas, negative on blobs. Zero on the one-pixel border.
pub fn saddle_response(s: &GreyImage) -> Vec<f32> {
    saddle_response_into(s, Vec::new())
}

/// [`saddle_response`] into the buffer `out`, whatever it held.
pub fn saddle_response_into(s: &GreyImage, out: Vec<f32>) -> Vec<f32> {
    let (w, h) = (s.width, s.height);
    let mut r = out;
    r.clear();
    r.resize(w * h, 0.0);
    if w < 3 || h < 3 {
        return r;
    }
    for y in 1..h - 1 {
        let up = &s.data[(y - 1) * w..y * w];
        let mid = &s.data[y * w..(y + 1) * w];
        let dn = &s.data[(y + 1) * w..(y + 2) * w];
        let out = &mut r[y * w..(y + 1) * w];
        for x in 1..w - 1 {
            let ixx = mid[x + 1] - 2.0 * mid[x] + mid[x - 1];
            let iyy = dn[x] - 2.0 * mid[x] + up[x];
            let ixy = 0.25 * (dn[x + 1] - dn[x - 1] - up[x + 1] + up[x - 1]);
            out[x] = ixy * ixy - ixx * iyy;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_preserves_mean_and_constant() {
        let mut img = GreyImage::new(40, 30, 7.0);
        assert!(gaussian_blur(&img, 1.5).data.iter().all(|v| (v - 7.0).abs() < 1e-4));
        img.data[15 * 40 + 20] = 107.0;
        let b = gaussian_blur(&img, 1.5);
        let sum: f32 = b.data.iter().map(|v| v - 7.0).sum();
        assert!((sum - 100.0).abs() < 1e-2, "{sum}");
    }

    #[test]
    fn saddle_response_peaks_at_an_x_junction() {
        let (w, h) = (41usize, 41usize);
        let data = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32 - 20.0, (i / w) as f32 - 20.0);
                if x * y > 0.0 {
                    200.0
                } else {
                    50.0
                }
            })
            .collect();
        let s = gaussian_blur(&GreyImage { width: w, height: h, data }, 1.5);
        let r = saddle_response(&s);
        let best = (0..w * h).max_by(|&a, &b| r[a].total_cmp(&r[b])).unwrap();
        let (bx, by) = (best % w, best / w);
        assert!((bx as i32 - 20).abs() <= 1 && (by as i32 - 20).abs() <= 1, "peak at {bx},{by}");
    }
}
