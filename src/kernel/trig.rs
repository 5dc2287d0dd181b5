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

/// `(σ·sin x, σ·cos x, k)` for `|x| ≤ trig_limit()`, with `k` the nearest integer to `x/π`
/// and one sign `σ = (−1)^k` on both, within two ulp of 1 on every tier, in multiplies and
/// adds only.
///
/// The sign is what a half-angle rotation does not need: `q` and `−q` are the same rotation
/// and the sandwich `q p q̄` is bit-identical for both (its products are of pairs of
/// components), so a per-point kernel takes `σ·(sin, cos)` of its half angles as they are
/// and [`sin_cos`] applies `σ` where the sign matters. Reducing by π instead of π/2 leaves
/// no quadrant to apply: `x = kπ + r`, `|r| ≤ π/2`, `sin x = σ sin r`, `cos x = σ cos r`.
///
/// Cody–Waite reduction with a three-part π (the π/4 split of Cephes `sinf`, times four, for
/// f32; fdlibm's 33-bit π/2 split, doubled, for f64: exact scalings, so `k·P1` is exact for
/// the same `|k|` as before and `|k|` is half what a π/2 reduction gives). Polynomials on
/// [−π/2, π/2]: f32, near-minimax fits of this crate's own (Lawson's iteratively reweighted
/// least squares on 20001 Chebyshev-spaced points, `scripts/fit_sin_cos.py`; absolute error
/// of the fit 4.6e-9 for the sine, degree 9, and 5.3e-8 for the cosine, degree 8 — degree
/// 10's 2.4e-10 cost one more multiply-add a value, and the per-point Euler kernel is bound
/// by its multiply-adds; worst error on the test grid 1.63e-7 → 2.20e-7, against the
/// bound of 2.38e-7); f64, Taylor to r²¹ and r²² (the first omitted terms,
/// (π/2)²³/23! ≈ 1.2e-18 and (π/2)²⁴/24! ≈ 8e-20, are below a hundredth of an ulp).
#[inline(always)]
pub(crate) fn sin_cos_up_to_sign<T: Real, S: Simd<T>>(s: S, x: S::V) -> (S::V, S::V, S::V) {
    let f = |v: f64| s.splat(T::from_f64(v));
    let (p1, p2, p3) = if is_f32::<T>() {
        (
            f(4.0 * 0.78515625),
            f(4.0 * 2.418_756_484_985_351_6e-4),
            f(4.0 * 3.774_894_977_445_941e-8),
        )
    } else {
        (
            f(2.0 * 1.5707963267341256),
            f(2.0 * 6.077100506303966e-11),
            f(2.0 * 2.0222662487111665e-21),
        )
    };
    // k = ⌊x/π⌉ in one rounding: x·(1/π) + 1.5·2^p with the add fused (as `round_magic`).
    let m = f(if is_f32::<T>() { 12_582_912.0 } else { 6_755_399_441_055_744.0 });
    let k = s.sub(s.mul_add(x, f(std::f64::consts::FRAC_1_PI), m), m);
    let r = s.neg_mul_add(k, p3, s.neg_mul_add(k, p2, s.neg_mul_add(k, p1, x)));
    let (sr, cr) = sin_cos_reduced(s, r);
    (sr, cr, k)
}

/// Largest `|x|` whose `k` in [`sin_cos_up_to_sign`] is 0, so that its reduction is the
/// identity (`r = x`, bit for bit): `x·(1/π)`, with `1/π` as the kernel rounds it, is at
/// most ½, and the fused magic-number add rounds ½ to the even `1.5·2^p`. f32: `π/2`
/// rounded to f32 (1.5707963705…, `x·(1/π)` = 0.49999999374…); f64: the double below `π/2`
/// rounded (1.5707963267948963). Both checked exactly by `kernel::trig::tests`.
#[inline(always)]
pub(crate) fn no_reduction_limit<T: Real>() -> T {
    T::from_f64(if is_f32::<T>() { 1.570_796_370_506_286_6 } else { 1.570_796_326_794_896_3 })
}

/// `(σ·sin x, σ·cos x, k)` of one vector, as [`sin_cos_up_to_sign`] returns it.
pub(crate) type SinCosK<T, S> = (<S as Simd<T>>::V, <S as Simd<T>>::V, <S as Simd<T>>::V);

/// Terms of the `u = a²` polynomials of [`ScaledSinCos`]: f32 and f64 alike fit (the f64
/// sine has 11, its cosine 12).
const SCALED_TERMS: usize = 12;

/// `σ·sin(h·a)` and `σ·cos(h·a)` for one scale `h` (a unit factor, a half, a sign, a
/// trajectory's `φ/2`) and many `a`, with `h` folded into the polynomials once: where every
/// `|a|` of a call is within [`ScaledSinCos::fast_limit`] (so `|h·a| ≤ π/2`, no reduction),
/// `sin(h·a) = a·S(a²)` and `cos(h·a) = C(a²)` with `S`'s and `C`'s coefficients those of
/// [`sin_cos_reduced`] times the powers of `h`. That takes the multiply `h·a` off the fast
/// path and forms `a²` from the loaded value. The polynomials are the same, so the fast
/// path and the reduced one (`h·a` rounded, then [`sin_cos_up_to_sign`]) agree to within
/// their common error bound of two ulp of 1, on both sides of the limit, but not bit for
/// bit: the tests check each against f64 across the limit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScaledSinCos<T> {
    h: T,
    /// `S`: `h`, then `h^(2k+1)·SIN[k−1]`.
    sin: [T; SCALED_TERMS],
    /// `C`: 1, then `h^(2k)·COS[k−1]`.
    cos: [T; SCALED_TERMS],
    fast_limit: T,
}

impl<T: Real> ScaledSinCos<T> {
    pub(crate) fn new(h: T) -> Self {
        let (sin_c, cos_c) = coefficients::<T>();
        let hf = h.to_f64();
        // In f64, each coefficient rounded to `T` once.
        let mut sin = [T::ZERO; SCALED_TERMS];
        let mut cos = [T::ZERO; SCALED_TERMS];
        sin[0] = h;
        cos[0] = T::ONE;
        let mut p = hf;
        for (k, &c) in sin_c.iter().enumerate() {
            p *= hf * hf;
            sin[k + 1] = T::from_f64(c * p);
        }
        let mut p = 1.0;
        for (k, &c) in cos_c.iter().enumerate() {
            p *= hf * hf;
            cos[k + 1] = T::from_f64(c * p);
        }
        // The largest `|a|` whose `|h·a|` is within the no-reduction limit, rounded down
        // (0 for `h = 0`: every `a` then takes the reduced path, which gives (0, 1) too),
        // and at most `trig_limit()`. That cap bounds what a tiny `h` costs: a coefficient
        // rounded to a subnormal, or a subnormal step of the Horner sums, is off by at most
        // the subnormal spacing `d`, which the powers of `a` scale to at most `d·|a|^(2n+1)`
        // (n = 4 for f32, 10 for f64): below 3e-10 (f32) and 1e-200 (f64) for `|a| ≤ 8192`
        // and `524288`, and `a²` stays finite.
        let lim = (no_reduction_limit::<T>().to_f64() / hf.abs()).min(trig_limit::<T>().to_f64());
        let mut fast_limit = T::from_f64(if lim.is_nan() { 0.0 } else { lim });
        if fast_limit.to_f64() > lim {
            fast_limit = T::from_f64(fast_limit.to_f64() * (1.0 - T::EPSILON.to_f64()));
        }
        Self { h, sin, cos, fast_limit }
    }

    /// Largest `|a|` the folded polynomials serve.
    #[cfg(test)]
    pub(crate) fn fast_limit(&self) -> T {
        self.fast_limit
    }

    /// Whether every lane of every `a` is within [`ScaledSinCos::fast_limit`]. A NaN lane
    /// may pass (the tiers' `max` passes over NaN), and then gives NaN as the reduction
    /// would; an infinite one never does.
    #[inline(always)]
    pub(crate) fn fast<S: Simd<T>, const N: usize>(&self, s: S, a: &[S::V; N]) -> bool {
        let mut m = s.abs(a[0]);
        for &v in &a[1..] {
            m = s.max(m, s.abs(v));
        }
        s.all_le(m, s.splat(self.fast_limit))
    }

    /// `(σ·sin(h·a), σ·cos(h·a), k)` of every `a`, as [`sin_cos_up_to_sign`] of `h·a`
    /// returns them; `fast` must be [`ScaledSinCos::fast`] of `a` (then `k = 0`).
    #[inline(always)]
    pub(crate) fn sin_cos_n<S: Simd<T>, const N: usize>(
        &self,
        s: S,
        a: [S::V; N],
        fast: bool,
    ) -> [SinCosK<T, S>; N] {
        let zero = s.splat(T::ZERO);
        let mut out = [(zero, zero, zero); N];
        // Plain loops, not `array::map` or `from_fn`: their closures stayed out of line,
        // outside the tier's target features, so every intrinsic in them became a call.
        if fast {
            let (ns, nc) = if is_f32::<T>() { (5, 5) } else { (11, 12) };
            for (o, &a) in out.iter_mut().zip(&a) {
                let u = s.mul(a, a);
                let horner = |c: &[T]| {
                    let mut acc = s.splat(c[c.len() - 1]);
                    for &cf in c[..c.len() - 1].iter().rev() {
                        acc = s.mul_add(u, acc, s.splat(cf));
                    }
                    acc
                };
                *o = (s.mul(a, horner(&self.sin[..ns])), horner(&self.cos[..nc]), zero);
            }
        } else {
            let h = s.splat(self.h);
            for (o, &a) in out.iter_mut().zip(&a) {
                *o = sin_cos_up_to_sign(s, s.mul(a, h));
            }
        }
        out
    }
}

/// `(sin r, cos r)` for `|r| ≤ π/2` (a few ulp beyond is fine): the polynomials of
/// [`sin_cos_up_to_sign`].
#[inline(always)]
fn sin_cos_reduced<T: Real, S: Simd<T>>(s: S, r: S::V) -> (S::V, S::V) {
    let f = |v: f64| s.splat(T::from_f64(v));
    let r2 = s.mul(r, r);
    let poly = |c: &[f64]| {
        let mut acc = f(c[c.len() - 1]);
        for &cf in c[..c.len() - 1].iter().rev() {
            acc = s.mul_add(r2, acc, f(cf));
        }
        acc
    };
    let (sin, cos) = coefficients::<T>();
    let sr = s.mul_add(s.mul(r, r2), poly(sin), r);
    let cr = s.mul_add(r2, poly(cos), f(1.0));
    (sr, cr)
}

/// The polynomials' coefficients after the leading term, in f64: `sin r ≈ r + r³·P(r²)`,
/// `cos r ≈ 1 + r²·Q(r²)`, `P` and `Q` in increasing powers.
#[inline(always)]
fn coefficients<T: Real>() -> (&'static [f64], &'static [f64]) {
    // 1/n! with alternating signs: odd n from 3 to 21 (sine), even n from 2 to 22 (cosine).
    const SIN: [f64; 10] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 355_687_428_096_000.0,
        -1.0 / 121_645_100_408_832_000.0,
        1.0 / 51_090_942_171_709_440_000.0,
    ];
    const COS: [f64; 11] = [
        -0.5,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
        -1.0 / 6_402_373_705_728_000.0,
        1.0 / 2_432_902_008_176_640_000.0,
        -1.0 / 1_124_000_727_777_607_680_000.0,
    ];
    // f32: sin r ≈ r + r³·P(r²), cos r ≈ 1 + r²·Q(r²) on [−π/2, π/2] (fits above).
    const SIN32: [f64; 4] = [
        -0.166_666_570_964_929_57,
        0.008_333_017_291_305_757,
        -0.000_198_066_151_842_541_36,
        2.600_054_732_243_215e-6,
    ];
    const COS32: [f64; 4] = [
        -0.499_999_322_929_742_6,
        0.041_663_989_452_793_045,
        -0.001_385_592_716_913_210_8,
        2.319_438_614_267_754_8e-5,
    ];
    if is_f32::<T>() { (&SIN32, &COS32) } else { (&SIN, &COS) }
}

/// `(−1)^k` for integer-valued `k` (`|k| < 2²²`): `1 − 2d²` with `d = k − 2⌊k/2⌉ ∈ {−1, 0, 1}`.
#[inline(always)]
pub(crate) fn parity_sign<T: Real, S: Simd<T>>(s: S, k: S::V) -> S::V {
    let d = s.neg_mul_add(s.splat(T::TWO), round_magic(s, s.mul(k, s.splat(T::from_f64(0.5)))), k);
    s.neg_mul_add(s.splat(T::TWO), s.mul(d, d), s.splat(T::ONE))
}

/// `(sin x, cos x)` for `|x| ≤ trig_limit()`: [`sin_cos_up_to_sign`] with its sign applied.
#[inline(always)]
pub(crate) fn sin_cos<T: Real, S: Simd<T>>(s: S, x: S::V) -> (S::V, S::V) {
    let (sn, cs, k) = sin_cos_up_to_sign(s, x);
    let sg = parity_sign(s, k);
    (s.mul(sn, sg), s.mul(cs, sg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Scalar;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// Worst absolute error of [`sin_cos`] and of [`sin_cos_up_to_sign`] (against `σ = (−1)^k`
    /// of its own `k`, which must be `x/π` rounded) over a grid of `|x| ≤ trig_limit()`,
    /// plus the points where `k` changes (`x = (m + ½)π` and its neighbours).
    fn worst<T: Real>() -> f64 {
        let lim = trig_limit::<T>().to_f64();
        let mut xs: Vec<f64> =
            vec![0.0, -0.0, 1e-30, -1e-8, FRAC_PI_4, FRAC_PI_2, PI, 1e3, lim, -lim];
        let mut x = -lim;
        while x <= lim {
            xs.push(x);
            x += lim / 100_000.0 * 1.000_123;
        }
        xs.extend((0..20_000).map(|i| (i as f64 - 10_000.0) * 1e-3));
        for m in -6..6 {
            let edge = T::from_f64((f64::from(m) + 0.5) * PI);
            let mut up = edge;
            let mut down = edge;
            for _ in 0..4 {
                xs.extend([up.to_f64(), down.to_f64()]);
                up = T::from_f64(up.to_f64() * (1.0 + T::EPSILON.to_f64()));
                down = T::from_f64(down.to_f64() * (1.0 - T::EPSILON.to_f64()));
            }
        }
        let mut worst: f64 = 0.0;
        for &x in &xs {
            let xt = T::from_f64(x);
            let (es, ec) = xt.to_f64().sin_cos();
            let (s, c) = sin_cos(Scalar, xt);
            let (us, uc, k) = sin_cos_up_to_sign(Scalar, xt);
            let k = k.to_f64();
            assert_eq!(k, k.round(), "{x}: k = {k} is not an integer");
            // x·(1/π) is rounded before it is, so r may pass π/2 by a few ulp of x.
            assert!((k - xt.to_f64() / PI).abs() <= 0.501, "{x}: k = {k} is not x/π rounded");
            let sg = if k.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
            for (got, want) in [(s, es), (c, ec), (us, sg * es), (uc, sg * ec)] {
                worst = worst.max((got.to_f64() - want).abs());
            }
        }
        worst
    }

    #[test]
    fn sin_cos_f32_within_two_ulp_of_one() {
        let w = worst::<f32>();
        assert!(w <= 2.0 * f64::from(f32::EPSILON), "f32: worst abs error {w:e}");
    }

    #[test]
    fn sin_cos_f64_within_two_ulp_of_one() {
        let w = worst::<f64>();
        assert!(w <= 2.0 * f64::EPSILON, "f64: worst abs error {w:e}");
    }

    /// The no-reduction limit is exact: `L·(1/π) ≤ ½` with the product taken exactly, and
    /// the next value up is beyond ½ (f32) or at it (f64, where the product rounds to ½).
    #[test]
    fn no_reduction_limit_is_exact() {
        let c32 = f64::from(std::f64::consts::FRAC_1_PI as f32);
        let l32 = no_reduction_limit::<f32>();
        assert!(f64::from(l32) * c32 <= 0.5, "f32 limit {l32} reduces");
        assert!(f64::from(l32.next_up()) * c32 > 0.5);
        let (l64, c64) = (no_reduction_limit::<f64>(), std::f64::consts::FRAC_1_PI);
        let p = l64 * c64;
        // p + err is the exact product.
        let err = l64.mul_add(c64, -p);
        assert!(p < 0.5 || (p == 0.5 && err <= 0.0), "f64 limit {l64} reduces");
        assert!(l64.next_up() * c64 >= 0.5);
    }

    /// [`ScaledSinCos`] on every tier of this machine, for scales `h` of every kind (unit
    /// factors, halves, signs, a trajectory's tiny and large `φ/2`): the fast flag set exactly
    /// when every lane is within the fast limit (a NaN lane may go either way); both paths
    /// within two ulp of 1 of f64 (the reduced one of `sin(h·a)` with `h·a` rounded, as its
    /// only input is, the fast one of `sin(h·a)` exact); and wherever the fast path may run,
    /// the reduced path run on the same values within that bound too, so the two agree across
    /// the limit (values on both sides of it, at it, ±0, NaN and infinity, mixed in vectors).
    struct ScaledAgrees<'a, T>(T, &'a [T]);

    impl<T: Real> crate::kernel::simd::Kernel<T> for ScaledAgrees<'_, T> {
        type Output = std::result::Result<(), String>;
        #[inline(always)]
        fn run<S: Simd<T>>(self, s: S) -> Self::Output {
            let (h, xs) = (self.0, self.1);
            let tr = ScaledSinCos::new(h);
            let lim = tr.fast_limit();
            let bound = 2.0 * T::EPSILON.to_f64();
            let l = S::LANES;
            let mut out = [[T::ZERO; 16]; 3];
            for start in 0..xs.len() {
                let vals: [Vec<T>; 2] = std::array::from_fn(|k| {
                    (0..l).map(|j| xs[(start + 7 * k + j) % xs.len()]).collect()
                });
                let v: [S::V; 2] = std::array::from_fn(|k| s.load(&vals[k]));
                let fast = tr.fast(s, &v);
                let want_fast = vals.iter().flatten().all(|x| x.abs() <= lim);
                let nan = vals.iter().flatten().any(|x| x.to_f64().is_nan());
                let beyond = vals.iter().flatten().any(|x| x.abs() > lim);
                if fast != want_fast && (beyond || !nan) {
                    return Err(format!("h = {h:?}, {vals:?}: fast {fast}, expected {want_fast}"));
                }
                // The path the flag picks, and the reduced one wherever the fast one may run.
                let paths: &[bool] = if fast { &[true, false] } else { &[false] };
                for &path in paths {
                    let got = tr.sin_cos_n(s, v, path);
                    for k in 0..2 {
                        for (o, x) in out.iter_mut().zip([got[k].0, got[k].1, got[k].2]) {
                            s.store(o, x);
                        }
                        for j in 0..l {
                            let a = vals[k][j];
                            let (gs, gc, gk) = (out[0][j], out[1][j], out[2][j]);
                            let x = if path { h.to_f64() * a.to_f64() } else { (h * a).to_f64() };
                            if !x.is_finite() {
                                if !(gs.to_f64().is_nan() && gc.to_f64().is_nan()) {
                                    return Err(format!("h = {h:?}, a = {a:?}: ({gs:?}, {gc:?})"));
                                }
                                continue;
                            }
                            let sg = if gk.to_f64().rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
                            let (es, ec) = x.sin_cos();
                            let err =
                                (gs.to_f64() - sg * es).abs().max((gc.to_f64() - sg * ec).abs());
                            if err > bound || (path && gk != T::ZERO) {
                                return Err(format!(
                                    "h = {h:?}, a = {a:?}, fast {path}: ({gs:?}, {gc:?}, k = {gk:?}), \
                                     error {err:e}"
                                ));
                            }
                        }
                    }
                }
            }
            Ok(())
        }
    }

    fn scaled_on_every_tier<T: crate::dispatch::SimdReal>() {
        let scales = [1.0, 0.5, -0.5, PI / 360.0, -PI / 360.0, 1.0 / 400.0, 3e-4, 1e-9, 2.7, 0.0];
        for h in scales.map(T::from_f64) {
            let tr = ScaledSinCos::new(h);
            let lim = tr.fast_limit();
            let mut xs: Vec<T> = vec![T::ZERO, -T::ZERO, T::from_f64(1e-30), T::ONE];
            // At, below and above the limit, by ulps and by a few percent.
            let mut up = lim;
            let mut down = lim;
            for _ in 0..3 {
                xs.extend([up, -up, down, -down]);
                up = T::from_f64(up.to_f64() * (1.0 + T::EPSILON.to_f64()));
                down = T::from_f64(down.to_f64() * (1.0 - T::EPSILON.to_f64()));
            }
            xs.extend([1.03, -1.5, 4.0, 0.97].map(|f| T::from_f64(f * lim.to_f64())));
            xs.extend([T::from_f64(f64::NAN), T::from_f64(f64::INFINITY)]);
            // Long runs within the limit (so whole vectors take the fast path), and wide ones.
            let span = if lim > T::ZERO { lim.to_f64() } else { 1.0 };
            xs.extend((0..200).map(|i| T::from_f64((f64::from(i) - 100.0) * 0.01 * span)));
            xs.extend((0..40).map(|i| T::from_f64((f64::from(i) - 20.0) * 0.17 * span)));
            for tier in crate::dispatch::Tier::available() {
                if let Err(e) = crate::dispatch::run(tier, ScaledAgrees(h, &xs)).unwrap() {
                    panic!("{tier:?}: {e}");
                }
            }
        }
    }

    #[test]
    fn fast_and_reduced_paths_agree_across_the_limit_on_every_tier() {
        scaled_on_every_tier::<f32>();
        scaled_on_every_tier::<f64>();
    }

    #[test]
    fn signed_zero_and_exact_points() {
        for x in [0.0f32, -0.0] {
            let (s, c) = sin_cos(Scalar, x);
            assert_eq!((s, c), (0.0, 1.0), "sin_cos({x:?})");
        }
        // The sign is (−1)^k: one turn of π flips both.
        let (s, c, k) = sin_cos_up_to_sign(Scalar, std::f32::consts::PI);
        assert_eq!(k, 1.0);
        assert!((s.abs() < 1e-6) & (c == 1.0), "σ·(sin π, cos π) = ({s}, {c})");
        for k in [-5.0f32, -2.0, -1.0, -0.0, 0.0, 1.0, 2.0, 3.0, 4097.0] {
            let want = if k.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
            assert_eq!(parity_sign(Scalar, k), want, "(−1)^{k}");
        }
    }
}
