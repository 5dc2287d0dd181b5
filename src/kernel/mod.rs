//! Pure block kernels: no threads, no CPU detection, no `unsafe`.
//!
//! Every kernel is written once, generically over a tier token `S: Simd<T>` and the element
//! type `T` (f32 or f64); [`crate::dispatch`] instantiates it inside each tier's
//! `#[target_feature]` entry point. The [`Scalar`] instantiation is the specification.
//!
//! # Adding a kernel
//!
//! 1. Write the per-element arithmetic against [`Simd`] (`splat`, `load`, `store`,
//!    `load_partial`, `store_partial`, `add`, `sub`, `mul`, `div`, `sqrt`, `neg`, `mul_add`,
//!    `neg_mul_add`), every function `#[inline(always)]`. `add`/`sub`/`mul`/`div`/`sqrt` are
//!    correctly rounded, hence bit-identical on every tier; `mul_add` is fused on the FMA
//!    tiers only. For a per-point map of 3D points implement [`Map3`] + [`Op3`] and reuse
//!    the drivers in [`drive`] (tails, streaming, AoS come for free); otherwise walk the slices
//!    with `chunks_exact(S::LANES)` and finish the tail with `load_partial` /
//!    `store_partial` and the same vector code (bit-identical tails).
//! 2. Wrap the arrays and coefficients in a struct implementing [`Kernel<T>`] whose
//!    `run` is `#[inline(always)]`.
//! 3. Call it with [`crate::dispatch::run`]`(tier, kernel)`, which picks the entry point
//!    (generic code over `T` needs the bound `T: `[`crate::SimdReal`]). Test it on every
//!    tier of [`crate::Tier::available`] against [`Scalar`].
//!
//! ```
//! use rotbatch::dispatch::{Tier, run};
//! use rotbatch::kernel::{Kernel, Simd};
//!
//! /// Scales every element of a slice by `k`.
//! struct Scale<'a> { k: f32, v: &'a mut [f32] }
//!
//! impl Kernel<f32> for Scale<'_> {
//!     type Output = ();
//!     #[inline(always)]
//!     fn run<S: Simd<f32>>(self, s: S) {
//!         let k = s.splat(self.k);
//!         let mut chunks = self.v.chunks_exact_mut(S::LANES);
//!         for c in &mut chunks {
//!             let r = s.mul(s.load(c), k);
//!             s.store(c, r);
//!         }
//!         // Tail: the same vector code through partial (masked) loads and stores.
//!         let tail = chunks.into_remainder();
//!         let r = s.mul(s.load_partial(tail), k);
//!         s.store_partial(tail, r);
//!     }
//! }
//!
//! let mut v = vec![1.0_f32; 37];
//! run(Tier::best(), Scale { k: 3.0, v: &mut v }).unwrap();
//! assert!(v.iter().all(|&e| e == 3.0));
//! ```

pub(crate) mod checked;
pub mod covariance;
pub mod drive;
pub mod ops;
pub(crate) mod per_point;
pub mod residual;
pub(crate) mod simd;
pub(crate) mod trig;

pub use drive::{Op2, Op3};
pub use ops::{Affine, Affine2, Identity, Map2, Map3, Matrix, QuatSandwich, Touch};
pub use simd::{Kernel, MAX_LANES, Scalar, Simd, Wide};
