//! Bilinear remap of a grey image, `f32` ([`GreyImage`]) or `u8` ([`GreyImage8`]), through a map
//! ([`UndistortMap`]): scalar code that vectorises, and AVX2 gathers where the CPU has them.
//!
//! The `u8` path interpolates exactly as the `f32` one (the same `f32` arithmetic on the byte values) and rounds
//! the result half away from zero, as [`crate::imageio::save_grey_png`] does: its value is
//! `round(remap_f32(src as f32))`, with the `f32` value from the scalar kernel (the `f32` AVX2 kernel fuses its
//! multiply-adds, which can move a value within a few ulps of a half-integer across it, so the public `f32`
//! [`remap`] and [`remap_u8`] may then differ by one grey level).

use std::mem::MaybeUninit;

use super::maps::UndistortMap;
use crate::imageio::{GreyImage, GreyImage8};

/// Samples `src` at every map position with bilinear interpolation; positions outside the source image's area
/// (`[-0.5, W - 0.5] x [-0.5, H - 0.5]`, the edge pixels extended by half a pixel) or NaN give `border`.
/// Parallel over rows. A map whose arrays do not hold `width * height` values gives an all-border image. A source
/// below 2x2 pixels is sampled at the nearest pixel.
pub fn remap(src: &GreyImage, map: &UndistortMap, border: f32) -> GreyImage {
    let mut out = GreyImage { width: 0, height: 0, data: Vec::new() };
    remap_into(src, map, border, &mut out);
    out
}

/// [`remap`] into `out`, reusing its buffer (resized to the map's size): for rectifying a stream of frames
/// without allocating each time.
pub fn remap_into(src: &GreyImage, map: &UndistortMap, border: f32, out: &mut GreyImage) {
    (out.width, out.height) = (map.width, map.height);
    remap_dense(&src.data, src.width, src.height, map, border, &mut out.data);
}

/// [`remap`] of an 8-bit image: the same bilinear interpolation and border rule, the value rounded half away from
/// zero (the module's documentation states the exact rule). Parallel over rows.
pub fn remap_u8(src: &GreyImage8, map: &UndistortMap, border: u8) -> GreyImage8 {
    let mut out = GreyImage8 { width: 0, height: 0, data: Vec::new() };
    remap_u8_into(src, map, border, &mut out);
    out
}

/// [`remap_u8`] into `out`, reusing its buffer.
pub fn remap_u8_into(src: &GreyImage8, map: &UndistortMap, border: u8, out: &mut GreyImage8) {
    (out.width, out.height) = (map.width, map.height);
    remap_dense(&src.data, src.width, src.height, map, border, &mut out.data);
}

/// The dense remap of either pixel type: `out` holds `map.width * map.height` values afterwards.
fn remap_dense<P: Sample>(src: &[P], sw: usize, sh: usize, map: &UndistortMap, border: P, out: &mut Vec<P>) {
    let n = map.width * map.height;
    if n == 0 || map.map_x.len() != n || map.map_y.len() != n {
        // A map whose arrays do not match its size (built by hand): nothing to sample.
        out.clear();
        out.resize(n, border);
        return;
    }
    let (mx, my) = (&map.map_x, &map.map_y);
    let w = map.width;
    remap_rows_with(src, sw, sh, w, map.height, border, out, |row, _, _| {
        Some((&mx[row * w..(row + 1) * w], &my[row * w..(row + 1) * w]))
    });
}

/// A pixel type the remap samples: `f32` or `u8`. Interpolation is in `f32` for both.
pub(crate) trait Sample: Copy + Send + Sync + 'static {
    /// The value on the `f32` scale.
    fn to_f32(self) -> f32;
    /// An interpolated value (a convex combination of [`Sample::to_f32`] values) as a pixel.
    fn from_interp(v: f32) -> Self;
    /// The AVX2 kernel for the first multiple of eight pixels of a row; returns how many it wrote.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA; `lim.fits_i32()`, `data.len() >= lim.len` and `lim.len >= 4` (a source of
    /// at least 2x2 pixels); `mx`, `my`, `line` of equal length.
    #[cfg(target_arch = "x86_64")]
    unsafe fn row_avx2(
        data: &[Self],
        lim: &RemapLimits,
        mx: &[f32],
        my: &[f32],
        line: &mut [MaybeUninit<Self>],
        border: Self,
    ) -> usize;
}

impl Sample for f32 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_interp(v: f32) -> Self {
        v
    }
    #[cfg(target_arch = "x86_64")]
    unsafe fn row_avx2(
        data: &[f32],
        lim: &RemapLimits,
        mx: &[f32],
        my: &[f32],
        line: &mut [MaybeUninit<f32>],
        border: f32,
    ) -> usize {
        // SAFETY: the trait's preconditions are remap_row_avx2's.
        unsafe { remap_row_avx2(data, lim, mx, my, line, border) }
    }
}

impl Sample for u8 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
    /// Rounded half away from zero: `floor(v) + (frac(v) >= 0.5)` (`v - floor(v)` is exact), as `f32::round`
    /// for the values in `[0, 255]` that interpolating bytes gives.
    #[inline(always)]
    fn from_interp(v: f32) -> Self {
        // Interpolating bytes gives a value in [0, 255] (each step is a convex combination, rounded monotonically);
        // the clamp makes the conversion below valid whatever the input (`max` drops NaN, which `clamp` keeps).
        #[allow(clippy::manual_clamp)]
        let v = v.max(0.0).min(255.0);
        // SAFETY: v is finite (max drops NaN) and in [0, 255], so it converts exactly; truncation is the floor.
        let t: i32 = unsafe { v.to_int_unchecked() };
        (t + i32::from(v - t as f32 >= 0.5)) as u8
    }
    #[cfg(target_arch = "x86_64")]
    unsafe fn row_avx2(
        data: &[u8],
        lim: &RemapLimits,
        mx: &[f32],
        my: &[f32],
        line: &mut [MaybeUninit<u8>],
        border: u8,
    ) -> usize {
        // SAFETY: the trait's preconditions are remap_row_u8_avx2's.
        unsafe { remap_row_u8_avx2(data, lim, mx, my, line, border) }
    }
}

/// Bilinear remap of a `sw x sh` source into a `width x height` output (`out`, resized) whose map rows come from
/// `map_row(row, mx, my)`: a dense map's rows (returned as slices of the map), or a tiled map evaluated on the fly
/// into the scratch rows `mx`, `my` (each `width` long; it then returns `None`). Parallel over rows, with one
/// scratch pair of rows per thread. A source below 2x2 pixels is sampled at the nearest pixel (the border outside
/// its area); an empty one gives the border.
#[allow(clippy::too_many_arguments)]
pub(crate) fn remap_rows_with<'m, P: Sample, F>(
    src: &[P],
    sw: usize,
    sh: usize,
    width: usize,
    height: usize,
    border: P,
    out: &mut Vec<P>,
    map_row: F,
) where
    F: Fn(usize, &mut [f32], &mut [f32]) -> Option<(&'m [f32], &'m [f32])> + Sync + Send,
{
    let small = sw < 2 || sh < 2;
    let lim = RemapLimits::new(sw.max(2), sh.max(2));
    thread_local! {
        static SCRATCH: std::cell::RefCell<(Vec<f32>, Vec<f32>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
    }
    // SAFETY: both row functions write every value of the row they are given.
    unsafe {
        crate::simd::par_rows_uninit(out, width, height, |row, line| {
            SCRATCH.with_borrow_mut(|(mx, my)| {
                mx.resize(width, 0.0);
                my.resize(width, 0.0);
                let (x, y) = match map_row(row, mx, my) {
                    Some((x, y)) => (x, y),
                    None => (&mx[..], &my[..]),
                };
                if small {
                    nearest_row(src, sw, sh, x, y, line, border)
                } else {
                    remap_row(src, &lim, x, y, line, border)
                }
            })
        })
    };
}

/// One output row from a source below 2x2 pixels: the nearest pixel inside the source's area, else `border`.
fn nearest_row<P: Sample>(
    src: &[P],
    sw: usize,
    sh: usize,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<P>],
    border: P,
) {
    for (k, o) in line.iter_mut().enumerate() {
        let (x, y) = (mx.get(k).copied().unwrap_or(f32::NAN), my.get(k).copied().unwrap_or(f32::NAN));
        let mut v = border;
        if sw > 0 && sh > 0 && x >= -0.5 && x <= sw as f32 - 0.5 && y >= -0.5 && y <= sh as f32 - 0.5 {
            let (i, j) = ((x.round().max(0.0) as usize).min(sw - 1), (y.round().max(0.0) as usize).min(sh - 1));
            v = src.get(j * sw + i).copied().unwrap_or(border);
        }
        o.write(v);
    }
}

/// Where map positions fall in a source image of at least 2x2 pixels, for bilinear sampling.
#[derive(Clone, Copy)]
pub(crate) struct RemapLimits {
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

/// One output row of [`remap`] or [`remap_u8`] (every value of `line` written): eight pixels at a time with the
/// pixel type's AVX2 kernel where the CPU has it, the rest (and every pixel elsewhere) by [`remap_row_body`].
fn remap_row<P: Sample>(data: &[P], lim: &RemapLimits, mx: &[f32], my: &[f32], line: &mut [MaybeUninit<P>], border: P) {
    let n = line.len().min(mx.len()).min(my.len());
    // Every value of the row is written (callers rely on it): past the map's row, the border.
    for o in &mut line[n..] {
        o.write(border);
    }
    #[cfg(target_arch = "x86_64")]
    if crate::simd::has_avx2_fma() && lim.fits_i32() && data.len() >= lim.len && lim.len >= 4 {
        // SAFETY: the CPU has AVX2 and FMA; the index bounds are the kernels' stated preconditions, checked here.
        let done = unsafe { P::row_avx2(data, lim, &mx[..n], &my[..n], &mut line[..n], border) };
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

/// [`remap_row_body`] of `u8` pixels for the first multiple of eight pixels of a row, with AVX2; returns how many
/// pixels it wrote. The same operations in the same order as the scalar body (no fused multiply-adds), so the same
/// values. The two neighbours of a row are fetched by one 32-bit gather of bytes `i .. i + 3`; the lower row's
/// read starts at most 2 bytes earlier near the end of the image (so it stays inside) and is shifted back.
///
/// # Safety
/// The CPU must have AVX2; `lim.fits_i32()`, `data.len() >= lim.len` and `lim.len >= 4` (a source of at least 2x2
/// pixels); `mx`, `my`, `line` of equal length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn remap_row_u8_avx2(
    data: &[u8],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<u8>],
    border: u8,
) -> usize {
    use std::arch::x86_64::*;
    let n = line.len() / 8 * 8;
    let zero = _mm256_setzero_ps();
    let lo = _mm256_set1_ps(-0.5);
    let (xlim, ylim) = (_mm256_set1_ps(lim.xlim), _mm256_set1_ps(lim.ylim));
    let (xcmax, ycmax) = (_mm256_set1_ps(lim.x0max + 1.0), _mm256_set1_ps(lim.y0max + 1.0));
    let (x0max, y0max) = (_mm256_set1_epi32(lim.x0max as i32), _mm256_set1_epi32(lim.y0max as i32));
    let sw = _mm256_set1_epi32(lim.sw as i32);
    // The last byte offset a 4-byte read may start at.
    let last = _mm256_set1_epi32(lim.len as i32 - 4);
    let bytes = _mm256_set1_epi32(0xff);
    let (half, max) = (_mm256_set1_ps(0.5), _mm256_set1_ps(255.0));
    let border = _mm256_set1_epi32(border as i32);
    // Byte 0 of every 32-bit lane into the lane's low 4 bytes (the rest zeroed), then the two lanes' words together.
    let pick = _mm256_setr_epi8(
        0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1,
        -1, -1, -1,
    );
    let words = _mm256_setr_epi32(0, 4, 1, 1, 1, 1, 1, 1);
    let base = data.as_ptr() as *const i32;
    let mut k = 0;
    while k < n {
        // SAFETY (loads and stores): k + 8 <= n <= the length of mx, my and line.
        let x = _mm256_loadu_ps(mx.as_ptr().add(k));
        let y = _mm256_loadu_ps(my.as_ptr().add(k));
        let inside = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(x, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(x, xlim)),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(y, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(y, ylim)),
        );
        let xc = _mm256_min_ps(_mm256_max_ps(x, zero), xcmax);
        let yc = _mm256_min_ps(_mm256_max_ps(y, zero), ycmax);
        let x0 = _mm256_min_epi32(_mm256_cvttps_epi32(xc), x0max);
        let y0 = _mm256_min_epi32(_mm256_cvttps_epi32(yc), y0max);
        let fx = _mm256_sub_ps(xc, _mm256_cvtepi32_ps(x0));
        let fy = _mm256_sub_ps(yc, _mm256_cvtepi32_ps(y0));
        let i = _mm256_add_epi32(_mm256_mullo_epi32(y0, sw), x0);
        let j = _mm256_add_epi32(i, sw);
        let jc = _mm256_min_epi32(j, last);
        // SAFETY (gathers): 0 <= x0 <= sw - 2 and 0 <= y0 <= sh - 2, so i <= len - sw - 2 and the upper read's
        // bytes i .. i + 3 <= len - sw + 1 <= len - 1 (sw >= 2); the lower read starts at jc <= len - 4 and jc >= 0
        // (j >= sw >= 0, len >= 4), so its bytes are inside too. All offsets are below 2^31 (fits_i32).
        let top_word = _mm256_i32gather_epi32::<1>(base, i);
        let bottom_word =
            _mm256_srlv_epi32(_mm256_i32gather_epi32::<1>(base, jc), _mm256_slli_epi32::<3>(_mm256_sub_epi32(j, jc)));
        let byte = |w: __m256i| _mm256_cvtepi32_ps(_mm256_and_si256(w, bytes));
        let (a, b) = (byte(top_word), byte(_mm256_srli_epi32::<8>(top_word)));
        let (c, d) = (byte(bottom_word), byte(_mm256_srli_epi32::<8>(bottom_word)));
        let top = _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), fx));
        let bottom = _mm256_add_ps(c, _mm256_mul_ps(_mm256_sub_ps(d, c), fx));
        let v = _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), fy));
        // Sample::from_interp for u8: clamp, truncate, add one where the fraction is at least one half.
        let v = _mm256_min_ps(_mm256_max_ps(v, zero), max);
        let t = _mm256_cvttps_epi32(v);
        let up = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_sub_ps(v, _mm256_cvtepi32_ps(t)), half);
        let r = _mm256_sub_epi32(t, _mm256_castps_si256(up));
        let r = _mm256_blendv_epi8(border, r, _mm256_castps_si256(inside));
        let packed = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(r, pick), words);
        // MaybeUninit<u8> has the layout of u8; 8 bytes at k .. k + 8 <= n.
        _mm_storel_epi64(line.as_mut_ptr().add(k) as *mut __m128i, _mm256_castsi256_si128(packed));
        k += 8;
    }
    n
}

/// Bilinear samples of one output row. Positions outside the source's area, and NaN, give `border`. Written
/// without branches so that it vectorises (the four neighbours are gathered).
/// The same code for both pixel types: the `u8` row is the `f32` row of the bytes, rounded
/// ([`Sample::from_interp`]).
#[inline(always)]
fn remap_row_body<P: Sample>(
    data: &[P],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<P>],
    border: P,
) {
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
                data.get_unchecked(i).to_f32(),
                data.get_unchecked(i + 1).to_f32(),
                data.get_unchecked(i + lim.sw).to_f32(),
                data.get_unchecked(i + lim.sw + 1).to_f32(),
            )
        };
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        let v = top + (bottom - top) * fy;
        line[k].write(if inside { P::from_interp(v) } else { border });
    }
}

/// [`remap_row_body`] with checked indexing, for any size.
fn remap_row_checked<P: Sample>(
    data: &[P],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<P>],
    border: P,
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
                let (a, b, c, d) = (q[0].to_f32(), q[1].to_f32(), q[sw].to_f32(), q[sw + 1].to_f32());
                let top = a + (b - a) * fx;
                let bottom = c + (d - c) * fx;
                v = P::from_interp(top + (bottom - top) * fy);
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

    /// Map positions inside, on and past every edge of a `sw x sh` source (the bottom-right corner, where the
    /// vector kernel's lower read is shifted, often), NaN and infinities.
    fn tricky_positions(sw: usize, sh: usize, n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = crate::rng::Rng::new(seed);
        let specials = |lim: f32| {
            [
                -0.5,
                -0.50001,
                0.0,
                0.5,
                lim - 2.0,
                lim - 1.5,
                lim - 1.0,
                lim - 0.75,
                lim - 0.5,
                lim - 0.49999,
                lim,
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                -1e9,
                1e9,
            ]
        };
        let (sx, sy) = (specials(sw as f32), specials(sh as f32));
        let mut rng2 = crate::rng::Rng::new(seed + 1000);
        let mut pick = |k: usize, s: &[f32], lim: f64| match k % 4 {
            0 => s[(rng.uniform(0.0, s.len() as f64) as usize).min(s.len() - 1)],
            // Near the last pixels, where the lower read of the vector kernel starts early.
            1 => rng.uniform(lim - 3.0, lim) as f32,
            // Half-way between pixel centres: exact half-integer values, where the rounding rule shows.
            2 => (rng.uniform(0.0, lim - 1.0).floor() + 0.5) as f32,
            _ => rng.uniform(-2.0, lim + 2.0) as f32,
        };
        let mx = (0..n).map(|k| pick(k, &sx, sw as f64)).collect();
        let my = (0..n)
            .map(|k| {
                if k % 4 == 2 {
                    rng2.uniform(0.0, sh as f64 - 1.0).floor() as f32
                } else {
                    pick(k / 3 + k, &sy, sh as f64)
                }
            })
            .collect();
        (mx, my)
    }

    fn run_row<P: Sample>(n: usize, fill: P, kernel: &dyn Fn(&mut [MaybeUninit<P>])) -> Vec<P> {
        let mut out = vec![MaybeUninit::new(fill); n];
        kernel(&mut out);
        // Initialised above (and every value written by the kernel).
        out.into_iter().map(|v| unsafe { v.assume_init() }).collect()
    }

    #[test]
    fn u8_kernels_agree_exactly_and_equal_the_f32_kernel_rounded() {
        // Several sizes, so that the shifted lower read meets widths of every remainder; rows of odd length.
        for (sw, sh, seed) in [(37usize, 23usize, 1u64), (2, 2, 2), (3, 5, 3), (64, 9, 4), (5, 2, 5)] {
            let mut rng = crate::rng::Rng::new(seed + 100);
            let bytes: Vec<u8> = (0..sw * sh).map(|_| rng.uniform(0.0, 256.0).min(255.0) as u8).collect();
            let floats: Vec<f32> = bytes.iter().map(|&v| v as f32).collect();
            let lim = RemapLimits::new(sw, sh);
            let n = 403;
            let (mx, my) = tricky_positions(sw, sh, n, seed);
            let fast = run_row(n, 77u8, &|o| remap_row(&bytes, &lim, &mx, &my, o, 9u8));
            let scalar = run_row(n, 78u8, &|o| remap_row_body(&bytes, &lim, &mx, &my, o, 9));
            let checked = run_row(n, 79u8, &|o| remap_row_checked(&bytes, &lim, &mx, &my, o, 9));
            assert_eq!(fast, scalar, "{sw}x{sh}: vector and scalar u8 kernels");
            assert_eq!(checked, scalar, "{sw}x{sh}: checked and scalar u8 kernels");
            // The exact rule: the f32 scalar kernel's value rounded half away from zero (f32::round); the border
            // where the f32 kernel gives the border.
            let f = run_row(n, f32::NAN, &|o| remap_row_body(&floats, &lim, &mx, &my, o, -1.0));
            let f_fast = run_row(n, f32::NAN, &|o| remap_row(&floats, &lim, &mx, &my, o, -1.0));
            let mut ties = 0;
            for k in 0..n {
                let want = if f[k] == -1.0 { 9 } else { f[k].round() as u8 };
                assert_eq!(scalar[k], want, "{sw}x{sh} {k}: ({}, {}): f32 {}", mx[k], my[k], f[k]);
                // Against the dispatched f32 kernel (fused multiply-adds): equal except next to a half-integer.
                let alt = if f_fast[k] == -1.0 { 9 } else { f_fast[k].round() as u8 };
                if alt != want {
                    assert!((f_fast[k].fract() - 0.5).abs() < 1e-3 && alt.abs_diff(want) == 1, "{k}: {}", f_fast[k]);
                    ties += 1;
                }
            }
            assert!(ties <= n / 20, "{ties}");
            let halves = f.iter().filter(|v| v.fract() == 0.5).count();
            assert!(halves > n / 40, "{sw}x{sh}: {halves} exact half-integers to round");
            let inside = scalar.iter().filter(|&&v| v != 9).count();
            assert!(inside > n / 8 && inside < n - 20, "{sw}x{sh}: {inside} of {n} inside");
        }
    }

    #[test]
    fn u8_rounding_is_half_away_from_zero() {
        let cases =
            [(0.0, 0), (0.49999997, 0), (0.5, 1), (1.5, 2), (2.5, 3), (254.49998, 254), (254.5, 255), (255.0, 255)];
        for (v, want) in cases {
            assert_eq!(u8::from_interp(v), want, "{v}");
            assert_eq!(v.round() as u8, want, "{v}");
        }
        assert_eq!((u8::from_interp(f32::NAN), u8::from_interp(-3.0), u8::from_interp(300.0)), (0, 0, 255));
    }

    #[test]
    fn remap_u8_equals_remap_rounded_on_a_random_map_and_reuses_its_buffer() {
        let (sw, sh) = (131usize, 77usize);
        let mut rng = crate::rng::Rng::new(21);
        let src8 = GreyImage8 {
            width: sw,
            height: sh,
            data: (0..sw * sh).map(|_| rng.uniform(0.0, 256.0).min(255.0) as u8).collect(),
        };
        let (w, h) = (97usize, 61usize);
        let (map_x, map_y) = tricky_positions(sw, sh, w * h, 22);
        let map = UndistortMap { width: w, height: h, map_x, map_y };
        let out8 = remap_u8(&src8, &map, 3);
        let out32 = remap(&src8.to_f32(), &map, 3.0);
        assert_eq!((out8.width, out8.height, out8.data.len()), (w, h, w * h));
        let mut differ = 0;
        for (k, (&a, &b)) in out8.data.iter().zip(&out32.data).enumerate() {
            if a != b.round() as u8 {
                // Only where the f32 kernel's fused multiply-adds land across a half-integer.
                assert!((b.fract() - 0.5).abs() < 1e-3 && a.abs_diff(b.round() as u8) == 1, "{k}: {a} vs {b}");
                differ += 1;
            }
        }
        assert!(differ * 100 < w * h, "{differ}");
        let mut reused = GreyImage8::new(3, 3, 0);
        remap_u8_into(&src8, &map, 3, &mut reused);
        assert_eq!(reused, out8);
        // A source below 2x2 pixels: the nearest pixel, as the f32 path.
        let tiny = GreyImage8 { width: 1, height: 3, data: vec![10, 20, 30] };
        let small_map = UndistortMap {
            width: 4,
            height: 1,
            map_x: vec![0.0, 0.4, -0.6, 0.0],
            map_y: vec![0.0, 1.6, 1.0, f32::NAN],
        };
        assert_eq!(remap_u8(&tiny, &small_map, 5).data, vec![10, 30, 5, 5]);
        assert_eq!(remap(&tiny.to_f32(), &small_map, 5.0).data, vec![10.0, 30.0, 5.0, 5.0]);
        // A map whose arrays do not match its size: all border.
        let bad = UndistortMap { width: 4, height: 2, map_x: vec![0.0; 3], map_y: vec![0.0; 3] };
        assert_eq!(remap_u8(&src8, &bad, 7).data, vec![7; 8]);
    }
}
