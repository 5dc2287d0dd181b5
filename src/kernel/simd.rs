//! The small SIMD vocabulary every block kernel is written in, and the two safe tiers.
//!
//! A tier is a zero-sized *token* type implementing [`Simd<T>`] for `T = f32` and `f64`.
//! Holding a token is the proof that the CPU can run its instructions: the safe tiers
//! ([`Scalar`], [`Wide`]) can be built by anyone; the intrinsic tiers (`Avx2`, `Avx512` in
//! [`crate::dispatch`]) only come out of run-time feature detection.

use crate::Real;

/// The widest vector any tier uses, in elements (AVX-512 f32). Tail buffers are this long.
pub const MAX_LANES: usize = 16;

/// Lanes of `T` and the handful of operations the block kernels need.
///
/// Every method is `#[inline(always)]` in every implementation: the kernels are only fast
/// when the whole call tree collapses into the `#[target_feature]` entry point that
/// instantiated them (an out-of-line call would be compiled without the tier's features).
///
/// `load`/`store` take slices at least [`Simd::LANES`] long and touch exactly the first
/// `LANES` elements; shorter slices are a bug in the kernel and give zero lanes / no store
/// rather than undefined behaviour.
pub trait Simd<T: Real>: Copy + Send + Sync + 'static {
    /// The vector type.
    type V: Copy;
    /// Elements per vector: between 1 and [`MAX_LANES`] (the drivers' stack buffers are
    /// that long).
    const LANES: usize;
    /// Whether [`Simd::mul_add`] is a fused multiply-add (one rounding) on this tier.
    const FMA: bool;

    /// All lanes set to `v`.
    fn splat(self, v: T) -> Self::V;
    /// Loads the first `LANES` elements of `s` (no alignment needed).
    fn load(self, s: &[T]) -> Self::V;
    /// Stores into the first `LANES` elements of `d` (no alignment needed).
    fn store(self, d: &mut [T], v: Self::V);
    /// Loads the first `min(s.len(), LANES)` elements of `s`; the other lanes are zero.
    /// The tail path: must give the lanes exactly what [`Simd::load`] would.
    #[inline(always)]
    fn load_partial(self, s: &[T]) -> Self::V {
        let mut b = [T::ZERO; MAX_LANES];
        for (d, v) in b.iter_mut().zip(s.iter().take(Self::LANES)) {
            *d = *v;
        }
        self.load(&b)
    }
    /// Stores the first `min(d.len(), LANES)` lanes of `v` into `d`.
    #[inline(always)]
    fn store_partial(self, d: &mut [T], v: Self::V) {
        let mut b = [T::ZERO; MAX_LANES];
        self.store(&mut b, v);
        for (d, v) in d.iter_mut().zip(b.iter().take(Self::LANES)) {
            *d = *v;
        }
    }
    /// Stores bypassing the caches when `d` is aligned to [`Simd::STREAM_ALIGN`] bytes,
    /// an ordinary store otherwise. Call [`Simd::stream_fence`] after the last one.
    #[inline(always)]
    fn store_stream(self, d: &mut [T], v: Self::V) {
        self.store(d, v);
    }
    /// Copies the whole vectors of `src` (its length rounded down to `LANES`) into `d` with
    /// [`Simd::store_stream`]. The intrinsic tiers test `d`'s alignment once for the run
    /// instead of once a store.
    #[inline(always)]
    fn stream_copy(self, d: &mut [T], src: &[T]) {
        let mut j = 0;
        while j + Self::LANES <= src.len().min(d.len()) {
            let v = self.load(&src[j..j + Self::LANES]);
            self.store_stream(&mut d[j..j + Self::LANES], v);
            j += Self::LANES;
        }
    }
    /// Hints the CPU to fetch the cache line at `p` into the caches; never faults, never
    /// dereferences in the Rust sense (any address is fine). No-op by default.
    #[inline(always)]
    fn prefetch(self, p: *const T) {
        let _ = p;
    }
    /// Orders the preceding streaming stores before any later store (an `sfence` on x86).
    #[inline(always)]
    fn stream_fence(self) {}
    /// Alignment in bytes [`Simd::store_stream`] needs to bypass the caches.
    const STREAM_ALIGN: usize = 1;
    /// Whether [`Simd::load_aos3`] / [`Simd::store_aos3`] are register shuffles; if not,
    /// AoS kernels go through stack SoA blocks instead, which is faster than the default
    /// element-by-element methods.
    const NATIVE_AOS3: bool = false;
    /// Splits the first `3·LANES` elements `x0 y0 z0 x1 y1 z1 …` of `s` into (x, y, z);
    /// missing elements read as zero.
    #[inline(always)]
    fn load_aos3(self, s: &[T]) -> (Self::V, Self::V, Self::V) {
        load_aos3_elementwise(self, s)
    }
    /// Interleaves (x, y, z) into the first `3·LANES` elements of `d` (fewer if `d` is
    /// shorter).
    #[inline(always)]
    fn store_aos3(self, d: &mut [T], x: Self::V, y: Self::V, z: Self::V) {
        store_aos3_elementwise(self, d, x, y, z)
    }
    /// `a + b`.
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a - b`.
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b`.
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a / b` (correctly rounded on every tier).
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// Square root (correctly rounded on every tier).
    fn sqrt(self, a: Self::V) -> Self::V;
    /// `|a|` (exact: clears the sign bit).
    fn abs(self, a: Self::V) -> Self::V;
    /// The larger of `a` and `b` per lane; where either is NaN, either may be returned.
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    /// Whether `a ≤ b` in every lane (false for a NaN lane): a lane-wise test with one
    /// branch, for a kernel's fast path.
    fn all_le(self, a: Self::V, b: Self::V) -> bool;
    /// `-a` (exact: multiplies by −1).
    #[inline(always)]
    fn neg(self, a: Self::V) -> Self::V {
        self.mul(self.splat(-T::ONE), a)
    }
    /// `a * b + c`: fused (one rounding) when [`Simd::FMA`], else a multiply then an add.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `c - a * b`: fused when [`Simd::FMA`], else a multiply then a subtract.
    fn neg_mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
}

/// [`Simd::load_aos3`] element by element through a stack buffer (any tier).
#[inline(always)]
pub(crate) fn load_aos3_elementwise<T: Real, S: Simd<T>>(s: S, src: &[T]) -> (S::V, S::V, S::V) {
    let mut b = [[T::ZERO; MAX_LANES]; 3];
    for (i, p) in src.chunks_exact(3).take(S::LANES).enumerate() {
        b[0][i] = p[0];
        b[1][i] = p[1];
        b[2][i] = p[2];
    }
    (s.load(&b[0]), s.load(&b[1]), s.load(&b[2]))
}

/// [`Simd::store_aos3`] element by element through a stack buffer (any tier).
#[inline(always)]
pub(crate) fn store_aos3_elementwise<T: Real, S: Simd<T>>(
    s: S,
    dst: &mut [T],
    x: S::V,
    y: S::V,
    z: S::V,
) {
    let mut b = [[T::ZERO; MAX_LANES]; 3];
    s.store(&mut b[0], x);
    s.store(&mut b[1], y);
    s.store(&mut b[2], z);
    for (i, p) in dst.chunks_exact_mut(3).take(S::LANES).enumerate() {
        p.copy_from_slice(&[b[0][i], b[1][i], b[2][i]]);
    }
}

/// A kernel runnable on any tier: the unit [`crate::dispatch::run`] instantiates inside
/// each tier's `#[target_feature]` entry point.
///
/// Implementations must mark `run` `#[inline(always)]` (see [`Simd`]).
pub trait Kernel<T: Real> {
    /// What the kernel returns.
    type Output;
    /// Runs the kernel with the tier token `simd`.
    fn run<S: Simd<T>>(self, simd: S) -> Self::Output;
}

/// The scalar reference tier: one element per "vector", plain multiply then add, no FMA.
/// This is the specification every other tier is tested against.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Scalar;

impl<T: Real> Simd<T> for Scalar {
    type V = T;
    const LANES: usize = 1;
    const FMA: bool = false;

    #[inline(always)]
    fn splat(self, v: T) -> T {
        v
    }
    #[inline(always)]
    fn load(self, s: &[T]) -> T {
        s.first().copied().unwrap_or(T::ZERO)
    }
    #[inline(always)]
    fn store(self, d: &mut [T], v: T) {
        if let Some(slot) = d.first_mut() {
            *slot = v;
        }
    }
    #[inline(always)]
    fn add(self, a: T, b: T) -> T {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: T, b: T) -> T {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: T, b: T) -> T {
        a * b
    }
    #[inline(always)]
    fn div(self, a: T, b: T) -> T {
        a / b
    }
    #[inline(always)]
    fn sqrt(self, a: T) -> T {
        a.sqrt()
    }
    #[inline(always)]
    fn abs(self, a: T) -> T {
        a.abs()
    }
    #[inline(always)]
    fn max(self, a: T, b: T) -> T {
        a.max(b)
    }
    #[inline(always)]
    fn all_le(self, a: T, b: T) -> bool {
        a <= b
    }
    #[inline(always)]
    fn mul_add(self, a: T, b: T, c: T) -> T {
        // Deliberately unfused: `f32::mul_add` without FMA in the build is a libm call.
        a * b + c
    }
    #[inline(always)]
    fn neg_mul_add(self, a: T, b: T, c: T) -> T {
        c - a * b
    }
}

/// The portable tier on the `wide` crate: `f32x8` / `f64x4`. Its instruction set is fixed
/// when the crate is compiled (SSE2 on a default x86-64 build, NEON on aarch64, AVX with
/// target-cpu flags), so it is never "dispatched" — it is the best a default build has
/// without run-time detection. Multiply-add is unfused, so it matches [`Scalar`] bit for bit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wide;

macro_rules! impl_wide {
    ($t:ty, $v:ty, $n:literal) => {
        impl Simd<$t> for Wide {
            type V = $v;
            const LANES: usize = $n;
            const FMA: bool = false;

            #[inline(always)]
            fn splat(self, v: $t) -> $v {
                <$v>::splat(v)
            }
            #[inline(always)]
            fn load(self, s: &[$t]) -> $v {
                match s.first_chunk::<$n>() {
                    Some(a) => <$v>::new(*a),
                    None => <$v>::splat(0.0),
                }
            }
            #[inline(always)]
            fn store(self, d: &mut [$t], v: $v) {
                if let Some(a) = d.first_chunk_mut::<$n>() {
                    *a = v.to_array();
                }
            }
            #[inline(always)]
            fn add(self, a: $v, b: $v) -> $v {
                a + b
            }
            #[inline(always)]
            fn sub(self, a: $v, b: $v) -> $v {
                a - b
            }
            #[inline(always)]
            fn mul(self, a: $v, b: $v) -> $v {
                a * b
            }
            #[inline(always)]
            fn div(self, a: $v, b: $v) -> $v {
                a / b
            }
            #[inline(always)]
            fn sqrt(self, a: $v) -> $v {
                a.sqrt()
            }
            #[inline(always)]
            fn abs(self, a: $v) -> $v {
                a.abs()
            }
            #[inline(always)]
            fn max(self, a: $v, b: $v) -> $v {
                a.fast_max(b)
            }
            #[inline(always)]
            fn all_le(self, a: $v, b: $v) -> bool {
                a.simd_le(b).all()
            }
            #[inline(always)]
            fn mul_add(self, a: $v, b: $v, c: $v) -> $v {
                a * b + c
            }
            #[inline(always)]
            fn neg_mul_add(self, a: $v, b: $v, c: $v) -> $v {
                c - a * b
            }
        }
    };
}
impl_wide!(f32, wide::f32x8, 8);
impl_wide!(f64, wide::f64x4, 4);
