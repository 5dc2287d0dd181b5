//! General (not necessarily unit) quaternions: the algebra of eqs. (8)–(17).
//!
//! The generic core works on `[w, x, y, z]` arrays so that f32 and f64 share one
//! implementation of each formula; the public types are concrete.

use std::ops::{Add, Mul, Neg, Sub};

use glam::{DQuat, DVec3, Quat, Vec3};

use super::check_finite;
use crate::{Error, ErrorKind, Real, Result};

/// Hamilton product p·q of eq. (11), on `[w, x, y, z]`.
#[inline]
pub(crate) fn hamilton<T: Real>(p: [T; 4], q: [T; 4]) -> [T; 4] {
    let [p1, p2, p3, p4] = p;
    let [q1, q2, q3, q4] = q;
    [
        p1 * q1 - p2 * q2 - p3 * q3 - p4 * q4,
        p1 * q2 + p2 * q1 + p3 * q4 - p4 * q3,
        p1 * q3 + p3 * q1 + p4 * q2 - p2 * q4,
        p1 * q4 + p4 * q1 + p2 * q3 - p3 * q2,
    ]
}

/// Squared norm |q|² (eq. 13 without the root).
#[inline]
pub(crate) fn norm_squared<T: Real>(q: [T; 4]) -> T {
    q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
}

/// Checks that `q` is finite and non-zero and returns it scaled to unit length.
pub(crate) fn normalize_checked<T: Real>(what: &str, q: [T; 4]) -> Result<[T; 4]> {
    if q.iter().any(|v| !v.is_finite()) {
        return Err(Error::new(
            ErrorKind::InvalidQuaternion,
            format!(
                "{what}: quaternion (w, x, y, z) = ({}, {}, {}, {}) is not finite",
                q[0], q[1], q[2], q[3]
            ),
        ));
    }
    // Scale first so that tiny or huge (but finite) inputs do not under/overflow the norm.
    let m = q[0].abs().max(q[1].abs()).max(q[2].abs()).max(q[3].abs());
    if m == T::ZERO {
        return Err(Error::new(
            ErrorKind::InvalidQuaternion,
            format!("{what}: the zero quaternion describes no rotation"),
        ));
    }
    let s = [q[0] / m, q[1] / m, q[2] / m, q[3] / m];
    let n = norm_squared(s).sqrt();
    Ok([s[0] / n, s[1] / n, s[2] / n, s[3] / n])
}

macro_rules! quaternion_type {
    ($Q:ident, $T:ident, $Vec3:ident, $GQuat:ident, $doc_twin:literal) => {
        #[doc = concat!(
            "A general ", stringify!($T), " quaternion q = w + x·i + y·j + z·k (eq. 8), not necessarily unit.\n\n",
            "This is the paper's algebra (eqs. 8–17): addition, the Hamilton product (`*`), conjugate, ",
            "norm and inverse. A rotation is a [`", $doc_twin, "`](crate::", $doc_twin, "); build one from a quaternion with ",
            "its `try_from_quaternion`.\n\n",
            "Fields are named, so there is no order to get wrong; the constructors [`", stringify!($Q),
            "::from_wxyz`] (scalar first, as in the paper) and [`", stringify!($Q),
            "::from_xyzw`] (scalar last, as glam stores it) say their order in their name."
        )]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $Q {
            /// Scalar part S(q) = q₁.
            pub w: $T,
            /// Coefficient of i (q₂).
            pub x: $T,
            /// Coefficient of j (q₃).
            pub y: $T,
            /// Coefficient of k (q₄).
            pub z: $T,
        }

        impl $Q {
            /// 0.
            pub const ZERO: Self = Self::from_wxyz(0.0, 0.0, 0.0, 0.0);
            /// The real unit 1 (also the identity rotation).
            pub const ONE: Self = Self::from_wxyz(1.0, 0.0, 0.0, 0.0);
            /// The imaginary unit i.
            pub const I: Self = Self::from_wxyz(0.0, 1.0, 0.0, 0.0);
            /// The imaginary unit j.
            pub const J: Self = Self::from_wxyz(0.0, 0.0, 1.0, 0.0);
            /// The imaginary unit k.
            pub const K: Self = Self::from_wxyz(0.0, 0.0, 0.0, 1.0);

            /// From components in the paper's order: scalar `w` first, then x, y, z.
            #[inline]
            pub const fn from_wxyz(w: $T, x: $T, y: $T, z: $T) -> Self {
                Self { w, x, y, z }
            }

            /// From components in glam's storage order: x, y, z, then scalar `w` last.
            #[inline]
            pub const fn from_xyzw(x: $T, y: $T, z: $T, w: $T) -> Self {
                Self { w, x, y, z }
            }

            /// From a scalar part and a vector part: S(q) + V(q).
            #[inline]
            pub const fn from_scalar_vector(s: $T, v: $Vec3) -> Self {
                Self { w: s, x: v.x, y: v.y, z: v.z }
            }

            /// A point as a pure quaternion 0 + x·i + y·j + z·k (eq. 16).
            #[inline]
            pub const fn from_point(p: $Vec3) -> Self {
                Self::from_scalar_vector(0.0, p)
            }

            /// The components as `[w, x, y, z]` (scalar first).
            #[inline]
            pub const fn to_wxyz(self) -> [$T; 4] {
                [self.w, self.x, self.y, self.z]
            }

            /// The components as `[x, y, z, w]` (scalar last).
            #[inline]
            pub const fn to_xyzw(self) -> [$T; 4] {
                [self.x, self.y, self.z, self.w]
            }

            #[inline]
            const fn from_array(q: [$T; 4]) -> Self {
                Self::from_wxyz(q[0], q[1], q[2], q[3])
            }

            /// Scalar part S(q).
            #[inline]
            pub const fn scalar(self) -> $T {
                self.w
            }

            /// Vector part V(q) as a vector (eq. 15: i, j, k are the x, y, z unit vectors).
            #[inline]
            pub const fn vector(self) -> $Vec3 {
                $Vec3::new(self.x, self.y, self.z)
            }

            /// The conjugate q̄ = w − x·i − y·j − z·k (eq. 12).
            #[inline]
            #[must_use]
            pub const fn conjugate(self) -> Self {
                Self::from_wxyz(self.w, -self.x, -self.y, -self.z)
            }

            /// |q|² = w² + x² + y² + z² (= q·q̄).
            #[inline]
            pub fn norm_squared(self) -> $T {
                norm_squared(self.to_wxyz())
            }

            /// The norm |q| of eq. (13).
            #[inline]
            pub fn norm(self) -> $T {
                self.norm_squared().sqrt()
            }

            /// The four-dimensional dot product w·w′ + x·x′ + y·y′ + z·z′.
            #[inline]
            pub fn dot(self, other: Self) -> $T {
                self.w * other.w + self.x * other.x + self.y * other.y + self.z * other.z
            }

            /// True when every component is finite.
            #[inline]
            pub fn is_finite(self) -> bool {
                self.to_wxyz().iter().all(|v| v.is_finite())
            }

            /// True when the scalar part is zero (a vector quaternion, eq. 15).
            #[inline]
            pub fn is_pure(self) -> bool {
                self.w == 0.0
            }

            /// True when |q| is within `tolerance` of 1.
            #[inline]
            pub fn is_unit(self, tolerance: $T) -> bool {
                (self.norm() - 1.0).abs() <= tolerance
            }

            /// The inverse q⁻¹ = q̄ / |q|² of eq. (14), for any non-zero finite quaternion.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] for the zero quaternion, for a non-finite one,
            /// and when |q|² under- or overflows.
            pub fn try_inverse(self) -> Result<Self> {
                check_finite("quaternion inverse", &self.to_wxyz())
                    .map_err(|e| Error::new(ErrorKind::InvalidQuaternion, e.message()))?;
                let n2 = self.norm_squared();
                if n2 == 0.0 || !n2.is_finite() {
                    return Err(Error::new(
                        ErrorKind::InvalidQuaternion,
                        format!(
                            "quaternion inverse: |q|² = {n2} for q = {self:?}; the inverse needs a \
                             non-zero, finite norm"
                        ),
                    ));
                }
                let c = self.conjugate();
                Ok(Self::from_wxyz(c.w / n2, c.x / n2, c.y / n2, c.z / n2))
            }

            /// q / |q|: the unit quaternion in the same direction.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidQuaternion`] for the zero or a non-finite quaternion.
            pub fn try_normalize(self) -> Result<Self> {
                normalize_checked("normalize", self.to_wxyz()).map(Self::from_array)
            }

            /// The product of two vector quaternions, −(p·q) + p×q (eq. 17).
            #[inline]
            pub fn vector_product(p: $Vec3, q: $Vec3) -> Self {
                Self::from_scalar_vector(-p.dot(q), p.cross(q))
            }

            /// The sandwich q·p·q̄ of eq. (19) applied to the point `p` (as the pure quaternion
            /// of eq. 16). For a unit `q` the result is pure and is `p` rotated; for a general
            /// `q` it is additionally scaled by |q|².
            #[inline]
            pub fn sandwich(self, p: $Vec3) -> Self {
                self * Self::from_point(p) * self.conjugate()
            }

            /// The same components as a glam quaternion (no normalization).
            #[inline]
            pub fn to_glam(self) -> $GQuat {
                $GQuat::from_xyzw(self.x, self.y, self.z, self.w)
            }
        }

        impl From<$GQuat> for $Q {
            #[inline]
            fn from(q: $GQuat) -> Self {
                Self::from_xyzw(q.x, q.y, q.z, q.w)
            }
        }

        impl From<$Q> for $GQuat {
            #[inline]
            fn from(q: $Q) -> Self {
                q.to_glam()
            }
        }

        /// Component-wise addition (eq. 10).
        impl Add for $Q {
            type Output = Self;
            #[inline]
            fn add(self, o: Self) -> Self {
                Self::from_wxyz(self.w + o.w, self.x + o.x, self.y + o.y, self.z + o.z)
            }
        }

        /// Component-wise subtraction.
        impl Sub for $Q {
            type Output = Self;
            #[inline]
            fn sub(self, o: Self) -> Self {
                Self::from_wxyz(self.w - o.w, self.x - o.x, self.y - o.y, self.z - o.z)
            }
        }

        /// −q.
        impl Neg for $Q {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                Self::from_wxyz(-self.w, -self.x, -self.y, -self.z)
            }
        }

        /// The Hamilton product (eq. 11). Not commutative.
        impl Mul for $Q {
            type Output = Self;
            #[inline]
            fn mul(self, o: Self) -> Self {
                Self::from_array(hamilton(self.to_wxyz(), o.to_wxyz()))
            }
        }

        /// Scaling by a real number.
        impl Mul<$T> for $Q {
            type Output = Self;
            #[inline]
            fn mul(self, s: $T) -> Self {
                Self::from_wxyz(self.w * s, self.x * s, self.y * s, self.z * s)
            }
        }
    };
}

quaternion_type!(Quaternion, f32, Vec3, Quat, "Rotation");
quaternion_type!(DQuaternion, f64, DVec3, DQuat, "DRotation");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_eq_9() {
        let (i, j, k) = (DQuaternion::I, DQuaternion::J, DQuaternion::K);
        let m1 = -DQuaternion::ONE;
        assert_eq!(i * i, m1);
        assert_eq!(j * j, m1);
        assert_eq!(k * k, m1);
        assert_eq!(i * j * k, m1);
        assert_eq!(i * j, k);
        assert_eq!(j * k, i);
        assert_eq!(k * i, j);
    }

    #[test]
    fn inverse_rejects_zero_and_nan() {
        assert_eq!(
            Quaternion::ZERO.try_inverse().unwrap_err().kind(),
            ErrorKind::InvalidQuaternion
        );
        let nan = Quaternion::from_wxyz(f32::NAN, 0.0, 0.0, 0.0);
        assert_eq!(nan.try_inverse().unwrap_err().kind(), ErrorKind::InvalidQuaternion);
        assert!(normalize_checked("t", [0.0f64; 4]).is_err());
        let tiny = normalize_checked("t", [1e-300f64, 0.0, 0.0, 1e-300]).unwrap();
        assert!((norm_squared(tiny) - 1.0).abs() < 1e-15);
    }
}
