//! Batches of rotations: N quaternions in SoA form, batch quaternion algebra, and N
//! rotations applied to N points — directly, or fused with the conversion from per-point
//! Euler angles or per-point times between two poses.
//!
//! # Conventions
//! Quaternions are `[w, x, y, z]` (scalar first, as in the paper) unless a constructor says
//! otherwise ([`QuatBatch::from_xyzw`] takes glam/scipy/ROS order). Rotations are active,
//! right-handed, on column vectors: `v′ = q·v·q̄`. Products compose right to left: `a·b`
//! applies `b` first. Euler conventions follow scipy ([`EulerSeq`]): `"XYZ"` intrinsic,
//! `"xyz"` extrinsic; angles in radians unless an [`AngleUnit::Degrees`] API is used.
//! Points are the engine's SoA views ([`SoaRef`](crate::SoaRef) / [`SoaMut`](crate::SoaMut),
//! or a [`PointCloud`](crate::PointCloud)); matrices are nine coefficient arrays in the
//! crate's row-major order.
//!
//! # Tiers and threads
//! Everything that touches points — [`rotate_points`], [`rotate_points_euler`],
//! [`deskew_points`], their in-place forms, and the benchmark kernels
//! [`sandwich_per_point`], [`matrix_in_register_per_point`], [`apply_matrices`] — and
//! [`euler_to_quat_into`] run on exactly the [`Engine`](crate::Engine)'s SIMD tier (Scalar,
//! Wide, AVX2+FMA, AVX-512) and split across the current rayon pool from its parallel
//! threshold on (the `par_` kernels and all validated functions), bit-identical whatever the
//! thread count. Per-point sines and cosines are vectorized (multiplies and adds only, two
//! ulp of 1). Across tiers, results agree within the engine's documented bounds.
//!
//! The quaternion algebra ([`mul_into`], [`slerp_into`], …), [`QuatBatch::from_euler`],
//! [`quat_to_euler_into`], the validation checks and the per-element path for bad elements
//! are plain loops that the compiler vectorizes for the build's target where it can (those
//! with `atan2` or library `sin` stay scalar).
//!
//! # Bad input
//! The functions that take points apply a caller-chosen [`Validation`] and return a
//! [`BatchReport`]. The algebra functions return errors for undefined results (the inverse of
//! zero) and otherwise take unit quaternions as given.
//!
//! ```
//! use rotbatch::batch::{AngleUnit, EulerSeq, QuatBatch, Validation, rotate_points};
//! use rotbatch::{Engine, PointCloud};
//! let engine = Engine::best(); // or Engine::with_tier(..)?, or Engine::new()? (ROTBATCH_TIER)
//! let seq: EulerSeq = "ZYX".parse()?;
//! let q = QuatBatch::<f64>::from_euler_degrees(seq, &[[90.0, 0.0, 0.0], [0.0, 0.0, 90.0]])?;
//! let src = PointCloud::from_aos(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
//! let mut dst = PointCloud::from_aos(&[[0.0; 3]; 2]);
//! let r = rotate_points(&engine, q.as_ref(), &src, &mut dst, Validation::Strict)?;
//! assert!(r.is_clean());
//! // Yaw 90° sends x to y; roll 90° sends y to z.
//! let out = dst.to_aos();
//! assert!((out[0][1] - 1.0).abs() < 1e-12 && (out[1][2] - 1.0).abs() < 1e-12);
//! // Back to angles, with the gimbal-lock mask.
//! let e = q.to_euler(seq, AngleUnit::Degrees);
//! assert!((e.get(0).unwrap()[0] - 90.0).abs() < 1e-9 && !e.locked()[0]);
//! # Ok::<(), rotbatch::Error>(())
//! ```

mod algebra;
mod apply;
mod convert;
mod drive;
mod kernels;
mod random;
mod store;
mod validate;

/// The Euler-angle convention type of the rotation layer, re-exported for batch users.
pub use crate::rotation::EulerSeq;
pub use algebra::{
    angle_between_into, canonicalize_into, conjugate_into, inverse_into, mul_into, mul_left_into,
    mul_right_into, normalize_into, slerp_fixed_into, slerp_into,
};
pub use apply::{
    apply_matrices, deskew_points, deskew_points_in_place, matrix_in_register_per_point,
    par_apply_matrices, par_euler_roof, par_matrix_in_register_per_point, par_quat_roof,
    par_quat_roof_in_place, par_quat_roof_in_place_strict, par_sandwich_per_point,
    par_sandwich_per_point_in_place, par_time_roof, rotate_points, rotate_points_euler,
    rotate_points_euler_in_place, rotate_points_in_place, sandwich_per_point,
    sandwich_per_point_in_place,
};
pub use convert::{
    AngleUnit, EulerBatch, euler_to_quat_into, gimbal_threshold, quat_to_euler_into,
};
pub use random::Xoshiro256;
pub use store::{BatchRotation, MatBatch, QuatBatch, QuatBatchMut, QuatBatchRef};
pub use validate::{BatchReport, Validation, unit_tolerance};
