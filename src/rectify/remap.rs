//! Bilinear remap of a grey image through a map ([`UndistortMap`]): scalar code that vectorises, and AVX2 gathers
//! where the CPU has them.

use std::mem::MaybeUninit;

use super::maps::UndistortMap;
use crate::imageio::GreyImage;

/// Samples `src` at every map position with bilinear interpolation; positions outside the source image's area
/// (`[-0.5, W - 0.5] x [-0.5, H - 0.5]`, the edge pixels extended by half a pixel) or NaN give `border`.
/// Parallel over rows. A map whose arrays do not hold `width * height` values gives an all-border image.
pub fn remap(src: &GreyImage, map: &UndistortMap, border: f32) -> GreyImage {
    let mut out = GreyImage { width: 0, height: 0, data: Vec::new() };
    remap_into(src, map, border, &mut out);
    out
}

/// [`remap`] into `out`, reusing its buffer (resized to the map's size): for rectifying a stream of frames
/// without allocating each time.
pub fn remap_into(src: &GreyImage, map: &UndistortMap, border: f32, out: &mut GreyImage) {
    let n = map.width * map.height;
    out.width = map.width;
    out.height = map.height;
    if n == 0 || map.map_x.len() != n || map.map_y.len() != n {
        // A map whose arrays do not match its size (built by hand): nothing to sample.
        out.data.clear();
        out.data.resize(n, border);
        return;
    }
    if src.width < 2 || src.height < 2 {
        out.data.clear();
        out.data.resize(n, border);
        // Too small to interpolate: nearest pixel.
        for ((o, &x), &y) in out.data.iter_mut().zip(&map.map_x).zip(&map.map_y) {
            *o = border;
            if src.width > 0 && x >= -0.5 && x <= src.width as f32 - 0.5 && y >= -0.5 && y <= src.height as f32 - 0.5 {
                *o = src.at(
                    (x.round().max(0.0) as usize).min(src.width - 1),
                    (y.round().max(0.0) as usize).min(src.height - 1),
                );
            }
        }
        return;
    }
    let (mx, my) = (&map.map_x, &map.map_y);
    let w = map.width;
    remap_rows_with(src, w, map.height, border, out, |row, _, _| {
        Some((&mx[row * w..(row + 1) * w], &my[row * w..(row + 1) * w]))
    });
}

/// Bilinear remap of `src` into a `width x height` output whose map rows come from `map_row(row, mx, my)`: a
/// dense map's rows (returned as slices of the map), or a tiled map evaluated on the fly into the scratch rows
/// `mx`, `my` (each `width` long; it then returns `None`). Parallel over rows, with one scratch pair of rows per
/// thread. The caller has checked the map; a source below 2x2 pixels gives the border.
pub(crate) fn remap_rows_with<'m, F>(
    src: &GreyImage,
    width: usize,
    height: usize,
    border: f32,
    out: &mut GreyImage,
    map_row: F,
) where
    F: Fn(usize, &mut [f32], &mut [f32]) -> Option<(&'m [f32], &'m [f32])> + Sync + Send,
{
    out.width = width;
    out.height = height;
    if src.width < 2 || src.height < 2 {
        out.data.clear();
        out.data.resize(width * height, border);
        return;
    }
    let data = &src.data[..];
    let lim = RemapLimits::new(src.width, src.height);
    thread_local! {
        static SCRATCH: std::cell::RefCell<(Vec<f32>, Vec<f32>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
    }
    // SAFETY: remap_row writes every value of the row it is given.
    unsafe {
        crate::simd::par_rows_uninit(&mut out.data, width, height, |row, line| {
            SCRATCH.with_borrow_mut(|(mx, my)| {
                mx.resize(width, 0.0);
                my.resize(width, 0.0);
                match map_row(row, mx, my) {
                    Some((x, y)) => remap_row(data, &lim, x, y, line, border),
                    None => remap_row(data, &lim, mx, my, line, border),
                }
            })
        })
    };
}

/// Where map positions fall in a source image of at least 2x2 pixels, for bilinear sampling.
#[derive(Clone, Copy)]
struct RemapLimits {
    sw: usize,
    /// Last column / row a top-left neighbour may take (one short of the last, so that its right and lower
    /// neighbours exist; the weight of the missing one is then 1 or 0 exactly).
    x0max: f32,
    y0max: f32,
    /// The source's area: the edge pixels extended by half a pixel.
    xlim: f32,
    ylim: f32,
    /// Number of source pixels.
    len: usize,
}

impl RemapLimits {
    fn new(sw: usize, sh: usize) -> Self {
        Self {
            sw,
            x0max: (sw - 2) as f32,
            y0max: (sh - 2) as f32,
            xlim: sw as f32 - 0.5,
            ylim: sh as f32 - 0.5,
            len: sw * sh,
        }
    }

    /// Whether pixel indices fit in `i32` (and the limits are exact in `f32`).
    fn fits_i32(&self) -> bool {
        self.len < (1 << 31) && self.sw < (1 << 24) && self.len / self.sw < (1 << 24)
    }
}

/// One output row of [`remap`]: eight pixels at a time with AVX2 gathers where the CPU has them, the rest (and
/// every pixel elsewhere) by [`remap_row_body`].
fn remap_row(data: &[f32], lim: &RemapLimits, mx: &[f32], my: &[f32], line: &mut [MaybeUninit<f32>], border: f32) {
    let n = line.len().min(mx.len()).min(my.len());
    // Every value of the row is written (callers rely on it): past the map's row, the border.
    for o in &mut line[n..] {
        o.write(border);
    }
    #[cfg(target_arch = "x86_64")]
    if crate::simd::has_avx2_fma() && lim.fits_i32() && data.len() >= lim.len {
        // SAFETY: the CPU has AVX2 and FMA; the index bounds are the function's stated preconditions, checked here.
        let done = unsafe { remap_row_avx2(data, lim, &mx[..n], &my[..n], &mut line[..n], border) };
        return remap_row_body(data, lim, &mx[done..n], &my[done..n], &mut line[done..n], border);
    }
    remap_row_body(data, lim, &mx[..n], &my[..n], &mut line[..n], border)
}

/// The pixels at `idx` and `idx + 1` (in `f32` elements from `base`) for eight indices, as two vectors: the pair is
/// fetched as one 64-bit element, which halves the gathered elements (gathers cost about one cycle per element).
///
/// # Safety
/// The CPU must have AVX2; `base + idx` and `base + idx + 1` must be readable for every lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn gather_pairs(
    base: *const f32,
    idx: std::arch::x86_64::__m256i,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let p = base as *const i64;
    // Lanes 0-3 and 4-7: [a0 b0 a1 b1 | a2 b2 a3 b3], [a4 b4 a5 b5 | a6 b6 a7 b7] (scale 4: indices count floats).
    let lo = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(p, _mm256_castsi256_si128(idx)));
    let hi = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(p, _mm256_extracti128_si256::<1>(idx)));
    // Per 128-bit lane: [a0 a1 a4 a5 | a2 a3 a6 a7], then the 64-bit chunks in order 0 2 1 3.
    let a = _mm256_shuffle_ps::<0b10_00_10_00>(lo, hi);
    let b = _mm256_shuffle_ps::<0b11_01_11_01>(lo, hi);
    let order = |v: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)));
    (order(a), order(b))
}

/// [`remap_row_body`] for the first multiple of eight pixels of a row, with AVX2 gathers; returns how many pixels
/// it wrote. The same arithmetic as the scalar body, with fused multiply-adds (results may differ in the last
/// bit).
///
/// # Safety
/// The CPU must have AVX2 and FMA; `lim.fits_i32()` and `data.len() >= lim.len`; `mx`, `my`, `line` of equal
/// length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn remap_row_avx2(
    data: &[f32],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<f32>],
    border: f32,
) -> usize {
    use std::arch::x86_64::*;
    let n = line.len() / 8 * 8;
    let zero = _mm256_setzero_ps();
    let lo = _mm256_set1_ps(-0.5);
    let (xlim, ylim) = (_mm256_set1_ps(lim.xlim), _mm256_set1_ps(lim.ylim));
    let (xcmax, ycmax) = (_mm256_set1_ps(lim.x0max + 1.0), _mm256_set1_ps(lim.y0max + 1.0));
    let (x0max, y0max) = (_mm256_set1_epi32(lim.x0max as i32), _mm256_set1_epi32(lim.y0max as i32));
    let sw = _mm256_set1_epi32(lim.sw as i32);
    let border = _mm256_set1_ps(border);
    let base = data.as_ptr();
    let mut k = 0;
    while k < n {
        // SAFETY (loads and stores): k + 8 <= n <= the length of mx, my and line.
        let x = _mm256_loadu_ps(mx.as_ptr().add(k));
        let y = _mm256_loadu_ps(my.as_ptr().add(k));
        // Ordered comparisons: NaN is outside.
        let inside = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(x, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(x, xlim)),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(y, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(y, ylim)),
        );
        // maxps returns its second operand when the first is NaN: the clamped position is in the image.
        let xc = _mm256_min_ps(_mm256_max_ps(x, zero), xcmax);
        let yc = _mm256_min_ps(_mm256_max_ps(y, zero), ycmax);
        let x0 = _mm256_min_epi32(_mm256_cvttps_epi32(xc), x0max);
        let y0 = _mm256_min_epi32(_mm256_cvttps_epi32(yc), y0max);
        let fx = _mm256_sub_ps(xc, _mm256_cvtepi32_ps(x0));
        let fy = _mm256_sub_ps(yc, _mm256_cvtepi32_ps(y0));
        let i = _mm256_add_epi32(_mm256_mullo_epi32(y0, sw), x0);
        let isw = _mm256_add_epi32(i, sw);
        // SAFETY (gathers): 0 <= x0 <= sw - 2 and 0 <= y0 <= sh - 2, so every pair (i, i + 1) and (i + sw,
        // i + sw + 1) is inside the image: i + sw + 1 <= sh * sw - 1 < data.len(), and below 2^31.
        let (a, b) = gather_pairs(base, i);
        let (c, d) = gather_pairs(base, isw);
        let top = _mm256_fmadd_ps(_mm256_sub_ps(b, a), fx, a);
        let bottom = _mm256_fmadd_ps(_mm256_sub_ps(d, c), fx, c);
        let v = _mm256_fmadd_ps(_mm256_sub_ps(bottom, top), fy, top);
        // MaybeUninit<f32> has the layout of f32.
        _mm256_storeu_ps(line.as_mut_ptr().add(k) as *mut f32, _mm256_blendv_ps(border, v, inside));
        k += 8;
    }
    n
}

/// Bilinear samples of one output row. Positions outside the source's area, and NaN, give `border`. Written
/// without branches so that it vectorises (the four neighbours are gathered).
#[inline(always)]
fn remap_row_body(data: &[f32], lim: &RemapLimits, mx: &[f32], my: &[f32], line: &mut [MaybeUninit<f32>], border: f32) {
    if !lim.fits_i32() || data.len() < lim.len {
        // Beyond 2^31 pixels (far past the image loader's limit): bounds-checked indexing.
        return remap_row_checked(data, lim, mx, my, line, border);
    }
    let sw = lim.sw as i32;
    let (x0max, y0max) = (lim.x0max as i32, lim.y0max as i32);
    let n = line.len().min(mx.len()).min(my.len());
    let (line, mx, my) = (&mut line[..n], &mx[..n], &my[..n]);
    for k in 0..n {
        let (x, y) = (mx[k], my[k]);
        // NaN fails every comparison.
        let inside = (x >= -0.5) & (x <= lim.xlim) & (y >= -0.5) & (y <= lim.ylim);
        // `max` drops NaN: the clamped position is always in the image.
        let xc = x.max(0.0).min(lim.x0max + 1.0);
        let yc = y.max(0.0).min(lim.y0max + 1.0);
        // SAFETY: xc and yc are finite and in [0, 2^24) (clamped above; fits_i32), so they convert exactly;
        // non-negative, so truncation is the floor. (A plain `as` saturates, which does not vectorise.)
        let (xi, yi): (i32, i32) = unsafe { (xc.to_int_unchecked(), yc.to_int_unchecked()) };
        let x0 = xi.min(x0max);
        let y0 = yi.min(y0max);
        let fx = xc - x0 as f32;
        let fy = yc - y0 as f32;
        let i = (y0 * sw + x0) as usize;
        // SAFETY: 0 <= x0 <= sw - 2 and 0 <= y0 <= sh - 2, so i + sw + 1 <= sh * sw - 1 < len <= data.len(); and
        // sh * sw < 2^31 (fits_i32), so the index arithmetic does not overflow.
        let (a, b, c, d) = unsafe {
            (
                *data.get_unchecked(i),
                *data.get_unchecked(i + 1),
                *data.get_unchecked(i + lim.sw),
                *data.get_unchecked(i + lim.sw + 1),
            )
        };
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        let v = top + (bottom - top) * fy;
        line[k].write(if inside { v } else { border });
    }
}

/// [`remap_row_body`] with checked indexing, for any size.
fn remap_row_checked(
    data: &[f32],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<f32>],
    border: f32,
) {
    let sw = lim.sw;
    for ((o, &x), &y) in line.iter_mut().zip(mx).zip(my) {
        let mut v = border;
        if x >= -0.5 && x <= lim.xlim && y >= -0.5 && y <= lim.ylim {
            let xc = x.max(0.0).min(lim.x0max + 1.0);
            let yc = y.max(0.0).min(lim.y0max + 1.0);
            let x0 = (xc as usize).min(lim.x0max as usize);
            let y0 = (yc as usize).min(lim.y0max as usize);
            let (fx, fy) = (xc - x0 as f32, yc - y0 as f32);
            if let Some(q) = data.get(y0 * sw + x0..y0 * sw + x0 + sw + 2) {
                let top = q[0] + (q[1] - q[0]) * fx;
                let bottom = q[sw] + (q[sw + 1] - q[sw]) * fx;
                v = top + (bottom - top) * fy;
            }
        }
        o.write(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remap_kernels_agree() {
        // Positions inside, on and past every edge, NaN and infinities, on a row whose length is not a multiple of
        // eight (the vector kernel's tail goes through the scalar one).
        let (sw, sh) = (37usize, 23usize);
        let data: Vec<f32> = (0..sw * sh).map(|i| ((i * 7919) % 251) as f32).collect();
        let lim = RemapLimits::new(sw, sh);
        let mut rng = crate::rng::Rng::new(7);
        let specials = [
            -0.5,
            -0.50001,
            0.0,
            35.0,
            35.5,
            36.0,
            36.5,
            36.50001,
            21.5,
            22.0,
            22.5,
            22.6,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1e9,
            1e9,
        ];
        let n = 203;
        let mut mx = Vec::with_capacity(n);
        let mut my = Vec::with_capacity(n);
        for k in 0..n {
            let pick = |r: &mut crate::rng::Rng, lim: f64| {
                if k % 3 == 0 {
                    specials[(r.uniform(0.0, specials.len() as f64) as usize).min(specials.len() - 1)]
                } else {
                    r.uniform(-2.0, lim + 2.0) as f32
                }
            };
            mx.push(pick(&mut rng, sw as f64));
            my.push(pick(&mut rng, sh as f64));
        }
        let run = |kernel: &dyn Fn(&mut [MaybeUninit<f32>])| -> Vec<f32> {
            let mut out = vec![MaybeUninit::new(f32::NAN); n];
            kernel(&mut out);
            // Initialised above (and every value written by the kernel).
            out.into_iter().map(|v| unsafe { v.assume_init() }).collect()
        };
        let fast = run(&|o| remap_row(&data, &lim, &mx, &my, o, -7.0));
        let scalar = run(&|o| remap_row_body(&data, &lim, &mx, &my, o, -7.0));
        let checked = run(&|o| remap_row_checked(&data, &lim, &mx, &my, o, -7.0));
        assert!(fast.iter().chain(&scalar).chain(&checked).all(|v| !v.is_nan()), "a value was not written");
        let mut border = 0;
        for k in 0..n {
            // Fused multiply-adds round differently: a few ulps of 250.
            assert!((fast[k] - scalar[k]).abs() < 1e-4, "{k}: ({}, {}): {} vs {}", mx[k], my[k], fast[k], scalar[k]);
            assert!(
                (checked[k] - scalar[k]).abs() < 1e-4,
                "{k}: ({}, {}): {} vs {}",
                mx[k],
                my[k],
                checked[k],
                scalar[k]
            );
            let inside = mx[k] >= -0.5 && mx[k] <= 36.5 && my[k] >= -0.5 && my[k] <= 22.5;
            assert_eq!(scalar[k] == -7.0, !inside, "{k}: ({}, {})", mx[k], my[k]);
            border += usize::from(!inside);
        }
        assert!(border > 10 && border < n - 10, "{border}");
    }
}
