//! The one user-facing rotation value: a unit quaternion (eqs. 18–23) that converts to and
//! from every other form and lowers to the kernels' coefficient arrays.

use std::ops::{Mul, MulAssign};

use glam::{DMat3, DMat4, DQuat, DVec3, Mat3, Mat4, Quat, Vec3};

use super::matrix::{
    dmat3_from_rows, dmat3_to_rows, mat3_from_rows, mat3_to_rows, matrix_to_quat, nearest_rotation,
    orthonormality_error, quat_to_matrix,
};
use super::quat::normalize_checked;
use super::{DQuaternion, Quaternion, check_finite};
use crate::{Error, ErrorKind, Result};

macro_rules! rotation_type {
    (
        $Rot:ident, $T:ident, $Quat:ident, $Vec3:ident, $Mat3:ident, $Mat4:ident, $Q:ident,
        $to_rows:ident, $from_rows:ident, $unit_tol:expr, $mat_tol:expr
    ) => {
        #[doc = concat!(
            "A rotation in three dimensions (", stringify!($T), "), held as a unit quaternion.\n\n",
            "Build it from axis rotations, Euler angles, a quaternion, a matrix, an axis and angle ",
            "or a rotation vector; compose with `*` or [`", stringify!($Rot), "::then`]; lower it ",
            "with [`", stringify!($Rot), "::to_matrix_coeffs`] or [`", stringify!($Rot),
            "::to_quat_coeffs`]. q and −q are the same rotation: `==` compares rotations, not ",
            "components. Rotations are active (points move) and right-handed; see the ",
            "[module docs](crate::rotation#conventions)."
        )]
        #[derive(Clone, Copy, Debug)]
        pub struct $Rot(pub(crate) $Quat);

        impl $Rot {
            /// The rotation that leaves every point in place.
            pub const IDENTITY: Self = Self($Quat::IDENTITY);

            #[doc = concat!(
                "How far |q| may be from 1 in [`", stringify!($Rot), "::try_from_unit_wxyz`]: `",
                stringify!($unit_tol), "`."
            )]
            pub const UNIT_TOLERANCE: $T = $unit_tol;

            #[doc = concat!(
                "How far a matrix may be from orthonormal in [`", stringify!($Rot),
                "::try_from_matrix`]: max |(MᵀM − I)ᵢⱼ| ≤ `", stringify!($mat_tol), "`."
            )]
            pub const MATRIX_TOLERANCE: $T = $mat_tol;

            /// Wraps a quaternion known to be unit and finite.
            #[inline]
            pub(crate) fn from_unit_array(q: [$T; 4]) -> Self {
                Self($Quat::from_xyzw(q[1], q[2], q[3], q[0]))
            }

            #[inline]
            fn array(self) -> [$T; 4] {
                [self.0.w, self.0.x, self.0.y, self.0.z]
            }

            /// Rotation by `alpha` about x: q = cos(α/2) + i·sin(α/2), the operator of eq. (22).
            #[inline]
            pub fn from_rotation_x(alpha: $T) -> Self {
                let (s, c) = (alpha * 0.5).sin_cos();
                Self::from_unit_array([c, s, 0.0, 0.0])
            }

            /// Rotation by `beta` about y: q = cos(β/2) + j·sin(β/2), the operator of eq. (21).
            #[inline]
            pub fn from_rotation_y(beta: $T) -> Self {
                let (s, c) = (beta * 0.5).sin_cos();
                Self::from_unit_array([c, 0.0, s, 0.0])
            }

            /// Rotation by `gamma` about z: q = cos(γ/2) + k·sin(γ/2), the operator of eq. (20).
            ///
            /// The axis constructors take any angle; a non-finite one gives a non-finite
            /// rotation. For untrusted input use [`Self::from_euler`] or
            /// [`Self::try_from_axis_angle`], which reject it.
            #[inline]
            pub fn from_rotation_z(gamma: $T) -> Self {
                let (s, c) = (gamma * 0.5).sin_cos();
                Self::from_unit_array([c, 0.0, 0.0, s])
            }

            /// From a quaternion given scalar first, w + x·i + y·j + z·k (the paper's order).
            ///
            /// A non-unit quaternion is **normalized** (q and c·q, c > 0, are the same
            /// rotation); use [`Self::try_from_unit_wxyz`] to insist on unit length.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] when a component is NaN or infinite, or all
            /// are zero.
            pub fn try_from_wxyz(w: $T, x: $T, y: $T, z: $T) -> Result<Self> {
                normalize_checked("rotation from (w, x, y, z)", [w, x, y, z])
                    .map(Self::from_unit_array)
            }

            /// From a quaternion given scalar last, x·i + y·j + z·k + w (glam's order).
            /// Normalizes like [`Self::try_from_wxyz`].
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] as [`Self::try_from_wxyz`].
            pub fn try_from_xyzw(x: $T, y: $T, z: $T, w: $T) -> Result<Self> {
                normalize_checked("rotation from (x, y, z, w)", [w, x, y, z])
                    .map(Self::from_unit_array)
            }

            /// From `[w, x, y, z]` (the layout of [`Self::to_quat_coeffs`]). Normalizes.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] as [`Self::try_from_wxyz`].
            pub fn try_from_quat_coeffs(q: [$T; 4]) -> Result<Self> {
                Self::try_from_wxyz(q[0], q[1], q[2], q[3])
            }

            /// Like [`Self::try_from_wxyz`] but refuses a quaternion whose norm is more than
            /// [`Self::UNIT_TOLERANCE`] from 1 (it is still renormalized exactly).
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] for non-finite, zero or non-unit input.
            pub fn try_from_unit_wxyz(w: $T, x: $T, y: $T, z: $T) -> Result<Self> {
                let r = Self::try_from_wxyz(w, x, y, z)?;
                let n = $Q::from_wxyz(w, x, y, z).norm();
                if (n - 1.0).abs() > Self::UNIT_TOLERANCE {
                    return Err(Error::new(
                        ErrorKind::InvalidQuaternion,
                        format!(
                            "quaternion (w, x, y, z) = ({w}, {x}, {y}, {z}) has norm {n}; a unit \
                             quaternion is required (tolerance {})",
                            Self::UNIT_TOLERANCE
                        ),
                    ));
                }
                Ok(r)
            }

            /// From a glam quaternion (stored x, y, z, w). Normalizes.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] as [`Self::try_from_wxyz`].
            pub fn try_from_quat(q: $Quat) -> Result<Self> {
                Self::try_from_xyzw(q.x, q.y, q.z, q.w)
            }

            #[doc = concat!("From a general [`", stringify!($Q), "`]. Normalizes.")]
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] as [`Self::try_from_wxyz`].
            pub fn try_from_quaternion(q: $Q) -> Result<Self> {
                Self::try_from_wxyz(q.w, q.x, q.y, q.z)
            }

            #[doc = concat!(
                "From a rotation matrix, which must be orthonormal within [`", stringify!($Rot),
                "::MATRIX_TOLERANCE`]"
            )]
            /// (max |(MᵀM − I)ᵢⱼ|) and have determinant +1. Converted by Shepperd's method,
            /// accurate for every rotation including half turns.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry; [`ErrorKind::NotARotation`]
            /// for a matrix that is not orthonormal (use [`Self::from_matrix_orthonormalized`]
            /// to accept it anyway) or that is a reflection (determinant −1).
            pub fn try_from_matrix(m: $Mat3) -> Result<Self> {
                Self::try_from_matrix_coeffs($to_rows(m))
            }

            /// [`Self::try_from_matrix`] from row-major coefficients (the layout of
            /// [`Self::to_matrix_coeffs`]).
            ///
            /// # Errors
            /// As [`Self::try_from_matrix`].
            pub fn try_from_matrix_coeffs(m: [$T; 9]) -> Result<Self> {
                check_finite("rotation matrix (row-major)", &m)?;
                // Finite entries give a finite error, so a plain comparison suffices.
                let err = orthonormality_error(&m);
                if err > Self::MATRIX_TOLERANCE {
                    return Err(Error::new(
                        ErrorKind::NotARotation,
                        format!(
                            "matrix is not orthonormal: max |(MᵀM − I)ᵢⱼ| = {err:e} exceeds the \
                             tolerance {:e} (from_matrix_orthonormalized accepts it)",
                            Self::MATRIX_TOLERANCE
                        ),
                    ));
                }
                let det = super::matrix::det3(&m);
                if det < 0.0 {
                    return Err(Error::new(
                        ErrorKind::NotARotation,
                        format!(
                            "matrix has determinant {det}: it is a reflection, not a rotation"
                        ),
                    ));
                }
                Ok(Self::from_unit_array(matrix_to_quat(m)))
            }

            /// The rotation nearest to `m` (the orthogonal polar factor, nearest in the
            /// Frobenius norm), for matrices that drifted from orthonormal or carry a scale.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry; [`ErrorKind::NotARotation`]
            /// for a singular matrix or one with negative determinant.
            pub fn from_matrix_orthonormalized(m: $Mat3) -> Result<Self> {
                let r = nearest_rotation($to_rows(m))?;
                Ok(Self::from_unit_array(matrix_to_quat(r)))
            }

            /// The rotation matrix, by the general operator of eq. (26).
            #[inline]
            pub fn to_matrix(self) -> $Mat3 {
                $from_rows(self.to_matrix_coeffs())
            }

            /// The homogeneous 4×4 form of [`Self::to_matrix`].
            #[inline]
            pub fn to_mat4(self) -> $Mat4 {
                $Mat4::from_mat3(self.to_matrix())
            }

            /// The 3×3 matrix, row-major: `x′ = m[0]x + m[1]y + m[2]z`, `y′ = m[3]x + …`
            /// (eq. 26). This is what the matrix kernels consume.
            #[inline]
            pub fn to_matrix_coeffs(self) -> [$T; 9] {
                quat_to_matrix(self.array())
            }

            /// The unit quaternion as `[w, x, y, z]`, scalar first, in canonical form (w ≥ 0).
            /// This is what the quaternion kernels consume.
            #[inline]
            pub fn to_quat_coeffs(self) -> [$T; 4] {
                self.canonical().array()
            }

            /// The unit quaternion as a glam quaternion.
            #[inline]
            pub fn to_quat(self) -> $Quat {
                self.0
            }

            /// The unit quaternion as a general quaternion.
            #[inline]
            pub fn to_quaternion(self) -> $Q {
                $Q::from(self.0)
            }

            /// The same rotation with the quaternion sign chosen so that w > 0 (or, for a half
            /// turn with w = 0, the first non-zero of x, y, z positive). q and −q rotate alike;
            /// this picks one of the two.
            #[must_use]
            pub fn canonical(self) -> Self {
                let [w, x, y, z] = self.array();
                let first = if w != 0.0 {
                    w
                } else if x != 0.0 {
                    x
                } else if y != 0.0 {
                    y
                } else {
                    z
                };
                if first < 0.0 { Self(-self.0) } else { self }
            }

            /// True when the quaternion is finite. Always true except for a rotation made by
            /// an axis constructor from a non-finite angle.
            #[inline]
            pub fn is_finite(self) -> bool {
                self.0.is_finite()
            }

            /// The inverse rotation (the conjugate of the unit quaternion).
            #[inline]
            #[must_use]
            pub fn inverse(self) -> Self {
                Self(self.0.conjugate())
            }

            /// `self` first, then `next`: the composition `next * self` (eq. 23).
            #[inline]
            #[must_use]
            pub fn then(self, next: Self) -> Self {
                next * self
            }

            /// Rotates a point: q·p·q̄ (eq. 19).
            #[inline]
            pub fn transform_point3(self, p: $Vec3) -> $Vec3 {
                self.0 * p
            }

            /// Rotates a direction. For a pure rotation this is the same map as
            /// [`Self::transform_point3`]; it exists so that code reads the same as for
            /// affine transforms, where the two differ.
            #[inline]
            pub fn transform_vector3(self, v: $Vec3) -> $Vec3 {
                self.0 * v
            }

            /// Rotates `p` about `pivot` instead of the origin: pivot + R·(p − pivot).
            #[inline]
            pub fn transform_point3_about(self, pivot: $Vec3, p: $Vec3) -> $Vec3 {
                pivot + self.0 * (p - pivot)
            }

            /// The rotation angle in [0, π].
            #[inline]
            pub fn angle(self) -> $T {
                let v = $Vec3::new(self.0.x, self.0.y, self.0.z).length();
                2.0 * v.atan2(self.0.w.abs())
            }

            /// The angle of the rotation that takes `self` to `other`, in [0, π]
            /// (the geodesic distance on the rotation group).
            ///
            /// Computed as 4·atan2(|a − b|, |a + b|) with the signs of the quaternions matched,
            /// which stays accurate for nearly equal rotations where an arccosine would not.
            pub fn angle_to(self, other: Self) -> $T {
                let a = self.0;
                let b = if a.dot(other.0) < 0.0 { -other.0 } else { other.0 };
                4.0 * (a - b).length().atan2((a + b).length())
            }

            /// True when `other` is within `max_angle` radians of `self` (see
            /// [`Self::angle_to`]).
            #[inline]
            pub fn approx_eq(self, other: Self, max_angle: $T) -> bool {
                self.angle_to(other) <= max_angle
            }

            /// The same physical rotation expressed in the frame mirrored in z
            /// (S = diag(1, 1, −1)): the matrix becomes S·M·S and the quaternion
            /// (w, x, y, z) becomes (w, −x, −y, z). Its own inverse.
            #[inline]
            #[must_use]
            pub fn flip_handedness(self) -> Self {
                Self($Quat::from_xyzw(-self.0.x, -self.0.y, self.0.z, self.0.w))
            }
        }

        impl Default for $Rot {
            #[inline]
            fn default() -> Self {
                Self::IDENTITY
            }
        }

        /// Same rotation: the quaternions are equal or opposite.
        impl PartialEq for $Rot {
            fn eq(&self, other: &Self) -> bool {
                self.0 == other.0 || self.0 == -other.0
            }
        }

        /// `a * b`: apply `b`, then `a` (the quaternion product of eq. 23).
        impl Mul for $Rot {
            type Output = Self;
            #[inline]
            fn mul(self, rhs: Self) -> Self {
                // Keep long chains unit. Both factors are unit, so |q|² = 1 + δ with δ a few
                // ulp, and one Newton step for 1/|q|, (3 − |q|²)/2, leaves an error of order
                // δ²: as good as a division by the square root, at a third of the cost.
                let q = self.0 * rhs.0;
                Self(q * ((3.0 - q.length_squared()) * 0.5))
            }
        }

        impl MulAssign for $Rot {
            #[inline]
            fn mul_assign(&mut self, rhs: Self) {
                *self = *self * rhs;
            }
        }

        /// Rotates a point (same as `transform_point3`).
        impl Mul<$Vec3> for $Rot {
            type Output = $Vec3;
            #[inline]
            fn mul(self, p: $Vec3) -> $Vec3 {
                self.transform_point3(p)
            }
        }

        impl From<$Rot> for $Quat {
            #[inline]
            fn from(r: $Rot) -> Self {
                r.0
            }
        }
    };
}

rotation_type!(
    Rotation,
    f32,
    Quat,
    Vec3,
    Mat3,
    Mat4,
    Quaternion,
    mat3_to_rows,
    mat3_from_rows,
    1e-4,
    1e-5
);
rotation_type!(
    DRotation,
    f64,
    DQuat,
    DVec3,
    DMat3,
    DMat4,
    DQuaternion,
    dmat3_to_rows,
    dmat3_from_rows,
    1e-10,
    1e-9
);

impl Rotation {
    /// The same rotation in f64.
    #[inline]
    pub fn as_drotation(self) -> DRotation {
        DRotation(self.0.as_dquat())
    }
}

impl DRotation {
    /// The same rotation in f32 (rounded, then renormalized).
    #[inline]
    pub fn as_rotation(self) -> Rotation {
        Rotation(self.0.as_quat().normalize())
    }
}
