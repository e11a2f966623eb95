//! Image filters used by the detector: separable Gaussian smoothing, 2x downsampling and the saddle response.

use crate::imageio::GreyImage;

/// Kernel radius of a Gaussian in standard deviations.
const GAUSS_RADIUS_SIGMAS: f32 = 3.0;

/// A normalised 1-D Gaussian kernel of standard deviation `sigma`.
pub fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    let r = (GAUSS_RADIUS_SIGMAS * sigma).ceil().max(1.0) as i32;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Separable Gaussian smoothing with clamped borders. `sigma <= 0` returns a copy.
pub fn gaussian_blur(img: &GreyImage, sigma: f32) -> GreyImage {
    if sigma <= 0.0 {
        return img.clone();
    }
    let k = gaussian_kernel(sigma);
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

/// Halves the image by averaging 2x2 blocks. Pixel `i` of the result has its centre at `2 i + 0.5` in the input.
pub fn downsample2(img: &GreyImage) -> GreyImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        let r0 = &img.data[2 * y * img.width..2 * y * img.width + 2 * w];
        let r1 = &img.data[(2 * y + 1) * img.width..(2 * y + 1) * img.width + 2 * w];
        data.extend(r0.chunks_exact(2).zip(r1.chunks_exact(2)).map(|(a, b)| 0.25 * (a[0] + a[1] + b[0] + b[1])));
    }
    GreyImage { width: w, height: h, data }
}

/// The saddle response `Ixy^2 - Ixx Iyy` (minus the Hessian determinant) of a smoothed image: large and positive
/// at X-junctions (for `I = k (n1.p)(n2.p)` it is `k^2 sin^2` of the angle between the lines), near zero on edges and
/// flat areas, negative on blobs. Zero on the one-pixel border.
pub fn saddle_response(s: &GreyImage) -> Vec<f32> {
    let (w, h) = (s.width, s.height);
    let mut r = vec![0.0f32; w * h];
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
                if x * y > 0.0 { 200.0 } else { 50.0 }
            })
            .collect();
        let s = gaussian_blur(&GreyImage { width: w, height: h, data }, 1.5);
        let r = saddle_response(&s);
        let best = (0..w * h).max_by(|&a, &b| r[a].total_cmp(&r[b])).unwrap();
        let (bx, by) = (best % w, best / w);
        assert!((bx as i32 - 20).abs() <= 1 && (by as i32 - 20).abs() <= 1, "peak at {bx},{by}");
    }
}
