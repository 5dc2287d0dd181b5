//! SIMD tiers: detection (once, cached), forcing, and the `#[target_feature]` entry points
//! that instantiate the generic kernels of [`crate::kernel`]. The only module with `unsafe`.
//!
//! # Tiers
//!
//! | tier | instructions | f32 lanes | f64 lanes | multiply-add |
//! |------|--------------|-----------|-----------|--------------|
//! | [`Tier::Scalar`] | plain Rust, the reference | 1 | 1 | unfused |
//! | [`Tier::Wide`] | `wide` crate: SSE2 (x86-64 default build), NEON (aarch64) | 8 | 4 | unfused |
//! | [`Tier::Avx2`] | AVX2 + FMA intrinsics, chosen at run time | 8 | 4 | fused |
//! | [`Tier::Avx512`] | AVX-512F intrinsics, chosen at run time | 16 | 8 | fused |
//!
//! `wide` fixes its instruction set when it is compiled, so it cannot be switched at run
//! time; the AVX tiers are separate instantiations behind `is_x86_feature_detected!`.
//! [`Tier::best`] is the widest tier the CPU runs. The environment variable
//! `ROTBATCH_TIER=scalar|wide|avx2|avx512` overrides it for [`Engine::new`]; an unknown or
//! unsupported value is an [`ErrorKind::Tier`] error, never a silent fallback.
//!
//! # Accuracy
//!
//! Scalar and Wide give bit-identical results. The FMA tiers round less often, so they
//! differ from Scalar by at most the sum of both error bounds. For the matrix and affine
//! kernels every tier satisfies, per output coordinate `i`,
//! `|p'_i − exact_i| ≤ 4·ε·(Σ_j |m_ij|·|p_j| + |t_i|)` (ε = `T::EPSILON` = 2u). The row is
//! evaluated as `m_i2·z + (m_i1·y + (m_i0·x + t_i))`: each term passes through at most four
//! roundings, so the classical bound is γ₄ ≈ 4u = 2ε (Higham, *Accuracy and Stability of
//! Numerical Algorithms*, §3.1); fused tiers round less. The stated 4ε is that with a factor
//! 2 to spare, and is what the tests check. For the quaternion sandwich with a unit `q`
//! rounded to `T`, the bound is `16·ε·|p|` (|q|² = 1 + O(ε) scales the result, then two
//! nested cross products, each at most 2|u||p|).
//!
//! Within one tier results are bit-identical whatever the thread count, chunking or
//! alignment (see [`crate::kernel::drive`]).
//!
//! # Alignment
//!
//! No operation needs aligned buffers, so none returns [`ErrorKind::Misaligned`]: loads and
//! stores are unaligned, and streaming stores start at the first 64-byte (AVX-512) or
//! 32-byte (AVX2) aligned output address, the head before it going through the tail path;
//! an output array aligned differently from x falls back to ordinary stores. A
//! [`crate::PointCloud`] is 64-byte aligned, so it streams all the way.
//!
//! # Stores and threads
//!
//! Out-of-place operations use streaming stores from
//! [`DEFAULT_STREAM_THRESHOLD_BYTES`] of output on ([`StorePolicy`]). `par_*` operations
//! split the batch across the *current* rayon pool (run them inside
//! `ThreadPool::install` to choose the threads) from [`DEFAULT_PAR_THRESHOLD`] points on,
//! in chunks that are multiples of [`CHUNK_QUANTUM`] points; below it they run on the
//! calling thread.

mod engine;
#[cfg(target_arch = "x86_64")]
mod x86;

pub use engine::{
    CHUNK_QUANTUM, DEFAULT_PAR_THRESHOLD, DEFAULT_STREAM_THRESHOLD_BYTES, Engine, StorePolicy,
};
#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

use crate::kernel::{Kernel, Scalar, Simd, Wide};
use crate::{Error, ErrorKind, Real, Result};
use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

/// The environment variable that forces a tier for [`Engine::new`].
pub const TIER_ENV: &str = "ROTBATCH_TIER";

/// A SIMD instruction tier. Ordered from narrowest to widest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Tier {
    /// Plain Rust, one element at a time, unfused multiply-add: the specification.
    Scalar,
    /// The portable `wide` tier (SSE2 on default x86-64 builds, NEON on aarch64).
    Wide,
    /// AVX2 with FMA, 256-bit (x86-64, detected at run time).
    Avx2,
    /// AVX-512F, 512-bit (x86-64, detected at run time).
    Avx512,
}

impl Tier {
    /// Every tier, narrowest first.
    pub const ALL: [Tier; 4] = [Tier::Scalar, Tier::Wide, Tier::Avx2, Tier::Avx512];

    /// The lower-case name used by `FromStr` and `ROTBATCH_TIER`.
    pub fn name(self) -> &'static str {
        match self {
            Tier::Scalar => "scalar",
            Tier::Wide => "wide",
            Tier::Avx2 => "avx2",
            Tier::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the tier.
    pub fn is_supported(self) -> bool {
        match self {
            Tier::Scalar | Tier::Wide => true,
            #[cfg(target_arch = "x86_64")]
            Tier::Avx2 => Avx2::try_new().is_some(),
            #[cfg(target_arch = "x86_64")]
            Tier::Avx512 => Avx512::try_new().is_some(),
            #[cfg(not(target_arch = "x86_64"))]
            Tier::Avx2 | Tier::Avx512 => false,
        }
    }

    /// The tiers this CPU can run, narrowest first.
    pub fn available() -> Vec<Tier> {
        Tier::ALL.into_iter().filter(|t| t.is_supported()).collect()
    }

    /// The widest tier this CPU can run (detected once, cached).
    pub fn best() -> Tier {
        static BEST: OnceLock<Tier> = OnceLock::new();
        *BEST.get_or_init(|| {
            Tier::ALL.into_iter().rev().find(|t| t.is_supported()).unwrap_or(Tier::Scalar)
        })
    }

    /// Elements of `T` per vector on this tier.
    pub fn lanes<T: SimdReal>(self) -> usize {
        T::lanes(self)
    }

    /// `Ok(self)` if this CPU can run the tier, else an [`ErrorKind::Tier`] error naming it
    /// and the tiers that are available.
    pub fn check(self) -> Result<Tier> {
        if self.is_supported() {
            Ok(self)
        } else {
            let avail: Vec<_> = Tier::available().iter().map(|t| t.name()).collect();
            Err(Error::new(
                ErrorKind::Tier,
                format!(
                    "SIMD tier `{}` is not supported by this CPU (available: {})",
                    self.name(),
                    avail.join(", ")
                ),
            ))
        }
    }

    /// The tier selected by a value of `ROTBATCH_TIER`: `None` or an empty string means
    /// [`Tier::best`]; otherwise the value must name a tier this CPU supports.
    ///
    /// ```
    /// use rotbatch::dispatch::Tier;
    /// assert_eq!(Tier::from_env_value(Some("scalar")).unwrap(), Tier::Scalar);
    /// assert_eq!(Tier::from_env_value(None).unwrap(), Tier::best());
    /// assert!(Tier::from_env_value(Some("sse9")).is_err());
    /// ```
    pub fn from_env_value(value: Option<&str>) -> Result<Tier> {
        match value.map(str::trim) {
            None | Some("") => Ok(Tier::best()),
            Some(v) => v
                .parse::<Tier>()
                .and_then(Tier::check)
                .map_err(|e| Error::new(e.kind(), format!("{TIER_ENV}={v}: {}", e.message()))),
        }
    }

    /// The tier `ROTBATCH_TIER` selects (read once per process), or [`Tier::best`] if unset.
    pub fn from_env() -> Result<Tier> {
        static ENV: OnceLock<std::result::Result<Tier, String>> = OnceLock::new();
        ENV.get_or_init(|| {
            let v = std::env::var(TIER_ENV).ok();
            Tier::from_env_value(v.as_deref()).map_err(|e| e.message().to_owned())
        })
        .clone()
        .map_err(|m| Error::new(ErrorKind::Tier, m))
    }
}

impl fmt::Display for Tier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Tier {
    type Err = Error;

    /// Parses `scalar`, `wide`, `avx2` or `avx512` (ASCII case-insensitive). Does not check
    /// that the CPU supports the tier; see [`Tier::check`].
    fn from_str(s: &str) -> Result<Tier> {
        let t = s.trim();
        Tier::ALL.into_iter().find(|tier| tier.name().eq_ignore_ascii_case(t)).ok_or_else(|| {
            Error::new(
                ErrorKind::Tier,
                format!("unknown SIMD tier `{t}` (expected scalar, wide, avx2 or avx512)"),
            )
        })
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `f32` or `f64` with every tier instantiated: the bound the dispatched entry points need.
///
/// It only exists because Rust cannot see, for a generic `T: Real`, that every tier token
/// implements `Simd<T>`; the two impls spell that out for f32 and f64.
pub trait SimdReal: Real + sealed::Sealed {
    /// Runs `k` on `tier`, which must be supported.
    #[doc(hidden)]
    fn run_on<K: Kernel<Self>>(tier: Tier, k: K) -> Result<K::Output>;
    /// Elements per vector on `tier`.
    #[doc(hidden)]
    fn lanes(tier: Tier) -> usize;
}

macro_rules! impl_simd_real {
    ($t:ty) => {
        impl SimdReal for $t {
            #[inline]
            fn run_on<K: Kernel<$t>>(tier: Tier, k: K) -> Result<K::Output> {
                match tier {
                    Tier::Scalar => Ok(k.run(Scalar)),
                    Tier::Wide => Ok(k.run(Wide)),
                    #[cfg(target_arch = "x86_64")]
                    Tier::Avx2 => match Avx2::try_new() {
                        Some(s) => Ok(x86::run_avx2(s, k)),
                        None => Err(tier.check().err().unwrap_or_else(|| unsupported(tier))),
                    },
                    #[cfg(target_arch = "x86_64")]
                    Tier::Avx512 => match Avx512::try_new() {
                        Some(s) => Ok(x86::run_avx512(s, k)),
                        None => Err(tier.check().err().unwrap_or_else(|| unsupported(tier))),
                    },
                    #[cfg(not(target_arch = "x86_64"))]
                    Tier::Avx2 | Tier::Avx512 => Err(unsupported(tier)),
                }
            }

            fn lanes(tier: Tier) -> usize {
                match tier {
                    Tier::Scalar => <Scalar as Simd<$t>>::LANES,
                    Tier::Wide => <Wide as Simd<$t>>::LANES,
                    Tier::Avx2 => 32 / std::mem::size_of::<$t>(),
                    Tier::Avx512 => 64 / std::mem::size_of::<$t>(),
                }
            }
        }
    };
}
impl_simd_real!(f32);
impl_simd_real!(f64);

fn unsupported(tier: Tier) -> Error {
    Error::new(ErrorKind::Tier, format!("SIMD tier `{tier}` is not supported on this target"))
}

/// Runs kernel `k` on `tier`: instantiates it inside that tier's `#[target_feature]` entry
/// point. An unsupported tier is an [`ErrorKind::Tier`] error.
#[inline]
pub fn run<T: SimdReal, K: Kernel<T>>(tier: Tier, k: K) -> Result<K::Output> {
    T::run_on(tier, k)
}

/// Views glam `Vec3`s as `[f32; 3]`s (same layout: `#[repr(C)]` x, y, z).
pub fn vec3_as_arrays_mut(v: &mut [glam::Vec3]) -> &mut [[f32; 3]] {
    const _: () =
        assert!(std::mem::size_of::<glam::Vec3>() == 12 && std::mem::align_of::<glam::Vec3>() == 4);
    // SAFETY: glam::Vec3 is #[repr(C)] { x: f32, y: f32, z: f32 } with size 12 and
    // align 4 (asserted above at compile time), the layout of [f32; 3]; the new slice covers
    // exactly the same memory and borrows `v` mutably for its lifetime.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<[f32; 3]>(), v.len()) }
}

/// Views glam `DVec3`s as `[f64; 3]`s (same layout: `#[repr(C)]` x, y, z).
pub fn dvec3_as_arrays_mut(v: &mut [glam::DVec3]) -> &mut [[f64; 3]] {
    const _: () = assert!(
        std::mem::size_of::<glam::DVec3>() == 24 && std::mem::align_of::<glam::DVec3>() == 8
    );
    // SAFETY: glam::DVec3 is #[repr(C)] { x: f64, y: f64, z: f64 } with size 24 and
    // align 8 (asserted above), the layout of [f64; 3]; same memory, same exclusive borrow.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<[f64; 3]>(), v.len()) }
}
