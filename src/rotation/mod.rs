//! The scalar mathematics of the paper, f32 and f64, on glam types.
//!
//! Everything here is plain scalar code: it is the specification every SIMD kernel is
//! tested against, and it lowers to the coefficient arrays the kernels consume
//! ([`Rotation::to_matrix_coeffs`], [`Rotation::to_quat_coeffs`],
//! [`Transform::to_affine_coeffs`]).
//!
//! | Paper | Here |
//! |---|---|
//! | eq. (1), (2): 2D rotation, homogeneous 2D transforms | [`Rotation2`], [`Transform2`] |
//! | eqs. (3)–(5): Rz, Ry, Rx as 3×3 and 4×4 | [`matrix::rot_z`], [`matrix::rot_z_homogeneous`], … |
//! | eqs. (6)–(7): T = Rz(γ)·Ry(β)·Rx(α) | [`Rotation::from_euler`] with `"ZYX"`, angles (γ, β, α) |
//! | eqs. (8)–(17): quaternion algebra | [`Quaternion`] |
//! | eqs. (18)–(23): the operator q·p·q̄ and its composition | [`Rotation`], `*` |
//! | eqs. (24)–(25): compound quaternion q_z·q_y·q_x | [`Rotation::from_euler`] |
//! | eq. (26): the general operator | [`Rotation::to_matrix`] |
//!
//! Every f32 type has an f64 twin with a `D` prefix ([`DRotation`], [`DQuaternion`], …).
//!
//! # Conventions
//!
//! - **Right-handed** coordinates. A positive angle turns counter-clockwise when seen from the
//!   tip of the rotation axis looking toward the origin (eqs. 3–5).
//!   [`matrix::flip_handedness`] and [`Rotation::flip_handedness`] convert to and from a
//!   left-handed frame made by mirroring z (S = diag(1, 1, −1), M_left = S·M·S): a rotation by
//!   θ about an axis u reads as a rotation by −θ about S·u there.
//! - **Active** rotations: the points move, the frame stays. The paper's Section 4 prints
//!   one value that matches the passive (frame) rotation instead; see `docs/conventions.md`
//!   and `examples/paper_example.rs`. For a passive rotation use [`Rotation::inverse`].
//! - **Column vectors**: p′ = M·p. `a * b` applies `b` first, then `a` (like matrices);
//!   `a.then(b)` applies `a` first, then `b`.
//! - **Radians** everywhere, except the methods whose name says `degrees`.
//! - **Quaternion component order**: the paper writes the scalar first (q₁ + q₂i + q₃j + q₄k).
//!   Every constructor names its order: `from_wxyz`/`try_from_wxyz` take w (scalar) first,
//!   `from_xyzw`/`try_from_xyzw` take it last (the order glam stores). The lowered
//!   [`Rotation::to_quat_coeffs`] is `[w, x, y, z]`.
//! - **Euler angles**: [`EulerSeq`] spells sequences the way scipy does: upper case is
//!   intrinsic (rotating axes, `"ZYX"`), lower case extrinsic (fixed axes, `"xyz"`). The first
//!   angle belongs to the first letter. Intrinsic `"ABC"` with angles (a, b, c) is the matrix
//!   R_A(a)·R_B(b)·R_C(c); extrinsic `"abc"` is R_c(c)·R_b(b)·R_a(a). The paper's
//!   T = Rz(γ)·Ry(β)·Rx(α) (eqs. 6–7, 24–25) is intrinsic `"ZYX"` with angles (γ, β, α), which
//!   is the same rotation as extrinsic `"xyz"` with (α, β, γ).
//!
//! ```
//! use rotbatch::{Rotation, EulerSeq};
//! use glam::Vec3;
//!
//! // The paper's Section 4: B(200, 0, 0) turned by γ = 10.02895° about z (active, eq. 3).
//! let r = Rotation::from_rotation_z(10.02895_f32.to_radians());
//! let b = r.transform_point3(Vec3::new(200.0, 0.0, 0.0));
//! assert!((b - Vec3::new(196.944, 34.829, 0.0)).length() < 1e-3);
//!
//! // The same rotation from Euler angles, both spellings of the paper's T.
//! let zyx: EulerSeq = "ZYX".parse()?;
//! let xyz: EulerSeq = "xyz".parse()?;
//! let (alpha, beta, gamma) = (0.1_f32, 0.2, 0.3);
//! let t1 = Rotation::from_euler(zyx, [gamma, beta, alpha])?;
//! let t2 = Rotation::from_euler(xyz, [alpha, beta, gamma])?;
//! assert!(t1.angle_to(t2) < 1e-6);
//!
//! // Back to angles, in canonical ranges, with a gimbal-lock flag.
//! let e = t1.to_euler(zyx);
//! assert!(!e.gimbal_lock);
//! assert!((e.angles[0] - gamma).abs() < 1e-6);
//!
//! // Lowering for the kernels: row-major 3×3 and scalar-first quaternion.
//! let m: [f32; 9] = t1.to_matrix_coeffs();
//! let q: [f32; 4] = t1.to_quat_coeffs();
//! assert!(q[0] >= 0.0 && m.iter().all(|v| v.is_finite()));
//! # Ok::<(), rotbatch::Error>(())
//! ```

mod affine;
mod axis_angle;
pub(crate) mod estimate;
mod euler;
pub mod matrix;
mod mrp;
mod plane;
mod quat;
mod unit;

pub use affine::{DTransform, Transform};
pub use estimate::Alignment;
pub use euler::{Axis, DEulerAngles, EulerAngles, EulerSeq};
pub use plane::{DRotation2, DTransform2, Rotation2, Transform2};
pub use quat::{DQuaternion, Quaternion};
pub use unit::{DRotation, Rotation};

use crate::{Error, ErrorKind, Real, Result};

/// π in the working precision.
#[inline(always)]
pub(crate) fn pi<T: Real>() -> T {
    T::from_f64(std::f64::consts::PI)
}

/// Brings an angle from [−3π, 3π] into (−π, π].
#[inline]
pub(crate) fn wrap_angle<T: Real>(a: T) -> T {
    let pi = pi::<T>();
    let two_pi = pi + pi;
    if a <= -pi {
        a + two_pi
    } else if a > pi {
        a - two_pi
    } else {
        a
    }
}

/// `Ok` when every value is finite, else a `NonFinite` error naming `what` and the index.
pub(crate) fn check_finite<T: Real>(what: &str, values: &[T]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::new(
            ErrorKind::NonFinite,
            format!("{what}: component {i} is {} (every component must be finite)", values[i]),
        )),
    }
}
