//! # rotbatch
//!
//! Rotate and transform bulk 3D point clouds (millions of points) with SIMD kernels chosen at
//! run time and split across cores, on top of the complete rotation mathematics of Chudá's
//! "Efficient Representation and Derivation of fundamental Transformation of Relationships
//! using Euler Angles and Quaternions", eqs. (1)–(26), in f32 and f64.
//!
//! # Quick start
//!
//! ```
//! use rotbatch::{EulerSeq, PointCloud, Rotation};
//!
//! let mut cloud = PointCloud::<f32>::from_fn(100_000, |i| [i as f32, 1.0, 0.0]);
//! let r = Rotation::from_euler_degrees("ZYX".parse::<EulerSeq>()?, [90.0, 0.0, 0.0])?;
//! cloud.rotate(&r)?;
//! let p = cloud.get(3).unwrap();
//! assert!((p[0] + 1.0).abs() < 1e-5 && (p[1] - 3.0).abs() < 1e-5);
//! # Ok::<(), rotbatch::Error>(())
//! ```
//!
//! # Where things are
//!
//! | you want | use |
//! |---|---|
//! | a rotation from Euler angles, a quaternion, a matrix, an axis and angle | [`Rotation`] / [`DRotation`] ([`rotation`]) |
//! | rotation + scale + translation as one pass | [`Transform`] / [`DTransform`] |
//! | the paper's quaternion algebra (non-unit quaternions, eqs. 8–17) | [`Quaternion`] / [`DQuaternion`] |
//! | 2D rotations and homogeneous 2D transforms (eqs. 1–2) | [`Rotation2`], [`Transform2`], [`PointCloud2`] |
//! | points in SoA form, owned or borrowed | [`PointCloud`], [`SoaRef`], [`SoaMut`] ([`points`]) |
//! | apply a rotation value to points | [`PointCloud::rotate`], [`Engine::par_rotate`] ([`apply`]) |
//! | raw coefficient kernels, a forced tier, store policy | [`Engine`], [`Tier`] ([`dispatch`]) |
//! | a different rotation for every point | [`batch`] |
//! | the rotation (and translation, scale) that maps one point set onto another; many frames at once | [`align`] |
//! | PLY, XYZ, CSV, LAS/LAZ, Parquet files | [`io`] and the `rotbatch` command |
//! | Arrow `RecordBatch` columns (feature `arrow`) | `arrow` |
//!
//! # Conventions
//!
//! - Right-handed coordinates; a positive angle turns counter-clockwise seen from the tip of
//!   the axis (eqs. 3–5). Left-handed frames: [`Rotation::flip_handedness`].
//! - Active rotations: the points move, the frame stays. A passive (change of frame) rotation
//!   is the [`Rotation::inverse`].
//! - Column vectors, p′ = M·p: `a * b` applies `b` first; `a.then(b)` applies `a` first.
//! - Radians, except in methods whose name says `degrees`.
//! - Quaternion component order is in every constructor's name: `from_wxyz` (scalar first, as
//!   in the paper) or `from_xyzw` (scalar last, as glam, scipy and ROS store it). The kernels'
//!   coefficient array is `[w, x, y, z]`.
//! - Euler sequences are spelled as in scipy: upper case intrinsic (rotating axes, `"ZYX"`),
//!   lower case extrinsic (fixed axes, `"xyz"`); the first angle belongs to the first letter.
//!   The paper's T = Rz(γ)·Ry(β)·Rx(α) (eqs. 6–7) is intrinsic `"ZYX"` with angles (γ, β, α),
//!   the same rotation as extrinsic `"xyz"` with (α, β, γ). Angles come back in canonical
//!   ranges with an explicit gimbal-lock flag ([`EulerAngles::gimbal_lock`]).
//! - Coefficient arrays (the contract between the math and the kernels) are row-major:
//!   `[T; 9]` for 3×3, `[T; 12]` for 3×4 affine, `[T; 6]` for planar 2×3.
//!
//! `docs/conventions.md` in the repository works an example of each.
//!
//! # SIMD tiers
//!
//! One default build carries every tier and uses the best the CPU runs (detected once):
//! AVX-512F, AVX2+FMA (both `core::arch` intrinsics behind `#[target_feature]`, chosen at run
//! time), the portable `wide` tier (SSE2 on x86-64, NEON on aarch64: `wide` fixes its
//! instruction set at compile time, so it cannot be the run-time choice for wider units), and
//! the scalar reference. `ROTBATCH_TIER=scalar|wide|avx2|avx512` or [`Engine::with_tier`]
//! forces one; an unknown or unsupported tier is an [`ErrorKind::Tier`] error. The accuracy
//! bound every tier meets is stated in [`dispatch`].
//!
//! # Threads
//!
//! `par_*` operations run inside the caller's rayon pool (build a
//! `rayon::ThreadPool` and `install` to choose the thread count) and split only above
//! [`Engine::par_threshold`] points, in chunks that are multiples of every lane width, so a
//! tier's results are bit-identical whatever the thread count.
//!
//! # Errors
//!
//! Math that cannot fail returns values. Bad input — a zero or non-finite quaternion, a
//! matrix that is not a rotation, a malformed Euler sequence, non-finite coefficients,
//! mismatched lengths, a malformed file — returns an [`Error`] naming the value and what was
//! expected; nothing panics and nothing is silently turned into NaN.
//!
//! # Features
//!
//! - `cli` (default): the `rotbatch` command-line tool (clap, indicatif).
//! - `las` (default): LAS and LAZ files through the `las` crate.
//! - `arrow`: zero-copy views and `RecordBatch` transforms over Arrow columns (module `arrow`).
//! - `parquet` (implies `arrow`; enabled by `cli`): Parquet files in [`io`] and the command.

pub mod error;
pub mod real;
pub mod rotation;

pub mod apply;

pub mod dispatch;
pub mod kernel;
pub mod par;
pub mod points;

pub mod align;
#[cfg(feature = "arrow")]
pub mod arrow;
pub mod batch;
pub mod io;
pub mod trajectory;

pub use apply::{ToAffine3, ToMatrix3};
pub use error::{Error, ErrorKind, Result};
pub use real::Real;
// rotation
pub use rotation::{
    Axis, DEulerAngles, DQuaternion, DRotation, DRotation2, DTransform, DTransform2, EulerAngles,
    EulerSeq, Quaternion, Rotation, Rotation2, Transform, Transform2,
};

// engine
pub use dispatch::{Engine, SimdReal, StorePolicy, Tier};
pub use points::{PointCloud, PointCloud2, Soa2Mut, Soa2Ref, SoaMut, SoaRef};
// batch
pub use batch::{BatchReport, QuatBatch, QuatBatchMut, QuatBatchRef, Validation};

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
