//! Branch-free sine and cosine that vectorize, for the fused convert-and-apply loops.
//!
//! `f32::sin_cos` is a library call per element and keeps a loop scalar (three of them per
//! point made Euler-per-point ~30× slower than the sandwich itself). Here: Cody–Waite
//! reduction by π/2 with a three-part constant, Taylor polynomials on [−π/4, π/4] (truncation
//! below half an ulp: the first omitted terms are r¹¹/11! ≈ 2e-9 for f32 and r¹⁷/17! ≈ 5e-17
//! for f64), and the quadrant applied with selects. Valid for `|x| ≤ `[`fast_trig_limit`];
//! callers check that first and fall back to the library for larger arguments.
//! Reduction constants: the π/4 split of Cephes `sinf` (doubled) for f32, fdlibm's
//! 33-bit split of π/2 for f64.

use super::kernels::sel;
use crate::Real;

#[inline(always)]
fn is_f32<T: Real>() -> bool {
    // Folded at compile time: every use is a branch on a constant.
    T::EPSILON > T::from_f64(1e-10)
}

/// Largest `|x|` for which [`fast_sin_cos`] keeps its accuracy: `k·P1` must stay exact.
#[inline(always)]
pub(crate) fn fast_trig_limit<T: Real>() -> T {
    T::from_f64(if is_f32::<T>() { 8192.0 } else { 524_288.0 })
}

/// Rounds to the nearest integer (ties to even) for `|y| < 2²²` (f32) or `2⁵¹` (f64) by the
/// magic-number trick: adding 1.5·2^p pushes the fraction bits out.
#[inline(always)]
fn round_magic<T: Real>(y: T) -> T {
    let m = T::from_f64(if is_f32::<T>() { 12_582_912.0 } else { 6_755_399_441_055_744.0 });
    (y + m) - m
}

/// `(sin x, cos x)` for `|x| ≤ fast_trig_limit()`, within a few ulp of the exact values.
#[inline(always)]
pub(crate) fn fast_sin_cos<T: Real>(x: T) -> (T, T) {
    let f = T::from_f64;
    let (p1, p2, p3) = if is_f32::<T>() {
        (f(1.5703125), f(0.0004837512969970703), f(7.549789954891882e-8))
    } else {
        (f(1.5707963267341256), f(6.077100506303966e-11), f(2.0222662487111665e-21))
    };
    let k = round_magic(x * f(std::f64::consts::FRAC_2_PI));
    let r = ((x - k * p1) - k * p2) - k * p3;
    let r2 = r * r;
    let (s, c) = if is_f32::<T>() {
        let s = r + r
            * r2
            * (f(-1.0 / 6.0)
                + r2 * (f(1.0 / 120.0) + r2 * (f(-1.0 / 5040.0) + r2 * f(1.0 / 362_880.0))));
        let c = T::ONE
            + r2 * (f(-0.5)
                + r2 * (f(1.0 / 24.0)
                    + r2 * (f(-1.0 / 720.0)
                        + r2 * (f(1.0 / 40_320.0) + r2 * f(-1.0 / 3_628_800.0)))));
        (s, c)
    } else {
        // 1/n! for odd n = 3..15 (sine) and even n = 2..16 (cosine), alternating signs.
        let sp = [
            -1.0 / 6.0,
            1.0 / 120.0,
            -1.0 / 5040.0,
            1.0 / 362_880.0,
            -1.0 / 39_916_800.0,
            1.0 / 6_227_020_800.0,
            -1.0 / 1_307_674_368_000.0,
        ];
        let cp = [
            -0.5,
            1.0 / 24.0,
            -1.0 / 720.0,
            1.0 / 40_320.0,
            -1.0 / 3_628_800.0,
            1.0 / 479_001_600.0,
            -1.0 / 87_178_291_200.0,
            1.0 / 20_922_789_888_000.0,
        ];
        let mut ps = f(sp[6]);
        for &cf in sp[..6].iter().rev() {
            ps = f(cf) + r2 * ps;
        }
        let mut pc = f(cp[7]);
        for &cf in cp[..7].iter().rev() {
            pc = f(cf) + r2 * pc;
        }
        (r + r * r2 * ps, T::ONE + r2 * pc)
    };
    // Quadrant q = k mod 4 in {−2, …, 2}: sin(r + qπ/2), cos(r + qπ/2) by swaps and signs.
    let q = k - f(4.0) * round_magic(k * f(0.25));
    let odd = q.abs() == T::ONE;
    let half = q.abs() == f(2.0);
    let (sn, cs) = (sel(odd, c, s), sel(odd, s, c));
    let neg_s = half | (q == -T::ONE);
    let neg_c = half | (q == T::ONE);
    (sel(neg_s, -sn, sn), sel(neg_c, -cs, cs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn check<T: Real>(tol: f64) {
        let lim = fast_trig_limit::<T>().to_f64();
        let mut worst: f64 = 0.0;
        let mut x = -lim;
        let step = lim / 200_000.0;
        let probes = [0.0, 1e-30, -1e-8, FRAC_PI_4, FRAC_PI_2, PI, 1e3];
        let mut xs: Vec<f64> = probes.to_vec();
        while x <= lim {
            xs.push(x);
            x += step * 1.000_123;
        }
        for v in (0..20_000).map(|i| (i as f64 - 10_000.0) * 1e-3) {
            xs.push(v);
        }
        for &x in &xs {
            let xt = T::from_f64(x);
            let (s, c) = fast_sin_cos(xt);
            let (es, ec) = xt.to_f64().sin_cos();
            worst = worst.max((s.to_f64() - es).abs()).max((c.to_f64() - ec).abs());
        }
        assert!(worst <= tol, "{}: worst abs error {worst:e}", T::NAME);
    }

    #[test]
    fn f32_within_two_ulp_of_one() {
        check::<f32>(2.0 * f32::EPSILON as f64);
    }

    #[test]
    fn f64_within_two_ulp_of_one() {
        check::<f64>(2.0 * f64::EPSILON);
    }
}
