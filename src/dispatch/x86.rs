//! The x86-64 intrinsic tiers. A token (`Avx2`, `Avx512`) can only be obtained from
//! `try_new`, which runs `is_x86_feature_detected!`; every `unsafe` block below is sound
//! because the token it runs under proves the features it uses are present.

use crate::Real;
use crate::kernel::simd::{load_aos3_elementwise, store_aos3_elementwise};
use crate::kernel::{Kernel, Simd};
use core::arch::x86_64::*;
use std::sync::atomic::{AtomicU8, Ordering};

/// Proof that this CPU has AVX2 and FMA. Obtain with [`Avx2::try_new`].
#[derive(Debug, Clone, Copy)]
pub struct Avx2 {
    _private: (),
}

/// Proof that this CPU has AVX-512F (plus AVX2 and FMA). Obtain with [`Avx512::try_new`].
#[derive(Debug, Clone, Copy)]
pub struct Avx512 {
    _private: (),
}

/// A detection result cached in one byte: 0 = not yet known, 1 = absent, 2 = present.
/// One relaxed load per call instead of three calls into std's detection (this sits on the
/// path of every kernel call; ~6 ns of a 16-point call).
#[inline(always)]
fn cached(cell: &AtomicU8, detect: fn() -> bool) -> bool {
    match cell.load(Ordering::Relaxed) {
        2 => true,
        1 => false,
        _ => {
            let yes = detect();
            cell.store(if yes { 2 } else { 1 }, Ordering::Relaxed);
            yes
        }
    }
}

static HAS_AVX2: AtomicU8 = AtomicU8::new(0);
static HAS_AVX512: AtomicU8 = AtomicU8::new(0);

impl Avx2 {
    /// The token, if the CPU has AVX2 and FMA (detected once, cached).
    #[inline]
    pub fn try_new() -> Option<Self> {
        cached(&HAS_AVX2, || is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
            .then_some(Avx2 { _private: () })
    }
}

impl Avx512 {
    /// The token, if the CPU has AVX-512F, AVX2 and FMA (detected once, cached).
    #[inline]
    pub fn try_new() -> Option<Self> {
        cached(&HAS_AVX512, || {
            is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("fma")
        })
        .then_some(Avx512 { _private: () })
    }
}

macro_rules! impl_x86 {
    (
        $tok:ty, $feat:literal, $t:ty, $v:ty, $n:literal, $align:literal,
        $set1:ident, $loadu:ident, $storeu:ident, $stream:ident,
        $mask:ident, $maskload:ident, $maskstore:ident,
        { $($extra:tt)* },
        $add:ident, $sub:ident, $mul:ident, $div:ident, $sqrt:ident, $fmadd:ident, $fnmadd:ident,
        $abs:ident, $max:ident, $all_le:ident
    ) => {
        impl Simd<$t> for $tok {
            type V = $v;
            const LANES: usize = $n;
            const FMA: bool = true;
            const STREAM_ALIGN: usize = $align;
            $($extra)*

            #[inline(always)]
            fn splat(self, v: $t) -> $v {
                // SAFETY: the token proves the CPU has the features of this tier ($feat).
                unsafe { $set1(v) }
            }
            #[inline(always)]
            fn load(self, s: &[$t]) -> $v {
                match s.first_chunk::<$n>() {
                    // SAFETY: `a` is $n readable elements (unaligned load is fine); the
                    // token proves the CPU has $feat.
                    Some(a) => unsafe { $loadu(a.as_ptr()) },
                    None => <Self as Simd<$t>>::splat(self, 0.0),
                }
            }
            #[inline(always)]
            fn store(self, d: &mut [$t], v: $v) {
                if let Some(a) = d.first_chunk_mut::<$n>() {
                    // SAFETY: `a` is $n writable elements exclusively borrowed (unaligned
                    // store is fine); the token proves the CPU has $feat.
                    unsafe { $storeu(a.as_mut_ptr(), v) }
                }
            }
            #[inline(always)]
            fn load_partial(self, s: &[$t]) -> $v {
                let r = s.len().min($n);
                let m = $mask(self, r);
                // SAFETY: only the first `r` lanes are enabled by the mask and they lie
                // within `s`; masked-off lanes are neither read nor able to fault. The token
                // proves the CPU has $feat.
                unsafe { $maskload(s.as_ptr(), m) }
            }
            #[inline(always)]
            fn store_partial(self, d: &mut [$t], v: $v) {
                let r = d.len().min($n);
                let m = $mask(self, r);
                // SAFETY: only the first `r` lanes are enabled and they lie within the
                // exclusively borrowed `d`; masked-off lanes are not written. The token
                // proves $feat.
                unsafe { $maskstore(d.as_mut_ptr(), m, v) }
            }
            #[inline(always)]
            fn store_stream(self, d: &mut [$t], v: $v) {
                if let Some(a) = d.first_chunk_mut::<$n>() {
                    if (a.as_ptr() as usize) % $align == 0 {
                        // The caller fences (`stream_fence`) before the data is relied on.
                        // SAFETY: `a` is $n writable elements exclusively borrowed and
                        // $align-byte aligned (checked above); the token proves $feat.
                        unsafe { $stream(a.as_mut_ptr(), v) }
                    } else {
                        <Self as Simd<$t>>::store(self, a, v)
                    }
                }
            }
            #[inline(always)]
            fn stream_copy(self, d: &mut [$t], src: &[$t]) {
                let m = src.len().min(d.len()) / $n * $n;
                let (d, src) = (&mut d[..m], &src[..m]);
                if (d.as_ptr() as usize) % $align != 0 {
                    for (d, s) in d.chunks_exact_mut($n).zip(src.chunks_exact($n)) {
                        <Self as Simd<$t>>::store(self, d, <Self as Simd<$t>>::load(self, s));
                    }
                    return;
                }
                let (dp, sp) = (d.as_mut_ptr(), src.as_ptr());
                let mut j = 0;
                while j < m {
                    // SAFETY: `j + $n <= m`, so both ranges lie within the slices (`d`
                    // exclusively borrowed); `d` is $align-byte aligned and $n elements are
                    // $align bytes, so every `dp + j` is too; the caller fences
                    // (`stream_fence`); the token proves $feat.
                    unsafe { $stream(dp.add(j), $loadu(sp.add(j))) };
                    j += $n;
                }
            }
            #[inline(always)]
            fn prefetch(self, p: *const $t) {
                // SAFETY: a prefetch is a hint: it never faults and has no effect on the
                // abstract machine, whatever the address; SSE is implied by x86-64.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast::<i8>()) }
            }
            #[inline(always)]
            fn stream_fence(self) {
                // SAFETY: sfence is SSE, implied by x86-64 and by the token's features.
                unsafe { _mm_sfence() }
            }
            #[inline(always)]
            fn add(self, a: $v, b: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $add(a, b) }
            }
            #[inline(always)]
            fn sub(self, a: $v, b: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $sub(a, b) }
            }
            #[inline(always)]
            fn mul(self, a: $v, b: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $mul(a, b) }
            }
            #[inline(always)]
            fn div(self, a: $v, b: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $div(a, b) }
            }
            #[inline(always)]
            fn sqrt(self, a: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $sqrt(a) }
            }
            #[inline(always)]
            fn abs(self, a: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $abs(a) }
            }
            #[inline(always)]
            fn max(self, a: $v, b: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $max(a, b) }
            }
            #[inline(always)]
            fn all_le(self, a: $v, b: $v) -> bool {
                // SAFETY: the token proves the CPU has $feat.
                unsafe { $all_le(a, b) }
            }
            #[inline(always)]
            fn mul_add(self, a: $v, b: $v, c: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat (FMA included).
                unsafe { $fmadd(a, b, c) }
            }
            #[inline(always)]
            fn neg_mul_add(self, a: $v, b: $v, c: $v) -> $v {
                // SAFETY: the token proves the CPU has $feat (FMA included).
                unsafe { $fnmadd(a, b, c) }
            }
        }
    };
}

impl_x86!(
    Avx2,
    "avx2,fma",
    f32,
    __m256,
    8,
    32,
    _mm256_set1_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_stream_ps,
    mask_avx2_ps,
    _mm256_maskload_ps_,
    _mm256_maskstore_ps_,
    {
        const NATIVE_AOS3: bool = true;
        #[inline(always)]
        fn load_aos3(self, s: &[f32]) -> (__m256, __m256, __m256) {
            aos_load_256_ps(self, s)
        }
        #[inline(always)]
        fn store_aos3(self, d: &mut [f32], x: __m256, y: __m256, z: __m256) {
            aos_store_256_ps(self, d, x, y, z)
        }
    },
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps,
    _mm256_sqrt_ps,
    _mm256_fmadd_ps,
    _mm256_fnmadd_ps,
    abs_256_ps,
    _mm256_max_ps,
    all_le_256_ps
);
impl_x86!(
    Avx2,
    "avx2,fma",
    f64,
    __m256d,
    4,
    32,
    _mm256_set1_pd,
    _mm256_loadu_pd,
    _mm256_storeu_pd,
    _mm256_stream_pd,
    mask_avx2_pd,
    _mm256_maskload_pd_,
    _mm256_maskstore_pd_,
    {
        const NATIVE_AOS3: bool = true;
        #[inline(always)]
        fn load_aos3(self, s: &[f64]) -> (__m256d, __m256d, __m256d) {
            aos_load_256_pd(self, s)
        }
        #[inline(always)]
        fn store_aos3(self, d: &mut [f64], x: __m256d, y: __m256d, z: __m256d) {
            aos_store_256_pd(self, d, x, y, z)
        }
    },
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    _mm256_div_pd,
    _mm256_sqrt_pd,
    _mm256_fmadd_pd,
    _mm256_fnmadd_pd,
    abs_256_pd,
    _mm256_max_pd,
    all_le_256_pd
);
impl_x86!(
    Avx512,
    "avx512f",
    f32,
    __m512,
    16,
    64,
    _mm512_set1_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_stream_ps,
    mask16,
    _mm512_maskz_loadu_ps_,
    _mm512_mask_storeu_ps_,
    {
        const NATIVE_AOS3: bool = true;
        #[inline(always)]
        fn load_aos3(self, s: &[f32]) -> (__m512, __m512, __m512) {
            aos_load_512_ps(self, s)
        }
        #[inline(always)]
        fn store_aos3(self, d: &mut [f32], x: __m512, y: __m512, z: __m512) {
            aos_store_512_ps(self, d, x, y, z)
        }
    },
    _mm512_add_ps,
    _mm512_sub_ps,
    _mm512_mul_ps,
    _mm512_div_ps,
    _mm512_sqrt_ps,
    _mm512_fmadd_ps,
    _mm512_fnmadd_ps,
    _mm512_abs_ps,
    _mm512_max_ps,
    all_le_512_ps
);
impl_x86!(
    Avx512,
    "avx512f",
    f64,
    __m512d,
    8,
    64,
    _mm512_set1_pd,
    _mm512_loadu_pd,
    _mm512_storeu_pd,
    _mm512_stream_pd,
    mask8,
    _mm512_maskz_loadu_pd_,
    _mm512_mask_storeu_pd_,
    {
        const NATIVE_AOS3: bool = true;
        #[inline(always)]
        fn load_aos3(self, s: &[f64]) -> (__m512d, __m512d, __m512d) {
            aos_load_512_pd(self, s)
        }
        #[inline(always)]
        fn store_aos3(self, d: &mut [f64], x: __m512d, y: __m512d, z: __m512d) {
            aos_store_512_pd(self, d, x, y, z)
        }
    },
    _mm512_add_pd,
    _mm512_sub_pd,
    _mm512_mul_pd,
    _mm512_div_pd,
    _mm512_sqrt_pd,
    _mm512_fmadd_pd,
    _mm512_fnmadd_pd,
    _mm512_abs_pd,
    _mm512_max_pd,
    all_le_512_pd
);

// The lane-wise helpers of `abs` and `all_le` (ordered, non-signalling `≤`: false for
// NaN), called only under the tier's token like every intrinsic above.

#[inline(always)]
unsafe fn abs_256_ps(a: __m256) -> __m256 {
    // SAFETY: AVX, implied by the caller's `Avx2` token.
    unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), a) }
}
#[inline(always)]
unsafe fn abs_256_pd(a: __m256d) -> __m256d {
    // SAFETY: AVX, implied by the caller's `Avx2` token.
    unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), a) }
}
#[inline(always)]
unsafe fn all_le_256_ps(a: __m256, b: __m256) -> bool {
    // SAFETY: AVX, implied by the caller's `Avx2` token.
    unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(a, b)) == 0xff }
}
#[inline(always)]
unsafe fn all_le_256_pd(a: __m256d, b: __m256d) -> bool {
    // SAFETY: AVX, implied by the caller's `Avx2` token.
    unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(a, b)) == 0xf }
}
#[inline(always)]
unsafe fn all_le_512_ps(a: __m512, b: __m512) -> bool {
    // SAFETY: AVX-512F, proved by the caller's `Avx512` token.
    unsafe { _mm512_cmp_ps_mask::<_CMP_LE_OQ>(a, b) == 0xffff }
}
#[inline(always)]
unsafe fn all_le_512_pd(a: __m512d, b: __m512d) -> bool {
    // SAFETY: AVX-512F, proved by the caller's `Avx512` token.
    unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(a, b) == 0xff }
}

// Lane masks for the partial (tail) loads and stores, and argument-order shims so the
// macro can call every masked intrinsic as `f(ptr, mask[, v])`.

#[inline(always)]
fn mask16(_: Avx512, r: usize) -> __mmask16 {
    if r >= 16 { !0 } else { (1u16 << r) - 1 }
}
#[inline(always)]
fn mask8(_: Avx512, r: usize) -> __mmask8 {
    if r >= 8 { !0 } else { (1u8 << r) - 1 }
}
#[inline(always)]
fn mask_avx2_ps(_: Avx2, r: usize) -> __m256i {
    // SAFETY: AVX2 intrinsics under an `Avx2` token (detected at run time).
    unsafe {
        _mm256_cmpgt_epi32(_mm256_set1_epi32(r as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7))
    }
}
#[inline(always)]
fn mask_avx2_pd(_: Avx2, r: usize) -> __m256i {
    // SAFETY: AVX2 intrinsics under an `Avx2` token (detected at run time).
    unsafe { _mm256_cmpgt_epi64(_mm256_set1_epi64x(r as i64), _mm256_setr_epi64x(0, 1, 2, 3)) }
}
#[inline(always)]
unsafe fn _mm256_maskload_ps_(p: *const f32, m: __m256i) -> __m256 {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm256_maskload_ps(p, m) }
}
#[inline(always)]
unsafe fn _mm256_maskstore_ps_(p: *mut f32, m: __m256i, v: __m256) {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm256_maskstore_ps(p, m, v) }
}
#[inline(always)]
unsafe fn _mm256_maskload_pd_(p: *const f64, m: __m256i) -> __m256d {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm256_maskload_pd(p, m) }
}
#[inline(always)]
unsafe fn _mm256_maskstore_pd_(p: *mut f64, m: __m256i, v: __m256d) {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm256_maskstore_pd(p, m, v) }
}
#[inline(always)]
unsafe fn _mm512_maskz_loadu_ps_(p: *const f32, m: __mmask16) -> __m512 {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm512_maskz_loadu_ps(m, p) }
}
#[inline(always)]
unsafe fn _mm512_mask_storeu_ps_(p: *mut f32, m: __mmask16, v: __m512) {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm512_mask_storeu_ps(p, m, v) }
}
#[inline(always)]
unsafe fn _mm512_maskz_loadu_pd_(p: *const f64, m: __mmask8) -> __m512d {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm512_maskz_loadu_pd(m, p) }
}
#[inline(always)]
unsafe fn _mm512_mask_storeu_pd_(p: *mut f64, m: __mmask8, v: __m512d) {
    // SAFETY: forwarded; the caller upholds the intrinsic's contract.
    unsafe { _mm512_mask_storeu_pd(p, m, v) }
}

// AoS ↔ SoA for 3D points, LANES points (3 registers) at a time.
//
// AVX-512 has two-source lane permutes (vpermt2ps/pd): each coordinate vector is gathered
// from the three input registers with two permutes (the first covers elements < 2·LANES,
// the second takes the rest from the third register), and each output register is built
// from x, y, z the same way. (The blend scheme below was tried for AVX-512 too: 512-bit
// blends share ports 0 and 5 with the permutes and FMAs, 27 uops there per 16 points
// against 21, and it measured slower, both with `static` tables.) The index tables are
// `const`, not `static`: the instantiating crate then sees their values and keeps them in
// registers (2.2 → 3.6 Gpoints/s at N = 1k).
//
// AVX2 f32 works in 128-bit halves: three whole-vector loads, then one blend, one
// cross-lane `vperm2f128` and one blend put points 0–3 in the low halves and 4–7 in the high
// halves of three registers, and five in-lane `shufps` give x, y, z in point order; storing
// runs six `shufps`, two `vperm2f128` and a blend, and three whole-vector stores. (The
// in-lane transposition is that of Intel's "3D Vector Normalization Using 256-Bit Intel
// AVX" note.) The halves used to be formed by six 128-bit loads and three inserts and
// written by six 128-bit stores (three of them `vextractf128`): in a loop of 8-point steps
// over 2k–1M points in place (one thread, best of 9, load 3.9) the whole-vector form ran
// 9.5–10.3 cycles per 8 points against 10.2–10.6. Six blends and three in-lane permutes
// each way instead of the `shufps` (to move work off the two shuffle pipes) measured the
// same, 9.5–11.1 (docs/benchmarks.md, "AoS in place on AVX2"). This replaced two blends and a cross-lane `vpermps` per register each
// way, which measured 14–15 cycles per 8 points in L1 on AMD Zen 3.
//
// AVX2 f64: the 128-bit halves of the three loaded registers are regrouped (two blends and
// one `vperm2f128`) into x0 y0 | x2 y2, z0 x1 | z2 x3 and y1 z1 | y3 z3, and one in-lane
// `shufpd` per coordinate then gives x, y, z in point order; storing runs the same steps
// backwards. Six vector operations each way, one of them cross-lane, where the form before
// (two blends per coordinate, then a cross-lane `vpermpd` each) took nine with three.

/// `_MM_SHUFFLE(a, b, c, d)`: the `shufps` immediate taking element `d` to lane 0, `c` to 1
/// (both from the first source), `b` to 2 and `a` to 3 (from the second), in each 128-bit half.
const fn shuf(a: i32, b: i32, c: i32, d: i32) -> i32 {
    (a << 6) | (b << 4) | (c << 2) | d
}

#[inline(always)]
fn aos_load_256_ps(s: Avx2, src: &[f32]) -> (__m256, __m256, __m256) {
    let Some(a) = src.first_chunk::<24>() else {
        return load_aos3_elementwise::<f32, _>(s, src);
    };
    let p = a.as_ptr();
    // SAFETY: `a` holds 24 readable f32, read as three unaligned vectors; the token proves
    // AVX (blend, perm2f128, shufps).
    unsafe {
        // r0 = x0 y0 z0 x1 | y1 z1 x2 y2, r1 = z2 x3 y3 z3 | x4 y4 z4 x5, r2 = y5 … | z6 x7 y7 z7.
        let (r0, r1, r2) =
            (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)), _mm256_loadu_ps(p.add(16)));
        // Points 0–3 in the low halves, 4–7 in the high halves (one blend, one cross-lane
        // permute, one blend): m03 = x0 y0 z0 x1 | x4 y4 z4 x5, m14 = y1 z1 x2 y2 | …,
        // m25 = z2 x3 y3 z3 | ….
        let m03 = _mm256_blend_ps::<0xf0>(r0, r1);
        let m14 = _mm256_permute2f128_ps::<0x21>(r0, r2);
        let m25 = _mm256_blend_ps::<0xf0>(r1, r2);
        let xy = _mm256_shuffle_ps::<{ shuf(2, 1, 3, 2) }>(m14, m25); // x2 y2 x3 y3
        let yz = _mm256_shuffle_ps::<{ shuf(1, 0, 2, 1) }>(m03, m14); // y0 z0 y1 z1
        (
            _mm256_shuffle_ps::<{ shuf(2, 0, 3, 0) }>(m03, xy),
            _mm256_shuffle_ps::<{ shuf(3, 1, 2, 0) }>(yz, xy),
            _mm256_shuffle_ps::<{ shuf(3, 0, 3, 1) }>(yz, m25),
        )
    }
}

#[inline(always)]
fn aos_store_256_ps(s: Avx2, dst: &mut [f32], x: __m256, y: __m256, z: __m256) {
    let Some(a) = dst.first_chunk_mut::<24>() else {
        return store_aos3_elementwise::<f32, _>(s, dst, x, y, z);
    };
    let p = a.as_mut_ptr();
    // SAFETY: `a` holds 24 writable f32 exclusively borrowed, written as three unaligned
    // vectors; the token proves AVX.
    unsafe {
        let xy = _mm256_shuffle_ps::<{ shuf(2, 0, 2, 0) }>(x, y); // x0 x2 y0 y2
        let yz = _mm256_shuffle_ps::<{ shuf(3, 1, 3, 1) }>(y, z); // y1 y3 z1 z3
        let zx = _mm256_shuffle_ps::<{ shuf(3, 1, 2, 0) }>(z, x); // z0 z2 x1 x3
        let r03 = _mm256_shuffle_ps::<{ shuf(2, 0, 2, 0) }>(xy, zx); // x0 y0 z0 x1
        let r14 = _mm256_shuffle_ps::<{ shuf(3, 1, 2, 0) }>(yz, xy); // y1 z1 x2 y2
        let r25 = _mm256_shuffle_ps::<{ shuf(3, 1, 3, 1) }>(zx, yz); // z2 x3 y3 z3
        // The inverse of the load's half exchange: three whole-vector stores.
        _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(r03, r14));
        _mm256_storeu_ps(p.add(8), _mm256_blend_ps::<0xf0>(r25, r03));
        _mm256_storeu_ps(p.add(16), _mm256_permute2f128_ps::<0x31>(r14, r25));
    }
}

#[inline(always)]
fn aos_load_256_pd(s: Avx2, src: &[f64]) -> (__m256d, __m256d, __m256d) {
    let Some(a) = src.first_chunk::<12>() else {
        return load_aos3_elementwise::<f64, _>(s, src);
    };
    let p = a.as_ptr();
    // SAFETY: `a` holds 12 readable f64, read as three unaligned vectors; the token proves
    // AVX (blend, perm2f128, shufpd).
    unsafe {
        // r0 = x0 y0 z0 x1, r1 = y1 z1 x2 y2, r2 = z2 x3 y3 z3.
        let (r0, r1, r2) =
            (_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4)), _mm256_loadu_pd(p.add(8)));
        let t0 = _mm256_blend_pd::<0b1100>(r0, r1); // x0 y0 | x2 y2
        let t1 = _mm256_permute2f128_pd::<0x21>(r0, r2); // z0 x1 | z2 x3
        let t2 = _mm256_blend_pd::<0b1100>(r1, r2); // y1 z1 | y3 z3
        (
            _mm256_shuffle_pd::<0b1010>(t0, t1),
            _mm256_shuffle_pd::<0b0101>(t0, t2),
            _mm256_shuffle_pd::<0b1010>(t1, t2),
        )
    }
}

#[inline(always)]
fn aos_store_256_pd(s: Avx2, dst: &mut [f64], x: __m256d, y: __m256d, z: __m256d) {
    let Some(a) = dst.first_chunk_mut::<12>() else {
        return store_aos3_elementwise::<f64, _>(s, dst, x, y, z);
    };
    let p = a.as_mut_ptr();
    // SAFETY: `a` holds 12 writable f64 exclusively borrowed, written as three unaligned
    // vectors; the token proves AVX.
    unsafe {
        let t0 = _mm256_shuffle_pd::<0b0000>(x, y); // x0 y0 | x2 y2
        let t1 = _mm256_shuffle_pd::<0b1010>(z, x); // z0 x1 | z2 x3
        let t2 = _mm256_shuffle_pd::<0b1111>(y, z); // y1 z1 | y3 z3
        _mm256_storeu_pd(p, _mm256_permute2f128_pd::<0x20>(t0, t1));
        _mm256_storeu_pd(p.add(4), _mm256_blend_pd::<0b1100>(t2, t0));
        _mm256_storeu_pd(p.add(8), _mm256_permute2f128_pd::<0x31>(t1, t2));
    }
}

macro_rules! aos_index_tables {
    ($name:ident, $int:ty, $l:literal) => {
        /// Permute indices for LANES = $l: [load1 x,y,z; load2 x,y,z; store1 0..3; store2 0..3].
        const fn $name() -> [[$int; $l]; 12] {
            let l = $l;
            let mut t = [[0 as $int; $l]; 12];
            let mut c = 0;
            while c < 3 {
                let mut i = 0;
                while i < l {
                    let g = 3 * i + c;
                    t[c][i] = if g < 2 * l { g as $int } else { 0 };
                    t[3 + c][i] = if g < 2 * l { i as $int } else { (l + g - 2 * l) as $int };
                    let g = l * c + i;
                    let (p, k) = (g / 3, g % 3);
                    t[6 + c][i] = match k {
                        0 => p as $int,
                        1 => (l + p) as $int,
                        _ => 0,
                    };
                    t[9 + c][i] = if k == 2 { (l + p) as $int } else { i as $int };
                    i += 1;
                }
                c += 1;
            }
            t
        }
    };
}
aos_index_tables!(aos_idx_ps, i32, 16);
aos_index_tables!(aos_idx_pd, i64, 8);
const AOS_IDX_PS: [[i32; 16]; 12] = aos_idx_ps();
const AOS_IDX_PD: [[i64; 8]; 12] = aos_idx_pd();

#[inline(always)]
fn aos_load_512_ps(s: Avx512, src: &[f32]) -> (__m512, __m512, __m512) {
    let Some(a) = src.first_chunk::<48>() else {
        return load_aos3_elementwise::<f32, _>(s, src);
    };
    let p = a.as_ptr();
    let t = &AOS_IDX_PS;
    // SAFETY: `a` holds 48 readable f32, read as three unaligned vectors; each index table
    // row has 16 i32; the token proves AVX-512F.
    unsafe {
        let r = [_mm512_loadu_ps(p), _mm512_loadu_ps(p.add(16)), _mm512_loadu_ps(p.add(32))];
        let ix = |k: usize| _mm512_loadu_epi32(t[k].as_ptr());
        let c = |k: usize| {
            _mm512_permutex2var_ps(_mm512_permutex2var_ps(r[0], ix(k), r[1]), ix(3 + k), r[2])
        };
        (c(0), c(1), c(2))
    }
}

#[inline(always)]
fn aos_store_512_ps(s: Avx512, dst: &mut [f32], x: __m512, y: __m512, z: __m512) {
    let Some(a) = dst.first_chunk_mut::<48>() else {
        return store_aos3_elementwise::<f32, _>(s, dst, x, y, z);
    };
    let p = a.as_mut_ptr();
    let t = &AOS_IDX_PS;
    // SAFETY: `a` holds 48 writable f32 exclusively borrowed, written as three unaligned
    // vectors; each index table row has 16 i32; the token proves AVX-512F.
    unsafe {
        let ix = |k: usize| _mm512_loadu_epi32(t[k].as_ptr());
        let o = |k: usize| {
            _mm512_permutex2var_ps(_mm512_permutex2var_ps(x, ix(6 + k), y), ix(9 + k), z)
        };
        _mm512_storeu_ps(p, o(0));
        _mm512_storeu_ps(p.add(16), o(1));
        _mm512_storeu_ps(p.add(32), o(2));
    }
}

#[inline(always)]
fn aos_load_512_pd(s: Avx512, src: &[f64]) -> (__m512d, __m512d, __m512d) {
    let Some(a) = src.first_chunk::<24>() else {
        return load_aos3_elementwise::<f64, _>(s, src);
    };
    let p = a.as_ptr();
    let t = &AOS_IDX_PD;
    // SAFETY: `a` holds 24 readable f64, read as three unaligned vectors; each index table
    // row has 8 i64; the token proves AVX-512F.
    unsafe {
        let r = [_mm512_loadu_pd(p), _mm512_loadu_pd(p.add(8)), _mm512_loadu_pd(p.add(16))];
        let ix = |k: usize| _mm512_loadu_epi64(t[k].as_ptr());
        let c = |k: usize| {
            _mm512_permutex2var_pd(_mm512_permutex2var_pd(r[0], ix(k), r[1]), ix(3 + k), r[2])
        };
        (c(0), c(1), c(2))
    }
}

#[inline(always)]
fn aos_store_512_pd(s: Avx512, dst: &mut [f64], x: __m512d, y: __m512d, z: __m512d) {
    let Some(a) = dst.first_chunk_mut::<24>() else {
        return store_aos3_elementwise::<f64, _>(s, dst, x, y, z);
    };
    let p = a.as_mut_ptr();
    let t = &AOS_IDX_PD;
    // SAFETY: `a` holds 24 writable f64 exclusively borrowed, written as three unaligned
    // vectors; each index table row has 8 i64; the token proves AVX-512F.
    unsafe {
        let ix = |k: usize| _mm512_loadu_epi64(t[k].as_ptr());
        let o = |k: usize| {
            _mm512_permutex2var_pd(_mm512_permutex2var_pd(x, ix(6 + k), y), ix(9 + k), z)
        };
        _mm512_storeu_pd(p, o(0));
        _mm512_storeu_pd(p.add(8), o(1));
        _mm512_storeu_pd(p.add(16), o(2));
    }
}

// The entry points: the generic kernel, all `#[inline(always)]`, collapses into these
// functions and is compiled with the tier's features.

#[target_feature(enable = "avx2,fma")]
fn entry_avx2<T: Real, K: Kernel<T>>(s: Avx2, k: K) -> K::Output
where
    Avx2: Simd<T>,
{
    k.run(s)
}

#[target_feature(enable = "avx512f,avx2,fma")]
fn entry_avx512<T: Real, K: Kernel<T>>(s: Avx512, k: K) -> K::Output
where
    Avx512: Simd<T>,
{
    k.run(s)
}

#[inline]
pub(super) fn run_avx2<T: Real, K: Kernel<T>>(s: Avx2, k: K) -> K::Output
where
    Avx2: Simd<T>,
{
    // SAFETY: an `Avx2` token exists only if `Avx2::try_new` detected AVX2 and FMA.
    unsafe { entry_avx2(s, k) }
}

#[inline]
pub(super) fn run_avx512<T: Real, K: Kernel<T>>(s: Avx512, k: K) -> K::Output
where
    Avx512: Simd<T>,
{
    // SAFETY: an `Avx512` token exists only if `Avx512::try_new` detected AVX-512F, AVX2
    // and FMA.
    unsafe { entry_avx512(s, k) }
}
