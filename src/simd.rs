//! Runtime CPU-feature dispatch for the per-pixel loops: the same safe Rust loop, compiled twice (as built, and for
//! AVX2 + FMA), the faster one chosen at run time. The binary stays portable (x86-64 baseline) while the maps and
//! remap vectorise 4 doubles / 8 floats wide on CPUs that have AVX2.

/// Whether the CPU runs code compiled for AVX2 and FMA (x86-64; cached by the standard library).
#[inline(always)]
pub(crate) fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `$name`, which runs the `#[inline(always)]` function `$body` compiled for AVX2 and FMA when the CPU
/// has them (so that its loop vectorises 4 doubles / 8 floats wide, with gathers), else as built.
macro_rules! simd_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident: $t:ty),*) -> $r:ty = $body:ident) => {
        $(#[$m])*
        $vis fn $name($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn avx2_fma($($a: $t),*) -> $r {
                    $body($($a),*)
                }
                if $crate::simd::has_avx2_fma() {
                    // SAFETY: the CPU has the features `avx2_fma` is compiled for.
                    return unsafe { avx2_fma($($a),*) };
                }
            }
            $body($($a),*)
        }
    };
}

/// Fills each of `outs` (cleared; their capacity is reused) with `height` rows of `width` values computed in
/// parallel by `f(row, rows)`, which writes one row of every output into initialised scratch rows (reused per
/// thread). The outputs are written once, without first zero-filling them: for a 1920x1080 map that saves a
/// 16 MB memset (or the page faults of fresh memory) per build.
pub(crate) fn par_rows<T, F, const N: usize>(mut outs: [&mut Vec<T>; N], width: usize, height: usize, f: F)
where
    T: Copy + Default + Send + Sync,
    F: Fn(usize, [&mut [T]; N]) + Sync + Send,
{
    use rayon::prelude::*;
    use std::mem::MaybeUninit;
    for v in outs.iter_mut() {
        v.clear();
    }
    // Callers check their sizes; a product past usize leaves the outputs empty.
    let Some(n) = width.checked_mul(height).filter(|&n| n > 0) else {
        return;
    };
    for v in outs.iter_mut() {
        v.reserve(n);
    }
    {
        // Row r of every output, as uninitialised slices.
        let mut per_output = outs.each_mut().map(|v| v.spare_capacity_mut()[..n].chunks_mut(width));
        let rows: Vec<[Option<&mut [MaybeUninit<T>]>; N]> =
            (0..height).map(|_| per_output.each_mut().map(|c| c.next())).collect();
        // Every row of every output is there, `width` long (so the loop below writes all n values of each).
        if !rows.iter().all(|r| r.iter().all(|c| c.as_ref().is_some_and(|c| c.len() == width))) {
            return;
        }
        rows.into_par_iter().enumerate().for_each_init(
            || std::array::from_fn::<Vec<T>, N, _>(|_| vec![T::default(); width]),
            |scratch, (r, mut dst)| {
                f(r, scratch.each_mut().map(|v| v.as_mut_slice()));
                for (d, s) in dst.iter_mut().zip(scratch.iter()) {
                    if let Some(d) = d {
                        // A plain element loop over two slices: compiled to a copy.
                        for (d, &s) in d.iter_mut().zip(s.iter()) {
                            d.write(s);
                        }
                    }
                }
            },
        );
    }
    for v in outs {
        // SAFETY: the first n values of every output were written above: `height` rows of `width` values (checked
        // before the loop), each copied in full from a scratch row of `width` values (`f` sees the scratch rows as
        // slices, so it cannot change their length).
        unsafe { v.set_len(n) };
    }
}

/// Fills `out` (cleared; its capacity is reused) with `height` rows of `width` values written in parallel by
/// `f(row, values)` straight into the buffer (no scratch row, no zero fill).
///
/// # Safety
/// `f` must write every value of each row it is given (with `MaybeUninit::write`); the buffer's length is set
/// to `width * height` afterwards.
pub(crate) unsafe fn par_rows_uninit<T, F>(out: &mut Vec<T>, width: usize, height: usize, f: F)
where
    T: Send + Sync,
    F: Fn(usize, &mut [std::mem::MaybeUninit<T>]) + Sync + Send,
{
    use rayon::prelude::*;
    out.clear();
    let Some(n) = width.checked_mul(height).filter(|&n| n > 0) else {
        return;
    };
    out.reserve(n);
    out.spare_capacity_mut()[..n].par_chunks_mut(width).enumerate().for_each(|(r, row)| f(r, row));
    // SAFETY: the caller's contract: every one of the n values was written.
    unsafe { out.set_len(n) };
}

#[cfg(test)]
mod tests {
    use super::par_rows;

    #[test]
    fn par_rows_writes_every_value_and_reuses_the_buffers() {
        let (mut a, mut b) = (vec![7u32; 3], Vec::new());
        par_rows([&mut a, &mut b], 37, 11, |r, [x, y]| {
            for (c, (x, y)) in x.iter_mut().zip(y.iter_mut()).enumerate() {
                *x = (r * 37 + c) as u32;
                *y = (r * 1000 + c) as u32;
            }
        });
        assert_eq!(a, (0..37 * 11).collect::<Vec<u32>>());
        assert_eq!(b, (0..37 * 11).map(|i| (i / 37 * 1000 + i % 37) as u32).collect::<Vec<u32>>());
        let cap = a.capacity();
        par_rows([&mut a], 5, 2, |_, [x]| x.fill(1));
        assert_eq!((a, cap >= 10), (vec![1; 10], true));
        let mut e = vec![1u32; 4];
        par_rows([&mut e], 0, 9, |_, _| {});
        assert!(e.is_empty());
    }
}
