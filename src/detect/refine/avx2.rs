//! The normal equations of the corner fit with AVX2 and FMA intrinsics, eight pixels per vector: the same model
//! and the same sums as [`super::normal_equations_portable`] (which tests compare it with), written out so that
//! nothing depends on the compiler vectorising the model.

use std::arch::x86_64::*;

use super::{ModelF32, Window, LANES, M9, V9};

/// The model's constants as vectors.
struct Consts {
    cx: __m256,
    cy: __m256,
    s1: __m256,
    c1: __m256,
    s2: __m256,
    c2: __m256,
    inv_s: __m256,
    mu: __m256,
    a: __m256,
    gx: __m256,
    gy: __m256,
    k1: __m256,
    k1t: __m256,
    k2: __m256,
    k2t: __m256,
}

/// Eight values of an array as a vector.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn load(a: &[f32; LANES]) -> __m256 {
    // SAFETY: `a` holds the eight floats read.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// A block of `chunks_exact(LANES)` as an array (zeros for a slice of another length, which those never give).
fn arr(c: &[f32]) -> &[f32; LANES] {
    c.try_into().unwrap_or(&[0.0; LANES])
}

/// A vector's lanes summed in `f64`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn sum(v: __m256) -> f64 {
    let mut out = [0.0f32; LANES];
    // SAFETY: `out` holds the eight floats written.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) };
    out.iter().map(|&x| x as f64).sum()
}

/// `exp(-t)` for `t >= 0`, as [`super::exp_neg_f32`].
#[inline]
#[target_feature(enable = "avx2,fma")]
fn exp_neg(t: __m256) -> __m256 {
    let x = _mm256_sub_ps(_mm256_setzero_ps(), _mm256_min_ps(t, _mm256_set1_ps(80.0)));
    let shifter = _mm256_set1_ps(super::EXP_SHIFTER);
    let shifted = _mm256_fmadd_ps(x, _mm256_set1_ps(std::f32::consts::LOG2_E), shifter);
    let kf = _mm256_sub_ps(shifted, shifter);
    let r = _mm256_fnmadd_ps(kf, _mm256_set1_ps(super::LN2_HI), x);
    let r = _mm256_fnmadd_ps(kf, _mm256_set1_ps(super::LN2_LO), r);
    let mut p = _mm256_set1_ps(1.0 / 720.0);
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
    }
    let bits = _mm256_slli_epi32::<23>(_mm256_sub_epi32(
        _mm256_castps_si256(shifted),
        _mm256_set1_epi32(super::EXP_BIAS_BITS as i32),
    ));
    _mm256_mul_ps(p, _mm256_castsi256_ps(bits))
}

/// erf(x) from exp(-x^2), as [`super::erf_with_exp_f32`].
#[inline]
#[target_feature(enable = "avx2,fma")]
fn erf_with_exp(x: __m256, exp_mx2: __m256) -> __m256 {
    let sign = _mm256_set1_ps(-0.0);
    let ax = _mm256_andnot_ps(sign, x);
    let one = _mm256_set1_ps(1.0);
    let t = _mm256_div_ps(one, _mm256_fmadd_ps(_mm256_set1_ps(super::ERF_P), ax, one));
    let a = super::ERF_A;
    let mut poly = _mm256_set1_ps(a[4]);
    for &c in a[..4].iter().rev() {
        poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(c));
    }
    poly = _mm256_mul_ps(poly, t);
    let y = _mm256_fnmadd_ps(poly, exp_mx2, one);
    _mm256_or_ps(_mm256_andnot_ps(sign, y), _mm256_and_ps(sign, x))
}

/// `acc += a * b`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn acc(acc: &mut __m256, a: __m256, b: __m256) {
    *acc = _mm256_fmadd_ps(a, b, *acc);
}

/// Weighted cost, J^T W J and J^T W r over the window (see [`super::normal_equations_portable`]).
#[target_feature(enable = "avx2,fma")]
pub(super) fn normal_equations(win: &Window, q: &V9) -> (f64, M9, V9) {
    let m = ModelF32::new(q, win.ox, win.oy, &win.bends);
    let s = _mm256_set1_ps;
    let k = Consts {
        cx: s(m.cx),
        cy: s(m.cy),
        s1: s(m.s1),
        c1: s(m.c1),
        s2: s(m.s2),
        c2: s(m.c2),
        inv_s: s(m.inv_s),
        mu: s(m.mu),
        a: s(m.a),
        gx: s(m.gx),
        gy: s(m.gy),
        k1: s(m.k1),
        k1t: s(m.k1t),
        k2: s(m.k2),
        k2t: s(m.k2t),
    };
    let zero = _mm256_setzero_ps();
    let (one, half) = (s(1.0), s(0.5));
    let two_over_sqrt_pi = s(std::f32::consts::FRAC_2_SQRT_PI);
    // Sums: products of the state-dependent columns (0-4, 6) with each other (21) and with 1, dx, dy (18);
    // J^T W r (9); the cost.
    let mut vv = [zero; 21];
    let mut vc = [zero; 18];
    let mut jr = [zero; 9];
    let mut cost = zero;
    let blocks = win.x.chunks_exact(LANES).zip(win.y.chunks_exact(LANES));
    let blocks = blocks.zip(win.v.chunks_exact(LANES)).zip(win.w.chunks_exact(LANES));
    for (((xs, ys), vs), ws) in blocks {
        let (x, y, v, w) = (load(arr(xs)), load(arr(ys)), load(arr(vs)), load(arr(ws)));
        let dx = _mm256_sub_ps(x, k.cx);
        let dy = _mm256_sub_ps(y, k.cy);
        let n1 = _mm256_fmadd_ps(k.c1, dx, _mm256_mul_ps(k.s1, dy));
        let t1 = _mm256_fmsub_ps(k.c1, dy, _mm256_mul_ps(k.s1, dx));
        let n2 = _mm256_fmadd_ps(k.c2, dx, _mm256_mul_ps(k.s2, dy));
        let t2 = _mm256_fmsub_ps(k.c2, dy, _mm256_mul_ps(k.s2, dx));
        let h1 = _mm256_mul_ps(half, _mm256_mul_ps(t1, t1));
        let h2 = _mm256_mul_ps(half, _mm256_mul_ps(t2, t2));
        let u1 = _mm256_mul_ps(_mm256_fnmadd_ps(k.k1, h1, n1), k.inv_s);
        let u2 = _mm256_mul_ps(_mm256_fnmadd_ps(k.k2, h2, n2), k.inv_s);
        let x1 = exp_neg(_mm256_mul_ps(u1, u1));
        let x2 = exp_neg(_mm256_mul_ps(u2, u2));
        let e1 = erf_with_exp(u1, x1);
        let e2 = erf_with_exp(u2, x2);
        let g1 = _mm256_mul_ps(_mm256_mul_ps(two_over_sqrt_pi, x1), k.inv_s);
        let g2 = _mm256_mul_ps(_mm256_mul_ps(two_over_sqrt_pi, x2), k.inv_s);
        let e12 = _mm256_mul_ps(e1, e2);
        let f = _mm256_fmadd_ps(k.gy, dy, _mm256_fmadd_ps(k.gx, dx, _mm256_fmadd_ps(k.a, e12, k.mu)));
        let ag1e2 = _mm256_mul_ps(k.a, _mm256_mul_ps(g1, e2));
        let ae1g2 = _mm256_mul_ps(k.a, _mm256_mul_ps(e1, g2));
        let kt1 = _mm256_mul_ps(k.k1, t1);
        let kt2 = _mm256_mul_ps(k.k2, t2);
        let neg = |v: __m256| _mm256_sub_ps(zero, v);
        let j0 = _mm256_sub_ps(
            neg(_mm256_fmadd_ps(
                ag1e2,
                _mm256_fmadd_ps(kt1, k.s1, k.c1),
                _mm256_mul_ps(ae1g2, _mm256_fmadd_ps(kt2, k.s2, k.c2)),
            )),
            k.gx,
        );
        let j1 = _mm256_sub_ps(
            neg(_mm256_fmadd_ps(
                ag1e2,
                _mm256_fnmadd_ps(kt1, k.c1, k.s1),
                _mm256_mul_ps(ae1g2, _mm256_fnmadd_ps(kt2, k.c2, k.s2)),
            )),
            k.gy,
        );
        let j2 = _mm256_mul_ps(ag1e2, _mm256_fnmadd_ps(k.k1t, h1, _mm256_mul_ps(t1, _mm256_fmadd_ps(k.k1, n1, one))));
        let j3 = _mm256_mul_ps(ae1g2, _mm256_fnmadd_ps(k.k2t, h2, _mm256_mul_ps(t2, _mm256_fmadd_ps(k.k2, n2, one))));
        let j4 = neg(_mm256_fmadd_ps(ag1e2, u1, _mm256_mul_ps(ae1g2, u2)));
        let j6 = e12;
        let r = _mm256_sub_ps(f, v);
        let wr = _mm256_mul_ps(w, r);
        acc(&mut cost, wr, r);
        for (o, c) in jr.iter_mut().zip([j0, j1, j2, j3, j4, one, j6, dx, dy]) {
            acc(o, c, wr);
        }
        let cols = [j0, j1, j2, j3, j4, j6];
        let wj = cols.map(|c| _mm256_mul_ps(w, c));
        let mut p = 0;
        for ia in 0..6 {
            for &b in &cols[ia..] {
                acc(&mut vv[p], wj[ia], b);
                p += 1;
            }
            vc[3 * ia] = _mm256_add_ps(vc[3 * ia], wj[ia]);
            acc(&mut vc[3 * ia + 1], wj[ia], dx);
            acc(&mut vc[3 * ia + 2], wj[ia], dy);
        }
    }
    super::assemble(win, q, &vv.map(|v| sum(v)), &vc.map(|v| sum(v)), &jr.map(|v| sum(v)), sum(cost))
}
