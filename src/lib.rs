//! # rotbatch
//!
//! SIMD batch rotation of bulk 3D point clouds, built on the rotation mathematics of Euler
//! angles and quaternions (Chudá, eqs. (1)–(26)).
//!
//! (The manual — quick start, Conventions, SIMD tiers, threads, features — is written here
//! as the pieces land.)

pub mod error;
pub mod real;
pub mod rotation;

pub mod apply;

pub mod dispatch;
pub mod kernel;
pub mod par;
pub mod points;

pub mod batch;
pub mod io;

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
// batch
pub use batch::{BatchReport, QuatBatch, QuatBatchMut, QuatBatchRef, Validation};
pub use points::{PointCloud, PointCloud2, Soa2Mut, Soa2Ref, SoaMut, SoaRef};

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
