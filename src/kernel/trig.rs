//! Sine and cosine in multiplies and adds only, so per-point angle kernels vectorize on
//! every tier (the library's `sin_cos` is a call per element and keeps a loop scalar).

use super::simd::Simd;
use crate::Real;

/// Rounds to the nearest integer (ties to even) for `|y| < 2²²` (f32) or `2⁵¹` (f64):
/// adding 1.5·2^p pushes the fraction bits out. Pure add/sub, so it runs on every tier.
#[inline(always)]
fn round_magic<T: Real, S: Simd<T>>(s: S, y: S::V) -> S::V {
    let m =
        s.splat(T::from_f64(if is_f32::<T>() { 12_582_912.0 } else { 6_755_399_441_055_744.0 }));
    s.sub(s.add(y, m), m)
}

#[inline(always)]
pub(crate) fn is_f32<T: Real>() -> bool {
    // Folded at compile time: every use is a branch on a constant.
    T::EPSILON > T::from_f64(1e-10)
}

/// Largest `|x|` for which [`sin_cos`] keeps its accuracy: `k·P1` must stay exact.
#[inline(always)]
pub(crate) fn trig_limit<T: Real>() -> T {
    T::from_f64(if is_f32::<T>() { 8192.0 } else { 524_288.0 })
}

/// `(sin x, cos x)` for `|x| ≤ trig_limit()`, within two ulp of 1 on every tier, in
/// multiplies and adds only.
///
/// `f32::sin_cos` is a library call per element and keeps a loop scalar. Here: Cody–Waite
/// reduction by π/2 with a three-part constant (the π/4 split of Cephes `sinf`, doubled, for
/// f32; fdlibm's 33-bit split for f64), Taylor polynomials on [−π/4, π/4] (the first omitted
/// terms, r¹¹/11! ≈ 2e-9 and r¹⁷/17! ≈ 5e-17, are below half an ulp), and the quadrant
/// `q = k mod 4 ∈ {−2, …, 2}` applied without selects: `cos(qπ/2) = (6 − 7q² + q⁴)/6` and
/// `sin(qπ/2) = (4q − q³)/3` hold exactly at those five integers.
#[inline(always)]
pub(crate) fn sin_cos<T: Real, S: Simd<T>>(s: S, x: S::V) -> (S::V, S::V) {
    let f = |v: f64| s.splat(T::from_f64(v));
    let (p1, p2, p3) = if is_f32::<T>() {
        (f(1.5703125), f(0.0004837512969970703), f(7.549789954891882e-8))
    } else {
        (f(1.5707963267341256), f(6.077100506303966e-11), f(2.0222662487111665e-21))
    };
    let k = round_magic(s, s.mul(x, f(std::f64::consts::FRAC_2_PI)));
    let r = s.neg_mul_add(k, p3, s.neg_mul_add(k, p2, s.neg_mul_add(k, p1, x)));
    let r2 = s.mul(r, r);
    let poly = |c: &[f64]| {
        let mut acc = f(c[c.len() - 1]);
        for &cf in c[..c.len() - 1].iter().rev() {
            acc = s.mul_add(r2, acc, f(cf));
        }
        acc
    };
    // 1/n! with alternating signs: odd n from 3 (sine), even n from 2 (cosine).
    const SIN: [f64; 7] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
    ];
    const COS: [f64; 8] = [
        -0.5,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
    ];
    // f32: the minimax coefficients of Cephes `sinf.c` (S. L. Moshier) on [−π/4, π/4], one
    // term fewer each than Taylor's for the same accuracy.
    const SIN32: [f64; 3] = [-1.666_665_461_1e-1, 8.332_160_873_6e-3, -1.951_529_589_1e-4];
    const COS32: [f64; 4] =
        [-0.5, 4.166_664_568_298_827e-2, -1.388_731_625_493_765e-3, 2.443_315_711_809_948e-5];
    let (sin, cos) = if is_f32::<T>() { (&SIN32[..], &COS32[..]) } else { (&SIN[..], &COS[..]) };
    let sr = s.mul_add(s.mul(r, r2), poly(sin), r);
    let cr = s.mul_add(r2, poly(cos), f(1.0));
    let q = s.neg_mul_add(f(4.0), round_magic(s, s.mul(k, f(0.25))), k);
    let q2 = s.mul(q, q);
    let a = s.mul(s.mul_add(q2, s.sub(q2, f(7.0)), f(6.0)), f(1.0 / 6.0));
    // B = q·(4/3 − q²/3): one multiply-add and a multiply, exact at q² ∈ {0, 1, 4} (4·⌊1/3⌉
    // is exactly ⌊4/3⌉ in f32 and f64, and 4/3 − 1/3 rounds to 1).
    let b = s.mul(q, s.mul_add(q2, f(-1.0 / 3.0), f(4.0 / 3.0)));
    // sin(r + qπ/2) = sin r·A + cos r·B; cos(r + qπ/2) = cos r·A − sin r·B.
    (s.mul_add(cr, b, s.mul(sr, a)), s.neg_mul_add(sr, b, s.mul(cr, a)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Scalar;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn check<T: Real>(tol: f64) {
        let lim = trig_limit::<T>().to_f64();
        let mut xs: Vec<f64> = vec![0.0, 1e-30, -1e-8, FRAC_PI_4, FRAC_PI_2, PI, 1e3, lim, -lim];
        let mut x = -lim;
        while x <= lim {
            xs.push(x);
            x += lim / 100_000.0 * 1.000_123;
        }
        xs.extend((0..20_000).map(|i| (i as f64 - 10_000.0) * 1e-3));
        let mut worst: f64 = 0.0;
        for &x in &xs {
            let xt = T::from_f64(x);
            let (s, c) = sin_cos(Scalar, xt);
            let (es, ec) = xt.to_f64().sin_cos();
            worst = worst.max((s.to_f64() - es).abs()).max((c.to_f64() - ec).abs());
        }
        assert!(worst <= tol, "{}: worst abs error {worst:e}", T::NAME);
    }

    #[test]
    fn sin_cos_f32_within_two_ulp_of_one() {
        check::<f32>(2.0 * f64::from(f32::EPSILON));
    }

    #[test]
    fn sin_cos_f64_within_two_ulp_of_one() {
        check::<f64>(2.0 * f64::EPSILON);
    }
}
